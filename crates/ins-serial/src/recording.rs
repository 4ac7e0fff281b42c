//! Whole recordings in memory ([`Recording`], [`read_file`]) and recordings
//! read as they stream ([`RecordStream`], [`open_file`]): a replay of a
//! day-long log holds one record at a time.

use crate::error::ReadError;
use crate::format::Format;
use crate::reader::{Record, RejectCounts, Rejected, SampleReader};
use ins_core::Sample;
use ins_core::units::Units;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

/// A recording read to the end.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Where it came from (the path as given, or the caller's name).
    pub source: String,
    /// The format it was read as (never [`Format::Auto`]).
    pub format: Format,
    /// The accepted samples in input order.
    pub records: Vec<Record>,
    /// Rejected lines by reason.
    pub rejected_counts: RejectCounts,
    /// The first [`FIRST_REJECTIONS`](crate::reader::FIRST_REJECTIONS) rejected lines.
    pub rejected: Vec<Rejected>,
}

impl Recording {
    /// The samples, in input order.
    pub fn samples(&self) -> impl ExactSizeIterator<Item = &Sample> + '_ {
        self.records.iter().map(|r| &r.sample)
    }

    /// Number of accepted samples.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// True when there is no sample (never the case for a recording returned
    /// by [`read_file`] or [`read_all`]).
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }
}

/// Where the wall-clock start of a recording came from ([`recording_start`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartSource {
    /// The log time of an MCAP file's first input message.
    McapLogTime,
    /// The `unix_ns` of a raw recording's header plus its first line's host time.
    RecordHeader,
    /// The file's modification time (text recordings carry no date).
    Modified,
}

impl StartSource {
    /// Words for the summary.
    pub fn describe(self) -> &'static str {
        match self {
            StartSource::McapLogTime => "the MCAP input's first log time",
            StartSource::RecordHeader => "the raw recording's header",
            StartSource::Modified => "the input file's modification time",
        }
    }
}

/// The wall-clock time, Unix nanoseconds, at which the recording at `path`
/// (read as `format`, never [`Format::Auto`]) started: an MCAP input's first
/// input log time when it is an epoch time; a raw recording's header
/// (`unix_ns=`) plus the host time of its first line; otherwise the file's
/// modification time. `None` if none of these can be read (a pipe).
pub fn recording_start(path: &Path, format: Format) -> Option<(u64, StartSource)> {
    let own = match format {
        Format::Mcap => File::open(path)
            .ok()
            .and_then(|f| crate::mcap::first_input_log_time(BufReader::new(f)))
            .map(|ns| (ns, StartSource::McapLogTime)),
        Format::Record => File::open(path)
            .ok()
            .and_then(|f| record_start(BufReader::new(f)))
            .map(|ns| (ns, StartSource::RecordHeader)),
        Format::Auto | Format::Arduino | Format::Csv => None,
    };
    own.or_else(|| {
        let modified = std::fs::metadata(path).ok()?.modified().ok()?;
        let ns = modified.duration_since(std::time::UNIX_EPOCH).ok()?.as_nanos();
        Some((u64::try_from(ns).ok()?, StartSource::Modified))
    })
}

/// `unix_ns` of the header of a raw recording plus the host time of its first data line.
fn record_start<R: BufRead>(r: R) -> Option<u64> {
    let mut lines = r.split(b'\n');
    let header = lines.next()?.ok()?;
    let header = std::str::from_utf8(&header).ok()?;
    let origin: u64 = header.split(' ').find_map(|kv| kv.strip_prefix("unix_ns="))?.trim().parse().ok()?;
    let host_ns = lines.take(64).flatten().filter(|l| !l.starts_with(b"#")).find_map(|l| {
        let tab = l.iter().position(|&b| b == b'\t')?;
        std::str::from_utf8(&l[..tab]).ok()?.parse::<u64>().ok()
    });
    (origin >= crate::mcap::EPOCH_2000_NS).then(|| origin.saturating_add(host_ns.unwrap_or(0)))
}

/// Read everything from `reader` into memory; errors name the source `name`.
///
/// With [`Format::Auto`] an input starting with the MCAP magic is read as
/// [`Format::Mcap`] ([`crate::mcap::read_mcap`]); otherwise lines are read by a
/// [`SampleReader`].
pub fn read_all<R: BufRead>(
    mut reader: R,
    name: impl Into<String>,
    format: Format,
    units: &Units,
) -> Result<Recording, ReadError> {
    let name = name.into();
    let is_mcap = match format {
        Format::Mcap => true,
        Format::Auto => {
            let head =
                reader.fill_buf().map_err(|error| ReadError::Io { name: name.clone(), line: 1, error })?;
            Format::detect_binary(head) == Some(Format::Mcap)
        }
        Format::Arduino | Format::Csv | Format::Record => false,
    };
    if is_mcap {
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).map_err(|error| ReadError::Io {
            name: name.clone(),
            line: 1,
            error,
        })?;
        return crate::mcap::read_mcap(&bytes, name, units);
    }
    let mut reader = SampleReader::with_name(reader, name, format, *units)?;
    let records = reader.by_ref().collect::<Result<Vec<_>, _>>()?;
    Ok(Recording {
        source: reader.source_name().to_string(),
        format: reader.format(),
        records,
        rejected_counts: reader.counts().clone(),
        rejected: reader.first_rejections().to_vec(),
    })
}

/// Read a whole file. Errors start with the path as given:
/// `"missing.csv: No such file or directory (os error 2)"`.
pub fn read_file(path: &Path, format: Format, units: &Units) -> Result<Recording, ReadError> {
    let name = path.display().to_string();
    let file = File::open(path).map_err(|error| ReadError::Open { name: name.clone(), error })?;
    read_all(BufReader::with_capacity(64 * 1024, file), name, format, units)
}

/// A recording read record by record: line formats through a
/// [`SampleReader`] (constant memory), MCAP files read whole (their reader
/// needs the bytes) and then handed out one record at a time. Also made from
/// a [`Recording`] already in memory.
#[derive(Debug)]
pub struct RecordStream<R> {
    source: String,
    format: Format,
    samples: u64,
    inner: StreamInner<R>,
}

#[derive(Debug)]
#[allow(clippy::large_enum_variant)] // one per stream, never moved in a loop
enum StreamInner<R> {
    Lines(SampleReader<R>),
    Whole { records: std::vec::IntoIter<Record>, counts: RejectCounts, first: Vec<Rejected> },
}

impl<R: BufRead> RecordStream<R> {
    /// Start reading `reader`; errors name the source `name`. Detection as
    /// [`read_all`]: with [`Format::Auto`] the MCAP magic means MCAP.
    pub fn new(
        mut reader: R,
        name: impl Into<String>,
        format: Format,
        units: &Units,
    ) -> Result<Self, ReadError> {
        let name = name.into();
        let is_mcap = match format {
            Format::Mcap => true,
            Format::Auto => {
                let head = reader.fill_buf().map_err(|error| ReadError::Io {
                    name: name.clone(),
                    line: 1,
                    error,
                })?;
                Format::detect_binary(head) == Some(Format::Mcap)
            }
            Format::Arduino | Format::Csv | Format::Record => false,
        };
        if is_mcap {
            let mut bytes = Vec::new();
            reader.read_to_end(&mut bytes).map_err(|error| ReadError::Io {
                name: name.clone(),
                line: 1,
                error,
            })?;
            return Ok(Self::from(crate::mcap::read_mcap(&bytes, name, units)?));
        }
        let reader = SampleReader::with_name(reader, name, format, *units)?;
        Ok(RecordStream {
            source: reader.source_name().to_string(),
            format: reader.format(),
            samples: 0,
            inner: StreamInner::Lines(reader),
        })
    }
}

impl<R> From<Recording> for RecordStream<R> {
    fn from(rec: Recording) -> Self {
        RecordStream {
            source: rec.source,
            format: rec.format,
            samples: 0,
            inner: StreamInner::Whole {
                records: rec.records.into_iter(),
                counts: rec.rejected_counts,
                first: rec.rejected,
            },
        }
    }
}

impl<R: BufRead> RecordStream<R> {
    /// Where it comes from (the path as given, or the caller's name).
    pub fn source_name(&self) -> &str {
        &self.source
    }

    /// The format it is read as (never [`Format::Auto`]).
    pub fn format(&self) -> Format {
        self.format
    }

    /// Records delivered so far.
    pub fn samples_read(&self) -> u64 {
        self.samples
    }

    /// Rejected lines so far, by reason.
    pub fn counts(&self) -> &RejectCounts {
        match &self.inner {
            StreamInner::Lines(r) => r.counts(),
            StreamInner::Whole { counts, .. } => counts,
        }
    }

    /// The first [`FIRST_REJECTIONS`](crate::reader::FIRST_REJECTIONS) rejected lines.
    pub fn first_rejections(&self) -> &[Rejected] {
        match &self.inner {
            StreamInner::Lines(r) => r.first_rejections(),
            StreamInner::Whole { first, .. } => first,
        }
    }
}

impl<R: BufRead> Iterator for RecordStream<R> {
    type Item = Result<Record, ReadError>;

    /// The next record; an error (I/O, or no valid sample at all) ends the stream.
    fn next(&mut self) -> Option<Self::Item> {
        let next = match &mut self.inner {
            StreamInner::Lines(r) => r.next(),
            StreamInner::Whole { records, .. } => records.next().map(Ok),
        };
        if matches!(next, Some(Ok(_))) {
            self.samples += 1;
        }
        next
    }
}

/// Open a file as a [`RecordStream`]. Errors start with the path as given.
pub fn open_file(
    path: &Path,
    format: Format,
    units: &Units,
) -> Result<RecordStream<BufReader<File>>, ReadError> {
    let name = path.display().to_string();
    let file = File::open(path).map_err(|error| ReadError::Open { name: name.clone(), error })?;
    RecordStream::new(BufReader::with_capacity(64 * 1024, file), name, format, units)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stream_delivers_what_read_all_reads() {
        let data = "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),\
                    Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)\n\
                    0,0,0,0,0,0,1\n0.01,0,0,x,0,0,1\n0.02,0,0,0,0,0,1\n";
        let all = read_all(data.as_bytes(), "a.csv", Format::Auto, &Units::default()).unwrap();
        let mut s = RecordStream::new(data.as_bytes(), "a.csv", Format::Auto, &Units::default()).unwrap();
        let streamed: Vec<Record> = s.by_ref().collect::<Result<_, _>>().unwrap();
        assert_eq!(streamed, all.records);
        assert_eq!((s.samples_read(), s.format(), s.source_name()), (2, Format::Csv, "a.csv"));
        assert_eq!(s.counts(), &all.rejected_counts);
        assert_eq!(s.first_rejections(), &all.rejected[..]);
        let mut from: RecordStream<&[u8]> = RecordStream::from(all.clone());
        assert_eq!(from.by_ref().collect::<Result<Vec<_>, _>>().unwrap(), all.records);
        assert_eq!(from.counts(), &all.rejected_counts);
        // nothing valid: the first next() is the error
        let mut bad = RecordStream::new(&b"x y\n"[..], "b", Format::Arduino, &Units::default()).unwrap();
        assert!(matches!(bad.next(), Some(Err(ReadError::NoValidSample { .. }))));
    }
}
