//! `ins-cli train` end to end: simulate a labelled walk (the button is pressed
//! while walking, the thesis' labelling method), train a small TDNN on it, and
//! replay with the ANN modes using the model; plus the errors a user meets.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_tests::TempDir;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");

fn ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{:?} failed: {}", cmd, String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn train_on_button_labels_then_replay_with_the_model() {
    let dir = TempDir::new("train").unwrap();
    let log = dir.path().join("walk.log");
    ok(Command::new(BIN)
        .args(["simulate", "step-and-stop", "--duration", "40", "--seed", "4", "--out"])
        .arg(&log));
    let model = dir.path().join("m.npz");
    let report = dir.path().join("report.json");
    let stdout = ok(Command::new(BIN)
        .arg("train")
        .arg(&log)
        .args([
            "--labels",
            "button",
            "--channels",
            "gyr_norm,acc_dev",
            "--model-rate",
            "86",
            "--delays",
            "0:10",
        ])
        .args(["--hidden", "5", "--epochs", "30", "--division", "block", "--seed", "3", "--out"])
        .arg(&model)
        .arg("--report")
        .arg(&report));
    assert!(stdout.contains("trained"), "{stdout}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let splits = r["splits"].as_array().unwrap();
    assert_eq!(splits.len(), 3);
    // on the walk it learned from, the net separates walking from standing far better than chance
    let c = &splits[0]["confusion"];
    let (ss, sm, ms, mm) = (
        c[0][0].as_f64().unwrap(),
        c[0][1].as_f64().unwrap(),
        c[1][0].as_f64().unwrap(),
        c[1][1].as_f64().unwrap(),
    );
    let accuracy = (ss + mm) / (ss + sm + ms + mm);
    assert!(accuracy > 0.8, "training accuracy {accuracy}");

    for mode in ["ann", "ann-sillystatus"] {
        let out = dir.path().join(format!("{mode}.csv"));
        ok(Command::new(BIN)
            .args(["replay", "--quiet", "--mode", mode, "--model"])
            .arg(&model)
            .arg("--out")
            .arg(&out)
            .arg(&log));
        let (_, rows) = ins_tests::read_trajectory(&out).unwrap();
        assert!(rows.len() > 3000);
        assert!(
            rows.iter().any(|r| r[11] == 1.0) && rows.iter().any(|r| r[11] == 0.0),
            "{mode}: both states"
        );
    }
}

#[test]
fn train_and_model_errors_are_clear() {
    let dir = TempDir::new("trainerr").unwrap();
    // a CSV without a button column cannot give button labels
    let csv = dir.path().join("walk.csv");
    let mut text = String::from(
        "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)\n",
    );
    for k in 0..100 {
        text.push_str(&format!("{},0,0,0,0,0,1\n", f64::from(k) * 0.01));
    }
    std::fs::write(&csv, text).unwrap();
    let out = Command::new(BIN)
        .arg("train")
        .arg(&csv)
        .args(["--out"])
        .arg(dir.path().join("m.npz"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("walk.csv") && err.contains("button"), "{err}");
    // a truth column that does not exist
    let out = Command::new(BIN)
        .arg("train")
        .arg(&csv)
        .args(["--labels", "Still vicon", "--out"])
        .arg(dir.path().join("m.npz"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("walk_truth.csv"));
    // a model file that is not an npz archive
    let bad = dir.path().join("bad.npz");
    std::fs::write(&bad, b"not a zip").unwrap();
    let out =
        Command::new(BIN).args(["replay", "--mode", "ann", "--model"]).arg(&bad).arg(&csv).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.npz"));
    // ann mode without any model: the shipped one, named
    let out = Command::new(BIN).args(["replay", "--mode", "ann"]).arg(&csv).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("model embedded:models/default.npz"));
    // --rate is a device's line rate elsewhere: train refuses it and names --model-rate
    let out = Command::new(BIN).args(["train", "--rate", "100", "-o", "m.npz"]).arg(&csv).output().unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--model-rate 100"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
