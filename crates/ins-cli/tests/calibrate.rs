//! `ins-cli calibrate` and `ins-cli field` end to end, on the real 9-DOF
//! recording: the fitted magnetometer calibration reduces the spread of the
//! field magnitude, the file loads into `replay --calibration`, and the field
//! at the thesis' site matches Table 4.1.

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_core::calibration_file::CalibrationFile;
use ins_tests::{TempDir, shared_data};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ins-cli");

#[test]
fn calibrate_fusion_recording_reduces_field_spread_and_replays() {
    let Some(data) = shared_data("calibrate_fusion_recording_reduces_field_spread_and_replays") else {
        return;
    };
    let rec = data.join("fusion_sensor_data.csv");
    let dir = TempDir::new("calibrate").unwrap();
    let cal = dir.path().join("calibration.toml");
    let out = Command::new(BIN).arg("calibrate").arg(&rec).arg("-o").arg(&cal).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("|B| raw") && stdout.contains("gyroscope: bias"), "{stdout}");
    // the recording never turns upside down: too few accelerometer poses, said so
    assert!(stdout.contains("accelerometer: not calibrated"), "{stdout}");
    let file = CalibrationFile::from_toml(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    let mag = file.magnetometer.as_ref().unwrap();
    let (before, after) = (mag.field_std_before_ut.unwrap(), mag.field_std_after_ut.unwrap());
    // measured: 2.05 µT of 42.79 (4.8 %) before, 1.76 µT of 48.77 (3.6 %) after
    assert!(after < before, "{after} vs {before}");
    assert!(after / mag.field_ut < 0.04, "relative spread {}", after / mag.field_ut);
    let traj = dir.path().join("traj.csv");
    let out = Command::new(BIN)
        .arg("replay")
        .arg(&rec)
        .args(["--quiet", "--calibration"])
        .arg(&cal)
        .arg("--out")
        .arg(&traj)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // a file estimated in another alignment is refused with the fix
    let out = Command::new(BIN)
        .arg("replay")
        .arg(&rec)
        .args(["--quiet", "--align", "PXNYNZ", "--calibration"])
        .arg(&cal)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--align PXNYNZ"));
}

#[test]
fn field_prints_the_thesis_site() {
    let out = Command::new(BIN)
        .args([
            "field",
            "--lat",
            "49.1962214",
            "--lon",
            "16.5407075",
            "--height",
            "360",
            "--date",
            "2015-04-16",
        ])
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{s}");
    assert!(s.contains("WMM-2015") && s.contains("4.0214") && s.contains("48876.3"), "{s}");
    let out = Command::new(BIN).args(["field", "--lat", "49"]).output().unwrap();
    assert!(!out.status.success());
}

/// Live calibration from the simulated device (the `tumble` scenario over a
/// pseudo-terminal, datasheet-sized errors drawn by the seed): the guidance
/// runs until the data suffice, the file undoes what the simulator drew, and
/// the raw recording made on the way re-estimates to the same parameters.
#[test]
fn live_calibration_from_the_simulated_device_recovers_the_drawn_errors() {
    use ins_core::sim::{Scenario, SensorErrors, SimConfig, Simulator};
    let dir = TempDir::new("calibrate-live").unwrap();
    let (cal, raw) = (dir.path().join("cal.toml"), dir.path().join("raw.log"));
    let out = Command::new(BIN)
        .args(["calibrate", "--sim", "tumble", "--seed", "3", "--speed", "25", "--plain", "-o"])
        .arg(&cal)
        .arg("--record")
        .arg(&raw)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{stdout}{stderr}");
    // guidance on stderr: poses counted up, a hint, and the end
    assert!(stderr.contains("poses 26/12") && stderr.contains("points up"), "{stderr}");
    assert!(stderr.contains("enough data"), "{stderr}");
    let file = CalibrationFile::from_toml(&std::fs::read_to_string(&cal).unwrap()).unwrap();

    let sim =
        Simulator::new(SimConfig::new(Scenario::Tumble).with_seed(3).with_errors(SensorErrors::datasheet()))
            .unwrap();
    let [acc, _, mag] = sim.sensors().map(Clone::clone);
    let a = file.accelerometer.as_ref().unwrap();
    assert_eq!(a.method, "sphere");
    let off = (nalgebra::Vector3::from(a.offset) - acc.bias).amax();
    assert!(off < 3e-3, "accelerometer offset {:?} vs drawn {} (off {off} g)", a.offset, acc.bias);
    let m = file.magnetometer.as_ref().unwrap();
    let hard = (nalgebra::Vector3::from(m.correction.offset) - mag.bias).amax();
    assert!(hard < 1.0, "hard iron {:?} vs drawn {} (off {hard} µT)", m.correction.offset, mag.bias);
    assert!(m.field_std_after_ut.unwrap() < 0.1 * m.field_std_before_ut.unwrap());

    // the recording of the session gives the same estimate
    let cal2 = dir.path().join("cal2.toml");
    let out = Command::new(BIN).arg("calibrate").arg(&raw).arg("-o").arg(&cal2).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let again = CalibrationFile::from_toml(&std::fs::read_to_string(&cal2).unwrap()).unwrap();
    assert_eq!(again.accelerometer, file.accelerometer);
    assert_eq!(again.magnetometer, file.magnetometer);
}

/// Stopped after 8 s of data (two poses, a sliver of the field sphere): both
/// fits refuse, the reasons are printed, no file is written, exit status 2.
#[test]
fn live_calibration_stopped_early_refuses() {
    let dir = TempDir::new("calibrate-short").unwrap();
    let cal = dir.path().join("cal.toml");
    let out = Command::new(BIN)
        .args(["calibrate", "--sim", "--duration", "8", "--speed", "25", "--plain", "-o"])
        .arg(&cal)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(!out.status.success(), "{stdout}{stderr}");
    assert!(stderr.contains("stopped before the data sufficed"), "{stderr}");
    assert!(stdout.contains("accelerometer: not calibrated"), "{stdout}");
    assert!(stderr.contains("nothing could be calibrated"), "{stderr}");
    assert!(!cal.exists());
}
