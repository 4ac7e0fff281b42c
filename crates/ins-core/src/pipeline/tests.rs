//! Policies of the pipeline: lossless sinks get everything in order, lossy
//! sinks count what they drop, counters add up, commands and gaps reach the
//! engine, failures stop the run.

use super::*;
use crate::Config;
use nalgebra::Vector3;
use std::sync::mpsc;

/// A scripted source: `n` still samples at 100 Hz, with a gap before sample `gap_at`.
struct Script {
    n: u64,
    next: u64,
    gap_at: Option<u64>,
    clock: Clock,
    per_poll: u64,
}

impl Source for Script {
    type Meta = u64;
    type Stats = u64;

    fn poll(&mut self, _timeout: Duration, emit: &mut dyn FnMut(Input<u64>)) -> Flow {
        for _ in 0..self.per_poll {
            if self.next == self.n {
                return Flow::End;
            }
            let k = self.next;
            if self.gap_at == Some(k) {
                emit(Input::Gap { meta: u64::MAX });
            }
            let sample = Sample {
                time_s: k as f64 * 0.01,
                gyr_dps: Vector3::new(0.01, -0.02, 0.01),
                acc_g: Vector3::new(0.0, 0.0, 1.0),
                mag_ut: Some(Vector3::new(20.0, 0.0, -44.0)),
                button: None,
            };
            emit(Input::Sample { sample, received_ns: self.clock.now_ns(), meta: k });
            self.next += 1;
        }
        Flow::Continue
    }

    fn stats(&self) -> u64 {
        self.next
    }
}

/// Collects everything it receives, optionally slowly.
struct Collect {
    tx: mpsc::Sender<Event<u64>>,
    delay: Duration,
    fail_after: Option<u64>,
    seen: u64,
}

impl Sink<u64, u64> for Collect {
    fn consume(&mut self, event: &Event<u64>) -> io::Result<()> {
        self.seen += 1;
        if self.fail_after.is_some_and(|n| self.seen > n) {
            return Err(io::Error::other("disk full"));
        }
        if !self.delay.is_zero() {
            thread::sleep(self.delay);
        }
        let _ = self.tx.send(*event);
        Ok(())
    }
}

fn collect(delay: Duration, fail_after: Option<u64>) -> (Box<Collect>, mpsc::Receiver<Event<u64>>) {
    let (tx, rx) = mpsc::channel();
    (Box::new(Collect { tx, delay, fail_after, seen: 0 }), rx)
}

fn engine() -> Engine {
    Engine::new(Config::default()).unwrap()
}

fn spec(name: &str, capacity: usize, overflow: Overflow, wants: Wants) -> SinkSpec {
    SinkSpec { name: name.into(), capacity, overflow, wants, wake: Wake::Immediate, tick: None }
}

fn script(n: u64, gap_at: Option<u64>, clock: Clock) -> Script {
    Script { n, next: 0, gap_at, clock, per_poll: 50 }
}

#[test]
fn lossless_sink_gets_every_event_in_order_despite_a_tiny_ring() {
    let clock = Clock::start();
    let (log, log_rx) = collect(Duration::from_micros(20), None);
    let (inputs, in_rx) = collect(Duration::ZERO, None);
    let cfg = PipelineConfig { input_capacity: 8, ..Default::default() };
    let running = Pipeline::new(clock, cfg, engine())
        .sink(spec("log", 4, Overflow::LOSSLESS, Wants::Outputs), log)
        .sink(spec("rec", 4, Overflow::LOSSLESS, Wants::Inputs), inputs)
        .start(script(2000, None, clock))
        .unwrap();
    let report = running.join();
    assert!(report.lossless_ok(), "{report:?}");
    let outputs: Vec<u64> = log_rx
        .try_iter()
        .filter_map(|e| match e {
            Event::Output { output, .. } => Some(output.index),
            _ => None,
        })
        .collect();
    assert_eq!(outputs, (0..2000).collect::<Vec<_>>(), "every sample's output, in order (finish drained)");
    let metas: Vec<u64> = in_rx
        .try_iter()
        .filter_map(|e| match e {
            Event::Input(m) => Some(m),
            _ => None,
        })
        .collect();
    assert_eq!(metas, (0..2000).collect::<Vec<_>>());
    let q = &report.snapshot.queues;
    assert_eq!(q.len(), 3);
    assert_eq!((q[0].name.as_str(), q[0].pushed, q[0].consumed, q[0].lost), ("input", 2000, 2000, 0));
    for r in q {
        assert!(r.high_water <= r.capacity as u64, "{r:?}");
        assert!(r.high_water >= 1);
    }
    assert_eq!(q[1].pushed, 2000);
    assert!(q[1].waits > 0, "a 4-slot ring behind a slow sink makes the engine wait");
    assert_eq!(report.snapshot.source, 2000);
    assert_eq!(report.snapshot.engine.samples_in, 2000);
    assert_eq!(report.snapshot.latency.count, 2000 - report.lookahead as u64);
    assert_eq!(report.lost(), 0);
}

#[test]
fn lossy_sink_drops_and_counts_without_slowing_the_others() {
    let clock = Clock::start();
    let (slow, slow_rx) = collect(Duration::from_millis(2), None);
    let (log, log_rx) = collect(Duration::ZERO, None);
    let running = Pipeline::new(clock, PipelineConfig::default(), engine())
        .sink(spec("display", 2, Overflow::Drop, Wants::Outputs), slow)
        .sink(spec("log", 4096, Overflow::LOSSLESS, Wants::Outputs), log)
        .start(script(3000, None, clock))
        .unwrap();
    let report = running.join();
    let d = &report.snapshot.queues[1];
    let got = slow_rx.try_iter().count() as u64;
    assert!(d.dropped > 0, "{d:?}");
    assert_eq!(d.pushed + d.dropped, 3000, "every output is either delivered or counted as dropped");
    assert_eq!(got, d.pushed);
    assert_eq!(d.consumed, d.pushed);
    assert_eq!(d.lost, 0);
    assert_eq!(log_rx.try_iter().count(), 3000);
    assert!(report.lossless_ok(), "drops on a lossy ring are not losses");
}

#[test]
fn blocked_lossless_ring_counts_losses_after_its_bound() {
    let clock = Clock::start();
    let (stuck, _rx) = collect(Duration::from_millis(50), None);
    let overflow = Overflow::Block { max_wait: Duration::from_millis(1) };
    let running = Pipeline::new(clock, PipelineConfig::default(), engine())
        .sink(spec("rec", 2, overflow, Wants::Inputs), stuck)
        .start(script(200, None, clock))
        .unwrap();
    let report = running.join();
    let r = &report.snapshot.queues[1];
    assert!(r.lost > 0, "{r:?}");
    assert_eq!(r.pushed + r.lost, 200);
    assert!(!report.lossless_ok());
    assert_eq!(report.lost(), r.lost);
}

#[test]
fn a_failing_sink_stops_the_run_and_reports() {
    let clock = Clock::start();
    let (bad, _rx) = collect(Duration::ZERO, Some(10));
    // an endless source: only the failure can stop it
    let src = Script { n: u64::MAX, next: 0, gap_at: None, clock, per_poll: 10 };
    let running = Pipeline::new(clock, PipelineConfig::default(), engine())
        .sink(spec("rec", 64, Overflow::LOSSLESS, Wants::Inputs), bad)
        .start(src)
        .unwrap();
    let report = running.join();
    let r = &report.snapshot.queues[1];
    assert_eq!(r.error.as_deref(), Some("disk full"));
    assert!(!report.lossless_ok());
    assert!(report.snapshot.stopping);
}

#[test]
fn gaps_and_commands_reach_the_engine_and_the_input_sinks() {
    let clock = Clock::start();
    let (rec, rec_rx) = collect(Duration::ZERO, None);
    let running = Pipeline::new(clock, PipelineConfig::default(), engine())
        .sink(spec("rec", 8192, Overflow::LOSSLESS, Wants::Inputs), rec)
        .start(script(1200, Some(600), clock))
        .unwrap();
    let h = running.handle();
    h.request_recalibration();
    h.reset_position();
    let report = running.join();
    let events: Vec<Event<u64>> = rec_rx.try_iter().collect();
    let commands = events.iter().filter(|e| matches!(e, Event::Command { .. })).count();
    assert_eq!(commands, 2);
    assert!(events.contains(&Event::Input(u64::MAX)), "the gap's meta is passed on");
    // start-up calibration, then one after the gap (the command may land before
    // the first sample, where it merges with the start-up calibration)
    assert!(report.snapshot.engine.calibrations >= 2, "{:?}", report.snapshot.engine);
    assert!(h.is_finished());
}

#[test]
fn stop_ends_an_endless_source() {
    let clock = Clock::start();
    let (log, _rx) = collect(Duration::ZERO, None);
    let src = Script { n: u64::MAX, next: 0, gap_at: None, clock, per_poll: 1 };
    let running = Pipeline::new(clock, PipelineConfig::default(), engine())
        .sink(spec("log", 64, Overflow::LOSSLESS, Wants::Outputs), log)
        .start(src)
        .unwrap();
    let h = running.handle();
    thread::sleep(Duration::from_millis(50));
    let mid = h.snapshot();
    assert!(!mid.stopping);
    h.stop();
    let report = running.join();
    assert!(report.snapshot.source > 0);
    assert_eq!(report.snapshot.queues[0].pushed, report.snapshot.source);
    assert!(report.lossless_ok());
}
