//! `ins-cli calibrate RECORDING|PORT -o calibration.toml`: estimate the sensor
//! calibration (ins_core::calibration_fit) and write it (docs/calibration.md).
//! From a port (or the simulated device, `--sim`) it collects samples with
//! live guidance (ins_core::calibration_fit::progress) until the data suffice.

use super::field::{SiteArgs, print_field, site_field};
use super::simulate::{ErrorPreset, parse_scenario};
use crate::live::simdev::SimDevice;
use anyhow::Context;
use ins_core::calibration_file::{CalibrationFile, Methods, SiteCalibration};
use ins_core::calibration_fit::{EstimateOptions, FitSample, Progress, estimate, progress};
use ins_core::pipeline::{Clock, Flow, Input, Source};
use ins_core::sim::{Scenario, SimConfig};
use ins_serial::Format;
use ins_serial::live::{LiveSource, SerialConnect};
use ins_serial::port::{DEFAULT_BAUD, PortSettings};
use ins_serial::rawlog::RawLogWriter;
use std::fs::File;
use std::io::{BufRead, BufWriter, IsTerminal};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
/// Arguments of `ins-cli calibrate`.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// A recording in any input format, or a serial port (a character device
    /// such as /dev/ttyACM0) to collect from live with guidance.
    #[arg(required_unless_present = "sim", conflicts_with = "sim")]
    pub input: Option<PathBuf>,
    /// Collect from the simulated device on a pseudo-terminal instead
    /// (default scenario: tumble, the 26 calibration poses).
    #[arg(long, value_name = "SCENARIO", value_parser = parse_scenario, num_args = 0..=1,
          default_missing_value = "tumble")]
    pub sim: Option<Scenario>,
    /// Input format (recordings).
    #[arg(long, default_value = "auto", value_name = "auto|arduino|csv|record|mcap")]
    pub format: Format,
    /// Calibration file to write.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Configuration file (units, alignment, local field).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Body-axis alignment applied before the estimate (as for the engine).
    #[arg(long, value_name = "MAP")]
    pub align: Option<ins_core::units::AxisMap>,
    /// Local field the magnetometer is scaled to, µT (default: the site's WMM
    /// field when --lat/--lon/--date are given, else `calibration.local_field_ut`).
    #[arg(long, value_name = "UT")]
    pub field: Option<f64>,
    /// Accelerometer calibration by the thesis' min/max instead of the sphere fit.
    #[arg(long)]
    pub acc_minmax: bool,
    /// Magnetometer calibration by the thesis' min/max instead of the ellipsoid fit.
    #[arg(long)]
    pub mag_minmax: bool,
    /// Still: every gyro axis within this of its median, deg/s.
    #[arg(long, default_value_t = 3.0, value_name = "DPS")]
    pub still_dps: f64,
    /// Shortest still pose, s.
    #[arg(long, default_value_t = 0.5, value_name = "S")]
    pub still_s: f64,
    /// Site and date for the World Magnetic Model.
    #[command(flatten)]
    pub site: SiteArgs,
    /// Live: baud rate (8N1).
    #[arg(long, default_value_t = DEFAULT_BAUD, value_name = "N")]
    pub baud: u32,
    /// Live: stop after this many seconds of data even if not ready.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Live: keep collecting once the data suffice (stop with Enter, q or Ctrl-C).
    #[arg(long)]
    pub keep_going: bool,
    /// Live: also save the raw lines (re-estimate later with `calibrate FILE`).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Live: guidance period, s.
    #[arg(long, default_value_t = 0.5, value_name = "S")]
    pub refresh: f64,
    /// Live: plain guidance lines even on a terminal.
    #[arg(long)]
    pub plain: bool,
    /// Simulator seed (`--sim`).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub seed: u64,
    /// Simulator line rate, Hz (`--sim`).
    #[arg(long, default_value_t = 86.0, value_name = "HZ")]
    pub rate: f64,
    /// Simulator speed-up (`--sim`).
    #[arg(long, default_value_t = 1.0, value_name = "FACTOR")]
    pub speed: f64,
    /// Simulated sensor errors (`--sim`; default: an uncalibrated board).
    #[arg(long, value_enum, default_value = "datasheet")]
    pub errors: ErrorPreset,
}

fn v3(v: &nalgebra::Vector3<f64>) -> String {
    format!("[{:+.5}, {:+.5}, {:+.5}]", v.x, v.y, v.z)
}

/// Whether `path` is a device to read live rather than a recording.
fn is_port(path: &std::path::Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::metadata(path).is_ok_and(|m| m.file_type().is_char_device())
}

/// Run `ins-cli calibrate`.
pub fn run(args: CalibrateArgs) -> anyhow::Result<ExitCode> {
    let mut cfg = match &args.config {
        Some(p) => {
            let t = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
            ins_core::Config::from_toml(&t).with_context(|| format!("{}", p.display()))?
        }
        None => ins_core::Config::default(),
    };
    if let Some(a) = args.align {
        cfg.alignment.body = a;
    }
    let site = site_field(&args.site)?;
    let field_ut = match (args.field, &site) {
        (Some(f), _) => f,
        (None, Some((f, _, _))) => f.total_nt / 1000.0,
        (None, None) => cfg.calibration.local_field_ut,
    };
    anyhow::ensure!(field_ut.is_finite() && field_ut > 0.0, "--field must be positive");
    let mut opt = EstimateOptions { local_field_ut: field_ut, ..EstimateOptions::default() };
    opt.poses.gyro_limit_dps = args.still_dps;
    opt.poses.min_still_s = args.still_s;
    let body = cfg.alignment.body;
    let fit_sample = move |s: &ins_core::Sample| FitSample::aligned(s, &body);

    let (samples, source) = match (&args.sim, &args.input) {
        (Some(scenario), _) => {
            let mut sc = SimConfig::new(*scenario).with_seed(args.seed);
            sc.rate_hz = args.rate;
            sc.duration_s = args.duration;
            sc.errors = args.errors.errors();
            sc.units = cfg.units;
            let device = SimDevice::start(sc, args.speed)?;
            let path = device.path().to_string();
            let name = format!("simulated {scenario} (seed {})", args.seed);
            let got = collect_live(&path, Some(&device), &args, &cfg, &opt, &fit_sample);
            let outcome = device.finish();
            if let Some(e) = outcome.error {
                eprintln!("simulated device: {e}");
            }
            (got?, name)
        }
        (None, Some(input)) if is_port(input) => {
            let path = input.display().to_string();
            (collect_live(&path, None, &args, &cfg, &opt, &fit_sample)?, path)
        }
        (None, Some(input)) => {
            let rec = ins_serial::read_file(input, args.format, &cfg.units)?;
            (rec.samples().map(fit_sample).collect(), input.display().to_string())
        }
        (None, None) => anyhow::bail!("give a RECORDING, a PORT or --sim"),
    };
    anyhow::ensure!(!samples.is_empty(), "{source}: no samples");
    report_and_write(&samples, &source, &args, &opt, body, site)
}

/// Estimate from the collected samples, print the report, write the file.
fn report_and_write(
    samples: &[FitSample],
    source: &str,
    args: &CalibrateArgs,
    opt: &EstimateOptions,
    body: ins_core::units::AxisMap,
    site: Option<(ins_core::wmm::Field, String, String)>,
) -> anyhow::Result<ExitCode> {
    let field_ut = opt.local_field_ut;
    let est = estimate(samples, opt);
    outln!(
        "{source}: {} samples, {} still periods ({} rejected as motion)",
        samples.len(),
        est.still_periods,
        est.moving_periods
    );
    let methods = Methods { acc_minmax: args.acc_minmax, mag_minmax: args.mag_minmax };
    let mut file = CalibrationFile::from_estimate(&est, field_ut, body, Some(source.to_string()), methods);
    match &est.acc {
        Ok(a) => {
            outln!(
                "accelerometer: {} distinct still poses, coverage {:.0} % of 26 directions",
                a.poses,
                a.coverage * 100.0
            );
            outln!(
                "  min/max   offset {} g, residual rms {:.2} mg",
                v3(&a.minmax.offset()),
                a.minmax_fit.residual_rms * 1000.0
            );
            if let Some(s) = &a.sphere {
                outln!(
                    "  sphere ({:?}) offset {} g, residual rms {:.2} mg, max {:.2} mg",
                    a.model,
                    v3(&s.correction.offset),
                    s.residual_rms * 1000.0,
                    s.residual_max * 1000.0
                );
                if let Some(c) = &file.accelerometer {
                    outln!("    matrix {:?}", c.matrix);
                }
            }
            let missing = progress(&est, samples, opt).gravity_missing;
            if !missing.is_empty() {
                outln!("  directions of gravity not visited while still: {}", missing.join(" "));
            }
        }
        Err(e) => outln!("accelerometer: not calibrated: {e}"),
    }
    match &est.mag {
        Some(Ok(m)) => {
            outln!(
                "magnetometer: coverage {:.0} % of 26 directions, scaled to {:.3} µT",
                m.coverage * 100.0,
                field_ut
            );
            outln!(
                "  hard iron {} µT, residual rms {:.2} µT (min/max: {:.2} µT)",
                v3(&m.ellipsoid.correction.offset),
                m.ellipsoid.residual_rms,
                m.minmax_fit.residual_rms
            );
            let w = &m.ellipsoid.correction.matrix;
            outln!(
                "  soft iron [[{:.5}, {:.5}, {:.5}], [{:.5}, {:.5}, {:.5}], [{:.5}, {:.5}, {:.5}]]",
                w[(0, 0)],
                w[(0, 1)],
                w[(0, 2)],
                w[(1, 0)],
                w[(1, 1)],
                w[(1, 2)],
                w[(2, 0)],
                w[(2, 1)],
                w[(2, 2)]
            );
            let row = |name: &str, s: &[f64; 4]| {
                outln!(
                    "  |B| {name:<10} mean {:7.3}  std {:6.3}  min {:7.3}  max {:7.3} µT",
                    s[0],
                    s[1],
                    s[2],
                    s[3]
                )
            };
            row("raw", &m.raw_field);
            row("min/max", &m.minmax_field);
            row("ellipsoid", &m.ellipsoid_field);
        }
        Some(Err(e)) => outln!("magnetometer: not calibrated: {e}"),
        None => outln!("magnetometer: none in the recording"),
    }
    if let Some(g) = &est.gyro {
        outln!(
            "gyroscope: bias {} deg/s, std {} deg/s over {} still samples",
            v3(&g.bias_dps),
            v3(&g.std_dps),
            g.samples
        );
    } else {
        outln!("gyroscope: no still samples");
    }
    if let Some((f, model, date)) = &site {
        print_field(f, model, date);
        file.site = Some(SiteCalibration {
            latitude_deg: args.site.lat.unwrap_or_default(),
            longitude_deg: args.site.lon.unwrap_or_default(),
            height_m: args.site.height,
            date: date.clone(),
            model: model.clone(),
            declination_deg: f.declination_deg,
            inclination_deg: f.inclination_deg,
            field_ut: f.total_nt / 1000.0,
        });
    }
    let refused = file.is_empty();
    if let Some(out) = &args.out {
        if refused {
            anyhow::bail!("nothing could be calibrated; {} not written", out.display());
        }
        std::fs::write(out, file.to_toml()).with_context(|| format!("cannot write {}", out.display()))?;
        outln!("wrote {}", out.display());
    }
    Ok(if refused { ExitCode::from(2) } else { ExitCode::SUCCESS })
}

/// Collect samples from a port with guidance until the data suffice (unless
/// `--keep-going`), `--duration` has passed, the simulated device is done, or
/// the user stops (Enter, `q`, Ctrl-C, SIGTERM).
fn collect_live(
    path: &str,
    sim: Option<&SimDevice>,
    args: &CalibrateArgs,
    cfg: &ins_core::Config,
    opt: &EstimateOptions,
    fit_sample: &dyn Fn(&ins_core::Sample) -> FitSample,
) -> anyhow::Result<Vec<FitSample>> {
    anyhow::ensure!(
        args.refresh.is_finite() && args.refresh >= 0.05,
        "--refresh must be at least 0.05 s, got {}",
        args.refresh
    );
    if let Some(d) = args.duration {
        anyhow::ensure!(d.is_finite() && d > 0.0, "--duration must be positive, got {d}");
    }
    let clock = Clock::start();
    let connect = SerialConnect { settings: PortSettings::new(path).with_baud(args.baud) };
    let mut source = LiveSource::new(connect, cfg.units, clock)?;
    source.connect_now().with_context(|| format!("cannot open {path}"))?;
    let mut record = match &args.record {
        Some(p) => {
            let f = File::create(p).with_context(|| format!("cannot create {}", p.display()))?;
            let unix_ns = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos())
                .unwrap_or(0);
            Some(RawLogWriter::new(BufWriter::new(f), path, Some(args.baud), unix_ns)?)
        }
        None => None,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM, signal_hook::consts::SIGHUP] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).context("cannot install the signal handlers")?;
    }
    {
        // Enter or `q` (a line on standard input) stops
        let stop = Arc::clone(&stop);
        let _ = std::thread::Builder::new().name("stdin-stop".into()).spawn(move || {
            let mut line = String::new();
            while std::io::stdin().lock().read_line(&mut line).is_ok_and(|n| n > 0) {
                if matches!(line.trim(), "" | "q") {
                    stop.store(true, Ordering::Release);
                    break;
                }
                line.clear();
            }
        });
    }
    let terminal = !args.plain && std::io::stderr().is_terminal();
    let bar = terminal.then(|| {
        let b = indicatif::ProgressBar::new(100);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos:>3}% {wide_msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    eprintln!(
        "calibrating from {path}: turn the unit through all orientations, holding it still in each \
         (Enter or q stops)"
    );
    let refresh = Duration::from_secs_f64(args.refresh);
    let mut next = Instant::now() + refresh;
    let mut samples: Vec<FitSample> = Vec::new();
    let mut io_error: Option<std::io::Error> = None;
    let mut last: Option<Progress> = None;
    let mut ended = false;
    while !stop.load(Ordering::Acquire) && !ended {
        let flow = source.poll(Duration::from_millis(50), &mut |input| {
            let meta = match &input {
                Input::Sample { sample, meta, .. } => {
                    if sample.acc_g.iter().chain(sample.gyr_dps.iter()).all(|v| v.is_finite()) {
                        samples.push(fit_sample(sample));
                    }
                    meta
                }
                Input::Gap { meta } | Input::Other { meta } => meta,
            };
            if let Some(w) = record.as_mut()
                && io_error.is_none()
                && let Err(e) = w.write(&meta.entry())
            {
                io_error = Some(e);
            }
        });
        if let Some(e) = io_error.take() {
            anyhow::bail!("cannot write the recording: {e}");
        }
        ended = matches!(flow, Flow::End);
        if let Some(d) = sim
            && d.is_done()
            && source.stats().lines >= d.written()
        {
            ended = true;
        }
        let span = match (samples.first(), samples.last()) {
            (Some(a), Some(b)) => b.t - a.t,
            _ => 0.0,
        };
        if args.duration.is_some_and(|d| span >= d) {
            ended = true;
        }
        if Instant::now() >= next || ended {
            next = Instant::now() + refresh;
            let p = progress(&estimate(&samples, opt), &samples, opt);
            let line = guidance_line(&p, span);
            match &bar {
                Some(b) => {
                    b.set_position((p.fraction * 100.0).round() as u64);
                    b.set_message(line);
                }
                None => {
                    if last.as_ref().is_none_or(|l| l.acc_poses != p.acc_poses || l.ready != p.ready) || ended
                    {
                        eprintln!("{:3.0} % {line}", p.fraction * 100.0);
                    }
                }
            }
            let ready = p.ready;
            last = Some(p);
            if ready && !args.keep_going {
                break;
            }
        }
    }
    if let Some(b) = &bar {
        b.finish();
    }
    if let Some(w) = record.as_mut() {
        w.flush().context("cannot write the recording")?;
    }
    let ready = last.as_ref().is_some_and(|p| p.ready);
    eprintln!(
        "{} after {} samples",
        if ready { "enough data" } else { "stopped before the data sufficed for every full fit" },
        samples.len()
    );
    Ok(samples)
}

/// One line of guidance: poses, coverage, residuals, the next step.
fn guidance_line(p: &Progress, span_s: f64) -> String {
    let mut s = format!("{span_s:5.1} s  poses {}/{}", p.acc_poses, p.acc_poses_wanted);
    if let Some(r) = p.acc_residual_g {
        s += &format!(" (rms {:.1} mg)", r * 1000.0);
    }
    if let Some(c) = p.mag_coverage {
        s += &format!("  field {:.0}/{:.0} %", c * 100.0, p.mag_coverage_wanted * 100.0);
    }
    if let Some(r) = p.mag_residual_ut {
        s += &format!(" (rms {r:.2} µT)");
    }
    s + "  " + &p.hint()
}
