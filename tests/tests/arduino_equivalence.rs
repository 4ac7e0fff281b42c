//! A 9-DOF recording converted to the thesis' Arduino raw format gives the same
//! attitude as the recording read from CSV, within quantisation: this checks the
//! LSB constants and the magnetometer remap end to end (reader → units → engine).
//!
//! The conversion here is written independently of `ins_core::units` (it follows
//! `../shared/tools/to_arduino.py`): raw = round(value / LSB), and the firmware's
//! magnetometer axes are the inverse of 7.2.1's remap, raw = (−mag.y, mag.x, mag.z).

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_core::engine::run_all;
use ins_core::units::Units;
use ins_core::{Config, Engine, Sample};
use ins_serial::{Format, read_all, read_file};

const ACC_G_PER_LSB: f64 = 0.061e-3;
const GYR_DPS_PER_LSB: f64 = 17.5e-3;
const MAG_G_PER_LSB: f64 = 1.0 / 6842.0;

fn q(v: f64, lsb: f64) -> i64 {
    (v / lsb).round().clamp(-32768.0, 32767.0) as i64
}

fn to_arduino_lines(samples: &[Sample]) -> String {
    let t0 = samples[0].time_s;
    let mut out = String::new();
    for s in samples {
        let m = s.mag_ut.expect("9-DOF recording") / 100.0; // µT → G
        let fields = [
            q(-m.y, MAG_G_PER_LSB),
            q(m.x, MAG_G_PER_LSB),
            q(m.z, MAG_G_PER_LSB),
            q(s.gyr_dps.x, GYR_DPS_PER_LSB),
            q(s.gyr_dps.y, GYR_DPS_PER_LSB),
            q(s.gyr_dps.z, GYR_DPS_PER_LSB),
            q(s.acc_g.x, ACC_G_PER_LSB),
            q(s.acc_g.y, ACC_G_PER_LSB),
            q(s.acc_g.z, ACC_G_PER_LSB),
            ((s.time_s - t0) * 1000.0).round() as i64,
        ];
        for f in fields {
            out.push_str(&f.to_string());
            out.push(' ');
        }
        out.push_str("0\n");
    }
    out
}

#[test]
fn arduino_and_csv_give_the_same_attitude() {
    let Some(data) = ins_tests::shared_data("arduino_and_csv_give_the_same_attitude") else { return };
    let units = Units::default();
    let csv = read_file(&data.join("fusion_sensor_data.csv"), Format::Auto, &units).unwrap();
    assert_eq!(csv.format, Format::Csv);
    let samples: Vec<Sample> = csv.samples().copied().collect();
    assert!(samples.iter().all(|s| s.mag_ut.is_some()));
    let text = to_arduino_lines(&samples);
    let ard = read_all(text.as_bytes(), "fusion.log", Format::Auto, &units).unwrap();
    assert_eq!(ard.format, Format::Arduino);
    assert_eq!(ard.len(), samples.len());

    // per-sample units agree within half an LSB (and the time within 0.5 ms)
    for (a, c) in ard.samples().zip(&samples) {
        assert!((a.acc_g - c.acc_g).amax() <= 0.5 * ACC_G_PER_LSB + 1e-12);
        assert!((a.gyr_dps - c.gyr_dps).amax() <= 0.5 * GYR_DPS_PER_LSB + 1e-12);
        let dm = a.mag_ut.unwrap() - c.mag_ut.unwrap();
        assert!(dm.amax() <= 0.5 * MAG_G_PER_LSB * 100.0 + 1e-9, "magnetometer remap: {dm:?}");
        assert!(
            ((a.time_s - ard.records[0].sample.time_s) - (c.time_s - samples[0].time_s)).abs()
                <= 0.0005 + 1e-9
        );
    }

    // the engine's attitude agrees along the whole hand-moved recording
    let mut cfg = Config::default();
    cfg.attitude.mag_heading = ins_core::config::MagHeading::Always;
    let from_csv = run_all(&mut Engine::new(cfg.clone()).unwrap(), &samples);
    let ard_samples: Vec<Sample> = ard.samples().copied().collect();
    let from_ard = run_all(&mut Engine::new(cfg).unwrap(), &ard_samples);
    assert_eq!(from_csv.len(), from_ard.len());
    let worst = from_csv
        .iter()
        .zip(&from_ard)
        .map(|(a, b)| a.attitude.angle_to(&b.attitude).to_degrees())
        .fold(0.0, f64::max);
    let used = from_csv.iter().filter(|o| o.mag_heading_used).count();
    eprintln!("worst attitude difference {worst:.3}°, magnetometer heading on {used} samples");
    assert!(used > 1000, "the magnetometer heading must take part in the comparison");
    assert!(worst < 1.0, "attitude differs by {worst}° between CSV and Arduino input");
}
