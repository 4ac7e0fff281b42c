//! `ins-cli report INPUT -o DIR`: PNG figures like the thesis' figures 8.x and
//! E.x, and a short summary (`summary.txt`, `index.html`).
//!
//! INPUT is one of:
//! - a trajectory CSV written by `replay --out` (time, position, velocity,
//!   attitude, still): trajectory, position, velocity, Euler angles, state;
//! - an MCAP file written by `--mcap`: the logged outputs, with SillyStatus,
//!   the network output and the ENU accelerations;
//! - a raw recording (Arduino lines, CSV with units): replayed first with the
//!   engine options given here.

use super::EngineArgs;
use crate::plots::{self, Series};
use crate::trajectory::{ENU_HEADER, NED_HEADER, SummaryBuilder};
use anyhow::Context;
use ins_core::pdr::{PdrConfig, StepEvent, StepSummary};
use ins_serial::Format;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::fmt::Write as _;
use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `ins-cli report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Trajectory CSV, MCAP file, or raw recording.
    pub input: PathBuf,
    /// Folder for the figures and the summary (created).
    #[arg(long, value_name = "DIR")]
    pub out_dir: PathBuf,
    /// (`-o` is refused: it names a file everywhere.)
    #[command(flatten)]
    pub no_short_out: super::NoShortOut,
    /// Engine options (raw recordings only).
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// What the input turned out to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReportInput {
    /// A trajectory CSV.
    Trajectory,
    /// An MCAP file with outputs.
    Mcap,
    /// A raw recording, replayed.
    Recording,
}

fn euler(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let (r, p, y) = q.euler_angles();
    [r.to_degrees(), p.to_degrees(), y.to_degrees()]
}

/// Series from a trajectory CSV (ENU or NED; NED is turned back into ENU).
pub fn series_from_trajectory(path: &Path) -> anyhow::Result<Series> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default();
    // the step columns came later: a file without them reads too
    let base = |h: &str| h.split(',').take(12).collect::<Vec<_>>().join(",");
    let ned = base(header) == base(NED_HEADER);
    anyhow::ensure!(ned || base(header) == base(ENU_HEADER), "{}: not a trajectory CSV", path.display());
    let mut s = Series::default();
    for (k, line) in lines.enumerate() {
        let v: Vec<f64> = line
            .split(',')
            .map(str::parse::<f64>)
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}: line {}: not a number", path.display(), k + 2))?;
        anyhow::ensure!(
            v.len() == 12 || v.len() == 14,
            "{}: line {}: expected 12 or 14 columns, got {}",
            path.display(),
            k + 2,
            v.len()
        );
        let (p, vel) = if ned {
            ([v[2], v[1], -v[3]], [v[5], v[4], -v[6]])
        } else {
            ([v[1], v[2], v[3]], [v[4], v[5], v[6]])
        };
        let mut q = UnitQuaternion::from_quaternion(Quaternion::new(v[7], v[8], v[9], v[10]));
        if ned {
            // q rotates body into NED; the NED→ENU swap is its own inverse
            let m = nalgebra::Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
            q = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m)) * q;
        }
        s.time_s.push(v[0]);
        s.position_m.push(p);
        s.velocity_mps.push(vel);
        s.euler_deg.push(euler(&q));
        s.still.push(v[11] != 0.0);
        // a row with a step: its length and azimuth (one event per row)
        if v.len() == 14 && v[12] != 0.0 {
            let heading_rad = std::f64::consts::FRAC_PI_2 - v[13].to_radians();
            let e = StepEvent {
                time_s: v[0],
                length_m: v[12],
                heading_rad,
                steps: 1,
                distance_m: v[12],
                bounded: false,
            };
            s.steps.push((v[0], e));
        }
    }
    anyhow::ensure!(!s.time_s.is_empty(), "{}: no rows", path.display());
    Ok(s)
}

/// A logged vector; `null` (a non-finite value) reads as NaN.
fn nan3(a: [Option<f64>; 3]) -> [f64; 3] {
    a.map(|x| x.unwrap_or(f64::NAN))
}

#[derive(serde::Deserialize)]
struct NavigationMsg {
    index: u64,
    time_s: f64,
    position_enu_m: [Option<f64>; 3],
    velocity_enu_mps: [Option<f64>; 3],
    acc_enu_mps2: [Option<f64>; 3],
    acc_enu_kf_mps2: [Option<f64>; 3],
}

#[derive(serde::Deserialize)]
struct AttitudeMsg {
    euler_deg: [Option<f64>; 3],
}

#[derive(serde::Deserialize)]
struct StateMsg {
    index: u64,
    still: bool,
    #[serde(default)]
    sillystatus_still: bool,
    #[serde(default)]
    network_raw: Option<f64>,
    #[serde(default)]
    network_filtered: Option<f64>,
}

#[derive(serde::Deserialize)]
struct StepMsg {
    time_s: f64,
    step_time_s: f64,
    length_m: f64,
    heading_deg: f64,
    steps: u32,
    distance_m: f64,
    bounded: bool,
}

/// Series from the output channels of an MCAP file written by `--mcap`.
pub fn series_from_mcap(path: &Path) -> anyhow::Result<Series> {
    use crate::sinks::mcap::{TOPIC_ATTITUDE, TOPIC_NAVIGATION, TOPIC_STATE, TOPIC_STEP};
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let stream = ::mcap::MessageStream::new(&bytes)
        .with_context(|| format!("{}: not a readable MCAP file", path.display()))?;
    let mut s = Series {
        silly_still: Some(Vec::new()),
        nn_raw: Some(Vec::new()),
        nn_filtered: Some(Vec::new()),
        acc_enu: Some(Vec::new()),
        acc_enu_kf: Some(Vec::new()),
        ..Default::default()
    };
    let bad = |topic: &str| format!("{}: bad {topic} message", path.display());
    // `/ins/state` has the outputs of `/ins/navigation` (logged at the same
    // rate, docs/mcap.md) and those around each change of its flags: keep the
    // ones navigation has (both channels are in index order)
    let mut states = Vec::<StateMsg>::new();
    let mut nav_index = Vec::<u64>::new();
    for m in stream {
        // a truncated file (logger killed): keep what was read
        let Ok(m) = m else { break };
        match m.channel.topic.as_str() {
            TOPIC_NAVIGATION => {
                let v: NavigationMsg =
                    serde_json::from_slice(&m.data).with_context(|| bad(TOPIC_NAVIGATION))?;
                nav_index.push(v.index);
                s.time_s.push(v.time_s);
                s.position_m.push(nan3(v.position_enu_m));
                s.velocity_mps.push(nan3(v.velocity_enu_mps));
                if let (Some(a), Some(b)) = (s.acc_enu.as_mut(), s.acc_enu_kf.as_mut()) {
                    a.push(nan3(v.acc_enu_mps2));
                    b.push(nan3(v.acc_enu_kf_mps2));
                }
            }
            TOPIC_ATTITUDE => {
                let v: AttitudeMsg = serde_json::from_slice(&m.data).with_context(|| bad(TOPIC_ATTITUDE))?;
                s.euler_deg.push(nan3(v.euler_deg));
            }
            TOPIC_STATE => {
                states.push(serde_json::from_slice(&m.data).with_context(|| bad(TOPIC_STATE))?);
            }
            TOPIC_STEP => {
                let v: StepMsg = serde_json::from_slice(&m.data).with_context(|| bad(TOPIC_STEP))?;
                let e = StepEvent {
                    time_s: v.step_time_s,
                    length_m: v.length_m,
                    heading_rad: std::f64::consts::FRAC_PI_2 - v.heading_deg.to_radians(),
                    bounded: v.bounded,
                    steps: v.steps,
                    distance_m: v.distance_m,
                };
                s.steps.push((v.time_s, e));
            }
            _ => {}
        }
    }
    let mut at = nav_index.iter().peekable();
    for v in states {
        // (the logger writes a state for every navigation message; a file cut
        // short ends early, which the truncation below handles)
        while at.next_if(|&&k| k < v.index).is_some() {}
        if at.next_if(|&&k| k == v.index).is_none() {
            continue;
        }
        s.still.push(v.still);
        if let Some(x) = s.silly_still.as_mut() {
            x.push(v.sillystatus_still);
        }
        if let Some(x) = s.nn_raw.as_mut() {
            x.push(v.network_raw.unwrap_or(f64::NAN));
        }
        if let Some(x) = s.nn_filtered.as_mut() {
            x.push(v.network_filtered.unwrap_or(f64::NAN));
        }
    }
    anyhow::ensure!(
        !s.time_s.is_empty(),
        "{}: no {TOPIC_NAVIGATION} messages (not written by ins-cli --mcap?)",
        path.display()
    );
    // a cut file may end between the channels of one output
    let n = [s.time_s.len(), s.euler_deg.len(), s.still.len()].into_iter().min().unwrap_or(0);
    truncate(&mut s, n);
    let samples = nav_index.get(n.wrapping_sub(1)).map_or(0, |&k| k + 1);
    if samples > n as u64 {
        s.samples = Some(samples);
    }
    if s.nn_raw.as_ref().is_some_and(|v| v.iter().all(|x| x.is_nan())) {
        s.nn_raw = None;
        s.nn_filtered = None;
    }
    Ok(s)
}

fn truncate(s: &mut Series, n: usize) {
    s.time_s.truncate(n);
    s.position_m.truncate(n);
    s.velocity_mps.truncate(n);
    s.euler_deg.truncate(n);
    s.still.truncate(n);
    for v in [s.silly_still.as_mut()].into_iter().flatten() {
        v.truncate(n);
    }
    for v in [s.nn_raw.as_mut(), s.nn_filtered.as_mut()].into_iter().flatten() {
        v.truncate(n);
    }
    for v in [s.acc_enu.as_mut(), s.acc_enu_kf.as_mut()].into_iter().flatten() {
        if v.len() != n {
            v.truncate(n);
        }
    }
    if s.acc_enu.as_ref().is_some_and(|v| v.len() < n) {
        s.acc_enu = None;
        s.acc_enu_kf = None;
    }
}

/// Series from a raw recording, replayed with `engine`.
pub fn series_from_recording(path: &Path, engine: &EngineArgs) -> anyhow::Result<Series> {
    let cfg = engine.load()?;
    let rec = ins_serial::read_file(path, Format::Auto, &cfg.units)?;
    let mut e = super::build_engine(engine, cfg)?;
    let mut s = Series {
        silly_still: Some(Vec::new()),
        nn_raw: Some(Vec::new()),
        nn_filtered: Some(Vec::new()),
        acc_enu: Some(Vec::new()),
        acc_enu_kf: Some(Vec::new()),
        ..Default::default()
    };
    let mut push = |o: &ins_core::Output| {
        s.time_s.push(o.time_s);
        s.position_m.push(o.position_m.into());
        s.velocity_mps.push(o.velocity_mps.into());
        s.euler_deg.push(o.euler_deg().into());
        s.still.push(o.still);
        if let Some(v) = s.silly_still.as_mut() {
            v.push(o.silly_still);
        }
        if let Some(v) = s.nn_raw.as_mut() {
            v.push(o.nn_raw.unwrap_or(f64::NAN));
        }
        if let Some(v) = s.nn_filtered.as_mut() {
            v.push(o.nn_filtered.unwrap_or(f64::NAN));
        }
        if let Some(v) = s.acc_enu.as_mut() {
            v.push(o.acc_nav_mps2.into());
        }
        if let Some(v) = s.acc_enu_kf.as_mut() {
            v.push(o.acc_nav_filtered_mps2.into());
        }
        if let Some(e) = o.step {
            s.steps.push((o.time_s, e));
        }
    };
    for x in rec.samples() {
        if let Some(o) = e.step(x) {
            push(&o);
        }
    }
    while let Some(o) = e.finish() {
        push(&o);
    }
    if s.nn_raw.as_ref().is_some_and(|v| v.iter().all(|x| x.is_nan())) {
        s.nn_raw = None;
        s.nn_filtered = None;
    }
    Ok(s)
}

/// Decide what `path` is from its first bytes.
pub fn detect(path: &Path) -> anyhow::Result<ReportInput> {
    let f = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut head = Vec::new();
    std::io::BufReader::new(f).take(4096).read_to_end(&mut head)?;
    if ins_serial::mcap::is_mcap(&head) {
        return Ok(ReportInput::Mcap);
    }
    let first = head.lines().next().and_then(Result::ok).unwrap_or_default();
    let first = first.trim_end_matches('\r');
    Ok(if first == ENU_HEADER || first == NED_HEADER {
        ReportInput::Trajectory
    } else {
        ReportInput::Recording
    })
}

/// The text summary of the plotted series `s`; the navigation figures (path
/// length, final position, still share, speed) come from `full`, every output
/// of the run (`s` itself unless the file holds fewer).
pub fn summary_text(input: &Path, kind: ReportInput, plotted: &Series, full: &Series) -> String {
    let s = full;
    let mut b = SummaryBuilder::default();
    let mut still = 0usize;
    for (k, p) in s.position_m.iter().enumerate() {
        b.push(&ins_core::Output {
            index: k as u64,
            time_s: s.time_s[k],
            position_m: Vector3::from(*p),
            velocity_mps: Vector3::from(s.velocity_mps[k]),
            still: s.still[k],
            ..ins_core::Output::default()
        });
        still += usize::from(s.still[k]);
    }
    let n = b.navigation();
    let max_speed =
        s.velocity_mps.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).fold(0.0, f64::max);
    let mut t = String::new();
    let _ = writeln!(t, "input: {} ({:?})", input.display(), kind);
    let _ = writeln!(t, "samples: {}", plotted.samples.unwrap_or(s.time_s.len() as u64));
    let _ = writeln!(t, "duration: {:.2} s", n.duration_s);
    let _ = writeln!(
        t,
        "final position: E {:.3} m, N {:.3} m, U {:.3} m",
        n.final_position_m[0], n.final_position_m[1], n.final_position_m[2]
    );
    let _ = writeln!(t, "2D path length: {:.2} m", n.path_length_2d_m);
    let _ = writeln!(
        t,
        "start-to-end distance: {:.3} m 2D ({:.2} % of path), {:.3} m 3D",
        n.final_error_2d_m, n.loop_error_percent_of_path, n.final_error_3d_m
    );
    let _ = writeln!(t, "still: {:.1} % of samples", 100.0 * still as f64 / s.still.len().max(1) as f64);
    let _ = writeln!(t, "highest speed: {max_speed:.2} m/s");
    if !s.steps.is_empty() {
        steps_text(&mut t, kind, &s.steps);
    }
    if plotted.samples.is_some() {
        let _ = writeln!(
            t,
            "plotted outputs: {} (the MCAP file's output channels, at its --viz-rate; the figures above: its inputs replayed, every sample)",
            plotted.time_s.len()
        );
    }
    t
}

/// The steps section: what the step events add up to ([`StepSummary`], walks
/// split at the dead reckoning's default `max_interval_s`).
fn steps_text(t: &mut String, kind: ReportInput, steps: &[(f64, StepEvent)]) {
    let mut sum = StepSummary::new(PdrConfig::default().max_interval_s);
    for (time_s, e) in steps {
        sum.push(*time_s, e);
    }
    let _ = writeln!(
        t,
        "steps: {} in {} walks ({} step events), cadence {:.1} steps/min over {:.1} s of walking",
        sum.steps,
        sum.walks,
        sum.events,
        sum.cadence_per_min(),
        sum.walking_s
    );
    let _ = writeln!(
        t,
        "step length: mean {:.3} m, min {:.3} m, max {:.3} m; distance by steps {:.2} m",
        sum.mean_length_m(),
        sum.min_length_m,
        sum.max_length_m,
        sum.distance_m
    );
    if kind == ReportInput::Trajectory {
        let _ = writeln!(
            t,
            "(a trajectory CSV has a row per step event: the steps that confirm a walk share its first row and count as one here)"
        );
    }
}

/// Run the command.
pub fn run(args: ReportArgs) -> anyhow::Result<ExitCode> {
    args.no_short_out.check()?;
    let kind = detect(&args.input)?;
    let series = match kind {
        ReportInput::Trajectory => series_from_trajectory(&args.input)?,
        ReportInput::Mcap => series_from_mcap(&args.input)?,
        ReportInput::Recording => series_from_recording(&args.input, &args.engine)?,
    };
    // an MCAP file logs its outputs at --viz-rate: the path length and the
    // other figures of the summary come from its inputs, replayed at every
    // sample, so that they equal `ins-cli replay FILE.mcap`'s
    let full = match (kind, series.samples) {
        (ReportInput::Mcap, Some(_)) => Some(series_from_recording(&args.input, &args.engine)?),
        _ => None,
    };
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("cannot create {}", args.out_dir.display()))?;
    let figures = plots::write_figures(&args.out_dir, &series)?;
    let text = summary_text(&args.input, kind, &series, full.as_ref().unwrap_or(&series));
    std::fs::write(args.out_dir.join("summary.txt"), &text)?;
    let mut html = String::from(
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>ins report</title></head><body>\n<h1>ins report</h1>\n<pre>",
    );
    html.push_str(&text.replace('&', "&amp;").replace('<', "&lt;"));
    html.push_str("</pre>\n");
    for (file, title) in &figures {
        let _ = writeln!(html, "<h2>{title}</h2>\n<img src=\"{file}\" alt=\"{title}\" width=\"900\">");
    }
    html.push_str("</body></html>\n");
    std::fs::write(args.out_dir.join("index.html"), html)?;
    out!("{text}");
    outln!("wrote {} figures, summary.txt and index.html to {}", figures.len(), args.out_dir.display());
    Ok(ExitCode::SUCCESS)
}
