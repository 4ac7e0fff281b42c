//! Bad input through the real binary (docs/reliability.md, "Input faults"):
//! absurd sensor values, clocks that restart or jump, calibrations and
//! configurations out of range, a truth that covers part of a recording, a
//! start-up calibration that never completes, an input without line ends.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_tests::{TempDir, read_trajectory, shared_data};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");

/// `replay INPUT --out --summary` with `extra`; the summary, the rows and stderr.
fn replay(input: &Path, extra: &[&str], dir: &TempDir) -> (serde_json::Value, Vec<Vec<f64>>, String) {
    let out = dir.path().join("traj.csv");
    let summary = dir.path().join("summary.json");
    let run = Command::new(BIN)
        .arg("replay")
        .arg(input)
        .arg("--out")
        .arg(&out)
        .arg("--summary")
        .arg(&summary)
        .arg("--quiet")
        .args(extra)
        .output()
        .expect("run ins-cli");
    let stderr = String::from_utf8_lossy(&run.stderr).into_owned();
    assert!(run.status.success(), "ins-cli failed: {stderr}");
    let (_, rows) = read_trajectory(&out).expect("trajectory");
    let s = serde_json::from_str(&std::fs::read_to_string(&summary).expect("summary")).expect("json");
    (s, rows, stderr)
}

/// The x-io short walk with `edit` applied to its data rows (0-based, header
/// excluded), written to DIR/NAME.
fn edited_walk(data: &Path, dir: &TempDir, name: &str, edit: impl Fn(usize, &mut Vec<String>)) -> PathBuf {
    let text = std::fs::read_to_string(data.join("xio_short_walk.csv")).unwrap();
    let mut lines = text.lines();
    let mut out = String::from(lines.next().unwrap());
    out.push('\n');
    for (k, line) in lines.enumerate() {
        let mut fields: Vec<String> = line.split(',').map(str::to_string).collect();
        edit(k, &mut fields);
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    let path = dir.path().join(name);
    std::fs::write(&path, out).unwrap();
    path
}

fn loop_error(s: &serde_json::Value) -> f64 {
    s["navigation"]["final_error_2d_m"].as_f64().unwrap()
}

fn all_finite(rows: &[Vec<f64>]) -> bool {
    rows.iter().all(|r| r.iter().all(|v| v.is_finite()))
}

/// The case: `awk -F, -v OFS=, 'NR==8271{$5="1e308"}1'` (an
/// accelerometer value of 1e308 on one row), a 1000 g row and an absurd gyro
/// row: each is refused and counted, every output stays finite and the loop
/// closes as on the clean recording (0.028 m).
#[test]
fn absurd_sensor_values_are_refused_and_the_loop_still_closes() {
    let Some(data) = shared_data("absurd_sensor_values_are_refused_and_the_loop_still_closes") else {
        return;
    };
    let dir = TempDir::new("range").unwrap();
    let (clean, clean_rows, _) = replay(&data.join("xio_short_walk.csv"), &[], &dir);
    let clean_err = loop_error(&clean);
    assert_eq!(clean["engine"]["rejected_out_of_range"], 0);
    assert_eq!(clean["engine"]["clock_restarts"], 0);
    // NR==8271 is data row 8269; $5 the accelerometer's x
    let awk = edited_walk(&data, &dir, "awk.csv", |k, f| {
        if k == 8269 {
            f[4] = "1e308".into();
        }
    });
    let (s, rows, _) = replay(&awk, &[], &dir);
    assert!(all_finite(&rows), "every output finite");
    assert_eq!(rows.len() + 1, clean_rows.len(), "the absurd row gives no output");
    assert_eq!(s["engine"]["rejected_out_of_range"], 1);
    let err = loop_error(&s);
    eprintln!("1e308 row: loop error {err:.4} m, clean {clean_err:.4} m");
    assert!((err - clean_err).abs() < 0.01, "loop error {err} m, clean {clean_err} m");

    let rows_1000g = edited_walk(&data, &dir, "g1000.csv", |k, f| match k {
        5000 => f[6] = "1000".into(),
        9000 => f[2] = "-250000".into(),
        12000 => f[5] = "-1e300".into(),
        _ => {}
    });
    let (s, rows, _) = replay(&rows_1000g, &[], &dir);
    assert!(all_finite(&rows));
    assert_eq!(s["engine"]["rejected_out_of_range"], 3);
    let err = loop_error(&s);
    eprintln!("1000 g, gyro and 1e300 rows: loop error {err:.4} m, clean {clean_err:.4} m");
    assert!((err - clean_err).abs() < 0.02, "loop error {err} m, clean {clean_err} m");
}

/// A calibration file whose offset is 1e308 passes "finite" but is refused at
/// load, naming the file and the field.
#[test]
fn absurd_calibration_values_are_refused_at_load() {
    let dir = TempDir::new("calfile").unwrap();
    let cal = dir.path().join("cal.toml");
    std::fs::write(
        &cal,
        "version = 1\n[accelerometer]\nmethod = \"sphere\"\noffset = [1e308, 0.0, 0.0]\n\
         matrix = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n",
    )
    .unwrap();
    let input = dir.path().join("still.csv");
    std::fs::write(&input, still_csv(300, |k| 0.01 * k as f64)).unwrap();
    let out = Command::new(BIN).arg("replay").arg(&input).arg("--calibration").arg(&cal).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cal.toml") && err.contains("accelerometer.offset"), "{err}");
    // the same through a configuration file
    let cfg = dir.path().join("cfg.toml");
    std::fs::write(
        &cfg,
        "[calibration]\nacc_offset = [0.0, 1e308, 0.0]\n\
         acc_matrix = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n",
    )
    .unwrap();
    let out = Command::new(BIN).args(["config", "--check"]).arg(&cfg).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cfg.toml") && err.contains("calibration.acc_offset"), "{err}");
}

/// A clock that goes back 5 s (a device restart) and one timestamp of 1e308:
/// re-anchored, counted, and the walk is integrated through them (the clean
/// loop error is 0.028 m; before, the frozen samples gave up to 6.54 m).
#[test]
fn clock_restarts_and_absurd_times_keep_integrating() {
    let Some(data) = shared_data("clock_restarts_and_absurd_times_keep_integrating") else { return };
    let dir = TempDir::new("clock").unwrap();
    let (clean, _, _) = replay(&data.join("xio_short_walk.csv"), &[], &dir);
    let clean_err = loop_error(&clean);
    // the recording repeats some of its times (205 duplicates): those stay
    let clean_dup = clean["engine"]["duplicates"].as_i64().unwrap();
    let dup = |s: &serde_json::Value| (s["engine"]["duplicates"].as_i64().unwrap() - clean_dup).abs();
    let back = edited_walk(&data, &dir, "back5.csv", |k, f| {
        if k >= 8000 {
            let t: f64 = f[0].parse().unwrap();
            f[0] = format!("{}", t - 5.0);
        }
    });
    let (s, rows, _) = replay(&back, &[], &dir);
    assert_eq!(s["engine"]["clock_restarts"], 1);
    assert!(dup(&s) <= 1, "{}", s["engine"]);
    assert!(all_finite(&rows));
    assert!(rows.windows(2).all(|w| w[1][0] >= w[0][0]), "the output time does not go back");
    let err = loop_error(&s);
    eprintln!("-5 s step: loop error {err:.4} m, clean {clean_err:.4} m");
    assert!((err - clean_err).abs() < 0.01, "loop error {err} m, clean {clean_err} m");

    let huge = edited_walk(&data, &dir, "t1e308.csv", |k, f| {
        if k == 8270 {
            f[0] = "1e308".into();
        }
    });
    let (s, rows, _) = replay(&huge, &[], &dir);
    assert_eq!(s["engine"]["clock_restarts"], 2, "out to 1e308 and back");
    assert!(dup(&s) <= 1, "{}", s["engine"]);
    assert_eq!(s["engine"]["gaps"], 0);
    assert!(all_finite(&rows));
    let err = loop_error(&s);
    eprintln!("1e308 time: loop error {err:.4} m, clean {clean_err:.4} m");
    assert!((err - clean_err).abs() < 0.01, "loop error {err} m, clean {clean_err} m");
}

/// A CSV recording of a still unit, `n` samples, with times `time(k)`.
fn still_csv(n: usize, time: impl Fn(usize) -> f64) -> String {
    let mut s = String::from(
        "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)\n",
    );
    for k in 0..n {
        s.push_str(&format!("{},0.01,-0.02,0.01,0.001,-0.002,1.0\n", time(k)));
    }
    s
}

/// A start-up calibration that never completes (every time equal, or two
/// rows) says so: a warning on stderr and `calibrated: false` in the summary.
#[test]
fn a_calibration_that_never_completes_is_reported() {
    let dir = TempDir::new("nocal").unwrap();
    for (name, text) in
        [("equal.csv", still_csv(500, |_| 1.0)), ("two.csv", still_csv(2, |k| k as f64 * 0.01))]
    {
        let input = dir.path().join(name);
        std::fs::write(&input, text).unwrap();
        let (s, _, stderr) = replay(&input, &[], &dir);
        assert_eq!(s["engine"]["calibrated"], false, "{name}");
        assert!(stderr.contains("start-up calibration never completed") && stderr.contains(name), "{stderr}");
    }
    let input = dir.path().join("ok.csv");
    std::fs::write(&input, still_csv(500, |k| k as f64 * 0.01)).unwrap();
    let (s, _, stderr) = replay(&input, &[], &dir);
    assert_eq!(s["engine"]["calibrated"], true);
    assert!(!stderr.contains("warning"), "{stderr}");
}

/// `replay /dev/zero` ends with a clear error instead of reading forever.
#[test]
fn an_input_without_line_ends_is_an_error() {
    let mut child = Command::new(BIN)
        .args(["replay", "/dev/zero"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed().as_secs() > 30 {
            child.kill().unwrap();
            panic!("replay /dev/zero still runs after 30 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let out: Output = child.wait_with_output().unwrap();
    assert!(!status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/dev/zero") && err.contains("no line end"), "{err}");
}

/// `config --check` refuses out-of-range values, naming the key; a partial
/// nested table keeps the defaults of the fields it leaves out.
#[test]
fn config_check_refuses_out_of_range_values_and_accepts_partial_tables() {
    let dir = TempDir::new("cfgcheck").unwrap();
    let cfg = dir.path().join("c.toml");
    for (text, key) in [
        ("[detector.classical]\nwindow = 1000000000\n", "detector.classical.window"),
        ("[eskf.filter]\nacc_noise = nan\n", "eskf.filter.acc_noise"),
        ("[eskf.filter]\nzupt_sigma = inf\n", "eskf.filter.zupt_sigma"),
        ("[eskf.filter]\nzupt_sigma = -0.01\n", "eskf.filter.zupt_sigma"),
        ("[detector.adaptive]\nfactor = 0\n", "detector.adaptive.factor"),
    ] {
        std::fs::write(&cfg, text).unwrap();
        let out = Command::new(BIN).args(["config", "--check"]).arg(&cfg).output().unwrap();
        assert!(!out.status.success(), "{text} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key) && err.contains("c.toml"), "{err}");
        // replay refuses it the same way, before any allocation
        let out = Command::new(BIN).args(["replay", "/dev/null", "--config"]).arg(&cfg).output().unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key) && !err.contains("panicked"), "{err}");
    }
    // every configuration of the repository passes the ranges (a
    // `*-space.toml` is a search space of `eval --folds`, tested there)
    let configs = ins_tests::repo_root().join("configs");
    for entry in std::fs::read_dir(&configs).unwrap() {
        let path = entry.unwrap().path();
        let space = path.file_name().is_some_and(|n| n.to_string_lossy().ends_with("-space.toml"));
        if path.extension().is_some_and(|x| x == "toml") && !space {
            let out = Command::new(BIN).args(["config", "--check"]).arg(&path).output().unwrap();
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        }
    }
    std::fs::write(&cfg, "[detector.handheld]\nstill_limit = 6\n").unwrap();
    let out = Command::new(BIN).args(["config", "--check"]).arg(&cfg).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let back = ins_core::Config::from_toml(&text).unwrap();
    assert_eq!(back.detector.handheld.still_limit, 6);
    assert_eq!(back.detector.handheld.acc_limit_g, 0.01);
    assert_eq!(back.detector.handheld.gyro_limit_dps, 2.0);
}

/// A truth that covers 1 s of a recording scores that second only and says
/// so (before: ARMSE 0.000 and F1 1.000 without a word).
#[test]
fn eval_with_a_partial_truth_warns_and_scores_the_covered_span() {
    let dir = TempDir::new("parttruth").unwrap();
    let n = 3000; // 30 s at 100 Hz
    std::fs::write(dir.path().join("walk_imu.csv"), still_csv(n, |k| k as f64 * 0.01)).unwrap();
    let mut truth = String::from("Time (s),X (m),Y (m),Z (m),Still vicon\n");
    for k in 500..600 {
        truth.push_str(&format!("{},0,0,0,1\n", k as f64 * 0.01));
    }
    std::fs::write(dir.path().join("walk_truth.csv"), truth).unwrap();
    let json = dir.path().join("eval.json");
    let out = Command::new(BIN)
        .arg("eval")
        .arg(dir.path().join("walk_imu.csv"))
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("warning") && err.contains("the truth covers 5.0–6.0 s"), "{err}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let c = &r["results"][0]["truth_coverage"];
    assert_eq!(c["scored_samples"], 100, "{c}");
    assert!((c["covered_fraction"].as_f64().unwrap() - 1.0 / 30.0).abs() < 0.01, "{c}");
    // a truth covering the recording gives no coverage entry
    let mut truth = String::from("Time (s),X (m),Y (m),Z (m),Still vicon\n");
    for k in 0..n {
        truth.push_str(&format!("{},0,0,0,1\n", k as f64 * 0.01));
    }
    std::fs::write(dir.path().join("walk_truth.csv"), truth).unwrap();
    let out = Command::new(BIN).arg("eval").arg(dir.path()).arg("--json").arg(&json).output().unwrap();
    assert!(out.status.success());
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(r["results"][0].get("truth_coverage").is_none());
}
