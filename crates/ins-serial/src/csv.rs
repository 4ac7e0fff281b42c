//! CSV recordings with a header that names each column and its unit, as the
//! x-io and pyshoe files in `../shared/data`:
//!
//! ```text
//! Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),...
//! 0,-0.1428319,-0.7708032,-0.2320606,-0.4937814,0.2420433,0.8312204
//! ```
//!
//! Required columns: `Time`, `Gyroscope X/Y/Z`, `Accelerometer X/Y/Z`; optional:
//! `Magnetometer X/Y/Z` (all three or none) and `Button` (0/1). A column name is
//! `<quantity> [<axis>] (<unit>)`, matched case-insensitively with surrounding
//! and repeated whitespace ignored; columns with other names are ignored. Units
//! (converted to those of [`ins_core::Sample`]):
//!
//! | quantity | accepted units |
//! |---|---|
//! | Time | `s`, `ms` |
//! | Gyroscope | `deg/s`, `dps`, `°/s`; `rad/s` (× 180/π) |
//! | Accelerometer | `g`; `m/s^2`, `m/s²`, `m/s2` (÷ 9.80665) |
//! | Magnetometer | `uT`, `µT`; `G`, `gauss` (× 100) |
//!
//! Fields are separated by commas; a field may be enclosed in double quotes
//! (`""` inside quotes is a literal quote) but a row is always one line.
//! This is deliberately a small hand-written splitter rather than the `csv`
//! crate: it works on the same byte lines as the Arduino reader, so line
//! numbers are exactly physical line numbers and a broken row never merges
//! with its neighbours.

use ins_core::units::UT_PER_GAUSS;
use ins_core::{STANDARD_GRAVITY, Sample};
use nalgebra::Vector3;
use std::borrow::Cow;

/// Longest accepted CSV line in bytes, without its terminator.
pub const MAX_ROW_BYTES: usize = 64 * 1024;

/// Longest field text kept in an error message, in characters.
const MAX_TEXT_IN_ERROR: usize = 32;

/// At most this many header names are listed in a missing-column message.
const MAX_NAMES_IN_ERROR: usize = 16;

/// Why a header line cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HeaderError {
    /// A required column (or one axis of the magnetometer) is absent.
    #[error("missing column {column:?} in header {found}")]
    MissingColumn {
        /// The missing column, written with its canonical unit, e.g. `"Gyroscope Y (deg/s)"`.
        column: &'static str,
        /// The header's column names, quoted and comma-separated.
        found: String,
    },
    /// A known column has no unit or a unit this reader does not convert.
    #[error("column {column:?} has unit {unit:?}; expected {expected}")]
    UnknownUnit {
        /// The column name as written.
        column: String,
        /// The unit found (empty when there is none).
        unit: String,
        /// The accepted units.
        expected: &'static str,
    },
    /// Two columns map to the same quantity and axis.
    #[error("columns {first:?} and {second:?} both name the same quantity")]
    DuplicateColumn {
        /// The first column.
        first: String,
        /// The second column.
        second: String,
    },
    /// The header line is not valid UTF-8.
    #[error("header is not valid UTF-8")]
    NotUtf8,
    /// The header line is longer than [`MAX_ROW_BYTES`].
    #[error("header too long: {len} bytes (limit {MAX_ROW_BYTES})")]
    TooLong {
        /// Length in bytes.
        len: usize,
    },
    /// A quoted field is not closed, or text follows its closing quote.
    #[error("header has a badly quoted field")]
    BadQuoting,
}

/// Why one CSV data row was rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RowError {
    /// The line is empty or only whitespace.
    #[error("empty line")]
    Empty,
    /// The row does not have as many fields as the header.
    #[error("expected {expected} fields, found {count}")]
    FieldCount {
        /// Fields found.
        count: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// A field used by the reader is not a number.
    #[error("column {column:?} is not a number: {text:?}")]
    NotANumber {
        /// Column name from the header.
        column: String,
        /// The offending text (shortened when long).
        text: String,
    },
    /// A field is NaN or infinite.
    #[error("column {column:?} is not finite: {text:?}")]
    NotFinite {
        /// Column name from the header.
        column: String,
        /// The offending text.
        text: String,
    },
    /// The button column holds a number other than 0 or 1.
    #[error("column {column:?} must be 0 or 1, found {text:?}")]
    OutOfRange {
        /// Column name from the header.
        column: String,
        /// The offending text.
        text: String,
    },
    /// The line's bytes are not valid UTF-8.
    #[error("line is not valid UTF-8 (invalid byte at offset {valid_up_to})")]
    NotUtf8 {
        /// Length of the valid UTF-8 prefix.
        valid_up_to: usize,
    },
    /// The line is longer than [`MAX_ROW_BYTES`].
    #[error("line too long: {len} bytes (limit {MAX_ROW_BYTES})")]
    TooLong {
        /// Length in bytes, without the terminator.
        len: usize,
    },
    /// A quoted field is not closed, or text follows its closing quote.
    #[error("badly quoted field")]
    BadQuoting,
}

impl RowError {
    /// Stable short name of the rejection reason: `empty`, `field_count`,
    /// `not_a_number`, `not_finite`, `out_of_range`, `not_utf8`, `too_long`, `bad_quoting`.
    pub fn reason(&self) -> &'static str {
        match self {
            RowError::Empty => "empty",
            RowError::FieldCount { .. } => "field_count",
            RowError::NotANumber { .. } => "not_a_number",
            RowError::NotFinite { .. } => "not_finite",
            RowError::OutOfRange { .. } => "out_of_range",
            RowError::NotUtf8 { .. } => "not_utf8",
            RowError::TooLong { .. } => "too_long",
            RowError::BadQuoting => "bad_quoting",
        }
    }
}

/// A quantity the reader knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Quantity {
    Time,
    Gyr(usize),
    Acc(usize),
    Mag(usize),
    Button,
}

/// One used column: its position and the factor to the physical unit.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Col {
    index: usize,
    scale: f64,
}

/// The layout of a CSV recording, from its header line.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    names: Vec<String>,
    time: Col,
    gyr: [Col; 3],
    acc: [Col; 3],
    mag: Option<[Col; 3]>,
    button: Option<usize>,
}

const GYR_UNITS: &str = "(deg/s), (dps), (°/s) or (rad/s)";
const ACC_UNITS: &str = "(g), (m/s^2) or (m/s²)";
const MAG_UNITS: &str = "(uT), (µT), (G) or (gauss)";
const TIME_UNITS: &str = "(s) or (ms)";

const CANONICAL_GYR: [&str; 3] = ["Gyroscope X (deg/s)", "Gyroscope Y (deg/s)", "Gyroscope Z (deg/s)"];
const CANONICAL_ACC: [&str; 3] = ["Accelerometer X (g)", "Accelerometer Y (g)", "Accelerometer Z (g)"];
const CANONICAL_MAG: [&str; 3] = ["Magnetometer X (uT)", "Magnetometer Y (uT)", "Magnetometer Z (uT)"];

/// Split a column name into its lower-cased, whitespace-normalised base and unit.
fn split_name(name: &str) -> (String, Option<String>) {
    let name = name.trim();
    let (base, unit) = match (name.rfind('('), name.ends_with(')')) {
        (Some(open), true) => (&name[..open], Some(name[open + 1..name.len() - 1].trim())),
        _ => (name, None),
    };
    let base = base.split_whitespace().collect::<Vec<_>>().join(" ").to_lowercase();
    (base, unit.map(str::to_lowercase))
}

/// The quantity a base name denotes, if any.
fn quantity(base: &str) -> Option<Quantity> {
    let axis = |s: &str| match s {
        "x" => Some(0),
        "y" => Some(1),
        "z" => Some(2),
        _ => None,
    };
    if base == "time" {
        return Some(Quantity::Time);
    }
    if base == "button" {
        return Some(Quantity::Button);
    }
    let (sensor, ax) = base.rsplit_once(' ')?;
    let ax = axis(ax)?;
    match sensor {
        "gyroscope" => Some(Quantity::Gyr(ax)),
        "accelerometer" => Some(Quantity::Acc(ax)),
        "magnetometer" => Some(Quantity::Mag(ax)),
        _ => None,
    }
}

/// Factor from `unit` to the reader's unit for `q`, or the accepted units.
fn scale(q: Quantity, unit: Option<&str>) -> Result<f64, &'static str> {
    let unit = unit.unwrap_or("");
    match q {
        Quantity::Time => match unit {
            "s" => Ok(1.0),
            "ms" => Ok(1e-3),
            _ => Err(TIME_UNITS),
        },
        Quantity::Gyr(_) => match unit {
            "deg/s" | "dps" | "°/s" => Ok(1.0),
            "rad/s" => Ok(180.0 / std::f64::consts::PI),
            _ => Err(GYR_UNITS),
        },
        Quantity::Acc(_) => match unit {
            "g" => Ok(1.0),
            "m/s^2" | "m/s²" | "m/s2" => Ok(1.0 / STANDARD_GRAVITY),
            _ => Err(ACC_UNITS),
        },
        Quantity::Mag(_) => match unit {
            // 'µ' MICRO SIGN and 'μ' GREEK SMALL LETTER MU
            "ut" | "µt" | "μt" => Ok(1.0),
            "g" | "gauss" => Ok(UT_PER_GAUSS),
            _ => Err(MAG_UNITS),
        },
        Quantity::Button => Ok(1.0),
    }
}

/// Split a line into trimmed fields; `None` when quoting is broken.
pub(crate) fn split_fields(line: &str) -> Option<Vec<Cow<'_, str>>> {
    if !line.contains('"') {
        return Some(line.split(',').map(|f| Cow::Borrowed(f.trim())).collect());
    }
    let mut fields = Vec::new();
    let mut rest = line;
    loop {
        let trimmed = rest.trim_start();
        if let Some(quoted) = trimmed.strip_prefix('"') {
            let mut value = String::new();
            let mut chunk = quoted;
            loop {
                let close = chunk.find('"')?;
                value.push_str(&chunk[..close]);
                chunk = &chunk[close + 1..];
                match chunk.strip_prefix('"') {
                    Some(after) => {
                        value.push('"');
                        chunk = after;
                    }
                    None => break,
                }
            }
            fields.push(Cow::Owned(value));
            let after = chunk.trim_start();
            match after.strip_prefix(',') {
                Some(next) => rest = next,
                None if after.is_empty() => return Some(fields),
                None => return None,
            }
        } else {
            match rest.split_once(',') {
                Some((field, next)) => {
                    fields.push(Cow::Borrowed(field.trim()));
                    rest = next;
                }
                None => {
                    fields.push(Cow::Borrowed(rest.trim()));
                    return Some(fields);
                }
            }
        }
    }
}

/// Strip one trailing `\n` or `\r\n`.
pub(crate) fn strip_terminator(line: &str) -> &str {
    let line = line.strip_suffix('\n').unwrap_or(line);
    line.strip_suffix('\r').unwrap_or(line)
}

/// Shorten `text` for an error message.
fn shorten(text: &str) -> String {
    match text.char_indices().nth(MAX_TEXT_IN_ERROR) {
        Some((cut, _)) => format!("{}...", &text[..cut]),
        None => text.to_string(),
    }
}

impl Columns {
    /// Parse a header line (terminator and a leading UTF-8 byte order mark allowed).
    pub fn parse_header(line: &str) -> Result<Self, HeaderError> {
        let line = strip_terminator(line);
        if line.len() > MAX_ROW_BYTES {
            return Err(HeaderError::TooLong { len: line.len() });
        }
        let line = line.strip_prefix('\u{feff}').unwrap_or(line);
        let names: Vec<String> =
            split_fields(line).ok_or(HeaderError::BadQuoting)?.into_iter().map(Cow::into_owned).collect();

        let mut time = None;
        let mut gyr = [None; 3];
        let mut acc = [None; 3];
        let mut mag = [None; 3];
        let mut button = None;
        for (index, name) in names.iter().enumerate() {
            let (base, unit) = split_name(name);
            let Some(q) = quantity(&base) else { continue };
            let factor = scale(q, unit.as_deref()).map_err(|expected| HeaderError::UnknownUnit {
                column: name.clone(),
                unit: unit.clone().unwrap_or_default(),
                expected,
            })?;
            let col = Col { index, scale: factor };
            let slot: &mut Option<Col> = match q {
                Quantity::Time => &mut time,
                Quantity::Gyr(a) => &mut gyr[a],
                Quantity::Acc(a) => &mut acc[a],
                Quantity::Mag(a) => &mut mag[a],
                Quantity::Button => &mut button,
            };
            if let Some(prev) = slot {
                return Err(HeaderError::DuplicateColumn {
                    first: names[prev.index].clone(),
                    second: name.clone(),
                });
            }
            *slot = Some(col);
        }

        let missing = |column: &'static str| HeaderError::MissingColumn { column, found: list_names(&names) };
        let time = time.ok_or_else(|| missing("Time (s)"))?;
        let axes = |cols: [Option<Col>; 3], canonical: [&'static str; 3]| {
            let mut out = [Col { index: 0, scale: 1.0 }; 3];
            for a in 0..3 {
                out[a] = cols[a].ok_or_else(|| missing(canonical[a]))?;
            }
            Ok::<_, HeaderError>(out)
        };
        let gyr = axes(gyr, CANONICAL_GYR)?;
        let acc = axes(acc, CANONICAL_ACC)?;
        let mag = if mag.iter().any(Option::is_some) { Some(axes(mag, CANONICAL_MAG)?) } else { None };
        Ok(Columns { time, gyr, acc, mag, button: button.map(|c| c.index), names })
    }

    /// Column names as written in the header (trimmed, unquoted).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// True when the recording has all three magnetometer columns.
    pub fn has_magnetometer(&self) -> bool {
        self.mag.is_some()
    }

    /// True when the recording has a `Button` column.
    pub fn has_button(&self) -> bool {
        self.button.is_some()
    }

    /// Parse one data row given as bytes (checks length and UTF-8 first).
    pub fn parse_row_bytes(&self, line: &[u8]) -> Result<Sample, RowError> {
        if line.len() > MAX_ROW_BYTES {
            return Err(RowError::TooLong { len: line.len() });
        }
        let text =
            std::str::from_utf8(line).map_err(|e| RowError::NotUtf8 { valid_up_to: e.valid_up_to() })?;
        self.parse_row(text)
    }

    /// Parse one data row (a trailing `\n` or `\r\n` is ignored). The time is
    /// taken as written (converted to seconds); only differences matter.
    pub fn parse_row(&self, line: &str) -> Result<Sample, RowError> {
        let line = strip_terminator(line);
        if line.len() > MAX_ROW_BYTES {
            return Err(RowError::TooLong { len: line.len() });
        }
        if line.trim().is_empty() {
            return Err(RowError::Empty);
        }
        let fields = split_fields(line).ok_or(RowError::BadQuoting)?;
        if fields.len() != self.names.len() {
            return Err(RowError::FieldCount { count: fields.len(), expected: self.names.len() });
        }
        let number = |index: usize| -> Result<f64, RowError> {
            let text = &fields[index];
            let column = || self.names[index].clone();
            let v: f64 =
                text.parse().map_err(|_| RowError::NotANumber { column: column(), text: shorten(text) })?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(RowError::NotFinite { column: column(), text: shorten(text) })
            }
        };
        let vector = |cols: &[Col; 3]| -> Result<Vector3<f64>, RowError> {
            Ok(Vector3::new(
                number(cols[0].index)? * cols[0].scale,
                number(cols[1].index)? * cols[1].scale,
                number(cols[2].index)? * cols[2].scale,
            ))
        };
        let time_s = number(self.time.index)? * self.time.scale;
        let gyr_dps = vector(&self.gyr)?;
        let acc_g = vector(&self.acc)?;
        let mag_ut = self.mag.as_ref().map(vector).transpose()?;
        let button = match self.button {
            None => None,
            Some(index) => {
                let v = number(index)?;
                if v == 0.0 || v == 1.0 {
                    Some(v == 1.0)
                } else {
                    return Err(RowError::OutOfRange {
                        column: self.names[index].clone(),
                        text: shorten(&fields[index]),
                    });
                }
            }
        };
        Ok(Sample { time_s, gyr_dps, acc_g, mag_ut, button })
    }
}

/// `"a", "b", ...` for an error message.
fn list_names(names: &[String]) -> String {
    let mut out: Vec<String> = names.iter().take(MAX_NAMES_IN_ERROR).map(|n| format!("{n:?}")).collect();
    if names.len() > MAX_NAMES_IN_ERROR {
        out.push(format!("... ({} columns)", names.len()));
    }
    format!("[{}]", out.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    const XIO: &str = "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),\
                       Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)";

    #[test]
    fn xio_header_and_row() {
        let c = Columns::parse_header(&format!("{XIO}\r\n")).unwrap();
        assert_eq!(c.names().len(), 7);
        assert!(!c.has_magnetometer() && !c.has_button());
        let s = c
            .parse_row("0.007531643,0.04228127,-0.7108852,-0.1710764,-0.4918555,0.2376524,0.8331317\r\n")
            .unwrap();
        assert_eq!(s.time_s, 0.007531643);
        assert_eq!(s.gyr_dps, Vector3::new(0.04228127, -0.7108852, -0.1710764));
        assert_eq!(s.acc_g, Vector3::new(-0.4918555, 0.2376524, 0.8331317));
        assert_eq!((s.mag_ut, s.button), (None, None));
    }

    #[test]
    fn names_are_case_and_space_insensitive_and_reorderable() {
        let h = " accelerometer z ( G ) , GYROSCOPE  x (DEG/S),gyroscope y (deg/s), extra ,\
                 Gyroscope Z (dps),\"Accelerometer X (g)\",Accelerometer Y (g), TIME (S) ,button";
        let c = Columns::parse_header(h).unwrap();
        assert!(c.has_button());
        let s = c.parse_row("1, 2, 3, junk, 4, 5, 6, 7, 1").unwrap();
        assert_eq!(s.time_s, 7.0);
        assert_eq!(s.gyr_dps, Vector3::new(2.0, 3.0, 4.0));
        assert_eq!(s.acc_g, Vector3::new(5.0, 6.0, 1.0));
        assert_eq!(s.button, Some(true));
        assert_eq!(c.parse_row("1,2,3,x,4,5,6,7,0").unwrap().button, Some(false));
        let e = c.parse_row("1,2,3,x,4,5,6,7,2").unwrap_err();
        assert_eq!(e.reason(), "out_of_range");
        assert_eq!(e.to_string(), "column \"button\" must be 0 or 1, found \"2\"");
    }

    #[test]
    fn unit_conversions() {
        let h = "Time (ms),Gyroscope X (rad/s),Gyroscope Y (rad/s),Gyroscope Z (rad/s),\
                 Accelerometer X (m/s^2),Accelerometer Y (m/s²),Accelerometer Z (m/s2),\
                 Magnetometer X (G),Magnetometer Y (gauss),Magnetometer Z (µT)";
        let c = Columns::parse_header(h).unwrap();
        assert!(c.has_magnetometer());
        let s = c
            .parse_row(&format!(
                "1500,{},0,-{},9.80665,-19.6133,0,0.5,-0.25,33",
                std::f64::consts::PI,
                std::f64::consts::FRAC_PI_2
            ))
            .unwrap();
        assert!((s.time_s - 1.5).abs() < 1e-12);
        assert!((s.gyr_dps - Vector3::new(180.0, 0.0, -90.0)).norm() < 1e-9);
        assert!((s.acc_g - Vector3::new(1.0, -2.0, 0.0)).norm() < 1e-12);
        let mag = s.mag_ut.unwrap();
        assert!((mag - Vector3::new(50.0, -25.0, 33.0)).norm() < 1e-12);
    }

    #[test]
    fn header_errors() {
        let e = Columns::parse_header(&XIO.replace(",Gyroscope Y (deg/s)", "")).unwrap_err();
        assert!(matches!(e, HeaderError::MissingColumn { column: "Gyroscope Y (deg/s)", .. }));
        assert!(
            e.to_string().starts_with("missing column \"Gyroscope Y (deg/s)\" in header [\"Time (s)\", "),
            "{e}"
        );
        let e = Columns::parse_header(&XIO.replace("Time (s)", "t")).unwrap_err();
        assert!(e.to_string().starts_with("missing column \"Time (s)\""));
        let e = Columns::parse_header(&format!("{XIO},Magnetometer X (uT)")).unwrap_err();
        assert!(matches!(e, HeaderError::MissingColumn { column: "Magnetometer Y (uT)", .. }));
        let e = Columns::parse_header(&XIO.replace("(deg/s)", "(rpm)")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "column \"Gyroscope X (rpm)\" has unit \"rpm\"; expected (deg/s), (dps), (°/s) or (rad/s)"
        );
        let e = Columns::parse_header(&XIO.replace("Accelerometer X (g)", "Accelerometer X")).unwrap_err();
        assert!(matches!(e, HeaderError::UnknownUnit { ref unit, .. } if unit.is_empty()));
        let e = Columns::parse_header(&format!("{XIO},gyroscope x (rad/s)")).unwrap_err();
        assert!(matches!(e, HeaderError::DuplicateColumn { .. }));
        assert_eq!(Columns::parse_header("\"Time (s),Gyro").unwrap_err(), HeaderError::BadQuoting);
    }

    #[test]
    fn row_errors() {
        let c = Columns::parse_header(XIO).unwrap();
        let cases = [
            ("", "empty"),
            (" \r\n", "empty"),
            ("1,2,3", "field_count"),
            ("1,2,3,4,5,6,7,8", "field_count"),
            ("1,2,3,x,5,6,7", "not_a_number"),
            ("1,2,3,,5,6,7", "not_a_number"),
            ("1,2,3,NaN,5,6,7", "not_finite"),
            ("1,2,3,4,5,-inf,7", "not_finite"),
            ("1,2,3,\"4,5,6,7", "bad_quoting"),
        ];
        for (line, reason) in cases {
            assert_eq!(c.parse_row(line).unwrap_err().reason(), reason, "{line:?}");
        }
        assert_eq!(
            c.parse_row("1,2,3,x,5,6,7").unwrap_err().to_string(),
            "column \"Gyroscope Z (deg/s)\" is not a number: \"x\""
        );
        assert_eq!(c.parse_row("1,2").unwrap_err().to_string(), "expected 7 fields, found 2");
        assert_eq!(c.parse_row_bytes(b"1,2,\xff,4,5,6,7").unwrap_err().reason(), "not_utf8");
        let long = format!("{}\n", "1".repeat(MAX_ROW_BYTES + 1));
        assert_eq!(c.parse_row(&long).unwrap_err().reason(), "too_long");
        // quoted numbers are fine
        let s = c.parse_row("\"1\", \"2\" ,3,4,5,6,7").unwrap();
        assert_eq!(s.gyr_dps[0], 2.0);
    }

    #[test]
    fn splitter() {
        let f = split_fields(r#"a, "b,c" ,"d""e","""#).unwrap();
        assert_eq!(f, ["a", "b,c", "d\"e", ""]);
        assert_eq!(split_fields("a,,b,").unwrap(), ["a", "", "b", ""]);
        assert!(split_fields(r#""a"b"#).is_none());
        assert!(split_fields(r#""a"#).is_none());
    }
}
