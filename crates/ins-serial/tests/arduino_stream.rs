//! Arduino lines through the streaming reader: field counts, terminators,
//! garbage, timing, auto-detection.

// clippy.toml allows unwrap in #[test] functions only; the helpers here are test code too.
#![allow(clippy::unwrap_used)]

use ins_core::units::Units;
use ins_serial::{Format, ReadError, Record, SampleReader, read_all};
use proptest::prelude::*;

fn records(input: &[u8], format: Format) -> (Vec<Record>, SampleReader<&[u8]>) {
    let mut reader = SampleReader::new(input, format, Units::default()).unwrap();
    let records = reader.by_ref().collect::<Result<Vec<_>, _>>().unwrap();
    (records, reader)
}

#[test]
fn nine_ten_and_eleven_fields_with_firmware_whitespace() {
    let input = b"1 2 3 4 5 6 7 8 9 \n\
                  1 2 3 4 5 6 7 8 9 1000 \r\n\
                  -1 -2 -3 -4 -5 -6 -7 -8 -9 1010 1\r\n\
                  \t1 2 3 4 5 6 7 8 9 1020 0";
    let (recs, reader) = records(input, Format::Auto);
    assert_eq!(reader.format(), Format::Arduino);
    assert!(reader.counts().is_empty());
    assert_eq!(recs.len(), 4);
    assert_eq!(recs.iter().map(|r| r.line).collect::<Vec<_>>(), [1, 2, 3, 4]);
    let raw: Vec<_> = recs.iter().map(|r| r.raw.unwrap()).collect();
    assert_eq!(raw[0].millis, None);
    assert_eq!((raw[1].millis, raw[1].button), (Some(1000), None));
    assert_eq!((raw[2].millis, raw[2].button), (Some(1010), Some(true)));
    assert_eq!(raw[2].gyr, [-4, -5, -6]);
    assert_eq!(raw[3].button, Some(false));
    // physical units via Units::to_sample (thesis constants, magnetometer remap)
    let s = recs[2].sample;
    assert!((s.acc_g[0] - (-7.0 * 0.061e-3)).abs() < 1e-15);
    assert!((s.gyr_dps[2] - (-6.0 * 17.5e-3)).abs() < 1e-15);
    let mag = s.mag_ut.unwrap();
    assert!((mag[0] - (-2.0 / 6842.0 * 100.0)).abs() < 1e-12);
    assert!((mag[1] - (1.0 / 6842.0 * 100.0)).abs() < 1e-12);
    assert_eq!(s.button, Some(true));
}

#[test]
fn time_from_millis_and_from_the_nominal_rate() {
    let (recs, _) = records(
        b"0 0 0 0 0 0 0 0 0 500 0\n0 0 0 0 0 0 0 0 0 512 0\n0 0 0 0 0 0 0 0 0 523 0\n",
        Format::Arduino,
    );
    let t: Vec<f64> = recs.iter().map(|r| r.sample.time_s).collect();
    assert_eq!(t, [0.0, 0.012, 0.023]);

    let (recs, _) = records(&b"0 0 0 0 0 0 0 0 0\n".repeat(4), Format::Arduino);
    let t: Vec<f64> = recs.iter().map(|r| r.sample.time_s).collect();
    assert_eq!(t, [0.0, 1.0 / 86.0, 2.0 / 86.0, 3.0 / 86.0]);

    // across the 32-bit wrap of millis()
    let input = format!("0 0 0 0 0 0 0 0 0 {}\n0 0 0 0 0 0 0 0 0 6\n", u32::MAX - 3);
    let (recs, _) = records(input.as_bytes(), Format::Arduino);
    assert!((recs[1].sample.time_s - 0.010).abs() < 1e-12);
}

/// A hand-written equivalent of `to_arduino.py --garbage-every 50`: the four
/// kinds of junk it injects, plus the UTF-8 form its latin-1 round trip really
/// writes for the first one (`00 c3 bf c3 be`, which is valid UTF-8).
fn garbage_fixture(good: usize, every: usize) -> (Vec<u8>, Vec<(u64, u32)>, [usize; 5]) {
    let junk: [&[u8]; 5] = [
        b"\x00\xff\xfe garbage",
        b"12 34",
        b"1 2 3 4 5 6 7 8 9 x 11",
        &[b'9'; 400],
        "\u{0}\u{ff}\u{fe} garbage".as_bytes(),
    ];
    let mut out = Vec::new();
    let mut expected = Vec::new();
    let mut used = [0usize; 5];
    let mut line = 0u64;
    for k in 0..good {
        if k > 0 && k % every == 0 {
            let j = (k / every) % junk.len();
            out.extend_from_slice(junk[j]);
            out.push(b'\n');
            used[j] += 1;
            line += 1;
        }
        let millis = 1000 + 10 * k as u32;
        let v = k as i16;
        out.extend_from_slice(format!("{v} -{v} 3 4 5 6 7 8 16000 {millis} {}\r\n", k % 2).as_bytes());
        line += 1;
        expected.push((line, millis));
    }
    (out, expected, used)
}

#[test]
fn every_good_line_survives_garbage_and_counts_are_exact() {
    let (input, expected, used) = garbage_fixture(1000, 50);
    let rec = read_all(&input[..], "fixture.log", Format::Auto, &Units::default()).unwrap();
    assert_eq!(rec.format, Format::Arduino);
    assert_eq!(rec.len(), 1000);
    for (r, (line, millis)) in rec.records.iter().zip(&expected) {
        assert_eq!(r.line, *line);
        assert_eq!(r.raw.unwrap().millis, Some(*millis));
        assert!((r.sample.time_s - f64::from(millis - 1000) / 1000.0).abs() < 1e-9);
    }
    let c = &rec.rejected_counts;
    assert_eq!(c.get("not_utf8"), used[0] as u64);
    assert_eq!(c.get("field_count"), (used[1] + used[4]) as u64);
    assert_eq!(c.get("not_integer"), used[2] as u64);
    assert_eq!(c.get("too_long"), used[3] as u64);
    assert_eq!(c.total(), 19);
    assert_eq!(c.iter().count(), 4);
    assert_eq!(rec.rejected.len(), 19);
    // the first junk line comes after 50 good lines
    assert_eq!(rec.rejected[0].line, 51);
    assert_eq!(rec.rejected[0].reason, "field_count");
    assert_eq!(rec.rejected[0].to_string(), "line 51: expected 9, 10 or 11 fields, found 2");
    let not_integer = rec.rejected.iter().find(|r| r.reason == "not_integer").unwrap();
    assert_eq!(not_integer.message, "field 10 (millis) is not an integer: \"x\"");
    let too_long = rec.rejected.iter().find(|r| r.reason == "too_long").unwrap();
    assert_eq!(too_long.message, "line too long: 400 bytes (limit 256)");
}

#[test]
fn lines_around_a_bad_one_are_all_delivered() {
    let input = b"1 2 3 4 5 6 7 8 9 10 0\n\
                  1 2 3 4 5 6 7 8 40000 20 0\n\
                  \n\
                  1 2 3 4 5 6 7 8 9 30 0\n";
    let (recs, reader) = records(input, Format::Arduino);
    assert_eq!(recs.iter().map(|r| r.line).collect::<Vec<_>>(), [1, 4]);
    let rejected: Vec<_> = reader.recent_rejections().map(|r| (r.line, r.reason)).collect();
    assert_eq!(rejected, [(2, "out_of_range"), (3, "empty")]);
    assert_eq!(
        reader.first_rejections()[0].message,
        "field acc_z out of range: 40000 (allowed -32768..=32767)"
    );
}

#[test]
fn auto_detection_reads_past_junk_at_the_start_of_a_stream() {
    // a port opened mid-transmission: binary noise, a blank line, then data
    let input = b"\xff\xfe\x00\n\n1 2 3 4 5 6 7 8 9 10 0\n";
    let (recs, reader) = records(input, Format::Auto);
    assert_eq!(reader.format(), Format::Arduino);
    assert_eq!(recs.len(), 1);
    assert_eq!(recs[0].line, 3);
    assert_eq!(reader.counts().get("not_utf8"), 1);
    assert_eq!(reader.counts().get("empty"), 1);

    let e =
        SampleReader::with_name(&b"hello\nworld\n"[..], "x.log", Format::Auto, Units::default()).unwrap_err();
    assert!(matches!(e, ReadError::UnknownFormat { line: 1, .. }));
    assert!(e.to_string().starts_with("x.log: cannot detect the input format: line 1 (\"hello\")"), "{e}");
}

#[test]
fn no_valid_sample_is_an_error_naming_the_source() {
    let e = read_all(&b"12 34\n\n"[..], "<stdin>", Format::Arduino, &Units::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "<stdin>: no valid sample in 2 lines; 2 lines rejected (1 empty, 1 field_count); \
         first: line 1: expected 9, 10 or 11 fields, found 2"
    );
    let e = read_all(&b""[..], "<stdin>", Format::Auto, &Units::default()).unwrap_err();
    assert_eq!(e.to_string(), "<stdin>: no valid sample in 0 lines; no line rejected");
}

proptest! {
    #[test]
    fn every_line_is_a_record_or_a_rejection(input in proptest::collection::vec(
        prop_oneof![
            Just(b"1 2 3 4 5 6 7 8 9 10 1\r\n".to_vec()),
            Just(b"\n".to_vec()),
            Just(b"\r".to_vec()),
            proptest::collection::vec(any::<u8>(), 0..40),
        ], 0..30).prop_map(|v| v.concat()))
    {
        let mut reader = SampleReader::new(&input[..], Format::Arduino, Units::default()).unwrap();
        let mut last = 0;
        let mut ok = 0u64;
        for item in reader.by_ref() {
            match item {
                Ok(r) => { prop_assert!(r.line > last); last = r.line; ok += 1; }
                Err(e) => { let ok = matches!(e, ReadError::NoValidSample { .. }); prop_assert!(ok, "{}", e); }
            }
        }
        let lines = input.split(|&b| b == b'\n').count() as u64
            - u64::from(input.is_empty() || input.ends_with(b"\n"));
        prop_assert_eq!(reader.lines_read(), lines);
        prop_assert_eq!(ok + reader.counts().total(), lines);

        // auto-detection never panics either
        if let Ok(mut r) = SampleReader::new(&input[..], Format::Auto, Units::default()) {
            for _ in r.by_ref() {}
        }
    }
}
