//! The sinks read back: MCAP files through the `mcap` reader, `.rrd` files
//! through rerun's decoder (feature `rerun`), report PNGs through `png`.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_cli::sinks::cdr;
use ins_tests::{TempDir, read_trajectory, shared_data};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");

fn run(args: &[&std::ffi::OsStr]) -> std::process::Output {
    let out = Command::new(BIN).args(args).output().expect("run ins-cli");
    assert!(out.status.success(), "ins-cli {:?} failed: {}", args, String::from_utf8_lossy(&out.stderr));
    out
}

fn os(s: &str) -> &std::ffi::OsStr {
    std::ffi::OsStr::new(s)
}

/// A simulated Arduino recording (raw lines with millis).
fn simulated(dir: &TempDir, seconds: &str) -> PathBuf {
    let log = dir.path().join("walk.log");
    run(&[
        os("simulate"),
        os("step-and-stop"),
        os("--out"),
        log.as_os_str(),
        os("--duration"),
        os(seconds),
        os("--quiet"),
    ]);
    log
}

fn replay(input: &Path, out: &Path, extra: &[&std::ffi::OsStr]) -> serde_json::Value {
    let summary = out.with_extension("json");
    let mut args = vec![os("replay"), input.as_os_str(), os("--out"), out.as_os_str()];
    args.extend([os("--summary"), summary.as_os_str(), os("--quiet")]);
    args.extend_from_slice(extra);
    run(&args);
    serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap()
}

struct McapContents {
    topics: BTreeMap<String, (String, String, String)>, // topic → (schema, schema encoding, message encoding)
    counts: BTreeMap<String, u64>,
    navigation: Vec<serde_json::Value>,
    tf: Vec<serde_json::Value>,
    imu: Vec<cdr::Imu>,
    raw_lines: Vec<u64>,
    /// Log time of the first `/ins/input` message, ns, and its sample time, s.
    start: (u64, f64),
    /// Log times per topic, in file order.
    times: BTreeMap<String, Vec<u64>>,
    profile: String,
}

/// The wall clock, Unix ns.
fn unix_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64
}

/// Nanoseconds of a CDR stamp.
fn stamp_ns(s: &cdr::Stamp) -> i128 {
    i128::from(s.sec) * 1_000_000_000 + i128::from(s.nanosec)
}

fn read_mcap(path: &Path) -> McapContents {
    read_mcap_compressed(path, "lz4")
}

fn read_mcap_compressed(path: &Path, compression: &str) -> McapContents {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("the file has a summary");
    assert!(!summary.chunk_indexes.is_empty(), "chunked and indexed");
    for ci in &summary.chunk_indexes {
        assert_eq!(ci.compression, compression);
    }
    let mut c = McapContents {
        topics: BTreeMap::new(),
        counts: BTreeMap::new(),
        navigation: Vec::new(),
        tf: Vec::new(),
        imu: Vec::new(),
        raw_lines: Vec::new(),
        start: (0, f64::NAN),
        times: BTreeMap::new(),
        profile: String::new(),
    };
    for r in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let mcap::records::Record::Header(h) = r.unwrap() {
            c.profile = h.profile;
            break;
        }
    }
    let stats = summary.stats.as_ref().expect("statistics");
    for (id, ch) in &summary.channels {
        let schema = ch.schema.as_ref().expect("every channel has a schema");
        c.topics.insert(
            ch.topic.clone(),
            (schema.name.clone(), schema.encoding.clone(), ch.message_encoding.clone()),
        );
        c.counts.insert(ch.topic.clone(), stats.channel_message_counts.get(id).copied().unwrap_or(0));
    }
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        c.times.entry(m.channel.topic.clone()).or_default().push(m.log_time);
        assert_eq!(m.log_time, m.publish_time);
        match m.channel.topic.as_str() {
            "/ins/input" if c.start.1.is_nan() => {
                let i = ins_serial::mcap::InputMessage::parse_cdr(&m.data).unwrap();
                c.start = (m.log_time, i.time_s);
            }
            "/ins/navigation" => c.navigation.push(serde_json::from_slice(&m.data).unwrap()),
            "/tf" => c.tf.push(serde_json::from_slice(&m.data).unwrap()),
            "/imu" => c.imu.push(cdr::decode_imu(&m.data).unwrap()),
            "/ins/raw" => {
                let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                c.raw_lines.push(v["line"].as_u64().unwrap());
            }
            _ => {}
        }
    }
    c
}

/// A JSON output number (rounded to f32) against the trajectory CSV's (6
/// decimals for positions and velocities, 8 for quaternions).
fn close_f32(logged: &serde_json::Value, x: f64) -> bool {
    let v = logged.as_f64().unwrap();
    (v - x).abs() <= 6e-7 + 1e-7 * x.abs()
}

/// The decoded output messages agree with the trajectory CSV of the same run
/// (columns: t, E N U, vE vN vU, qw qx qy qz, ...): `/imu` has every output,
/// `/ins/navigation` and `/tf` the first, the last, and those of the default
/// `--viz-rate` (50 Hz of sensor time) between.
/// `replay_clock`: log times (and the stamps, which carry them) are the start
/// time plus the sensor time since the first input; otherwise (live) the
/// host's clock, checked by the caller.
fn outputs_match_trajectory(c: &McapContents, rows: &[Vec<f64>], replay_clock: bool) {
    assert_eq!(c.imu.len(), rows.len());
    let duration = rows[rows.len() - 1][0] - rows[0][0];
    let expect = (duration * 50.0).floor() as usize + 1;
    assert!((expect..=expect + 2).contains(&c.navigation.len()), "{} vs {expect}", c.navigation.len());
    assert_eq!(c.tf.len(), c.navigation.len());
    let index: Vec<usize> = c.navigation.iter().map(|n| n["index"].as_u64().unwrap() as usize).collect();
    assert_eq!((index[0], index[index.len() - 1]), (0, rows.len() - 1), "first and last output");
    assert!(index.windows(2).all(|w| w[0] < w[1]));
    let nav = c.navigation.len();
    for j in [0, nav / 3, nav / 2, nav - 1] {
        let k = index[j];
        let (nav, tf, row) = (&c.navigation[j], &c.tf[j], &rows[k]);
        assert!((nav["time_s"].as_f64().unwrap() - row[0]).abs() <= 5e-7);
        for j in 0..3 {
            assert!(close_f32(&nav["position_enu_m"][j], row[1 + j]), "{nav} vs {row:?}");
            assert!(close_f32(&nav["velocity_enu_mps"][j], row[4 + j]), "{nav} vs {row:?}");
        }
        for (j, key) in ["x", "y", "z"].into_iter().enumerate() {
            assert!(close_f32(&tf["translation"][key], row[1 + j]), "{tf} vs {row:?}");
        }
        for (j, key) in ["w", "x", "y", "z"].into_iter().enumerate() {
            assert!(close_f32(&tf["rotation"][key], row[7 + j]), "{tf} vs {row:?}");
        }
        assert_eq!(
            (tf["parent_frame_id"].as_str(), tf["child_frame_id"].as_str()),
            (Some("enu"), Some("imu"))
        );
        // stamps are log times: the start time at the first input's sensor time
        let (start_ns, t0) = c.start;
        let since = |ns: i128| (ns - i128::from(start_ns)) as f64 * 1e-9 + t0;
        let tf_ns = i128::from(tf["timestamp"]["sec"].as_u64().unwrap()) * 1_000_000_000
            + i128::from(tf["timestamp"]["nsec"].as_u64().unwrap());
        let imu = &c.imu[k];
        if replay_clock {
            assert!((since(tf_ns) - row[0]).abs() <= 6e-7);
            assert!((since(stamp_ns(&imu.stamp)) - nav["time_s"].as_f64().unwrap()).abs() < 1e-6);
            assert!((since(stamp_ns(&imu.stamp)) - row[0]).abs() < 1e-6);
        }
        assert_eq!(imu.frame_id, "imu");
        let q = [row[8], row[9], row[10], row[7]]; // x y z w
        for j in 0..4 {
            assert!((imu.orientation[j] - q[j]).abs() < 1e-7, "{:?} vs {q:?}", imu.orientation);
        }
    }
}

/// The channels that get every sample (the others: `--viz-rate`).
const FULL_RATE: [&str; 4] = ["/ins/raw", "/ins/input", "/imu", "/imu/mag"];

/// Every channel has one message per sample, or, rate-limited, as many as
/// `/ins/navigation` (`/ins/state` at least as many: it adds state changes).
fn channel_counts(c: &McapContents, n: u64) {
    let nav = c.counts["/ins/navigation"];
    assert!(nav < n, "rate-limited: {nav} of {n}");
    for (topic, &count) in &c.counts {
        match topic.as_str() {
            t if FULL_RATE.contains(&t) => assert_eq!(count, n, "{topic}: one message per sample"),
            "/ins/state" => assert!(count >= nav, "{topic}: {count}"),
            _ => assert_eq!(count, nav, "{topic}"),
        }
    }
}

/// Read the MCAP file of an Arduino run of `n` samples and check its channel
/// list, schemas and message counts against [`ARDUINO_CHANNELS`].
fn read_arduino_mcap(path: &Path, n: u64) -> McapContents {
    let c = read_mcap(path);
    assert_eq!(c.topics.len(), ARDUINO_CHANNELS.len(), "{:?}", c.topics.keys());
    for (topic, schema, schema_enc, enc) in ARDUINO_CHANNELS {
        assert_eq!(c.topics[topic], (schema.into(), schema_enc.into(), enc.into()), "{topic}");
    }
    channel_counts(&c, n);
    c
}

/// Every channel the logger writes for Arduino input, with its schema and encodings.
const ARDUINO_CHANNELS: [(&str, &str, &str, &str); 9] = [
    ("/ins/raw", "ins.RawSample", "jsonschema", "json"),
    ("/ins/input", "ins_msgs/msg/InputSample", "ros2msg", "cdr"),
    ("/imu", "sensor_msgs/msg/Imu", "ros2msg", "cdr"),
    ("/imu/mag", "sensor_msgs/msg/MagneticField", "ros2msg", "cdr"),
    ("/ins/attitude", "ins.Attitude", "jsonschema", "json"),
    ("/ins/navigation", "ins.Navigation", "jsonschema", "json"),
    ("/ins/state", "ins.MotionState", "jsonschema", "json"),
    ("/ins/pose", "foxglove.PoseInFrame", "jsonschema", "json"),
    ("/tf", "foxglove.FrameTransform", "jsonschema", "json"),
];

fn trajectories_match(a: &[Vec<f64>], b: &[Vec<f64>]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x, y, "the MCAP replay reproduces the original run");
    }
}

/// Arduino input: the raw channel, the CDR IMU, the Foxglove channels; the
/// replay of the MCAP file reproduces the original trajectory exactly.
#[test]
fn mcap_of_an_arduino_run_reads_back_and_replays_identically() {
    let dir = TempDir::new("mcap-arduino").unwrap();
    let log = simulated(&dir, "40");
    let mcap_path = dir.path().join("run.mcap");
    let s = replay(&log, &dir.path().join("traj.csv"), &[os("--mcap"), mcap_path.as_os_str()]);
    let n = s["samples_read"].as_u64().unwrap();
    let (_, rows) = read_trajectory(&dir.path().join("traj.csv")).unwrap();
    assert_eq!(rows.len() as u64, n);

    let c = read_arduino_mcap(&mcap_path, n);
    assert_eq!(s["sinks"]["mcap"]["total_messages"].as_u64().unwrap(), c.counts.values().sum::<u64>());
    assert_eq!(s["sinks"]["mcap"]["dropped_frames"].as_u64().unwrap(), 0, "replay never drops");
    // decoded messages agree with the trajectory the same run wrote
    outputs_match_trajectory(&c, &rows, true);
    // MCAP as input: auto-detected, rebuilt from the raw channel
    let s2 = replay(&mcap_path, &dir.path().join("traj2.csv"), &[]);
    assert_eq!(s2["format"], "mcap");
    let (_, rows2) = read_trajectory(&dir.path().join("traj2.csv")).unwrap();
    trajectories_match(&rows, &rows2);
}

/// `live --sim` with `--mcap` (and `--rrd` with the rerun feature): the file
/// reads back with every channel and one message per sample, its outputs match
/// the live trajectory, and replaying it reproduces the live run bit for bit.
#[test]
fn live_sim_mcap_reads_back_and_replays_the_live_run() {
    let dir = TempDir::new("mcap-live").unwrap();
    let mcap_path = dir.path().join("live.mcap");
    let traj = dir.path().join("live.csv");
    let summary = dir.path().join("live.json");
    let rrd = dir.path().join("live.rrd");
    let mut args = vec![os("live"), os("--sim"), os("step-and-stop"), os("--duration"), os("20")];
    args.extend([os("--speed"), os("5"), os("--plain"), os("--mcap"), mcap_path.as_os_str()]);
    args.extend([os("--out"), traj.as_os_str(), os("--summary"), summary.as_os_str()]);
    if cfg!(feature = "rerun") {
        args.extend([os("--rrd"), rrd.as_os_str()]);
    }
    let wall_before = unix_ns();
    let out = Command::new(BIN).args(&args).stdin(Stdio::null()).output().unwrap();
    assert!(
        out.status.success(),
        "live failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let n = s["source"]["samples"].as_u64().unwrap();
    assert!(n > 1000, "20 s at 86 Hz: {n} samples");
    let queue = |name: &str| s["queues"].as_array().unwrap().iter().find(|q| q["name"] == name).cloned();
    let q = queue("mcap").expect("an mcap queue");
    assert_eq!(q["policy"], "block", "the logger is lossless, as the recorder");
    assert_eq!(q["dropped"].as_u64().unwrap(), 0);
    let (_, rows) = read_trajectory(&traj).unwrap();
    assert_eq!(rows.len() as u64, n);

    let c = read_arduino_mcap(&mcap_path, n);
    assert_eq!(s["mcap"]["total_messages"].as_u64().unwrap(), c.counts.values().sum::<u64>());
    assert!(c.raw_lines.windows(2).all(|w| w[0] < w[1]), "raw lines in order");
    outputs_match_trajectory(&c, &rows, false);
    // log times are the host's wall clock at each sample's arrival: within
    // the run, never going back on a channel
    let (t_start, t_end) = (wall_before, unix_ns());
    for topic in ["/ins/input", "/imu"] {
        let times = &c.times[topic];
        assert!(times.windows(2).all(|w| w[0] <= w[1]), "{topic}: monotonic");
        assert!(times[0] >= t_start && times[times.len() - 1] <= t_end, "{topic}: within the run");
    }
    // the raw channel rebuilds the live input: its replay is the live run
    let s2 = replay(&mcap_path, &dir.path().join("replayed.csv"), &[]);
    assert_eq!(s2["samples_read"].as_u64().unwrap(), n);
    let (_, rows2) = read_trajectory(&dir.path().join("replayed.csv")).unwrap();
    trajectories_match(&rows, &rows2);

    #[cfg(feature = "rerun")]
    {
        let r = &s["rerun"];
        let dropped = queue("rerun").unwrap()["dropped"].as_u64().unwrap();
        let outputs = r["outputs_logged"].as_u64().unwrap();
        let inputs = r["inputs_logged"].as_u64().unwrap();
        assert_eq!(dropped, 0, "2 events per sample, far below the ring's 16384");
        assert_eq!((inputs, outputs), (n, n));
        let rows = ins_cli::sinks::rerun::rrd_rows(&rrd).unwrap();
        let rows: BTreeMap<String, u64> =
            rows.into_iter().map(|(k, v)| (k.trim_start_matches('/').to_string(), v)).collect();
        let viz = r["viz_logged"].as_u64().unwrap();
        // 50 Hz of an 86 Hz sensor's time (the live run is 5 times as fast)
        assert!(viz > outputs / 2 && viz < outputs * 2 / 3, "--viz-rate 50: {viz} of {outputs}");
        assert_eq!(rows["world/imu"], viz + 1, "transforms + the static axis length");
        assert_eq!(rows["plots/raw/acc"], inputs + 1);
        assert_eq!(rows["plots/position"], outputs + 1);
    }
}

/// `--mcap-compression none` and `--viz-rate 0`: uncompressed chunks, every
/// channel at every sample, the same run.
#[test]
fn mcap_uncompressed_every_sample() {
    let dir = TempDir::new("mcap-none").unwrap();
    let log = simulated(&dir, "10");
    let mcap_path = dir.path().join("run.mcap");
    let args = [os("--mcap"), mcap_path.as_os_str(), os("--mcap-compression"), os("none")];
    let s = replay(&log, &dir.path().join("traj.csv"), &[&args[..], &[os("--viz-rate"), os("0")]].concat());
    let n = s["samples_read"].as_u64().unwrap();
    let c = read_mcap_compressed(&mcap_path, "");
    for (topic, ..) in ARDUINO_CHANNELS {
        assert_eq!(c.counts[topic], n, "{topic}: every sample");
    }
    let s2 = replay(&mcap_path, &dir.path().join("traj2.csv"), &[]);
    assert_eq!(s2["samples_read"].as_u64().unwrap(), n);
    let (_, a) = read_trajectory(&dir.path().join("traj.csv")).unwrap();
    let (_, b) = read_trajectory(&dir.path().join("traj2.csv")).unwrap();
    trajectories_match(&a, &b);
    let out = Command::new(BIN).args([os("replay"), log.as_os_str(), os("--viz-rate=-1")]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a rate in Hz"));
}

/// CSV input on real data: no raw channel, the input channel rebuilds the run.
#[test]
fn mcap_of_a_csv_run_replays_identically() {
    let Some(data) = shared_data("mcap_of_a_csv_run_replays_identically") else { return };
    let dir = TempDir::new("mcap-csv").unwrap();
    let mcap_path = dir.path().join("walk.mcap");
    let s = replay(
        &data.join("xio_short_walk.csv"),
        &dir.path().join("a.csv"),
        &[os("--mcap"), mcap_path.as_os_str()],
    );
    let c = read_mcap(&mcap_path);
    assert!(!c.topics.contains_key("/ins/raw"), "CSV input has no raw channel");
    assert_eq!(c.counts["/ins/input"], s["samples_read"].as_u64().unwrap());
    replay(&mcap_path, &dir.path().join("b.csv"), &[]);
    let (_, a) = read_trajectory(&dir.path().join("a.csv")).unwrap();
    let (_, b) = read_trajectory(&dir.path().join("b.csv")).unwrap();
    trajectories_match(&a, &b);
}

/// `python3` with the `mcap` package (1.x), or `None` (skipping, visibly,
/// outside CI; CI's venv installs it, see .ci/run).
fn python_with_mcap(test: &str) -> Option<String> {
    let ok =
        Command::new("python3").args(["-c", "import mcap.reader"]).output().is_ok_and(|o| o.status.success());
    if ok {
        return Some("python3".into());
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{test}: CI=true needs python3 with the mcap package (the .ci/run venv provides it)");
    }
    eprintln!("SKIP (python part of) {test}: python3 with the mcap package not available (pip install mcap)");
    None
}

/// Messages the Python `mcap` reader gets from `path`: `default`, the seekable
/// `make_reader` with its default options (log-time order, the summary's
/// indexes); `linear`, its documented reader for a file without summary, the
/// stream reader in file order (`NonSeekingReader`, `log_time_order=False`),
/// up to the cut (where it raises `EndOfFile`). Returns (messages, how it ended).
fn python_read(py: &str, path: &Path, how: &str) -> (u64, String) {
    const SCRIPT: &str = r#"
import sys
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
path, how = sys.argv[1], sys.argv[2]
n, end = 0, "end"
with open(path, "rb") as f:
    try:
        if how == "default":
            it = make_reader(f).iter_messages()
        else:
            it = NonSeekingReader(f).iter_messages(log_time_order=False)
        for _schema, _channel, _message in it:
            n += 1
    except McapError as e:
        end = type(e).__name__
print(n, end)
"#;
    let out = Command::new(py).args(["-c", SCRIPT]).arg(path).arg(how).output().unwrap();
    assert!(out.status.success(), "python: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let (n, end) = text.trim().split_once(' ').unwrap();
    (n.parse().unwrap(), end.to_string())
}

/// Messages a linear read of the whole records of an MCAP file gets.
fn linear_messages(bytes: &[u8]) -> u64 {
    let prefix = ins_serial::mcap::readable_prefix(bytes);
    let options = mcap::read::Options::IgnoreEndMagic.into();
    mcap::MessageStream::new_with_options(prefix, options).unwrap().map_while(Result::ok).count() as u64
}

/// Issue 20 #6: a replay logging MCAP SIGKILLed at any moment (0.5 s in and
/// later) leaves a file from which `ins-cli replay` and the Python `mcap`
/// reader recover every message but at most the last second of data, and
/// which `ins-cli mcap recover` turns into a complete file that the Python
/// reader reads with its default options.
#[test]
fn killed_replay_mcap_recovers_all_but_the_last_second() {
    let dir = TempDir::new("mcap-kill").unwrap();
    let log = simulated(&dir, "300");
    let full = dir.path().join("full.csv");
    replay(&log, &full, &[]);
    let (_, full_rows) = read_trajectory(&full).unwrap();
    let python = python_with_mcap("killed_replay_mcap_recovers_all_but_the_last_second");
    let speed = 4.0;
    for kill_at in [0.5, 1.0, 2.0, 3.5] {
        let path = dir.path().join(format!("killed-{kill_at}.mcap"));
        let spawned = Instant::now();
        let mut child = Command::new(BIN)
            .args([os("replay"), log.as_os_str(), os("--speed"), os("4"), os("--quiet")])
            .args([os("--mcap"), path.as_os_str()])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // the file appears as the replay loop starts (header and metadata flushed at once)
        let mut created = None;
        while spawned.elapsed().as_secs_f64() < kill_at {
            if created.is_none() && std::fs::metadata(&path).is_ok_and(|m| m.len() > 0) {
                created = Some(spawned.elapsed().as_secs_f64());
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        assert!(child.try_wait().unwrap().is_none(), "the replay must still be running when killed");
        let killed = spawned.elapsed().as_secs_f64();
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        // paced from the loop's start: the sensor time it had reached at most
        let reached_s = speed * (killed - created.unwrap_or(killed));
        let bytes = std::fs::read(&path).unwrap();
        assert!(!bytes.ends_with(ins_serial::mcap::MAGIC), "cut mid-run");
        let messages = linear_messages(&bytes);

        // ins-cli replay reads what is complete and says how much was cut
        let csv = dir.path().join(format!("killed-{kill_at}.csv"));
        let summary = csv.with_extension("json");
        let out = Command::new(BIN)
            .args([os("replay"), path.as_os_str(), os("--out"), csv.as_os_str()])
            .args([os("--summary"), summary.as_os_str()])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let (samples, recovered_s) = if out.status.success() {
            let s: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
            assert_eq!(s["rejected_by_reason"]["mcap_truncated"], 1, "{stderr}");
            assert!(stderr.contains("mcap_truncated") && stderr.contains("mcap recover"), "{stderr}");
            let (_, rows) = read_trajectory(&csv).unwrap();
            let n = rows.len();
            // the same run, up to the end's look-ahead
            let k = n.saturating_sub(200);
            assert_eq!(rows[..k], full_rows[..k], "the recovered run is the run's start");
            (n, rows[n - 1][0] - rows[0][0])
        } else {
            assert!(stderr.contains("before the first complete chunk"), "{stderr}");
            assert_eq!(messages, 0);
            (0, 0.0)
        };
        let lost_s = reached_s - recovered_s;
        eprintln!(
            "killed at {killed:.2} s (loop from {:.2} s): {samples} samples, {messages} messages, \
             {recovered_s:.2} s of data recovered of at most {reached_s:.2} s: lost <= {lost_s:.2} s",
            created.unwrap_or(f64::NAN)
        );
        // a chunk closes before it spans 1 s of data; 0.25 s of wall time
        // (a second of data here) of slack for a loaded machine
        assert!(lost_s <= 1.1 + 0.25 * speed, "lost {lost_s:.2} s of data");

        // `mcap recover` makes it complete: summary, indexes, every message
        let fixed = dir.path().join(format!("fixed-{kill_at}.mcap"));
        let out = run(&[os("mcap"), os("recover"), path.as_os_str(), fixed.as_os_str()]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("cut short") && text.contains(&format!("{messages} messages")), "{text}");
        let fixed_bytes = std::fs::read(&fixed).unwrap();
        let sm = mcap::Summary::read(&fixed_bytes).unwrap().expect("a summary");
        assert_eq!(sm.stats.as_ref().unwrap().message_count, messages);
        assert_eq!(
            mcap::MessageStream::new(&fixed_bytes).unwrap().map(Result::unwrap).count() as u64,
            messages
        );
        if samples > 0 {
            let again = dir.path().join(format!("fixed-{kill_at}.csv"));
            let s = replay(&fixed, &again, &[]);
            assert_eq!(s["lines_rejected"], 0, "complete now");
            assert!(std::fs::read(&again).unwrap() == std::fs::read(&csv).unwrap(), "the same samples");
        }
        if let Some(py) = &python {
            // the killed file: read linearly up to the cut; the default
            // reader needs the summary that `mcap recover` writes
            assert_eq!(python_read(py, &path, "linear"), (messages, "EndOfFile".to_string()));
            assert_eq!(python_read(py, &fixed, "default"), (messages, "end".to_string()));
        }
    }
}

/// Issue 21: log times are epoch times — the input's modification time at
/// the first sample by default, `--start-time` (RFC 3339 or Unix seconds)
/// when given, an MCAP input's own start when replaying one — and the
/// header profile is empty (`ros2` requires CDR on every channel).
#[test]
fn mcap_log_times_are_epoch_times_from_the_start_time() {
    let dir = TempDir::new("mcap-times").unwrap();
    let log = simulated(&dir, "20");
    let mtime = std::fs::metadata(&log).unwrap().modified().unwrap();
    let mtime = mtime.duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64;
    let mcap = |name: &str, extra: &[&std::ffi::OsStr]| {
        let path = dir.path().join(name);
        let mut args = vec![os("--mcap"), path.as_os_str()];
        args.extend_from_slice(extra);
        let s = replay(&log, &path.with_extension("csv"), &args);
        (path, s)
    };
    let (a, s) = mcap("default.mcap", &[]);
    let n = s["samples_read"].as_u64().unwrap();
    let c = read_arduino_mcap(&a, n);
    assert_eq!(c.start.0, mtime, "the first input at the file's modification time");
    assert_eq!(s["sinks"]["mcap"]["first_log_time_ns"].as_u64().unwrap(), mtime);
    let t2000 = ins_serial::mcap::EPOCH_2000_NS;
    assert!(c.times.values().flatten().all(|&t| t >= t2000), "every log time after 2000-01-01");
    assert_eq!(c.profile, "");
    // log time = start + sensor time since the first input, exactly
    let (_, rows) = read_trajectory(&a.with_extension("csv")).unwrap();
    let expect: Vec<u64> =
        rows.iter().map(|r| mtime + ((r[0] - c.start.1) * 1e9).round() as u64).collect::<Vec<_>>();
    let imu = &c.times["/imu"];
    for k in [0, rows.len() / 2, rows.len() - 1] {
        assert!(imu[k].abs_diff(expect[k]) <= 1000, "{} vs {}", imu[k], expect[k]);
    }

    let t = 1_798_174_200_000_000_000; // 2026-12-25T04:50:00Z
    let (b, _) = mcap("rfc3339.mcap", &[os("--start-time"), os("2026-12-25T05:50:00+01:00")]);
    let cb = read_arduino_mcap(&b, n);
    assert_eq!(cb.start.0, t);
    let (u, _) = mcap("unix.mcap", &[os("--start-time"), os("1798174200.5")]);
    assert_eq!(read_arduino_mcap(&u, n).start.0, t + 500_000_000);
    // the trajectory does not depend on the start time
    let traj = |p: &Path| std::fs::read(p.with_extension("csv")).unwrap();
    assert!(traj(&a) == traj(&b) && traj(&a) == traj(&u));

    // an MCAP input keeps its own start: the replayed file has the same log times
    let again = dir.path().join("again.mcap");
    let s2 = replay(&b, &again.with_extension("csv"), &[os("--mcap"), again.as_os_str()]);
    assert_eq!(s2["samples_read"].as_u64().unwrap(), n);
    let c2 = read_arduino_mcap(&again, n);
    assert_eq!(c2.times, cb.times, "log times reproduced");
    assert!(traj(&again) == traj(&b), "trajectory reproduced bit for bit");

    let out = Command::new(BIN)
        .args([
            os("replay"),
            log.as_os_str(),
            os("--mcap"),
            again.as_os_str(),
            os("--start-time"),
            os("noon"),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("RFC 3339"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn corrupt_mcap_is_a_clear_error() {
    let dir = TempDir::new("mcap-bad").unwrap();
    let bad = dir.path().join("bad.mcap");
    let mut bytes = ins_serial::mcap::MAGIC.to_vec();
    bytes.extend_from_slice(b"\x02\xff\xff\xff\xff\x00\x00\x00\x00garbage");
    std::fs::write(&bad, &bytes).unwrap();
    let out = Command::new(BIN).args([os("replay"), bad.as_os_str()]).output().unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad.mcap: not a readable MCAP file"), "{stderr}");
    let out =
        Command::new(BIN).args([os("replay"), bad.as_os_str(), os("--format"), os("mcap")]).output().unwrap();
    assert!(!out.status.success());
}

/// Decode a PNG: (width, height, distinct colours, share of non-white pixels).
fn png_stats(path: &Path) -> (u32, u32, usize, f64) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    let data = &buf[..info.buffer_size()];
    let mut colours = std::collections::HashSet::new();
    let mut ink = 0usize;
    for p in data.chunks(px) {
        colours.insert(p.to_vec());
        if p.iter().take(3).any(|&c| c < 240) {
            ink += 1;
        }
    }
    (info.width, info.height, colours.len(), ink as f64 / (data.len() / px) as f64)
}

fn check_report(dir: &Path, expect: &[&str]) {
    for name in expect {
        let (w, h, colours, ink) = png_stats(&dir.join(name));
        assert_eq!((w, h), (1200, 760), "{name}");
        assert!(colours >= 6, "{name}: {colours} colours");
        assert!(ink > 0.005 && ink < 0.9, "{name}: {ink} of the pixels drawn");
    }
    let text = std::fs::read_to_string(dir.join("summary.txt")).unwrap();
    assert!(text.contains("2D path length"), "{text}");
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    for name in expect {
        assert!(html.contains(name), "{name} in index.html");
    }
}

const COMMON_FIGURES: [&str; 7] = [
    "trajectory_2d.png",
    "trajectory_3d.png",
    "position.png",
    "velocity.png",
    "distance.png",
    "euler.png",
    "state.png",
];

#[test]
fn report_from_a_raw_recording_a_trajectory_and_an_mcap() {
    let dir = TempDir::new("report").unwrap();
    let log = simulated(&dir, "40");
    // raw recording: replayed first, every figure
    let out = dir.path().join("raw");
    run(&[os("report"), log.as_os_str(), os("--out-dir"), out.as_os_str()]);
    let mut all = COMMON_FIGURES.to_vec();
    all.extend(["acc_enu.png", "acc_enu_kf.png"]);
    check_report(&out, &all);
    // trajectory CSV and MCAP of the same run
    let traj = dir.path().join("traj.csv");
    let mcap_path = dir.path().join("run.mcap");
    replay(&log, &traj, &[os("--mcap"), mcap_path.as_os_str()]);
    let out = dir.path().join("traj");
    run(&[os("report"), traj.as_os_str(), os("--out-dir"), out.as_os_str()]);
    check_report(&out, &COMMON_FIGURES);
    let text_traj = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    let out = dir.path().join("mcap");
    run(&[os("report"), mcap_path.as_os_str(), os("--out-dir"), out.as_os_str()]);
    check_report(&out, &all);
    let text_mcap = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    // the same run gives the same numbers whichever file the report reads:
    // the MCAP file's outputs are at --viz-rate, so its summary comes from its
    // inputs replayed at every sample, and the path length is replay's
    let tail = |t: &str| t.lines().skip(1).map(str::to_string).collect::<Vec<_>>();
    assert_eq!(tail(&text_traj)[..7], tail(&text_mcap)[..7], "samples … highest speed");
    let path = |t: &str| -> String {
        let line = t.lines().find(|l| l.starts_with("2D path length: ")).unwrap();
        line["2D path length: ".len()..].to_string()
    };
    let replayed = replay(&log, &dir.path().join("again.csv"), &[]);
    let replay_path = format!("{:.2} m", replayed["navigation"]["path_length_2d_m"].as_f64().unwrap());
    assert_eq!(path(&text_mcap), replay_path, "report on the MCAP file vs replay");
    assert_eq!(path(&text_traj), replay_path, "report on the trajectory vs replay");
    assert!(text_mcap.contains("plotted outputs: "), "{text_mcap}");
    // the default mode (eskf) ran no network: the state figure does not name one
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("Motion state") && !html.contains("network"), "{html}");
}

#[test]
fn rerun_flags_without_the_feature_say_how_to_get_it() {
    if cfg!(feature = "rerun") {
        return;
    }
    let dir = TempDir::new("no-rerun").unwrap();
    let log = simulated(&dir, "10");
    let out =
        Command::new(BIN).args([os("replay"), log.as_os_str(), os("--rrd"), os("x.rrd")]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--features rerun"));
}

/// The `.rrd` decoded with rerun's decoder: entity paths and row counts.
#[cfg(feature = "rerun")]
#[test]
fn rrd_reads_back_with_every_entity() {
    let dir = TempDir::new("rrd").unwrap();
    let log = simulated(&dir, "40");
    let rrd = dir.path().join("run.rrd");
    let s = replay(&log, &dir.path().join("traj.csv"), &[os("--rrd"), rrd.as_os_str()]);
    let n = s["samples_read"].as_u64().unwrap();
    let r = &s["sinks"]["rerun"];
    let dropped = r["dropped_frames"].as_u64().unwrap();
    let outputs = r["outputs_logged"].as_u64().unwrap();
    let inputs = r["inputs_logged"].as_u64().unwrap();
    // a file sink blocks instead of dropping: at full speed every frame is in it
    assert_eq!(dropped, 0, "--rrd dropped frames");
    assert_eq!((inputs, outputs), (n, n), "every input and output frame is logged");
    assert!(r["rrd_bytes"].as_u64().unwrap() > 10_000);
    let rows: std::collections::BTreeMap<String, u64> = ins_cli::sinks::rerun::rrd_rows(&rrd)
        .unwrap()
        .into_iter()
        .map(|(k, v)| (k.trim_start_matches('/').to_string(), v))
        .collect();
    for (path, _) in ins_cli::sinks::rerun::SERIES {
        if path.contains("network") {
            continue; // no network in the default mode
        }
        let expect = if path.starts_with("plots/raw") { inputs } else { outputs };
        // +1: the static SeriesLines row
        assert_eq!(rows.get(path).copied(), Some(expect + 1), "{path}: {rows:?}");
    }
    let viz = r["viz_logged"].as_u64().unwrap();
    assert!(viz > outputs / 2 && viz < outputs * 2 / 3, "--viz-rate 50 of 86 Hz: {viz} of {outputs}");
    assert_eq!(rows["world/imu"], viz + 1, "transforms + the static axis length");
    assert_eq!(rows["world/heading"], viz);
    assert_eq!(rows["world/imu/cube"], 1);
    // the trajectory is one entity that grows, not one entity per batch
    assert!(rows.contains_key("world/trajectory"), "{rows:?}");
    assert!(!rows.keys().any(|k| k.starts_with("world/trajectory/")), "{rows:?}");
    let thin = ins_cli::sinks::rerun::thin(&[[0.0, 0.0, 0.0]; 10_000], 100);
    assert!(thin.len() <= 101, "{}", thin.len());
}

/// A hand-held walk (`simulate fluent`, `--mount hand`): every step event of
/// the run is one `/ins/step` message at its output, with the output's
/// position, and the `.rrd` has a row per step on `plots/step_length` and
/// the step points on `world/steps`; `report` on the MCAP file sums them to
/// the run's own step count and distance.
#[test]
fn hand_held_step_events_reach_mcap_rrd_and_report() {
    let dir = TempDir::new("steps").unwrap();
    let log = dir.path().join("fluent.log");
    run(&[os("simulate"), os("fluent"), os("--seed"), os("2"), os("--out"), log.as_os_str(), os("--quiet")]);
    let mcap_path = dir.path().join("walk.mcap");
    let rrd = dir.path().join("walk.rrd");
    let mut extra = vec![os("--mount"), os("hand"), os("--mcap"), mcap_path.as_os_str()];
    if cfg!(feature = "rerun") {
        extra.extend([os("--rrd"), rrd.as_os_str()]);
    }
    let traj = dir.path().join("traj.csv");
    let s = replay(&log, &traj, &extra);
    let (_, rows) = read_trajectory(&traj).unwrap();
    let step_rows: Vec<usize> = (0..rows.len()).filter(|&k| rows[k][12] != 0.0).collect();
    let steps = s["engine"]["steps"].as_u64().unwrap();
    assert!(
        step_rows.len() > 20 && steps > step_rows.len() as u64,
        "{} events, {steps} steps",
        step_rows.len()
    );

    let bytes = std::fs::read(&mcap_path).unwrap();
    let mut logged = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/ins/step" {
            assert_eq!(m.channel.schema.as_ref().unwrap().name, "ins.Step");
            logged.push(serde_json::from_slice::<serde_json::Value>(&m.data).unwrap());
        }
    }
    let index: Vec<usize> = logged.iter().map(|v| v["index"].as_u64().unwrap() as usize).collect();
    assert_eq!(index, step_rows, "one message per step event, at its output");
    let (mut n, mut dist) = (0, 0.0);
    for v in &logged {
        let row = &rows[v["index"].as_u64().unwrap() as usize];
        assert!((v["time_s"].as_f64().unwrap() - row[0]).abs() <= 5e-7);
        // the CSV has 4 decimals of the length
        assert!((v["length_m"].as_f64().unwrap() - row[12]).abs() < 1e-4, "{v} vs {row:?}");
        for j in 0..3 {
            assert!(close_f32(&v["position_enu_m"][j], row[1 + j]), "{v} vs {row:?}");
        }
        assert_eq!(v["mount"], "hand");
        n += v["steps"].as_u64().unwrap();
        dist += v["distance_m"].as_f64().unwrap();
    }
    assert_eq!(n, steps, "the events' steps are the run's");
    let want = s["engine"]["step_distance_m"].as_f64().unwrap();
    assert!((dist - want).abs() < 1e-4 * want, "{dist} vs {want}");

    let out =
        run(&[os("report"), mcap_path.as_os_str(), os("--out-dir"), dir.path().join("report").as_os_str()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains(&format!("steps: {steps} in ")), "{text}");
    assert!(text.contains(&format!("distance by steps {want:.2} m")), "{text}");
    // a foot's step-and-stop trajectory has no steps: no steps section
    let foot = simulated(&dir, "20");
    let foot_traj = dir.path().join("foot.csv");
    replay(&foot, &foot_traj, &[]);
    let out = run(&[os("report"), foot_traj.as_os_str(), os("--out-dir"), dir.path().join("r2").as_os_str()]);
    assert!(!String::from_utf8_lossy(&out.stdout).contains("steps:"), "no steps, no section");

    #[cfg(feature = "rerun")]
    {
        let r = &s["sinks"]["rerun"];
        assert_eq!(r["steps_logged"].as_u64().unwrap(), step_rows.len() as u64);
        let rows = ins_cli::sinks::rerun::rrd_rows(&rrd).unwrap();
        let rows: BTreeMap<String, u64> =
            rows.into_iter().map(|(k, v)| (k.trim_start_matches('/').to_string(), v)).collect();
        // +1: the static SeriesPoints row
        assert_eq!(rows.get("plots/step_length").copied(), Some(step_rows.len() as u64 + 1), "{rows:?}");
        assert!(rows.get("world/steps").is_some_and(|&k| k >= 1), "{rows:?}");
    }
}
