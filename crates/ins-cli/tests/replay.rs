//! The real `ins-cli` binary on real and synthetic recordings.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_tests::{TempDir, read_trajectory, shared_data};
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");
const HEADER: &str = "time_s,pos_e_m,pos_n_m,pos_u_m,vel_e_mps,vel_n_mps,vel_u_mps,q_w,q_x,q_y,q_z,still,step_len_m,step_heading_deg";

fn replay(input: &Path, extra: &[&str], dir: &TempDir) -> (serde_json::Value, Vec<Vec<f64>>) {
    let out = dir.path().join("traj.csv");
    let summary = dir.path().join("summary.json");
    let status = Command::new(BIN)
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
    assert!(status.status.success(), "ins-cli failed: {}", String::from_utf8_lossy(&status.stderr));
    let (header, rows) = read_trajectory(&out).expect("trajectory");
    assert_eq!(header, HEADER);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).expect("summary")).expect("json");
    (s, rows)
}

/// The closed loops of x-io's Gait-Tracking: each ends where it started. Target
/// of the engine issue: closed-loop error under 5 % of the path length.
#[test]
fn xio_closed_loops_under_five_percent_of_path() {
    let Some(data) = shared_data("xio_closed_loops_under_five_percent_of_path") else { return };
    for (file, samples) in [("xio_short_walk.csv", 16539u64), ("xio_long_walk.csv", 28132)] {
        let dir = TempDir::new("xio").unwrap();
        let (s, rows) = replay(&data.join(file), &[], &dir);
        assert_eq!(s["samples_read"], samples);
        assert_eq!(rows.len() as u64, samples, "one row per input sample");
        let nav = &s["navigation"];
        let err = nav["final_error_2d_m"].as_f64().unwrap();
        let path = nav["path_length_2d_m"].as_f64().unwrap();
        eprintln!("{file}: closed-loop error {err:.3} m over {path:.2} m ({:.2} %)", 100.0 * err / path);
        assert!(path > 20.0, "{file}: the walk must be tracked, path {path}");
        assert!(err < 0.05 * path, "{file}: closed-loop error {err} m exceeds 5 % of {path} m");
        // the summary agrees with the trajectory it wrote
        let last = rows.last().unwrap();
        let first = &rows[0];
        let d = ((last[1] - first[1]).powi(2) + (last[2] - first[2]).powi(2)).sqrt();
        assert!((d - err).abs() < 1e-4);
        assert!(nav["still_fraction"].as_f64().unwrap() > 0.2);
        assert!(s["engine"]["foot_profile_since"].as_u64().is_some(), "auto profile must switch to foot");
    }
}

#[test]
fn demo_runs_on_the_embedded_recording() {
    let dir = TempDir::new("demo").unwrap();
    let out = Command::new(BIN).args(["demo", "--out-dir"]).arg(dir.path()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("13000 samples"), "{stdout}");
    let (header, rows) = read_trajectory(&dir.path().join("demo_traj.csv")).unwrap();
    assert_eq!(header, HEADER);
    assert_eq!(rows.len(), 13000);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("demo_summary.json")).unwrap())
            .unwrap();
    let path = s["navigation"]["path_length_2d_m"].as_f64().unwrap();
    assert!(path > 15.0 && path < 30.0, "the excerpt walks about 23 m, got {path}");
}

#[test]
fn malformed_lines_are_reported_and_skipped() {
    let dir = TempDir::new("bad").unwrap();
    let input = dir.path().join("walk.log");
    let mut text = String::new();
    // 3 s still, thesis units: acc z = 1 g = 16393 LSB, millis at ~86 Hz
    for k in 0..300u32 {
        if k == 50 {
            text.push_str("garbage \u{1} line\n");
        }
        if k == 120 {
            text.push_str("1 2 3\n");
        }
        text.push_str(&format!("100 -200 300 3 -2 1 12 -7 16393 {} 0 \r\n", k * 12));
    }
    std::fs::write(&input, text).unwrap();
    let (s, rows) = replay(&input, &[], &dir);
    assert_eq!(s["format"], "arduino");
    assert_eq!(s["samples_read"], 300);
    assert_eq!(s["lines_rejected"], 2);
    assert_eq!(rows.len(), 300);
    let last = rows.last().unwrap();
    assert!((last[0] - 299.0 * 0.012).abs() < 1e-9, "time from millis");
    assert!(last[1..4].iter().all(|p| p.abs() < 1e-3), "a still unit stays at the origin");
}

#[test]
fn missing_file_and_bad_config_give_clear_errors() {
    let out = Command::new(BIN).args(["replay", "/nonexistent/walk.csv"]).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/walk.csv"), "{err}");

    let dir = TempDir::new("cfg").unwrap();
    let cfg = dir.path().join("bad.toml");
    std::fs::write(&cfg, "[detector]\nacc_limt = 0.1\n").unwrap();
    let out = Command::new(BIN).args(["config", "--check"]).arg(&cfg).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("acc_limt") && err.contains("bad.toml"), "{err}");

    let out = Command::new(BIN).args(["replay", "x.csv", "--mode", "ann"]).output().unwrap();
    assert!(!out.status.success());

    let empty = dir.path().join("empty.csv");
    std::fs::write(&empty, "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)\n").unwrap();
    let out = Command::new(BIN).arg("replay").arg(&empty).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("empty.csv"));
}

#[test]
fn config_default_prints_parsable_toml_with_thesis_values() {
    let out = Command::new(BIN).args(["config", "--default"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let cfg = ins_core::Config::from_toml(&text).unwrap();
    assert_eq!(cfg, ins_core::Config::default());
    for needle in [
        "acc_limit_g = 0.01",
        "gyro_limit_dps = 2.0",
        "still_limit = 4",
        "boundary = -0.99",
        "declination_deg = 4.21",
    ] {
        assert!(text.contains(needle), "missing {needle}");
    }
}

#[test]
fn thesis_tracker_config_file_is_valid() {
    let path = ins_tests::repo_root().join("configs/thesis-tracker.toml");
    let out = Command::new(BIN).args(["config", "--check"]).arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// `--smoothed-out` writes the stride smoother's trajectory beside the causal
/// one, row for row, and leaves the causal one as it is without it.
#[test]
fn smoothed_out_writes_a_second_trajectory_and_keeps_the_causal_one() {
    let Some(data) = shared_data("smoothed_out_writes_a_second_trajectory_and_keeps_the_causal_one") else {
        return;
    };
    let input = data.join("xio_short_walk.csv");
    let dir = TempDir::new("smooth").unwrap();
    let (_, plain) = replay(&input, &[], &dir);
    let smoothed = dir.path().join("smoothed.csv");
    let (_, causal) = replay(&input, &["--smoothed-out", smoothed.to_str().unwrap()], &dir);
    assert_eq!(causal, plain, "the causal trajectory must not change");
    let (header, rows) = read_trajectory(&smoothed).unwrap();
    assert_eq!(header, HEADER);
    assert_eq!(rows.len(), causal.len());
    assert!(rows.iter().zip(&causal).all(|(s, c)| s[0] == c[0] && s[11] == c[11]), "same times and states");
    assert_eq!(rows.last(), causal.last(), "the smoothed track ends where the causal one does");
    let moved = rows.iter().zip(&causal).filter(|(s, c)| (s[1] - c[1]).abs() + (s[2] - c[2]).abs() > 1e-3);
    assert!(moved.count() > 1000, "strides must be smoothed");
}
