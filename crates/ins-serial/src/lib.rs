//! `ins-serial`: everything that turns bytes into samples.
//!
//! This crate is the one place where recordings and live streams become
//! [`ins_core::Sample`]s; the CLI and the Python bindings both read through it.
//! Files and standard input are read through [`std::io::BufRead`]; live serial
//! ports ([`port`], opened with the `serialport` crate) are framed chunk by
//! chunk ([`framer`]) and decoded by the same parser ([`live`]), and a raw
//! recording of a live run ([`rawlog`]) replays through the same decoder.
//! The formats are described precisely in `docs/input-formats.md`, live runs
//! in `docs/live.md`.
//!
//! # Formats
//!
//! - **Arduino** ([`arduino`]): the thesis firmware's lines of whitespace-separated
//!   decimal integers, `magx magy magz gyrx gyry gyrz accx accy accz [millis [button]]`
//!   (9, 10 or 11 fields) in sensor LSB, converted with [`ins_core::units::Units`].
//!   Time comes from `millis` (unwrapped across the 32-bit wrap), or from the line
//!   index and `Units::default_rate_hz` when a line has none.
//! - **CSV** ([`csv`]): a header naming columns with units (`Time (s)`,
//!   `Gyroscope X (deg/s)`, `Accelerometer X (g)`, optionally `Magnetometer X (uT)`
//!   and `Button`), as the x-io and pyshoe recordings; `rad/s`, `m/s²` and gauss
//!   are converted.
//! - **Record** ([`rawlog`]): `# ins-record v1` then `HOST_NS<TAB>line` per
//!   received line and `# lost`/`# connected`/`# recalibrate`/... events; a
//!   sample after an event carries it in [`Record::marks`].
//! - **MCAP** ([`mod@mcap`]): a file written by `ins-cli --mcap`; the samples are
//!   rebuilt from its raw (or input) channel. Read whole, never line by line.
//! - **Auto** ([`Format::detect`], [`Format::detect_binary`]): the MCAP magic
//!   bytes mean MCAP; the record header is a raw recording; a first non-empty
//!   line with letters and commas is a CSV header; whitespace-separated
//!   integers are Arduino lines.
//!
//! # Bad input
//!
//! A line that cannot be parsed is *rejected*, never fatal: it is skipped,
//! counted by a stable reason (`field_count`, `not_utf8`, ...; see
//! [`arduino::LineError::reason`] and [`csv::RowError::reason`]) and kept for
//! reporting with its 1-based line number. Lines are read as bytes, so one
//! non-UTF-8 or overlong line never takes its neighbours with it. Reading
//! fails ([`ReadError`], always naming the source) only on I/O errors, an
//! unusable CSV header, an undetectable format, or when not one valid sample
//! was found.
//!
//! ```
//! use ins_serial::{Format, read_all};
//! let data = "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),\
//!             Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)\n\
//!             0,0,0,0,0,0,1\n\
//!             0.01,0,0,zero,0,0,1\n\
//!             0.02,0,0,0,0,0,1\n";
//! let rec = read_all(data.as_bytes(), "demo.csv", Format::Auto, &Default::default()).unwrap();
//! assert_eq!(rec.format, Format::Csv);
//! assert_eq!(rec.len(), 2);
//! assert_eq!(rec.rejected[0].to_string(), "line 3: column \"Gyroscope Z (deg/s)\" is not a number: \"zero\"");
//! assert_eq!(rec.rejected_counts.to_string(), "1 line rejected (1 not_a_number)");
//! ```

pub mod arduino;
pub mod cdr;
pub mod csv;
pub mod error;
pub mod evaluation;
pub mod format;
pub mod framer;
pub mod live;
pub mod mcap;
pub mod port;
pub mod rawlog;
pub mod reader;
pub mod recording;
pub mod truth;

pub use error::ReadError;
pub use format::Format;
pub use reader::{Marks, Record, RejectCounts, Rejected, SampleReader};
pub use recording::{RecordStream, Recording, StartSource, open_file, read_all, read_file, recording_start};
