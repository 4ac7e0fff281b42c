//! `ins-cli experiments` end to end: the real binary regenerates the chapter 8
//! tables on simulated recordings. Checks properties, not golden numbers.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_tests::{TempDir, read_trajectory};
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");

/// A CSV written by the command: header and rows of strings.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    // RFC 4180 fields: quoted where they hold a comma or a quote
    let split = |l: &str| {
        let (mut out, mut field, mut quoted, mut chars) =
            (Vec::new(), String::new(), false, l.chars().peekable());
        while let Some(c) = chars.next() {
            match (c, quoted) {
                ('"', true) if chars.peek() == Some(&'"') => {
                    field.push('"');
                    chars.next();
                }
                ('"', _) => quoted = !quoted,
                (',', false) => out.push(std::mem::take(&mut field)),
                _ => field.push(c),
            }
        }
        out.push(field);
        out
    };
    let header = split(lines.next().unwrap());
    (header, lines.map(split).collect())
}

/// `summary.csv` as (group, label, mode) → value.
fn summary(dir: &Path) -> HashMap<(String, String, String), f64> {
    let (h, rows) = csv(&dir.join("summary.csv"));
    let mut out = HashMap::new();
    for r in rows {
        for (c, mode) in h.iter().enumerate().skip(2) {
            out.insert((r[0].clone(), r[1].clone(), mode.clone()), r[c].parse().unwrap_or(f64::NAN));
        }
    }
    out
}

fn case_group(s: &HashMap<(String, String, String), f64>, case: &str) -> String {
    s.keys().map(|k| k.0.clone()).find(|g| g.starts_with(&format!("case {case} ("))).unwrap()
}

#[test]
fn regenerates_the_chapter_8_tables_with_the_thesis_values_beside() {
    let dir = TempDir::new("experiments").unwrap();
    let out = Command::new(BIN)
        .args(["experiments", "--modes", "uog,sillystatus,ann-sillystatus,zupt,eskf", "--out-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    for n in ["8.1", "8.2", "8.3", "8.4", "8.5", "8.6", "8.7", "8.8"] {
        assert!(stdout.contains(&format!("TABLE {n} (regenerated)")), "TABLE {n} missing from the output");
    }
    for f in [
        "table-8.1-case-I-uog",
        "table-8.2-case-I-sillystatus",
        "table-8.3-case-I-ann-sillystatus",
        "table-8.4-case-II-uog",
        "table-8.5-case-II-sillystatus",
        "table-8.6-case-II-ann-sillystatus",
        "case-II-eskf",
        "case-V-zupt",
        "table-8.7-square",
        "table-8.8-case-III-step-and-stop",
        "case-IV-positions",
        "case-V-hand",
        "summary",
        "targets",
    ] {
        for ext in ["csv", "md"] {
            assert!(dir.path().join(format!("{f}.{ext}")).is_file(), "{f}.{ext} not written");
        }
    }
    assert!(std::fs::read_to_string(dir.path().join("experiments.md")).unwrap().contains("### TABLE 8.8"));

    // Table 8.1 carries the thesis' values as transcribed: s in z-axis at 10 s
    let (h, rows) = csv(&dir.path().join("table-8.1-case-I-uog.csv"));
    let col = h.iter().position(|c| c == "thesis 10").unwrap();
    let sz = rows.iter().find(|r| r[1] == "s in z-axis [m]").unwrap();
    assert_eq!(sz[col], "-1.208");

    // the real properties of chapter 8
    let s = summary(dir.path());
    let end3 = |case: &str, mode: &str| {
        let g = case_group(&s, case);
        s[&(g, "error at the end, 3D [m]".to_string(), mode.to_string())]
    };
    for case in ["I", "II", "III"] {
        let (uog, zupt, eskf) = (end3(case, "UOG"), end3(case, "zupt"), end3(case, "eskf"));
        eprintln!("case {case}: 3D error at the end: UOG {uog:.1} m, zupt {zupt:.3} m, eskf {eskf:.3} m");
        assert!(uog > 50.0, "case {case}: the gyro-only mode drifts far: {uog}");
        assert!(uog > 50.0 * zupt && uog > 50.0 * eskf, "case {case}: {uog} vs {zupt}, {eskf}");
        assert!(eskf < 1.0, "case {case}: eskf {eskf}");
    }
    // on the table SillyStatus holds the position (Table 8.2: 1.4 mm after 120 s)
    assert!(end3("I", "SillyStatus") < 0.01, "{}", end3("I", "SillyStatus"));
    // in the hand the attitude resets alone do not stop the drift (Table 8.5)
    assert!(end3("II", "SillyStatus") > 10.0 * end3("II", "eskf"));

    // Table 8.8: the truth closes the square, the thesis' ANN column is there
    let (h, rows) = csv(&dir.path().join("table-8.8-case-III-step-and-stop.csv"));
    let truth = h.iter().position(|c| c == "truth").unwrap();
    let ann = h.iter().position(|c| c == "thesis ANN applied").unwrap();
    let p2d_40 = rows.iter().find(|r| r[0].starts_with("AFTER 40 STEPS") && r[1] == "|p_2D| [m]").unwrap();
    assert!(p2d_40[truth].parse::<f64>().unwrap() < 0.02, "{p2d_40:?}");
    assert_eq!(p2d_40[ann], "0.21");

    // case V in the hand: the steps close the loop within a few % of the
    // path, the thesis' modes drift by hundreds of metres (a simple DR)
    let (h, rows) = csv(&dir.path().join("case-V-hand.csv"));
    let col = |name: &str| h.iter().position(|c| c == name).unwrap_or_else(|| panic!("{name} not in {h:?}"));
    let pct = rows.iter().find(|r| r[1] == "error 2D [% of the path]").unwrap();
    let (hand, uog): (f64, f64) =
        (pct[col("eskf, mount hand")].parse().unwrap(), pct[col("UOG")].parse().unwrap());
    eprintln!("case V back at the start, 2D: hand {hand:.2} %, UOG {uog:.0} % of the path");
    assert!(hand < 10.0 && uog > 100.0, "hand {hand} %, UOG {uog} %");
    let err = rows.iter().find(|r| r[1] == "error 2D [m]").unwrap();
    assert!(err[col("thesis")].contains("fails"), "{err:?}");
}

/// The targets are what `ins-cli replay` of `ins-cli simulate`'s recording gives.
#[test]
fn the_step_and_stop_target_matches_simulate_and_replay() {
    let dir = TempDir::new("experiments-target").unwrap();
    let out = Command::new(BIN)
        .args(["experiments", "--quiet", "--cases", "III", "--modes", "zupt", "--out-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (h, rows) = csv(&dir.path().join("targets.csv"));
    assert_eq!(h[0], "target");
    let row = rows.iter().find(|r| r[0].starts_with("case III")).unwrap();
    assert_eq!(row[1], "eskf", "the targets are measured in the default mode");
    let ours: f64 = row[2].parse().unwrap();

    let log = dir.path().join("ss.log");
    let sim = Command::new(BIN)
        .args(["simulate", "step-and-stop", "--quiet", "--duration", "120", "--out"])
        .arg(&log)
        .output()
        .unwrap();
    assert!(sim.status.success());
    let traj = dir.path().join("ss.csv");
    let rep =
        Command::new(BIN).arg("replay").arg(&log).args(["--quiet", "--out"]).arg(&traj).output().unwrap();
    assert!(rep.status.success(), "{}", String::from_utf8_lossy(&rep.stderr));
    let (_, est) = read_trajectory(&traj).unwrap();
    let mut truth_path = log.as_os_str().to_owned();
    truth_path.push(".truth.csv");
    let (_, truth) = read_trajectory(Path::new(&truth_path)).unwrap();
    // after 40 steps = the end of the script, 115.8 s
    let k = truth.iter().rposition(|t| t[0] <= 115.8 + 1e-9).unwrap();
    let err = (est[k][1] - truth[k][2]).hypot(est[k][2] - truth[k][3]);
    assert!((err - ours).abs() < 1e-4, "experiments {ours} vs replay {err}");
    eprintln!("step and stop, 40 steps, eskf: {ours:.3} m 2D (target 0.10 m, thesis 0.21 m)");
}

#[test]
fn refuses_bad_arguments() {
    for args in [
        &["experiments", "--cases", "VII"][..],
        &["experiments", "--modes", "gyro"],
        &["experiments", "--duration", "-5"],
        &["experiments", "--model", "/nonexistent/model.npz"],
    ] {
        let out = Command::new(BIN).args(args).output().unwrap();
        assert!(!out.status.success(), "{args:?} must fail");
        assert!(!String::from_utf8_lossy(&out.stderr).is_empty());
    }
}
