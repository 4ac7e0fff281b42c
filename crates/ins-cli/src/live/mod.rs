//! Live runs (`ins-cli live`, `ins-cli record`): a serial port (or the
//! simulated device on a pty) through the `ins_core::pipeline` threads to the
//! recorder, the trajectory logger and the readout; keys, signals, the
//! summary. See `docs/live.md`.

pub mod display;
pub mod simdev;
pub mod sinks;

use crate::commands::EngineArgs;
use crate::commands::replay::EngineCounters;
use crate::sinks::mcap::{LogClock, McapStats};
use crate::sinks::{OpenSinks, RerunStats, SinkArgs, SinkMeta};
use crate::trajectory::NavigationSummary;
use anyhow::Context;
use crossterm::event::{self, Event as TermEvent, KeyCode, KeyEventKind, KeyModifiers};
use display::{DisplayMode, DisplaySink};
use ins_core::pipeline::{Clock, Handle, Overflow, Pipeline, PipelineConfig, Report, SinkSpec, Wake, Wants};
use ins_serial::live::{LiveSource, LiveStats, RecorderSink, SerialConnect};
use ins_serial::port::PortSettings;
use ins_serial::rawlog::RawLogWriter;
use serde::Serialize;
use simdev::{SimDevice, SimOutcome};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufWriter, IsTerminal};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Exit status when a lossless sink lost samples or failed.
pub const EXIT_LOST: u8 = 3;

/// Everything a live run needs.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// The port.
    pub port: PortSettings,
    /// Keep retrying when the port is absent at start (otherwise fail at once).
    pub wait: bool,
    /// Raw recording to write.
    pub record: Option<PathBuf>,
    /// Trajectory CSV to write.
    pub out: Option<PathBuf>,
    /// JSON summary to write.
    pub summary: Option<PathBuf>,
    /// Readout: `None` for none.
    pub display: Option<DisplayMode>,
    /// Period of the readout.
    pub refresh: Duration,
    /// Engine options.
    pub engine: EngineArgs,
    /// MCAP and rerun sinks.
    pub sinks: SinkArgs,
}

/// Ring of the MCAP and rerun sinks of a live run: 16384 events (minutes of
/// a device at 86 Hz, 8 s at 1 kHz), polled every 10 ms,
/// [`Sink::tick`](ins_core::pipeline::Sink::tick)ed every `tick` (the viewer
/// sends its batch, the logger hands its batch to its writer thread). The
/// viewer's drops when full (the engine never waits for it); the MCAP
/// logger's is lossless like the recorder's (`Overflow::LOSSLESS`: a file is
/// complete; the engine waits up to 5 s for room, then counts the sample lost).
pub fn frame_sink_spec(name: &str, tick: Duration, overflow: Overflow) -> SinkSpec {
    SinkSpec {
        name: name.into(),
        capacity: 16384,
        overflow,
        wants: Wants::All,
        wake: Wake::Every(Duration::from_millis(10)),
        tick: Some(tick),
    }
}

/// The simulated device, when `--sim` runs one.
pub struct SimRun {
    /// The device.
    pub device: SimDevice,
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Line rate, Hz.
    pub rate_hz: f64,
}

/// The JSON summary of a live run.
#[derive(Debug, Serialize)]
pub struct LiveSummary {
    /// The port.
    pub port: String,
    /// Baud rate.
    pub baud: u32,
    /// Mode that ran.
    pub mode: String,
    /// The network that ran (a path, or `embedded:models/default.npz`); absent
    /// when the mode uses none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// The source's counters.
    pub source: SourceCounters,
    /// The engine's counters.
    pub engine: EngineCounters,
    /// One entry per ring: `input`, then each sink.
    pub queues: Vec<QueueCounters>,
    /// Arrival of a line to its engine output, µs.
    pub latency_us: LatencyJson,
    /// Samples lost by lossless rings (must be 0).
    pub samples_lost: u64,
    /// No lossless ring lost anything and no sink failed.
    pub lossless_ok: bool,
    /// Navigation results.
    pub navigation: Option<NavigationSummary>,
    /// The simulated device, for `--sim`.
    pub sim: Option<SimSummary>,
    /// The MCAP logger (`--mcap`): messages per channel, file size.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mcap: Option<McapStats>,
    /// The rerun sink (`--rerun`, `--rrd`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rerun: Option<RerunStats>,
}

/// Source counters for the summary.
#[derive(Debug, Serialize)]
pub struct SourceCounters {
    /// Bytes read.
    pub bytes: u64,
    /// Lines framed.
    pub lines: u64,
    /// Samples delivered.
    pub samples: u64,
    /// Lines rejected.
    pub lines_rejected: u64,
    /// By reason.
    pub rejected_by_reason: BTreeMap<String, u64>,
    /// Connections.
    pub connects: u64,
    /// Device losses.
    pub losses: u64,
    /// Failed connection attempts.
    pub failed_attempts: u64,
    /// Time disconnected, s.
    pub down_s: f64,
    /// Device-clock gaps.
    pub gaps: u64,
    /// Longest gap, s.
    pub longest_gap_s: f64,
    /// Duplicated timestamps.
    pub duplicates: u64,
    /// Rate changes.
    pub rate_changes: u64,
    /// Device clock restarts (the board reset with the port open).
    pub clock_restarts: u64,
    /// Device rate, Hz.
    pub device_rate_hz: f64,
    /// SPS at the end.
    pub sps: f64,
}

/// One ring for the summary.
#[derive(Debug, Serialize)]
pub struct QueueCounters {
    /// Name.
    pub name: String,
    /// `block` or `drop`.
    pub policy: String,
    /// Capacity.
    pub capacity: usize,
    /// Pushed.
    pub pushed: u64,
    /// Dropped (drop policy).
    pub dropped: u64,
    /// Lost (block policy).
    pub lost: u64,
    /// Times the producer waited.
    pub waits: u64,
    /// High-water mark.
    pub high_water: u64,
    /// The sink's error.
    pub error: Option<String>,
}

/// Latency quantiles.
#[derive(Debug, Serialize)]
pub struct LatencyJson {
    /// Outputs measured.
    pub count: u64,
    /// Median.
    pub median: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

/// The simulated run against its truth.
#[derive(Debug, Serialize)]
pub struct SimSummary {
    /// Scenario.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Line rate, Hz.
    pub rate_hz: f64,
    /// Lines the device sent.
    pub lines_sent: u64,
    /// True final position, m (ENU from the start).
    pub truth_end_m: [f64; 3],
    /// Horizontal distance of the tracked final position from the truth, m.
    pub error_2d_m: f64,
    /// 3D distance, m.
    pub error_3d_m: f64,
}

fn unix_ns() -> u128 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0)
}

/// Restores the terminal when dropped (also on errors).
struct RawMode;

impl RawMode {
    fn enable() -> anyhow::Result<RawMode> {
        crossterm::terminal::enable_raw_mode().context("cannot switch the terminal to raw mode")?;
        let _ = crossterm::execute!(std::io::stdout(), crossterm::cursor::Hide);
        Ok(RawMode)
    }
}

impl Drop for RawMode {
    fn drop(&mut self) {
        let _ = crossterm::execute!(std::io::stdout(), crossterm::cursor::Show);
        let _ = crossterm::terminal::disable_raw_mode();
    }
}

/// Commands typed on a non-terminal standard input, one per line (`c`, `r`, `q`).
fn spawn_stdin_commands(handle: Handle<LiveStats>) {
    let _ = std::thread::Builder::new().name("stdin-keys".into()).spawn(move || {
        for line in std::io::stdin().lock().lines() {
            let Ok(line) = line else { break };
            match line.trim() {
                "c" => handle.request_recalibration(),
                "r" => handle.reset_position(),
                "q" => {
                    handle.stop();
                    break;
                }
                _ => {}
            }
        }
    });
}

/// Run live until `q`, Ctrl-C, SIGTERM/SIGHUP, or (with `sim`) the end of the simulation.
pub fn run(opts: LiveOptions, mut sim: Option<SimRun>) -> anyhow::Result<ExitCode> {
    let cfg = opts.engine.load()?;
    let named = [
        ("--record", &opts.record),
        ("--out", &opts.out),
        ("--summary", &opts.summary),
        ("--mcap", &opts.sinks.mcap),
        ("--rrd", &opts.sinks.rrd),
    ];
    let outputs: Vec<(&str, &std::path::Path)> =
        named.into_iter().filter_map(|(o, p)| p.as_deref().map(|p| (o, p))).collect();
    crate::outputs::check_distinct(None, &outputs)?;
    let frame = cfg.frame;
    let mode = cfg.mode;
    let units = cfg.units;
    let model = crate::commands::model_name(&opts.engine, &cfg);
    if let Some(m) = &model {
        eprintln!("mode {}: network {m}", mode.name());
    }
    let engine = crate::commands::build_engine(&opts.engine, cfg)?;
    let clock = Clock::start();
    // the wall clock at the monotonic clock's origin: MCAP log times are this
    // plus each sample's monotonic arrival time (epoch times that never go back)
    let origin_unix_ns = u64::try_from(unix_ns()).unwrap_or(0).saturating_sub(clock.now_ns());
    let connect = SerialConnect { settings: opts.port.clone() };
    let mut source = LiveSource::new(connect, units, clock)?;
    if !opts.wait {
        source.connect_now().with_context(|| format!("cannot open {}", opts.port.path))?;
    }

    let mut pipeline = Pipeline::new(clock, PipelineConfig::default(), engine);
    if let Some(path) = &opts.record {
        let f = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let w = RawLogWriter::new(BufWriter::new(f), &opts.port.path, Some(opts.port.baud), unix_ns())?;
        pipeline = pipeline.sink(SinkSpec::logger("recorder", Wants::Inputs), Box::new(RecorderSink::new(w)));
    }
    let nav_slot = sinks::NavigationSlot::default();
    let traj_file = match &opts.out {
        Some(p) => Some(File::create(p).with_context(|| format!("cannot create {}", p.display()))?),
        None => None,
    };
    pipeline = pipeline.sink(
        SinkSpec::logger("trajectory", Wants::Outputs),
        Box::new(sinks::TrajectorySink::new(traj_file, frame, Arc::clone(&nav_slot))?),
    );
    let meta = SinkMeta {
        source: opts.port.path.clone(),
        format: "arduino".into(),
        mode: mode.name().into(),
        clock: LogClock::Host { origin_unix_ns },
    };
    let open = OpenSinks::open(&opts.sinks, &meta)?;
    let mcap_slot = sinks::ReportSlot::<McapStats>::default();
    if let Some(s) = open.mcap {
        let adapter = sinks::FrameSinkAdapter::new(s, units, Arc::clone(&mcap_slot));
        pipeline = pipeline
            .sink(frame_sink_spec("mcap", Duration::from_millis(250), Overflow::LOSSLESS), Box::new(adapter));
    }
    let rerun_slot = sinks::ReportSlot::<RerunStats>::default();
    #[cfg(feature = "rerun")]
    if let Some(s) = open.rerun {
        let adapter = sinks::FrameSinkAdapter::new(s, units, Arc::clone(&rerun_slot));
        pipeline = pipeline
            .sink(frame_sink_spec("rerun", Duration::from_millis(50), Overflow::Drop), Box::new(adapter));
    }
    if let Some(m) = opts.display {
        pipeline = pipeline.sink(SinkSpec::display("display", opts.refresh), Box::new(DisplaySink::new(m)));
    }

    let term = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM, signal_hook::consts::SIGHUP] {
        signal_hook::flag::register(sig, Arc::clone(&term)).context("cannot install the signal handlers")?;
    }
    let raw_mode = if opts.display == Some(DisplayMode::Terminal) { Some(RawMode::enable()?) } else { None };
    let running = pipeline.start(source).context("cannot start the pipeline threads")?;
    let handle = running.handle();
    if raw_mode.is_none() && !std::io::stdin().is_terminal() {
        spawn_stdin_commands(handle.clone());
    }
    let started = Instant::now();
    let mut sim_done_at: Option<Instant> = None;
    while !handle.is_stopping() {
        if term.load(Ordering::Acquire) {
            handle.stop();
            break;
        }
        if let Some(s) = &sim
            && s.device.is_done()
        {
            let since = *sim_done_at.get_or_insert_with(Instant::now);
            let snap = handle.snapshot();
            if snap.source.lines >= s.device.written() || since.elapsed() > Duration::from_secs(3) {
                handle.stop();
                break;
            }
        }
        if raw_mode.is_some() {
            if event::poll(Duration::from_millis(50)).unwrap_or(false)
                && let Ok(TermEvent::Key(k)) = event::read()
                && k.kind == KeyEventKind::Press
            {
                // raw mode delivers Ctrl-C as a key, not as SIGINT
                let ctrl = k.modifiers.contains(KeyModifiers::CONTROL);
                match k.code {
                    KeyCode::Char('c' | 'C') if ctrl => handle.stop(),
                    KeyCode::Char('c') => handle.request_recalibration(),
                    KeyCode::Char('r') => handle.reset_position(),
                    KeyCode::Char('q') | KeyCode::Esc => handle.stop(),
                    _ => {}
                }
            }
        } else {
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    let report = running.join();
    drop(raw_mode);
    let wall_s = started.elapsed().as_secs_f64();
    let outcome = sim.take().map(|s| (s.device.finish(), s.scenario, s.seed, s.rate_hz));
    let navigation = nav_slot.lock().ok().and_then(|g| g.clone());
    let mut summary = summarise(&opts, mode.name(), wall_s, &report, navigation, outcome.as_ref());
    summary.model = model;
    summary.mcap = mcap_slot.lock().ok().and_then(|mut g| g.take());
    summary.rerun = rerun_slot.lock().ok().and_then(|mut g| g.take());
    if let Some(p) = &opts.summary {
        let mut f = crate::outputs::OutFile::create(p)?;
        serde_json::to_writer_pretty(&mut f, &summary).with_context(|| crate::outputs::cannot_write(p))?;
        f.finish()?;
    }
    print_summary(&summary, &report);
    if let Some((o, ..)) = &outcome
        && let Some(e) = &o.error
    {
        eprintln!("simulated device: {e}");
    }
    if !summary.lossless_ok {
        eprintln!(
            "error: {} samples LOST by lossless sinks (recorder/trajectory) or a sink failed; see the queues above",
            summary.samples_lost
        );
        return Ok(ExitCode::from(EXIT_LOST));
    }
    Ok(ExitCode::SUCCESS)
}

fn summarise(
    opts: &LiveOptions,
    mode: &str,
    wall_s: f64,
    report: &Report<LiveStats>,
    navigation: Option<NavigationSummary>,
    sim: Option<&(SimOutcome, String, u64, f64)>,
) -> LiveSummary {
    let s = &report.snapshot;
    let src = &s.source;
    let sim = sim.map(|(o, scenario, seed, rate_hz)| {
        let est = navigation.as_ref().map(|n| n.final_position_m).unwrap_or_default();
        let d = [est[0] - o.truth_end_m.x, est[1] - o.truth_end_m.y, est[2] - o.truth_end_m.z];
        SimSummary {
            scenario: scenario.clone(),
            seed: *seed,
            rate_hz: *rate_hz,
            lines_sent: o.lines,
            truth_end_m: [o.truth_end_m.x, o.truth_end_m.y, o.truth_end_m.z],
            error_2d_m: d[0].hypot(d[1]),
            error_3d_m: (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(),
        }
    });
    LiveSummary {
        port: opts.port.path.clone(),
        baud: opts.port.baud,
        mode: mode.to_string(),
        model: None,
        wall_s,
        source: SourceCounters {
            bytes: src.bytes,
            lines: src.lines,
            samples: src.samples,
            lines_rejected: src.rejected.total(),
            rejected_by_reason: src.rejected.iter().map(|(r, n)| (r.to_string(), n)).collect(),
            connects: src.connects,
            losses: src.losses,
            failed_attempts: src.failed_attempts,
            down_s: src.down_s,
            gaps: src.gaps,
            longest_gap_s: src.longest_gap_s,
            duplicates: src.duplicates,
            rate_changes: src.rate_changes,
            clock_restarts: src.clock_restarts,
            device_rate_hz: src.device_rate_hz,
            sps: src.sps,
        },
        engine: EngineCounters::new(&s.engine, report.lookahead),
        queues: s
            .queues
            .iter()
            .map(|q| QueueCounters {
                name: q.name.clone(),
                policy: q.overflow.name().into(),
                capacity: q.capacity,
                pushed: q.pushed,
                dropped: q.dropped,
                lost: q.lost,
                waits: q.waits,
                high_water: q.high_water,
                error: q.error.clone(),
            })
            .collect(),
        latency_us: LatencyJson {
            count: s.latency.count,
            median: s.latency.median_us,
            p99: s.latency.p99_us,
            max: s.latency.max_us,
        },
        samples_lost: report.lost(),
        lossless_ok: report.lossless_ok(),
        navigation,
        sim,
        mcap: None,
        rerun: None,
    }
}

fn print_summary(s: &LiveSummary, report: &Report<LiveStats>) {
    let src = &s.source;
    outln!("== live summary: {}, mode {}, {:.1} s", display::port_text(&s.port, s.baud), s.mode, s.wall_s);
    outln!(
        "lines {}  samples {}  rejected {}  ({})",
        src.lines,
        src.samples,
        src.lines_rejected,
        report.snapshot.source.rejected
    );
    outln!(
        "device: connects {}  losses {}  failed attempts {}  down {:.1} s  gaps {} (longest {:.3} s)  duplicates {}  rate changes {}  rate {:.1} Hz",
        src.connects,
        src.losses,
        src.failed_attempts,
        src.down_s,
        src.gaps,
        src.longest_gap_s,
        src.duplicates,
        src.rate_changes,
        src.device_rate_hz
    );
    outln!(
        "engine: calibrations {}  gaps {}  duplicates {}  clock restarts {}  out of range {}  non-finite {}  lookahead {}  latency median {:.1} µs  p99 {:.1} µs  max {:.1} µs",
        s.engine.calibrations,
        s.engine.gaps,
        s.engine.duplicates,
        s.engine.clock_restarts,
        s.engine.rejected_out_of_range,
        s.engine.rejected_nonfinite,
        s.engine.lookahead,
        s.latency_us.median,
        s.latency_us.p99,
        s.latency_us.max
    );
    for q in &s.queues {
        outln!(
            "queue {:<10} {:<5} cap {:>5}  pushed {:>8}  dropped {:>6}  lost {:>6}  waits {:>6}  high-water {:>5}{}",
            q.name,
            q.policy,
            q.capacity,
            q.pushed,
            q.dropped,
            q.lost,
            q.waits,
            q.high_water,
            q.error.as_ref().map(|e| format!("  ERROR {e}")).unwrap_or_default()
        );
    }
    if let Some(n) = &s.navigation {
        outln!(
            "final position E {:.3} N {:.3} U {:.3} m; 2D path {:.2} m; start-to-end {:.3} m; still {:.1} %",
            n.final_position_m[0],
            n.final_position_m[1],
            n.final_position_m[2],
            n.path_length_2d_m,
            n.final_error_2d_m,
            100.0 * n.still_fraction
        );
    }
    if let Some(m) = &s.mcap {
        outln!("mcap: {} messages, {} bytes", m.total_messages, m.bytes);
    }
    if let Some(r) = &s.rerun {
        outln!(
            "rerun: {} inputs and {} outputs logged{}",
            r.inputs_logged,
            r.outputs_logged,
            if r.rrd_bytes > 0 { format!("; rrd {} bytes", r.rrd_bytes) } else { String::new() }
        );
    }
    if let Some(sim) = &s.sim {
        outln!(
            "simulated {} (seed {}, {:.0} Hz): {} lines sent; tracked end vs truth: 2D {:.3} m, 3D {:.3} m",
            sim.scenario,
            sim.seed,
            sim.rate_hz,
            sim.lines_sent,
            sim.error_2d_m,
            sim.error_3d_m
        );
    }
}
