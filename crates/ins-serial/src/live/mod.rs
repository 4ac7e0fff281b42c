//! Live streams: a serial port that comes and goes, turned into samples for
//! [`ins_core::pipeline`] (`docs/live.md`).
//!
//! - [`LineDecoder`]: framed line + host time → timed [`Sample`]. Shared with
//!   the raw-recording reader, so a replay computes exactly the live times.
//! - [`StreamMonitor`]: device-clock gaps, duplicates and rate changes, and
//!   samples per second on the host clock (the Tracker's SPS).
//! - [`LiveSource`]: a [`Source`] over any [`Connect`]or (a serial port by
//!   path in [`SerialConnect`]): frames bytes ([`LineFramer`]), counts
//!   rejected lines by reason, and when the device disappears reports the
//!   loss, retries with [`Backoff`], and resumes the same run, marking the gap
//!   so that the engine recalibrates before integrating again.
//! - [`RecorderSink`]: writes the raw recording ([`crate::rawlog`]).

use crate::arduino::{self, LineError, MAX_LINE_BYTES};
use crate::framer::{Frame, LineFramer};
use crate::port::{self, PortSettings};
use crate::rawlog::{Entry, RawLogWriter};
use crate::reader::{ArduinoClock, RECENT_REJECTIONS, RejectCounts, Rejected};
use ins_core::pipeline::{Clock, Event, Flow, Input, Sink, Snapshot, Source};
use ins_core::units::Units;
use ins_core::{RawSample, Sample};
use std::collections::VecDeque;
use std::fmt;
use std::io::{self, Read, Write};
use std::time::{Duration, Instant};

/// Reason counted for a line cut short by the loss of the device.
pub const PARTIAL: &str = "partial";

/// Turns framed lines into timed samples, across interruptions.
///
/// Within one connection the device clock times the samples exactly as for
/// a file (`millis`, unwrapped; see `docs/input-formats.md`). After
/// [`LineDecoder::interrupt`] (device lost) the next sample starts a new
/// segment: the device may have rebooted, so its `millis` starts a new origin,
/// placed after the last sample by the host time that passed (at least one
/// nominal period). Times therefore never go backwards across a reconnect, and
/// they depend only on the lines and their host times, which a raw recording
/// keeps.
#[derive(Debug, Clone)]
pub struct LineDecoder {
    units: Units,
    clock: ArduinoClock,
    interrupted: bool,
    /// Time and host time of the last sample.
    last: Option<(f64, u64)>,
}

impl LineDecoder {
    /// A decoder; `units.default_rate_hz` must be positive and finite (checked by the callers).
    pub fn new(units: Units) -> LineDecoder {
        LineDecoder { clock: ArduinoClock::new(units.default_rate_hz), units, interrupted: false, last: None }
    }

    /// Parse one line (no terminator needed) that arrived at `host_ns`.
    pub fn decode(&mut self, line: &[u8], host_ns: u64) -> Result<(Sample, RawSample), LineError> {
        let raw = arduino::parse_bytes(line)?;
        if self.interrupted {
            self.interrupted = false;
            let t0 = match self.last {
                Some((t, h)) => {
                    let waited = host_ns.saturating_sub(h) as f64 * 1e-9;
                    t + waited.max(1.0 / self.units.default_rate_hz)
                }
                None => 0.0,
            };
            self.clock = ArduinoClock::starting_at(self.units.default_rate_hz, t0);
        }
        let t = self.clock.time(&raw);
        self.last = Some((t, host_ns));
        Ok((self.units.to_sample(&raw, t), raw))
    }

    /// The stream was interrupted: the next sample starts a new clock segment.
    pub fn interrupt(&mut self) {
        self.interrupted = true;
    }
}

/// Something noticed on the device clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Notice {
    /// Samples are missing: the device clock jumped.
    Gap {
        /// Time of the sample after the gap, s.
        at_s: f64,
        /// Length of the jump, s.
        length_s: f64,
    },
    /// The device clock did not advance (a repeated or reordered line).
    Duplicate {
        /// Time of the sample, s.
        at_s: f64,
    },
    /// The device clock jumped back beyond jitter, or far forward (a board
    /// reset with the port open: `millis()` from zero again): re-anchored,
    /// as the engine does ([`ins_core::timing`]).
    ClockRestart {
        /// Time of the sample, s.
        at_s: f64,
        /// The jump, s (negative: back).
        jump_s: f64,
    },
    /// The sample rate changed (firmware, baud rate or load).
    RateChange {
        /// The rate before, Hz.
        from_hz: f64,
        /// The rate now, Hz.
        to_hz: f64,
    },
}

impl fmt::Display for Notice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Notice::Gap { at_s, length_s } => write!(f, "gap of {:.0} ms at t={at_s:.2} s", length_s * 1e3),
            Notice::Duplicate { at_s } => write!(f, "duplicate timestamp at t={at_s:.3} s"),
            Notice::ClockRestart { at_s, jump_s } => {
                write!(f, "device clock restarted (jumped {jump_s:+.3} s) at t={at_s:.3} s")
            }
            Notice::RateChange { from_hz, to_hz } => write!(f, "rate changed {from_hz:.1} → {to_hz:.1} Hz"),
        }
    }
}

/// Steps averaged for one rate estimate.
pub const RATE_WINDOW: u32 = 64;
/// A step longer than this many nominal periods is a gap.
pub const GAP_PERIODS: f64 = 3.0;
/// A window rate this far (relative) from the established one is a rate change.
pub const RATE_CHANGE: f64 = 0.2;

/// Watches sample times: gaps, duplicates, rate changes, samples per second.
#[derive(Debug, Clone, Default)]
pub struct StreamMonitor {
    last_t: Option<f64>,
    window_sum: f64,
    window_n: u32,
    established_hz: Option<f64>,
    /// Counters.
    pub gaps: u64,
    /// Longest gap, s.
    pub longest_gap_s: f64,
    /// Duplicated timestamps.
    pub duplicates: u64,
    /// Rate changes.
    pub rate_changes: u64,
    /// Device clock restarts (re-anchored).
    pub clock_restarts: u64,
    sps_start_ns: Option<u64>,
    sps_count: u64,
    sps: f64,
}

impl StreamMonitor {
    /// A new monitor.
    pub fn new() -> StreamMonitor {
        StreamMonitor::default()
    }

    /// The rate established from the device clock, Hz (0 before one window).
    pub fn device_rate_hz(&self) -> f64 {
        self.established_hz.unwrap_or(0.0)
    }

    /// One accepted sample at device time `t` (s), arrived at `host_ns`.
    pub fn observe(&mut self, t: f64, host_ns: u64) -> Option<Notice> {
        self.sps_count += 1;
        self.roll(host_ns);
        let last = self.last_t.replace(t)?;
        let dt = t - last;
        let nominal = self
            .established_hz
            .map(|hz| 1.0 / hz)
            .or_else(|| (self.window_n > 0).then(|| self.window_sum / f64::from(self.window_n)));
        let back = nominal.is_some_and(|nom| dt < -ins_core::timing::RESTART_BACKWARD_PERIODS * nom);
        if back || dt > ins_core::timing::RESTART_FORWARD_S {
            // re-anchored at `t` (kept by the `replace` above)
            self.clock_restarts += 1;
            self.window_sum = 0.0;
            self.window_n = 0;
            return Some(Notice::ClockRestart { at_s: t, jump_s: dt });
        }
        if dt.is_nan() || dt <= 0.0 {
            self.duplicates += 1;
            self.last_t = Some(last.max(t));
            // still a sample: at 1 kHz a whole-millisecond clock repeats often,
            // and the rate is samples per device second
            self.window_n += 1;
            return Some(Notice::Duplicate { at_s: t });
        }
        if let Some(nom) = nominal
            && dt > GAP_PERIODS * nom
        {
            self.gaps += 1;
            self.longest_gap_s = self.longest_gap_s.max(dt);
            self.window_sum = 0.0;
            self.window_n = 0;
            return Some(Notice::Gap { at_s: t, length_s: dt });
        }
        self.window_sum += dt;
        self.window_n += 1;
        if self.window_n < RATE_WINDOW {
            return None;
        }
        let hz = f64::from(self.window_n) / self.window_sum;
        self.window_sum = 0.0;
        self.window_n = 0;
        match self.established_hz {
            None => {
                self.established_hz = Some(hz);
                None
            }
            Some(old) if (hz - old).abs() > RATE_CHANGE * old => {
                self.established_hz = Some(hz);
                self.rate_changes += 1;
                Some(Notice::RateChange { from_hz: old, to_hz: hz })
            }
            Some(old) => {
                // follow slow drift
                self.established_hz = Some(old + 0.25 * (hz - old));
                None
            }
        }
    }

    /// The stream was interrupted: forget the last time (the loss is not a gap).
    pub fn restart(&mut self) {
        self.last_t = None;
        self.window_sum = 0.0;
        self.window_n = 0;
    }

    /// Advance the SPS window to `now_ns`.
    pub fn roll(&mut self, now_ns: u64) {
        let start = *self.sps_start_ns.get_or_insert(now_ns);
        let span = now_ns.saturating_sub(start);
        if span >= 1_000_000_000 {
            self.sps = self.sps_count as f64 / (span as f64 * 1e-9);
            self.sps_count = 0;
            self.sps_start_ns = Some(now_ns);
        }
    }

    /// Samples per second over the last full second of host time.
    pub fn sps(&self) -> f64 {
        self.sps
    }
}

/// A line's bytes, stored inline so that events move through the pipeline's
/// rings without allocating. Holds up to [`MAX_LINE_BYTES`] bytes (longer
/// lines never get here: the framer reports them as overlong).
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct LineBytes {
    len: u16,
    bytes: [u8; MAX_LINE_BYTES],
}

impl LineBytes {
    /// Copy (at most [`MAX_LINE_BYTES`] bytes of) `b`.
    pub fn new(b: &[u8]) -> LineBytes {
        let n = b.len().min(MAX_LINE_BYTES);
        let mut bytes = [0u8; MAX_LINE_BYTES];
        bytes[..n].copy_from_slice(&b[..n]);
        LineBytes { len: n as u16, bytes }
    }

    /// The bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..usize::from(self.len)]
    }
}

impl fmt::Debug for LineBytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", String::from_utf8_lossy(self.as_bytes()))
    }
}

/// What the live source saw, for sinks (the recorder writes each as one
/// raw-recording entry).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LiveEvent {
    /// A complete line: a sample (`rejected: None`) or a rejected line.
    Line {
        /// Host receive time, ns.
        host_ns: u64,
        /// 1-based line number in the stream.
        line: u64,
        /// Its bytes.
        bytes: LineBytes,
        /// Why it was rejected, if it was.
        rejected: Option<&'static str>,
    },
    /// A line over the limit (rejected as `too_long`).
    TooLong {
        /// Host receive time, ns.
        host_ns: u64,
        /// Its length.
        len: usize,
    },
    /// A line cut by the loss of the device (rejected as `partial`).
    Partial {
        /// Host time, ns.
        host_ns: u64,
        /// Bytes received of it.
        len: usize,
    },
    /// The device was lost.
    Lost {
        /// Host time, ns.
        host_ns: u64,
        /// Why.
        reason: LineBytes,
    },
    /// The device was (re)connected.
    Connected {
        /// Host time, ns.
        host_ns: u64,
    },
}

impl LiveEvent {
    /// The raw-recording entry of this event.
    pub fn entry(&self) -> Entry<'_> {
        match self {
            LiveEvent::Line { host_ns, bytes, .. } => {
                Entry::Line { host_ns: *host_ns, bytes: bytes.as_bytes() }
            }
            LiveEvent::TooLong { host_ns, len } => Entry::TooLong { host_ns: *host_ns, len: *len },
            LiveEvent::Partial { host_ns, len } => Entry::Partial { host_ns: *host_ns, len: *len },
            LiveEvent::Lost { host_ns, reason } => {
                Entry::Lost { host_ns: *host_ns, reason: reason.as_bytes() }
            }
            LiveEvent::Connected { host_ns } => Entry::Connected { host_ns: *host_ns },
        }
    }
}

/// Opens the device, again after each loss.
pub trait Connect: Send {
    /// The open device.
    type Port: Read + Send;
    /// Try to open it.
    fn connect(&mut self) -> io::Result<Self::Port>;
    /// Its name in messages.
    fn name(&self) -> String;
}

/// A serial port by path.
#[derive(Debug, Clone)]
pub struct SerialConnect {
    /// How to open it.
    pub settings: PortSettings,
}

impl Connect for SerialConnect {
    type Port = Box<dyn serialport::SerialPort>;

    fn connect(&mut self) -> io::Result<Self::Port> {
        port::open(&self.settings).map_err(|e| match e {
            port::PortError::Open { source, .. } => io::Error::from(source),
            other => io::Error::other(other.to_string()),
        })
    }

    fn name(&self) -> String {
        self.settings.path.clone()
    }
}

/// Waiting between reconnection attempts: `initial`, doubling up to `max`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Backoff {
    /// First wait after a loss.
    pub initial: Duration,
    /// Longest wait.
    pub max: Duration,
}

impl Default for Backoff {
    /// 100 ms, doubling to 2 s.
    fn default() -> Self {
        Backoff { initial: Duration::from_millis(100), max: Duration::from_secs(2) }
    }
}

/// Counters of a live source (`docs/live.md`, "Counters").
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LiveStats {
    /// The port.
    pub port: String,
    /// Connected now.
    pub connected: bool,
    /// Successful connections (1 + reconnects).
    pub connects: u64,
    /// Device losses.
    pub losses: u64,
    /// Failed connection attempts.
    pub failed_attempts: u64,
    /// The last loss or connection error.
    pub last_error: Option<String>,
    /// Time spent disconnected, s.
    pub down_s: f64,
    /// Bytes read.
    pub bytes: u64,
    /// Lines framed (complete, overlong or partial).
    pub lines: u64,
    /// Samples delivered.
    pub samples: u64,
    /// Rejected lines by reason.
    pub rejected: RejectCounts,
    /// The most recent rejections, oldest first.
    pub recent_rejections: Vec<Rejected>,
    /// Samples per second over the last second (host clock).
    pub sps: f64,
    /// Sample rate of the device clock, Hz.
    pub device_rate_hz: f64,
    /// Gaps in the device clock.
    pub gaps: u64,
    /// Longest gap, s.
    pub longest_gap_s: f64,
    /// Duplicated device timestamps.
    pub duplicates: u64,
    /// Rate changes.
    pub rate_changes: u64,
    /// Device clock restarts.
    pub clock_restarts: u64,
    /// The last notice (gap, duplicate, rate change, clock restart, loss, reconnect).
    pub last_notice: Option<String>,
}

/// A [`Source`] reading the Arduino protocol from a device that may come and go.
pub struct LiveSource<C: Connect> {
    connect: C,
    port: Option<C::Port>,
    clock: Clock,
    framer: LineFramer,
    decoder: LineDecoder,
    monitor: StreamMonitor,
    stats: LiveStats,
    recent: VecDeque<Rejected>,
    buf: Vec<u8>,
    backoff: Backoff,
    delay: Duration,
    next_attempt: Instant,
    down_since: Option<Instant>,
    announce: bool,
}

impl<C: Connect> LiveSource<C> {
    /// A source, not connected yet: the first [`Source::poll`] connects (and
    /// retries with the backoff while the device is absent). Call
    /// [`LiveSource::connect_now`] first to fail early instead.
    pub fn new(connect: C, units: Units, clock: Clock) -> Result<LiveSource<C>, crate::ReadError> {
        let rate = units.default_rate_hz;
        if !(rate.is_finite() && rate > 0.0) {
            return Err(crate::ReadError::InvalidRate { name: connect.name(), rate_hz: rate });
        }
        let stats = LiveStats { port: connect.name(), ..Default::default() };
        Ok(LiveSource {
            connect,
            port: None,
            clock,
            framer: LineFramer::new(MAX_LINE_BYTES),
            decoder: LineDecoder::new(units),
            monitor: StreamMonitor::new(),
            stats,
            recent: VecDeque::new(),
            buf: vec![0; 4096],
            backoff: Backoff::default(),
            delay: Backoff::default().initial,
            next_attempt: Instant::now(),
            down_since: None,
            announce: false,
        })
    }

    /// With another reconnection backoff.
    pub fn with_backoff(mut self, backoff: Backoff) -> Self {
        self.backoff = backoff;
        self.delay = backoff.initial;
        self
    }

    /// Open the device now; the error is the caller's (e.g. a wrong path at start-up).
    pub fn connect_now(&mut self) -> io::Result<()> {
        let port = self.connect.connect()?;
        self.connected(port);
        Ok(())
    }

    fn connected(&mut self, port: C::Port) {
        self.port = Some(port);
        self.stats.connected = true;
        self.stats.connects += 1;
        if let Some(since) = self.down_since.take() {
            self.stats.down_s += since.elapsed().as_secs_f64();
            self.stats.last_notice = Some(format!(
                "reconnected to {} after {:.1} s",
                self.stats.port,
                since.elapsed().as_secs_f64()
            ));
        }
        self.delay = self.backoff.initial;
        self.announce = true;
    }

    fn reject(stats: &mut LiveStats, recent: &mut VecDeque<Rejected>, reason: &'static str, message: String) {
        stats.rejected.add(reason);
        if recent.len() == RECENT_REJECTIONS {
            recent.pop_front();
        }
        recent.push_back(Rejected { line: stats.lines, reason, message });
    }

    fn lose(&mut self, reason: String, emit: &mut dyn FnMut(Input<LiveEvent>)) {
        let host_ns = self.clock.now_ns();
        if let Some(len) = self.framer.take_partial() {
            self.stats.lines += 1;
            Self::reject(
                &mut self.stats,
                &mut self.recent,
                PARTIAL,
                format!("line cut by the loss of the device after {len} bytes"),
            );
            emit(Input::Other { meta: LiveEvent::Partial { host_ns, len } });
        }
        self.decoder.interrupt();
        self.monitor.restart();
        self.port = None;
        self.stats.connected = false;
        self.stats.losses += 1;
        self.stats.last_notice = Some(format!("device lost: {reason}; reconnecting"));
        self.stats.last_error = Some(reason.clone());
        self.down_since = Some(Instant::now());
        self.delay = self.backoff.initial;
        self.next_attempt = Instant::now() + self.delay;
        emit(Input::Gap { meta: LiveEvent::Lost { host_ns, reason: LineBytes::new(reason.as_bytes()) } });
    }
}

impl<C: Connect> Source for LiveSource<C> {
    type Meta = LiveEvent;
    type Stats = LiveStats;

    fn poll(&mut self, timeout: Duration, emit: &mut dyn FnMut(Input<LiveEvent>)) -> Flow {
        if std::mem::take(&mut self.announce) {
            emit(Input::Other { meta: LiveEvent::Connected { host_ns: self.clock.now_ns() } });
        }
        let Some(port) = self.port.as_mut() else {
            let now = Instant::now();
            if now < self.next_attempt {
                std::thread::sleep((self.next_attempt - now).min(timeout));
                return Flow::Continue;
            }
            match self.connect.connect() {
                Ok(p) => {
                    self.connected(p);
                    self.announce = false;
                    emit(Input::Other { meta: LiveEvent::Connected { host_ns: self.clock.now_ns() } });
                }
                Err(e) => {
                    self.stats.failed_attempts += 1;
                    self.stats.last_error = Some(e.to_string());
                    if self.down_since.is_none() {
                        self.down_since = Some(now);
                    }
                    self.next_attempt = now + self.delay;
                    self.delay = (self.delay * 2).min(self.backoff.max);
                }
            }
            return Flow::Continue;
        };
        match port.read(&mut self.buf) {
            Ok(0) => self.lose("end of stream".into(), emit),
            Ok(n) => {
                let host_ns = self.clock.now_ns();
                let LiveSource { framer, decoder, monitor, stats, recent, buf, .. } = self;
                stats.bytes += n as u64;
                framer.push(&buf[..n], |frame| {
                    stats.lines += 1;
                    let line = stats.lines;
                    match frame {
                        Frame::Line(bytes) => match decoder.decode(bytes, host_ns) {
                            Ok((sample, _)) => {
                                stats.samples += 1;
                                if let Some(n) = monitor.observe(sample.time_s, host_ns) {
                                    stats.last_notice = Some(n.to_string());
                                }
                                let meta = LiveEvent::Line {
                                    host_ns,
                                    line,
                                    bytes: LineBytes::new(bytes),
                                    rejected: None,
                                };
                                emit(Input::Sample { sample, received_ns: host_ns, meta });
                            }
                            Err(e) => {
                                let reason = e.reason();
                                Self::reject(stats, recent, reason, e.to_string());
                                let meta = LiveEvent::Line {
                                    host_ns,
                                    line,
                                    bytes: LineBytes::new(bytes),
                                    rejected: Some(reason),
                                };
                                emit(Input::Other { meta });
                            }
                        },
                        Frame::Overlong { len } => {
                            let e = LineError::TooLong { len };
                            Self::reject(stats, recent, e.reason(), e.to_string());
                            emit(Input::Other { meta: LiveEvent::TooLong { host_ns, len } });
                        }
                    }
                });
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
                ) => {}
            Err(e) => self.lose(format!("read error: {e}"), emit),
        }
        Flow::Continue
    }

    fn stats(&self) -> LiveStats {
        let mut s = self.stats.clone();
        let mut m = self.monitor.clone();
        m.roll(self.clock.now_ns());
        s.sps = if self.port.is_some() { m.sps() } else { 0.0 };
        s.device_rate_hz = m.device_rate_hz();
        s.gaps = m.gaps;
        s.longest_gap_s = m.longest_gap_s;
        s.duplicates = m.duplicates;
        s.rate_changes = m.rate_changes;
        s.clock_restarts = m.clock_restarts;
        s.recent_rejections = self.recent.iter().cloned().collect();
        if let Some(since) = self.down_since {
            s.down_s += since.elapsed().as_secs_f64();
        }
        s
    }
}

/// The lossless sink that writes the raw recording.
pub struct RecorderSink<W: Write + Send> {
    writer: RawLogWriter<W>,
}

impl<W: Write + Send> RecorderSink<W> {
    /// A recorder writing to `writer` (its header already written).
    pub fn new(writer: RawLogWriter<W>) -> Self {
        RecorderSink { writer }
    }
}

impl<W: Write + Send, St> Sink<LiveEvent, St> for RecorderSink<W> {
    fn consume(&mut self, event: &Event<LiveEvent>) -> io::Result<()> {
        match event {
            Event::Input(e) => self.writer.write(&e.entry()),
            Event::Command { command, at_ns } => self.writer.write(&match command {
                ins_core::pipeline::Command::Recalibrate => Entry::Recalibrate { host_ns: *at_ns },
                ins_core::pipeline::Command::ResetPosition => Entry::ResetPosition { host_ns: *at_ns },
            }),
            Event::Output { .. } => Ok(()),
        }
    }

    /// Flush about once a second, so that a crash loses at most that.
    fn tick(&mut self, _: &Snapshot<St>) -> io::Result<()> {
        self.writer.flush()
    }

    fn finish(&mut self, _: &Snapshot<St>) -> io::Result<()> {
        self.writer.flush()
    }
}

#[cfg(test)]
mod tests;
