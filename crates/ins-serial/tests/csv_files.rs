//! CSV recordings: real files from `../shared/data`, header errors, bad rows.

// clippy.toml allows unwrap in #[test] functions only; the helpers here are test code too.
#![allow(clippy::unwrap_used)]

use ins_core::units::Units;
use ins_serial::{Format, ReadError, read_all, read_file};
use std::io::Write;

const XIO_HEADER: &str = "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),\
                          Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)";

fn temp_file(name: &str, content: &[u8]) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::File::create(&path).unwrap().write_all(content).unwrap();
    (dir, path)
}

#[test]
fn xio_short_walk() {
    let Some(data) = ins_tests::shared_data("xio_short_walk") else {
        return;
    };
    let path = data.join("xio_short_walk.csv");
    let rec = read_file(&path, Format::Auto, &Units::default()).unwrap();
    assert_eq!(rec.format, Format::Csv);
    assert_eq!(rec.len(), 16539);
    assert!(rec.rejected_counts.is_empty(), "{}", rec.rejected_counts);
    assert_eq!(rec.source, path.display().to_string());
    let first = rec.records[0];
    assert_eq!(first.line, 2);
    assert_eq!(first.sample.time_s, 0.0);
    assert_eq!(first.sample.gyr_dps[1], -0.7708032);
    assert_eq!(first.sample.acc_g[2], 0.8312204);
    assert!(first.sample.mag_ut.is_none() && first.raw.is_none());
    assert_eq!(rec.records.last().unwrap().line, 16540);
    // about 400 Hz
    let span = rec.records.last().unwrap().sample.time_s;
    let rate = (rec.len() - 1) as f64 / span;
    assert!((rate - 400.0).abs() < 5.0, "{rate}");
    assert!(rec.samples().all(|s| s.acc_g.norm() < 20.0));
}

#[test]
fn fusion_sensor_data_has_a_magnetometer() {
    let Some(data) = ins_tests::shared_data("fusion_sensor_data") else {
        return;
    };
    let rec = read_file(&data.join("fusion_sensor_data.csv"), Format::Csv, &Units::default()).unwrap();
    assert_eq!(rec.len(), 13514);
    assert!(rec.rejected_counts.is_empty());
    assert!(rec.samples().all(|s| s.mag_ut.is_some()));
    let mag = rec.records[0].sample.mag_ut.unwrap();
    assert_eq!((mag[0], mag[2]), (15.3017, -41.06483));
    // the Earth's field: tens of microtesla
    assert!(rec.samples().all(|s| {
        let n = s.mag_ut.unwrap_or_default().norm();
        (20.0..80.0).contains(&n)
    }));
}

#[test]
fn pyshoe_trial_reads_completely() {
    let Some(data) = ins_tests::shared_data("pyshoe_trial") else {
        return;
    };
    let path = data.join("pyshoe_vicon/2017-11-22-11-22-03_imu.csv");
    let rec = read_file(&path, Format::Auto, &Units::default()).unwrap();
    assert_eq!(rec.len(), 6490);
    assert!(rec.rejected_counts.is_empty());
    // z-down sensor: at rest acc z ≈ -1 g
    assert!(rec.records[0].sample.acc_g[2] < -0.9);
}

#[test]
fn missing_file_names_the_path() {
    let e = read_file(std::path::Path::new("missing.csv"), Format::Auto, &Units::default()).unwrap_err();
    assert!(matches!(e, ReadError::Open { .. }));
    assert!(e.to_string().starts_with("missing.csv: No such file"), "{e}");
}

#[test]
fn missing_column_error_names_column_and_file() {
    let header = XIO_HEADER.replace(",Gyroscope Y (deg/s)", "");
    let (_dir, path) = temp_file("xio.csv", format!("{header}\n0,1,2,3,4,5\n").as_bytes());
    let e = read_file(&path, Format::Auto, &Units::default()).unwrap_err();
    let text = e.to_string();
    assert!(
        text.starts_with(&format!(
            "{}: line 1: missing column \"Gyroscope Y (deg/s)\" in header",
            path.display()
        )),
        "{text}"
    );
    assert!(matches!(e, ReadError::Header { line: 1, .. }));
}

#[test]
fn bad_rows_are_rejected_with_line_numbers_and_the_rest_kept() {
    let input = format!(
        "\u{feff}{XIO_HEADER}\r\n\
         0,1,2,3,0,0,1\r\n\
         0.01,1,2\r\n\
         0.02,1,2,x,0,0,1\r\n\
         \r\n\
         0.03,1,2,3,0,NaN,1\r\n\
         0.04,1,2,3,0,0,inf\r\n\
         0.05,1,2,3,0,0,1\r\n\
         0.06,1,2,3,0,0,1"
    );
    let mut bytes = input.into_bytes();
    bytes.extend_from_slice(b"\n0.07,1,\xff,3,0,0,1\n0.08,1,2,3,0,0,1\n");
    let rec = read_all(&bytes[..], "rows.csv", Format::Auto, &Units::default()).unwrap();
    assert_eq!(rec.format, Format::Csv);
    let lines: Vec<u64> = rec.records.iter().map(|r| r.line).collect();
    assert_eq!(lines, [2, 8, 9, 11]);
    let rejected: Vec<(u64, &str)> = rec.rejected.iter().map(|r| (r.line, r.reason)).collect();
    assert_eq!(
        rejected,
        [
            (3, "field_count"),
            (4, "not_a_number"),
            (5, "empty"),
            (6, "not_finite"),
            (7, "not_finite"),
            (10, "not_utf8"),
        ]
    );
    assert_eq!(
        rec.rejected_counts.to_string(),
        "6 lines rejected (1 empty, 1 field_count, 1 not_a_number, 2 not_finite, 1 not_utf8)"
    );
    assert_eq!(rec.rejected[1].to_string(), "line 4: column \"Gyroscope Z (deg/s)\" is not a number: \"x\"");
}

#[test]
fn unit_conversions_through_the_reader() {
    let input = "time (s), gyroscope x (rad/s), gyroscope y (rad/s), gyroscope z (rad/s), \
                 accelerometer x (m/s^2), accelerometer y (m/s²), accelerometer z (m/s^2), \
                 magnetometer x (G), magnetometer y (G), magnetometer z (G), Button\n\
                 0.5, 3.141592653589793, 0, 0, 0, 0, 9.80665, 0.25, -0.5, 0.1, 1\n";
    let rec = read_all(input.as_bytes(), "si.csv", Format::Auto, &Units::default()).unwrap();
    let s = rec.records[0].sample;
    assert!((s.gyr_dps[0] - 180.0).abs() < 1e-9);
    assert!((s.acc_g[2] - 1.0).abs() < 1e-12);
    let mag = s.mag_ut.unwrap();
    assert!((mag[0] - 25.0).abs() < 1e-12 && (mag[1] + 50.0).abs() < 1e-12);
    assert!((mag[2] - 10.0).abs() < 1e-12);
    assert_eq!((s.time_s, s.button), (0.5, Some(true)));
}

#[test]
fn header_only_or_all_bad_is_no_valid_sample() {
    let e = read_all(format!("{XIO_HEADER}\n1,2\n").as_bytes(), "short.csv", Format::Csv, &Units::default())
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "short.csv: no valid sample in 2 lines; 1 line rejected (1 field_count); \
         first: line 2: expected 7 fields, found 2"
    );
    // explicit CSV on Arduino data: the first line is not a usable header
    let e = read_all(&b"1 2 3 4 5 6 7 8 9\n"[..], "a.log", Format::Csv, &Units::default()).unwrap_err();
    assert!(e.to_string().starts_with("a.log: line 1: missing column \"Time (s)\""), "{e}");
}
