//! `ins-cli eval` on real pyshoe trials, cross-checked against the independent
//! evaluator `../shared/tools/ins_eval.py` on the same trajectory.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_tests::{TempDir, shared_data};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");

/// `python3` with numpy, or `None` (skipping outside CI).
fn python_with_numpy(test: &str) -> Option<String> {
    let ok = Command::new("python3").args(["-c", "import numpy"]).output().is_ok_and(|o| o.status.success());
    if ok {
        return Some("python3".into());
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{test}: CI=true needs python3 with numpy (the .ci/run venv provides it)");
    }
    eprintln!("SKIP {test}: python3 with numpy not available");
    None
}

#[test]
fn eval_agrees_with_the_independent_evaluator() {
    let Some(data) = shared_data("eval_agrees_with_the_independent_evaluator") else { return };
    let Some(py) = python_with_numpy("eval_agrees_with_the_independent_evaluator") else { return };
    let dir = TempDir::new("eval").unwrap();
    let trials = ["2017-11-22-11-22-03", "2018-02-22-10-08-52"];
    copy_trials(&data, &trials, dir.path());
    let eval = |axes: &str| -> Vec<serde_json::Value> {
        let json = dir.path().join(format!("eval-{axes}.json"));
        let out = Command::new(BIN)
            .arg("eval")
            .arg(dir.path())
            .args(["--truth-axes", axes, "--json"])
            .arg(&json)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains("mean over 2 recordings"), "{stdout}");
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        v["results"].as_array().unwrap().clone()
    };
    // the default for pyshoe trials reads the truth as North-East-Up
    let auto = eval("auto");
    let neu = eval("neu");
    let results = eval("enu");
    assert_eq!(results.len(), 2);
    for (a, n) in auto.iter().zip(&neu) {
        assert_eq!(a["truth_axes"], "neu");
        assert_eq!(a["armse"], n["armse"]);
    }

    for ((r, n), t) in results.iter().zip(&neu).zip(trials) {
        assert_eq!(r["name"], t);
        assert!(r["published"]["shoe_armse_2d_m"].as_f64().is_some());
        // the same trajectory through the independent evaluator
        let traj = dir.path().join(format!("{t}_traj.csv"));
        let status = Command::new(BIN)
            .args(["replay", "--quiet", "--out"])
            .arg(&traj)
            .arg(dir.path().join(format!("{t}_imu.csv")))
            .status()
            .unwrap();
        assert!(status.success());
        let truth = dir.path().join(format!("{t}_truth.csv"));
        let tool = ins_tests::repo_root().join("../shared/tools/ins_eval.py");
        let run = |what: &str| -> serde_json::Value {
            let o = Command::new(&py).arg(&tool).arg(what).arg(&traj).arg(&truth).output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            serde_json::from_slice(&o.stdout).unwrap()
        };
        let a = run("armse");
        let d = run("detector");
        // North-East-Up truth: the evaluator on the trajectory with East and
        // North exchanged (a mirror of both tracks leaves the errors unchanged)
        let swapped = dir.path().join(format!("{t}_traj_ne.csv"));
        let text = std::fs::read_to_string(&traj).unwrap();
        let mut lines = text.lines();
        let header = lines.next().unwrap();
        let cols: Vec<&str> = header.split(',').collect();
        let (ie, in_) = (
            cols.iter().position(|c| *c == "pos_e_m").unwrap(),
            cols.iter().position(|c| *c == "pos_n_m").unwrap(),
        );
        let mut out = format!("{header}\n");
        for l in lines {
            let mut f: Vec<&str> = l.split(',').collect();
            f.swap(ie, in_);
            out.push_str(&f.join(","));
            out.push('\n');
        }
        std::fs::write(&swapped, out).unwrap();
        let o = Command::new(&py).arg(&tool).arg("armse").arg(&swapped).arg(&truth).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let a_ne: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for k in ["armse_2d_m", "armse_3d_m", "final_error_2d_m"] {
            let (x, y) = (n["armse"][k].as_f64().unwrap(), a_ne[k].as_f64().unwrap());
            assert!((x - y).abs() <= 1e-4, "{t} neu {k}: ours {x} vs evaluator {y}");
        }
        // the evaluator rounds to 4 decimals; our trajectory CSV rounds positions to 1 µm
        for (ours, theirs) in [
            (&r["armse"]["armse_2d_m"], &a["armse_2d_m"]),
            (&r["armse"]["armse_3d_m"], &a["armse_3d_m"]),
            (&r["armse"]["final_error_2d_m"], &a["final_error_2d_m"]),
            (&r["detector"]["f1"], &d["f1"]),
            (&r["detector"]["false_still_of_moving"], &d["false_still_of_moving"]),
        ] {
            let (x, y) = (ours.as_f64().unwrap(), theirs.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-4, "{t}: ours {x} vs evaluator {y}");
        }
    }
}

#[test]
fn eval_reports_loop_error_without_truth() {
    let Some(data) = shared_data("eval_reports_loop_error_without_truth") else { return };
    let dir = TempDir::new("evalloop").unwrap();
    let json = dir.path().join("eval.json");
    let out = Command::new(BIN)
        .arg("eval")
        .arg(data.join("xio_short_walk.csv"))
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let r = &v["results"][0];
    assert!(r["armse"].is_null());
    let l = r["loop_"]["loop_error_2d_m"].as_f64().unwrap();
    let p = r["loop_"]["path_length_2d_m"].as_f64().unwrap();
    assert!(p > 20.0 && l < 0.05 * p);
}

/// Copy pyshoe trials (IMU, truth) and the published errors into `dir`.
fn copy_trials(data: &std::path::Path, trials: &[&str], dir: &std::path::Path) {
    for t in trials {
        for kind in ["imu", "truth"] {
            let f = format!("{t}_{kind}.csv");
            std::fs::copy(data.join("pyshoe_vicon").join(&f), dir.join(&f)).unwrap();
        }
    }
    std::fs::copy(
        data.join("pyshoe_vicon/pyshoe_published_errors.json"),
        dir.join("pyshoe_published_errors.json"),
    )
    .unwrap();
}

/// ARMSE-2D of one recording in an `eval --json` file.
/// `ins-cli eval DIR ARGS… --json JSON`, which must succeed; its output.
fn eval_to_json<S: AsRef<std::ffi::OsStr>>(
    dir: &std::path::Path,
    args: &[S],
    json: &std::path::Path,
) -> std::process::Output {
    let out = Command::new(BIN).arg("eval").arg(dir).args(args).arg("--json").arg(json).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

fn armse_2d(json: &std::path::Path, name: &str) -> f64 {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    v["results"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["name"] == name)
        .and_then(|r| r["armse"]["armse_2d_m"].as_f64())
        .unwrap()
}

/// `configs/adaptive-gait.toml` keeps the running trials on track: the gait-adapted
/// detector finds the stances of a run (SillyStatus alone: 32 m ARMSE-2D on this
/// run) and stays as good as the default on a walk; the default finds the run
/// through its fallback (docs/navigation.md).
#[test]
fn adaptive_gait_config_finds_the_stances_of_a_run() {
    let Some(data) = shared_data("adaptive_gait_config_finds_the_stances_of_a_run") else { return };
    let dir = TempDir::new("eval-adaptive").unwrap();
    // a walk (0.9 m/s) and a run (1.5 m/s)
    let trials = ["2017-11-22-11-22-03", "2017-11-27-11-19-16"];
    copy_trials(&data, &trials, dir.path());
    let json = dir.path().join("eval.json");
    let adaptive = ins_tests::repo_root().join("configs/adaptive-gait.toml");
    eval_to_json(dir.path(), &[std::ffi::OsStr::new("--config"), adaptive.as_os_str()], &json);
    let armse = |name: &str| armse_2d(&json, name);
    // measured 0.053 m and 0.105 m (pyshoe, SHOE tuned per trial: 0.032 m, 0.109 m)
    let walk = armse("2017-11-22-11-22-03");
    let run = armse("2017-11-27-11-19-16");
    assert!(walk < 0.08, "walk ARMSE-2D {walk}");
    assert!(run < 0.2, "run ARMSE-2D {run}");

    // The default keeps SillyStatus on the walk and falls back to the adaptive
    // detector in the run (measured 0.048 m and 0.436 m); SillyStatus alone
    // loses the run (32.5 m), so the fallback is what finds it.
    let silly = dir.path().join("silly.toml");
    std::fs::write(&silly, "[detector]\nkind = \"sillystatus\"\n").unwrap();
    for (config, walk_max, run_range) in [(None, 0.06, 0.0..1.0), (Some(&silly), 0.06, 5.0..1e9)] {
        let args: Vec<&std::ffi::OsStr> = match config {
            Some(c) => vec!["--config".as_ref(), c.as_os_str()],
            None => vec![],
        };
        eval_to_json(dir.path(), &args, &json);
        let (walk, run) = (armse_2d(&json, trials[0]), armse_2d(&json, trials[1]));
        assert!(walk < walk_max, "{config:?}: walk ARMSE-2D {walk}");
        assert!(run_range.contains(&run), "{config:?}: run ARMSE-2D {run}, expected in {run_range:?}");
    }
}

/// The run latch (docs/navigation.md "A run recogniser"): on a trial that
/// starts running, its first 9.5 g heel strike hands over to the adaptive
/// detector at once instead of after 1.25 s of SillyStatus silence; on a run
/// whose first heel strikes stay below 7 g, the first stance SillyStatus
/// misses does. The early stances that set pyshoe's heading alignment are
/// kept. (The latch's thresholds are fixed values since 2026-12-25; without
/// it these two trials scored 0.390 m and 0.193 m, docs/notes/2026-12-25-rules.md
/// has the ablation of every rule.)
#[test]
fn run_latch_keeps_the_first_stances_of_a_run() {
    let Some(data) = shared_data("run_latch_keeps_the_first_stances_of_a_run") else { return };
    let dir = TempDir::new("eval-run-latch").unwrap();
    let (impact, missed) = ("2017-12-15-18-01-51", "2017-11-27-11-14-03");
    copy_trials(&data, &[impact, missed], dir.path());
    let json = dir.path().join("eval.json");
    eval_to_json::<&str>(dir.path(), &[], &json);
    // measured: 0.073 / 0.097 m
    let (with_impact, with_missed) = (armse_2d(&json, impact), armse_2d(&json, missed));
    assert!(with_impact < 0.12, "{impact}: ARMSE-2D with the run latch {with_impact}");
    assert!(with_missed < 0.13, "{missed}: ARMSE-2D with the missed-stance trigger {with_missed}");
}

/// `configs/pyshoe-shoe-tdnn.toml` (models/shoe.npz, trained on pyshoe's tuned
/// SHOE labels, as SillyStatus' fallback) on two of the network's 8 held-out
/// test trials: it finds the stances of the walk-and-run trial where the
/// default's fallback fails, and stays close to the default on a walk
/// (models/README.md, "shoe.npz").
#[test]
fn shoe_model_config_finds_the_run_the_default_loses() {
    let Some(data) = shared_data("shoe_model_config_finds_the_run_the_default_loses") else { return };
    let dir = TempDir::new("eval-shoe-model").unwrap();
    let trials = ["2017-11-22-11-25-20", "2017-12-15-18-01-51"];
    copy_trials(&data, &trials, dir.path());
    let root = ins_tests::repo_root();
    let eval = |config: Option<&str>, json: &std::path::Path| {
        let mut cmd = Command::new(BIN);
        // the configuration names its model relative to the repository
        cmd.current_dir(&root).arg("eval").arg(dir.path()).arg("--json").arg(json);
        if let Some(c) = config {
            cmd.arg("--config").arg(c);
        }
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        (armse_2d(json, trials[0]), armse_2d(json, trials[1]))
    };
    // measured 0.046 m and 0.083 m; the default's fallback without its run
    // latch (the default before 2026-12-14's run latch): 0.041 m and 0.390 m
    let (walk, run) = eval(Some("configs/pyshoe-shoe-tdnn.toml"), &dir.path().join("shoe.json"));
    assert!(walk < 0.07, "walk ARMSE-2D {walk}");
    assert!(run < 0.15, "walk-and-run ARMSE-2D {run}");
    let (default_walk, _) = eval(None, &dir.path().join("default.json"));
    assert!(default_walk < 0.07, "default walk ARMSE-2D {default_walk}");
}

/// `--still-from "Still shoe"` runs the filter on pyshoe's own tuned labels:
/// on a walk whose first second is walking (so the detector's start differs)
/// it lands close to pyshoe's published figure, and with a label column of
/// "moving" everywhere the filter gets no update and runs away; each run's
/// trajectory is written by `--trajectories` and scores the same through the
/// independent evaluator.
#[test]
fn still_from_a_truth_column_drives_the_filter() {
    let Some(data) = shared_data("still_from_a_truth_column_drives_the_filter") else { return };
    let dir = TempDir::new("eval-still-from").unwrap();
    let trial = "2017-11-22-11-49-03";
    copy_trials(&data, &[trial], dir.path());
    let run = |column: &str, tag: &str| -> (f64, std::path::PathBuf) {
        let json = dir.path().join(format!("{tag}.json"));
        let trajs = dir.path().join(tag);
        let args = [
            std::ffi::OsStr::new("--still-from"),
            column.as_ref(),
            "--trajectories".as_ref(),
            trajs.as_os_str(),
        ];
        eval_to_json(dir.path(), &args, &json);
        (armse_2d(&json, trial), trajs.join(format!("{trial}_traj.csv")))
    };
    // measured 0.051 m (pyshoe's EKF with the same labels: 0.028 m)
    let (labelled, traj) = run("Still shoe", "shoe");
    assert!(labelled < 0.07, "ARMSE-2D with pyshoe's labels {labelled}");
    let rows = std::fs::read_to_string(&traj).unwrap().lines().count();
    assert!(rows > 4000, "{rows} trajectory rows");
    if let Some(py) = python_with_numpy("still_from_a_truth_column_drives_the_filter") {
        let tool = ins_tests::repo_root().join("../shared/tools/ins_eval.py");
        let o = Command::new(&py).arg(&tool).arg("loop").arg(&traj).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(v["path_length_2d_m"].as_f64().unwrap() > 5.0, "{v}");
    }
    // a column that is never still: no zero-velocity update at all
    let truth = dir.path().join(format!("{trial}_truth.csv"));
    let text = std::fs::read_to_string(&truth).unwrap();
    let mut lines = text.lines();
    let mut out = format!("{},Never\n", lines.next().unwrap());
    for l in lines {
        out.push_str(l);
        out.push_str(",0\n");
    }
    std::fs::write(&truth, out).unwrap();
    let (never, _) = run("Never", "never");
    assert!(never > 10.0 * labelled, "no updates: {never} m against {labelled} m");
    // a column that does not exist is an error naming it
    let o = Command::new(BIN).arg("eval").arg(dir.path()).args(["--still-from", "Nope"]).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("Nope"), "{}", String::from_utf8_lossy(&o.stderr));
}

/// With truth, `eval` reports the stride smoother's ARMSE beside the causal one
/// from the same run: the column equals what `--smoothed` reports as its main
/// figure, and the causal figures are those of `--smoothed`'s causal twin.
#[test]
fn eval_reports_the_smoothed_armse_beside_the_causal_one() {
    let Some(data) = shared_data("eval_reports_the_smoothed_armse_beside_the_causal_one") else { return };
    let dir = TempDir::new("eval-smoothed-column").unwrap();
    // a walk whose causal track runs away between stances (0.063 m causal, 0.040 m
    // smoothed; 11-50-42, used before, no longer runs away since
    // `auto_foot_gyro_dps` is 150, nor 2018-02-22-10-10-56 since the pre-walk
    // replay: 0.104 / 0.100 m)
    let trial = "2017-12-15-18-00-13";
    copy_trials(&data, &[trial], dir.path());
    let run = |extra: &[&str], json: &str| -> serde_json::Value {
        let json = dir.path().join(json);
        let out = eval_to_json(dir.path(), extra, &json);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains("armse_2d_smoothed_m") && stdout.contains("smoothed ARMSE-2D"), "{stdout}");
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
    };
    let plain = run(&[], "plain.json");
    let smoothed = run(&["--smoothed"], "smoothed.json");
    let r = &plain["results"][0];
    let s = &smoothed["results"][0];
    assert_eq!(r["armse_smoothed"], s["armse"]);
    let (causal, smooth) =
        (r["armse"]["armse_2d_m"].as_f64().unwrap(), r["armse_smoothed"]["armse_2d_m"].as_f64().unwrap());
    assert!(smooth < 0.75 * causal, "smoothed {smooth} vs causal {causal}");
    assert_eq!(plain["totals"]["mean_armse_2d_smoothed_m"].as_f64(), Some(smooth));
}

/// `eval --folds 3` on 6 pyshoe trials with a 2-candidate space: three folds of
/// two whole recordings; each fold's choice is the candidate of the lowest
/// mean ARMSE-2D over the other four recordings, recomputed here from plain
/// `eval --config` runs of each candidate; the cross-validated mean is the
/// mean of the fold scores, printed and in the JSON.
#[test]
fn eval_folds_cross_validates_a_declared_space() {
    let Some(data) = shared_data("eval_folds_cross_validates_a_declared_space") else { return };
    let dir = TempDir::new("eval-cv").unwrap();
    let trials = [
        "2017-11-22-11-22-03",
        "2017-11-27-11-12-44",
        "2017-12-15-18-00-13",
        "2018-02-22-10-08-52",
        "2018-02-22-10-10-29",
        "2018-02-22-10-10-56",
    ];
    copy_trials(&data, &trials, dir.path());
    let space = dir.path().join("space.toml");
    let sigmas = [0.005, 0.02];
    std::fs::write(&space, "[[grid]]\nkey = \"eskf.filter.zupt_sigma\"\nvalues = [0.005, 0.02]\n").unwrap();
    let json = dir.path().join("cv.json");
    let args = ["--folds", "3", "--space", space.to_str().unwrap()];
    let out = eval_to_json(dir.path(), &args, &json);
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let cv = &v["cv"];
    assert_eq!(cv["folds"], 3);
    assert_eq!(cv["fold_seed"], 18, "the documented default seed");
    assert_eq!(cv["loss"], "2d");

    // the per-recording ARMSE-2D of each candidate, from plain runs
    let plain = |cfg: Option<&str>, name: &str| -> Vec<f64> {
        let j = dir.path().join(format!("{name}.json"));
        let mut a: Vec<String> = vec![];
        if let Some(text) = cfg {
            let c = dir.path().join(format!("{name}.toml"));
            std::fs::write(&c, text).unwrap();
            a = vec!["--config".into(), c.to_str().unwrap().into()];
        }
        eval_to_json(dir.path(), &a, &j);
        trials.iter().map(|t| armse_2d(&j, t)).collect()
    };
    let mut loss = vec![plain(None, "default")];
    for s in sigmas {
        loss.push(plain(Some(&format!("[eskf.filter]\nzupt_sigma = {s}\n")), &format!("sigma-{s}")));
    }
    let names = ["default", "eskf.filter.zupt_sigma=0.005", "eskf.filter.zupt_sigma=0.02"];
    let cands = cv["candidates"].as_array().unwrap();
    assert_eq!(cands.iter().map(|c| c["name"].as_str().unwrap()).collect::<Vec<_>>(), names);
    for (c, l) in cands.iter().zip(&loss) {
        let m = l.iter().sum::<f64>() / l.len() as f64;
        assert!((c["in_sample_2d_m"].as_f64().unwrap() - m).abs() < 1e-9, "{c}");
    }
    // the report beside is the default's, as without --folds
    let base: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("default.json")).unwrap()).unwrap();
    assert_eq!(v["results"], base["results"]);

    let folds = cv["fold_results"].as_array().unwrap();
    assert_eq!(folds.len(), 3);
    let mut seen: Vec<&str> = vec![];
    let mut scores = vec![];
    for (k, f) in folds.iter().enumerate() {
        assert_eq!(f["fold"], k + 1);
        let test: Vec<&str> =
            f["recordings"].as_array().unwrap().iter().map(|r| r.as_str().unwrap()).collect();
        assert_eq!(test.len(), 2, "6 recordings in 3 folds: {f}");
        seen.extend(&test);
        let idx = |set: &dyn Fn(usize) -> bool| (0..trials.len()).filter(|&i| set(i)).collect::<Vec<_>>();
        let held = idx(&|i| test.contains(&trials[i]));
        let train = idx(&|i| !test.contains(&trials[i]));
        let mean = |c: usize, on: &[usize]| on.iter().map(|&i| loss[c][i]).sum::<f64>() / on.len() as f64;
        // the first of the lowest training means: chosen without the fold
        let mut best = 0;
        for c in 1..loss.len() {
            if mean(c, &train) < mean(best, &train) {
                best = c;
            }
        }
        assert_eq!(f["chosen"], names[best], "fold {}", k + 1);
        assert!((f["training_loss_m"].as_f64().unwrap() - mean(best, &train)).abs() < 1e-9);
        let score = f["score_2d_m"].as_f64().unwrap();
        assert!((score - mean(best, &held)).abs() < 1e-9, "fold {} scored on its own recordings", k + 1);
        scores.push(score);
        // printed: fold, its size, the choice, the score
        let row = format!("{:>4} {:>10} {:<28}", k + 1, 2, names[best]);
        assert!(stdout.contains(&row) && stdout.contains(&format!("{score:.4}")), "{row}\n{stdout}");
    }
    seen.sort();
    assert_eq!(seen, trials, "every recording in exactly one fold");
    let cv_mean = cv["cv_mean_2d_m"].as_f64().unwrap();
    assert!((cv_mean - scores.iter().sum::<f64>() / 3.0).abs() < 1e-12);
    let line =
        stdout.lines().find(|l| l.starts_with("cross-validated mean:")).unwrap_or_else(|| panic!("{stdout}"));
    assert_eq!(
        line,
        format!("cross-validated mean: 2D {cv_mean:.4} m, 3D {:.4} m", cv["cv_mean_3d_m"].as_f64().unwrap())
    );
    let d = cv["in_sample_default_2d_m"].as_f64().unwrap();
    assert!(stdout.contains(&format!("in-sample mean (default): 2D {d:.4} m")), "{stdout}");
    assert!(
        stdout.contains(&format!(
            "in-sample mean (best candidate, `{}`)",
            cv["best_candidate"].as_str().unwrap()
        ))
    );
    // each held-out loss is that of the fold's choice on the recording
    for h in cv["held_out"].as_array().unwrap() {
        let i = trials.iter().position(|t| h["recording"] == *t).unwrap();
        let chosen = &folds[h["fold"].as_u64().unwrap() as usize - 1]["chosen"];
        assert_eq!(&h["chosen"], chosen);
        let c = names.iter().position(|n| chosen == n).unwrap();
        assert!((h["loss_2d_m"].as_f64().unwrap() - loss[c][i]).abs() < 1e-9);
        assert_eq!(h["kind"], "armse");
    }
}

/// Fold counts outside 2..=recordings and bad search spaces are refused
/// before anything runs, naming the flag, the file and the key (two copies of
/// the repository's x-io excerpt as recordings: no `../shared` needed).
#[test]
fn eval_folds_refuses_bad_counts_and_spaces() {
    let dir = TempDir::new("eval-cv-errors").unwrap();
    let excerpt = ins_tests::repo_root().join("data/xio_short_walk_excerpt.csv");
    for n in ["a.csv", "b.csv"] {
        std::fs::copy(&excerpt, dir.path().join(n)).unwrap();
    }
    let run = |args: &[&str]| -> String {
        let out = Command::new(BIN).arg("eval").arg(dir.path()).args(args).output().unwrap();
        assert!(!out.status.success(), "{args:?} accepted");
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(!err.contains("panicked") && out.stdout.is_empty(), "{err}");
        err
    };
    for k in ["0", "1"] {
        assert!(run(&["--folds", k]).contains("--folds"), "{k}");
    }
    let e = run(&["--folds", "3"]);
    assert!(e.contains("--folds") && e.contains("3 folds") && e.contains("2 recordings"), "{e}");
    assert!(run(&["--folds"]).contains("5 folds"), "--folds alone is 5");
    assert!(run(&["--fold-seed", "3"]).contains("--folds"));
    assert!(run(&["--folds", "2", "--trajectories", "t"]).contains("cannot be used"));
    let space = |name: &str, text: &str| -> String {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let p = space("typo.toml", "[[candidate]]\nname = \"t\"\nset = { \"detector.foot.acc_limt_g\" = 0.1 }\n");
    let e = run(&["--folds", "2", "--space", &p]);
    assert!(e.contains("typo.toml") && e.contains("detector.foot.acc_limt_g") && e.contains("`t`"), "{e}");
    let p = space("range.toml", "[[grid]]\nkey = \"eskf.filter.zupt_sigma\"\nvalues = [0.01, -1.0]\n");
    let e = run(&["--folds", "2", "--space", &p]);
    assert!(e.contains("range.toml") && e.contains("zupt_sigma"), "{e}");
    let p = space("field.toml", "[[grid]]\nkey = \"eskf.filter.zupt_sigma\"\nvalue = [0.01]\n");
    let e = run(&["--folds", "2", "--space", &p]);
    assert!(e.contains("field.toml") && e.contains("line 3") && e.contains("value"), "{e}");
    let p = space("empty.toml", "loss = \"3d\"\n");
    assert!(run(&["--folds", "2", "--space", &p]).contains("no candidate"));
    let e = run(&["--folds", "2", "--space", "missing.toml"]);
    assert!(e.contains("cannot read search space missing.toml"), "{e}");
}
