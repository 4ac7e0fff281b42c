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
    };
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
        match m.channel.topic.as_str() {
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
fn outputs_match_trajectory(c: &McapContents, rows: &[Vec<f64>]) {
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
        let stamp =
            tf["timestamp"]["sec"].as_f64().unwrap() + tf["timestamp"]["nsec"].as_f64().unwrap() * 1e-9;
        assert!((stamp - row[0]).abs() <= 6e-7);
        let imu = &c.imu[k];
        assert!((imu.stamp.secs() - nav["time_s"].as_f64().unwrap()).abs() < 1e-6);
        assert!((imu.stamp.secs() - row[0]).abs() < 1e-6);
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
    outputs_match_trajectory(&c, &rows);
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
    assert_eq!(q["policy"], "drop", "the engine never waits for the logger");
    // 2 events per sample, far below the ring's 16384: nothing can be dropped here
    assert_eq!(q["dropped"].as_u64().unwrap(), 0);
    let (_, rows) = read_trajectory(&traj).unwrap();
    assert_eq!(rows.len() as u64, n);

    let c = read_arduino_mcap(&mcap_path, n);
    assert_eq!(s["mcap"]["total_messages"].as_u64().unwrap(), c.counts.values().sum::<u64>());
    assert!(c.raw_lines.windows(2).all(|w| w[0] < w[1]), "raw lines in order");
    outputs_match_trajectory(&c, &rows);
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

/// True when the top-level records of `bytes` (opcode, u64 length, body)
/// include a message index: a chunk before it is complete.
fn completed_chunk(bytes: &[u8]) -> bool {
    let mut pos = 8;
    while let Some(len) = bytes.get(pos + 1..pos + 9) {
        if bytes[pos] == 0x07 {
            return true;
        }
        pos += 9 + u64::from_le_bytes(len.try_into().unwrap()).min(1 << 40) as usize;
    }
    false
}

/// A logger killed mid-run leaves a file whose completed chunks a linear
/// reader still reads; `replay` takes what is there and reports the cut.
#[test]
fn killed_logger_leaves_readable_chunks() {
    let dir = TempDir::new("mcap-kill").unwrap();
    let log = simulated(&dir, "300");
    let mcap_path = dir.path().join("cut.mcap");
    // paced at 10x recorded speed: ~30 s to run, killed after a few flushes (1 s each)
    let mut child = Command::new(BIN)
        .args([
            os("replay"),
            log.as_os_str(),
            os("--speed"),
            os("10"),
            os("--quiet"),
            os("--mcap"),
            mcap_path.as_os_str(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // kill once the file holds a completed chunk (a message index record
    // follows each; on a loaded machine that can take a while)
    let started = Instant::now();
    loop {
        std::thread::sleep(Duration::from_millis(200));
        let bytes = std::fs::read(&mcap_path).unwrap_or_default();
        if (completed_chunk(&bytes) && started.elapsed() > Duration::from_secs(2))
            || started.elapsed() > Duration::from_secs(60)
        {
            break;
        }
    }
    assert!(child.try_wait().unwrap().is_none(), "the replay must still be running when killed");
    child.kill().unwrap();
    child.wait().unwrap();

    let bytes = std::fs::read(&mcap_path).unwrap();
    assert!(
        mcap::Summary::read(&bytes).is_err() || mcap::Summary::read(&bytes).unwrap().is_none(),
        "no summary: cut mid-run"
    );
    // the linear reader: completed chunks decode, the tail (if any) errors
    let mut chunks = 0;
    for r in mcap::read::LinearReader::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
        .unwrap()
    {
        match r {
            Ok(mcap::records::Record::Chunk { .. }) => chunks += 1,
            Ok(_) => {}
            Err(_) => break,
        }
    }
    assert!(chunks >= 1, "at least one completed chunk");
    let mut inputs = 0;
    for m in
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into()).unwrap()
    {
        match m {
            Ok(m) if m.channel.topic == "/ins/raw" => inputs += 1,
            Ok(_) => {}
            Err(_) => break,
        }
    }
    assert!(inputs > 100, "messages of the completed chunks are readable: {inputs}");
    // replay reads the completed chunks and reports the truncation
    let out = Command::new(BIN).args([os("replay"), mcap_path.as_os_str()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("mcap_truncated") || bytes.ends_with(ins_serial::mcap::MAGIC), "{stderr}");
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
