//! The live pipeline: a reader thread, the engine thread and one thread per
//! sink, joined by bounded lock-free single-producer single-consumer rings
//! ([`rtrb`]).
//!
//! ```text
//! Source::poll ──input ring──▶ Engine::step ──ring per sink──▶ Sink::consume
//!  (reader thread)              (engine thread)                 (one thread each)
//! ```
//!
//! This module is pure orchestration: it knows nothing of ports, files or
//! terminals. The caller brings a [`Source`] (in `ins-serial`: a serial port
//! that reconnects) and [`Sink`]s (recorder, trajectory writer, display).
//!
//! # Overflow policies
//!
//! Every ring is bounded; what happens when one is full is stated per ring:
//!
//! - [`Overflow::Block`] (the input ring, recorders, loggers): the producer
//!   waits for room, up to `max_wait`. Back-pressure travels upstream (the
//!   engine waits for the recorder, the reader waits for the engine, the port's
//!   kernel buffer and finally the device wait for the reader). If the wait
//!   times out, or the consumer has failed, the item is counted as **lost**
//!   ([`QueueReport::lost`]); a lossless ring that lost anything makes
//!   [`Report::lossless_ok`] false, which front ends report loudly.
//! - [`Overflow::Drop`] (displays, viewers): a full ring drops the new item and
//!   counts it ([`QueueReport::dropped`]); the engine never waits.
//!
//! # Counters
//!
//! Every ring counts items pushed, dropped, lost, times the producer had to
//! wait, and its high-water mark. Those, the source's own statistics (for a
//! serial port: lines rejected by reason, reconnects, SPS, ...), the engine's
//! [`EngineStats`] and the arrival-to-output latency are readable at any time
//! through [`Handle::snapshot`] and come back in the final [`Report`].
//!
//! # The engine thread
//!
//! The engine stays single-threaded and allocation-free per sample: items are
//! moved through preallocated rings, [`Output`] is `Copy`, and statistics are
//! published with `try_lock` at most every [`PUBLISH_INTERVAL`], so the
//! engine never waits on a reader of them.
//!
//! # Shutdown
//!
//! [`Handle::stop`] (or the source ending) stops the reader; the engine drains
//! the input ring, then the look-ahead delay ([`Engine::finish`]); each sink
//! drains its ring and is [`Sink::finish`]ed (files flushed). [`Running::join`]
//! returns the [`Report`].

mod latency;
#[cfg(test)]
mod tests;

pub use latency::{LatencyHistogram, LatencySummary};

use crate::engine::{Engine, EngineStats};
use crate::types::{Output, Sample};
use rtrb::{Consumer, Producer, PushError, RingBuffer};
use std::io;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How often the reader and the engine publish their statistics.
pub const PUBLISH_INTERVAL: Duration = Duration::from_millis(100);

/// How long an idle thread sleeps before it looks at the stop flags again
/// (new items wake it at once).
const IDLE_PARK: Duration = Duration::from_millis(20);

/// A monotonic clock shared by the source and the pipeline: nanoseconds since
/// the start of the run. Arrival times, latencies and recorded host times all
/// use it.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    origin: Instant,
}

impl Clock {
    /// A clock starting now.
    pub fn start() -> Clock {
        Clock { origin: Instant::now() }
    }

    /// Nanoseconds since the start.
    pub fn now_ns(&self) -> u64 {
        u64::try_from(self.origin.elapsed().as_nanos()).unwrap_or(u64::MAX)
    }

    /// The instant of the start.
    pub fn origin(&self) -> Instant {
        self.origin
    }
}

/// One item from the source to the engine thread. `M` is the source's
/// description of it (for a serial port: the raw line and its host time),
/// passed on to the sinks that want inputs (a recorder).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input<M> {
    /// A sample for [`Engine::step`].
    Sample {
        /// The sample.
        sample: Sample,
        /// When its bytes arrived, [`Clock`] nanoseconds.
        received_ns: u64,
        /// The source's description.
        meta: M,
    },
    /// The stream was interrupted (device lost): the engine is told with
    /// [`Engine::mark_gap`] before the next sample.
    Gap {
        /// The source's description.
        meta: M,
    },
    /// Anything else the sinks may want (a rejected line, a reconnect).
    Other {
        /// The source's description.
        meta: M,
    },
}

/// A command from the user, applied by the engine thread between two samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// [`Engine::request_recalibration`].
    Recalibrate,
    /// [`Engine::reset_position`].
    ResetPosition,
}

impl Command {
    /// Stable name (`recalibrate`, `reset_position`), as written in recordings.
    pub fn name(self) -> &'static str {
        match self {
            Command::Recalibrate => "recalibrate",
            Command::ResetPosition => "reset_position",
        }
    }
}

/// What a sink receives, in stream order.
// Events are moved through preallocated rings; boxing the large variant would
// allocate once per sample, which the engine thread must not do.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event<M> {
    /// An input as the source gave it (for sinks that want [`Wants::Inputs`]).
    Input(M),
    /// A command applied before the next input (for sinks that want inputs,
    /// so that a recording can replay it at the same place).
    Command {
        /// The command.
        command: Command,
        /// When it was applied, [`Clock`] nanoseconds.
        at_ns: u64,
    },
    /// An engine output (for sinks that want [`Wants::Outputs`]).
    Output {
        /// The output.
        output: Output,
        /// Arrival time of the sample whose step produced it, ns.
        received_ns: u64,
        /// When the engine produced it, ns.
        emitted_ns: u64,
    },
}

/// Which events a sink receives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wants {
    /// Inputs and commands.
    Inputs,
    /// Engine outputs.
    Outputs,
    /// Everything.
    All,
}

impl Wants {
    fn inputs(self) -> bool {
        matches!(self, Wants::Inputs | Wants::All)
    }
    fn outputs(self) -> bool {
        matches!(self, Wants::Outputs | Wants::All)
    }
}

/// What a full ring does to a new item.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overflow {
    /// Lossless: wait for room up to `max_wait`, then count the item as lost.
    Block {
        /// Longest wait for one item.
        max_wait: Duration,
    },
    /// Lossy: drop the new item and count it.
    Drop,
}

impl Overflow {
    /// The lossless policy with a 5 s bound.
    pub const LOSSLESS: Overflow = Overflow::Block { max_wait: Duration::from_secs(5) };

    /// `block` or `drop`.
    pub fn name(self) -> &'static str {
        match self {
            Overflow::Block { .. } => "block",
            Overflow::Drop => "drop",
        }
    }
}

/// How a sink thread is woken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// Unparked on every item (lowest latency).
    Immediate,
    /// Polls its ring at this period (cheaper for file writers).
    Every(Duration),
}

/// How one sink is connected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SinkSpec {
    /// Name in counters and reports.
    pub name: String,
    /// Ring capacity, items.
    pub capacity: usize,
    /// Overflow policy.
    pub overflow: Overflow,
    /// Which events it receives.
    pub wants: Wants,
    /// How its thread is woken.
    pub wake: Wake,
    /// Period of [`Sink::tick`] calls, if any.
    pub tick: Option<Duration>,
}

impl SinkSpec {
    /// A lossless logger of outputs: 4096 items, blocks up to 5 s, polled every 10 ms.
    pub fn logger(name: impl Into<String>, wants: Wants) -> SinkSpec {
        SinkSpec {
            name: name.into(),
            capacity: 4096,
            overflow: Overflow::LOSSLESS,
            wants,
            wake: Wake::Every(Duration::from_millis(10)),
            tick: Some(Duration::from_secs(1)),
        }
    }

    /// A display that may drop: 1024 outputs, ticked every `refresh`.
    pub fn display(name: impl Into<String>, refresh: Duration) -> SinkSpec {
        SinkSpec {
            name: name.into(),
            capacity: 1024,
            overflow: Overflow::Drop,
            wants: Wants::Outputs,
            wake: Wake::Every(Duration::from_millis(20)),
            tick: Some(refresh),
        }
    }
}

/// A consumer of events, run on its own thread.
pub trait Sink<M, St>: Send {
    /// One event, in stream order.
    fn consume(&mut self, event: &Event<M>) -> io::Result<()>;

    /// Called every [`SinkSpec::tick`] with the current counters (a display
    /// redraws, a file writer flushes).
    fn tick(&mut self, _snapshot: &Snapshot<St>) -> io::Result<()> {
        Ok(())
    }

    /// The stream ended: flush. Called once, after the last event, with the
    /// final counters of the source and the engine.
    fn finish(&mut self, _snapshot: &Snapshot<St>) -> io::Result<()> {
        Ok(())
    }
}

/// Whether the source goes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Poll again.
    Continue,
    /// The source is exhausted: shut down.
    End,
}

/// Where the inputs come from; polled on the reader thread.
pub trait Source: Send {
    /// The source's description of each input (copied to every sink that wants inputs).
    type Meta: Clone + Send + 'static;
    /// The source's counters.
    type Stats: Clone + Send + Default + 'static;

    /// Wait up to about `timeout` for data and hand every resulting input to `emit`.
    fn poll(&mut self, timeout: Duration, emit: &mut dyn FnMut(Input<Self::Meta>)) -> Flow;

    /// Counters so far.
    fn stats(&self) -> Self::Stats;
}

/// Sizes of the input ring.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PipelineConfig {
    /// Input ring capacity, items.
    pub input_capacity: usize,
    /// Input ring policy (lossless by default: the reader waits for the engine).
    pub input_overflow: Overflow,
    /// Longest time the source may wait for data in one poll.
    pub poll_timeout: Duration,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        PipelineConfig {
            input_capacity: 4096,
            input_overflow: Overflow::LOSSLESS,
            poll_timeout: Duration::from_millis(50),
        }
    }
}

/// Live counters of one ring.
#[derive(Debug, Default)]
struct QueueCounters {
    pushed: AtomicU64,
    dropped: AtomicU64,
    lost: AtomicU64,
    waits: AtomicU64,
    wait_ns: AtomicU64,
    high_water: AtomicU64,
    consumed: AtomicU64,
    /// The consumer failed or ended: producers stop waiting for it.
    closed: AtomicBool,
}

/// Counters of one ring, as reported.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueueReport {
    /// `input` or the sink's name.
    pub name: String,
    /// Capacity, items.
    pub capacity: usize,
    /// Policy.
    pub overflow: Overflow,
    /// Items accepted into the ring.
    pub pushed: u64,
    /// Items dropped by a [`Overflow::Drop`] ring.
    pub dropped: u64,
    /// Items a [`Overflow::Block`] ring could not take in time (or after its consumer failed).
    pub lost: u64,
    /// Times the producer found the ring full and waited.
    pub waits: u64,
    /// Total waiting, ns.
    pub wait_ns: u64,
    /// Most items ever waiting in the ring.
    pub high_water: u64,
    /// Items the consumer took.
    pub consumed: u64,
    /// The sink's error, if it failed.
    pub error: Option<String>,
}

impl QueueReport {
    /// True when this ring is lossless and lost an item.
    pub fn lost_data(&self) -> bool {
        self.lost > 0
    }
}

/// Everything countable, at one moment.
#[derive(Debug, Clone)]
pub struct Snapshot<St> {
    /// The source's counters (published every [`PUBLISH_INTERVAL`]).
    pub source: St,
    /// The engine's counters (published every [`PUBLISH_INTERVAL`]).
    pub engine: EngineStats,
    /// The input ring, then one ring per sink.
    pub queues: Vec<QueueReport>,
    /// Sample arrival to engine output.
    pub latency: LatencySummary,
    /// Time since the start, s.
    pub elapsed_s: f64,
    /// A stop was requested.
    pub stopping: bool,
}

/// The final report of a run.
#[derive(Debug, Clone)]
pub struct Report<St> {
    /// Final counters.
    pub snapshot: Snapshot<St>,
    /// Look-ahead delay of the engine, samples.
    pub lookahead: usize,
    /// Threads that panicked (by name).
    pub panicked: Vec<String>,
}

impl<St> Report<St> {
    /// True when no lossless ring lost anything, no sink failed and no thread panicked.
    pub fn lossless_ok(&self) -> bool {
        self.panicked.is_empty()
            && self
                .snapshot
                .queues
                .iter()
                .all(|q| q.error.is_none() && !(matches!(q.overflow, Overflow::Block { .. }) && q.lost > 0))
    }

    /// Items lost by lossless rings.
    pub fn lost(&self) -> u64 {
        self.snapshot
            .queues
            .iter()
            .filter(|q| matches!(q.overflow, Overflow::Block { .. }))
            .map(|q| q.lost)
            .sum()
    }
}

struct QueueMeta {
    name: String,
    capacity: usize,
    overflow: Overflow,
    counters: QueueCounters,
    error: Mutex<Option<String>>,
}

struct Shared<St> {
    clock: Clock,
    stop: AtomicBool,
    recalibrate: AtomicBool,
    reset_position: AtomicBool,
    finished: AtomicBool,
    queues: Vec<QueueMeta>,
    source: Mutex<St>,
    engine: Mutex<EngineStats>,
    latency: Mutex<LatencySummary>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl<St: Clone> Shared<St> {
    fn snapshot(&self) -> Snapshot<St> {
        Snapshot {
            source: lock(&self.source).clone(),
            engine: *lock(&self.engine),
            queues: self
                .queues
                .iter()
                .map(|q| {
                    let c = &q.counters;
                    QueueReport {
                        name: q.name.clone(),
                        capacity: q.capacity,
                        overflow: q.overflow,
                        pushed: c.pushed.load(Ordering::Relaxed),
                        dropped: c.dropped.load(Ordering::Relaxed),
                        lost: c.lost.load(Ordering::Relaxed),
                        waits: c.waits.load(Ordering::Relaxed),
                        wait_ns: c.wait_ns.load(Ordering::Relaxed),
                        high_water: c.high_water.load(Ordering::Relaxed),
                        consumed: c.consumed.load(Ordering::Relaxed),
                        error: lock(&q.error).clone(),
                    }
                })
                .collect(),
            latency: *lock(&self.latency),
            elapsed_s: self.clock.now_ns() as f64 * 1e-9,
            stopping: self.stop.load(Ordering::Relaxed),
        }
    }
}

/// Control and counters of a running pipeline; cheap to clone, usable from
/// any thread (key handlers, signal handlers' pollers, displays).
pub struct Handle<St> {
    shared: Arc<Shared<St>>,
}

impl<St> Clone for Handle<St> {
    fn clone(&self) -> Self {
        Handle { shared: Arc::clone(&self.shared) }
    }
}

impl<St: Clone> Handle<St> {
    /// Ask for a clean shutdown (idempotent).
    pub fn stop(&self) {
        self.shared.stop.store(true, Ordering::Release);
    }

    /// True once a stop was requested.
    pub fn is_stopping(&self) -> bool {
        self.shared.stop.load(Ordering::Acquire)
    }

    /// True once every thread has finished.
    pub fn is_finished(&self) -> bool {
        self.shared.finished.load(Ordering::Acquire)
    }

    /// Ask for a new start-up calibration before the next sample.
    pub fn request_recalibration(&self) {
        self.shared.recalibrate.store(true, Ordering::Release);
    }

    /// Ask for a position reset before the next sample.
    pub fn reset_position(&self) {
        self.shared.reset_position.store(true, Ordering::Release);
    }

    /// Every counter, now.
    pub fn snapshot(&self) -> Snapshot<St> {
        self.shared.snapshot()
    }

    /// The run's clock.
    pub fn clock(&self) -> Clock {
        self.shared.clock
    }
}

/// The producer end of one ring, with its policy and counters.
struct Tx<T> {
    producer: Producer<T>,
    index: usize,
    overflow: Overflow,
    wake: Option<Thread>,
    capacity: usize,
    high_water: usize,
}

impl<T> Tx<T> {
    /// Push by the ring's policy; returns false when the item was dropped or lost.
    fn send<St>(&mut self, shared: &Shared<St>, mut item: T) -> bool {
        let c = &shared.queues[self.index].counters;
        let mut waited: Option<Instant> = None;
        let mut pause = Duration::from_micros(20);
        loop {
            match self.producer.push(item) {
                Ok(()) => {
                    c.pushed.fetch_add(1, Ordering::Relaxed);
                    let used = self.capacity - self.producer.slots();
                    if used > self.high_water {
                        self.high_water = used;
                        c.high_water.store(used as u64, Ordering::Relaxed);
                    }
                    if let Some(since) = waited {
                        let ns = u64::try_from(since.elapsed().as_nanos()).unwrap_or(u64::MAX);
                        c.wait_ns.fetch_add(ns, Ordering::Relaxed);
                    }
                    if let Some(t) = &self.wake {
                        t.unpark();
                    }
                    return true;
                }
                Err(PushError::Full(back)) => {
                    item = back;
                    match self.overflow {
                        Overflow::Drop => {
                            c.dropped.fetch_add(1, Ordering::Relaxed);
                            return false;
                        }
                        Overflow::Block { max_wait } => {
                            let since = *waited.get_or_insert_with(|| {
                                c.waits.fetch_add(1, Ordering::Relaxed);
                                Instant::now()
                            });
                            if c.closed.load(Ordering::Acquire)
                                || self.producer.is_abandoned()
                                || since.elapsed() >= max_wait
                            {
                                c.lost.fetch_add(1, Ordering::Relaxed);
                                let ns = u64::try_from(since.elapsed().as_nanos()).unwrap_or(u64::MAX);
                                c.wait_ns.fetch_add(ns, Ordering::Relaxed);
                                return false;
                            }
                            if let Some(t) = &self.wake {
                                t.unpark();
                            }
                            thread::sleep(pause);
                            pause = (pause * 2).min(Duration::from_millis(1));
                        }
                    }
                }
            }
        }
    }
}

/// A sink with its connection.
struct SinkSlot<M, St> {
    spec: SinkSpec,
    sink: Box<dyn Sink<M, St>>,
}

/// A pipeline being assembled: the engine, then the sinks, then
/// [`Pipeline::start`] with the source.
pub struct Pipeline<M, St> {
    clock: Clock,
    config: PipelineConfig,
    engine: Engine,
    sinks: Vec<SinkSlot<M, St>>,
}

/// A started pipeline.
pub struct Running<St> {
    handle: Handle<St>,
    threads: Vec<(String, JoinHandle<()>)>,
    engine_thread: Option<JoinHandle<usize>>,
}

impl<M: Clone + Send + 'static, St: Clone + Send + Default + 'static> Pipeline<M, St> {
    /// A pipeline around `engine`, timed by `clock` (give the source the same clock).
    pub fn new(clock: Clock, config: PipelineConfig, engine: Engine) -> Self {
        Pipeline { clock, config, engine, sinks: Vec::new() }
    }

    /// Add a sink.
    pub fn sink(mut self, spec: SinkSpec, sink: Box<dyn Sink<M, St>>) -> Self {
        self.sinks.push(SinkSlot { spec, sink });
        self
    }

    /// Spawn the threads and start reading.
    pub fn start<S>(self, source: S) -> io::Result<Running<St>>
    where
        S: Source<Meta = M, Stats = St> + 'static,
    {
        let Pipeline { clock, config, engine, sinks } = self;
        let mut queues = vec![QueueMeta {
            name: "input".into(),
            capacity: config.input_capacity.max(1),
            overflow: config.input_overflow,
            counters: QueueCounters::default(),
            error: Mutex::new(None),
        }];
        for s in &sinks {
            queues.push(QueueMeta {
                name: s.spec.name.clone(),
                capacity: s.spec.capacity.max(1),
                overflow: s.spec.overflow,
                counters: QueueCounters::default(),
                error: Mutex::new(None),
            });
        }
        let shared = Arc::new(Shared {
            clock,
            stop: AtomicBool::new(false),
            recalibrate: AtomicBool::new(false),
            reset_position: AtomicBool::new(false),
            finished: AtomicBool::new(false),
            queues,
            source: Mutex::new(source.stats()),
            engine: Mutex::new(engine.stats()),
            latency: Mutex::new(LatencySummary::default()),
        });
        let reader_done = Arc::new(AtomicBool::new(false));
        let engine_done = Arc::new(AtomicBool::new(false));
        let mut threads = Vec::new();

        // sink threads first, so the engine can wake them
        let mut txs = Vec::new();
        for (i, slot) in sinks.into_iter().enumerate() {
            let (producer, consumer) = RingBuffer::<Event<M>>::new(slot.spec.capacity.max(1));
            let shared2 = Arc::clone(&shared);
            let done = Arc::clone(&engine_done);
            let name = slot.spec.name.clone();
            let wants = slot.spec.wants;
            let wake_immediately = slot.spec.wake == Wake::Immediate;
            let cap = slot.spec.capacity.max(1);
            let overflow = slot.spec.overflow;
            let h = thread::Builder::new()
                .name(format!("sink-{name}"))
                .spawn(move || sink_loop(slot, consumer, &shared2, i + 1, &done))?;
            let wake = wake_immediately.then(|| h.thread().clone());
            txs.push((wants, Tx { producer, index: i + 1, overflow, wake, capacity: cap, high_water: 0 }));
            threads.push((name, h));
        }

        let (in_tx, in_rx) = RingBuffer::<Input<M>>::new(config.input_capacity.max(1));
        let shared_e = Arc::clone(&shared);
        let rd = Arc::clone(&reader_done);
        let ed = Arc::clone(&engine_done);
        let sink_threads: Vec<Thread> = threads.iter().map(|(_, h)| h.thread().clone()).collect();
        let engine_thread = thread::Builder::new().name("engine".into()).spawn(move || {
            let _done = DoneGuard { flag: ed, wake: sink_threads };
            engine_loop(engine, in_rx, txs, &shared_e, &rd)
        })?;
        let engine_wake = engine_thread.thread().clone();

        let shared_r = Arc::clone(&shared);
        let rd = Arc::clone(&reader_done);
        let input_overflow = config.input_overflow;
        let input_capacity = config.input_capacity.max(1);
        let poll_timeout = config.poll_timeout;
        let reader = thread::Builder::new().name("reader".into()).spawn(move || {
            let _done = DoneGuard { flag: rd, wake: vec![engine_wake.clone()] };
            let mut tx = Tx {
                producer: in_tx,
                index: 0,
                overflow: input_overflow,
                wake: Some(engine_wake),
                capacity: input_capacity,
                high_water: 0,
            };
            reader_loop(source, &mut tx, &shared_r, poll_timeout);
        })?;
        threads.insert(0, ("reader".into(), reader));
        Ok(Running { handle: Handle { shared }, threads, engine_thread: Some(engine_thread) })
    }
}

fn reader_loop<S: Source>(
    mut source: S,
    tx: &mut Tx<Input<S::Meta>>,
    shared: &Shared<S::Stats>,
    timeout: Duration,
) {
    let mut last_publish = Instant::now();
    while !shared.stop.load(Ordering::Acquire) {
        let flow = source.poll(timeout, &mut |input| {
            tx.send(shared, input);
        });
        if last_publish.elapsed() >= PUBLISH_INTERVAL {
            if let Ok(mut g) = shared.source.try_lock() {
                *g = source.stats();
            }
            last_publish = Instant::now();
        }
        if flow == Flow::End {
            break;
        }
    }
    *lock(&shared.source) = source.stats();
}

fn engine_loop<M: Clone, St>(
    mut engine: Engine,
    mut rx: Consumer<Input<M>>,
    mut txs: Vec<(Wants, Tx<Event<M>>)>,
    shared: &Shared<St>,
    reader_done: &AtomicBool,
) -> usize {
    let clock = shared.clock;
    let mut latency = LatencyHistogram::default();
    let mut last_publish = Instant::now();
    let publish = |engine: &Engine, latency: &LatencyHistogram, force: bool| {
        let g = if force { Some(lock(&shared.engine)) } else { shared.engine.try_lock().ok() };
        if let Some(mut g) = g {
            *g = engine.stats();
        }
        let g = if force { Some(lock(&shared.latency)) } else { shared.latency.try_lock().ok() };
        if let Some(mut g) = g {
            *g = latency.summary();
        }
    };
    let input_counters = &shared.queues[0].counters;
    loop {
        for (flag, command) in
            [(&shared.recalibrate, Command::Recalibrate), (&shared.reset_position, Command::ResetPosition)]
        {
            if flag.swap(false, Ordering::AcqRel) {
                match command {
                    Command::Recalibrate => engine.request_recalibration(),
                    Command::ResetPosition => engine.reset_position(),
                }
                let ev = Event::Command { command, at_ns: clock.now_ns() };
                for (wants, tx) in txs.iter_mut() {
                    if wants.inputs() {
                        tx.send(shared, ev.clone());
                    }
                }
            }
        }
        match rx.pop() {
            Ok(input) => {
                input_counters.consumed.fetch_add(1, Ordering::Relaxed);
                let (meta, output) = match input {
                    Input::Sample { sample, received_ns, meta } => {
                        let out = engine.step(&sample).map(|o| (o, received_ns));
                        (meta, out)
                    }
                    Input::Gap { meta } => {
                        engine.mark_gap();
                        (meta, None)
                    }
                    Input::Other { meta } => (meta, None),
                };
                let emitted_ns = clock.now_ns();
                if let Some((_, received_ns)) = output {
                    latency.record(emitted_ns.saturating_sub(received_ns));
                }
                for (wants, tx) in txs.iter_mut() {
                    if wants.inputs() {
                        tx.send(shared, Event::Input(meta.clone()));
                    }
                    if let (true, Some((o, received_ns))) = (wants.outputs(), output) {
                        tx.send(shared, Event::Output { output: o, received_ns, emitted_ns });
                    }
                }
                if input_counters.consumed.load(Ordering::Relaxed).is_multiple_of(64)
                    && last_publish.elapsed() >= PUBLISH_INTERVAL
                {
                    publish(&engine, &latency, false);
                    last_publish = Instant::now();
                }
            }
            Err(_) => {
                if reader_done.load(Ordering::Acquire) && rx.is_empty() {
                    break;
                }
                if last_publish.elapsed() >= PUBLISH_INTERVAL {
                    publish(&engine, &latency, false);
                    last_publish = Instant::now();
                }
                thread::park_timeout(IDLE_PARK);
            }
        }
    }
    while let Some(o) = engine.finish() {
        let now = clock.now_ns();
        for (wants, tx) in txs.iter_mut() {
            if wants.outputs() {
                tx.send(shared, Event::Output { output: o, received_ns: now, emitted_ns: now });
            }
        }
    }
    publish(&engine, &latency, true);
    engine.delay()
}

/// Sets a flag and wakes threads when dropped, so that a thread that panics
/// still tells the next stage it is done.
struct DoneGuard {
    flag: Arc<AtomicBool>,
    wake: Vec<Thread>,
}

impl Drop for DoneGuard {
    fn drop(&mut self) {
        self.flag.store(true, Ordering::Release);
        for t in &self.wake {
            t.unpark();
        }
    }
}

fn sink_loop<M, St: Clone>(
    mut slot: SinkSlot<M, St>,
    mut rx: Consumer<Event<M>>,
    shared: &Shared<St>,
    index: usize,
    engine_done: &AtomicBool,
) {
    let meta = &shared.queues[index];
    let c = &meta.counters;
    let park = match slot.spec.wake {
        Wake::Immediate => IDLE_PARK,
        Wake::Every(d) => d,
    };
    let mut next_tick = slot.spec.tick.map(|d| Instant::now() + d);
    let mut failed = false;
    let fail = |e: io::Error, failed: &mut bool| {
        *lock(&meta.error) = Some(e.to_string());
        c.closed.store(true, Ordering::Release);
        shared.stop.store(true, Ordering::Release);
        *failed = true;
    };
    loop {
        let done = engine_done.load(Ordering::Acquire);
        while let Ok(ev) = rx.pop() {
            c.consumed.fetch_add(1, Ordering::Relaxed);
            if !failed && let Err(e) = slot.sink.consume(&ev) {
                fail(e, &mut failed);
            }
        }
        if done {
            break;
        }
        let now = Instant::now();
        let mut wait = park;
        if let (Some(t), Some(period)) = (next_tick, slot.spec.tick) {
            if now >= t {
                if !failed && let Err(e) = slot.sink.tick(&shared.snapshot()) {
                    fail(e, &mut failed);
                }
                next_tick = Some(now + period);
                wait = wait.min(period);
            } else {
                wait = wait.min(t - now);
            }
        }
        thread::park_timeout(wait);
    }
    c.closed.store(true, Ordering::Release);
    if !failed && let Err(e) = slot.sink.finish(&shared.snapshot()) {
        *lock(&meta.error) = Some(e.to_string());
    }
}

impl<St: Clone> Running<St> {
    /// The control and counters.
    pub fn handle(&self) -> Handle<St> {
        self.handle.clone()
    }

    /// Wait for every thread (after [`Handle::stop`] or the end of the source)
    /// and return the final counters.
    pub fn join(mut self) -> Report<St> {
        let mut panicked = Vec::new();
        let mut lookahead = 0;
        // reader first, then the engine, then the sinks: the order data flows
        let mut threads = std::mem::take(&mut self.threads);
        if !threads.is_empty() {
            let (name, h) = threads.remove(0);
            if h.join().is_err() {
                panicked.push(name);
            }
        }
        if let Some(h) = self.engine_thread.take() {
            match h.join() {
                Ok(d) => lookahead = d,
                Err(_) => panicked.push("engine".into()),
            }
        }
        for (name, h) in threads {
            if h.join().is_err() {
                panicked.push(name);
            }
        }
        self.handle.shared.finished.store(true, Ordering::Release);
        Report { snapshot: self.handle.snapshot(), lookahead, panicked }
    }
}
