//! Line-arrival to engine-output latency through the real live pipeline on a
//! pseudo-terminal at 1 kHz, and the process's steady resident memory.
//!
//! A writer thread plays the device: the simulator's step-and-stop walk at
//! 1000 lines/s (over ten times the thesis' 86 Hz), one `write` per line on
//! the pty master. The reader opens the slave as a serial port
//! (`ins_serial::live::LiveSource`), and the `ins_core::pipeline` threads run
//! the default engine, the raw recorder (to a temporary file) and a latency
//! sink. Reported (median, p99, max):
//!
//! - arrival → engine output: the reader's timestamp right after `read`
//!   returned the line, to the engine thread's timestamp right after
//!   `Engine::step` returned the output it triggered;
//! - arrival → sink: the same, to the moment a sink thread has the output;
//! - write → engine output: from the device side's `write`, including the
//!   pty's kernel hop.
//!
//! The engine's look-ahead delay (a few samples by design, 6.3) is not part
//! of these figures: it is algorithmic, reported as samples. Targets: p99 ≤
//! 100 µs, steady RSS ≤ 30 MB. Run: `cargo bench --bench live_latency`
//! (`LIVE_BENCH_SECONDS`, default 30).

// A bench script, not library code.
#![allow(missing_docs, clippy::expect_used, clippy::unwrap_used)]

use ins_core::pipeline::{Clock, Event, Overflow, Pipeline, PipelineConfig, Sink, SinkSpec, Wake, Wants};
use ins_core::sim::{Scenario, SimConfig, Simulator};
use ins_core::{Config, Engine};
use ins_serial::live::{LiveEvent, LiveSource, LiveStats, RecorderSink, SerialConnect};
use ins_serial::port::{PortSettings, Pty};
use ins_serial::rawlog::RawLogWriter;
use std::io::{self, BufWriter};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

struct Latencies {
    engine: Vec<u64>,
    sink: Vec<u64>,
    wire: Vec<u64>,
}

struct LatencySink {
    clock: Clock,
    lookahead: u64,
    written: Arc<Vec<AtomicU64>>,
    out: Arc<Mutex<Latencies>>,
    local: Latencies,
}

impl Sink<LiveEvent, LiveStats> for LatencySink {
    fn consume(&mut self, event: &Event<LiveEvent>) -> io::Result<()> {
        if let Event::Output { output, received_ns, emitted_ns } = event {
            let now = self.clock.now_ns();
            if emitted_ns == received_ns {
                return Ok(()); // drained by finish(), not triggered by a line
            }
            self.local.engine.push(emitted_ns - received_ns);
            self.local.sink.push(now.saturating_sub(*received_ns));
            let k = (output.index + self.lookahead) as usize;
            if let Some(w) = self.written.get(k) {
                let w = w.load(Ordering::Acquire);
                if w > 0 && *emitted_ns > w {
                    self.local.wire.push(emitted_ns - w);
                }
            }
        }
        Ok(())
    }

    fn finish(&mut self, _: &ins_core::pipeline::Snapshot<LiveStats>) -> io::Result<()> {
        let mut g = self.out.lock().unwrap();
        std::mem::swap(&mut *g, &mut self.local);
        Ok(())
    }
}

fn rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status.lines().find_map(|l| l.strip_prefix("VmRSS:")?.trim().strip_suffix("kB")?.trim().parse().ok())
}

fn quantiles(name: &str, v: &mut [u64]) -> (f64, f64, f64) {
    v.sort_unstable();
    let q = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1] as f64 / 1e3;
    let (m, p99, max) = (q(0.5), q(0.99), v[v.len() - 1] as f64 / 1e3);
    println!("  {name:<26} median {m:7.1} µs   p99 {p99:7.1} µs   max {max:8.1} µs   ({} outputs)", v.len());
    (m, p99, max)
}

fn main() {
    // `cargo bench` passes --bench; nothing to parse
    let seconds: f64 = std::env::var("LIVE_BENCH_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(30.0);
    let rate = 1000.0;
    let mut cfg = SimConfig::new(Scenario::StepAndStop).with_seed(1).with_duration(seconds);
    cfg.rate_hz = rate;
    let lines: Vec<Vec<u8>> =
        Simulator::new(cfg).unwrap().map(|s| ins_serial::arduino::format_line(&s.raw).into_bytes()).collect();
    let n = lines.len();

    let clock = Clock::start();
    let mut pty = Pty::open().expect("pty");
    let settings = PortSettings::new(pty.path());
    let engine = Engine::new(Config::default()).expect("default config");
    let lookahead = engine.delay() as u64;
    let mut source = LiveSource::new(SerialConnect { settings }, Config::default().units, clock).unwrap();
    source.connect_now().expect("open the pty slave");

    let rec_path = std::env::temp_dir().join(format!("ins-live-bench-{}.log", std::process::id()));
    let rec =
        RawLogWriter::new(BufWriter::new(std::fs::File::create(&rec_path).unwrap()), pty.path(), None, 0)
            .unwrap();
    let written: Arc<Vec<AtomicU64>> = Arc::new((0..n).map(|_| AtomicU64::new(0)).collect());
    let results = Arc::new(Mutex::new(Latencies { engine: vec![], sink: vec![], wire: vec![] }));
    let sink = LatencySink {
        clock,
        lookahead,
        written: Arc::clone(&written),
        out: Arc::clone(&results),
        local: Latencies {
            engine: Vec::with_capacity(n),
            sink: Vec::with_capacity(n),
            wire: Vec::with_capacity(n),
        },
    };
    let running = Pipeline::new(clock, PipelineConfig::default(), engine)
        .sink(SinkSpec::logger("recorder", Wants::Inputs), Box::new(RecorderSink::new(rec)))
        .sink(
            SinkSpec {
                name: "latency".into(),
                capacity: 4096,
                overflow: Overflow::LOSSLESS,
                wants: Wants::Outputs,
                wake: Wake::Immediate,
                tick: None,
            },
            Box::new(sink),
        )
        .start(source)
        .unwrap();
    let handle = running.handle();

    let w = Arc::clone(&written);
    let writer = std::thread::spawn(move || {
        let start = Instant::now();
        for (k, line) in lines.iter().enumerate() {
            let due = start + Duration::from_secs_f64(k as f64 / rate);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
            w[k].store(clock.now_ns(), Ordering::Release);
            pty.write_all_patiently(line, Duration::from_secs(5)).unwrap();
        }
        std::thread::sleep(Duration::from_millis(300));
        pty
    });

    let mut rss_max = 0u64;
    let mut rss_samples = Vec::new();
    let started = Instant::now();
    while !writer.is_finished() {
        std::thread::sleep(Duration::from_millis(500));
        if started.elapsed() > Duration::from_secs(5)
            && let Some(r) = rss_kib()
        {
            rss_max = rss_max.max(r);
            rss_samples.push(r);
        }
    }
    let _pty = writer.join().unwrap();
    handle.stop();
    let report = running.join();
    let _ = std::fs::remove_file(&rec_path);
    let l = std::mem::replace(
        &mut *results.lock().unwrap(),
        Latencies { engine: vec![], sink: vec![], wire: vec![] },
    );
    // the first 2 s are the start-up calibration: report the steady state
    let skip = (2.0 * rate) as usize;
    println!(
        "live_latency: {n} lines at {rate:.0} Hz over a pty for {seconds:.0} s (first {skip} outputs skipped), \
         engine look-ahead {lookahead} samples"
    );
    let (_, p99, _) =
        quantiles("arrival → engine output", &mut l.engine[skip.min(l.engine.len())..].to_vec());
    quantiles("arrival → sink thread", &mut l.sink[skip.min(l.sink.len())..].to_vec());
    quantiles("pty write → engine output", &mut l.wire[skip.min(l.wire.len())..].to_vec());
    let steady = rss_samples.iter().rev().take(10).max().copied().unwrap_or(0);
    println!(
        "  resident memory: steady {:.1} MB (max {:.1} MB over the run)",
        steady as f64 / 1024.0,
        rss_max as f64 / 1024.0
    );
    let q = &report.snapshot.queues;
    println!(
        "  samples {}  lost {}  input high-water {}/{}  recorder lost {}",
        report.snapshot.source.samples,
        report.lost(),
        q[0].high_water,
        q[0].capacity,
        q[1].lost
    );
    println!(
        "  targets: p99 ≤ 100 µs ({}), RSS ≤ 30 MB ({})",
        if p99 <= 100.0 { "met" } else { "MISSED" },
        if steady as f64 / 1024.0 <= 30.0 { "met" } else { "MISSED" }
    );
}
