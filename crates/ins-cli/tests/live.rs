//! `ins-cli live` end to end over real pseudo-terminals: the test plays the
//! device on the master end, the real binary reads the slave like a serial
//! port. A normal stream; garbage of every kind; the device vanishing and
//! returning; a sustained 1 kHz minute. Every run is recorded and the
//! recording replayed, which must give the live trajectory bit for bit.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_core::sim::{Scenario, SimConfig, Simulator};
use ins_serial::arduino::format_line;
use ins_serial::port::Pty;
use ins_tests::{TempDir, shared_data};
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use serde_json::Value;
use std::ffi::OsStr;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");

/// The simulated firmware's lines.
fn sim_lines(scenario: Scenario, seed: u64, rate_hz: f64, duration_s: f64) -> Vec<Vec<u8>> {
    let mut cfg = SimConfig::new(scenario).with_seed(seed).with_duration(duration_s);
    cfg.rate_hz = rate_hz;
    Simulator::new(cfg).unwrap().map(|s| format_line(&s.raw).into_bytes()).collect()
}

struct Live {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: mpsc::Receiver<String>,
    dir: PathBuf,
}

/// Start `ins-cli live PORT` with a recording, a trajectory and a summary in `dir`.
fn start_live(port: &Path, dir: &Path, refresh: &str) -> Live {
    start_live_with(port, dir, refresh, &[] as &[&str])
}

/// [`start_live`] with more arguments.
fn start_live_with<S: AsRef<std::ffi::OsStr>>(port: &Path, dir: &Path, refresh: &str, extra: &[S]) -> Live {
    let mut child = Command::new(BIN)
        .arg("live")
        .arg(port)
        .args(extra)
        .args(["--plain", "--refresh", refresh, "--record"])
        .arg(dir.join("raw.log"))
        .arg("--out")
        .arg(dir.join("live.csv"))
        .arg("--summary")
        .arg(dir.join("summary.json"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let stdin = child.stdin.take();
    Live { child, stdin, lines: rx, dir: dir.to_path_buf() }
}

/// A `key=value` field of a status line.
fn field(line: &str, key: &str) -> Option<u64> {
    line.split(' ').find_map(|kv| kv.strip_prefix(key)?.strip_prefix('=')?.parse().ok())
}

impl Live {
    /// Wait for a status line that satisfies `pred`; returns it.
    fn wait_for(&self, what: &str, timeout: Duration, pred: impl Fn(&str) -> bool) -> String {
        let deadline = Instant::now() + timeout;
        let mut last = String::new();
        while Instant::now() < deadline {
            match self.lines.recv_timeout(Duration::from_millis(100)) {
                Ok(l) if l.starts_with("live ") => {
                    if pred(&l) {
                        return l;
                    }
                    last = l;
                }
                Ok(_) | Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        panic!("timed out waiting for {what}; last status: {last}");
    }

    fn wait_samples(&self, n: u64, timeout: Duration) -> String {
        self.wait_for(&format!("{n} samples"), timeout, |l| field(l, "samples").is_some_and(|s| s >= n))
    }

    fn command(&mut self, c: &str) {
        let stdin = self.stdin.as_mut().unwrap();
        writeln!(stdin, "{c}").unwrap();
        stdin.flush().unwrap();
    }

    /// SIGTERM, wait for the exit, return the summary and the rest of stdout.
    fn terminate(mut self) -> (Value, String) {
        kill(Pid::from_raw(self.child.id() as i32), Signal::SIGTERM).unwrap();
        let deadline = Instant::now() + Duration::from_secs(30);
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            assert!(Instant::now() < deadline, "live did not exit after SIGTERM");
            std::thread::sleep(Duration::from_millis(20));
        };
        let rest: Vec<String> = self.lines.try_iter().collect();
        let mut stderr = String::new();
        std::io::Read::read_to_string(self.child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
        assert!(status.success(), "live failed: {status}\n{}\n{stderr}", rest.join("\n"));
        let summary: Value =
            serde_json::from_str(&std::fs::read_to_string(self.dir.join("summary.json")).unwrap()).unwrap();
        (summary, rest.join("\n"))
    }
}

/// Replay the recording and compare with the live trajectory byte for byte.
fn assert_replay_equals_live(dir: &Path) -> usize {
    let out = Command::new(BIN)
        .arg("replay")
        .arg(dir.join("raw.log"))
        .args(["--quiet", "--out"])
        .arg(dir.join("replay.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "replay failed: {}", String::from_utf8_lossy(&out.stderr));
    let live = std::fs::read(dir.join("live.csv")).unwrap();
    let replay = std::fs::read(dir.join("replay.csv")).unwrap();
    assert!(live.len() > 100);
    assert!(live == replay, "replay of the recording differs from the live trajectory");
    live.iter().filter(|&&b| b == b'\n').count() - 1
}

fn write_paced(pty: &mut Pty, lines: &[Vec<u8>], per_batch: usize, pause: Duration) {
    for batch in lines.chunks(per_batch) {
        let bytes: Vec<u8> = batch.concat();
        pty.write_all_patiently(&bytes, Duration::from_secs(10)).unwrap();
        std::thread::sleep(pause);
    }
}

#[test]
fn normal_stream_is_tracked_recorded_and_replayed_bit_for_bit() {
    let dir = TempDir::new("live-normal").unwrap();
    let lines = sim_lines(Scenario::StepAndStop, 2, 86.0, 24.0);
    let n = lines.len() as u64;
    let mut pty = Pty::open().unwrap();
    let mut live = start_live(Path::new(pty.path()), dir.path(), "0.1");
    write_paced(&mut pty, &lines[..1000], 50, Duration::from_millis(5));
    live.wait_samples(1000, Duration::from_secs(20));
    // the user's keys reach the engine and the recording
    live.command("c");
    std::thread::sleep(Duration::from_millis(100));
    live.command("r");
    std::thread::sleep(Duration::from_millis(100));
    write_paced(&mut pty, &lines[1000..], 50, Duration::from_millis(5));
    let status = live.wait_samples(n, Duration::from_secs(20));
    assert_eq!(field(&status, "rejected"), Some(0));
    let (summary, stdout) = live.terminate();
    assert!(stdout.contains("== live summary"), "{stdout}");
    let src = &summary["source"];
    assert_eq!(src["samples"], n);
    assert_eq!(src["lines_rejected"], 0);
    assert_eq!(src["losses"], 0);
    assert_eq!(summary["samples_lost"], 0);
    assert_eq!(summary["lossless_ok"], true);
    assert!(summary["engine"]["calibrations"].as_u64().unwrap() >= 2, "the `c` key recalibrated");
    let queues = summary["queues"].as_array().unwrap();
    let names: Vec<&str> = queues.iter().map(|q| q["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["input", "recorder", "trajectory", "display"]);
    for q in queues {
        assert!(q["high_water"].as_u64().unwrap() <= q["capacity"].as_u64().unwrap());
    }
    let raw = std::fs::read_to_string(dir.path().join("raw.log")).unwrap();
    assert!(raw.starts_with("# ins-record v1 source="));
    assert_eq!(raw.lines().filter(|l| l.starts_with("# recalibrate ")).count(), 1);
    assert_eq!(raw.lines().filter(|l| l.starts_with("# reset_position ")).count(), 1);
    assert_eq!(assert_replay_equals_live(dir.path()) as u64, n, "one trajectory row per sample");
}

#[test]
fn garbage_of_every_kind_keeps_every_valid_sample() {
    let dir = TempDir::new("live-garbage").unwrap();
    let good = sim_lines(Scenario::Hand, 3, 86.0, 12.0);
    let garbage: [(&[u8], &str); 9] = [
        (b"-30 1047 -2810 1 -9\r\n", "field_count"),
        (b"1 2 3 4 5 6 7 8 9 10 1 12 13\r\n", "field_count"),
        (b"\x00\x13\x7f\xff\xfe\xc3\r\n", "not_utf8"),
        (b"1 2 3 4 5 6 7 8 40000 10 0\r\n", "out_of_range"),
        (b"1 2 3 4 5 6 7 8 9 99999999999 0\r\n", "out_of_range"),
        (b"1 2 3 4 5 6 7 8 9 10 7\r\n", "out_of_range"),
        (b"1 2 3 4 5 0x6 7 8 9 10 0\r\n", "not_integer"),
        (b"\r\n", "empty"),
        (b"", "too_long"), // filled in below
    ];
    let overlong = vec![b'5'; 3000];
    let mut stream = Vec::new();
    let mut expected = std::collections::BTreeMap::<&str, u64>::new();
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        rng
    };
    for (k, line) in good.iter().enumerate() {
        stream.extend_from_slice(line);
        if k % 7 == 3 {
            let (g, reason) = garbage[(next() % garbage.len() as u64) as usize];
            if reason == "too_long" {
                stream.extend_from_slice(&overlong);
                stream.extend_from_slice(b"\r\n");
            } else {
                stream.extend_from_slice(g);
            }
            *expected.entry(reason).or_default() += 1;
        }
    }
    let mut pty = Pty::open().unwrap();
    let live = start_live(Path::new(pty.path()), dir.path(), "0.1");
    // arbitrary chunking: lines split across writes at random places
    let mut at = 0;
    while at < stream.len() {
        let n = (1 + next() % 700) as usize;
        let end = (at + n).min(stream.len());
        pty.write_all_patiently(&stream[at..end], Duration::from_secs(10)).unwrap();
        at = end;
        if next() % 4 == 0 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    live.wait_samples(good.len() as u64, Duration::from_secs(30));
    let (summary, _) = live.terminate();
    let src = &summary["source"];
    assert_eq!(src["samples"], good.len() as u64, "every valid sample delivered");
    let by_reason: std::collections::BTreeMap<String, u64> =
        serde_json::from_value(src["rejected_by_reason"].clone()).unwrap();
    let expected: std::collections::BTreeMap<String, u64> =
        expected.into_iter().map(|(r, n)| (r.to_string(), n)).collect();
    assert_eq!(by_reason, expected);
    assert_eq!(expected.len(), 6, "every kind of garbage was sent");
    assert_eq!(summary["samples_lost"], 0);
    assert_replay_equals_live(dir.path());
}

#[test]
fn device_vanishing_and_returning_resumes_the_run_with_a_gap() {
    let dir = TempDir::new("live-vanish").unwrap();
    let link = dir.path().join("ttyIMU");
    let before = sim_lines(Scenario::Table, 4, 86.0, 8.0);
    // the device rebooted: its millis start again from the firmware's boot
    let after = sim_lines(Scenario::Table, 5, 86.0, 8.0);
    let mut pty = Pty::open().unwrap();
    std::os::unix::fs::symlink(pty.path(), &link).unwrap();
    let live = start_live(&link, dir.path(), "0.1");
    write_paced(&mut pty, &before, 40, Duration::from_millis(5));
    live.wait_samples(before.len() as u64, Duration::from_secs(20));
    // unplugged in the middle of a line
    pty.write_all_patiently(b"-30 1047 -28", Duration::from_secs(1)).unwrap();
    std::thread::sleep(Duration::from_millis(50));
    drop(pty);
    std::fs::remove_file(&link).unwrap();
    live.wait_for("the loss", Duration::from_secs(10), |l| field(l, "losses") == Some(1));
    live.wait_for("a failed reconnect", Duration::from_secs(10), |l| field(l, "connected") == Some(0));
    std::thread::sleep(Duration::from_millis(400));
    // plugged in again: a new pty at the same path
    let mut pty = Pty::open().unwrap();
    std::os::unix::fs::symlink(pty.path(), &link).unwrap();
    live.wait_for("the reconnect", Duration::from_secs(10), |l| field(l, "connects") == Some(2));
    write_paced(&mut pty, &after, 40, Duration::from_millis(5));
    let total = (before.len() + after.len()) as u64;
    live.wait_samples(total, Duration::from_secs(20));
    let (summary, _) = live.terminate();
    let src = &summary["source"];
    assert_eq!(src["samples"], total, "the same run goes on after the reconnect");
    assert_eq!(src["losses"], 1);
    assert_eq!(src["connects"], 2);
    assert!(src["failed_attempts"].as_u64().unwrap() >= 1);
    assert_eq!(src["rejected_by_reason"]["partial"], 1, "the cut line is rejected, not parsed");
    assert_eq!(src["lines_rejected"], 1);
    assert!(src["down_s"].as_f64().unwrap() > 0.3);
    assert_eq!(summary["engine"]["calibrations"], 2, "a fresh start-up calibration after the gap");
    let raw = std::fs::read_to_string(dir.path().join("raw.log")).unwrap();
    assert_eq!(raw.lines().filter(|l| l.starts_with("# lost ")).count(), 1);
    assert_eq!(raw.lines().filter(|l| l.starts_with("# connected ")).count(), 2);
    assert_eq!(raw.lines().filter(|l| l.starts_with("# partial ")).count(), 1);
    assert_eq!(assert_replay_equals_live(dir.path()) as u64, total);
    // time runs on across the gap
    let (_, rows) = ins_tests::read_trajectory(&dir.path().join("live.csv")).unwrap();
    assert!(rows.windows(2).all(|w| w[1][0] >= w[0][0]));
    let t_gap = rows[before.len()][0] - rows[before.len() - 1][0];
    assert!(t_gap > 0.3, "the gap shows in the time column: {t_gap}");
}

#[test]
fn sustained_1khz_for_a_minute_loses_nothing() {
    let dir = TempDir::new("live-1khz").unwrap();
    let seconds = 60.0;
    let lines = sim_lines(Scenario::Table, 6, 1000.0, seconds);
    let n = lines.len() as u64;
    assert!(n >= 59_000, "{n}");
    let mut pty = Pty::open().unwrap();
    let live = start_live(Path::new(pty.path()), dir.path(), "1");
    std::thread::sleep(Duration::from_millis(200));
    let start = Instant::now();
    for (k, line) in lines.iter().enumerate() {
        let due = start + Duration::from_secs_f64(k as f64 / 1000.0);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
        pty.write_all_patiently(line, Duration::from_secs(10)).unwrap();
    }
    let took = start.elapsed().as_secs_f64();
    assert!(took < seconds * 1.1, "the feeder kept the pace: {took:.1} s");
    let status = live.wait_samples(n, Duration::from_secs(20));
    assert_eq!(field(&status, "lost"), Some(0));
    let (summary, _) = live.terminate();
    assert_eq!(summary["source"]["samples"], n);
    assert_eq!(summary["samples_lost"], 0, "the recorder never loses a sample");
    let rec = summary["queues"].as_array().unwrap().iter().find(|q| q["name"] == "recorder").unwrap().clone();
    assert_eq!(rec["lost"], 0);
    assert_eq!(rec["pushed"].as_u64().unwrap(), n + 1, "every line and the connect event");
    let raw = std::fs::read_to_string(dir.path().join("raw.log")).unwrap();
    let data = raw.lines().filter(|l| !l.starts_with('#')).count() as u64;
    assert_eq!(data, n, "every line is in the recording");
    let rate = summary["source"]["device_rate_hz"].as_f64().unwrap();
    assert!((rate - 1000.0).abs() < 50.0, "{rate}");
    assert_replay_equals_live(dir.path());
}

/// Issue 21: `live --mcap` at 1 kHz over a pty keeps every sample: the MCAP
/// logger's ring is lossless, every line is in the file in order, its replay
/// is the live run bit for bit, and the log times are the host's wall clock
/// (epoch times within the run, never going back).
#[test]
fn mcap_at_1khz_holds_every_sample() {
    let dir = TempDir::new("live-mcap-1khz").unwrap();
    let seconds = 20.0;
    let lines = sim_lines(Scenario::StepAndStop, 7, 1000.0, seconds);
    let n = lines.len() as u64;
    let mcap_path = dir.path().join("live.mcap");
    let mut pty = Pty::open().unwrap();
    let wall =
        || std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64;
    let before = wall();
    let live = start_live_with(
        Path::new(pty.path()),
        dir.path(),
        "1",
        &[OsStr::new("--mcap"), mcap_path.as_os_str()],
    );
    std::thread::sleep(Duration::from_millis(200));
    let start = Instant::now();
    for (k, line) in lines.iter().enumerate() {
        let due = start + Duration::from_secs_f64(k as f64 / 1000.0);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
        pty.write_all_patiently(line, Duration::from_secs(10)).unwrap();
    }
    let took = start.elapsed().as_secs_f64();
    assert!(took < seconds * 1.1, "the feeder kept the pace: {took:.1} s");
    live.wait_samples(n, Duration::from_secs(20));
    let (summary, _) = live.terminate();
    let after = wall();
    assert_eq!(summary["source"]["samples"], n);
    assert_eq!(summary["samples_lost"], 0);
    let q = summary["queues"].as_array().unwrap().iter().find(|q| q["name"] == "mcap").unwrap().clone();
    assert_eq!(q["policy"], "block", "lossless");
    assert_eq!((q["lost"].as_u64(), q["dropped"].as_u64()), (Some(0), Some(0)), "{q}");
    assert_eq!(summary["mcap"]["messages"]["/ins/raw"], n);

    let rec = ins_serial::read_file(&mcap_path, ins_serial::Format::Auto, &Default::default()).unwrap();
    assert_eq!(rec.records.len() as u64, n, "every sample is in the file");
    assert!(rec.rejected_counts.is_empty(), "a complete file");
    for (r, line) in rec.records.iter().zip(&lines) {
        let sent = ins_serial::arduino::parse_line(std::str::from_utf8(line).unwrap().trim()).unwrap();
        assert_eq!(r.raw, Some(sent), "line {}", r.line);
    }
    let bytes = std::fs::read(&mcap_path).unwrap();
    let mut last = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/ins/input" {
            assert!(m.log_time >= last && m.log_time >= before && m.log_time <= after, "host wall clock");
            last = m.log_time;
        }
    }
    // the MCAP file rebuilds the live run
    let out = Command::new(BIN)
        .arg("replay")
        .arg(&mcap_path)
        .args(["--quiet", "--out"])
        .arg(dir.path().join("mcap.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "replay failed: {}", String::from_utf8_lossy(&out.stderr));
    let live = std::fs::read(dir.path().join("live.csv")).unwrap();
    assert!(live == std::fs::read(dir.path().join("mcap.csv")).unwrap(), "the MCAP replay is the live run");
}

/// 2D path length of trajectory rows (time, E, N, ...).
fn path_2d(rows: &[Vec<f64>]) -> f64 {
    rows.windows(2).map(|w| (w[1][1] - w[0][1]).hypot(w[1][2] - w[0][2])).sum()
}

/// The thesis' board reset while the port stays open: its `millis()` starts
/// again from zero half-way through the x-io short walk (sent as Arduino
/// lines at ±16 g / ±2000 °/s sensitivities). `live` re-anchors the clock,
/// counts the restart and keeps integrating: the second half's path is the
/// one the same lines give without the reset (before: 0.30 m of 22 m, the
/// second half frozen as duplicates, with no notice).
#[test]
fn a_device_clock_restart_mid_walk_keeps_the_walk_tracked() {
    let Some(data) = shared_data("a_device_clock_restart_mid_walk_keeps_the_walk_tracked") else { return };
    let dir = TempDir::new("live-restart").unwrap();
    let cfg_path = dir.path().join("cfg.toml");
    let cfg_text = "[units]\nacc_g_per_lsb = 0.00048828125\ngyr_dps_per_lsb = 0.06103515625\n\
                    [attitude]\nmag_heading = \"never\"\n";
    std::fs::write(&cfg_path, cfg_text).unwrap();
    let cfg = ins_core::Config::from_toml(cfg_text).unwrap();
    let rec = ins_serial::read_file(&data.join("xio_short_walk.csv"), ins_serial::Format::Auto, &cfg.units)
        .unwrap();
    let samples: Vec<ins_core::Sample> = rec.samples().copied().collect();
    let half = samples.len() / 2;
    let t_half = samples[half].time_s;
    let line = |s: &ins_core::Sample, millis: f64| {
        format_line(&cfg.units.to_raw(s, Some(millis.round() as u32))).into_bytes()
    };
    // the reference: the same lines with the clock running on
    let clean: Vec<Vec<u8>> = samples.iter().map(|s| line(s, 100_000.0 + 1000.0 * s.time_s)).collect();
    let restarted: Vec<Vec<u8>> = samples
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let ms =
                if k < half { 100_000.0 + 1000.0 * s.time_s } else { 5.0 + 1000.0 * (s.time_s - t_half) };
            line(s, ms)
        })
        .collect();
    let clean_bytes = clean.concat();
    let mut reader =
        ins_serial::SampleReader::new(&clean_bytes[..], ins_serial::Format::Arduino, cfg.units).unwrap();
    let reference: Vec<ins_core::Sample> = reader.by_ref().map(|r| r.unwrap().sample).collect();
    let mut engine = ins_core::Engine::new(cfg.clone()).unwrap();
    let out = ins_core::engine::run_all(&mut engine, &reference);
    let rows: Vec<Vec<f64>> = out.iter().map(|o| vec![o.time_s, o.position_m.x, o.position_m.y]).collect();
    let want = path_2d(&rows[half..]);

    let mut pty = Pty::open().unwrap();
    let mut args = vec!["--config"];
    let cfg_arg = cfg_path.display().to_string();
    args.push(&cfg_arg);
    let live = start_live_with(Path::new(pty.path()), dir.path(), "0.2", &args);
    write_paced(&mut pty, &restarted, 100, Duration::from_millis(5));
    let status = live.wait_samples(samples.len() as u64, Duration::from_secs(60));
    assert_eq!(field(&status, "clock_restarts"), Some(1), "{status}");
    let (summary, _) = live.terminate();
    assert_eq!(summary["engine"]["clock_restarts"], 1, "{}", summary["engine"]);
    // the device monitor re-anchors too: no storm of duplicates after the reset
    let src = &summary["source"];
    assert_eq!(src["clock_restarts"], 1, "{src}");
    assert!(src["duplicates"].as_u64().unwrap() < 300, "{src}");
    let (_, rows) = ins_tests::read_trajectory(&dir.path().join("live.csv")).unwrap();
    assert_eq!(rows.len(), samples.len());
    let got = path_2d(&rows[half..]);
    eprintln!("second half after the reset: path {got:.2} m, without the reset {want:.2} m");
    assert!(want > 15.0, "the reference walks: {want} m");
    assert!((got - want).abs() < 0.05 * want, "second half {got} m, without the reset {want} m");
}
