//! Output files that survive an interruption, and outputs that are refused or
//! fail loudly (issue 20: Ctrl-C on `replay`, `/dev/full`, an output that is
//! the input or another output).

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_tests::{TempDir, shared_data};
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");

/// A still recording of `n` samples at 100 Hz.
fn still_csv(dir: &Path, n: usize) -> PathBuf {
    let p = dir.join("still_imu.csv");
    let mut text = String::from(
        "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)\n",
    );
    for k in 0..n {
        text.push_str(&format!("{},0,0,0,0,0,1\n", k as f64 * 0.01));
    }
    std::fs::write(&p, text).unwrap();
    p
}

fn replay(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(BIN).arg("replay").arg("--quiet").args(args).output().expect("run ins-cli")
}

fn os<S: AsRef<std::ffi::OsStr> + ?Sized>(s: &S) -> &std::ffi::OsStr {
    s.as_ref()
}

/// Every line ends with a newline and has the header's 14 fields of numbers.
fn complete_rows(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.ends_with('\n'), "{} ends mid-row", path.display());
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("time_s,"));
    let mut n = 0;
    for l in lines {
        let fields: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(fields.len(), 14, "{l}");
        n += 1;
    }
    n
}

#[test]
fn replay_interrupted_by_sigint_or_sigterm_completes_its_files() {
    let Some(data) = shared_data("replay_interrupted_by_sigint_or_sigterm_completes_its_files") else {
        return;
    };
    for (signal, code, name) in [(Signal::SIGINT, 130, "SIGINT"), (Signal::SIGTERM, 143, "SIGTERM")] {
        let dir = TempDir::new("signals").unwrap();
        let (out, summary, mcap) =
            (dir.path().join("o.csv"), dir.path().join("s.json"), dir.path().join("m.mcap"));
        let mut child = Command::new(BIN)
            .arg("replay")
            .arg(data.join("xio_short_walk.csv"))
            .args([os("--out"), out.as_os_str(), os("--summary"), summary.as_os_str()])
            .args([os("--mcap"), mcap.as_os_str(), os("--speed"), os("2")])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        kill(Pid::from_raw(child.id() as i32), signal).unwrap();
        let deadline = Instant::now() + Duration::from_secs(20);
        while child.try_wait().unwrap().is_none() {
            assert!(Instant::now() < deadline, "replay did not stop after {name}");
            std::thread::sleep(Duration::from_millis(20));
        }
        let result = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(code), "{name}: {stderr}");
        assert!(stderr.contains(name), "{stderr}");
        // the summary: written, and it says why the run is short
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
        assert_eq!(s["interrupted_by"], name);
        let read = s["samples_read"].as_u64().unwrap();
        assert!(read > 0 && read < 16539, "{read} samples before {name}");
        // every sample read has its complete row
        assert_eq!(complete_rows(&out) as u64, read);
        assert_eq!(s["navigation"]["outputs"].as_u64(), Some(read));
        // the MCAP file was finished: it has its summary section
        let bytes = std::fs::read(&mcap).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
        assert!(summary.stats.is_some_and(|st| st.message_count > 0));
        assert!(mcap::MessageStream::new(&bytes).unwrap().all(|m| m.is_ok()));
    }
}

#[test]
fn a_full_disk_is_an_error_naming_the_file() {
    let dir = TempDir::new("full").unwrap();
    let input = still_csv(dir.path(), 300);
    for option in ["--summary", "--out", "--smoothed-out"] {
        let r = replay(&[input.as_os_str(), os(option), os("/dev/full")]);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{option} /dev/full succeeded");
        assert!(stderr.contains("/dev/full") && stderr.contains("No space left"), "{option}: {stderr}");
    }
    let r = Command::new(BIN).arg("eval").arg(&input).args(["--json", "/dev/full"]).output().unwrap();
    assert!(!r.status.success() && String::from_utf8_lossy(&r.stderr).contains("/dev/full"));
}

#[test]
fn replay_refuses_to_overwrite_its_input() {
    let dir = TempDir::new("overwrite").unwrap();
    let input = still_csv(dir.path(), 300);
    let before = std::fs::read(&input).unwrap();
    let spelled = dir.path().join(".").join("still_imu.csv");
    for option in ["--out", "--summary", "--mcap", "--smoothed-out"] {
        for target in [&input, &spelled] {
            let r = replay(&[input.as_os_str(), os(option), target.as_os_str()]);
            let stderr = String::from_utf8_lossy(&r.stderr);
            assert!(!r.status.success() && stderr.contains("is the input"), "{option}: {stderr}");
            assert_eq!(std::fs::read(&input).unwrap(), before, "{option} overwrote the input");
        }
    }
}

#[test]
fn two_outputs_in_one_file_are_refused_before_anything_is_written() {
    let dir = TempDir::new("same").unwrap();
    let input = still_csv(dir.path(), 300);
    let x = dir.path().join("x");
    let x2 = dir.path().join(".").join("x");
    for (a, b) in
        [("--out", "--summary"), ("--summary", "--mcap"), ("--out", "--smoothed-out"), ("--mcap", "--out")]
    {
        let r = replay(&[input.as_os_str(), os(a), x.as_os_str(), os(b), x2.as_os_str()]);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success() && stderr.contains("same file"), "{a} {b}: {stderr}");
        assert!(!x.exists(), "{a} {b}: something was written");
    }
    // distinct outputs, and /dev/null twice, are fine
    let r = replay(&[
        input.as_os_str(),
        os("--out"),
        x.as_os_str(),
        os("--summary"),
        os("/dev/null"),
        os("--smoothed-out"),
        os("/dev/null"),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(complete_rows(&x), 300);
}

/// A walk-like recording of `n` samples at 400 Hz (the x-io short walk's rows
/// repeated, re-timed), written to `path`.
fn long_recording(data: &Path, path: &Path, n: usize) {
    let text = std::fs::read_to_string(data.join("xio_short_walk.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let rows: Vec<&str> = lines.map(|l| l.split_once(',').unwrap().1).collect();
    let mut out = String::with_capacity(n * 80);
    out.push_str(header);
    out.push('\n');
    for k in 0..n {
        out.push_str(&format!("{:.4},{}\n", k as f64 / 400.0, rows[k % rows.len()]));
    }
    std::fs::write(path, out).unwrap();
}

/// The peak resident memory of a command, kB, sampled from /proc while it runs.
fn peak_rss_kb(cmd: &mut Command) -> u64 {
    let mut child = cmd.stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let status = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    while child.try_wait().unwrap().is_none() {
        if let Ok(s) = std::fs::read_to_string(&status)
            && let Some(kb) = s.lines().find_map(|l| l.strip_prefix("VmHWM:"))
        {
            peak = peak.max(kb.trim().trim_end_matches("kB").trim().parse().unwrap_or(0));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(child.wait().unwrap().success());
    peak
}

#[test]
fn replay_and_eval_memory_does_not_grow_with_the_recording() {
    let Some(data) = shared_data("replay_and_eval_memory_does_not_grow_with_the_recording") else { return };
    let dir = TempDir::new("rss").unwrap();
    let mut peaks = Vec::new();
    for n in [20_000, 100_000] {
        let input = dir.path().join(format!("walk{n}_imu.csv"));
        long_recording(&data, &input, n);
        let (out, summary) = (dir.path().join("o.csv"), dir.path().join("s.json"));
        let replay = peak_rss_kb(Command::new(BIN).arg("replay").arg(&input).args([
            os("--out"),
            out.as_os_str(),
            os("--summary"),
            summary.as_os_str(),
        ]));
        // a truth beside it (the trajectory itself) for the metrics' passes
        let traj = std::fs::read_to_string(&out).unwrap();
        let mut truth = String::from("Time (s),X (m),Y (m),Z (m),Still vicon\n");
        for l in traj.lines().skip(1) {
            let f: Vec<&str> = l.split(',').collect();
            truth.push_str(&format!("{},{},{},{},{}\n", f[0], f[1], f[2], f[3], f[11]));
        }
        std::fs::write(dir.path().join(format!("walk{n}_truth.csv")), truth).unwrap();
        let eval = peak_rss_kb(Command::new(BIN).arg("eval").arg(&input));
        peaks.push((n, replay, eval));
    }
    // 80,000 more samples: in memory (main 023b968, about 134 and 420 bytes
    // per sample) that was over 10 MB more for replay and over 30 MB for eval
    let (small, large) = (peaks[0], peaks[1]);
    assert!(large.1 < small.1 + 4_000, "replay grows with the recording: {peaks:?} (samples, kB, kB)");
    assert!(large.2 < small.2 + 4_000, "eval grows with the recording: {peaks:?} (samples, kB, kB)");
}
