//! The reader's error type: everything that stops a read, always naming the source.

use crate::csv::HeaderError;
use crate::reader::{RejectCounts, Rejected};
use std::io;

/// An error that stops reading an input. Every variant names the source (a
/// file path, `"<stdin>"` or the name the caller gave), and [`Display`] starts
/// with it: `"xio.csv: line 1: missing column ..."`, `"missing.csv: No such file ..."`.
///
/// Rejected lines are *not* errors: they are counted in [`RejectCounts`] and
/// reading goes on.
///
/// [`Display`]: std::fmt::Display
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened.
    #[error("{name}: {error}")]
    Open {
        /// The source.
        name: String,
        /// The I/O error.
        #[source]
        error: io::Error,
    },
    /// Reading failed.
    #[error("{name}: line {line}: read error: {error}")]
    Io {
        /// The source.
        name: String,
        /// 1-based number of the line being read.
        line: u64,
        /// The I/O error.
        #[source]
        error: io::Error,
    },
    /// The CSV header cannot be used.
    #[error("{name}: line {line}: {error}")]
    Header {
        /// The source.
        name: String,
        /// 1-based line number of the header.
        line: u64,
        /// What is wrong with it.
        #[source]
        error: HeaderError,
    },
    /// [`Format::Auto`](crate::Format::Auto) found neither a CSV header nor an Arduino line.
    #[error(
        "{name}: cannot detect the input format: line {line} ({text:?}) is neither a CSV header \
         (column names separated by commas) nor an Arduino line (integers separated by spaces), \
         and neither is any of the next lines up to line {last_line}"
    )]
    UnknownFormat {
        /// The source.
        name: String,
        /// 1-based number of the first non-empty line.
        line: u64,
        /// Its beginning, lossily decoded.
        text: String,
        /// The last line examined.
        last_line: u64,
    },
    /// The input ended without a single valid sample.
    #[error("{name}: no valid sample in {lines} lines; {rejected}{}", first_rejection(.first))]
    NoValidSample {
        /// The source.
        name: String,
        /// Lines read.
        lines: u64,
        /// Rejections by reason.
        rejected: RejectCounts,
        /// The first rejected line, if any.
        first: Option<Rejected>,
    },
    /// An MCAP input cannot be read (not MCAP, corrupt from the start, or no
    /// sample channel); see [`crate::mcap`].
    #[error("{name}: not a readable MCAP file: {error}")]
    Mcap {
        /// The source.
        name: String,
        /// What is wrong.
        error: String,
    },
    /// A line format was asked of a reader that cannot provide it (MCAP is
    /// not a line format; read it with [`crate::read_file`] or [`crate::mcap::read_mcap`]).
    #[error("{name}: {format} input cannot be read line by line; read the whole file instead")]
    NotLineFormat {
        /// The source.
        name: String,
        /// The format asked for.
        format: crate::Format,
    },
    /// `Units::default_rate_hz` cannot time Arduino lines without `millis`.
    #[error("{name}: default_rate_hz must be positive and finite, got {rate_hz}")]
    InvalidRate {
        /// The source.
        name: String,
        /// The rate given.
        rate_hz: f64,
    },
}

fn first_rejection(first: &Option<Rejected>) -> String {
    match first {
        Some(r) => format!("; first: {r}"),
        None => String::new(),
    }
}

impl ReadError {
    /// The source the error is about.
    pub fn source_name(&self) -> &str {
        match self {
            ReadError::Open { name, .. }
            | ReadError::Io { name, .. }
            | ReadError::Header { name, .. }
            | ReadError::UnknownFormat { name, .. }
            | ReadError::NoValidSample { name, .. }
            | ReadError::InvalidRate { name, .. }
            | ReadError::Mcap { name, .. }
            | ReadError::NotLineFormat { name, .. } => name,
        }
    }
}
