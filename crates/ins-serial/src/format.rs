//! Input formats and their detection from the first line.

use std::fmt;
use std::str::FromStr;

/// Which reader to use for an input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Format {
    /// Detect from the first non-empty line (see [`Format::detect`]).
    #[default]
    Auto,
    /// The thesis firmware's whitespace-separated integer lines ([`crate::arduino`]).
    Arduino,
    /// A CSV recording with a header naming columns and units ([`crate::csv`]).
    Csv,
    /// A raw recording of a live run: Arduino lines with host times and device
    /// events ([`crate::rawlog`]).
    Record,
    /// An MCAP file written by `ins-cli --mcap` ([`crate::mcap`]); detected by
    /// its magic bytes. Not a line format: [`crate::read_file`] and
    /// [`crate::read_all`] read it, [`crate::SampleReader`] does not.
    Mcap,
}

/// Error parsing a [`Format`] name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown input format {0:?} (expected auto, arduino, csv, record or mcap)")]
pub struct UnknownFormatName(pub String);

impl Format {
    /// All formats, in the order of their names in messages.
    pub const ALL: [Format; 5] = [Format::Auto, Format::Arduino, Format::Csv, Format::Record, Format::Mcap];

    /// The name used by [`Display`](fmt::Display) and [`FromStr`].
    pub fn name(self) -> &'static str {
        match self {
            Format::Auto => "auto",
            Format::Arduino => "arduino",
            Format::Csv => "csv",
            Format::Record => "record",
            Format::Mcap => "mcap",
        }
    }

    /// Decide the format from the first bytes of an input: the MCAP magic
    /// ([`crate::mcap::MAGIC`]) means [`Format::Mcap`]; anything else is left to
    /// the line detection of [`Format::detect`] (`None`).
    pub fn detect_binary(head: &[u8]) -> Option<Format> {
        crate::mcap::is_mcap(head).then_some(Format::Mcap)
    }

    /// Decide the format from one line (terminator optional):
    /// - the raw-recording header `# ins-record v1 ...` → [`Format::Record`];
    /// - valid UTF-8 containing a comma and an ASCII letter: a CSV header → [`Format::Csv`];
    /// - one or more space/tab-separated decimal integers → [`Format::Arduino`]
    ///   (any count, so that a partial first line from a serial port still decides);
    /// - anything else (blank, binary garbage, a headerless CSV row): `None`.
    pub fn detect(line: &[u8]) -> Option<Format> {
        if crate::rawlog::is_header(line) {
            return Some(Format::Record);
        }
        let text = std::str::from_utf8(line).ok()?;
        let text = text.trim_matches(|c: char| c == ' ' || c == '\t' || c == '\r' || c == '\n');
        // a UTF-8 byte order mark may precede a CSV header
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        if text.contains(',') && text.bytes().any(|b| b.is_ascii_alphabetic()) {
            return Some(Format::Csv);
        }
        let mut fields = text.split([' ', '\t']).filter(|f| !f.is_empty()).peekable();
        if fields.peek().is_some() && fields.all(crate::arduino::is_integer_syntax) {
            return Some(Format::Arduino);
        }
        None
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Format {
    type Err = UnknownFormatName;

    /// Case-insensitive, surrounding whitespace ignored.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let wanted = s.trim();
        Format::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(wanted))
            .ok_or_else(|| UnknownFormatName(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for f in Format::ALL {
            assert_eq!(f.to_string().parse::<Format>(), Ok(f));
        }
        assert_eq!(" CSV ".parse::<Format>(), Ok(Format::Csv));
        assert_eq!("Arduino".parse::<Format>(), Ok(Format::Arduino));
        assert_eq!("MCAP".parse::<Format>(), Ok(Format::Mcap));
        let e = "rosbag".parse::<Format>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown input format \"rosbag\" (expected auto, arduino, csv, record or mcap)"
        );
        assert_eq!(Format::default(), Format::Auto);
    }

    #[test]
    fn detection() {
        let csv = b"Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s)\r\n";
        assert_eq!(Format::detect(csv), Some(Format::Csv));
        assert_eq!(Format::detect("\u{feff}time,gyr".as_bytes()), Some(Format::Csv));
        assert_eq!(Format::detect(b"-30 1047 -2810 1 -9 6 17 -335 16346 0 0 \r\n"), Some(Format::Arduino));
        assert_eq!(Format::detect(b"6 17 -335\t16346"), Some(Format::Arduino));
        assert_eq!(Format::detect(b"# ins-record v1 source=/dev/pts/3\n"), Some(Format::Record));
        assert_eq!(Format::detect(b"# a comment"), None);
        for undecided in [
            &b""[..],
            b"  \r\n",
            b"\x00\xff\xfe garbage",
            b"1 2 3 4 5 6 7 8 9 x 11",
            b"0,0.1,0.2",
            b"1.5 2.5",
        ] {
            assert_eq!(Format::detect(undecided), None, "{undecided:?}");
        }
        assert_eq!(Format::detect_binary(b"\x89MCAP0\r\n\x01"), Some(Format::Mcap));
        assert_eq!(Format::detect_binary(b"\x89MCAP"), None);
        assert_eq!(Format::detect_binary(b"Time (s),"), None);
    }
}
