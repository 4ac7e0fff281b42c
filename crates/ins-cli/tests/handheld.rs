//! The hand mount end to end (docs/handheld.md): the real binary on a real
//! hand-held walk (`../shared/data/ipin_handheld`), scored at the surveyed
//! landmarks after a 2D rigid fit as `../shared/tools/ins_eval.py points`
//! does, a simulated standstill in the hand with a strong tremor, and a real
//! foot-mounted walk that `auto` must navigate as the foot default does.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_tests::{TempDir, read_trajectory, shared_data};
use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");

fn replay(input: &Path, traj: &Path, summary: &Path, extra: &[&str]) -> serde_json::Value {
    let out = Command::new(BIN)
        .arg("replay")
        .arg(input)
        .args(["--quiet", "--out"])
        .arg(traj)
        .arg("--summary")
        .arg(summary)
        .args(extra)
        .output()
        .unwrap();
    assert!(out.status.success(), "replay failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_str(&std::fs::read_to_string(summary).unwrap()).unwrap()
}

/// RMSE after the least-squares 2D rigid fit of `est` onto `truth`.
fn rigid_rmse(est: &[[f64; 2]], truth: &[[f64; 2]]) -> f64 {
    let n = est.len() as f64;
    let mean = |v: &[[f64; 2]]| {
        let s = v.iter().fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
        [s[0] / n, s[1] / n]
    };
    let (me, mt) = (mean(est), mean(truth));
    // the optimal rotation angle: atan2(sum of cross, sum of dot)
    let (mut c, mut d) = (0.0, 0.0);
    for (e, t) in est.iter().zip(truth) {
        let (ex, ey, tx, ty) = (e[0] - me[0], e[1] - me[1], t[0] - mt[0], t[1] - mt[1]);
        d += ex * tx + ey * ty;
        c += ex * ty - ey * tx;
    }
    let a = c.atan2(d);
    let (s, co) = a.sin_cos();
    let sq: f64 = est
        .iter()
        .zip(truth)
        .map(|(e, t)| {
            let (ex, ey) = (e[0] - me[0], e[1] - me[1]);
            let (fx, fy) = (co * ex - s * ey + mt[0], s * ex + co * ey + mt[1]);
            (fx - t[0]).powi(2) + (fy - t[1]).powi(2)
        })
        .sum();
    (sq / n).sqrt()
}

#[test]
fn a_hand_held_walk_is_tracked_by_its_steps() {
    let Some(data) = shared_data("a_hand_held_walk_is_tracked_by_its_steps") else { return };
    let dir = TempDir::new("handheld-ipin").unwrap();
    let imu = data.join("ipin_handheld/trial22_rep02_imu.csv");
    let (traj, summary) = (dir.path().join("t.csv"), dir.path().join("s.json"));
    let s = replay(&imu, &traj, &summary, &["--mount", "auto"]);
    assert_eq!(s["engine"]["mount"], "hand", "auto must choose the hand: {}", s["engine"]);
    let steps = s["engine"]["steps"].as_u64().unwrap();
    assert!((90..=180).contains(&steps), "{steps} steps on a 65 m route");
    let (header, rows) = read_trajectory(&traj).unwrap();
    assert!(header.ends_with(",still,step_len_m,step_heading_deg"), "{header}");
    let text = std::fs::read_to_string(data.join("ipin_handheld/trial22_rep02_truth.csv")).unwrap();
    let truth: Vec<[f64; 3]> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    // the trajectory at the landmark times (rows are 100 Hz from t = 0)
    let at = |t: f64| {
        let k = rows.partition_point(|r| r[0] < t).min(rows.len() - 1);
        [rows[k][1], rows[k][2]]
    };
    let est: Vec<[f64; 2]> = truth.iter().map(|p| at(p[0])).collect();
    let gt: Vec<[f64; 2]> = truth.iter().map(|p| [p[1], p[2]]).collect();
    let route: f64 = gt.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum();
    let rmse = rigid_rmse(&est, &gt);
    // the foot's filter scored 9.85 m on the 24 walks (a standing trajectory ~10 m)
    assert!(rmse < 0.06 * route, "landmark RMSE {rmse:.2} m on a {route:.1} m route");
    // steps are on the rows, with lengths a person walks
    let lens: Vec<f64> = rows.iter().map(|r| r[12]).filter(|&l| l > 0.0).collect();
    assert!(!lens.is_empty() && lens.iter().all(|&l| (0.2..=1.2).contains(&l)), "step lengths {lens:?}");
}

#[test]
fn a_standstill_in_the_hand_with_a_strong_tremor_does_not_move() {
    let dir = TempDir::new("handheld-still").unwrap();
    let log = dir.path().join("hand.log");
    let out = Command::new(BIN)
        .args(["simulate", "hand", "--quiet", "--duration", "120", "--seed", "3", "--tremor", "10", "--out"])
        .arg(&log)
        .output()
        .unwrap();
    assert!(out.status.success(), "simulate failed: {}", String::from_utf8_lossy(&out.stderr));
    let (traj, summary) = (dir.path().join("t.csv"), dir.path().join("s.json"));
    let s = replay(&log, &traj, &summary, &["--mount", "auto"]);
    let d = s["navigation"]["final_error_3d_m"].as_f64().unwrap();
    assert!(d <= 0.05, "{d} m from the start after 120 s still in the hand: {}", s["engine"]);
    // a still hand and a standing foot cannot be told apart, and neither moves
    assert_eq!(s["engine"]["mount"], "undecided");
    assert_eq!(s["engine"]["steps"], 0);
    // the foot's filter alone drifts in that tremor
    let s = replay(&log, &traj, &summary, &["--mount", "foot"]);
    let foot = s["navigation"]["final_error_3d_m"].as_f64().unwrap();
    assert!(foot > 1.0, "{foot} m with the foot's filter: the test premise (a drifting filter) is gone");
}

#[test]
fn auto_navigates_a_foot_as_the_foot_default_does() {
    let Some(data) = shared_data("auto_navigates_a_foot_as_the_foot_default_does") else { return };
    let dir = TempDir::new("handheld-foot").unwrap();
    // its first swing comes 5 s in: auto held the hand until then before 2026-12-25
    let imu = data.join("pyshoe_vicon/2017-11-22-11-27-30_imu.csv");
    let run = |mount: &str| {
        let (traj, summary) =
            (dir.path().join(format!("{mount}.csv")), dir.path().join(format!("{mount}.json")));
        let s = replay(&imu, &traj, &summary, &["--mount", mount]);
        (s, std::fs::read_to_string(&traj).unwrap())
    };
    let (s, auto) = run("auto");
    let (_, foot) = run("foot");
    assert_eq!(s["engine"]["mount"], "foot", "{}", s["engine"]);
    assert!(auto == foot, "auto's trajectory differs from the foot default's on a foot-mounted walk");
}
