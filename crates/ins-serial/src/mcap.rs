//! MCAP recordings as input: the samples `ins-cli replay --mcap` logged.
//!
//! An MCAP file written by `ins` (docs/mcap.md) carries the input twice:
//! - [`TOPIC_RAW`] (`ins.RawSample`, JSON): the Arduino line in sensor LSB, its
//!   `millis` and button, and the time the reader gave it; present when the
//!   input was Arduino lines;
//! - [`TOPIC_INPUT`] (`ins.InputSample`, JSON): the sample in physical units as
//!   the engine received it; always present.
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

/// JSON schema of [`InputMessage`].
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
    let stream = ::mcap::MessageStream::new(bytes).map_err(|e| mcap_error(e.to_string()))?;
    let mut raw = Vec::new();
    let mut input = Vec::new();
    let mut counts = RejectCounts::default();
    let mut rejected = Vec::new();
    let mut messages: u64 = 0;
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
                if messages == 0 {
                    return Err(mcap_error(e.to_string()));
                }
                reject(
                    &mut counts,
                    messages + 1,
                    "mcap_truncated",
                    format!("the file is unreadable after message {messages} ({e}); the rest is ignored"),
                );
                break;
            }
        };
        messages += 1;
        match m.channel.topic.as_str() {
            TOPIC_RAW => match serde_json::from_slice::<RawMessage>(&m.data) {
                Ok(r) => raw.push(r),
                Err(e) => reject(&mut counts, messages, "bad_message", format!("{TOPIC_RAW}: {e}")),
            },
            TOPIC_INPUT => match serde_json::from_slice::<InputMessage>(&m.data) {
                Ok(r) => input.push(r),
                Err(e) => reject(&mut counts, messages, "bad_message", format!("{TOPIC_INPUT}: {e}")),
            },
            _ => {}
        }
    }
    let records: Vec<Record> = if !raw.is_empty() {
        raw.iter()
            .map(|r| {
                let rs = r.raw();
                Record { line: r.line, sample: units.to_sample(&rs, r.time_s), raw: Some(rs) }
            })
            .collect()
    } else {
        input.iter().map(|m| Record { line: m.line, sample: m.sample(), raw: None }).collect()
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
        let back: RawMessage = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
        assert_eq!(back.raw(), raw);
        let s = Units::default().to_sample(&raw, 0.25);
        let i = InputMessage::new(3, &s);
        let back: InputMessage = serde_json::from_str(&serde_json::to_string(&i).unwrap()).unwrap();
        assert_eq!(back.sample(), s);
        for schema in [SCHEMA_RAW_JSON, SCHEMA_INPUT_JSON] {
            let v: serde_json::Value = serde_json::from_str(schema).unwrap();
            assert_eq!(v["type"], "object");
        }
    }
}
