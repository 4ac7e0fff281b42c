//! Sinks: where engine outputs go besides the trajectory CSV — the MCAP
//! logger ([`mcap`]) and the rerun viewer ([`rerun`], Cargo feature `rerun`).
//!
//! A sink is a plain value with `input(&Record)` and `output(&Output)` methods
//! ([`FrameSink`]); any command that runs the engine feeds it, never on the
//! engine's thread:
//! - `replay`: [`Background`] runs a sink on its own thread behind a bounded
//!   queue, so the engine thread only copies frames into a batch. A full queue
//!   [`Overflow::Drop`]s the frames and counts them for the viewer (it never
//!   slows the engine) and for the logger of a paced replay (`--speed`, which
//!   keeps time like a live run); the logger of a replay as fast as possible
//!   [`Overflow::Block`]s instead (there is no clock to keep, and the file
//!   stays complete); so does the rerun sink whenever it writes an `.rrd`
//!   file (`--rrd`), and only a viewer alone drops;
//! - `live`: each sink is a pipeline sink on its own thread
//!   (`crate::live::sinks::FrameSinkAdapter`) behind a dropping ring.
//!
//! [`Sinks`] is the set `replay` opens from its [`SinkArgs`] ([`OpenSinks`]
//! opens them without threads, for `live`):
//!
//! ```no_run
//! # fn demo(records: &[ins_serial::Record], engine: &mut ins_core::Engine) -> anyhow::Result<()> {
//! use ins_cli::sinks::{SinkArgs, SinkMeta, Sinks};
//! let args = SinkArgs { mcap: Some("run.mcap".into()), ..Default::default() };
//! let mut sinks = Sinks::open(&args, &SinkMeta::default(), false)?;
//! for r in records {
//!     sinks.input(r)?;
//!     if let Some(o) = engine.step(&r.sample) {
//!         sinks.output(&o)?;
//!     }
//! }
//! let report = sinks.finish()?; // drops, queue waits, file sizes
//! # Ok(()) }
//! ```

pub mod cdr;
pub mod json;
pub mod mcap;
#[cfg(feature = "rerun")]
pub mod rerun;

use anyhow::{Context, anyhow};
use ins_core::Output;
use ins_serial::Record;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TryRecvError, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// One item on a sink's queue.
#[derive(Debug, Clone, Copy)]
pub enum Frame {
    /// An input sample, when it arrives.
    Input(Record),
    /// An engine output (the look-ahead delay later).
    Output(Output),
}

/// A destination for inputs and outputs.
pub trait FrameSink: Send + 'static {
    /// What the sink reports when finished.
    type Report: Send + 'static;
    /// An input sample.
    fn input(&mut self, r: &Record) -> anyhow::Result<()>;
    /// An input sample that arrived at host time `host_ns` (a live run's
    /// monotonic clock): the MCAP logger stamps it with the wall clock.
    fn input_at(&mut self, r: &Record, host_ns: u64) -> anyhow::Result<()> {
        let _ = host_ns;
        self.input(r)
    }
    /// An engine output.
    fn output(&mut self, o: &Output) -> anyhow::Result<()>;
    /// Called when the queue ran empty (live input): flush what is batched.
    fn idle(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
    /// Flush and close.
    fn finish(self) -> anyhow::Result<Self::Report>;
}

/// What a [`Background`] sink does when its queue is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overflow {
    /// Wait (never lose a frame).
    Block,
    /// Drop the frames and count them (never slow the producer).
    Drop,
}

/// Queue settings of a [`Background`] sink.
#[derive(Debug, Clone, Copy)]
pub struct QueueOptions {
    /// Frames per batch handed to the thread.
    pub batch: usize,
    /// Batches the queue holds.
    pub capacity: usize,
    /// A partial batch is handed over after this long (live input);
    /// `Duration::MAX`: only full batches (a replay as fast as possible, which
    /// then reads no clock per frame).
    pub max_latency: Duration,
    /// Overflow policy.
    pub overflow: Overflow,
}

impl QueueOptions {
    /// The logger's queue: blocks when full.
    pub fn logger() -> Self {
        QueueOptions {
            batch: 256,
            capacity: 64,
            max_latency: Duration::from_millis(20),
            overflow: Overflow::Block,
        }
    }

    /// The viewer's queue: drops when full.
    pub fn viewer() -> Self {
        QueueOptions {
            batch: 256,
            capacity: 32,
            max_latency: Duration::from_millis(20),
            overflow: Overflow::Drop,
        }
    }
}

/// What a background sink did.
#[derive(Debug, Clone, Serialize)]
pub struct SinkReport<R> {
    /// Frames handed to the sink.
    pub frames: u64,
    /// Frames dropped because the queue was full ([`Overflow::Drop`]).
    pub dropped_frames: u64,
    /// Time the producer waited on a full queue ([`Overflow::Block`]), s.
    pub producer_wait_s: f64,
    /// Time the sink thread spent in the sink, s.
    pub sink_busy_s: f64,
    /// Time `finish` waited for the thread to drain the queue and close, s.
    pub drain_s: f64,
    /// The sink's own report.
    #[serde(flatten)]
    pub sink: R,
}

type ThreadResult<R> = anyhow::Result<(R, Duration)>;

/// A sink on its own thread behind a bounded queue.
pub struct Background<S: FrameSink> {
    name: &'static str,
    tx: Option<SyncSender<Vec<Frame>>>,
    /// Emptied batches coming back from the thread (no allocation, no fresh
    /// pages per batch on the producer's thread).
    recycled: Receiver<Vec<Frame>>,
    pending: Vec<Frame>,
    since: Option<Instant>,
    options: QueueOptions,
    frames: u64,
    dropped: u64,
    waited: Duration,
    handle: Option<JoinHandle<ThreadResult<S::Report>>>,
}

impl<S: FrameSink> Background<S> {
    /// Start the thread (named `name`) that owns `sink`.
    pub fn spawn(name: &'static str, sink: S, options: QueueOptions) -> anyhow::Result<Self> {
        let (tx, rx) = mpsc::sync_channel::<Vec<Frame>>(options.capacity.max(1));
        let (back, recycled) = mpsc::sync_channel::<Vec<Frame>>(options.capacity.max(1) + 2);
        let handle = std::thread::Builder::new()
            .name(format!("ins-{name}"))
            .spawn(move || run_sink(sink, rx, back))
            .with_context(|| format!("cannot start the {name} thread"))?;
        Ok(Background {
            name,
            tx: Some(tx),
            recycled,
            pending: Vec::with_capacity(options.batch),
            since: None,
            options,
            frames: 0,
            dropped: 0,
            waited: Duration::ZERO,
            handle: Some(handle),
        })
    }

    /// Queue an input.
    pub fn input(&mut self, r: &Record) -> anyhow::Result<()> {
        self.push(Frame::Input(*r))
    }

    /// Queue an output.
    pub fn output(&mut self, o: &Output) -> anyhow::Result<()> {
        self.push(Frame::Output(*o))
    }

    fn push(&mut self, f: Frame) -> anyhow::Result<()> {
        self.frames += 1;
        self.pending.push(f);
        // no clock read per frame when there is no latency to keep
        // (`Duration::MAX`: a replay as fast as possible)
        let max = self.options.max_latency;
        if self.pending.len() >= self.options.batch
            || (max < Duration::MAX && self.since.get_or_insert_with(Instant::now).elapsed() >= max)
        {
            self.hand_over(self.options.overflow)?;
        }
        Ok(())
    }

    fn hand_over(&mut self, overflow: Overflow) -> anyhow::Result<()> {
        self.since = None;
        if self.pending.is_empty() {
            return Ok(());
        }
        let next = self.recycled.try_recv().unwrap_or_else(|_| Vec::with_capacity(self.options.batch));
        let batch = std::mem::replace(&mut self.pending, next);
        let Some(tx) = &self.tx else { return Ok(()) };
        let n = batch.len() as u64;
        let stopped = match overflow {
            Overflow::Block => match tx.try_send(batch) {
                Ok(()) => false,
                Err(TrySendError::Full(batch)) => {
                    let t = Instant::now();
                    let r = tx.send(batch).is_err();
                    self.waited += t.elapsed();
                    r
                }
                Err(TrySendError::Disconnected(_)) => true,
            },
            Overflow::Drop => match tx.try_send(batch) {
                Ok(()) => false,
                Err(TrySendError::Full(_)) => {
                    self.dropped += n;
                    false
                }
                Err(TrySendError::Disconnected(_)) => true,
            },
        };
        if stopped {
            // the thread ended early: its error is the one to report
            self.tx = None;
            return Err(match self.join() {
                Err(e) => e,
                Ok(_) => anyhow!("the {} sink stopped", self.name),
            });
        }
        Ok(())
    }

    fn join(&mut self) -> ThreadResult<S::Report> {
        let name = self.name;
        match self.handle.take() {
            Some(h) => h.join().map_err(|_| anyhow!("the {name} sink thread panicked"))?,
            None => Err(anyhow!("the {name} sink already stopped")),
        }
    }

    /// Hand over what is pending (waiting if need be), close the queue, wait
    /// for the thread to finish the sink.
    pub fn finish(mut self) -> anyhow::Result<SinkReport<S::Report>> {
        let started = Instant::now();
        self.hand_over(Overflow::Block)?;
        self.tx = None;
        let (sink, busy) = self.join().with_context(|| format!("{} sink", self.name))?;
        Ok(SinkReport {
            frames: self.frames,
            dropped_frames: self.dropped,
            producer_wait_s: self.waited.as_secs_f64(),
            sink_busy_s: busy.as_secs_f64(),
            drain_s: started.elapsed().as_secs_f64(),
            sink,
        })
    }
}

fn run_sink<S: FrameSink>(
    mut sink: S,
    rx: Receiver<Vec<Frame>>,
    back: SyncSender<Vec<Frame>>,
) -> ThreadResult<S::Report> {
    let mut busy = Duration::ZERO;
    let mut batch = rx.recv().ok();
    while let Some(mut frames) = batch.take() {
        let t = Instant::now();
        for f in &frames {
            match f {
                Frame::Input(r) => sink.input(r)?,
                Frame::Output(o) => sink.output(o)?,
            }
        }
        busy += t.elapsed();
        frames.clear();
        let _ = back.try_send(frames);
        batch = match rx.try_recv() {
            Ok(b) => Some(b),
            Err(TryRecvError::Disconnected) => None,
            Err(TryRecvError::Empty) => {
                let t = Instant::now();
                sink.idle()?;
                busy += t.elapsed();
                loop {
                    match rx.recv_timeout(Duration::from_millis(500)) {
                        Ok(b) => break Some(b),
                        Err(RecvTimeoutError::Disconnected) => break None,
                        Err(RecvTimeoutError::Timeout) => sink.idle()?,
                    }
                }
            }
        };
    }
    let t = Instant::now();
    let report = sink.finish()?;
    busy += t.elapsed();
    Ok((report, busy))
}

/// What the sinks record about the run.
#[derive(Debug, Clone, Default)]
pub struct SinkMeta {
    /// The input (path or name).
    pub source: String,
    /// Its format.
    pub format: String,
    /// The engine mode.
    pub mode: String,
    /// How the MCAP logger makes log times (epoch times from `replay`'s start
    /// time, or `live`'s host clock).
    pub clock: mcap::LogClock,
}

/// Default rate of the visualization channels, Hz of sensor time
/// ([`SinkArgs::viz_rate`]).
pub const DEFAULT_VIZ_RATE_HZ: f64 = 50.0;

/// Sink options shared by `replay` and `live`.
#[derive(Debug, Clone, clap::Args)]
pub struct SinkArgs {
    /// Log inputs and outputs to an MCAP file (channels: docs/mcap.md).
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
    /// Stream to a rerun viewer: spawn one (or reuse the one listening on the
    /// default port), or connect to URL, e.g. rerun+http://127.0.0.1:9876/proxy.
    /// Needs the `rerun` Cargo feature.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "spawn")]
    pub rerun: Option<String>,
    /// Save a rerun recording (.rrd) without a viewer. Needs the `rerun` Cargo feature.
    #[arg(long, value_name = "FILE")]
    pub rrd: Option<PathBuf>,
    /// Rate of the visualization and derived channels, Hz of sensor time
    /// (0 = every sample): MCAP `/ins/attitude`, `/ins/navigation`,
    /// `/ins/state` (plus every change of its flags), `/ins/pose`, `/tf`; rerun
    /// `world/imu`, `world/heading`, the trajectory. The input channels, the
    /// calibrated IMU (`/imu`, `/imu/mag`) and the rerun time series keep every
    /// sample (docs/mcap.md, docs/rerun.md).
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_VIZ_RATE_HZ, value_parser = parse_rate)]
    pub viz_rate: f64,
    /// Chunk compression of the MCAP file: lz4 (fast, the default), zstd
    /// (level 1: about a quarter smaller, slower) or none (the fastest,
    /// files about twice as large).
    #[arg(long, value_name = "CODEC", value_enum, default_value_t = McapCompression::Lz4)]
    pub mcap_compression: McapCompression,
}

/// `--mcap-compression`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum McapCompression {
    /// LZ4 frames.
    Lz4,
    /// zstd level 1.
    Zstd,
    /// Uncompressed chunks.
    None,
}

impl From<McapCompression> for mcap::Compression {
    fn from(c: McapCompression) -> Self {
        match c {
            McapCompression::Lz4 => mcap::Compression::Lz4,
            McapCompression::Zstd => mcap::Compression::Zstd(1),
            McapCompression::None => mcap::Compression::None,
        }
    }
}

impl Default for SinkArgs {
    fn default() -> Self {
        SinkArgs {
            mcap: None,
            rerun: None,
            rrd: None,
            viz_rate: DEFAULT_VIZ_RATE_HZ,
            mcap_compression: McapCompression::Lz4,
        }
    }
}

fn parse_rate(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        _ => Err(format!("{s:?} is not a rate in Hz (a number >= 0; 0 = every sample)")),
    }
}

/// Picks the outputs a rate-limited channel gets: the first one, then the
/// first one at or after each multiple of the period (on a grid of sensor
/// time, so 50 Hz over 400 Hz input is 50 messages per second on average, not
/// one every 8 samples); a time that goes backwards starts the grid anew.
/// Rate 0: every output.
#[derive(Debug, Clone, Copy)]
pub struct RateLimiter {
    period_s: f64,
    next_s: f64,
    last_s: f64,
}

impl RateLimiter {
    /// A limiter for `rate_hz` (0 or less: no limit).
    pub fn new(rate_hz: f64) -> Self {
        let period_s = if rate_hz > 0.0 { 1.0 / rate_hz } else { 0.0 };
        RateLimiter { period_s, next_s: f64::NEG_INFINITY, last_s: f64::NEG_INFINITY }
    }

    /// True when the output at sensor time `t` goes out.
    pub fn take(&mut self, t: f64) -> bool {
        if self.period_s <= 0.0 {
            return true;
        }
        let back = t < self.last_s;
        self.last_s = t;
        if !(back || t >= self.next_s || t.is_nan()) {
            return false;
        }
        self.next_s += self.period_s;
        if back || self.next_s <= t || !self.next_s.is_finite() {
            self.next_s = t + self.period_s;
        }
        true
    }
}

/// Counters of the rerun sink.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RerunStats {
    /// Where it went (`spawn`, a URL, a file).
    pub targets: Vec<String>,
    /// Output frames logged.
    pub outputs_logged: u64,
    /// Input frames logged.
    pub inputs_logged: u64,
    /// Rows of the rate-limited entities (`world/imu`, `world/heading`, the
    /// trajectory points) logged.
    pub viz_logged: u64,
    /// Step events logged (`plots/step_length` rows, `world/steps` points).
    pub steps_logged: u64,
    /// Column batches sent.
    pub batches: u64,
    /// `.rrd` file size, bytes (0 without a file).
    pub rrd_bytes: u64,
}

/// The sinks of one run.
#[derive(Default)]
pub struct Sinks {
    mcap: Option<Background<mcap::McapFileSink>>,
    #[cfg(feature = "rerun")]
    rerun: Option<Background<rerun::RerunSink>>,
}

/// The sinks part of a run summary.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SinksReport {
    /// The MCAP logger.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mcap: Option<SinkReport<mcap::McapStats>>,
    /// The rerun sink.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rerun: Option<SinkReport<RerunStats>>,
}

/// The sinks `args` asks for, opened (files created, viewer connected) but
/// not started: for a caller that runs each on a thread of its own (`live`).
#[derive(Default)]
pub struct OpenSinks {
    /// The MCAP logger.
    pub mcap: Option<mcap::McapFileSink>,
    /// The rerun sink.
    #[cfg(feature = "rerun")]
    pub rerun: Option<rerun::RerunSink>,
}

impl OpenSinks {
    /// Open every sink `args` asks for.
    pub fn open(args: &SinkArgs, meta: &SinkMeta) -> anyhow::Result<OpenSinks> {
        let mut sinks = OpenSinks::default();
        if let Some(path) = &args.mcap {
            let options = mcap::McapOptions {
                viz_rate_hz: args.viz_rate,
                compression: args.mcap_compression.into(),
                clock: meta.clock,
                ..Default::default()
            };
            sinks.mcap = Some(mcap::McapFileSink::create(path, meta, options)?);
        }
        if args.rerun.is_some() || args.rrd.is_some() {
            sinks.open_rerun(args, meta)?;
        }
        Ok(sinks)
    }

    #[cfg(feature = "rerun")]
    fn open_rerun(&mut self, args: &SinkArgs, meta: &SinkMeta) -> anyhow::Result<()> {
        self.rerun =
            Some(rerun::RerunSink::open(args.rerun.as_deref(), args.rrd.as_deref(), meta, args.viz_rate)?);
        Ok(())
    }

    #[cfg(not(feature = "rerun"))]
    fn open_rerun(&mut self, _args: &SinkArgs, _meta: &SinkMeta) -> anyhow::Result<()> {
        Err(anyhow!(
            "--rerun and --rrd need the rerun viewer sink, which this ins-cli was built without; \
             rebuild with `cargo build --release -p ins-cli --features rerun`"
        ))
    }
}

impl Sinks {
    /// Open every sink `args` asks for, each on its own thread. The MCAP
    /// logger's queue blocks when full (the file is complete; a paced replay
    /// falls behind its clock rather than lose a sample, as `live`'s lossless
    /// rings do); the viewer's always drops.
    pub fn open(args: &SinkArgs, meta: &SinkMeta, paced: bool) -> anyhow::Result<Sinks> {
        let open = OpenSinks::open(args, meta)?;
        let mut sinks = Sinks::default();
        // paced: hand partial batches over within their latency; as fast as
        // possible: full batches only (the run is over in a fraction of a second)
        let latency = |mut q: QueueOptions| {
            if !paced {
                q.max_latency = Duration::MAX;
            }
            q
        };
        if let Some(sink) = open.mcap {
            sinks.mcap = Some(Background::spawn("mcap", sink, latency(QueueOptions::logger()))?);
        }
        // a saved .rrd must hold every frame: with --rrd the queue blocks (the
        // engine waits for the file, even when paced); a viewer alone drops
        // and counts what it drops
        #[cfg(feature = "rerun")]
        if let Some(sink) = open.rerun {
            let mut q = latency(QueueOptions::viewer());
            if args.rrd.is_some() {
                q.overflow = Overflow::Block;
            }
            sinks.rerun = Some(Background::spawn("rerun", sink, q)?);
        }
        Ok(sinks)
    }

    /// True when no sink is open.
    pub fn is_empty(&self) -> bool {
        #[cfg(feature = "rerun")]
        if self.rerun.is_some() {
            return false;
        }
        self.mcap.is_none()
    }

    /// An input sample.
    pub fn input(&mut self, r: &Record) -> anyhow::Result<()> {
        if let Some(s) = self.mcap.as_mut() {
            s.input(r)?;
        }
        #[cfg(feature = "rerun")]
        if let Some(s) = self.rerun.as_mut() {
            s.input(r)?;
        }
        Ok(())
    }

    /// An engine output.
    pub fn output(&mut self, o: &Output) -> anyhow::Result<()> {
        if let Some(s) = self.mcap.as_mut() {
            s.output(o)?;
        }
        #[cfg(feature = "rerun")]
        if let Some(s) = self.rerun.as_mut() {
            s.output(o)?;
        }
        Ok(())
    }

    /// Finish every sink (each one even if another fails; the first error is returned).
    pub fn finish(self) -> anyhow::Result<SinksReport> {
        let mut report = SinksReport::default();
        let mut first_err = None;
        if let Some(s) = self.mcap {
            match s.finish() {
                Ok(r) => report.mcap = Some(r),
                Err(e) => first_err = Some(e),
            }
        }
        #[cfg(feature = "rerun")]
        if let Some(s) = self.rerun {
            match s.finish() {
                Ok(r) => report.rerun = Some(r),
                Err(e) => {
                    first_err.get_or_insert(e);
                }
            }
        }
        match first_err {
            Some(e) => Err(e),
            None => Ok(report),
        }
    }
}

impl FrameSink for mcap::McapFileSink {
    type Report = mcap::McapStats;

    fn input(&mut self, r: &Record) -> anyhow::Result<()> {
        Ok(mcap::McapFileSink::input(self, r)?)
    }

    fn input_at(&mut self, r: &Record, host_ns: u64) -> anyhow::Result<()> {
        Ok(mcap::McapFileSink::input_at(self, r, host_ns)?)
    }

    fn output(&mut self, o: &Output) -> anyhow::Result<()> {
        Ok(mcap::McapFileSink::output(self, o)?)
    }

    fn idle(&mut self) -> anyhow::Result<()> {
        Ok(mcap::McapFileSink::idle(self)?)
    }

    fn finish(self) -> anyhow::Result<mcap::McapStats> {
        Ok(self.close()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts what reaches it; sleeps per output to be slower than the producer.
    struct Slow {
        delay: Duration,
        seen: u64,
    }

    impl FrameSink for Slow {
        type Report = u64;
        fn input(&mut self, _: &Record) -> anyhow::Result<()> {
            Ok(())
        }
        fn output(&mut self, _: &Output) -> anyhow::Result<()> {
            std::thread::sleep(self.delay);
            self.seen += 1;
            Ok(())
        }
        fn finish(self) -> anyhow::Result<u64> {
            Ok(self.seen)
        }
    }

    fn output() -> Output {
        let mut e = ins_core::Engine::new(ins_core::Config::default()).unwrap();
        let s = ins_core::Sample { acc_g: nalgebra::Vector3::new(0.0, 0.0, 1.0), ..Default::default() };
        loop {
            if let Some(o) = e.step(&s) {
                return o;
            }
        }
    }

    #[test]
    fn rate_limiter_keeps_a_grid_of_sensor_time() {
        // 400 Hz input, 50 Hz out: 50 per second on average, the first always
        let mut r = RateLimiter::new(50.0);
        let taken: Vec<usize> = (0..4000).filter(|&k| r.take(k as f64 / 400.0)).collect();
        assert_eq!(taken.len(), 500);
        assert_eq!(&taken[..3], &[0, 8, 16]);
        // 86 Hz input: every 20 ms slot has a sample, so still 50 per second
        let mut r = RateLimiter::new(50.0);
        let n = (0..860).filter(|&k| r.take(k as f64 / 86.0)).count();
        assert!((499..=501).contains(&n), "{n}");
        // a gap does not cause a burst afterwards; time going back restarts
        let mut r = RateLimiter::new(10.0);
        assert!(r.take(0.0) && !r.take(0.05) && r.take(5.0) && !r.take(5.01) && !r.take(5.099));
        assert!(r.take(5.1) && r.take(1.0) && !r.take(1.05) && r.take(1.1));
        // rate 0: everything
        let mut r = RateLimiter::new(0.0);
        assert!((0..100).all(|k| r.take(k as f64 * 1e-4)));
    }

    #[test]
    fn viz_rate_parses_and_refuses_nonsense() {
        assert_eq!(parse_rate("0"), Ok(0.0));
        assert_eq!(parse_rate("60"), Ok(60.0));
        assert!(parse_rate("-1").is_err() && parse_rate("inf").is_err() && parse_rate("x").is_err());
    }

    #[test]
    fn dropping_queue_counts_what_it_drops_and_never_waits() {
        let o = output();
        let opts = QueueOptions {
            batch: 8,
            capacity: 2,
            max_latency: Duration::from_secs(10),
            overflow: Overflow::Drop,
        };
        let mut bg =
            Background::spawn("slow", Slow { delay: Duration::from_millis(1), seen: 0 }, opts).unwrap();
        let t = Instant::now();
        for _ in 0..2000 {
            bg.output(&o).unwrap();
        }
        let producer = t.elapsed();
        let r = bg.finish().unwrap();
        assert_eq!(r.frames, 2000);
        assert!(r.dropped_frames > 0, "a 1 ms/frame sink cannot keep up");
        assert_eq!(r.sink + r.dropped_frames, 2000, "every frame is seen or counted");
        assert_eq!(r.producer_wait_s, 0.0);
        assert!(producer < Duration::from_millis(500), "the producer never waits: {producer:?}");
    }

    #[test]
    fn blocking_queue_loses_nothing() {
        let o = output();
        let opts = QueueOptions {
            batch: 8,
            capacity: 2,
            max_latency: Duration::from_secs(10),
            overflow: Overflow::Block,
        };
        let mut bg =
            Background::spawn("slow", Slow { delay: Duration::from_micros(50), seen: 0 }, opts).unwrap();
        for _ in 0..500 {
            bg.output(&o).unwrap();
        }
        let r = bg.finish().unwrap();
        assert_eq!((r.sink, r.dropped_frames), (500, 0));
        assert!(r.producer_wait_s > 0.0, "a full queue made the producer wait");
    }

    /// A sink that fails: the producer gets its error, not a hang.
    struct Failing;

    impl FrameSink for Failing {
        type Report = ();
        fn input(&mut self, _: &Record) -> anyhow::Result<()> {
            Ok(())
        }
        fn output(&mut self, _: &Output) -> anyhow::Result<()> {
            Err(anyhow!("disk full"))
        }
        fn finish(self) -> anyhow::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_failing_sink_reports_its_error() {
        let o = output();
        let opts =
            QueueOptions { batch: 1, capacity: 1, max_latency: Duration::ZERO, overflow: Overflow::Block };
        let mut bg = Background::spawn("failing", Failing, opts).unwrap();
        let mut err = None;
        for _ in 0..100 {
            if let Err(e) = bg.output(&o) {
                err = Some(e);
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        let e = match err {
            Some(e) => e,
            None => bg.finish().unwrap_err(),
        };
        assert!(format!("{e:#}").contains("disk full"), "{e:#}");
    }
}
