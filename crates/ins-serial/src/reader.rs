//! The streaming reader: bytes from any [`BufRead`] to timed [`Sample`]s.
//!
//! Lines are read as bytes, split at `\n` only (a trailing `\r` is dropped), so a
//! line that is not UTF-8 is rejected on its own and never merges with its
//! neighbours. At most [`crate::csv::MAX_ROW_BYTES`] bytes of a line are kept in
//! memory; the rest of an overlong line is skipped and the line is rejected as
//! `too_long`. Line numbers are 1-based physical line numbers (the header of a
//! CSV file is line 1).

use crate::arduino::{self, LineError};
use crate::csv::{self, Columns, HeaderError, RowError};
use crate::error::ReadError;
use crate::format::Format;
use ins_core::timing::MillisUnwrap;
use ins_core::units::Units;
use ins_core::{RawSample, Sample};
use std::collections::{BTreeMap, VecDeque};
use std::fmt;
use std::io::{self, BufRead};

/// How many of the most recent rejections a [`SampleReader`] keeps.
pub const RECENT_REJECTIONS: usize = 16;

/// How many of the first rejections a [`SampleReader`] keeps.
pub const FIRST_REJECTIONS: usize = 100;

/// How many lines [`Format::Auto`] reads ahead looking for an Arduino line
/// when the first non-empty line decides nothing.
pub const DETECT_LOOKAHEAD_LINES: usize = 64;

/// Longest part of a line kept in memory.
const READ_CAP: usize = csv::MAX_ROW_BYTES;

/// A line longer than this, bytes, ends the reading with an error: no
/// recording of ours has one (an Arduino line is at most
/// [`arduino::MAX_LINE_BYTES`], a CSV row [`csv::MAX_ROW_BYTES`]), and an
/// input without line ends (`/dev/zero`, a binary file) would otherwise be
/// scanned forever. Shorter over-long lines are rejected one by one.
pub const MAX_LINE_SCAN_BYTES: usize = 1 << 20;

/// One accepted sample and where it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// 1-based line number in the source.
    pub line: u64,
    /// The sample in physical units.
    pub sample: Sample,
    /// The raw line, for Arduino input.
    pub raw: Option<RawSample>,
    /// What happened to the stream before this sample (raw recordings of
    /// live runs only; [`Marks::apply`] before stepping the sample).
    pub marks: Marks,
}

/// Events of a live run that a replay must apply before a sample to
/// reproduce it: the device was lost, the user asked for a recalibration or a
/// position reset. Always empty outside raw recordings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Marks {
    /// The device was lost and came back: [`Engine::mark_gap`](ins_core::Engine::mark_gap).
    pub gap: bool,
    /// [`Engine::request_recalibration`](ins_core::Engine::request_recalibration).
    pub recalibrate: bool,
    /// [`Engine::reset_position`](ins_core::Engine::reset_position).
    pub reset_position: bool,
}

impl Marks {
    /// True when any mark is set.
    pub fn any(&self) -> bool {
        self.gap || self.recalibrate || self.reset_position
    }

    /// Tell the engine, as the live pipeline did.
    pub fn apply(&self, engine: &mut ins_core::Engine) {
        if self.gap {
            engine.mark_gap();
        }
        if self.recalibrate {
            engine.request_recalibration();
        }
        if self.reset_position {
            engine.reset_position();
        }
    }
}

/// One rejected line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rejected {
    /// 1-based line number in the source.
    pub line: u64,
    /// Stable short reason, as [`LineError::reason`] or [`RowError::reason`].
    pub reason: &'static str,
    /// Human-readable description.
    pub message: String,
}

impl fmt::Display for Rejected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

/// Rejected lines counted by reason.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RejectCounts {
    by_reason: BTreeMap<&'static str, u64>,
    total: u64,
}

impl RejectCounts {
    /// Count one rejection.
    pub fn add(&mut self, reason: &'static str) {
        *self.by_reason.entry(reason).or_insert(0) += 1;
        self.total += 1;
    }

    /// Rejections for `reason` (0 when none).
    pub fn get(&self, reason: &str) -> u64 {
        self.by_reason.get(reason).copied().unwrap_or(0)
    }

    /// All rejections.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// True when nothing was rejected.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// `(reason, count)` pairs in alphabetical order of the reason.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, u64)> + '_ {
        self.by_reason.iter().map(|(r, n)| (*r, *n))
    }
}

impl fmt::Display for RejectCounts {
    /// `no line rejected` or `3 lines rejected (2 field_count, 1 not_utf8)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.total == 0 {
            return f.write_str("no line rejected");
        }
        let noun = if self.total == 1 { "line" } else { "lines" };
        write!(f, "{} {noun} rejected (", self.total)?;
        for (i, (reason, n)) in self.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{n} {reason}")?;
        }
        f.write_str(")")
    }
}

/// Sample time for Arduino lines.
///
/// A line with `millis` is timed by the device clock: the counter is unwrapped
/// with [`MillisUnwrap`] and `t = t0 + (ms − ms0) / 1000`, where `ms0` is the
/// first `millis` seen and `t0` the time given to that line (0 when it is the
/// first sample). A line without `millis` is timed `n / default_rate_hz` after
/// the last line that had one (or after the first sample), `n` counting the
/// lines since. So a recording without `millis` gets `k / default_rate_hz`, one
/// with `millis` throughout gets `(ms − ms_first) / 1000`, and a mixed one keeps
/// going forward on the nominal rate across lines that lack the counter.
#[derive(Debug, Clone)]
pub(crate) struct ArduinoClock {
    unwrap: MillisUnwrap,
    /// Added to every time (the start of a segment after a reconnect; 0 otherwise).
    offset: f64,
    rate_hz: f64,
    /// First unwrapped `millis` and the time given to it.
    origin: Option<(u64, f64)>,
    /// Time of the last line with `millis` (or of the first sample).
    anchor_s: Option<f64>,
    /// Lines without `millis` since the anchor.
    since_anchor: u64,
}

impl ArduinoClock {
    pub(crate) fn new(rate_hz: f64) -> Self {
        Self::starting_at(rate_hz, 0.0)
    }

    /// A clock whose first sample is at `t0` (a new segment of a live stream).
    pub(crate) fn starting_at(rate_hz: f64, t0: f64) -> Self {
        ArduinoClock {
            unwrap: MillisUnwrap::new(),
            offset: t0,
            rate_hz,
            origin: None,
            anchor_s: None,
            since_anchor: 0,
        }
    }

    pub(crate) fn time(&mut self, raw: &RawSample) -> f64 {
        self.offset + self.time_from_zero(raw)
    }

    fn time_from_zero(&mut self, raw: &RawSample) -> f64 {
        match (raw.millis, self.anchor_s) {
            (None, None) => {
                self.anchor_s = Some(0.0);
                0.0
            }
            (None, Some(anchor)) => {
                self.since_anchor += 1;
                anchor + self.since_anchor as f64 / self.rate_hz
            }
            (Some(m), anchor) => {
                let ms = self.unwrap.push(m);
                let (ms0, t0) = *self.origin.get_or_insert_with(|| {
                    let t0 = match anchor {
                        None => 0.0,
                        Some(a) => a + (self.since_anchor + 1) as f64 / self.rate_hz,
                    };
                    (ms, t0)
                });
                let t = t0 + (ms as f64 - ms0 as f64) / 1000.0;
                self.anchor_s = Some(t);
                self.since_anchor = 0;
                t
            }
        }
    }
}

#[derive(Debug, Clone)]
enum Parser {
    Arduino(ArduinoClock),
    Csv(Columns),
    Record { decoder: crate::live::LineDecoder, marks: Marks },
}

/// What became of one line.
enum Parsed {
    Sample(Sample, Option<RawSample>, Marks),
    Rejected(&'static str, String),
    /// Not a sample and not a rejection (a record's header or event).
    Skip,
}

/// A line read ahead during format detection.
#[derive(Debug)]
struct PendingLine {
    line: u64,
    bytes: Vec<u8>,
    len: usize,
}

/// Read one line into `buf` without its `\n` (and a `\r` before it), keeping at
/// most `cap` bytes. Returns the full length of the line, or `None` at the end.
fn read_bounded_line<R: BufRead>(reader: &mut R, buf: &mut Vec<u8>, cap: usize) -> io::Result<Option<usize>> {
    buf.clear();
    let mut len = 0usize;
    let mut last = None;
    let mut any = false;
    loop {
        let available = match reader.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if available.is_empty() {
            break;
        }
        any = true;
        let newline = available.iter().position(|&b| b == b'\n');
        let content = &available[..newline.unwrap_or(available.len())];
        let room = cap.saturating_sub(buf.len());
        buf.extend_from_slice(&content[..content.len().min(room)]);
        len = len.saturating_add(content.len());
        if let Some(&b) = content.last() {
            last = Some(b);
        }
        let used = newline.map_or(available.len(), |i| i + 1);
        reader.consume(used);
        if newline.is_some() {
            break;
        }
        if len > MAX_LINE_SCAN_BYTES {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!("no line end within {MAX_LINE_SCAN_BYTES} bytes: not a line-based recording"),
            ));
        }
    }
    if !any {
        return Ok(None);
    }
    if last == Some(b'\r') {
        len -= 1;
        buf.truncate(len);
    }
    Ok(Some(len))
}

/// Only spaces, tabs and carriage returns.
fn is_blank(bytes: &[u8]) -> bool {
    bytes.iter().all(|b| matches!(b, b' ' | b'\t' | b'\r'))
}

/// A streaming reader of samples, generic over [`BufRead`] so that files,
/// standard input, serial ports and tests share one path.
///
/// Iterating yields `Ok(Record)` for each valid line; rejected lines are
/// skipped and counted ([`SampleReader::counts`]), the first
/// [`FIRST_REJECTIONS`] and the last [`RECENT_REJECTIONS`] are kept. An
/// `Err` ends the iteration: an I/O error, or [`ReadError::NoValidSample`]
/// when the input ended without one valid sample.
///
/// ```
/// use ins_serial::{Format, SampleReader};
/// let input = &b"1 2 3 4 5 6 7 8 9 0 1\r\n12 34\r\n1 2 3 4 5 6 7 8 9 10 0\r\n"[..];
/// let mut reader = SampleReader::new(input, Format::Auto, Default::default()).unwrap();
/// assert_eq!(reader.format(), Format::Arduino);
/// let records: Vec<_> = reader.by_ref().collect::<Result<_, _>>().unwrap();
/// assert_eq!(records.len(), 2);
/// assert_eq!((records[1].line, records[1].sample.time_s), (3, 0.01));
/// assert_eq!(reader.counts().get("field_count"), 1);
/// ```
#[derive(Debug)]
pub struct SampleReader<R> {
    reader: R,
    name: String,
    format: Format,
    units: Units,
    parser: Parser,
    buf: Vec<u8>,
    pending: VecDeque<PendingLine>,
    lines: u64,
    samples: u64,
    counts: RejectCounts,
    first: Vec<Rejected>,
    recent: VecDeque<Rejected>,
    finished: bool,
}

impl<R: BufRead> SampleReader<R> {
    /// A reader for an unnamed source (errors call it `<input>`). With
    /// [`Format::Auto`] or [`Format::Csv`] this reads up to the CSV header or
    /// the first Arduino line.
    pub fn new(reader: R, format: Format, units: Units) -> Result<Self, ReadError> {
        Self::with_name(reader, "<input>", format, units)
    }

    /// A reader whose errors name the source `name` (a path, `<stdin>`, a port).
    pub fn with_name(
        reader: R,
        name: impl Into<String>,
        format: Format,
        units: Units,
    ) -> Result<Self, ReadError> {
        let name = name.into();
        if format == Format::Mcap {
            return Err(ReadError::NotLineFormat { name, format });
        }
        let rate = units.default_rate_hz;
        if format != Format::Csv && !(rate.is_finite() && rate > 0.0) {
            return Err(ReadError::InvalidRate { name, rate_hz: rate });
        }
        let mut this = SampleReader {
            reader,
            name,
            format: Format::Arduino,
            units,
            parser: Parser::Arduino(ArduinoClock::new(rate)),
            buf: Vec::new(),
            pending: VecDeque::new(),
            lines: 0,
            samples: 0,
            counts: RejectCounts::default(),
            first: Vec::new(),
            recent: VecDeque::new(),
            finished: false,
        };
        match format {
            // Mcap was refused above
            Format::Arduino | Format::Mcap => {}
            Format::Record => this.use_record(),
            Format::Csv => this.read_header()?,
            Format::Auto => this.detect()?,
        }
        Ok(this)
    }

    /// The format being read (never `Auto`).
    pub fn format(&self) -> Format {
        self.format
    }

    /// The source name used in errors.
    pub fn source_name(&self) -> &str {
        &self.name
    }

    /// The CSV layout, for CSV input.
    pub fn columns(&self) -> Option<&Columns> {
        match &self.parser {
            Parser::Csv(c) => Some(c),
            Parser::Arduino(_) | Parser::Record { .. } => None,
        }
    }

    /// True when samples carry a magnetic field (always for Arduino input).
    pub fn has_magnetometer(&self) -> bool {
        self.columns().is_none_or(Columns::has_magnetometer)
    }

    /// Rejections so far, by reason.
    pub fn counts(&self) -> &RejectCounts {
        &self.counts
    }

    /// The first [`FIRST_REJECTIONS`] rejected lines.
    pub fn first_rejections(&self) -> &[Rejected] {
        &self.first
    }

    /// The last [`RECENT_REJECTIONS`] rejected lines, oldest first.
    pub fn recent_rejections(&self) -> impl ExactSizeIterator<Item = &Rejected> + '_ {
        self.recent.iter()
    }

    /// Lines read from the source so far (including read-ahead lines).
    pub fn lines_read(&self) -> u64 {
        self.lines
    }

    /// Valid samples delivered so far.
    pub fn samples_read(&self) -> u64 {
        self.samples
    }

    /// The next line into `self.buf`: `(line number, full length)`.
    fn next_line(&mut self) -> Result<Option<(u64, usize)>, ReadError> {
        if let Some(p) = self.pending.pop_front() {
            self.buf = p.bytes;
            return Ok(Some((p.line, p.len)));
        }
        self.read_new_line()
    }

    /// The next line from the source itself, bypassing read-ahead lines.
    fn read_new_line(&mut self) -> Result<Option<(u64, usize)>, ReadError> {
        match read_bounded_line(&mut self.reader, &mut self.buf, READ_CAP) {
            Ok(Some(len)) => {
                self.lines += 1;
                Ok(Some((self.lines, len)))
            }
            Ok(None) => Ok(None),
            Err(error) => Err(ReadError::Io { name: self.name.clone(), line: self.lines + 1, error }),
        }
    }

    fn reject(&mut self, line: u64, reason: &'static str, message: String) {
        self.counts.add(reason);
        let r = Rejected { line, reason, message };
        if self.first.len() < FIRST_REJECTIONS {
            self.first.push(r.clone());
        }
        if self.recent.len() == RECENT_REJECTIONS {
            self.recent.pop_front();
        }
        self.recent.push_back(r);
    }

    fn no_valid_sample(&self) -> ReadError {
        ReadError::NoValidSample {
            name: self.name.clone(),
            lines: self.lines,
            rejected: self.counts.clone(),
            first: self.first.first().cloned(),
        }
    }

    fn reject_pending_blank_lines(&mut self) {
        while let Some(p) = self.pending.pop_front() {
            let e = RowError::Empty;
            self.reject(p.line, e.reason(), e.to_string());
        }
    }

    /// CSV: skip blank lines, parse the header.
    fn read_header(&mut self) -> Result<(), ReadError> {
        loop {
            let Some((line, len)) = self.read_new_line()? else {
                return Err(self.no_valid_sample());
            };
            if len == self.buf.len() && is_blank(&self.buf) {
                let e = RowError::Empty;
                self.reject(line, e.reason(), e.to_string());
                continue;
            }
            return self.take_header(line, len);
        }
    }

    /// Parse `self.buf` as the CSV header and switch to CSV.
    fn take_header(&mut self, line: u64, len: usize) -> Result<(), ReadError> {
        let parsed = if len > csv::MAX_ROW_BYTES {
            Err(HeaderError::TooLong { len })
        } else {
            std::str::from_utf8(&self.buf).map_err(|_| HeaderError::NotUtf8).and_then(Columns::parse_header)
        };
        match parsed {
            Ok(columns) => {
                self.parser = Parser::Csv(columns);
                self.format = Format::Csv;
                Ok(())
            }
            Err(error) => Err(ReadError::Header { name: self.name.clone(), line, error }),
        }
    }

    /// Auto: the first non-empty line decides if it is a CSV header or an
    /// Arduino line; otherwise up to [`DETECT_LOOKAHEAD_LINES`] lines are read
    /// ahead for an Arduino line. Read-ahead lines are replayed by the parser.
    fn detect(&mut self) -> Result<(), ReadError> {
        let mut first_nonblank: Option<(u64, String)> = None;
        loop {
            let Some((line, len)) = self.read_new_line()? else {
                return match first_nonblank {
                    None => {
                        self.reject_pending_blank_lines();
                        Err(self.no_valid_sample())
                    }
                    Some((first, text)) => Err(ReadError::UnknownFormat {
                        name: self.name.clone(),
                        line: first,
                        text,
                        last_line: self.lines,
                    }),
                };
            };
            let complete = len == self.buf.len();
            if complete && is_blank(&self.buf) {
                self.push_pending(line, len);
                continue;
            }
            let decided = if complete { Format::detect(&self.buf) } else { None };
            match decided {
                Some(Format::Csv) if first_nonblank.is_none() => {
                    self.reject_pending_blank_lines();
                    return self.take_header(line, len);
                }
                Some(Format::Arduino) => {
                    self.push_pending(line, len);
                    return Ok(());
                }
                Some(Format::Record) if first_nonblank.is_none() => {
                    self.push_pending(line, len);
                    self.use_record();
                    return Ok(());
                }
                _ => {
                    if first_nonblank.is_none() {
                        let head = &self.buf[..self.buf.len().min(40)];
                        first_nonblank = Some((line, String::from_utf8_lossy(head).into_owned()));
                    }
                    self.push_pending(line, len);
                    if self.pending.len() >= DETECT_LOOKAHEAD_LINES {
                        let (first, text) = first_nonblank.unwrap_or_default();
                        return Err(ReadError::UnknownFormat {
                            name: self.name.clone(),
                            line: first,
                            text,
                            last_line: line,
                        });
                    }
                }
            }
        }
    }

    fn use_record(&mut self) {
        self.parser =
            Parser::Record { decoder: crate::live::LineDecoder::new(self.units), marks: Marks::default() };
        self.format = Format::Record;
    }

    fn push_pending(&mut self, line: u64, len: usize) {
        self.pending.push_back(PendingLine { line, bytes: std::mem::take(&mut self.buf), len });
    }

    /// Parse the line in `self.buf`.
    fn parse_current(&mut self, len: usize) -> Parsed {
        let complete = len == self.buf.len();
        match &mut self.parser {
            Parser::Arduino(clock) => {
                let parsed =
                    if complete { arduino::parse_bytes(&self.buf) } else { Err(LineError::TooLong { len }) };
                match parsed {
                    Ok(raw) => {
                        let t = clock.time(&raw);
                        Parsed::Sample(self.units.to_sample(&raw, t), Some(raw), Marks::default())
                    }
                    Err(e) => Parsed::Rejected(e.reason(), e.to_string()),
                }
            }
            Parser::Csv(columns) => {
                let parsed = if complete {
                    columns.parse_row_bytes(&self.buf)
                } else {
                    Err(RowError::TooLong { len })
                };
                match parsed {
                    Ok(s) => Parsed::Sample(s, None, Marks::default()),
                    Err(e) => Parsed::Rejected(e.reason(), e.to_string()),
                }
            }
            Parser::Record { decoder, marks } => {
                use crate::rawlog::{BadEntry, Entry, parse_entry};
                let entry = if complete { parse_entry(&self.buf) } else { Err(BadEntry) };
                match entry {
                    Err(e) => Parsed::Rejected(e.reason(), e.to_string()),
                    Ok(Entry::Comment | Entry::Connected { .. }) => Parsed::Skip,
                    Ok(Entry::Line { host_ns, bytes }) => match decoder.decode(bytes, host_ns) {
                        Ok((sample, raw)) => Parsed::Sample(sample, Some(raw), std::mem::take(marks)),
                        Err(e) => Parsed::Rejected(e.reason(), e.to_string()),
                    },
                    Ok(Entry::TooLong { len, .. }) => {
                        let e = LineError::TooLong { len };
                        Parsed::Rejected(e.reason(), e.to_string())
                    }
                    Ok(Entry::Partial { len, .. }) => Parsed::Rejected(
                        crate::live::PARTIAL,
                        format!("line cut by the loss of the device after {len} bytes"),
                    ),
                    Ok(Entry::Lost { .. }) => {
                        decoder.interrupt();
                        marks.gap = true;
                        Parsed::Skip
                    }
                    Ok(Entry::Recalibrate { .. }) => {
                        marks.recalibrate = true;
                        Parsed::Skip
                    }
                    Ok(Entry::ResetPosition { .. }) => {
                        marks.reset_position = true;
                        Parsed::Skip
                    }
                }
            }
        }
    }
}

impl<R: BufRead> Iterator for SampleReader<R> {
    type Item = Result<Record, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.finished {
            return None;
        }
        loop {
            let (line, len) = match self.next_line() {
                Ok(Some(l)) => l,
                Ok(None) => {
                    self.finished = true;
                    return (self.samples == 0).then(|| Err(self.no_valid_sample()));
                }
                Err(e) => {
                    self.finished = true;
                    return Some(Err(e));
                }
            };
            match self.parse_current(len) {
                Parsed::Sample(sample, raw, marks) => {
                    self.samples += 1;
                    return Some(Ok(Record { line, sample, raw, marks }));
                }
                Parsed::Rejected(reason, message) => self.reject(line, reason, message),
                Parsed::Skip => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(input: &[u8], cap: usize) -> Vec<(Vec<u8>, usize)> {
        let mut r = input;
        let mut buf = Vec::new();
        let mut out = Vec::new();
        while let Some(len) = read_bounded_line(&mut r, &mut buf, cap).unwrap() {
            out.push((buf.clone(), len));
        }
        out
    }

    #[test]
    fn bounded_lines() {
        let got = lines(b"ab\r\n\ncd\r\rx\n\xff\xfe\nlast", 100);
        let want: Vec<(Vec<u8>, usize)> = vec![
            (b"ab".to_vec(), 2),
            (b"".to_vec(), 0),
            (b"cd\r\rx".to_vec(), 5),
            (b"\xff\xfe".to_vec(), 2),
            (b"last".to_vec(), 4),
        ];
        assert_eq!(got, want);
        let got = lines(b"0123456789\r\n01\n", 4);
        assert_eq!(got, vec![(b"0123".to_vec(), 10), (b"01".to_vec(), 2)]);
        assert!(lines(b"", 4).is_empty());
        // a small BufReader capacity splits lines across fill_buf calls
        let mut r = io::BufReader::with_capacity(3, &b"1234567\r\n89"[..]);
        let mut buf = Vec::new();
        assert_eq!(read_bounded_line(&mut r, &mut buf, 100).unwrap(), Some(7));
        assert_eq!(buf, b"1234567");
        assert_eq!(read_bounded_line(&mut r, &mut buf, 100).unwrap(), Some(2));
        assert_eq!(read_bounded_line(&mut r, &mut buf, 100).unwrap(), None);
    }

    #[test]
    fn endless_line_is_an_error() {
        // /dev/zero: no line end ever
        let zeros = io::Read::take(io::repeat(0), 64 << 20);
        let mut r = io::BufReader::new(zeros);
        let mut buf = Vec::new();
        let e = read_bounded_line(&mut r, &mut buf, 100).unwrap_err();
        assert!(e.to_string().contains("no line end"), "{e}");
        let e = SampleReader::with_name(
            io::BufReader::new(io::repeat(0)),
            "/dev/zero",
            Format::Auto,
            Units::default(),
        )
        .unwrap_err();
        assert!(e.to_string().starts_with("/dev/zero: line 1: read error: no line end"), "{e}");
    }

    fn raw(millis: Option<u32>) -> RawSample {
        RawSample { millis, ..Default::default() }
    }

    #[test]
    fn clock_from_millis() {
        let mut c = ArduinoClock::new(100.0);
        assert_eq!(c.time(&raw(Some(5000))), 0.0);
        assert_eq!(c.time(&raw(Some(5012))), 0.012);
        // wrap of the 32-bit counter
        let mut c = ArduinoClock::new(100.0);
        assert_eq!(c.time(&raw(Some(u32::MAX - 9))), 0.0);
        assert!((c.time(&raw(Some(10))) - 0.020).abs() < 1e-12);
    }

    #[test]
    fn clock_without_and_mixed() {
        let mut c = ArduinoClock::new(100.0);
        let t: Vec<f64> = (0..4).map(|_| c.time(&raw(None))).collect();
        assert_eq!(t, [0.0, 0.01, 0.02, 0.03]);
        // millis appears: continues one period later, then follows the device clock
        assert_eq!(c.time(&raw(Some(1000))), 0.04);
        assert!((c.time(&raw(Some(1020))) - 0.06).abs() < 1e-12);
        // a line without millis: one nominal period after the last timed one
        assert!((c.time(&raw(None)) - 0.07).abs() < 1e-12);
        assert!((c.time(&raw(None)) - 0.08).abs() < 1e-12);
        // the device clock is authoritative again
        assert!((c.time(&raw(Some(1050))) - 0.09).abs() < 1e-12);
    }

    #[test]
    fn recent_and_first_are_bounded() {
        let mut input = Vec::new();
        for _ in 0..(FIRST_REJECTIONS + 50) {
            input.extend_from_slice(b"bad\n");
        }
        input.extend_from_slice(b"1 2 3 4 5 6 7 8 9\n");
        let mut r = SampleReader::new(&input[..], Format::Arduino, Units::default()).unwrap();
        let rec = r.next().unwrap().unwrap();
        assert_eq!(rec.line, FIRST_REJECTIONS as u64 + 51);
        assert!(r.next().is_none());
        assert_eq!(r.first_rejections().len(), FIRST_REJECTIONS);
        assert_eq!(r.first_rejections()[0].line, 1);
        let recent: Vec<u64> = r.recent_rejections().map(|x| x.line).collect();
        assert_eq!(recent.len(), RECENT_REJECTIONS);
        assert_eq!(recent.last(), Some(&(FIRST_REJECTIONS as u64 + 50)));
        assert_eq!(r.counts().get("field_count"), FIRST_REJECTIONS as u64 + 50);
    }

    #[test]
    fn counts_display() {
        let mut c = RejectCounts::default();
        assert_eq!(c.to_string(), "no line rejected");
        c.add("not_utf8");
        assert_eq!(c.to_string(), "1 line rejected (1 not_utf8)");
        c.add("field_count");
        c.add("field_count");
        assert_eq!(c.to_string(), "3 lines rejected (2 field_count, 1 not_utf8)");
        assert_eq!((c.get("field_count"), c.get("other"), c.total()), (2, 0, 3));
    }

    struct FailAfter<'a> {
        data: &'a [u8],
    }

    impl io::Read for FailAfter<'_> {
        fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
            if self.data.is_empty() {
                return Err(io::Error::other("cable pulled"));
            }
            let n = out.len().min(self.data.len());
            out[..n].copy_from_slice(&self.data[..n]);
            self.data = &self.data[n..];
            Ok(n)
        }
    }

    #[test]
    fn io_error_names_source_and_line_and_ends_iteration() {
        let src = io::BufReader::new(FailAfter { data: b"1 2 3 4 5 6 7 8 9\n" });
        let mut r = SampleReader::with_name(src, "/dev/ttyACM0", Format::Auto, Units::default()).unwrap();
        assert!(r.next().unwrap().is_ok());
        let e = r.next().unwrap().unwrap_err();
        assert_eq!(e.to_string(), "/dev/ttyACM0: line 2: read error: cable pulled");
        assert_eq!(e.source_name(), "/dev/ttyACM0");
        assert!(r.next().is_none());
    }

    #[test]
    fn invalid_rate() {
        let units = Units { default_rate_hz: 0.0, ..Units::default() };
        let e = SampleReader::new(&b""[..], Format::Arduino, units).unwrap_err();
        assert!(matches!(e, ReadError::InvalidRate { .. }));
    }
}
