//! The simulated thesis device on a pseudo-terminal: the simulator's lines
//! (the firmware's exact bytes) written to the master end at the scenario's
//! pace, so that the live path reads them from a real tty like a USB port.

use anyhow::Context;
use ins_core::sim::{SimConfig, Simulator};
use ins_serial::port::Pty;
use nalgebra::Vector3;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the device sent, and the truth at its end.
#[derive(Debug, Clone)]
pub struct SimOutcome {
    /// Lines written.
    pub lines: u64,
    /// True position of the last line (ENU from the start), m.
    pub truth_end_m: Vector3<f64>,
    /// Why the device stopped early, if it did.
    pub error: Option<String>,
}

/// A running simulated device.
pub struct SimDevice {
    path: String,
    done: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    written: Arc<AtomicU64>,
    thread: JoinHandle<SimOutcome>,
}

impl SimDevice {
    /// Open a pty and start streaming `cfg` at `speed` × real time.
    pub fn start(cfg: SimConfig, speed: f64) -> anyhow::Result<SimDevice> {
        anyhow::ensure!(speed.is_finite() && speed > 0.0, "--speed must be positive, got {speed}");
        let sim = Simulator::new(cfg)?;
        let mut pty = Pty::open().context("cannot start the simulated device")?;
        let path = pty.path().to_string();
        let done = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let written = Arc::new(AtomicU64::new(0));
        let (d, s, w) = (Arc::clone(&done), Arc::clone(&stop), Arc::clone(&written));
        let thread = std::thread::Builder::new().name("sim-device".into()).spawn(move || {
            let outcome = stream(sim, &mut pty, speed, &s, &w);
            d.store(true, Ordering::Release);
            // keep the device plugged in until told otherwise
            while !s.load(Ordering::Acquire) {
                std::thread::sleep(Duration::from_millis(20));
            }
            outcome
        })?;
        Ok(SimDevice { path, done, stop, written, thread })
    }

    /// The port to open.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// True once every line was written.
    pub fn is_done(&self) -> bool {
        self.done.load(Ordering::Acquire)
    }

    /// Lines written so far.
    pub fn written(&self) -> u64 {
        self.written.load(Ordering::Acquire)
    }

    /// Unplug: stop streaming, close the pty, return what was sent.
    pub fn finish(self) -> SimOutcome {
        self.stop.store(true, Ordering::Release);
        self.thread.join().unwrap_or_else(|_| SimOutcome {
            lines: 0,
            truth_end_m: Vector3::zeros(),
            error: Some("simulated device panicked".into()),
        })
    }
}

fn stream(
    mut sim: Simulator,
    pty: &mut Pty,
    speed: f64,
    stop: &AtomicBool,
    written: &AtomicU64,
) -> SimOutcome {
    let start = Instant::now();
    let t0 = sim.next_time_s();
    let mut truth_end = Vector3::zeros();
    let mut lines = 0;
    loop {
        let due = start + Duration::from_secs_f64(((sim.next_time_s() - t0) / speed).max(0.0));
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
        if stop.load(Ordering::Acquire) {
            break;
        }
        let Some(s) = sim.next() else { break };
        let line = ins_serial::arduino::format_line(&s.raw);
        if let Err(e) = pty.write_all_patiently(line.as_bytes(), Duration::from_secs(10)) {
            return SimOutcome {
                lines,
                truth_end_m: truth_end,
                error: Some(format!("write to the pty: {e}")),
            };
        }
        lines += 1;
        written.store(lines, Ordering::Release);
        truth_end = s.truth.position;
    }
    SimOutcome { lines, truth_end_m: truth_end, error: None }
}
