//! `ins-cli simulate`: write a simulated recording of the thesis device.
//!
//! The lines are the firmware's exact output (`ins_serial::arduino::format_line`),
//! the ground truth goes to `FILE.truth.csv` beside them:
//! `time_s,millis,pos_e_m,pos_n_m,pos_u_m,vel_e_mps,vel_n_mps,vel_u_mps,q_w,q_x,q_y,q_z,still,button`
//! (ENU from the unit's start; `q` rotates body vectors into ENU; `time_s` is
//! the true time of the accelerometer sample; `millis` the value on the line).

use anyhow::Context;
use ins_core::sim::{Scenario, SensorErrors, SimConfig, SimSample, Simulator};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;

/// The exact header of the ground-truth CSV.
pub const TRUTH_HEADER: &str =
    "time_s,millis,pos_e_m,pos_n_m,pos_u_m,vel_e_mps,vel_n_mps,vel_u_mps,q_w,q_x,q_y,q_z,still,button";

/// Sensor error presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ErrorPreset {
    /// Datasheet noise and drift, residual errors after the thesis' min/max calibration.
    Calibrated,
    /// Datasheet-typical offsets of an uncalibrated board (needs calibration in the config).
    Datasheet,
    /// Perfect sensors: only quantisation, saturation and timing remain.
    Ideal,
}

impl ErrorPreset {
    /// The error levels of the preset.
    pub fn errors(self) -> SensorErrors {
        match self {
            ErrorPreset::Calibrated => SensorErrors::calibrated(),
            ErrorPreset::Datasheet => SensorErrors::datasheet(),
            ErrorPreset::Ideal => SensorErrors::IDEAL,
        }
    }
}

/// The simulated sensor's flags, shared by `simulate` and `experiments`.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct SensorArgs {
    /// Sensor error levels.
    #[arg(long, value_enum, default_value = "calibrated")]
    pub errors: ErrorPreset,
    /// Scale of the hand tremor (1 = documented levels, 0 = none).
    #[arg(long, default_value_t = 1.0, value_name = "SCALE")]
    pub tremor: f64,
}

/// Arguments of `ins-cli simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// table, hand, step-and-stop, discontinuous, fluent, shaking, tumble or stairs.
    #[arg(value_parser = parse_scenario)]
    pub scenario: Scenario,
    /// Recording to write (Arduino lines); standard output when absent.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Ground-truth CSV (default: FILE.truth.csv beside --out; none for standard output).
    #[arg(long, value_name = "FILE")]
    pub truth: Option<PathBuf>,
    /// Mean line rate, Hz.
    #[arg(long, default_value_t = 86.0, value_name = "HZ")]
    pub rate: f64,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub seed: u64,
    /// Duration, s (default: the scenario's).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Sensor error levels and tremor.
    #[command(flatten)]
    pub sensor: SensorArgs,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Stream the lines live on a new pseudo-terminal instead of writing a
    /// file: prints the port's path, then sends at the scenario's pace
    /// (track it with `ins-cli live PATH`).
    #[arg(long, conflicts_with_all = ["out", "truth"])]
    pub pty: bool,
}

/// Parse a scenario name (for clap).
pub fn parse_scenario(s: &str) -> Result<Scenario, String> {
    s.parse().map_err(|e: ins_core::sim::ScenarioError| e.to_string())
}

/// One ground-truth row.
pub fn write_truth_row(out: &mut impl Write, s: &SimSample) -> std::io::Result<()> {
    let t = &s.truth;
    let (p, v, q) = (t.position, t.velocity, t.attitude);
    writeln!(
        out,
        "{:.6},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.8},{:.8},{:.8},{:.8},{},{}",
        t.time_s,
        s.raw.millis.unwrap_or_default(),
        p.x,
        p.y,
        p.z,
        v.x,
        v.y,
        v.z,
        q.w,
        q.i,
        q.j,
        q.k,
        u8::from(t.still),
        u8::from(t.button)
    )
}

/// Run the command.
pub fn run(args: SimulateArgs) -> anyhow::Result<ExitCode> {
    let mut cfg = SimConfig::new(args.scenario).with_seed(args.seed);
    cfg.rate_hz = args.rate;
    cfg.duration_s = args.duration;
    cfg.tremor_scale = args.sensor.tremor;
    cfg.errors = args.sensor.errors.errors();
    if args.pty {
        return stream_on_pty(cfg, args.quiet);
    }
    let sim = Simulator::new(cfg)?;

    let truth_path = args.truth.clone().or_else(|| {
        args.out.as_ref().map(|p| {
            let mut name = p.as_os_str().to_owned();
            name.push(".truth.csv");
            PathBuf::from(name)
        })
    });
    let mut lines: Box<dyn Write> = match &args.out {
        Some(p) => Box::new(BufWriter::new(
            File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        )),
        None => Box::new(BufWriter::new(std::io::stdout().lock())),
    };
    let mut truth = match &truth_path {
        Some(p) => {
            let mut w =
                BufWriter::new(File::create(p).with_context(|| format!("cannot create {}", p.display()))?);
            writeln!(w, "{TRUTH_HEADER}")?;
            Some(w)
        }
        None => None,
    };
    let duration = sim.duration_s();
    let mut n = 0u64;
    let mut last = None;
    for s in sim {
        ins_serial::arduino::write_line(&mut lines, &s.raw)?;
        if let Some(w) = truth.as_mut() {
            write_truth_row(w, &s)?;
        }
        n += 1;
        last = Some(s);
    }
    lines.flush().context("cannot write the recording")?;
    if let Some(mut w) = truth {
        w.flush().context("cannot write the ground truth")?;
    }
    if !args.quiet {
        let end = last.map(|s| s.truth.position).unwrap_or_default();
        eprintln!(
            "{}: {n} lines over {duration:.1} s ({:.1} Hz), seed {}; true end position E {:.3} N {:.3} U {:.3} m",
            args.scenario,
            n as f64 / duration.max(1e-9),
            args.seed,
            end.x,
            end.y,
            end.z
        );
        if let Some(p) = &args.out {
            eprintln!("wrote {}", p.display());
        }
        if let Some(p) = &truth_path {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `--pty`: the simulated device on a pseudo-terminal, until the scenario ends.
fn stream_on_pty(cfg: SimConfig, quiet: bool) -> anyhow::Result<ExitCode> {
    let scenario = cfg.scenario;
    let device = crate::live::simdev::SimDevice::start(cfg, 1.0)?;
    outln!("{}", device.path());
    std::io::stdout().flush()?;
    while !device.is_done() {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // give the reader a moment to take the last lines before hanging up
    std::thread::sleep(std::time::Duration::from_millis(500));
    let out = device.finish();
    if let Some(e) = out.error {
        anyhow::bail!("simulated device: {e}");
    }
    if !quiet {
        eprintln!("{scenario}: {} lines sent", out.lines);
    }
    Ok(ExitCode::SUCCESS)
}
