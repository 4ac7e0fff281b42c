//! The MCAP logger: every input sample and every engine output as MCAP
//! messages (channels, schemas and units: docs/mcap.md).
//!
//! Chunked (at most [`McapOptions::chunk_size`] uncompressed bytes per
//! chunk), zstd-compressed, with message and chunk indexes and a summary with
//! statistics. Every [`McapOptions::flush_interval`] of wall time the open
//! chunk is closed and the file flushed, so a process killed mid-run leaves a
//! file whose completed chunks a linear reader can still read (it has no
//! summary and no end magic, so indexed readers refuse it; `ins-cli replay`
//! reads what it can).
//!
//! Message times: `log_time` and `publish_time` are the sample's sensor time
//! in nanoseconds (negative times clamp to 0); the CDR headers and the
//! Foxglove timestamps carry the same time.

use super::SinkMeta;
use super::cdr;
use ::mcap::records::MessageHeader;
use ins_core::Output;
use ins_serial::Record;
use ins_serial::mcap::{
    InputMessage, RawMessage, SCHEMA_INPUT, SCHEMA_INPUT_JSON, SCHEMA_RAW, SCHEMA_RAW_JSON, TOPIC_INPUT,
    TOPIC_RAW,
};
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;
use std::time::{Duration, Instant};

/// Frame id of the navigation frame (East-North-Up) in poses and transforms.
pub const FRAME_ENU: &str = "enu";
/// Frame id of the IMU body.
pub const FRAME_IMU: &str = "imu";

/// Topic: calibrated IMU, `sensor_msgs/msg/Imu` (CDR).
pub const TOPIC_IMU: &str = "/imu";
/// Topic: calibrated magnetometer, `sensor_msgs/msg/MagneticField` (CDR).
pub const TOPIC_MAG: &str = "/imu/mag";
/// Topic: calibrated sensor data in the engine's units, `ins.Calibrated` (JSON).
pub const TOPIC_CALIBRATED: &str = "/ins/calibrated";
/// Topic: attitude quaternion and Euler angles, `ins.Attitude` (JSON).
pub const TOPIC_ATTITUDE: &str = "/ins/attitude";
/// Topic: ENU velocity, `ins.Velocity` (JSON).
pub const TOPIC_VELOCITY: &str = "/ins/velocity";
/// Topic: ENU position, `ins.Position` (JSON).
pub const TOPIC_POSITION: &str = "/ins/position";
/// Topic: ENU linear acceleration before and after the KF, `ins.Acceleration` (JSON).
pub const TOPIC_ACCELERATION: &str = "/ins/acceleration";
/// Topic: motion state, network output, SillyStatus, `ins.MotionState` (JSON).
pub const TOPIC_STATE: &str = "/ins/state";
/// Topic: pose of the IMU in the ENU frame, `foxglove.PoseInFrame` (JSON).
pub const TOPIC_POSE: &str = "/ins/pose";
/// Topic: transform ENU → IMU, `foxglove.FrameTransform` (JSON).
pub const TOPIC_TF: &str = "/tf";

/// Every topic the logger may write, in the order of docs/mcap.md.
pub const TOPICS: [&str; 12] = [
    TOPIC_RAW,
    TOPIC_INPUT,
    TOPIC_IMU,
    TOPIC_MAG,
    TOPIC_CALIBRATED,
    TOPIC_ATTITUDE,
    TOPIC_VELOCITY,
    TOPIC_POSITION,
    TOPIC_ACCELERATION,
    TOPIC_STATE,
    TOPIC_POSE,
    TOPIC_TF,
];

/// JSON schemas of the `ins.*` output messages (name, schema text).
pub const JSON_SCHEMAS: [(&str, &str); 6] = [
    ("ins.Calibrated", SCHEMA_CALIBRATED),
    ("ins.Attitude", SCHEMA_ATTITUDE),
    ("ins.Velocity", SCHEMA_VELOCITY),
    ("ins.Position", SCHEMA_POSITION),
    ("ins.Acceleration", SCHEMA_ACCELERATION),
    ("ins.MotionState", SCHEMA_STATE),
];

macro_rules! vec3_prop {
    ($name:literal, $desc:literal) => {
        concat!(
            "\"",
            $name,
            "\": {\"type\": \"array\", \"items\": {\"type\": \"number\"}, \"minItems\": 3, \"maxItems\": 3, \"description\": \"",
            $desc,
            "\"}"
        )
    };
}

const SCHEMA_CALIBRATED: &str = concat!(
    r#"{"title": "ins.Calibrated", "description": "Calibrated sensor data, body frame (after alignment, min/max calibration, gyro bias removal and filtering)", "type": "object", "properties": {"index": {"type": "integer", "description": "0-based input sample index"}, "time_s": {"type": "number", "description": "sensor time, s"}, "#,
    vec3_prop!("gyr_dps", "angular rate, deg/s"),
    ", ",
    vec3_prop!("acc_g", "specific force, g"),
    r#", "mag_ut": {"type": ["array", "null"], "items": {"type": "number"}, "description": "magnetic field, uT"}}, "required": ["index", "time_s", "gyr_dps", "acc_g"]}"#
);

const SCHEMA_ATTITUDE: &str = concat!(
    r#"{"title": "ins.Attitude", "description": "Attitude: the quaternion rotates body-frame vectors into ENU; Euler angles ZYX about the navigation axes", "type": "object", "properties": {"index": {"type": "integer"}, "time_s": {"type": "number", "description": "sensor time, s"}, "quaternion_wxyz": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4}, "#,
    vec3_prop!("euler_deg", "roll, pitch, yaw, deg"),
    r#", "heading_deg": {"type": "number", "description": "compass heading of the body x axis, deg clockwise from north, 0..360"}, "mag_heading_used": {"type": "boolean", "description": "the heading of this sample came from the magnetometer"}}, "required": ["index", "time_s", "quaternion_wxyz", "euler_deg", "heading_deg"]}"#
);

const SCHEMA_VELOCITY: &str = concat!(
    r#"{"title": "ins.Velocity", "description": "Velocity in the navigation frame", "type": "object", "properties": {"index": {"type": "integer"}, "time_s": {"type": "number", "description": "sensor time, s"}, "#,
    vec3_prop!("enu_mps", "east, north, up, m/s"),
    r#"}, "required": ["index", "time_s", "enu_mps"]}"#
);

const SCHEMA_POSITION: &str = concat!(
    r#"{"title": "ins.Position", "description": "Position in the navigation frame, from the start", "type": "object", "properties": {"index": {"type": "integer"}, "time_s": {"type": "number", "description": "sensor time, s"}, "#,
    vec3_prop!("enu_m", "east, north, up, m"),
    r#"}, "required": ["index", "time_s", "enu_m"]}"#
);

const SCHEMA_ACCELERATION: &str = concat!(
    r#"{"title": "ins.Acceleration", "description": "Linear acceleration in ENU, gravity removed", "type": "object", "properties": {"index": {"type": "integer"}, "time_s": {"type": "number", "description": "sensor time, s"}, "#,
    vec3_prop!("enu_mps2", "before the KF, east, north, up, m/s^2"),
    ", ",
    vec3_prop!("enu_kf_mps2", "after the KF and the zero-velocity update (integrated), m/s^2"),
    r#"}, "required": ["index", "time_s", "enu_mps2", "enu_kf_mps2"]}"#
);

const SCHEMA_STATE: &str = r#"{"title": "ins.MotionState", "description": "Motion state of Table 7.1 and the detectors behind it", "type": "object", "properties": {"index": {"type": "integer"}, "time_s": {"type": "number", "description": "sensor time, s"}, "still": {"type": "boolean", "description": "final state used by the navigation"}, "sillystatus_still": {"type": "boolean", "description": "SillyStatus decision"}, "network_raw": {"type": ["number", "null"], "description": "raw network output (null without a network)"}, "network_filtered": {"type": ["number", "null"], "description": "network output after the scalar LKF"}, "calibrating": {"type": "boolean", "description": "start-up calibration still collecting"}, "mag_heading_used": {"type": "boolean"}}, "required": ["index", "time_s", "still", "sillystatus_still", "calibrating"]}"#;

/// `foxglove.PoseInFrame` JSON schema (Foxglove's published schema, abridged descriptions).
pub const SCHEMA_POSE_IN_FRAME: &str = r#"{"title": "foxglove.PoseInFrame", "description": "A timestamped pose for an object or reference frame in 3D space", "type": "object", "properties": {"timestamp": {"type": "object", "title": "time", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}, "frame_id": {"type": "string"}, "pose": {"title": "foxglove.Pose", "type": "object", "properties": {"position": {"title": "foxglove.Vector3", "type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}}, "orientation": {"title": "foxglove.Quaternion", "type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}}}}}}"#;

/// `foxglove.FrameTransform` JSON schema.
pub const SCHEMA_FRAME_TRANSFORM: &str = r#"{"title": "foxglove.FrameTransform", "description": "A transform between two reference frames in 3D space", "type": "object", "properties": {"timestamp": {"type": "object", "title": "time", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}, "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"}, "translation": {"title": "foxglove.Vector3", "type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}}, "rotation": {"title": "foxglove.Quaternion", "type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}}}}"#;

/// Options of the logger.
#[derive(Debug, Clone)]
pub struct McapOptions {
    /// Uncompressed bytes after which a chunk is closed.
    pub chunk_size: u64,
    /// Wall time after which the open chunk is closed and the file flushed.
    pub flush_interval: Duration,
    /// zstd level.
    pub zstd_level: u32,
}

impl Default for McapOptions {
    fn default() -> Self {
        McapOptions { chunk_size: 1 << 20, flush_interval: Duration::from_secs(1), zstd_level: 1 }
    }
}

/// Counts of a finished MCAP file.
#[derive(Debug, Clone, Default, Serialize)]
pub struct McapStats {
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// Messages in all.
    pub total_messages: u64,
    /// Explicit flushes (chunk closed and file flushed on the wall-clock interval).
    pub flushes: u64,
    /// File size, bytes (0 when not written to a file).
    pub bytes: u64,
}

#[derive(Serialize)]
struct Time {
    sec: u64,
    nsec: u32,
}

#[derive(Serialize)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Xyzw {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Serialize)]
struct Pose {
    position: Xyz,
    orientation: Xyzw,
}

#[derive(Serialize)]
struct PoseInFrame<'a> {
    timestamp: Time,
    frame_id: &'a str,
    pose: Pose,
}

#[derive(Serialize)]
struct FrameTransform<'a> {
    timestamp: Time,
    parent_frame_id: &'a str,
    child_frame_id: &'a str,
    translation: Xyz,
    rotation: Xyzw,
}

#[derive(Serialize)]
struct Calibrated {
    index: u64,
    time_s: f64,
    gyr_dps: [f64; 3],
    acc_g: [f64; 3],
    mag_ut: Option<[f64; 3]>,
}

#[derive(Serialize)]
struct Attitude {
    index: u64,
    time_s: f64,
    quaternion_wxyz: [f64; 4],
    euler_deg: [f64; 3],
    heading_deg: f64,
    mag_heading_used: bool,
}

#[derive(Serialize)]
struct Velocity {
    index: u64,
    time_s: f64,
    enu_mps: [f64; 3],
}

#[derive(Serialize)]
struct Position {
    index: u64,
    time_s: f64,
    enu_m: [f64; 3],
}

#[derive(Serialize)]
struct Acceleration {
    index: u64,
    time_s: f64,
    enu_mps2: [f64; 3],
    enu_kf_mps2: [f64; 3],
}

#[derive(Serialize)]
struct MotionState {
    index: u64,
    time_s: f64,
    still: bool,
    sillystatus_still: bool,
    network_raw: Option<f64>,
    network_filtered: Option<f64>,
    calibrating: bool,
    mag_heading_used: bool,
}

/// Compass heading of the body x axis, degrees clockwise from north, 0..360.
pub fn heading_deg(o: &Output) -> f64 {
    let x = o.attitude * Vector3::x();
    // ENU: east = x, north = y; clockwise from north
    let h = x.x.atan2(x.y).to_degrees();
    if h < 0.0 { h + 360.0 } else { h }
}

fn nanos(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 { (t * 1e9).round() as u64 } else { 0 }
}

fn fox_time(t: f64) -> Time {
    let ns = nanos(t);
    Time { sec: ns / 1_000_000_000, nsec: (ns % 1_000_000_000) as u32 }
}

#[derive(Debug, Clone, Copy)]
enum Ch {
    Raw,
    Input,
    Imu,
    Mag,
    Calibrated,
    Attitude,
    Velocity,
    Position,
    Acceleration,
    State,
    Pose,
    Tf,
}

impl Ch {
    const ALL: [Ch; 12] = [
        Ch::Raw,
        Ch::Input,
        Ch::Imu,
        Ch::Mag,
        Ch::Calibrated,
        Ch::Attitude,
        Ch::Velocity,
        Ch::Position,
        Ch::Acceleration,
        Ch::State,
        Ch::Pose,
        Ch::Tf,
    ];

    /// (topic, schema name, schema encoding, schema text, message encoding)
    fn spec(self) -> (&'static str, &'static str, &'static str, &'static str, &'static str) {
        match self {
            Ch::Raw => (TOPIC_RAW, SCHEMA_RAW, "jsonschema", SCHEMA_RAW_JSON, "json"),
            Ch::Input => (TOPIC_INPUT, SCHEMA_INPUT, "jsonschema", SCHEMA_INPUT_JSON, "json"),
            Ch::Imu => (TOPIC_IMU, "sensor_msgs/msg/Imu", "ros2msg", cdr::IMU_SCHEMA, "cdr"),
            Ch::Mag => {
                (TOPIC_MAG, "sensor_msgs/msg/MagneticField", "ros2msg", cdr::MAGNETIC_FIELD_SCHEMA, "cdr")
            }
            Ch::Calibrated => (TOPIC_CALIBRATED, "ins.Calibrated", "jsonschema", SCHEMA_CALIBRATED, "json"),
            Ch::Attitude => (TOPIC_ATTITUDE, "ins.Attitude", "jsonschema", SCHEMA_ATTITUDE, "json"),
            Ch::Velocity => (TOPIC_VELOCITY, "ins.Velocity", "jsonschema", SCHEMA_VELOCITY, "json"),
            Ch::Position => (TOPIC_POSITION, "ins.Position", "jsonschema", SCHEMA_POSITION, "json"),
            Ch::Acceleration => {
                (TOPIC_ACCELERATION, "ins.Acceleration", "jsonschema", SCHEMA_ACCELERATION, "json")
            }
            Ch::State => (TOPIC_STATE, "ins.MotionState", "jsonschema", SCHEMA_STATE, "json"),
            Ch::Pose => (TOPIC_POSE, "foxglove.PoseInFrame", "jsonschema", SCHEMA_POSE_IN_FRAME, "json"),
            Ch::Tf => (TOPIC_TF, "foxglove.FrameTransform", "jsonschema", SCHEMA_FRAME_TRANSFORM, "json"),
        }
    }
}

/// Error of the MCAP logger.
#[derive(Debug, thiserror::Error)]
pub enum McapSinkError {
    /// Creating the file failed.
    #[error("cannot create {path}: {error}")]
    Create {
        /// The path.
        path: String,
        /// The error.
        #[source]
        error: std::io::Error,
    },
    /// Writing failed.
    #[error("MCAP write failed: {0}")]
    Mcap(#[from] ::mcap::McapError),
    /// A message could not be serialised.
    #[error("MCAP message encoding failed: {0}")]
    Json(#[from] serde_json::Error),
}

/// The MCAP logger over any `Write + Seek` (a file: [`McapLogger::create`]).
pub struct McapLogger<W: Write + Seek> {
    writer: ::mcap::Writer<W>,
    /// Channel ids, created on first use (a CSV input has no raw channel).
    ids: [Option<u16>; 12],
    counts: [u64; 12],
    sequence: u32,
    buf: Vec<u8>,
    json: Vec<u8>,
    options: McapOptions,
    last_flush: Instant,
    flushes: u64,
}

impl McapLogger<BufWriter<File>> {
    /// Create `path` and start the file.
    pub fn create(path: &Path, meta: &SinkMeta, options: McapOptions) -> Result<Self, McapSinkError> {
        let file = File::create(path)
            .map_err(|error| McapSinkError::Create { path: path.display().to_string(), error })?;
        McapLogger::new(BufWriter::with_capacity(256 * 1024, file), meta, options)
    }
}

impl<W: Write + Seek> McapLogger<W> {
    /// Start an MCAP stream on `w`: header, and a metadata record `ins` with
    /// `meta`.
    pub fn new(w: W, meta: &SinkMeta, options: McapOptions) -> Result<Self, McapSinkError> {
        let mut writer = ::mcap::WriteOptions::new()
            .compression(Some(::mcap::Compression::Zstd))
            .compression_level(options.zstd_level)
            // single-threaded zstd: worker threads (the crate's default, one
            // per core) compete with the engine and lock a mutex per message
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size))
            .profile("")
            .library(concat!("ins-cli ", env!("CARGO_PKG_VERSION"), " (mcap crate)"))
            .create(w)?;
        let mut md = BTreeMap::new();
        md.insert("source".to_string(), meta.source.clone());
        md.insert("format".to_string(), meta.format.clone());
        md.insert("mode".to_string(), meta.mode.clone());
        md.insert("ins_version".to_string(), env!("CARGO_PKG_VERSION").to_string());
        writer.write_metadata(&::mcap::records::Metadata { name: "ins".into(), metadata: md })?;
        Ok(McapLogger {
            writer,
            ids: [None; 12],
            counts: [0; 12],
            sequence: 0,
            buf: Vec::with_capacity(512),
            json: Vec::with_capacity(512),
            options,
            last_flush: Instant::now(),
            flushes: 0,
        })
    }

    fn id(&mut self, ch: Ch) -> Result<u16, McapSinkError> {
        if let Some(id) = self.ids[ch as usize] {
            return Ok(id);
        }
        let (topic, schema, schema_enc, schema_text, msg_enc) = ch.spec();
        let sid = self.writer.add_schema(schema, schema_enc, schema_text.as_bytes())?;
        let id = self.writer.add_channel(sid, topic, msg_enc, &BTreeMap::new())?;
        self.ids[ch as usize] = Some(id);
        Ok(id)
    }

    fn put(&mut self, ch: Ch, time_s: f64, data_is_json: bool) -> Result<(), McapSinkError> {
        let channel_id = self.id(ch)?;
        let t = nanos(time_s);
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader { channel_id, sequence: self.sequence, log_time: t, publish_time: t };
        let data = if data_is_json { &self.json } else { &self.buf };
        self.writer.write_to_known_channel(&header, data)?;
        self.counts[ch as usize] += 1;
        Ok(())
    }

    fn json<T: Serialize>(&mut self, ch: Ch, time_s: f64, v: &T) -> Result<(), McapSinkError> {
        self.json.clear();
        serde_json::to_writer(&mut self.json, v)?;
        self.put(ch, time_s, true)
    }

    /// Log one input record: `/ins/input`, and `/ins/raw` when it carries an Arduino line.
    pub fn write_input(&mut self, r: &Record) -> Result<(), McapSinkError> {
        let t = r.sample.time_s;
        if let Some(raw) = &r.raw {
            self.json(Ch::Raw, t, &RawMessage::new(r.line, t, raw))?;
        }
        self.json(Ch::Input, t, &InputMessage::new(r.line, &r.sample))?;
        self.maybe_flush()
    }

    /// Log one engine output on every output channel.
    pub fn write(&mut self, o: &Output) -> Result<(), McapSinkError> {
        let t = o.time_s;
        let stamp = cdr::Stamp::from_secs(t);
        let q = o.attitude;
        let imu = cdr::Imu {
            stamp,
            frame_id: FRAME_IMU.into(),
            orientation: [q.i, q.j, q.k, q.w],
            angular_velocity: (o.gyr_dps * std::f64::consts::PI / 180.0).into(),
            linear_acceleration: (o.acc_g * ins_core::STANDARD_GRAVITY).into(),
        };
        cdr::encode_imu(&imu, &mut self.buf);
        self.put(Ch::Imu, t, false)?;
        if let Some(m) = o.mag_ut {
            let mf =
                cdr::MagneticField { stamp, frame_id: FRAME_IMU.into(), magnetic_field: (m * 1e-6).into() };
            cdr::encode_magnetic_field(&mf, &mut self.buf);
            self.put(Ch::Mag, t, false)?;
        }
        let index = o.index;
        self.json(
            Ch::Calibrated,
            t,
            &Calibrated {
                index,
                time_s: t,
                gyr_dps: o.gyr_dps.into(),
                acc_g: o.acc_g.into(),
                mag_ut: o.mag_ut.map(Into::into),
            },
        )?;
        self.json(
            Ch::Attitude,
            t,
            &Attitude {
                index,
                time_s: t,
                quaternion_wxyz: [q.w, q.i, q.j, q.k],
                euler_deg: o.euler_deg().into(),
                heading_deg: heading_deg(o),
                mag_heading_used: o.mag_heading_used,
            },
        )?;
        self.json(Ch::Velocity, t, &Velocity { index, time_s: t, enu_mps: o.velocity_mps.into() })?;
        self.json(Ch::Position, t, &Position { index, time_s: t, enu_m: o.position_m.into() })?;
        self.json(
            Ch::Acceleration,
            t,
            &Acceleration {
                index,
                time_s: t,
                enu_mps2: o.acc_nav_mps2.into(),
                enu_kf_mps2: o.acc_nav_filtered_mps2.into(),
            },
        )?;
        self.json(
            Ch::State,
            t,
            &MotionState {
                index,
                time_s: t,
                still: o.still,
                sillystatus_still: o.silly_still,
                network_raw: o.nn_raw,
                network_filtered: o.nn_filtered,
                calibrating: o.calibrating,
                mag_heading_used: o.mag_heading_used,
            },
        )?;
        let p = o.position_m;
        let pos = || Xyz { x: p.x, y: p.y, z: p.z };
        let rot = || Xyzw { x: q.i, y: q.j, z: q.k, w: q.w };
        self.json(
            Ch::Pose,
            t,
            &PoseInFrame {
                timestamp: fox_time(t),
                frame_id: FRAME_ENU,
                pose: Pose { position: pos(), orientation: rot() },
            },
        )?;
        self.json(
            Ch::Tf,
            t,
            &FrameTransform {
                timestamp: fox_time(t),
                parent_frame_id: FRAME_ENU,
                child_frame_id: FRAME_IMU,
                translation: pos(),
                rotation: rot(),
            },
        )?;
        self.maybe_flush()
    }

    /// [`Self::flush`] if the flush interval has passed since the last one.
    pub fn maybe_flush(&mut self) -> Result<(), McapSinkError> {
        if self.last_flush.elapsed() >= self.options.flush_interval {
            self.flush()?;
        }
        Ok(())
    }

    /// Close the open chunk and flush the underlying writer: everything so far
    /// is readable even if the process dies next.
    pub fn flush(&mut self) -> Result<(), McapSinkError> {
        self.writer.flush()?;
        self.last_flush = Instant::now();
        self.flushes += 1;
        Ok(())
    }

    /// Write the summary (channels, statistics, chunk indexes) and the footer;
    /// returns the counts and the writer.
    pub fn finish(mut self) -> Result<(McapStats, W), McapSinkError> {
        self.writer.finish()?;
        let mut stats = McapStats { flushes: self.flushes, ..Default::default() };
        for ch in Ch::ALL {
            if self.ids[ch as usize].is_some() {
                stats.messages.insert(ch.spec().0.to_string(), self.counts[ch as usize]);
                stats.total_messages += self.counts[ch as usize];
            }
        }
        let mut w = self.writer.into_inner();
        w.flush().map_err(::mcap::McapError::Io)?;
        Ok((stats, w))
    }
}

/// [`McapLogger`] on a file, as a [`FrameSink`] for the background runner.
pub struct McapFileSink {
    logger: McapLogger<BufWriter<File>>,
    path: std::path::PathBuf,
}

impl McapFileSink {
    /// Create the file.
    pub fn create(path: &Path, meta: &SinkMeta, options: McapOptions) -> Result<Self, McapSinkError> {
        Ok(McapFileSink { logger: McapLogger::create(path, meta, options)?, path: path.to_path_buf() })
    }
}

impl McapFileSink {
    /// The logger.
    pub fn logger_mut(&mut self) -> &mut McapLogger<BufWriter<File>> {
        &mut self.logger
    }

    /// Finish the file; the stats include its size.
    pub fn close(self) -> Result<McapStats, McapSinkError> {
        let (mut stats, w) = self.logger.finish()?;
        drop(w);
        stats.bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
        Ok(stats)
    }
}
