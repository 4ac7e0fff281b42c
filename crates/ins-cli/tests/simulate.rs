//! `ins-cli simulate` end to end: the real binary writes a simulated recording,
//! `ins-cli replay` tracks it, and the result is compared with the ground truth.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_tests::{TempDir, read_trajectory};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");
const TRUTH_HEADER: &str =
    "time_s,millis,pos_e_m,pos_n_m,pos_u_m,vel_e_mps,vel_n_mps,vel_u_mps,q_w,q_x,q_y,q_z,still,button";

fn simulate(dir: &TempDir, scenario: &str, extra: &[&str]) -> PathBuf {
    let log = dir.path().join(format!("{scenario}.log"));
    let out = Command::new(BIN)
        .args(["simulate", scenario, "--quiet", "--out"])
        .arg(&log)
        .args(extra)
        .output()
        .unwrap();
    assert!(out.status.success(), "simulate failed: {}", String::from_utf8_lossy(&out.stderr));
    log
}

/// Replay `log` in `mode`; returns the 2D and 3D distance of the final
/// position from the true final position, and the number of rows.
fn replay_error(log: &Path, mode: &str) -> (f64, f64, usize) {
    let traj = log.with_extension(format!("{mode}.csv"));
    let out = Command::new(BIN)
        .arg("replay")
        .arg(log)
        .args(["--quiet", "--mode", mode, "--out"])
        .arg(&traj)
        .output()
        .unwrap();
    assert!(out.status.success(), "replay failed: {}", String::from_utf8_lossy(&out.stderr));
    let (_, rows) = read_trajectory(&traj).unwrap();
    let mut truth_path = log.as_os_str().to_owned();
    truth_path.push(".truth.csv");
    let (header, truth) = read_trajectory(Path::new(&truth_path)).unwrap();
    assert_eq!(header, TRUTH_HEADER);
    assert_eq!(rows.len(), truth.len(), "one trajectory row per simulated line");
    let (e, t) = (rows.last().unwrap(), truth.last().unwrap());
    let d = [e[1] - t[2], e[2] - t[3], e[3] - t[4]];
    ((d[0] * d[0] + d[1] * d[1]).sqrt(), (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(), rows.len())
}

#[test]
fn writes_the_firmware_line_format_and_the_truth() {
    let dir = TempDir::new("sim-format").unwrap();
    let log = simulate(&dir, "step-and-stop", &["--duration", "20", "--seed", "5"]);
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    assert!((1700..=1740).contains(&lines.len()), "{} lines for 20 s at 86 Hz", lines.len());
    for l in &lines {
        assert!(l.ends_with("\r\n"), "Serial.println ends lines in CR LF: {l:?}");
        let fields: Vec<&str> = l.trim_end().split(' ').collect();
        assert_eq!(fields.len(), 11, "{l:?}");
        assert!(fields[..10].iter().all(|f| f.parse::<i64>().is_ok()));
        assert!(fields[10] == "0" || fields[10] == "1");
        // every number is followed by one space; the button digit ends the line
        assert_eq!(l.matches(' ').count(), 10, "{l:?}");
    }
    assert!(lines.iter().any(|l| l.ends_with(" 1\r\n")), "the button is pressed while walking");
    // same seed, same bytes; another seed, other bytes
    let dir2 = TempDir::new("sim-format-2").unwrap();
    let again = simulate(&dir2, "step-and-stop", &["--duration", "20", "--seed", "5"]);
    assert_eq!(std::fs::read(&again).unwrap(), text.as_bytes());
    let other = simulate(&dir, "table", &["--duration", "2", "--seed", "6"]);
    assert_ne!(std::fs::read(&other).unwrap()[..200], text.as_bytes()[..200]);
}

#[test]
fn refuses_unknown_scenarios_and_bad_settings() {
    for args in [
        &["simulate", "jogging"][..],
        &["simulate", "table", "--rate", "0"],
        &["simulate", "hand", "--duration", "-1"],
    ] {
        let out = Command::new(BIN).args(args).output().unwrap();
        assert!(!out.status.success(), "{args:?} must fail");
        assert!(!String::from_utf8_lossy(&out.stderr).is_empty());
    }
}

/// Case III of the thesis: 40 steps on the 4 m square, back at A. Table 8.8
/// reached 0.21 m in 2D with the ANN; the default (zupt) engine must stay under
/// 0.6 m on the default seed, and the gyro-only mode must be far off.
#[test]
fn step_and_stop_closes_the_square() {
    let dir = TempDir::new("sim-square").unwrap();
    let log = simulate(&dir, "step-and-stop", &[]);
    let (zupt_2d, zupt_3d, rows) = replay_error(&log, "zupt");
    let (uog_2d, _, _) = replay_error(&log, "uog");
    let (silly_2d, _, _) = replay_error(&log, "sillystatus");
    eprintln!(
        "step-and-stop, 40 steps, {rows} samples: 2D error back at A: zupt {zupt_2d:.3} m (3D {zupt_3d:.3} m), \
         sillystatus {silly_2d:.2} m, uog {uog_2d:.1} m (thesis Table 8.8: ANN 0.21 m, SillyStatus 21.46 m)"
    );
    assert!(zupt_2d < 0.6, "zupt: {zupt_2d} m after 40 steps");
    assert!(zupt_3d < 1.0, "zupt 3D: {zupt_3d} m");
    assert!(uog_2d > 20.0, "the gyro-only mode must drift far: {uog_2d} m");
    assert!(silly_2d > 2.0 * zupt_2d, "attitude resets alone do not stop the drift: {silly_2d} m");
}

/// Cases I and II: 120 s still on the table and in the hand (Tables 8.1–8.6).
#[test]
fn still_scenarios_drift_after_120_s() {
    let dir = TempDir::new("sim-still").unwrap();
    for scenario in ["table", "hand"] {
        let log = simulate(&dir, scenario, &[]);
        let mut report = Vec::new();
        for mode in ["uog", "sillystatus", "zupt"] {
            let (d2, d3, _) = replay_error(&log, mode);
            report.push(format!("{mode} {d2:.3} m (3D {d3:.3} m)"));
            match mode {
                "uog" => assert!(d3 > 10.0, "{scenario} uog must drift: {d3}"),
                "zupt" => assert!(d3 < 0.1, "{scenario} zupt: {d3} m after 120 s"),
                _ => {}
            }
            if scenario == "table" && mode == "sillystatus" {
                assert!(d3 < 0.01, "on the table SillyStatus holds the position: {d3}");
            }
        }
        eprintln!("{scenario}, 120 s: {}", report.join(", "));
    }
}
