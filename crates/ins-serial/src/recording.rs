//! Whole recordings in memory, and opening files.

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
