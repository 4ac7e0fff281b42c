//! `ins-cli replay`: run the engine over a recording.

use super::EngineArgs;
use crate::outputs::{OutFile, cannot_write};
use crate::sinks::{SinkArgs, SinkMeta, Sinks, SinksReport};
use crate::trajectory::{NavigationSummary, SummaryBuilder, TrajectoryWriter};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use ins_core::engine::EngineStats;
use ins_serial::{Format, RecordStream, Recording};
use serde::Serialize;
use signal_hook::consts::{SIGINT, SIGTERM};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// Arguments of `ins-cli replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// Recording: Arduino raw lines, a CSV with a header naming units, a raw
    /// recording of a live run (`ins-cli record`, `live --record`), or an MCAP
    /// file written with --mcap.
    pub input: PathBuf,
    /// Input format.
    #[arg(long, default_value = "auto", value_name = "auto|arduino|csv|record|mcap")]
    pub format: Format,
    /// Trajectory CSV to write (one row per input sample).
    #[arg(long, short = 'o', value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Also run the stride smoother (`[eskf.smoother]`, docs/navigation.md)
    /// and write its smoothed trajectory here, in the format of `--out`. The
    /// `--out` trajectory stays the causal one.
    #[arg(long, value_name = "FILE")]
    pub smoothed_out: Option<PathBuf>,
    /// Run summary (JSON) to write.
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Replay at this multiple of the recorded speed (1 = as recorded) instead
    /// of as fast as possible (thesis 7.2.6: the custom reading speed).
    #[arg(long, value_name = "FACTOR")]
    pub speed: Option<f64>,
    /// Wall-clock time of the first sample, for the MCAP log times: RFC 3339
    /// (2026-12-25T04:50:00Z, 2026-12-25T05:50:00.5+01:00) or Unix seconds.
    /// Default: the recording's own start (an MCAP input's first log time, a
    /// raw recording's header), else the input file's modification time
    /// (docs/mcap.md, "Times").
    #[arg(long, value_name = "TIME", value_parser = crate::time::parse_start_time)]
    pub start_time: Option<u64>,
    /// MCAP and rerun sinks.
    #[command(flatten)]
    pub sinks: SinkArgs,
    /// Engine options.
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// The JSON summary of a replay.
#[derive(Debug, Serialize)]
pub struct ReplaySummary {
    /// The input as given.
    pub input: String,
    /// Format it was read as.
    pub format: String,
    /// Mode that ran.
    pub mode: String,
    /// The network that ran (a path, or `embedded:models/default.npz`); absent
    /// when the mode uses none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Data lines read (accepted samples).
    pub samples_read: u64,
    /// Lines rejected in total.
    pub lines_rejected: u64,
    /// Lines rejected by reason.
    pub rejected_by_reason: BTreeMap<String, u64>,
    /// Navigation results.
    pub navigation: NavigationSummary,
    /// Engine counters.
    pub engine: EngineCounters,
    /// Wall time of the engine loop (reading the streamed recording and
    /// feeding the sinks' queues included), s.
    pub engine_wall_s: f64,
    /// Wall time from the end of the engine loop until every sink had drained
    /// its queue and closed its file, s.
    pub sinks_finish_s: f64,
    /// Samples per second of processing: samples / (engine_wall_s + sinks_finish_s).
    pub samples_per_s: f64,
    /// What each sink did: frames, drops, waits, file sizes.
    pub sinks: SinksReport,
    /// The signal that stopped the replay early (`SIGINT`, `SIGTERM`); absent
    /// when it read the whole recording.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interrupted_by: Option<&'static str>,
}

/// Engine counters for the summary.
#[derive(Debug, Serialize)]
pub struct EngineCounters {
    /// Samples refused for non-finite values.
    pub rejected_nonfinite: u64,
    /// Samples refused for a sensor value outside the physical range
    /// (docs/reliability.md, "Input faults").
    pub rejected_out_of_range: u64,
    /// Clock restarts: the sample time jumped back or far forward and was
    /// re-anchored.
    pub clock_restarts: u64,
    /// Duplicated timestamps.
    pub duplicates: u64,
    /// Gaps.
    pub gaps: u64,
    /// Longest gap, s.
    pub longest_gap_s: f64,
    /// Start-up calibrations.
    pub calibrations: u64,
    /// Whether a start-up calibration completed: `false` when the recording
    /// ended before one did (too short, or its time never advanced), so that
    /// no output carries a navigation solution (docs/reliability.md).
    pub calibrated: bool,
    /// Start-up windows restarted by motion.
    pub startup_restarts: u64,
    /// Soft gyro-bias updates.
    pub soft_updates: u64,
    /// Still samples whose heading came from the magnetometer.
    pub mag_heading_updates: u64,
    /// Input index at which the auto profile switched to the foot thresholds.
    pub foot_profile_since: Option<u64>,
    /// Moving periods run again as a foot's at that switch (`detector.auto_replay_s`).
    pub prewalk_replays: u64,
    /// Estimated sample rate, Hz.
    pub rate_hz: f64,
    /// Look-ahead delay, samples.
    pub lookahead: usize,
    /// The mount at the end of the run (`hand` or `foot`; `mount = "auto"`
    /// decides it from the dynamics).
    pub mount: &'static str,
    /// Times `auto` changed the mount, and the input index of the last change.
    pub mount_switches: u32,
    /// Input index of the last change of mount.
    pub mount_since: Option<u64>,
    /// Outputs whose position a speed bound limited (foot: the filter's
    /// velocity at `strapdown.max_speed_foot_mps`; hand: a step at
    /// `pdr.max_speed_mps` times its interval).
    pub speed_bounded: u64,
    /// Samples where the filter's velocity was held to the foot's bound while
    /// the steps gave the position (its state only).
    pub filter_speed_bounded: u64,
    /// Steps taken into the position (the hand's dead reckoning).
    pub steps: u64,
    /// Their total length, m.
    pub step_distance_m: f64,
    /// Step candidates that started no walk (fidgets, taps, tremor).
    pub step_candidates_dropped: u64,
}

impl EngineCounters {
    /// From the engine's counters.
    pub fn new(s: &EngineStats, lookahead: usize) -> Self {
        EngineCounters {
            rejected_nonfinite: s.rejected_nonfinite,
            rejected_out_of_range: s.rejected_out_of_range,
            clock_restarts: s.clock_restarts,
            duplicates: s.duplicates,
            gaps: s.gaps,
            longest_gap_s: s.longest_gap_s,
            calibrations: s.calibrations,
            calibrated: s.calibrations > 0,
            startup_restarts: s.startup_restarts,
            soft_updates: s.soft_updates,
            mag_heading_updates: s.mag_heading_updates,
            foot_profile_since: s.foot_profile_since,
            prewalk_replays: s.prewalk_replays,
            rate_hz: s.rate_hz,
            lookahead,
            mount: s.carried.name(),
            mount_switches: s.mount_switches,
            mount_since: s.mount_since,
            speed_bounded: s.speed_bounded,
            filter_speed_bounded: s.filter_speed_bounded,
            steps: s.pdr.steps,
            step_distance_m: s.pdr.distance_m,
            step_candidates_dropped: s.pdr.candidates_dropped,
        }
    }
}

/// A spinner with the samples done (the length of a streamed recording is
/// not known before its end).
fn progress(quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new_spinner();
    if let Ok(style) = ProgressStyle::with_template("{spinner} replay {human_pos} samples ({rate})") {
        let style = style.with_key("rate", |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = w.write_str(&format_rate(s.per_sec()));
        });
        bar.set_style(style);
    }
    bar
}

/// A rate in samples per second for the progress bar: three significant
/// digits with a k or M prefix (`510 k samples/s`), not indicatif's
/// `509,541.3317/s`.
pub fn format_rate(per_s: f64) -> String {
    if !per_s.is_finite() || per_s <= 0.0 {
        return "— samples/s".into();
    }
    let (v, prefix) = if per_s >= 1e6 {
        (per_s / 1e6, "M ")
    } else if per_s >= 1e3 {
        (per_s / 1e3, "k ")
    } else {
        (per_s, "")
    };
    let digits = if v >= 100.0 {
        0
    } else if v >= 10.0 {
        1
    } else {
        2
    };
    format!("{v:.digits$} {prefix}samples/s")
}

/// Run the command: the recording streams through the engine, one record at
/// a time, so a replay holds no more of it in memory than a live run does.
pub fn run(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    let cfg = args.engine.load()?;
    check_outputs(&args)?;
    let stream = ins_serial::open_file(&args.input, args.format, &cfg.units)?;
    replay_stream(stream, cfg, &args)
}

/// Replay an already-read recording with the options of `args` (its `input` is
/// only used for the summary).
pub fn replay(rec: &Recording, cfg: ins_core::Config, args: &ReplayArgs) -> anyhow::Result<ExitCode> {
    check_outputs(args)?;
    replay_stream(RecordStream::<std::io::Empty>::from(rec.clone()), cfg, args)
}

/// Every output file of `args`, with the option that names it.
fn output_files(args: &ReplayArgs) -> Vec<(&'static str, &std::path::Path)> {
    let named = [
        ("--out", &args.out),
        ("--smoothed-out", &args.smoothed_out),
        ("--summary", &args.summary),
        ("--mcap", &args.sinks.mcap),
        ("--rrd", &args.sinks.rrd),
    ];
    named.into_iter().filter_map(|(o, p)| p.as_deref().map(|p| (o, p))).collect()
}

/// Refuse outputs that are the input or each other, before anything is written.
fn check_outputs(args: &ReplayArgs) -> anyhow::Result<()> {
    crate::outputs::check_distinct(Some(&args.input), &output_files(args))
}

/// SIGINT and SIGTERM: the first stops the replay after the current sample
/// (the files are completed and the summary written, exit 130 or 143); a
/// second one ends the process at once.
fn stop_on_signals() -> anyhow::Result<Arc<AtomicUsize>> {
    let which = Arc::new(AtomicUsize::new(0));
    let seen = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&seen))
            .context("cannot install the signal handlers")?;
        signal_hook::flag::register(sig, Arc::clone(&seen)).context("cannot install the signal handlers")?;
        signal_hook::flag::register_usize(sig, Arc::clone(&which), sig as usize)
            .context("cannot install the signal handlers")?;
    }
    Ok(which)
}

fn signal_name(sig: usize) -> &'static str {
    match sig as i32 {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        _ => "signal",
    }
}

/// Replay a stream of records with the options of `args`.
fn replay_stream<R: std::io::BufRead>(
    mut stream: RecordStream<R>,
    mut cfg: ins_core::Config,
    args: &ReplayArgs,
) -> anyhow::Result<ExitCode> {
    if let Some(speed) = args.speed {
        anyhow::ensure!(speed.is_finite() && speed > 0.0, "--speed must be a positive number, got {speed}");
    }
    // the first record before any file is created: a recording without one
    // valid sample is an error that leaves nothing behind
    let first = stream.next().transpose()?;
    if args.smoothed_out.is_some() {
        cfg.eskf.smoother.enabled = true;
    }
    let frame = cfg.frame;
    let mode = cfg.mode;
    let model = super::model_name(&args.engine, &cfg);
    let source = stream.source_name().to_string();
    let mut engine =
        super::build_engine(&args.engine, cfg).with_context(|| format!("cannot replay {source}"))?;

    let trajectory = |p: &std::path::Path| -> anyhow::Result<TrajectoryWriter<OutFile>> {
        TrajectoryWriter::new(OutFile::create(p)?, frame).with_context(|| cannot_write(p))
    };
    // MCAP log times: epoch times from the start time
    let start = match args.start_time {
        Some(ns) => Some((ns, "--start-time")),
        None if args.sinks.mcap.is_some() => {
            ins_serial::recording_start(&args.input, stream.format()).map(|(ns, from)| (ns, from.describe()))
        }
        None => None,
    };
    let start = start.unwrap_or_else(|| {
        let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        (u64::try_from(now.as_nanos()).unwrap_or(0), "the current time (the input has no date)")
    });
    let mut writer = args.out.as_deref().map(trajectory).transpose()?;
    let mut smoothed_writer = args.smoothed_out.as_deref().map(trajectory).transpose()?;
    let meta = SinkMeta {
        source: source.clone(),
        format: stream.format().to_string(),
        mode: mode.name().to_string(),
        clock: crate::sinks::mcap::LogClock::Start { unix_ns: start.0 },
    };
    let mut sinks = Sinks::open(&args.sinks, &meta, args.speed.is_some())?;
    let signal = stop_on_signals()?;
    let mut summary = SummaryBuilder::default();
    let bar = progress(args.quiet);
    let started = Instant::now();
    let mut emit = |o: &ins_core::Output, sinks: &mut Sinks| -> anyhow::Result<()> {
        summary.push(o);
        if let Some(w) = writer.as_mut() {
            w.write(o).with_context(|| cannot_write(w.get_ref().path()))?;
        }
        sinks.output(o)
    };
    let t0 = first.as_ref().map_or(0.0, |r| r.sample.time_s);
    let mut next = first;
    let mut k = 0u64;
    let mut interrupted = None;
    while let Some(r) = next {
        if let Some(speed) = args.speed {
            pace(started, (r.sample.time_s - t0) / speed, &signal);
        }
        // a raw recording of a live run: device losses and the user's commands
        // reach the engine before the same sample as they did live
        r.marks.apply(&mut engine);
        sinks.input(&r)?;
        if let Some(o) = engine.step(&r.sample) {
            emit(&o, &mut sinks)?;
        }
        if let Some(w) = smoothed_writer.as_mut() {
            while let Some(o) = engine.pop_smoothed() {
                w.write(&o).with_context(|| cannot_write(w.get_ref().path()))?;
            }
        }
        if k.is_multiple_of(4096) {
            bar.set_position(k);
        }
        k += 1;
        let sig = signal.load(Ordering::Relaxed);
        if sig != 0 {
            interrupted = Some(sig);
            break;
        }
        next = stream.next().transpose()?;
    }
    while let Some(o) = engine.finish() {
        emit(&o, &mut sinks)?;
    }
    if let Some(mut w) = smoothed_writer {
        while let Some(o) = engine.pop_smoothed() {
            w.write(&o).with_context(|| cannot_write(w.get_ref().path()))?;
        }
        let path = w.get_ref().path().to_path_buf();
        w.finish().with_context(|| cannot_write(&path))?.finish()?;
    }
    let engine_wall_s = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    if let Some(w) = writer {
        let path = w.get_ref().path().to_path_buf();
        w.finish().with_context(|| cannot_write(&path))?.finish()?;
    }
    let finishing = Instant::now();
    let sinks = sinks.finish()?;
    let sinks_finish_s = finishing.elapsed().as_secs_f64();
    if !args.quiet {
        let counts = stream.counts();
        if !counts.is_empty() {
            eprintln!("{source}: {counts}");
            for r in stream.first_rejections().iter().take(5) {
                eprintln!("  {source}: {r}");
            }
        }
        print_sinks(&sinks, start);
    }

    let nav = summary.navigation();
    let stats = engine.stats();
    let samples = stream.samples_read();
    let counts = stream.counts();
    if let Some(w) = calibration_warning(&stats, nav.duration_s) {
        eprintln!("warning: {}: {w}", source);
    }
    let report = ReplaySummary {
        input: source,
        format: stream.format().to_string(),
        mode: mode.name().to_string(),
        model,
        samples_read: samples,
        lines_rejected: counts.total(),
        rejected_by_reason: counts.iter().map(|(r, n)| (r.to_string(), n)).collect(),
        navigation: nav,
        engine: EngineCounters::new(&stats, engine.delay()),
        engine_wall_s,
        sinks_finish_s,
        samples_per_s: samples as f64 / (engine_wall_s + sinks_finish_s).max(1e-9),
        sinks,
        interrupted_by: interrupted.map(signal_name),
    };
    if let Some(p) = &args.summary {
        let mut f = OutFile::create(p)?;
        serde_json::to_writer_pretty(&mut f, &report).with_context(|| cannot_write(p))?;
        f.finish()?;
    }
    if !args.quiet {
        let n = &report.navigation;
        outln!(
            "{}: {} samples ({} rejected), {:.1} s, mode {}{}",
            report.input,
            report.samples_read,
            report.lines_rejected,
            n.duration_s,
            report.mode,
            report.model.as_ref().map_or_else(String::new, |m| format!(", model {m}"))
        );
        outln!(
            "final position E {:.3} N {:.3} U {:.3} m; 2D path {:.2} m; start-to-end {:.3} m ({:.2} % of path); still {:.1} %",
            n.final_position_m[0],
            n.final_position_m[1],
            n.final_position_m[2],
            n.path_length_2d_m,
            n.final_error_2d_m,
            n.loop_error_percent_of_path,
            100.0 * n.still_fraction
        );
    }
    if let Some(sig) = interrupted {
        if !args.quiet {
            eprintln!(
                "{}: stopped by {} after {samples} samples; the files are complete up to there",
                report.input,
                signal_name(sig)
            );
        }
        return Ok(ExitCode::from(128 + sig as u8));
    }
    Ok(ExitCode::SUCCESS)
}

/// The warning for a run whose start-up calibration never completed: every
/// output is a calibrating one, at the origin (docs/reliability.md).
pub fn calibration_warning(s: &EngineStats, duration_s: f64) -> Option<String> {
    (s.calibrations == 0 && s.samples_in > 0).then(|| {
        format!(
            "the start-up calibration never completed ({} samples over {duration_s:.3} s of sample time, \
             {} duplicated times): no navigation solution, every output is still calibrating",
            s.samples_in, s.duplicates
        )
    })
}

/// Sleep until `due_s` after `started` (replay at recorded speed; at most
/// 1 s per sample, so a long gap in the recording is not waited out), waking
/// early for a signal.
fn pace(started: Instant, due_s: f64, signal: &AtomicUsize) {
    if !due_s.is_finite() || due_s <= 0.0 {
        return;
    }
    let until = started.elapsed().as_secs_f64() + (due_s - started.elapsed().as_secs_f64()).min(1.0);
    loop {
        let ahead = until - started.elapsed().as_secs_f64();
        if ahead <= 0.001 || signal.load(Ordering::Relaxed) != 0 {
            return;
        }
        std::thread::sleep(std::time::Duration::from_secs_f64(ahead.min(0.05)));
    }
}

fn print_sinks(s: &SinksReport, (start_ns, from): (u64, &str)) {
    if let Some(m) = &s.mcap {
        outln!(
            "mcap: {} messages, {} bytes, log times from {} ({from}); engine waited {:.3} s on the logger{}",
            m.sink.total_messages,
            m.sink.bytes,
            crate::time::format_rfc3339(start_ns),
            m.producer_wait_s,
            if m.dropped_frames > 0 {
                format!("; {} frames DROPPED (queue full)", m.dropped_frames)
            } else {
                String::new()
            }
        );
    }
    if let Some(r) = &s.rerun {
        outln!(
            "rerun: {} of {} frames logged, {} dropped (queue full){}",
            r.frames - r.dropped_frames,
            r.frames,
            r.dropped_frames,
            if r.sink.rrd_bytes > 0 { format!("; rrd {} bytes", r.sink.rrd_bytes) } else { String::new() }
        );
    }
}

#[cfg(test)]
mod tests {
    use super::format_rate;

    #[test]
    fn progress_rates_read_as_three_digits_with_a_prefix() {
        assert_eq!(format_rate(509_541.331_7), "510 k samples/s");
        assert_eq!(format_rate(1_234_567.0), "1.23 M samples/s");
        assert_eq!(format_rate(45_678.0), "45.7 k samples/s");
        assert_eq!(format_rate(86.0), "86.0 samples/s");
        assert_eq!(format_rate(0.0), "— samples/s");
        assert_eq!(format_rate(f64::NAN), "— samples/s");
    }
}
