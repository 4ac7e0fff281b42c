//! MCAP recordings as input: the samples `ins-cli replay --mcap` logged.
//!
//! An MCAP file written by `ins` (docs/mcap.md) carries the input twice:
//! - [`TOPIC_RAW`] (`ins.RawSample`, JSON): the Arduino line in sensor LSB, its
//!   `millis` and button, and the time the reader gave it; present when the
//!   input was Arduino lines;
//! - [`TOPIC_INPUT`]: the sample in physical units as the engine received it;
//!   always present. Binary since 2026-12 (`ins_msgs/msg/InputSample`, CDR:
//!   [`InputMessage::write_cdr`], schema [`SCHEMA_INPUT_ROS2MSG`]); files
//!   written before carry it as JSON (`ins.InputSample`), read as well.
//!
//! [`read_mcap`] rebuilds the recording from the raw channel when there is one
//! (converting with the caller's [`Units`], so a new unit configuration applies)
//! and from the input channel otherwise. Replaying the result reproduces the
//! run that wrote the file.
//!
//! A file cut short (a logger killed mid-run) still yields every message of its
//! completed chunks: the unreadable tail is counted as one rejection with reason
//! `mcap_truncated`, as a bad line is for text input. A file from which not one
//! sample can be read is an error naming the file.

use crate::error::ReadError;
use crate::format::Format;
use crate::reader::{Record, RejectCounts, Rejected};
use crate::recording::Recording;
use ins_core::units::Units;
use ins_core::{RawSample, Sample};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The 8 magic bytes every MCAP file starts (and ends) with.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Topic of the raw Arduino samples.
pub const TOPIC_RAW: &str = "/ins/raw";
/// Topic of the input samples in physical units.
pub const TOPIC_INPUT: &str = "/ins/input";
/// Schema name of [`RawMessage`].
pub const SCHEMA_RAW: &str = "ins.RawSample";
/// Schema name of [`InputMessage`].
pub const SCHEMA_INPUT: &str = "ins.InputSample";

/// Schema name of the CDR [`InputMessage`] (what the logger writes).
pub const SCHEMA_INPUT_CDR: &str = "ins_msgs/msg/InputSample";

/// ROS 2 message definition of the CDR [`InputMessage`] (schema encoding
/// `ros2msg`, message encoding `cdr`: Foxglove decodes it).
pub const SCHEMA_INPUT_ROS2MSG: &str = "\
# One input sample in physical units, body axes, as the engine received it (before calibration)
# 1-based line (record) number in the source
uint64 line
# sample time, s (full precision: a replay reproduces the run)
float64 time_s
# angular rate, deg/s
float64[3] gyr_dps
# specific force, g
float64[3] acc_g
# the input has a magnetometer (mag_ut is zero otherwise)
bool has_mag
# magnetic field, uT
float64[3] mag_ut
# button / label column: -1 absent, 0 released, 1 pressed
int8 button
";

/// JSON schema of [`RawMessage`] (the MCAP schema record's data).
pub const SCHEMA_RAW_JSON: &str = r#"{
  "title": "ins.RawSample",
  "description": "One line of the thesis' Arduino firmware in sensor LSB (magnetometer in LIS3MDL axes), with the time the reader assigned",
  "type": "object",
  "properties": {
    "line": {"type": "integer", "description": "1-based line number in the source"},
    "time_s": {"type": "number", "description": "sample time, s (from millis, unwrapped, or from the line index)"},
    "mag": {"type": "array", "items": {"type": "integer"}, "minItems": 3, "maxItems": 3, "description": "magnetometer, LSB"},
    "gyr": {"type": "array", "items": {"type": "integer"}, "minItems": 3, "maxItems": 3, "description": "gyroscope, LSB"},
    "acc": {"type": "array", "items": {"type": "integer"}, "minItems": 3, "maxItems": 3, "description": "accelerometer, LSB"},
    "millis": {"type": ["integer", "null"], "description": "Arduino millis() of the line, ms (32-bit, wraps)"},
    "button": {"type": ["boolean", "null"], "description": "button pressed"}
  },
  "required": ["line", "time_s", "mag", "gyr", "acc"]
}"#;

/// JSON schema of [`InputMessage`] (files written before 2026-12).
pub const SCHEMA_INPUT_JSON: &str = r#"{
  "title": "ins.InputSample",
  "description": "One input sample in physical units, body axes, as the engine received it",
  "type": "object",
  "properties": {
    "line": {"type": "integer", "description": "1-based line number in the source"},
    "time_s": {"type": "number", "description": "sample time, s"},
    "gyr_dps": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3, "description": "angular rate, deg/s"},
    "acc_g": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3, "description": "specific force, g"},
    "mag_ut": {"type": ["array", "null"], "items": {"type": "number"}, "minItems": 3, "maxItems": 3, "description": "magnetic field, uT"},
    "button": {"type": ["boolean", "null"], "description": "button / label column"}
  },
  "required": ["line", "time_s", "gyr_dps", "acc_g"]
}"#;

/// The payload of [`TOPIC_RAW`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RawMessage {
    /// 1-based line number in the source.
    pub line: u64,
    /// Sample time the reader assigned, s.
    pub time_s: f64,
    /// Raw magnetometer, LSB.
    pub mag: [i16; 3],
    /// Raw gyroscope, LSB.
    pub gyr: [i16; 3],
    /// Raw accelerometer, LSB.
    pub acc: [i16; 3],
    /// Arduino `millis()`.
    pub millis: Option<u32>,
    /// Button state.
    pub button: Option<bool>,
}

impl RawMessage {
    /// The message for one record with a raw sample.
    pub fn new(line: u64, time_s: f64, raw: &RawSample) -> Self {
        RawMessage {
            line,
            time_s,
            mag: raw.mag,
            gyr: raw.gyr,
            acc: raw.acc,
            millis: raw.millis,
            button: raw.button,
        }
    }

    /// The raw sample.
    pub fn raw(&self) -> RawSample {
        RawSample { mag: self.mag, gyr: self.gyr, acc: self.acc, millis: self.millis, button: self.button }
    }
}

/// The payload of [`TOPIC_INPUT`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InputMessage {
    /// 1-based line number in the source.
    pub line: u64,
    /// Sample time, s.
    pub time_s: f64,
    /// Angular rate, deg/s.
    pub gyr_dps: [f64; 3],
    /// Specific force, g.
    pub acc_g: [f64; 3],
    /// Magnetic field, µT.
    pub mag_ut: Option<[f64; 3]>,
    /// Button / label.
    pub button: Option<bool>,
}

impl InputMessage {
    /// The message for one sample.
    pub fn new(line: u64, s: &Sample) -> Self {
        InputMessage {
            line,
            time_s: s.time_s,
            gyr_dps: s.gyr_dps.into(),
            acc_g: s.acc_g.into(),
            mag_ut: s.mag_ut.map(Into::into),
            button: s.button,
        }
    }

    /// Bytes of the CDR message ([`Self::write_cdr`]).
    pub const CDR_LEN: usize = 101;

    /// The message as little-endian plain CDR with its 4-byte encapsulation
    /// header (layout: [`SCHEMA_INPUT_ROS2MSG`]; offsets after the header:
    /// `line` 0, `time_s` 8, `gyr_dps` 16, `acc_g` 40, `has_mag` 64, `mag_ut`
    /// 72 (8-aligned), `button` 96), into `buf` (cleared first).
    pub fn write_cdr(&self, buf: &mut Vec<u8>) {
        let mut w = crate::cdr::CdrWriter::new(buf);
        w.u64(self.line);
        w.f64(self.time_s);
        w.f64s(&self.gyr_dps);
        w.f64s(&self.acc_g);
        w.u8(u8::from(self.mag_ut.is_some()));
        w.f64s(&self.mag_ut.unwrap_or_default());
        w.u8(match self.button {
            None => 0xff,
            Some(b) => u8::from(b),
        });
    }

    /// Parse a CDR message ([`Self::write_cdr`]): a fixed layout, read at its
    /// offsets (options bytes of the header are not checked).
    pub fn parse_cdr(data: &[u8]) -> Result<Self, String> {
        if data.len() < Self::CDR_LEN {
            return Err(format!("CDR message of {} bytes, expected {}", data.len(), Self::CDR_LEN));
        }
        if data[..2] != [0x00, 0x01] {
            return Err(format!("not little-endian plain CDR (header {:02x} {:02x})", data[0], data[1]));
        }
        let b = &data[4..];
        let u = |at: usize| {
            let mut x = [0u8; 8];
            x.copy_from_slice(&b[at..at + 8]);
            x
        };
        let f = |at: usize| f64::from_le_bytes(u(at));
        let v = |at: usize| [f(at), f(at + 8), f(at + 16)];
        Ok(InputMessage {
            line: u64::from_le_bytes(u(0)),
            time_s: f(8),
            gyr_dps: v(16),
            acc_g: v(40),
            mag_ut: match b[64] {
                0 => None,
                1 => Some(v(72)),
                x => return Err(format!("has_mag is {x}, not a bool")),
            },
            button: match b[96] as i8 {
                -1 => None,
                0 => Some(false),
                1 => Some(true),
                x => return Err(format!("button is {x}, expected -1, 0 or 1")),
            },
        })
    }

    /// Whether the time and every value are finite numbers.
    pub fn is_finite(&self) -> bool {
        self.time_s.is_finite()
            && self
                .gyr_dps
                .iter()
                .chain(&self.acc_g)
                .chain(self.mag_ut.iter().flatten())
                .all(|v| v.is_finite())
    }

    /// The sample.
    pub fn sample(&self) -> Sample {
        Sample {
            time_s: self.time_s,
            gyr_dps: Vector3::from(self.gyr_dps),
            acc_g: Vector3::from(self.acc_g),
            mag_ut: self.mag_ut.map(Vector3::from),
            button: self.button,
        }
    }
}

/// Length of the prefix of `bytes` made of the magic and whole top-level
/// records (opcode, `u64` length, body), and why the rest is not, if it is not
/// exactly the footer's end magic.
fn whole_records(bytes: &[u8]) -> (usize, Option<String>) {
    let mut pos = MAGIC.len();
    while pos < bytes.len() {
        if bytes.len() - pos == MAGIC.len() && &bytes[pos..] == MAGIC {
            return (bytes.len(), None);
        }
        let len =
            bytes.get(pos + 1..pos + 9).and_then(|b| <[u8; 8]>::try_from(b).ok()).map(u64::from_le_bytes);
        match len {
            Some(len) if len <= (bytes.len() - pos - 9) as u64 => {
                let end = pos + 9 + len as usize;
                if bytes[pos] == CHUNK_OPCODE
                    && let Some(why) = chunk_problem(&bytes[pos + 9..end])
                {
                    return (pos, Some(format!("the file is corrupt at byte {pos}: {why}")));
                }
                pos = end;
            }
            _ => {
                return (
                    pos,
                    Some(format!("the file is cut or corrupt at byte {pos} (a record runs past the end)")),
                );
            }
        }
    }
    (pos, Some("the file ends without the footer's magic bytes (cut short)".into()))
}

/// The opcode of a chunk record.
const CHUNK_OPCODE: u8 = 0x06;

/// The largest decompressed chunk the reader accepts (bytes): a chunk header
/// claiming more is corrupt (the mcap crate would allocate what it claims).
const MAX_CHUNK_BYTES: u64 = 1 << 28;

/// Why a chunk record's body (`body`) cannot be handed to the mcap crate, if
/// it cannot: the crate trusts the uncompressed size and the lengths of the
/// records inside a chunk and allocates what they claim, so a corrupt one
/// aborts the process (found by `ins-fuzz`, `fuzz/crashes/`). Each inner
/// record must lie inside the decompressed records.
fn chunk_problem(body: &[u8]) -> Option<String> {
    use std::io::Read;
    let u64_at =
        |at: usize| body.get(at..at + 8).and_then(|b| <[u8; 8]>::try_from(b).ok()).map(u64::from_le_bytes);
    let u32_at =
        |at: usize| body.get(at..at + 4).and_then(|b| <[u8; 4]>::try_from(b).ok()).map(u32::from_le_bytes);
    let Some(uncompressed) = u64_at(16) else { return Some("a chunk header is cut".into()) };
    let Some(comp_len) = u32_at(28) else { return Some("a chunk header is cut".into()) };
    let comp_end = 32 + comp_len as usize;
    let Some(compression) = body.get(32..comp_end) else { return Some("a chunk header is cut".into()) };
    let Some(records_len) = u64_at(comp_end) else { return Some("a chunk header is cut".into()) };
    let records = body.get(comp_end + 8..).unwrap_or_default();
    if records_len != records.len() as u64 {
        return Some(format!("a chunk claims {records_len} bytes of records but holds {}", records.len()));
    }
    if uncompressed > MAX_CHUNK_BYTES {
        return Some(format!("a chunk claims {uncompressed} bytes uncompressed"));
    }
    let mut plain = Vec::new();
    let read = match compression {
        b"" => {
            plain.extend_from_slice(records);
            Ok(0)
        }
        b"zstd" => zstd::stream::read::Decoder::new(records)
            .and_then(|d| d.take(uncompressed + 1).read_to_end(&mut plain)),
        b"lz4" => lz4::Decoder::new(records).and_then(|d| d.take(uncompressed + 1).read_to_end(&mut plain)),
        other => {
            return Some(format!("a chunk has the unknown compression {:?}", String::from_utf8_lossy(other)));
        }
    };
    if let Err(e) = read {
        return Some(format!("a chunk does not decompress ({e})"));
    }
    if plain.len() as u64 != uncompressed {
        return Some(format!("a chunk claims {uncompressed} bytes uncompressed but holds {}", plain.len()));
    }
    let mut pos = 0usize;
    while pos < plain.len() {
        let len =
            plain.get(pos + 1..pos + 9).and_then(|b| <[u8; 8]>::try_from(b).ok()).map(u64::from_le_bytes);
        match len {
            Some(len) if len <= (plain.len() - pos - 9) as u64 => pos += 9 + len as usize,
            _ => {
                return Some(format!(
                    "a record inside a chunk runs past the chunk's end (at {pos} of {})",
                    plain.len()
                ));
            }
        }
    }
    None
}

/// A flat JSON object as written by the logger, numbers kept as text so that
/// they parse exactly (`str::parse::<f64>` rounds correctly; serde_json's
/// default float parsing can be one ulp off, and a replay must reproduce the run).
#[derive(Debug, PartialEq)]
enum Json<'a> {
    Num(&'a str),
    Null,
    Bool(bool),
    Nums(Vec<&'a str>),
}

fn parse_flat(text: &str) -> Result<Vec<(&str, Json<'_>)>, String> {
    let b = text.as_bytes();
    let mut i = 0;
    let ws = |i: &mut usize| {
        while *i < b.len() && b[*i].is_ascii_whitespace() {
            *i += 1;
        }
    };
    let expect = |i: &mut usize, c: u8| -> Result<(), String> {
        ws(i);
        if b.get(*i) == Some(&c) {
            *i += 1;
            Ok(())
        } else {
            Err(format!("expected '{}' at byte {}", c as char, *i))
        }
    };
    let number = |i: &mut usize| -> Result<&str, String> {
        ws(i);
        let start = *i;
        while *i < b.len() && matches!(b[*i], b'0'..=b'9' | b'-' | b'+' | b'.' | b'e' | b'E') {
            *i += 1;
        }
        if start == *i { Err(format!("expected a number at byte {start}")) } else { Ok(&text[start..*i]) }
    };
    let mut out = Vec::new();
    expect(&mut i, b'{')?;
    ws(&mut i);
    if b.get(i) == Some(&b'}') {
        return Ok(out);
    }
    loop {
        expect(&mut i, b'"')?;
        let start = i;
        while i < b.len() && b[i] != b'"' && b[i] != b'\\' {
            i += 1;
        }
        let key = &text[start..i];
        expect(&mut i, b'"')?;
        expect(&mut i, b':')?;
        ws(&mut i);
        let value = match b.get(i) {
            Some(b'[') => {
                i += 1;
                let mut v = Vec::new();
                ws(&mut i);
                if b.get(i) == Some(&b']') {
                    i += 1;
                } else {
                    loop {
                        v.push(number(&mut i)?);
                        ws(&mut i);
                        match b.get(i) {
                            Some(b',') => i += 1,
                            Some(b']') => {
                                i += 1;
                                break;
                            }
                            _ => return Err(format!("expected ',' or ']' at byte {i}")),
                        }
                    }
                }
                Json::Nums(v)
            }
            Some(b'n') if text[i..].starts_with("null") => {
                i += 4;
                Json::Null
            }
            Some(b't') if text[i..].starts_with("true") => {
                i += 4;
                Json::Bool(true)
            }
            Some(b'f') if text[i..].starts_with("false") => {
                i += 5;
                Json::Bool(false)
            }
            _ => Json::Num(number(&mut i)?),
        };
        out.push((key, value));
        ws(&mut i);
        match b.get(i) {
            Some(b',') => i += 1,
            Some(b'}') => return Ok(out),
            _ => return Err(format!("expected ',' or '}}' at byte {i}")),
        }
    }
}

struct Fields<'a>(Vec<(&'a str, Json<'a>)>);

impl<'a> Fields<'a> {
    fn parse(data: &'a [u8]) -> Result<Self, String> {
        let text = std::str::from_utf8(data).map_err(|_| "not UTF-8".to_string())?;
        parse_flat(text).map(Fields)
    }
    fn get(&self, key: &str) -> Option<&Json<'a>> {
        self.0.iter().find(|(k, _)| *k == key).map(|(_, v)| v)
    }
    fn num<T: std::str::FromStr>(&self, key: &str) -> Result<T, String> {
        match self.get(key) {
            Some(Json::Num(t)) => t.parse().map_err(|_| format!("{key}: bad number {t:?}")),
            _ => Err(format!("{key}: missing or not a number")),
        }
    }
    fn opt_num<T: std::str::FromStr>(&self, key: &str) -> Result<Option<T>, String> {
        match self.get(key) {
            None | Some(Json::Null) => Ok(None),
            _ => self.num(key).map(Some),
        }
    }
    fn opt_bool(&self, key: &str) -> Result<Option<bool>, String> {
        match self.get(key) {
            None | Some(Json::Null) => Ok(None),
            Some(Json::Bool(b)) => Ok(Some(*b)),
            _ => Err(format!("{key}: not a boolean")),
        }
    }
    fn arr3<T: std::str::FromStr + Copy + Default>(&self, key: &str) -> Result<[T; 3], String> {
        match self.get(key) {
            Some(Json::Nums(v)) if v.len() == 3 => {
                let mut out = [T::default(); 3];
                for (o, t) in out.iter_mut().zip(v) {
                    *o = t.parse().map_err(|_| format!("{key}: bad number {t:?}"))?;
                }
                Ok(out)
            }
            _ => Err(format!("{key}: missing or not an array of 3 numbers")),
        }
    }
    fn opt_arr3<T: std::str::FromStr + Copy + Default>(&self, key: &str) -> Result<Option<[T; 3]>, String> {
        match self.get(key) {
            None | Some(Json::Null) => Ok(None),
            _ => self.arr3(key).map(Some),
        }
    }
}

impl RawMessage {
    /// Parse the JSON payload (numbers exactly).
    pub fn parse(data: &[u8]) -> Result<Self, String> {
        let f = Fields::parse(data)?;
        Ok(RawMessage {
            line: f.num("line")?,
            time_s: f.num("time_s")?,
            mag: f.arr3("mag")?,
            gyr: f.arr3("gyr")?,
            acc: f.arr3("acc")?,
            millis: f.opt_num("millis")?,
            button: f.opt_bool("button")?,
        })
    }
}

impl InputMessage {
    /// Parse the JSON payload (numbers exactly).
    pub fn parse(data: &[u8]) -> Result<Self, String> {
        let f = Fields::parse(data)?;
        Ok(InputMessage {
            line: f.num("line")?,
            time_s: f.num("time_s")?,
            gyr_dps: f.arr3("gyr_dps")?,
            acc_g: f.arr3("acc_g")?,
            mag_ut: f.opt_arr3("mag_ut")?,
            button: f.opt_bool("button")?,
        })
    }
}

/// The prefix of an MCAP file that the `mcap` readers can be handed safely:
/// the magic and the whole top-level records (the rest of a cut or corrupt
/// file is left out). Read it with `mcap::read::Options::IgnoreEndMagic`.
pub fn readable_prefix(bytes: &[u8]) -> &[u8] {
    &bytes[..whole_records(bytes).0.min(bytes.len())]
}

/// Where a file cut short stops being readable.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Truncation {
    /// Bytes of the magic and the whole records before the cut.
    pub readable_bytes: u64,
    /// Size of the file.
    pub file_bytes: u64,
    /// Why the rest is not readable.
    pub reason: String,
}

impl Truncation {
    /// Bytes after the last whole record (an unfinished record).
    pub fn cut_bytes(&self) -> u64 {
        self.file_bytes - self.readable_bytes
    }
}

/// `None` for a whole MCAP file (ending with the footer's magic); otherwise
/// where its readable prefix ends ([`readable_prefix`]).
pub fn truncation(bytes: &[u8]) -> Option<Truncation> {
    let (valid, why) = whole_records(bytes);
    why.map(|reason| Truncation { readable_bytes: valid as u64, file_bytes: bytes.len() as u64, reason })
}

/// Epoch times before this (2000-01-01T00:00:00Z, ns) are not taken as a
/// recording's start: files written before 2026-12 have log times from 0.
pub const EPOCH_2000_NS: u64 = 946_684_800_000_000_000;

/// The log time of the first input message (`/ins/raw` or `/ins/input`) of an
/// MCAP stream, if it is an epoch time (after 2000-01-01): the recording's own
/// start. Reads only as far as that message (the first chunk).
pub fn first_input_log_time<R: std::io::Read>(mut r: R) -> Option<u64> {
    use ::mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut reader = LinearReader::new_with_options(LinearReaderOptions::default().with_skip_end_magic(true));
    let mut inputs = std::collections::BTreeSet::new();
    while let Some(event) = reader.next_event() {
        match event.ok()? {
            LinearReadEvent::ReadRequest(n) => {
                let k = r.read(reader.insert(n)).ok()?;
                if k == 0 {
                    return None;
                }
                reader.notify_read(k);
            }
            LinearReadEvent::Record { data, opcode } => match ::mcap::parse_record(opcode, data).ok()? {
                ::mcap::records::Record::Channel(c) if c.topic == TOPIC_RAW || c.topic == TOPIC_INPUT => {
                    inputs.insert(c.id);
                }
                ::mcap::records::Record::Message { header, .. } if inputs.contains(&header.channel_id) => {
                    return (header.log_time >= EPOCH_2000_NS).then_some(header.log_time);
                }
                _ => {}
            },
        }
    }
    None
}

/// True when `bytes` start with the MCAP magic.
pub fn is_mcap(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

/// Read a whole MCAP file from memory; errors name the source `name`.
///
/// Messages are taken in file order. See the module documentation for which
/// channel is used and how a truncated file is handled.
pub fn read_mcap(bytes: &[u8], name: impl Into<String>, units: &Units) -> Result<Recording, ReadError> {
    let name = name.into();
    let mcap_error = |error: String| ReadError::Mcap { name: name.clone(), error };
    if !is_mcap(bytes) {
        return Err(mcap_error("not an MCAP file (the magic bytes are missing)".into()));
    }
    // The mcap reader trusts record lengths (a huge one overflows inside it):
    // hand it only the prefix of whole top-level records, as a cut file.
    let (valid, cut) = whole_records(bytes);
    let cut_bytes = bytes.len() - valid;
    let lost = if cut_bytes > 0 {
        format!("{cut_bytes} bytes of an unfinished record after byte {valid} of {} left out", bytes.len())
    } else {
        "no summary".to_string()
    };
    if valid == MAGIC.len() && cut.is_some() {
        return Err(mcap_error(cut.unwrap_or_default()));
    }
    let options = ::mcap::read::Options::IgnoreEndMagic.into();
    let stream = ::mcap::MessageStream::new_with_options(&bytes[..valid], options)
        .map_err(|e| mcap_error(e.to_string()))?;
    let mut raw = Vec::new();
    let mut input = Vec::new();
    let mut counts = RejectCounts::default();
    let mut rejected = Vec::new();
    let mut messages: u64 = 0;
    let mut stream_error = None;
    let mut reject = |counts: &mut RejectCounts, line: u64, reason: &'static str, message: String| {
        counts.add(reason);
        if rejected.len() < crate::reader::FIRST_REJECTIONS {
            rejected.push(Rejected { line, reason, message });
        }
    };
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                if messages == 0 && cut.is_none() {
                    return Err(mcap_error(e.to_string()));
                }
                stream_error = Some(e.to_string());
                break;
            }
        };
        messages += 1;
        match m.channel.topic.as_str() {
            TOPIC_RAW => match RawMessage::parse(&m.data) {
                Ok(r) if !r.time_s.is_finite() => reject(
                    &mut counts,
                    messages,
                    "not_a_number",
                    format!("{TOPIC_RAW}: the time is not a finite number"),
                ),
                Ok(r) => raw.push(r),
                Err(e) => reject(&mut counts, messages, "bad_message", format!("{TOPIC_RAW}: {e}")),
            },
            TOPIC_INPUT => match if m.channel.message_encoding == "cdr" {
                InputMessage::parse_cdr(&m.data)
            } else {
                InputMessage::parse(&m.data)
            } {
                // a value that is not a finite number is refused as the CSV
                // reader refuses it (the engine would count it non-finite)
                Ok(r) if !r.is_finite() => reject(
                    &mut counts,
                    messages,
                    "not_a_number",
                    format!("{TOPIC_INPUT}: a value is not a finite number"),
                ),
                Ok(r) => input.push(r),
                Err(e) => reject(&mut counts, messages, "bad_message", format!("{TOPIC_INPUT}: {e}")),
            },
            _ => {}
        }
    }
    match (cut, stream_error) {
        (None, None) => {}
        (Some(why), _) if messages == 0 => {
            return Err(mcap_error(format!(
                "{why}: {lost}, before the first complete chunk: no message to read (a run killed within its first second leaves none)"
            )));
        }
        (Some(why), e) => {
            let e = e.map(|e| format!(" ({e})")).unwrap_or_default();
            reject(
                &mut counts,
                messages + 1,
                "mcap_truncated",
                format!(
                    "{why}: {lost}; read {messages} messages{e}; `ins-cli mcap recover` rewrites it as a complete file"
                ),
            );
        }
        (None, Some(e)) => reject(
            &mut counts,
            messages + 1,
            "mcap_truncated",
            format!("the file is unreadable after message {messages} ({e}); the rest is ignored"),
        ),
    }
    let records: Vec<Record> = if !raw.is_empty() {
        raw.iter()
            .map(|r| {
                let rs = r.raw();
                Record {
                    line: r.line,
                    sample: units.to_sample(&rs, r.time_s),
                    raw: Some(rs),
                    marks: Default::default(),
                }
            })
            .collect()
    } else {
        input
            .iter()
            .map(|m| Record { line: m.line, sample: m.sample(), raw: None, marks: Default::default() })
            .collect()
    };
    if records.is_empty() {
        let detail = match rejected.first() {
            Some(r) => format!("; first problem: message {r}"),
            None => String::new(),
        };
        return Err(mcap_error(format!(
            "no {TOPIC_RAW} or {TOPIC_INPUT} sample in {messages} messages (is it a file written by ins-cli --mcap?){detail}"
        )));
    }
    Ok(Recording { source: name, format: Format::Mcap, records, rejected_counts: counts, rejected })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn garbage_is_a_clear_error() {
        let e = read_mcap(b"hello", "x.mcap", &Units::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "x.mcap: not a readable MCAP file: not an MCAP file (the magic bytes are missing)"
        );
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&[0xff; 40]);
        let e = read_mcap(&bytes, "y.mcap", &Units::default()).unwrap_err();
        assert!(e.to_string().starts_with("y.mcap: not a readable MCAP file: "), "{e}");
        assert_eq!(e.source_name(), "y.mcap");
    }

    /// Files of both generations read: `/ins/input` as JSON (before 2026-12)
    /// and as CDR (since), told apart by the channel's message encoding.
    #[test]
    fn json_and_cdr_input_channels_both_read() {
        let samples: Vec<InputMessage> = (0..5)
            .map(|k| InputMessage {
                line: k + 1,
                time_s: k as f64 / 3.0,
                gyr_dps: [0.1 * k as f64, -1.0 / 7.0, 2e-9],
                acc_g: [0.0, 0.0, 1.0 + 1e-15],
                mag_ut: (k % 2 == 0).then_some([20.0, -3.5, 40.25]),
                button: Some(k == 3),
            })
            .collect();
        for (schema, schema_encoding, schema_text, encoding) in [
            (SCHEMA_INPUT, "jsonschema", SCHEMA_INPUT_JSON, "json"),
            (SCHEMA_INPUT_CDR, "ros2msg", SCHEMA_INPUT_ROS2MSG, "cdr"),
        ] {
            let mut w = ::mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
            let sid = w.add_schema(schema, schema_encoding, schema_text.as_bytes()).unwrap();
            let ch = w.add_channel(sid, TOPIC_INPUT, encoding, &Default::default()).unwrap();
            let mut buf = Vec::new();
            for (k, m) in samples.iter().enumerate() {
                if encoding == "cdr" {
                    m.write_cdr(&mut buf);
                } else {
                    buf = serde_json::to_vec(m).unwrap();
                }
                let header = ::mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: k as u32,
                    log_time: k as u64,
                    publish_time: k as u64,
                };
                w.write_to_known_channel(&header, &buf).unwrap();
            }
            w.finish().unwrap();
            let bytes = w.into_inner().into_inner();
            let rec = read_mcap(&bytes, "x.mcap", &Units::default()).unwrap();
            let got: Vec<Sample> = rec.records.iter().map(|r| r.sample).collect();
            let want: Vec<Sample> = samples.iter().map(InputMessage::sample).collect();
            assert_eq!(got, want, "{encoding}");
            assert_eq!(rec.records[4].line, 5);
        }
    }

    #[test]
    fn messages_round_trip_through_json() {
        let raw = RawSample {
            mag: [1, -2, 3],
            gyr: [4, 5, -6],
            acc: [7, 8, 16384],
            millis: Some(99),
            button: None,
        };
        let m = RawMessage::new(3, 0.25, &raw);
        let back = RawMessage::parse(serde_json::to_string(&m).unwrap().as_bytes()).unwrap();
        assert_eq!(back, m);
        assert_eq!(back.raw(), raw);
        let s = Units::default().to_sample(&raw, 0.25);
        let i = InputMessage::new(3, &s);
        let back = InputMessage::parse(serde_json::to_string(&i).unwrap().as_bytes()).unwrap();
        assert_eq!(back.sample(), s);
        assert!(RawMessage::parse(b"{\"line\": 1}").unwrap_err().contains("time_s"));
        assert!(InputMessage::parse(b"not json").is_err());
        // CDR: exact, with and without magnetometer and button
        let mut buf = Vec::new();
        for (mag, button) in
            [(None, None), (Some([20.5, -1.0 / 3.0, 1e-300]), Some(true)), (None, Some(false))]
        {
            let i = InputMessage { mag_ut: mag, button, time_s: 1.0 / 7.0, ..i };
            i.write_cdr(&mut buf);
            assert_eq!(buf.len(), InputMessage::CDR_LEN);
            assert_eq!(InputMessage::parse_cdr(&buf).unwrap(), i);
        }
        assert!(InputMessage::parse_cdr(&buf[..50]).unwrap_err().contains("50 bytes"));
        buf[4 + 96] = 7;
        assert!(InputMessage::parse_cdr(&buf).unwrap_err().contains("button"));
        assert_eq!(parse_flat(" { } ").unwrap(), vec![]);
        for schema in [SCHEMA_RAW_JSON, SCHEMA_INPUT_JSON] {
            let v: serde_json::Value = serde_json::from_str(schema).unwrap();
            assert_eq!(v["type"], "object");
        }
    }
}
