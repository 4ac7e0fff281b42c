//! The thesis firmware's line protocol (section 4.2, appendix D).
//!
//! One line per sample, whitespace-separated decimal integers:
//!
//! ```text
//! magx magy magz gyrx gyry gyrz accx accy accz [millis [button]]
//! ```
//!
//! 9, 10 or 11 fields. Sensor fields are raw `i16` register values, `millis` is
//! the Arduino's 32-bit `millis()` counter and `button` is `1` when pressed, `0`
//! when released (the firmware reads an active-low pin and prints `"1"` for a
//! pressed button). Fields are separated by spaces or tabs; the firmware prints
//! a trailing space and may end the line in `\r\n`, both are accepted.
//!
//! [`parse_line`] and [`parse_bytes`] are pure and never panic; every way a line
//! can be wrong is a [`LineError`] variant with a stable [`LineError::reason`].

use ins_core::RawSample;

/// Longest accepted line in bytes, without its `\n` / `\r\n` terminator. The
/// firmware's longest valid line (11 fields at their widest) is under 80 bytes.
pub const MAX_LINE_BYTES: usize = 256;

/// Names of the fields in the order the firmware sends them.
pub const FIELD_NAMES: [&str; 11] =
    ["mag_x", "mag_y", "mag_z", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z", "millis", "button"];

/// Longest field text kept in an error message, in characters.
const MAX_TEXT_IN_ERROR: usize = 24;

/// Why one Arduino line was rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LineError {
    /// The line is empty or only whitespace.
    #[error("empty line")]
    Empty,
    /// The line does not have 9, 10 or 11 fields.
    #[error("expected 9, 10 or 11 fields, found {count}")]
    FieldCount {
        /// Number of fields found.
        count: usize,
    },
    /// A field is not a decimal integer.
    #[error("field {index} ({name}) is not an integer: {text:?}")]
    NotInteger {
        /// 1-based position of the field on the line.
        index: usize,
        /// Field name from [`FIELD_NAMES`], e.g. `"gyr_y"`.
        name: &'static str,
        /// The offending text (shortened when long).
        text: String,
    },
    /// A field is an integer but does not fit its type (`i16`, `u32`, or 0/1 for the button).
    #[error("field {name} out of range: {value} (allowed {min}..={max})")]
    OutOfRange {
        /// Field name from [`FIELD_NAMES`].
        name: &'static str,
        /// The value as written on the line (shortened when long).
        value: String,
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// The line's bytes are not valid UTF-8.
    #[error("line is not valid UTF-8 (invalid byte at offset {valid_up_to})")]
    NotUtf8 {
        /// Length of the valid UTF-8 prefix.
        valid_up_to: usize,
    },
    /// The line is longer than [`MAX_LINE_BYTES`].
    #[error("line too long: {len} bytes (limit {MAX_LINE_BYTES})")]
    TooLong {
        /// Length of the line in bytes, without its terminator.
        len: usize,
    },
}

impl LineError {
    /// Stable short name of the rejection reason, for counting rejections:
    /// `empty`, `field_count`, `not_integer`, `out_of_range`, `not_utf8`, `too_long`.
    pub fn reason(&self) -> &'static str {
        match self {
            LineError::Empty => "empty",
            LineError::FieldCount { .. } => "field_count",
            LineError::NotInteger { .. } => "not_integer",
            LineError::OutOfRange { .. } => "out_of_range",
            LineError::NotUtf8 { .. } => "not_utf8",
            LineError::TooLong { .. } => "too_long",
        }
    }
}

/// Strip one trailing `\n` or `\r\n` (and a lone trailing `\r`).
fn strip_terminator(bytes: &[u8]) -> &[u8] {
    let bytes = bytes.strip_suffix(b"\n").unwrap_or(bytes);
    bytes.strip_suffix(b"\r").unwrap_or(bytes)
}

/// Parse one line given as bytes: checks the length, then UTF-8, then the fields.
/// A trailing `\n` or `\r\n` is ignored.
pub fn parse_bytes(line: &[u8]) -> Result<RawSample, LineError> {
    let line = strip_terminator(line);
    if line.len() > MAX_LINE_BYTES {
        return Err(LineError::TooLong { len: line.len() });
    }
    let text = std::str::from_utf8(line).map_err(|e| LineError::NotUtf8 { valid_up_to: e.valid_up_to() })?;
    parse_fields(text)
}

/// Parse one line of the firmware protocol. A trailing `\n` or `\r\n` and
/// surrounding spaces or tabs are ignored.
///
/// ```
/// let raw = ins_serial::arduino::parse_line("-30 1047 -2810 1 -9 6 17 -335 16346 1234 1 \r\n").unwrap();
/// assert_eq!(raw.acc, [17, -335, 16346]);
/// assert_eq!(raw.millis, Some(1234));
/// assert_eq!(raw.button, Some(true));
/// ```
pub fn parse_line(line: &str) -> Result<RawSample, LineError> {
    let line = line.strip_suffix('\n').unwrap_or(line);
    let line = line.strip_suffix('\r').unwrap_or(line);
    if line.len() > MAX_LINE_BYTES {
        return Err(LineError::TooLong { len: line.len() });
    }
    parse_fields(line)
}

/// Field separators: space and tab only, so that a stray `\r` or other control
/// byte inside a line makes a field invalid instead of silently splitting it.
fn is_separator(c: char) -> bool {
    c == ' ' || c == '\t'
}

/// The fields of a line (no terminator, already length- and UTF-8-checked).
///
/// A well-formed line is read in one pass over its bytes ([`parse_fast`]);
/// anything the fast pass does not accept goes through the field-by-field
/// reader below, which names what is wrong. Both accept exactly the same
/// lines with the same values (tested, and by a property test).
fn parse_fields(text: &str) -> Result<RawSample, LineError> {
    match parse_fast(text.as_bytes()) {
        Some(raw) => Ok(raw),
        None => parse_checked(text),
    }
}

/// One pass over a line: fields of an optional sign and 1–18 ASCII digits
/// separated by spaces or tabs, 9 to 11 of them, each within its range.
/// `None` for anything else (the caller then finds the error). Eighteen
/// digits cannot overflow an `i64`; longer fields are out of range for every
/// field type and are left to the checked reader.
#[inline]
fn parse_fast(bytes: &[u8]) -> Option<RawSample> {
    let mut vals = [0i64; 11];
    let mut count = 0usize;
    let mut i = 0usize;
    let n = bytes.len();
    loop {
        while i < n && (bytes[i] == b' ' || bytes[i] == b'\t') {
            i += 1;
        }
        if i == n {
            break;
        }
        if count == vals.len() {
            return None;
        }
        let neg = bytes[i] == b'-';
        if neg || bytes[i] == b'+' {
            i += 1;
        }
        let start = i;
        let mut v = 0i64;
        while i < n && bytes[i].is_ascii_digit() {
            if i - start == 18 {
                return None;
            }
            v = v * 10 + i64::from(bytes[i] - b'0');
            i += 1;
        }
        if i == start || (i < n && bytes[i] != b' ' && bytes[i] != b'\t') {
            return None;
        }
        vals[count] = if neg { -v } else { v };
        count += 1;
    }
    if count < 9 {
        return None;
    }
    let mut sensors = [0i16; 9];
    for (slot, &v) in sensors.iter_mut().zip(&vals) {
        *slot = i16::try_from(v).ok()?;
    }
    let millis = if count >= 10 { Some(u32::try_from(vals[9]).ok()?) } else { None };
    let button = match (count, vals[10]) {
        (11, 0) => Some(false),
        (11, 1) => Some(true),
        (11, _) => return None,
        _ => None,
    };
    Some(RawSample {
        mag: [sensors[0], sensors[1], sensors[2]],
        gyr: [sensors[3], sensors[4], sensors[5]],
        acc: [sensors[6], sensors[7], sensors[8]],
        millis,
        button,
    })
}

/// The field-by-field reader: the same lines as [`parse_fast`], and for any
/// other line the error that names the field.
fn parse_checked(text: &str) -> Result<RawSample, LineError> {
    let mut fields: [&str; 11] = [""; 11];
    let mut count = 0usize;
    for field in text.split(is_separator).filter(|f| !f.is_empty()) {
        if count < fields.len() {
            fields[count] = field;
        }
        count += 1;
    }
    if count == 0 {
        return Err(LineError::Empty);
    }
    if !(9..=11).contains(&count) {
        return Err(LineError::FieldCount { count });
    }
    let mut sensors = [0i16; 9];
    for (i, slot) in sensors.iter_mut().enumerate() {
        let v = integer_field(fields[i], i, i64::from(i16::MIN), i64::from(i16::MAX))?;
        // in range by the check above
        *slot = i16::try_from(v).unwrap_or_default();
    }
    let millis = if count >= 10 {
        let v = integer_field(fields[9], 9, 0, i64::from(u32::MAX))?;
        Some(u32::try_from(v).unwrap_or_default())
    } else {
        None
    };
    let button = if count == 11 { Some(integer_field(fields[10], 10, 0, 1)? == 1) } else { None };
    Ok(RawSample {
        mag: [sensors[0], sensors[1], sensors[2]],
        gyr: [sensors[3], sensors[4], sensors[5]],
        acc: [sensors[6], sensors[7], sensors[8]],
        millis,
        button,
    })
}

/// Format a sample exactly as the thesis firmware prints it, terminator included.
///
/// Section 4.2's firmware appends `String(value, DEC) + " "` for each of the nine
/// sensor values and for `millis()`, then `"1"` (pressed) or `"0"` without a
/// space, and sends the line with `Serial.println`, i.e. ending in `\r\n`:
///
/// ```text
/// -30 1047 -2810 1 -9 6 17 -335 16346 1234 1\r\n
/// ```
///
/// Appendix D's firmware (no `millis`, no button) prints the nine values, each
/// followed by a space, and `"\n"`. A sample with `millis` but no button gets
/// `millis` and a space before `\r\n`. The button cannot be sent without
/// `millis` (the parser would read it as `millis`), so it is then left out.
/// [`parse_line`] reads every output back to the same sample.
///
/// ```
/// use ins_core::RawSample;
/// let raw = RawSample { mag: [-30, 1047, -2810], gyr: [1, -9, 6], acc: [17, -335, 16346],
///                       millis: Some(1234), button: Some(true) };
/// let line = ins_serial::arduino::format_line(&raw);
/// assert_eq!(line, "-30 1047 -2810 1 -9 6 17 -335 16346 1234 1\r\n");
/// assert_eq!(ins_serial::arduino::parse_line(&line), Ok(raw));
/// ```
pub fn format_line(raw: &RawSample) -> String {
    let mut line = String::with_capacity(80);
    for v in raw.mag.iter().chain(&raw.gyr).chain(&raw.acc) {
        line.push_str(&v.to_string());
        line.push(' ');
    }
    match (raw.millis, raw.button) {
        (None, _) => line.push('\n'),
        (Some(ms), button) => {
            line.push_str(&ms.to_string());
            line.push(' ');
            if let Some(b) = button {
                line.push(if b { '1' } else { '0' });
            }
            line.push_str("\r\n");
        }
    }
    line
}

/// Write one line as [`format_line`] does.
pub fn write_line(out: &mut impl std::io::Write, raw: &RawSample) -> std::io::Result<()> {
    out.write_all(format_line(raw).as_bytes())
}

/// Shorten `text` to at most [`MAX_TEXT_IN_ERROR`] characters for a message.
fn shorten(text: &str) -> String {
    match text.char_indices().nth(MAX_TEXT_IN_ERROR) {
        Some((cut, _)) => format!("{}...", &text[..cut]),
        None => text.to_string(),
    }
}

/// True when `text` is an optional sign followed by one or more ASCII digits.
pub(crate) fn is_integer_syntax(text: &str) -> bool {
    let digits = text.strip_prefix('-').or_else(|| text.strip_prefix('+')).unwrap_or(text);
    !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())
}

/// Parse field `i` (0-based) as an integer within `min..=max`.
fn integer_field(text: &str, i: usize, min: i64, max: i64) -> Result<i64, LineError> {
    let name = FIELD_NAMES[i];
    if !is_integer_syntax(text) {
        return Err(LineError::NotInteger { index: i + 1, name, text: shorten(text) });
    }
    // The syntax is valid, so a parse failure can only be an i64 overflow.
    match text.parse::<i64>() {
        Ok(v) if (min..=max).contains(&v) => Ok(v),
        _ => Err(LineError::OutOfRange { name, value: shorten(text), min, max }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const NINE: &str = "-30 1047 -2810 1 -9 6 17 -335 16346";

    #[test]
    fn nine_ten_and_eleven_fields() {
        let r = parse_line(NINE).unwrap();
        assert_eq!(r.mag, [-30, 1047, -2810]);
        assert_eq!(r.gyr, [1, -9, 6]);
        assert_eq!(r.acc, [17, -335, 16346]);
        assert_eq!((r.millis, r.button), (None, None));

        let r = parse_line(&format!("{NINE} 4294967295")).unwrap();
        assert_eq!((r.millis, r.button), (Some(u32::MAX), None));

        let r = parse_line(&format!("{NINE} 10 1")).unwrap();
        assert_eq!((r.millis, r.button), (Some(10), Some(true)));
        let r = parse_line(&format!("{NINE} 10 0")).unwrap();
        assert_eq!(r.button, Some(false));
    }

    #[test]
    fn firmware_whitespace_and_terminators() {
        let want = parse_line(NINE).unwrap();
        for line in [
            format!("{NINE} \n"),
            format!("{NINE} \r\n"),
            format!("{NINE}\r\n"),
            format!("{NINE}\r"),
            format!("  {NINE}\t \n"),
            NINE.replace(' ', "\t"),
            NINE.replace(' ', "  "),
        ] {
            assert_eq!(parse_line(&line), Ok(want), "{line:?}");
            assert_eq!(parse_bytes(line.as_bytes()), Ok(want), "{line:?}");
        }
    }

    #[test]
    fn sensor_limits() {
        let r = parse_line("-32768 32767 0 0 0 0 0 0 +5").unwrap();
        assert_eq!(r.mag, [i16::MIN, i16::MAX, 0]);
        assert_eq!(r.acc[2], 5);
        let e = parse_line("0 0 0 0 32768 0 0 0 0").unwrap_err();
        assert_eq!(e.reason(), "out_of_range");
        assert_eq!(e.to_string(), "field gyr_y out of range: 32768 (allowed -32768..=32767)");
        let e = parse_line("0 0 0 0 0 0 0 0 -32769").unwrap_err();
        assert!(matches!(e, LineError::OutOfRange { name: "acc_z", .. }));
        // far beyond i64
        let e = parse_line(&format!("{} 0 0 0 0 0 0 0 0", "9".repeat(40))).unwrap_err();
        assert_eq!(e.reason(), "out_of_range");
        assert!(e.to_string().len() < 100, "{e}");
    }

    #[test]
    fn millis_and_button_limits() {
        let e = parse_line(&format!("{NINE} 4294967296")).unwrap_err();
        assert!(matches!(e, LineError::OutOfRange { name: "millis", .. }));
        let e = parse_line(&format!("{NINE} -1")).unwrap_err();
        assert!(matches!(e, LineError::OutOfRange { name: "millis", .. }));
        let e = parse_line(&format!("{NINE} 5 2")).unwrap_err();
        assert!(matches!(e, LineError::OutOfRange { name: "button", min: 0, max: 1, .. }));
        let e = parse_line(&format!("{NINE} 5 yes")).unwrap_err();
        assert!(matches!(e, LineError::NotInteger { index: 11, name: "button", .. }));
    }

    #[test]
    fn each_rejection_reason() {
        let cases: [(&[u8], &str); 10] = [
            (b"", "empty"),
            (b"   \r\n", "empty"),
            (b"12 34", "field_count"),
            (b"1 2 3 4 5 6 7 8 9 10 1 12", "field_count"),
            (b"1 2 3 4 5 6 7 8 9 x 11", "not_integer"),
            (b"1 2 3 4 5 6 7 8 9.5", "not_integer"),
            (b"1 2 3 4 5 6 7 8 9\r10", "not_integer"),
            (b"\x00\xff\xfe garbage", "not_utf8"),
            (b"1 2 3 4 5 6 7 8 99999", "out_of_range"),
            (&[b'9'; 400], "too_long"),
        ];
        for (line, reason) in cases {
            let e = parse_bytes(line).unwrap_err();
            assert_eq!(e.reason(), reason, "{line:?}: {e}");
        }
        assert_eq!(parse_line("12 34").unwrap_err(), LineError::FieldCount { count: 2 });
        assert_eq!(
            parse_line("1 2 3 4 5 6 7 8 9 x 11").unwrap_err().to_string(),
            "field 10 (millis) is not an integer: \"x\""
        );
        assert_eq!(
            parse_line("1 2 3 4 y 6 7 8 9").unwrap_err(),
            LineError::NotInteger { index: 5, name: "gyr_y", text: "y".into() }
        );
        assert_eq!(parse_line(&"9".repeat(400)).unwrap_err(), LineError::TooLong { len: 400 });
        // the limit is on the content, not the terminator
        let exactly = format!("{NINE}{}\r\n", " ".repeat(MAX_LINE_BYTES - NINE.len()));
        assert!(parse_line(&exactly).is_ok());
    }

    #[test]
    fn format_matches_both_firmware_versions() {
        let mut raw = parse_line(NINE).unwrap();
        assert_eq!(format_line(&raw), format!("{NINE} \n"));
        raw.millis = Some(10);
        assert_eq!(format_line(&raw), format!("{NINE} 10 \r\n"));
        raw.button = Some(false);
        assert_eq!(format_line(&raw), format!("{NINE} 10 0\r\n"));
        let mut out = Vec::new();
        write_line(&mut out, &raw).unwrap();
        assert_eq!(out, format!("{NINE} 10 0\r\n").into_bytes());
    }

    proptest! {
        #[test]
        fn never_panics_on_strings(s in ".{0,300}") {
            let _ = parse_line(&s);
        }

        #[test]
        fn never_panics_on_bytes(b in proptest::collection::vec(any::<u8>(), 0..400)) {
            if let Err(e) = parse_bytes(&b) {
                prop_assert!(!e.reason().is_empty());
                let _ = e.to_string();
            }
        }

        #[test]
        fn never_panics_on_number_soup(s in "[-+0-9 \t\r\n]{0,120}") {
            let _ = parse_line(&s);
        }

        #[test]
        fn fast_and_checked_readers_agree(s in "[-+0-9 \t]{0,120}") {
            // a valid line is read by the fast pass exactly as the checked reader reads it,
            // and every line the fast pass refuses the checked reader refuses too
            match parse_fast(s.as_bytes()) {
                Some(raw) => prop_assert_eq!(parse_checked(&s), Ok(raw)),
                None => prop_assert!(parse_checked(&s).is_err(), "{:?}", s),
            }
        }

        #[test]
        fn fast_and_checked_readers_agree_on_near_valid_lines(
            vals in proptest::collection::vec(-70000i64..70000, 8..13),
            wide in any::<bool>(),
        ) {
            let sep = if wide { " \t " } else { " " };
            let s = vals.iter().map(i64::to_string).collect::<Vec<_>>().join(sep);
            match parse_fast(s.as_bytes()) {
                Some(raw) => prop_assert_eq!(parse_checked(&s), Ok(raw)),
                None => prop_assert!(parse_checked(&s).is_err(), "{:?}", s),
            }
        }

        #[test]
        fn formatted_samples_parse_back(mag in any::<[i16; 3]>(), gyr in any::<[i16; 3]>(),
                                        acc in any::<[i16; 3]>(), millis in any::<Option<u32>>(),
                                        button in any::<Option<bool>>()) {
            let button = millis.and(button);
            let raw = RawSample { mag, gyr, acc, millis, button };
            prop_assert_eq!(parse_line(&format_line(&raw)), Ok(raw));
            prop_assert_eq!(parse_bytes(format_line(&raw).as_bytes()), Ok(raw));
        }
    }
}
