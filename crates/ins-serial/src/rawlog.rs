//! The raw recording of a live run (`ins-cli record`, `ins-cli live --record`):
//! every line exactly as framed from the port, with its host receive time, and
//! every event that changed how the engine saw the stream, so that replaying
//! the file reproduces the live result bit for bit (`docs/input-formats.md`).
//!
//! ```text
//! # ins-record v1 source=/dev/ttyACM0 baud=115200 unix_ns=1700000000000000000
//! 1520331<TAB>-30 1047 -2810 1 -9 6 17 -335 16346 2000 0
//! 13154002<TAB>-31 1046 -2811 1 -8 6 16 -334 16347 2012 0
//! # too_long 25000000 4096
//! # partial 31000000 17
//! # lost 31000100 read error: Broken pipe
//! # connected 1250000000 /dev/ttyACM0
//! # recalibrate 2250000000
//! # reset_position 2950000000
//! ```
//!
//! - Data lines are `HOST_NS`, a tab, then the line's bytes as received (any
//!   bytes but `\n`; the `\r` of a `\r\n` terminator is not kept). `HOST_NS` is
//!   the monotonic host time the bytes arrived, in nanoseconds from the start
//!   of the run. Rejected lines are recorded too, so replay counts them again.
//! - Lines starting with `#` are events: `too_long NS LEN` (a line over the
//!   limit; its bytes are not kept), `partial NS LEN` (a line cut by the loss
//!   of the device), `lost NS REASON`, `connected NS PORT`, and the user's
//!   `recalibrate NS` and `reset_position NS`, at the place in the stream where
//!   the engine applied them. Other `#` lines are comments.

use std::io::{self, Write};

/// The first line's prefix.
pub const HEADER: &str = "# ins-record v1";

/// One line of a raw recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Entry<'a> {
    /// The header (or any other comment).
    Comment,
    /// A line from the device.
    Line {
        /// Host receive time, ns.
        host_ns: u64,
        /// The bytes as received, without terminator.
        bytes: &'a [u8],
    },
    /// A line over the limit.
    TooLong {
        /// Host receive time, ns.
        host_ns: u64,
        /// Its length.
        len: usize,
    },
    /// A line cut by the loss of the device.
    Partial {
        /// Host time of the loss, ns.
        host_ns: u64,
        /// Bytes received of it.
        len: usize,
    },
    /// The device was lost.
    Lost {
        /// Host time, ns.
        host_ns: u64,
        /// Why (the I/O error).
        reason: &'a [u8],
    },
    /// The device was (re)connected.
    Connected {
        /// Host time, ns.
        host_ns: u64,
    },
    /// The user asked for a new start-up calibration.
    Recalibrate {
        /// Host time, ns.
        host_ns: u64,
    },
    /// The user reset the position.
    ResetPosition {
        /// Host time, ns.
        host_ns: u64,
    },
}

/// A line of a raw recording that cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("not a raw-recording line (expected HOST_NS<TAB>line or a # event)")]
pub struct BadEntry;

impl BadEntry {
    /// The rejection reason: `bad_record`.
    pub fn reason(&self) -> &'static str {
        "bad_record"
    }
}

fn number<T: std::str::FromStr>(field: Option<&[u8]>) -> Result<T, BadEntry> {
    let f = field.ok_or(BadEntry)?;
    if f.is_empty() || !f.iter().all(u8::is_ascii_digit) {
        return Err(BadEntry);
    }
    std::str::from_utf8(f).ok().and_then(|s| s.parse().ok()).ok_or(BadEntry)
}

/// Parse one line (terminator already removed).
pub fn parse_entry(line: &[u8]) -> Result<Entry<'_>, BadEntry> {
    if let Some(rest) = line.strip_prefix(b"#") {
        let rest = rest.strip_prefix(b" ").unwrap_or(rest);
        let mut parts = rest.splitn(3, |&b| b == b' ');
        let kind = parts.next().unwrap_or_default();
        let entry = match kind {
            b"too_long" => Entry::TooLong { host_ns: number(parts.next())?, len: number(parts.next())? },
            b"partial" => Entry::Partial { host_ns: number(parts.next())?, len: number(parts.next())? },
            b"lost" => {
                Entry::Lost { host_ns: number(parts.next())?, reason: parts.next().unwrap_or_default() }
            }
            b"connected" => Entry::Connected { host_ns: number(parts.next())? },
            b"recalibrate" => Entry::Recalibrate { host_ns: number(parts.next())? },
            b"reset_position" => Entry::ResetPosition { host_ns: number(parts.next())? },
            _ => Entry::Comment,
        };
        return Ok(entry);
    }
    let tab = line.iter().position(|&b| b == b'\t').ok_or(BadEntry)?;
    Ok(Entry::Line { host_ns: number(Some(&line[..tab]))?, bytes: &line[tab + 1..] })
}

/// True when `line` is the header of a raw recording.
pub fn is_header(line: &[u8]) -> bool {
    line.starts_with(HEADER.as_bytes())
}

/// Writes a raw recording.
#[derive(Debug)]
pub struct RawLogWriter<W: Write> {
    out: W,
}

impl<W: Write> RawLogWriter<W> {
    /// Start a recording: writes the header with the source, its baud rate and
    /// the wall-clock time of the run's start (informational only).
    pub fn new(mut out: W, source: &str, baud: Option<u32>, unix_ns: u128) -> io::Result<Self> {
        let source: String = source.chars().map(|c| if c.is_whitespace() { '_' } else { c }).collect();
        write!(out, "{HEADER} source={source}")?;
        if let Some(b) = baud {
            write!(out, " baud={b}")?;
        }
        writeln!(out, " unix_ns={unix_ns}")?;
        Ok(RawLogWriter { out })
    }

    /// Write one entry (a [`Entry::Comment`] writes nothing).
    pub fn write(&mut self, entry: &Entry<'_>) -> io::Result<()> {
        let o = &mut self.out;
        match *entry {
            Entry::Comment => Ok(()),
            Entry::Line { host_ns, bytes } => {
                write!(o, "{host_ns}\t")?;
                o.write_all(bytes)?;
                o.write_all(b"\n")
            }
            Entry::TooLong { host_ns, len } => writeln!(o, "# too_long {host_ns} {len}"),
            Entry::Partial { host_ns, len } => writeln!(o, "# partial {host_ns} {len}"),
            Entry::Lost { host_ns, reason } => {
                write!(o, "# lost {host_ns} ")?;
                let clean: Vec<u8> =
                    reason.iter().map(|&b| if b == b'\n' || b == b'\r' { b' ' } else { b }).collect();
                o.write_all(&clean)?;
                o.write_all(b"\n")
            }
            Entry::Connected { host_ns } => writeln!(o, "# connected {host_ns}"),
            Entry::Recalibrate { host_ns } => writeln!(o, "# recalibrate {host_ns}"),
            Entry::ResetPosition { host_ns } => writeln!(o, "# reset_position {host_ns}"),
        }
    }

    /// Flush the underlying writer.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Flush and return the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_round_trip() {
        let entries = [
            Entry::Line { host_ns: 12, bytes: b"1 2 3 4 5 6 7 8 9 10 0 " },
            Entry::Line { host_ns: 13, bytes: b"\xff\xfe\t# not an event" },
            Entry::Line { host_ns: 14, bytes: b"" },
            Entry::TooLong { host_ns: 15, len: 4096 },
            Entry::Partial { host_ns: 16, len: 7 },
            Entry::Lost { host_ns: 17, reason: b"read error: Broken pipe" },
            Entry::Connected { host_ns: 18 },
            Entry::Recalibrate { host_ns: 19 },
            Entry::ResetPosition { host_ns: 20 },
        ];
        let mut w = RawLogWriter::new(Vec::new(), "/dev/tty ACM0", Some(115_200), 5).unwrap();
        for e in &entries {
            w.write(e).unwrap();
        }
        let text = w.finish().unwrap();
        let lines: Vec<&[u8]> = text.split(|&b| b == b'\n').filter(|l| !l.is_empty()).collect();
        assert_eq!(lines[0], b"# ins-record v1 source=/dev/tty_ACM0 baud=115200 unix_ns=5");
        assert!(is_header(lines[0]));
        assert_eq!(parse_entry(lines[0]), Ok(Entry::Comment));
        // the empty data line is "14\t"
        let parsed: Vec<Entry<'_>> = lines[1..].iter().map(|l| parse_entry(l).unwrap()).collect();
        assert_eq!(parsed, entries);
    }

    #[test]
    fn bad_entries() {
        for bad in [&b"no tab here"[..], b"12x\tline", b"\tline", b"# lost x y", b"# too_long 5"] {
            assert_eq!(parse_entry(bad), Err(BadEntry), "{bad:?}");
        }
        assert_eq!(parse_entry(b"# a comment"), Ok(Entry::Comment));
        assert_eq!(BadEntry.reason(), "bad_record");
    }
}
