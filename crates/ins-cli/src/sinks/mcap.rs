//! The MCAP logger: every input sample and every engine output as MCAP
//! messages (channels, schemas and units: docs/mcap.md).
//!
//! Written with the `mcap` crate: chunked (at most [`McapOptions::chunk_size`]
//! uncompressed bytes per chunk), lz4-compressed ([`Compression`]), with
//! message and chunk indexes and a summary with statistics. Every
//! [`McapOptions::flush_interval`] of wall time the open chunk is closed and
//! the file flushed, so a process killed mid-run leaves a file whose completed
//! chunks a linear reader can still read (it has no summary and no end magic,
//! so indexed readers refuse it; `ins-cli replay` reads what it can).
//!
//! Two halves: an `Encoder` turns inputs and outputs into payloads (JSON
//! written by hand, [`super::json`]; CDR, [`super::cdr`] and
//! `ins_serial::mcap::InputMessage::write_cdr`), a channel writer
//! hands them to the crate. [`McapLogger`] runs both on the caller's thread;
//! [`McapFileSink`] (what `replay` and `live` use) runs the writer on a thread
//! of its own.
//!
//! Message times: `log_time` and `publish_time` are the sample's sensor time
//! in nanoseconds (negative times clamp to 0); the CDR headers and the
//! Foxglove timestamps carry the same time.

use super::cdr;
use super::json::{Num, Obj};
use super::{RateLimiter, SinkMeta};
use ::mcap::records::MessageHeader;
use ins_core::Output;
use ins_serial::Record;
use ins_serial::mcap::{
    InputMessage, SCHEMA_INPUT_CDR, SCHEMA_INPUT_ROS2MSG, SCHEMA_RAW, SCHEMA_RAW_JSON, TOPIC_INPUT, TOPIC_RAW,
};
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Frame id of the navigation frame (East-North-Up) in poses and transforms.
pub const FRAME_ENU: &str = "enu";
/// Frame id of the IMU body.
pub const FRAME_IMU: &str = "imu";

/// Topic: calibrated IMU, `sensor_msgs/msg/Imu` (CDR).
pub const TOPIC_IMU: &str = "/imu";
/// Topic: calibrated magnetometer, `sensor_msgs/msg/MagneticField` (CDR).
pub const TOPIC_MAG: &str = "/imu/mag";
/// Topic: attitude quaternion, Euler angles and heading, `ins.Attitude` (JSON).
pub const TOPIC_ATTITUDE: &str = "/ins/attitude";
/// Topic: ENU position, velocity and linear acceleration before and after the
/// KF, `ins.Navigation` (JSON).
pub const TOPIC_NAVIGATION: &str = "/ins/navigation";
/// Topic: motion state, network output, SillyStatus, `ins.MotionState` (JSON).
pub const TOPIC_STATE: &str = "/ins/state";
/// Topic: pose of the IMU in the ENU frame, `foxglove.PoseInFrame` (JSON).
pub const TOPIC_POSE: &str = "/ins/pose";
/// Topic: transform ENU → IMU, `foxglove.FrameTransform` (JSON).
pub const TOPIC_TF: &str = "/tf";
/// Topic: one message per step event of the dead reckoning, `ins.Step` (JSON).
pub const TOPIC_STEP: &str = "/ins/step";

/// Every topic the logger may write, in the order of docs/mcap.md.
pub const TOPICS: [&str; 10] = [
    TOPIC_RAW,
    TOPIC_INPUT,
    TOPIC_IMU,
    TOPIC_MAG,
    TOPIC_ATTITUDE,
    TOPIC_NAVIGATION,
    TOPIC_STATE,
    TOPIC_POSE,
    TOPIC_TF,
    TOPIC_STEP,
];

/// JSON schemas of the `ins.*` output messages (name, schema text).
pub const JSON_SCHEMAS: [(&str, &str); 4] = [
    ("ins.Attitude", SCHEMA_ATTITUDE),
    ("ins.Navigation", SCHEMA_NAVIGATION),
    ("ins.MotionState", SCHEMA_STATE),
    ("ins.Step", SCHEMA_STEP),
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

const SCHEMA_ATTITUDE: &str = concat!(
    r#"{"title": "ins.Attitude", "description": "Attitude: the quaternion rotates body-frame vectors into ENU; Euler angles ZYX about the navigation axes. Numbers in single precision", "type": "object", "properties": {"index": {"type": "integer", "description": "0-based input sample index"}, "time_s": {"type": "number", "description": "sensor time, s"}, "quaternion_wxyz": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4}, "#,
    vec3_prop!("euler_deg", "roll, pitch, yaw, deg"),
    r#", "heading_deg": {"type": "number", "description": "compass heading of the body x axis, deg clockwise from north, 0..360"}, "mag_heading_used": {"type": "boolean", "description": "the heading of this sample came from the magnetometer"}}, "required": ["index", "time_s", "quaternion_wxyz", "euler_deg", "heading_deg", "mag_heading_used"]}"#
);

const SCHEMA_NAVIGATION: &str = concat!(
    r#"{"title": "ins.Navigation", "description": "Position, velocity and linear acceleration (gravity removed) in the navigation frame, east-north-up. Numbers in single precision", "type": "object", "properties": {"index": {"type": "integer", "description": "0-based input sample index"}, "time_s": {"type": "number", "description": "sensor time, s"}, "#,
    vec3_prop!("position_enu_m", "position from the start: east, north, up, m"),
    ", ",
    vec3_prop!("velocity_enu_mps", "velocity: east, north, up, m/s"),
    ", ",
    vec3_prop!("acc_enu_mps2", "linear acceleration before the KF: east, north, up, m/s^2"),
    ", ",
    vec3_prop!(
        "acc_enu_kf_mps2",
        "linear acceleration after the KF and the zero-velocity update (what is integrated): east, north, up, m/s^2"
    ),
    r#"}, "required": ["index", "time_s", "position_enu_m", "velocity_enu_mps", "acc_enu_mps2", "acc_enu_kf_mps2"]}"#
);

const SCHEMA_STATE: &str = r#"{"title": "ins.MotionState", "description": "Motion state of Table 7.1 and the detectors behind it", "type": "object", "properties": {"index": {"type": "integer", "description": "0-based input sample index"}, "time_s": {"type": "number", "description": "sensor time, s"}, "still": {"type": "boolean", "description": "final state used by the navigation"}, "sillystatus_still": {"type": "boolean", "description": "SillyStatus decision"}, "network_raw": {"type": ["number", "null"], "description": "raw network output (null without a network), single precision"}, "network_filtered": {"type": ["number", "null"], "description": "network output after the scalar LKF, single precision"}, "calibrating": {"type": "boolean", "description": "start-up calibration still collecting"}, "mag_heading_used": {"type": "boolean"}}, "required": ["index", "time_s", "still", "sillystatus_still", "network_raw", "network_filtered", "calibrating", "mag_heading_used"]}"#;

const SCHEMA_STEP: &str = concat!(
    r#"{"title": "ins.Step", "description": "A step event of the pedestrian dead reckoning (docs/handheld.md): the step taken into the position at this sample. At a walk's confirmation its first confirm_steps steps are taken at once: one message with steps > 1, the newest step's time, length and heading, and their total distance. Numbers in single precision but the times", "type": "object", "properties": {"index": {"type": "integer", "description": "0-based input sample index of the output that took the step"}, "time_s": {"type": "number", "description": "sensor time of that output, s"}, "step_time_s": {"type": "number", "description": "sensor time of the step's peak, s"}, "length_m": {"type": "number", "description": "step length after the speed bound, m"}, "heading_deg": {"type": "number", "description": "walking direction, azimuth: deg clockwise from north, 0..360"}, "steps": {"type": "integer", "minimum": 1, "description": "steps taken at this sample (1, or confirm_steps at a walk's confirmation)"}, "distance_m": {"type": "number", "description": "total length of those steps, m"}, "bounded": {"type": "boolean", "description": "the speed bound shortened the step"}, "mount": {"type": "string", "enum": ["foot", "hand"], "description": "the mount that formed the position (a foot's position is the filter's, not the steps')"}, "#,
    vec3_prop!("position_enu_m", "the output's position after the step: east, north, up, m"),
    r#"}, "required": ["index", "time_s", "step_time_s", "length_m", "heading_deg", "steps", "distance_m", "bounded", "mount", "position_enu_m"]}"#
);

/// `foxglove.PoseInFrame` JSON schema (Foxglove's published schema, abridged descriptions).
pub const SCHEMA_POSE_IN_FRAME: &str = r#"{"title": "foxglove.PoseInFrame", "description": "A timestamped pose for an object or reference frame in 3D space", "type": "object", "properties": {"timestamp": {"type": "object", "title": "time", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}, "frame_id": {"type": "string"}, "pose": {"title": "foxglove.Pose", "type": "object", "properties": {"position": {"title": "foxglove.Vector3", "type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}}, "orientation": {"title": "foxglove.Quaternion", "type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}}}}}}"#;

/// `foxglove.FrameTransform` JSON schema.
pub const SCHEMA_FRAME_TRANSFORM: &str = r#"{"title": "foxglove.FrameTransform", "description": "A transform between two reference frames in 3D space", "type": "object", "properties": {"timestamp": {"type": "object", "title": "time", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}, "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"}, "translation": {"title": "foxglove.Vector3", "type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}}, "rotation": {"title": "foxglove.Quaternion", "type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}}}}"#;

/// Chunk compression of the logger.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// LZ4 frames: the fastest to write (the default; Foxglove, the `mcap`
    /// CLI and the libraries all read it).
    Lz4,
    /// zstd at this level: smaller files, several times the CPU per byte.
    Zstd(u32),
    /// Uncompressed chunks.
    None,
}

impl Compression {
    /// The name in chunk records (`lz4`, `zstd`, empty).
    pub fn name(self) -> &'static str {
        match self {
            Compression::Lz4 => "lz4",
            Compression::Zstd(_) => "zstd",
            Compression::None => "",
        }
    }
}

/// How message log times are made (docs/mcap.md, "Times").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogClock {
    /// The sample's sensor time in nanoseconds (the recording's own origin,
    /// negative times clamp to 0): what files had before 2026-12; kept for
    /// tests and tools that want it.
    #[default]
    Sensor,
    /// Epoch time for a replay: `unix_ns` at the first input's sensor time,
    /// then the sensor time elapsed since (`replay --start-time`).
    Start {
        /// Epoch nanoseconds of the first input.
        unix_ns: u64,
    },
    /// Epoch time for a live run: the host's wall clock when each sample
    /// arrived, `origin_unix_ns` plus the monotonic host time given with the
    /// input ([`McapFileSink::input_at`]), so it never goes backwards. Outputs
    /// get the time of their own input sample.
    Host {
        /// Epoch nanoseconds of host time 0 (the run's monotonic clock origin).
        origin_unix_ns: u64,
    },
}

/// `unix_ns + dt_s` in nanoseconds, clamped to the `u64` range (NaN: `unix_ns`).
fn shifted(unix_ns: u64, dt_s: f64) -> u64 {
    if !dt_s.is_finite() {
        return unix_ns;
    }
    let ns = i128::from(unix_ns) + (dt_s * 1e9).round() as i128;
    ns.clamp(0, i128::from(u64::MAX)) as u64
}

/// Options of the logger.
#[derive(Debug, Clone)]
pub struct McapOptions {
    /// Uncompressed bytes after which a chunk is closed.
    pub chunk_size: u64,
    /// Log time a chunk may span: the chunk is closed (and the file flushed)
    /// before the first message this much later than the chunk's earliest.
    pub chunk_span: Duration,
    /// Wall time after which the open chunk is closed and the file flushed
    /// (and, at most this often, synced to the disk).
    pub flush_interval: Duration,
    /// How log times are made.
    pub clock: LogClock,
    /// Chunk compression.
    pub compression: Compression,
    /// Rate of the derived and visualization channels (`/ins/attitude`,
    /// `/ins/navigation`, `/ins/state`, `/ins/pose`, `/tf`), Hz of sensor
    /// time; 0 = every output. `/ins/state` also gets the outputs on both
    /// sides of every change of its flags, and the last output goes to every
    /// channel.
    pub viz_rate_hz: f64,
}

impl Default for McapOptions {
    fn default() -> Self {
        McapOptions {
            // the crate's own default (`WriteOptions::DEFAULT_CHUNK_SIZE`):
            // the same CPU as 4 MiB in measured replays, and a chunk
            // completes (readable after a kill) four times as often in a fast replay
            chunk_size: ::mcap::WriteOptions::DEFAULT_CHUNK_SIZE,
            // a killed run loses at most the last second: a second of data,
            // or half a second of wall time plus the queues' latency
            chunk_span: Duration::from_secs(1),
            flush_interval: Duration::from_millis(500),
            clock: LogClock::Sensor,
            compression: Compression::Lz4,
            viz_rate_hz: super::DEFAULT_VIZ_RATE_HZ,
        }
    }
}

/// Counts of a finished MCAP file.
#[derive(Debug, Clone, Default, Serialize)]
pub struct McapStats {
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// Messages in all.
    pub total_messages: u64,
    /// Chunks written (each one complete, and the file flushed after it).
    pub chunks: u64,
    /// Times the file was synced to the disk (at most every flush interval).
    pub syncs: u64,
    /// Log time of the first message, epoch ns (0 without a message).
    pub first_log_time_ns: u64,
    /// Message payload bytes (before compression and MCAP framing).
    pub payload_bytes: u64,
    /// File size, bytes (0 when not written to a file).
    pub bytes: u64,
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

fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

#[derive(Debug, Clone, Copy)]
enum Ch {
    Raw,
    Input,
    Imu,
    Mag,
    Attitude,
    Navigation,
    State,
    Pose,
    Tf,
    Step,
}

impl Ch {
    const ALL: [Ch; 10] = [
        Ch::Raw,
        Ch::Input,
        Ch::Imu,
        Ch::Mag,
        Ch::Attitude,
        Ch::Navigation,
        Ch::State,
        Ch::Pose,
        Ch::Tf,
        Ch::Step,
    ];

    /// (topic, schema name, schema encoding, schema text, message encoding)
    fn spec(self) -> (&'static str, &'static str, &'static str, &'static str, &'static str) {
        match self {
            Ch::Raw => (TOPIC_RAW, SCHEMA_RAW, "jsonschema", SCHEMA_RAW_JSON, "json"),
            Ch::Input => (TOPIC_INPUT, SCHEMA_INPUT_CDR, "ros2msg", SCHEMA_INPUT_ROS2MSG, "cdr"),
            Ch::Imu => (TOPIC_IMU, "sensor_msgs/msg/Imu", "ros2msg", cdr::IMU_SCHEMA, "cdr"),
            Ch::Mag => {
                (TOPIC_MAG, "sensor_msgs/msg/MagneticField", "ros2msg", cdr::MAGNETIC_FIELD_SCHEMA, "cdr")
            }
            Ch::Attitude => (TOPIC_ATTITUDE, "ins.Attitude", "jsonschema", SCHEMA_ATTITUDE, "json"),
            Ch::Navigation => (TOPIC_NAVIGATION, "ins.Navigation", "jsonschema", SCHEMA_NAVIGATION, "json"),
            Ch::State => (TOPIC_STATE, "ins.MotionState", "jsonschema", SCHEMA_STATE, "json"),
            Ch::Pose => (TOPIC_POSE, "foxglove.PoseInFrame", "jsonschema", SCHEMA_POSE_IN_FRAME, "json"),
            Ch::Tf => (TOPIC_TF, "foxglove.FrameTransform", "jsonschema", SCHEMA_FRAME_TRANSFORM, "json"),
            Ch::Step => (TOPIC_STEP, "ins.Step", "jsonschema", SCHEMA_STEP, "json"),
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
}

/// Where encoded messages go: the MCAP writer, or a batch for a writer thread.
trait Put {
    /// One message at `log_ns` (the message's log and publish time).
    fn put(&mut self, ch: Ch, log_ns: u64, data: &[u8]) -> Result<(), McapSinkError>;
}

/// The CPU half of the logger: turns inputs and outputs into message
/// payloads (JSON and CDR), into a reused buffer; decides which outputs the
/// rate-limited channels get.
pub struct Encoder {
    buf: Vec<u8>,
    imu: cdr::Imu,
    mag: cdr::MagneticField,
    viz: RateLimiter,
    /// The previous output, its log time, and whether its `/ins/state` and
    /// its other derived messages went out.
    prev: Option<(Output, u64, bool, bool)>,
    times: LogTimes,
}

/// Inputs waiting for their outputs ([`LogClock::Host`]): at most this many
/// (far more than any look-ahead delay).
const PENDING_INPUTS: usize = 8192;

/// The log times of a run ([`LogClock`]).
struct LogTimes {
    clock: LogClock,
    /// Sensor time of the first input ([`LogClock::Start`]).
    t0: Option<f64>,
    /// Host clock: (sensor time, log time) of the inputs whose outputs have
    /// not come yet, in input order.
    pending: std::collections::VecDeque<(f64, u64)>,
    /// Host clock: log time minus sensor time of the latest input, ns (for an
    /// output whose input is not pending: a dropped frame).
    offset_ns: i128,
}

impl LogTimes {
    fn new(clock: LogClock) -> Self {
        LogTimes { clock, t0: None, pending: Default::default(), offset_ns: 0 }
    }

    /// Log time of an input at sensor time `t` that arrived at host time `host_ns`.
    fn input(&mut self, t: f64, host_ns: Option<u64>) -> u64 {
        match self.clock {
            LogClock::Sensor => nanos(t),
            LogClock::Start { unix_ns } => shifted(unix_ns, t - *self.t0.get_or_insert(t)),
            LogClock::Host { origin_unix_ns } => {
                let ns = match host_ns {
                    Some(h) => origin_unix_ns.saturating_add(h),
                    None => self.at_offset(t),
                };
                if t.is_finite() {
                    self.offset_ns = i128::from(ns) - (t * 1e9).round() as i128;
                }
                if self.pending.len() >= PENDING_INPUTS {
                    self.pending.pop_front();
                }
                self.pending.push_back((t, ns));
                ns
            }
        }
    }

    /// Log time of an output at sensor time `t`: that of its input.
    fn output(&mut self, t: f64) -> u64 {
        match self.clock {
            LogClock::Sensor => nanos(t),
            LogClock::Start { unix_ns } => shifted(unix_ns, t - *self.t0.get_or_insert(t)),
            LogClock::Host { .. } => {
                // outputs come in input order: the input is at the front,
                // unless frames were lost or the engine refused a sample
                match self.pending.iter().position(|&(ti, _)| ti.to_bits() == t.to_bits()) {
                    Some(k) => {
                        let ns = self.pending[k].1;
                        self.pending.drain(..=k);
                        ns
                    }
                    None => self.at_offset(t),
                }
            }
        }
    }

    fn at_offset(&self, t: f64) -> u64 {
        if !t.is_finite() {
            return 0;
        }
        ((t * 1e9).round() as i128 + self.offset_ns).clamp(0, i128::from(u64::MAX)) as u64
    }
}

/// The flags of `/ins/state` whose changes are all logged.
fn state_flags(o: &Output) -> [bool; 4] {
    [o.still, o.silly_still, o.calibrating, o.mag_heading_used]
}

impl Encoder {
    fn new(options: &McapOptions) -> Self {
        Encoder {
            buf: Vec::with_capacity(512),
            imu: cdr::Imu { frame_id: FRAME_IMU.into(), ..Default::default() },
            mag: cdr::MagneticField { frame_id: FRAME_IMU.into(), ..Default::default() },
            viz: RateLimiter::new(options.viz_rate_hz),
            prev: None,
            times: LogTimes::new(options.clock),
        }
    }

    /// `/ins/input`, and `/ins/raw` when the record carries an Arduino line
    /// (that arrived at host time `host_ns`, when known). Full precision: a
    /// replay of the file must reproduce the run.
    fn input<P: Put>(&mut self, r: &Record, host_ns: Option<u64>, out: &mut P) -> Result<(), McapSinkError> {
        let s = &r.sample;
        let t = s.time_s;
        let ns = self.times.input(t, host_ns);
        if let Some(raw) = &r.raw {
            let mut o = Obj::start(&mut self.buf);
            o.u64("line", r.line).f64("time_s", t).i16s("mag", &raw.mag).i16s("gyr", &raw.gyr);
            o.i16s("acc", &raw.acc);
            match raw.millis {
                Some(m) => o.u64("millis", u64::from(m)),
                None => o.null("millis"),
            };
            o.opt_bool("button", raw.button).end();
            out.put(Ch::Raw, ns, &self.buf)?;
        }
        // binary: exact, and no float formatting (which was a tenth of the logger)
        InputMessage::new(r.line, s).write_cdr(&mut self.buf);
        out.put(Ch::Input, ns, &self.buf)
    }

    /// Every output channel: the CDR ones always, the derived ones when the
    /// rate limiter takes the output; `/ins/state` also for the outputs on both
    /// sides of a change of its flags (so its steps are exact in a plot).
    fn output<P: Put>(&mut self, o: &Output, out: &mut P) -> Result<(), McapSinkError> {
        let ns = self.times.output(o.time_s);
        let changed = match self.prev {
            Some((p, p_ns, state_done, _)) if state_flags(&p) != state_flags(o) => {
                if !state_done {
                    self.state(&p, p_ns, &Num::f64(p.time_s), out)?;
                }
                true
            }
            _ => false,
        };
        self.calibrated(o, ns, out)?;
        self.step(o, ns, out)?;
        let take = self.viz.take(o.time_s);
        if take {
            self.derived(o, ns, true, out)?;
        } else if changed {
            self.state(o, ns, &Num::f64(o.time_s), out)?;
        }
        self.prev = Some((*o, ns, take || changed, take));
        Ok(())
    }

    /// The end of the stream: the last output goes to every channel it has
    /// not reached (a plot ends where the run ends).
    fn finish<P: Put>(&mut self, out: &mut P) -> Result<(), McapSinkError> {
        if let Some((p, ns, state_done, derived_done)) = self.prev.take()
            && !derived_done
        {
            self.derived(&p, ns, !state_done, out)?;
        }
        Ok(())
    }

    /// `/imu`, `/imu/mag`: every output, stamped with its log time `ns`.
    fn calibrated<P: Put>(&mut self, o: &Output, ns: u64, out: &mut P) -> Result<(), McapSinkError> {
        let stamp = cdr::Stamp::from_nanos(ns);
        let q = o.attitude.quaternion();
        self.imu.stamp = stamp;
        self.imu.orientation = [q.i, q.j, q.k, q.w];
        self.imu.angular_velocity = v3(&(o.gyr_dps * std::f64::consts::PI / 180.0));
        self.imu.linear_acceleration = v3(&(o.acc_g * ins_core::STANDARD_GRAVITY));
        cdr::encode_imu(&self.imu, &mut self.buf);
        out.put(Ch::Imu, ns, &self.buf)?;
        if let Some(m) = o.mag_ut {
            self.mag.stamp = stamp;
            self.mag.magnetic_field = v3(&(m * 1e-6));
            cdr::encode_magnetic_field(&self.mag, &mut self.buf);
            out.put(Ch::Mag, ns, &self.buf)?;
        }
        Ok(())
    }

    /// `/ins/step`: every output that took a step (not rate-limited: a
    /// step is an event, and there are one or two a second).
    fn step<P: Put>(&mut self, o: &Output, ns: u64, out: &mut P) -> Result<(), McapSinkError> {
        let Some(s) = o.step else { return Ok(()) };
        let azimuth = ins_core::attitude::azimuth_from_yaw(s.heading_rad).to_degrees();
        let mut j = Obj::start(&mut self.buf);
        j.u64("index", o.index).f64("time_s", o.time_s).f64("step_time_s", s.time_s);
        j.f32("length_m", s.length_m).f32("heading_deg", azimuth).u64("steps", u64::from(s.steps));
        j.f32("distance_m", s.distance_m).bool("bounded", s.bounded).str("mount", o.carried.name());
        j.f32s("position_enu_m", &v3(&o.position_m)).end();
        out.put(Ch::Step, ns, &self.buf)
    }

    /// `/ins/state`.
    fn state<P: Put>(&mut self, o: &Output, ns: u64, time: &Num, out: &mut P) -> Result<(), McapSinkError> {
        let mut j = Obj::start(&mut self.buf);
        j.u64("index", o.index).num("time_s", time);
        j.bool("still", o.still).bool("sillystatus_still", o.silly_still);
        j.opt_f32("network_raw", o.nn_raw).opt_f32("network_filtered", o.nn_filtered);
        j.bool("calibrating", o.calibrating).bool("mag_heading_used", o.mag_heading_used).end();
        out.put(Ch::State, ns, &self.buf)
    }

    /// `/ins/attitude`, `/ins/navigation`, `/ins/pose`, `/tf`, and `/ins/state`
    /// when `with_state`, at log time `ns` (the Foxglove timestamps too).
    fn derived<P: Put>(
        &mut self,
        o: &Output,
        ns: u64,
        with_state: bool,
        out: &mut P,
    ) -> Result<(), McapSinkError> {
        let t = o.time_s;
        let q = o.attitude.quaternion();
        // numbers that appear in several messages are formatted once
        let time = Num::f64(t);
        let [qw, qx, qy, qz] = [q.w, q.i, q.j, q.k].map(Num::f32);
        let [px, py, pz] = v3(&o.position_m).map(Num::f32);
        let head = |j: &mut Obj<'_>| {
            j.u64("index", o.index).num("time_s", &time);
        };

        let mut j = Obj::start(&mut self.buf);
        head(&mut j);
        j.nums("quaternion_wxyz", &[qw, qx, qy, qz]).f32s("euler_deg", &v3(&o.euler_deg()));
        j.f32("heading_deg", heading_deg(o)).bool("mag_heading_used", o.mag_heading_used).end();
        out.put(Ch::Attitude, ns, &self.buf)?;

        let mut j = Obj::start(&mut self.buf);
        head(&mut j);
        j.nums("position_enu_m", &[px, py, pz]).f32s("velocity_enu_mps", &v3(&o.velocity_mps));
        j.f32s("acc_enu_mps2", &v3(&o.acc_nav_mps2)).f32s("acc_enu_kf_mps2", &v3(&o.acc_nav_filtered_mps2));
        j.end();
        out.put(Ch::Navigation, ns, &self.buf)?;

        if with_state {
            self.state(o, ns, &time, out)?;
        }

        let stamp = |j: &mut Obj<'_>| {
            j.u64("sec", ns / 1_000_000_000).u64("nsec", ns % 1_000_000_000);
        };
        let xyz = |j: &mut Obj<'_>| {
            j.num("x", &px).num("y", &py).num("z", &pz);
        };
        let xyzw = |j: &mut Obj<'_>| {
            j.num("x", &qx).num("y", &qy).num("z", &qz).num("w", &qw);
        };
        let mut j = Obj::start(&mut self.buf);
        j.obj("timestamp", stamp).str("frame_id", FRAME_ENU);
        j.obj("pose", |j| {
            j.obj("position", xyz).obj("orientation", xyzw);
        });
        j.end();
        out.put(Ch::Pose, ns, &self.buf)?;

        let mut j = Obj::start(&mut self.buf);
        j.obj("timestamp", stamp).str("parent_frame_id", FRAME_ENU).str("child_frame_id", FRAME_IMU);
        j.obj("translation", xyz).obj("rotation", xyzw).end();
        out.put(Ch::Tf, ns, &self.buf)
    }
}

/// The I/O half of the logger: the `mcap` crate's writer, channels created
/// on first use (a CSV input has no raw channel), counts, chunks.
///
/// Crash safety: the crate buffers each chunk in memory (`disable_seeking`)
/// and writes it as one whole record when it is closed, and this writer
/// closes chunks itself ([`McapOptions::chunk_size`], [`McapOptions::chunk_span`],
/// [`McapOptions::flush_interval`]) and flushes the file after each. So the
/// file is at every moment a sequence of complete records, plus at most one
/// record being written: a process killed at any point leaves a valid prefix
/// (without summary) that loses at most the open chunk.
struct ChannelWriter<W: Write + Seek> {
    writer: ::mcap::Writer<W>,
    ids: [Option<u16>; Ch::ALL.len()],
    counts: [u64; Ch::ALL.len()],
    sequence: u32,
    payload_bytes: u64,
    options: McapOptions,
    /// The open chunk: its earliest log time, when it opened, uncompressed
    /// record bytes in it.
    chunk: Option<(u64, Instant, u64)>,
    chunks: u64,
    /// The file, for `sync_data` at most every flush interval.
    sync: Option<File>,
    last_sync: Instant,
    syncs: u64,
    first_log_time_ns: Option<u64>,
}

impl<W: Write + Seek> ChannelWriter<W> {
    fn new(w: W, meta: &SinkMeta, options: McapOptions, sync: Option<File>) -> Result<Self, McapSinkError> {
        let (compression, level) = match options.compression {
            Compression::Lz4 => (Some(::mcap::Compression::Lz4), 0),
            Compression::Zstd(level) => (Some(::mcap::Compression::Zstd), level),
            Compression::None => (None, 0),
        };
        // The crate's other options stay at its defaults, measured
        // (docs/mcap.md, "Cost"): the chunk, data-section and summary CRCs
        // cost about 4 % of the logger's CPU and let readers check the file;
        // the message indexes (about 16 % of the file, 2 % of the CPU) make
        // indexed reads work; lz4 level 1 or other `BufWriter` sizes changed
        // nothing measurable. What the crate's lz4 path costs beyond
        // compressing (the frames' content checksum, one compressor call per
        // record field) is not reachable through `WriteOptions`.
        let mut writer = ::mcap::WriteOptions::new()
            .compression(compression)
            .compression_level(level)
            // single-threaded zstd: worker threads (the crate's default, one
            // per core) compete with the engine and lock a mutex per message
            .compression_threads(0)
            // chunks in memory, written whole when closed (the default writes
            // a chunk's header first and seeks back to fill in its length: a
            // killed run left an unfinished record that readers choke on);
            // the same CPU (docs/mcap.md, "Cost")
            .disable_seeking(true)
            // closed here, so that every chunk is followed by a flush
            .chunk_size(None)
            // not `ros2`: that profile requires CDR on every channel, and the
            // derived channels are JSON (docs/mcap.md, "File layout")
            .profile("")
            .library(concat!("ins-cli ", env!("CARGO_PKG_VERSION"), " (mcap crate)"))
            .create(w)?;
        let mut md = BTreeMap::new();
        md.insert("source".to_string(), meta.source.clone());
        md.insert("format".to_string(), meta.format.clone());
        md.insert("mode".to_string(), meta.mode.clone());
        md.insert("ins_version".to_string(), env!("CARGO_PKG_VERSION").to_string());
        writer.write_metadata(&::mcap::records::Metadata { name: "ins".into(), metadata: md })?;
        // header and metadata on disk at once
        writer.flush()?;
        Ok(ChannelWriter {
            writer,
            ids: [None; Ch::ALL.len()],
            counts: [0; Ch::ALL.len()],
            sequence: 0,
            payload_bytes: 0,
            options,
            chunk: None,
            chunks: 0,
            sync,
            last_sync: Instant::now(),
            syncs: 0,
            first_log_time_ns: None,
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

    /// Close the open chunk if it has been open for the flush interval.
    fn maybe_flush(&mut self) -> Result<(), McapSinkError> {
        match self.chunk {
            Some((_, opened, _)) if opened.elapsed() >= self.options.flush_interval => self.flush(),
            _ => Ok(()),
        }
    }

    /// Close the open chunk (written whole), flush the file, and sync it to
    /// the disk if the last sync is a flush interval old.
    fn flush(&mut self) -> Result<(), McapSinkError> {
        if self.chunk.take().is_some() {
            self.chunks += 1;
        }
        self.writer.flush()?;
        if let Some(f) = &self.sync
            && self.last_sync.elapsed() >= self.options.flush_interval
        {
            f.sync_data().map_err(::mcap::McapError::Io)?;
            self.last_sync = Instant::now();
            self.syncs += 1;
        }
        Ok(())
    }

    fn finish(mut self) -> Result<(McapStats, W), McapSinkError> {
        if self.chunk.take().is_some() {
            self.chunks += 1;
        }
        self.writer.finish()?;
        let mut stats = McapStats {
            chunks: self.chunks,
            syncs: self.syncs,
            payload_bytes: self.payload_bytes,
            first_log_time_ns: self.first_log_time_ns.unwrap_or(0),
            ..Default::default()
        };
        for ch in Ch::ALL {
            if self.ids[ch as usize].is_some() {
                stats.messages.insert(ch.spec().0.to_string(), self.counts[ch as usize]);
                stats.total_messages += self.counts[ch as usize];
            }
        }
        let mut w = self.writer.into_inner();
        w.flush().map_err(::mcap::McapError::Io)?;
        if let Some(f) = &self.sync {
            f.sync_data().map_err(::mcap::McapError::Io)?;
            stats.syncs += 1;
        }
        Ok((stats, w))
    }
}

/// Bytes of a Message record besides its payload (opcode, length, header).
const MESSAGE_RECORD_OVERHEAD: u64 = 1 + 8 + 2 + 4 + 8 + 8;

impl<W: Write + Seek> Put for ChannelWriter<W> {
    fn put(&mut self, ch: Ch, log_ns: u64, data: &[u8]) -> Result<(), McapSinkError> {
        if let Some((first, _, bytes)) = self.chunk {
            let span = u64::try_from(self.options.chunk_span.as_nanos()).unwrap_or(u64::MAX);
            if bytes >= self.options.chunk_size || log_ns.saturating_sub(first) >= span {
                self.flush()?;
            }
        }
        let channel_id = self.id(ch)?;
        self.sequence = self.sequence.wrapping_add(1);
        let header =
            MessageHeader { channel_id, sequence: self.sequence, log_time: log_ns, publish_time: log_ns };
        self.writer.write_to_known_channel(&header, data)?;
        let size = MESSAGE_RECORD_OVERHEAD + data.len() as u64;
        match &mut self.chunk {
            Some((first, _, bytes)) => {
                *first = (*first).min(log_ns);
                *bytes += size;
            }
            None => self.chunk = Some((log_ns, Instant::now(), size)),
        }
        self.first_log_time_ns.get_or_insert(log_ns);
        self.counts[ch as usize] += 1;
        self.payload_bytes += data.len() as u64;
        Ok(())
    }
}

/// The MCAP logger on one thread, over any `Write + Seek` (a file:
/// [`McapLogger::create`]); [`McapFileSink`] splits it over two threads.
pub struct McapLogger<W: Write + Seek> {
    enc: Encoder,
    out: ChannelWriter<W>,
}

impl McapLogger<BufWriter<File>> {
    /// Create `path` and start the file.
    pub fn create(path: &Path, meta: &SinkMeta, options: McapOptions) -> Result<Self, McapSinkError> {
        let (w, sync) = create_file(path)?;
        let enc = Encoder::new(&options);
        Ok(McapLogger { enc, out: ChannelWriter::new(w, meta, options, Some(sync))? })
    }
}

/// The buffered file, and a handle of it for `sync_data`.
fn create_file(path: &Path) -> Result<(BufWriter<File>, File), McapSinkError> {
    let error = |error| McapSinkError::Create { path: path.display().to_string(), error };
    let file = File::create(path).map_err(error)?;
    let sync = file.try_clone().map_err(error)?;
    Ok((BufWriter::with_capacity(256 * 1024, file), sync))
}

impl<W: Write + Seek> McapLogger<W> {
    /// Start an MCAP stream on `w`: header, and a metadata record `ins` with
    /// `meta`.
    pub fn new(w: W, meta: &SinkMeta, options: McapOptions) -> Result<Self, McapSinkError> {
        let enc = Encoder::new(&options);
        Ok(McapLogger { enc, out: ChannelWriter::new(w, meta, options, None)? })
    }

    /// Log one input record: `/ins/input`, and `/ins/raw` when it carries an
    /// Arduino line.
    pub fn write_input(&mut self, r: &Record) -> Result<(), McapSinkError> {
        self.enc.input(r, None, &mut self.out)?;
        self.out.maybe_flush()
    }

    /// [`Self::write_input`] for a record that arrived at host time `host_ns`
    /// ([`LogClock::Host`]).
    pub fn write_input_at(&mut self, r: &Record, host_ns: u64) -> Result<(), McapSinkError> {
        self.enc.input(r, Some(host_ns), &mut self.out)?;
        self.out.maybe_flush()
    }

    /// Log one engine output on every output channel.
    pub fn write(&mut self, o: &Output) -> Result<(), McapSinkError> {
        self.enc.output(o, &mut self.out)?;
        self.out.maybe_flush()
    }

    /// [`Self::flush`] if the flush interval has passed since the last one.
    pub fn maybe_flush(&mut self) -> Result<(), McapSinkError> {
        self.out.maybe_flush()
    }

    /// Close the open chunk and flush the underlying writer: everything so far
    /// is readable even if the process dies next.
    pub fn flush(&mut self) -> Result<(), McapSinkError> {
        self.out.flush()
    }

    /// Write the summary (channels, statistics, chunk indexes) and the footer;
    /// returns the counts and the writer.
    pub fn finish(mut self) -> Result<(McapStats, W), McapSinkError> {
        self.enc.finish(&mut self.out)?;
        self.out.finish()
    }
}

/// Encoded messages on their way to the writer thread.
#[derive(Default)]
struct Batch {
    data: Vec<u8>,
    /// Channel, log time, end of the payload in `data`.
    msgs: Vec<(Ch, u64, usize)>,
}

impl Put for Batch {
    fn put(&mut self, ch: Ch, log_ns: u64, data: &[u8]) -> Result<(), McapSinkError> {
        self.data.extend_from_slice(data);
        self.msgs.push((ch, log_ns, self.data.len()));
        Ok(())
    }
}

/// Messages per batch handed to the writer thread.
const BATCH_MESSAGES: usize = 2048;

/// The MCAP logger on a file, over two threads: the caller's encodes
/// (JSON, CDR) into batches, a writer thread of its own (`ins-mcap-write`)
/// writes them with the `mcap` crate (records, lz4, indexes, the file). Each
/// half costs about as much CPU as the other (docs/mcap.md, "Cost"), so the
/// logger keeps up with twice the sample rate it would on one thread. The
/// writer thread closes the open chunk after [`McapOptions::flush_interval`]
/// even when no batch comes (an idle live device), so a killed process loses
/// at most that much besides what the queues hold.
pub struct McapFileSink {
    enc: Encoder,
    batch: Batch,
    tx: Option<SyncSender<Batch>>,
    recycled: Receiver<Batch>,
    handle: Option<JoinHandle<Result<McapStats, McapSinkError>>>,
    path: std::path::PathBuf,
}

impl McapFileSink {
    /// Create the file and start the writer thread.
    pub fn create(path: &Path, meta: &SinkMeta, options: McapOptions) -> Result<Self, McapSinkError> {
        // checked a few times per interval: a chunk is closed at most a fifth
        // of the interval late
        let poll = options.flush_interval / 5;
        let enc = Encoder::new(&options);
        let (w, sync) = create_file(path)?;
        let mut out = ChannelWriter::new(w, meta, options, Some(sync))?;
        let (tx, rx) = mpsc::sync_channel::<Batch>(4);
        let (back_tx, recycled) = mpsc::sync_channel::<Batch>(8);
        let io = |error| McapSinkError::Create { path: path.display().to_string(), error };
        let handle = std::thread::Builder::new()
            .name("ins-mcap-write".into())
            .spawn(move || -> Result<McapStats, McapSinkError> {
                loop {
                    match rx.recv_timeout(poll) {
                        Ok(mut b) => {
                            let mut start = 0;
                            for &(ch, t, end) in &b.msgs {
                                out.put(ch, t, &b.data[start..end])?;
                                start = end;
                            }
                            out.maybe_flush()?;
                            b.data.clear();
                            b.msgs.clear();
                            let _ = back_tx.try_send(b);
                        }
                        Err(RecvTimeoutError::Timeout) => out.maybe_flush()?,
                        Err(RecvTimeoutError::Disconnected) => break,
                    }
                }
                Ok(out.finish()?.0)
            })
            .map_err(io)?;
        Ok(McapFileSink {
            enc,
            batch: Batch::default(),
            tx: Some(tx),
            recycled,
            handle: Some(handle),
            path: path.to_path_buf(),
        })
    }

    /// Hand the batch to the writer thread (waiting while its queue is full).
    fn send(&mut self) -> Result<(), McapSinkError> {
        if self.batch.msgs.is_empty() {
            return Ok(());
        }
        let next = self.recycled.try_recv().unwrap_or_default();
        let batch = std::mem::replace(&mut self.batch, next);
        let sent = self.tx.as_ref().is_some_and(|tx| tx.send(batch).is_ok());
        if sent { Ok(()) } else { Err(self.join()) }
    }

    /// The writer thread stopped early: its error.
    fn join(&mut self) -> McapSinkError {
        self.tx = None;
        let stopped = || {
            McapSinkError::Mcap(::mcap::McapError::Io(std::io::Error::other(
                "the MCAP writer thread stopped",
            )))
        };
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => e,
            _ => stopped(),
        }
    }

    /// Encode one input record.
    pub fn input(&mut self, r: &Record) -> Result<(), McapSinkError> {
        self.enc.input(r, None, &mut self.batch)?;
        if self.batch.msgs.len() >= BATCH_MESSAGES { self.send() } else { Ok(()) }
    }

    /// Encode one input record that arrived at host time `host_ns`
    /// ([`LogClock::Host`]: its log time).
    pub fn input_at(&mut self, r: &Record, host_ns: u64) -> Result<(), McapSinkError> {
        self.enc.input(r, Some(host_ns), &mut self.batch)?;
        if self.batch.msgs.len() >= BATCH_MESSAGES { self.send() } else { Ok(()) }
    }

    /// Encode one output.
    pub fn output(&mut self, o: &Output) -> Result<(), McapSinkError> {
        self.enc.output(o, &mut self.batch)?;
        if self.batch.msgs.len() >= BATCH_MESSAGES { self.send() } else { Ok(()) }
    }

    /// Hand over what is batched (live input ran dry).
    pub fn idle(&mut self) -> Result<(), McapSinkError> {
        self.send()
    }

    /// Finish the file; the stats include its size.
    pub fn close(mut self) -> Result<McapStats, McapSinkError> {
        self.enc.finish(&mut self.batch)?;
        self.send()?;
        self.tx = None;
        let stats = match self.handle.take().map(JoinHandle::join) {
            Some(Ok(r)) => r?,
            _ => return Err(self.join()),
        };
        let bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
        Ok(McapStats { bytes, ..stats })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ins_core::{RawSample, Sample};
    use ins_serial::mcap::{InputMessage, RawMessage};
    use nalgebra::UnitQuaternion;
    use std::io::Cursor;

    fn output(k: u64) -> Output {
        let x = k as f64;
        Output {
            index: k,
            time_s: 0.01 * x + 1.0 / 3.0,
            position_m: Vector3::new(1234.5678901234, -0.000_012_345_678_9, x.sin()),
            velocity_mps: Vector3::new(0.1, -0.2, 1.0 / 7.0),
            acc_nav_mps2: Vector3::new(0.3, 0.0, -9.0),
            acc_nav_filtered_mps2: Vector3::new(f64::NAN, 0.5, 0.25),
            attitude: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3 + 0.01 * x),
            gyr_dps: Vector3::new(180.0, 0.0, -90.0),
            acc_g: Vector3::new(0.0, 0.0, 1.0),
            mag_ut: k.is_multiple_of(2).then(|| Vector3::new(20.0, 0.0, -40.0)),
            still: k.is_multiple_of(3),
            silly_still: true,
            nn_raw: Some(0.123_456_789),
            nn_filtered: None,
            mag_heading_used: false,
            calibrating: k == 0,
            ..Output::default()
        }
    }

    /// `n` records and their outputs logged into memory: the statistics and the file.
    fn log_records(opts: McapOptions, n: u64) -> (McapStats, Vec<u8>) {
        let mut l = McapLogger::new(Cursor::new(Vec::new()), &SinkMeta::default(), opts).unwrap();
        for k in 0..n {
            l.write_input(&record(k)).unwrap();
            l.write(&output(k)).unwrap();
        }
        let (stats, w) = l.finish().unwrap();
        (stats, w.into_inner())
    }

    fn record(k: u64) -> Record {
        let x = k as f64;
        Record {
            line: k + 1,
            sample: Sample {
                time_s: 0.011_627_906_976_744_186 * x,
                gyr_dps: Vector3::new(0.1 * x, -1.0 / 3.0, 2e-7),
                acc_g: Vector3::new(0.0, 1.0, 0.987_654_321_012_345_6),
                mag_ut: Some(Vector3::new(12.5, -0.1, 40.0)),
                button: Some(k.is_multiple_of(2)),
            },
            raw: Some(RawSample {
                mag: [1, -2, 3],
                gyr: [-32768, 0, 32767],
                acc: [100, 200, 300],
                millis: Some(4_000_000_000 + k as u32),
                button: None,
            }),
            marks: Default::default(),
        }
    }

    /// The numbers of field `key` of a flat JSON object, parsed exactly
    /// (`str::parse` rounds correctly, as the MCAP reader of ins-serial does).
    fn exact(text: &str, key: &str) -> Vec<f64> {
        let pat = format!("\"{key}\":");
        let at = text.find(&pat).unwrap() + pat.len();
        let rest = &text[at..];
        let end =
            if rest.starts_with('[') { rest.find(']').unwrap() + 1 } else { rest.find([',', '}']).unwrap() };
        rest[..end].trim_matches(['[', ']']).split(',').map(|x| x.parse().unwrap()).collect()
    }

    /// Every message decodes: inputs exactly (serde types of the reader),
    /// outputs to f32 precision, CDR to f64; counts, compression and the
    /// summary as documented.
    #[test]
    fn logged_messages_read_back() {
        for compression in [Compression::Lz4, Compression::Zstd(1), Compression::None] {
            let opts = McapOptions { compression, chunk_size: 4096, viz_rate_hz: 0.0, ..Default::default() };
            let (stats, bytes) = log_records(opts, 50);
            assert_eq!(stats.total_messages, 50 * 8 + 25);
            assert_eq!(stats.messages[TOPIC_MAG], 25);
            let summary = ::mcap::Summary::read(&bytes).unwrap().unwrap();
            assert!(summary.chunk_indexes.len() > 3, "4 KiB chunks");
            assert!(summary.chunk_indexes.iter().all(|c| c.compression == compression.name()));
            let mut seen = BTreeMap::<String, u64>::new();
            for m in ::mcap::MessageStream::new(&bytes).unwrap() {
                let m = m.unwrap();
                let n = seen.entry(m.channel.topic.clone()).or_default();
                let text = std::str::from_utf8(&m.data).unwrap_or("");
                let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap_or_default();
                match m.channel.topic.as_str() {
                    TOPIC_RAW => {
                        let r = record(*n);
                        let mut got: RawMessage = serde_json::from_slice(&m.data).unwrap();
                        // serde_json's float parsing may be an ulp off; the text is exact
                        assert_eq!(exact(text, "time_s"), [r.sample.time_s]);
                        got.time_s = r.sample.time_s;
                        assert_eq!(got, RawMessage::new(r.line, r.sample.time_s, &r.raw.unwrap()), "{text}");
                    }
                    TOPIC_INPUT => {
                        let r = record(*n);
                        assert_eq!(m.channel.message_encoding, "cdr");
                        let got = InputMessage::parse_cdr(&m.data).unwrap();
                        assert_eq!(got, InputMessage::new(r.line, &r.sample), "exact");
                        assert_eq!(got.sample(), r.sample);
                        assert_eq!(m.log_time, nanos(r.sample.time_s));
                    }
                    TOPIC_IMU => {
                        let o = output(*n);
                        let imu = cdr::decode_imu(&m.data).unwrap();
                        let q = o.attitude.quaternion();
                        assert_eq!(imu.orientation, [q.i, q.j, q.k, q.w]);
                        assert_eq!(
                            imu.angular_velocity,
                            [std::f64::consts::PI, 0.0, -std::f64::consts::FRAC_PI_2]
                        );
                        assert_eq!(imu.linear_acceleration[2], ins_core::STANDARD_GRAVITY);
                    }
                    TOPIC_MAG => {
                        let f = cdr::decode_magnetic_field(&m.data).unwrap();
                        assert!((f.magnetic_field[2] + 40e-6).abs() < 1e-18);
                    }
                    TOPIC_NAVIGATION => {
                        let o = output(*n);
                        assert_eq!(v["index"], *n);
                        assert_eq!(exact(text, "time_s"), [o.time_s], "time is full precision");
                        assert_eq!(m.log_time, nanos(o.time_s));
                        let p = &v["position_enu_m"];
                        assert_eq!(p[0].as_f64().map(|x| x as f32), Some(1_234.567_890_123_4_f64 as f32));
                        assert_eq!(
                            p[1].as_f64().map(|x| x as f32),
                            Some(-0.000_012_345_678_9_f64 as f32),
                            "{text}"
                        );
                        assert!(v["acc_enu_kf_mps2"][0].is_null(), "NaN is null: {text}");
                        assert_eq!(v["acc_enu_kf_mps2"][1].as_f64(), Some(0.5));
                    }
                    TOPIC_ATTITUDE => {
                        let o = output(*n);
                        let q = o.attitude.quaternion();
                        let got: Vec<f32> = v["quaternion_wxyz"]
                            .as_array()
                            .unwrap()
                            .iter()
                            .map(|x| x.as_f64().unwrap() as f32)
                            .collect();
                        assert_eq!(got, [q.w as f32, q.i as f32, q.j as f32, q.k as f32]);
                        assert_eq!(v["heading_deg"].as_f64().map(|x| x as f32), Some(heading_deg(&o) as f32));
                    }
                    TOPIC_STATE => {
                        assert_eq!(v["still"], (*n).is_multiple_of(3));
                        assert_eq!(v["calibrating"], *n == 0);
                        assert_eq!(
                            v["network_raw"].as_f64().map(|x| x as f32),
                            Some(0.123_456_789_f64 as f32)
                        );
                        assert!(v["network_filtered"].is_null());
                    }
                    TOPIC_POSE => {
                        assert_eq!(v["frame_id"], FRAME_ENU);
                        let o = output(*n);
                        let ns = nanos(o.time_s);
                        assert_eq!(v["timestamp"]["sec"], ns / 1_000_000_000);
                        assert_eq!(v["timestamp"]["nsec"], ns % 1_000_000_000);
                        assert_eq!(
                            v["pose"]["orientation"]["w"].as_f64().map(|x| x as f32),
                            Some(o.attitude.w as f32)
                        );
                    }
                    TOPIC_TF => {
                        assert_eq!(
                            (v["parent_frame_id"].as_str(), v["child_frame_id"].as_str()),
                            (Some("enu"), Some("imu"))
                        );
                        assert_eq!(
                            v["translation"]["x"].as_f64().map(|x| x as f32),
                            Some(1_234.567_890_123_4_f64 as f32)
                        );
                    }
                    other => panic!("unexpected topic {other}"),
                }
                *n += 1;
            }
            assert_eq!(seen.len(), 9);
            assert_eq!(seen.values().sum::<u64>(), stats.total_messages);
        }
    }

    /// The files pass the `mcap` crate's own checks: every CRC (chunks, data
    /// section, summary), the summary's statistics and chunk indexes, the
    /// message indexes (an indexed read finds every message).
    #[test]
    fn files_pass_the_mcap_crates_checks() {
        use ::mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
        for compression in [Compression::Lz4, Compression::Zstd(1), Compression::None] {
            let opts = McapOptions { compression, chunk_size: 16 << 10, ..Default::default() };
            let (stats, bytes) = log_records(opts, 2000);
            let mut reader = LinearReader::new_with_options(
                LinearReaderOptions::default()
                    .with_validate_chunk_crcs(true)
                    .with_validate_data_section_crc(true)
                    .with_validate_summary_section_crc(true),
            );
            let mut input = &bytes[..];
            let mut ops = BTreeMap::<u8, u64>::new();
            while let Some(event) = reader.next_event() {
                match event.unwrap() {
                    LinearReadEvent::ReadRequest(n) => {
                        let k = n.min(input.len());
                        reader.insert(k).copy_from_slice(&input[..k]);
                        input = &input[k..];
                        reader.notify_read(k);
                    }
                    LinearReadEvent::Record { data, opcode } => {
                        ::mcap::parse_record(opcode, data).unwrap();
                        *ops.entry(opcode).or_default() += 1;
                    }
                }
            }
            let summary = ::mcap::Summary::read(&bytes).unwrap().unwrap();
            let st = summary.stats.as_ref().unwrap();
            assert_eq!(st.message_count, stats.total_messages);
            assert_eq!(ops[&0x05], stats.total_messages, "{compression:?}");
            assert_eq!(st.chunk_count as usize, summary.chunk_indexes.len());
            assert!(summary.chunk_indexes.len() > 10, "16 KiB chunks");
            assert_eq!((st.channel_count, st.metadata_count), (9, 1));
            let mut indexed = 0;
            for ci in &summary.chunk_indexes {
                let idx = summary.read_message_indexes(&bytes, ci).unwrap();
                for (channel, entries) in &idx {
                    for e in entries {
                        let m = summary.seek_message(&bytes, ci, e).unwrap();
                        assert_eq!(m.channel.id, channel.id);
                        assert_eq!(m.log_time, e.log_time);
                        indexed += 1;
                    }
                }
            }
            assert_eq!(indexed, stats.total_messages);
            let md = ::mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
            assert_eq!(md.name, "ins");
            assert_eq!(md.metadata["ins_version"], env!("CARGO_PKG_VERSION"));
        }
    }

    /// A run without a sample still makes a valid file (summary, no chunk),
    /// which `replay` refuses with its usual error.
    #[test]
    fn an_empty_run_is_a_valid_file() {
        let l =
            McapLogger::new(Cursor::new(Vec::new()), &SinkMeta::default(), McapOptions::default()).unwrap();
        let (stats, w) = l.finish().unwrap();
        let bytes = w.into_inner();
        assert_eq!(stats.total_messages, 0);
        let summary = ::mcap::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(summary.stats.as_ref().map(|s| s.message_count), Some(0));
        assert!(summary.chunk_indexes.is_empty() && summary.channels.is_empty());
        assert_eq!(::mcap::MessageStream::new(&bytes).unwrap().count(), 0);
        let e = ins_serial::mcap::read_mcap(&bytes, "e.mcap", &Default::default()).unwrap_err();
        assert!(e.to_string().contains("no /ins/raw or /ins/input sample"), "{e}");
    }

    /// At 12.8 Hz over 128 Hz outputs (times exact in binary): the input and CDR channels get every
    /// sample; the derived channels every tenth and the last; `/ins/state`
    /// besides the outputs on both sides of every change of its flags.
    #[test]
    fn derived_channels_follow_the_viz_rate() {
        let opts = McapOptions { viz_rate_hz: 12.8, ..Default::default() };
        let mut l = McapLogger::new(Cursor::new(Vec::new()), &SinkMeta::default(), opts).unwrap();
        let n = 95;
        let outs: Vec<Output> = (0..n)
            .map(|k| {
                let mut o = output(k);
                o.time_s = k as f64 / 128.0;
                o.mag_ut = None;
                o.still = (30..41).contains(&k); // one still interval
                o.calibrating = false;
                o
            })
            .collect();
        for (k, o) in outs.iter().enumerate() {
            l.write_input(&record(k as u64)).unwrap();
            l.write(o).unwrap();
        }
        let (stats, w) = l.finish().unwrap();
        let bytes = w.into_inner();
        let mut index = BTreeMap::<String, Vec<u64>>::new();
        for m in ::mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            let k = match m.channel.topic.as_str() {
                TOPIC_IMU => m.log_time / 7_812_500,
                TOPIC_RAW | TOPIC_INPUT => continue,
                TOPIC_POSE | TOPIC_TF => {
                    let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                    let ns = v["timestamp"]["sec"].as_u64().unwrap() * 1_000_000_000
                        + v["timestamp"]["nsec"].as_u64().unwrap();
                    ns / 7_812_500
                }
                _ => serde_json::from_slice::<serde_json::Value>(&m.data).unwrap()["index"].as_u64().unwrap(),
            };
            index.entry(m.channel.topic.clone()).or_default().push(k);
        }
        assert_eq!(stats.messages[TOPIC_INPUT], n);
        assert_eq!(stats.messages[TOPIC_RAW], n);
        assert_eq!(index[TOPIC_IMU], (0..n).collect::<Vec<_>>());
        let every_tenth: Vec<u64> = (0..n).step_by(10).chain([n - 1]).collect();
        for topic in [TOPIC_ATTITUDE, TOPIC_NAVIGATION, TOPIC_POSE, TOPIC_TF] {
            assert_eq!(index[topic], every_tenth, "{topic}");
        }
        // still from 30 to 40: 29 | 30 and 40 | 41 on both sides of the steps
        // (30 and 40 are on the 10 Hz grid already)
        assert_eq!(index[TOPIC_STATE], [0, 10, 20, 29, 30, 40, 41, 50, 60, 70, 80, 90, 94]);
        assert!(!stats.messages.contains_key(TOPIC_MAG));
        let total: u64 = stats.messages.values().sum();
        assert_eq!(total, stats.total_messages);
    }

    /// The two-thread file sink writes the very bytes the one-thread logger
    /// does, and reports the file size.
    #[test]
    fn file_sink_writes_what_the_logger_writes() {
        let opts =
            McapOptions { chunk_size: 8192, flush_interval: Duration::from_secs(3600), ..Default::default() };
        let mut l = McapLogger::new(Cursor::new(Vec::new()), &SinkMeta::default(), opts.clone()).unwrap();
        let path = std::env::temp_dir().join(format!("ins-mcap-sink-{}.mcap", std::process::id()));
        let mut f = McapFileSink::create(&path, &SinkMeta::default(), opts).unwrap();
        for k in 0..1000 {
            l.write_input(&record(k)).unwrap();
            l.write(&output(k)).unwrap();
            f.input(&record(k)).unwrap();
            f.output(&output(k)).unwrap();
            if k % 300 == 0 {
                f.idle().unwrap();
            }
        }
        let (a, w) = l.finish().unwrap();
        let b = f.close().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert_eq!(b.bytes, bytes.len() as u64);
        assert_eq!((a.messages, a.payload_bytes), (b.messages, b.payload_bytes));
        assert!(w.into_inner() == bytes, "identical files");
    }

    /// A writer that refuses to seek (but tells its position): the logger
    /// only appends.
    struct AppendOnly(Vec<u8>);

    impl Write for AppendOnly {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Seek for AppendOnly {
        fn seek(&mut self, to: std::io::SeekFrom) -> std::io::Result<u64> {
            match to {
                std::io::SeekFrom::Current(0) => Ok(self.0.len() as u64),
                _ => Err(std::io::Error::other("the logger must not seek")),
            }
        }
    }

    /// Issue 20 #6: the logger only appends whole records, so a file killed at
    /// any byte is a valid prefix plus at most one unfinished record, and
    /// `read_mcap` gets every input of the chunks completed before the cut,
    /// in order. Chunks close after `chunk_span` of log time (here 100 inputs).
    #[test]
    fn a_file_cut_at_any_byte_reads_every_completed_chunk() {
        use ::mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
        for compression in [Compression::Lz4, Compression::None] {
            let opts = McapOptions {
                compression,
                chunk_span: Duration::from_millis(1163), // 100 inputs at 86 Hz
                flush_interval: Duration::from_secs(3600),
                ..Default::default()
            };
            let mut l = McapLogger::new(AppendOnly(Vec::new()), &SinkMeta::default(), opts).unwrap();
            let n = 600;
            for k in 0..n {
                l.write_input(&record(k)).unwrap();
                l.write(&output(k)).unwrap();
            }
            let (stats, w) = l.finish().unwrap();
            let bytes = w.0;
            assert!(stats.chunks >= 5, "{} chunks", stats.chunks);
            // where each chunk ends, and the inputs written before that end
            let summary = ::mcap::Summary::read(&bytes).unwrap().unwrap();
            let mut ends = Vec::new();
            for ci in &summary.chunk_indexes {
                let idx = summary.read_message_indexes(&bytes, ci).unwrap();
                let (_, inputs) = idx.iter().find(|(c, _)| c.topic == TOPIC_INPUT).unwrap();
                let times: Vec<u64> = inputs.iter().map(|e| e.log_time).collect();
                let span = times.iter().max().unwrap() - times.iter().min().unwrap();
                assert!(span < 1_163_000_000, "a chunk's inputs span {span} ns");
                ends.push(((ci.chunk_start_offset + ci.chunk_length) as usize, inputs.len()));
            }
            let first_end = ends[0].0;
            // 150 cuts spread over the file, and both sides of every chunk's end
            let mut cuts: Vec<usize> = (first_end - 50..bytes.len()).step_by(bytes.len() / 150).collect();
            cuts.extend(ends.iter().flat_map(|&(e, _)| [e - 1, e, e + 1]));
            for cut in cuts {
                let prefix = &bytes[..cut];
                let expect: usize = ends.iter().filter(|&&(e, _)| e <= cut).map(|&(_, k)| k).sum();
                if expect == 0 {
                    let e = ins_serial::mcap::read_mcap(prefix, "cut.mcap", &Default::default()).unwrap_err();
                    assert!(e.to_string().contains("before the first complete chunk"), "{e}");
                    continue;
                }
                let rec = ins_serial::mcap::read_mcap(prefix, "cut.mcap", &Default::default()).unwrap();
                assert_eq!(rec.records.len(), expect, "cut at {cut} of {}", bytes.len());
                for (k, r) in rec.records.iter().enumerate() {
                    let want = record(k as u64);
                    assert_eq!((r.line, r.raw, r.sample.time_s), (want.line, want.raw, want.sample.time_s));
                }
                if cut < bytes.len() {
                    assert_eq!(rec.rejected_counts.iter().collect::<Vec<_>>(), [("mcap_truncated", 1)]);
                }
                // the prefix is whole records plus at most one unfinished one
                let t = ins_serial::mcap::truncation(prefix).unwrap();
                let mut reader = LinearReader::new_with_options(
                    LinearReaderOptions::default().with_skip_end_magic(true).with_validate_chunk_crcs(true),
                );
                let mut input = &prefix[..t.readable_bytes as usize];
                while let Some(event) = reader.next_event() {
                    match event.unwrap() {
                        LinearReadEvent::ReadRequest(n) => {
                            let k = n.min(input.len());
                            reader.insert(k).copy_from_slice(&input[..k]);
                            input = &input[k..];
                            reader.notify_read(k);
                            if k == 0 {
                                break;
                            }
                        }
                        LinearReadEvent::Record { .. } => {}
                    }
                }
            }
        }
    }

    /// Log times: sensor time; epoch from a start time at the first input;
    /// the host clock for live inputs, and their outputs get their input's.
    #[test]
    fn log_times_follow_the_clock() {
        let t = [2.5, 2.51, 2.52, 2.53];
        let mut s = LogTimes::new(LogClock::Sensor);
        assert_eq!(s.input(2.5, None), 2_500_000_000);
        assert_eq!(s.input(-1.0, None), 0);
        let start = 1_798_174_200_000_000_000;
        let mut s = LogTimes::new(LogClock::Start { unix_ns: start });
        assert_eq!(s.input(t[0], None), start);
        assert_eq!(s.input(t[1], None), start + 10_000_000);
        assert_eq!(s.output(t[0]), start);
        assert_eq!(s.input(1.5, None), start - 1_000_000_000, "time going back stays an epoch time");
        let origin = start;
        let mut h = LogTimes::new(LogClock::Host { origin_unix_ns: origin });
        // arrivals 3 ms late, with jitter; outputs come later, in order
        let arrivals = [1_003_000_000, 1_013_500_000, 1_022_900_000, 1_033_000_000];
        for (ti, a) in t.iter().zip(arrivals) {
            assert_eq!(h.input(*ti, Some(a)), origin + a);
        }
        assert_eq!(h.output(t[0]), origin + arrivals[0]);
        // t[1]'s output lost: t[2] still finds its own input
        assert_eq!(h.output(t[2]), origin + arrivals[2]);
        // an output without a pending input: its sensor time at the latest offset
        assert_eq!(h.output(2.54), origin + arrivals[3] + 10_000_000);
        assert_eq!(h.pending.len(), 1, "t[3] waits for its output");
    }

    /// `/ins/step`: one message per output that took a step, whatever the
    /// visualization rate, at the output's log time, with what the step was.
    #[test]
    fn every_step_event_is_one_message() {
        let step = |k: u64| {
            (k % 7 == 3).then(|| ins_core::pdr::StepEvent {
                time_s: output(k).time_s - 0.05,
                length_m: 0.5 + 0.01 * k as f64,
                heading_rad: std::f64::consts::FRAC_PI_2, // north
                bounded: k == 10,
                steps: if k == 3 { 4 } else { 1 },
                distance_m: if k == 3 { 2.0 } else { 0.5 + 0.01 * k as f64 },
            })
        };
        let opts = McapOptions { viz_rate_hz: 1.0, ..Default::default() };
        let mut l = McapLogger::new(Cursor::new(Vec::new()), &SinkMeta::default(), opts).unwrap();
        for k in 0..60 {
            l.write_input(&record(k)).unwrap();
            let carried =
                if k < 30 { ins_core::mount::Carried::Hand } else { ins_core::mount::Carried::Foot };
            l.write(&Output { step: step(k), carried, ..output(k) }).unwrap();
        }
        let (stats, w) = l.finish().unwrap();
        let bytes = w.into_inner();
        let want: Vec<u64> = (0..60).filter(|&k| step(k).is_some()).collect();
        assert_eq!(stats.messages[TOPIC_STEP], want.len() as u64);
        let mut got = Vec::new();
        for m in ::mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            if m.channel.topic != TOPIC_STEP {
                continue;
            }
            assert_eq!(m.channel.message_encoding, "json");
            assert_eq!(m.channel.schema.as_ref().unwrap().name, "ins.Step");
            let text = std::str::from_utf8(&m.data).unwrap();
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let k = v["index"].as_u64().unwrap();
            let (o, e) = (output(k), step(k).unwrap());
            assert_eq!(m.log_time, nanos(o.time_s));
            assert_eq!(exact(text, "time_s"), [o.time_s]);
            assert_eq!(exact(text, "step_time_s"), [e.time_s], "step time in full precision");
            assert_eq!(v["length_m"].as_f64().map(|x| x as f32), Some(e.length_m as f32));
            assert_eq!(v["heading_deg"].as_f64(), Some(0.0), "north is azimuth 0: {text}");
            assert_eq!(v["steps"], e.steps);
            assert_eq!(v["distance_m"].as_f64().map(|x| x as f32), Some(e.distance_m as f32));
            assert_eq!(v["bounded"], k == 10);
            assert_eq!(v["mount"], if k < 30 { "hand" } else { "foot" });
            assert_eq!(v["position_enu_m"][0].as_f64().map(|x| x as f32), Some(o.position_m.x as f32));
            got.push(k);
        }
        assert_eq!(got, want);
    }

    /// The JSON schemas are JSON, and every field the logger writes is one of
    /// their properties (and every required property is written).
    #[test]
    fn schemas_describe_the_messages() {
        let mut l =
            McapLogger::new(Cursor::new(Vec::new()), &SinkMeta::default(), McapOptions::default()).unwrap();
        l.write_input(&record(1)).unwrap();
        let step =
            ins_core::pdr::StepEvent { steps: 1, length_m: 0.7, distance_m: 0.7, ..Default::default() };
        l.write(&Output { step: Some(step), ..output(1) }).unwrap();
        let (_, w) = l.finish().unwrap();
        let mut topics = std::collections::BTreeSet::new();
        let bytes = w.into_inner();
        for m in ::mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            let schema = m.channel.schema.as_ref().unwrap();
            if schema.encoding != "jsonschema" {
                continue;
            }
            topics.insert(m.channel.topic.clone());
            let s: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let props = s["properties"].as_object().unwrap();
            for k in v.as_object().unwrap().keys() {
                assert!(props.contains_key(k), "{}: {k} not in the schema", m.channel.topic);
            }
            for k in s["required"].as_array().map(Vec::as_slice).unwrap_or_default() {
                assert!(v.get(k.as_str().unwrap()).is_some(), "{}: required {k} missing", m.channel.topic);
            }
        }
        assert!(topics.contains(TOPIC_STEP), "{topics:?}");
    }
}
