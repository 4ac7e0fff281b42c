//! The rerun viewer sink (Cargo feature `rerun`): the IMU as an oriented box
//! moving along its trajectory, a heading arrow, and a time series for every
//! quantity of the thesis' Table 7.2, on the `sensor_time` timeline (seconds
//! of sensor time), with a default blueprint (docs/rerun.md).
//!
//! Frames are batched and sent as columns (`send_columns`, one chunk per
//! entity per batch): far cheaper than a `log` call per quantity per sample.
//! The sink runs behind a dropping queue ([`super::QueueOptions::viewer`]).
//!
//! Entity paths (units in docs/rerun.md):
//! - `world` (ENU, right-handed, Z up): `world/imu` (transform: position and
//!   attitude), `world/imu/cube` (the box, body axes), `world/heading` (arrow
//!   along the body x axis projected on the horizontal plane),
//!   `world/trajectory` (one line strip, the path so far: it grows with every
//!   batch; at most [`TRAJECTORY_POINTS`] points while the run goes on, every
//!   point at the end), `world/steps` (a point at the position after every
//!   step event of the dead reckoning, the steps so far, thinned alike);
//! - `plots/step_length` (a row per step event, at its output's time: the
//!   step's length);
//! - `plots/raw/{acc,gyr,mag}` (input before calibration),
//!   `plots/calibrated/{acc,gyr,mag}`, `plots/enu_acc/{before_kf,after_kf}`,
//!   `plots/euler`, `plots/velocity`, `plots/position`, `plots/heading`,
//!   `plots/state/{still,sillystatus,network_raw,network_filtered}`.

use super::mcap::heading_deg;
use super::{FrameSink, RateLimiter, RerunStats, SinkMeta};
use anyhow::Context;
use ins_core::Output;
use ins_serial::Record;
use rerun::external::re_log_encoding::{Encoder, EncodingOptions};
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_log_types::LogMsg;
use rerun::external::re_sdk_types::blueprint::archetypes as bp;
use rerun::external::re_sdk_types::blueprint::components::ContainerKind;
use rerun::sink::SinkFlushError;
use rerun::{RecordingStream, TimeColumn};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, mpsc};
use std::thread::JoinHandle;

/// The timeline every entity is logged on.
pub const TIMELINE: &str = "sensor_time";
/// Application id of the recordings.
pub const APP_ID: &str = "ins";
/// Frames per column batch: one chunk per entity per batch (with live input
/// the batch also goes whenever the queue runs empty). Larger batches save
/// the `.rrd` encoder an Arrow schema per chunk, but 8192 and 16384 changed
/// neither the sink's CPU nor its drops measurably in `benches/sinks.sh`,
/// and make its work come in longer bursts.
const BATCH: usize = 2048;

const RED: u32 = 0xE0_40_40_FF;
const GREEN: u32 = 0x30_B0_30_FF;
const BLUE: u32 = 0x40_70_E0_FF;
const ORANGE: u32 = 0xF0_A0_20_FF;

/// Every time-series entity: path, series names, colours.
pub const SERIES: [(&str, &[&str]); 18] = [
    ("plots/raw/acc", &["x", "y", "z"]),
    ("plots/raw/gyr", &["x", "y", "z"]),
    ("plots/raw/mag", &["x", "y", "z"]),
    ("plots/calibrated/acc", &["x", "y", "z"]),
    ("plots/calibrated/gyr", &["x", "y", "z"]),
    ("plots/calibrated/mag", &["x", "y", "z"]),
    ("plots/enu_acc/before_kf", &["E", "N", "U"]),
    ("plots/enu_acc/after_kf", &["E", "N", "U"]),
    ("plots/euler", &["roll", "pitch", "yaw"]),
    ("plots/velocity", &["E", "N", "U"]),
    ("plots/position", &["E", "N", "U"]),
    ("plots/heading", &["heading"]),
    ("plots/state/still", &["final state (still = 1)"]),
    ("plots/state/sillystatus", &["SillyStatus (still = 1)"]),
    ("plots/state/network_raw", &["network output"]),
    ("plots/state/network_filtered", &["network output after KF"]),
    ("plots/state/calibrating", &["start-up calibration"]),
    ("plots/distance", &["distance from start"]),
];

// Indices into SERIES (and into the columns of a batch).
const RAW_ACC: usize = 0;
const RAW_GYR: usize = 1;
const RAW_MAG: usize = 2;
const CAL_ACC: usize = 3;
const CAL_GYR: usize = 4;
const CAL_MAG: usize = 5;
const ENU_BEFORE: usize = 6;
const ENU_AFTER: usize = 7;
const EULER: usize = 8;
const VELOCITY: usize = 9;
const POSITION: usize = 10;
const HEADING: usize = 11;
const STILL: usize = 12;
const SILLY: usize = 13;
const NN_RAW: usize = 14;
const NN_FILTERED: usize = 15;
const CALIBRATING: usize = 16;
const DISTANCE: usize = 17;

/// Entity of the step length series: one row per step event.
pub const STEP_LENGTH: &str = "plots/step_length";
/// Entity of the step positions.
pub const STEPS: &str = "world/steps";

/// One batch: the times and, per series of [`SERIES`], its values.
struct Columns {
    t: Vec<f64>,
    v: Vec<Vec<f64>>,
}

impl Default for Columns {
    fn default() -> Self {
        Columns { t: Vec::with_capacity(BATCH), v: vec![Vec::new(); SERIES.len()] }
    }
}

impl Columns {
    fn push(&mut self, series: usize, xs: &[f64]) {
        self.v[series].extend_from_slice(xs);
    }
    fn clear(&mut self) {
        self.t.clear();
        for v in &mut self.v {
            v.clear();
        }
    }
}

/// The rerun sink: a recording stream and the batch being built.
pub struct RerunSink {
    rec: RecordingStream,
    stats: RerunStats,
    rrd: Option<PathBuf>,
    /// The first error of the `.rrd` writer thread.
    rrd_error: Option<Arc<Mutex<Option<String>>>>,
    inputs: Columns,
    outputs: Columns,
    viz: RateLimiter,
    /// Times of the rate-limited rows (transform, arrow, trajectory).
    viz_t: Vec<f64>,
    /// The last output when the rate limiter skipped it (logged at the end).
    skipped: Option<Output>,
    translations: Vec<[f32; 3]>,
    rotations: Vec<[f32; 4]>,
    heading_vec: Vec<[f32; 3]>,
    /// Every trajectory point so far (at the visualization rate).
    trajectory: Vec<[f32; 3]>,
    /// Whether the last strip logged was thinned (then `finish` logs it whole).
    thinned: bool,
    start: Option<[f64; 3]>,
    /// Step events of this batch: output time and step length.
    step_t: Vec<f64>,
    step_len: Vec<f64>,
    /// The position after every step so far.
    step_points: Vec<[f32; 3]>,
    /// Whether the last step points logged were thinned.
    steps_thinned: bool,
}

fn uuid_for(name: &str) -> [u8; 16] {
    // stable, distinct ids for the blueprint (FNV-1a over the name, twice)
    let mut out = [0u8; 16];
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for (k, chunk) in out.chunks_mut(8).enumerate() {
        for b in name.bytes().chain([k as u8]) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        chunk.copy_from_slice(&h.to_le_bytes());
    }
    out[6] = (out[6] & 0x0f) | 0x40; // version 4 layout
    out[8] = (out[8] & 0x3f) | 0x80;
    out
}

fn uuid_string(b: &[u8; 16]) -> String {
    let hex: String = b.iter().map(|x| format!("{x:02x}")).collect();
    format!("{}-{}-{}-{}-{}", &hex[0..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32])
}

enum RrdCmd {
    Msg(Box<LogMsg>),
    Flush(mpsc::SyncSender<()>),
}

/// The `.rrd` file: rerun's encoder on a thread of its own (`ins-rrd-write`),
/// writing the messages **uncompressed**. rerun's own `FileSink` compresses
/// every message with lz4, which was the largest cost of the rerun sink (a
/// fifth of a replay's CPU in perf) for files only about a quarter smaller:
/// the f64 series barely compress. The viewer and rerun's decoder read both.
struct RrdFile {
    tx: Mutex<Option<mpsc::Sender<RrdCmd>>>,
    handle: Mutex<Option<JoinHandle<()>>>,
    error: Arc<Mutex<Option<String>>>,
}

impl RrdFile {
    fn create(path: &Path) -> anyhow::Result<RrdFile> {
        let file =
            std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let mut enc = Encoder::new_eager(
            rerun::external::re_build_info::CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_UNCOMPRESSED,
            // small: the encoder's messages (tens to hundreds of kB) bypass
            // the buffer instead of being copied through it
            std::io::BufWriter::with_capacity(16 << 10, file),
        )
        .with_context(|| format!("cannot start {}", path.display()))?;
        let (tx, rx) = mpsc::channel::<RrdCmd>();
        let error = Arc::new(Mutex::new(None));
        let err = Arc::clone(&error);
        let name = path.display().to_string();
        let handle = std::thread::Builder::new()
            .name("ins-rrd-write".into())
            .spawn(move || {
                let fail = |e: String| {
                    if let Ok(mut g) = err.lock() {
                        g.get_or_insert(format!("{name}: {e}"));
                    }
                };
                for cmd in rx {
                    match cmd {
                        RrdCmd::Msg(m) => {
                            if let Err(e) = enc.append(&m) {
                                fail(e.to_string());
                                return;
                            }
                        }
                        RrdCmd::Flush(done) => {
                            if let Err(e) = enc.flush_blocking() {
                                fail(e.to_string());
                            }
                            let _ = done.send(());
                        }
                    }
                }
                if let Err(e) = enc.finish() {
                    fail(e.to_string());
                }
                if let Err(e) = enc.flush_blocking() {
                    fail(e.to_string());
                }
            })
            .context("cannot start the rrd writer thread")?;
        Ok(RrdFile { tx: Mutex::new(Some(tx)), handle: Mutex::new(Some(handle)), error })
    }
}

impl rerun::sink::LogSink for RrdFile {
    fn send(&self, msg: LogMsg) {
        if let Ok(g) = self.tx.lock()
            && let Some(tx) = g.as_ref()
        {
            let _ = tx.send(RrdCmd::Msg(Box::new(msg)));
        }
    }

    /// Waits for the writer thread whatever `_timeout` says: every frame is
    /// kept (its errors are reported by [`RerunSink::finish`]).
    fn flush_blocking(&self, _timeout: std::time::Duration) -> Result<(), SinkFlushError> {
        let (done, wait) = mpsc::sync_channel(1);
        let sent =
            self.tx.lock().ok().and_then(|g| g.as_ref().map(|tx| tx.send(RrdCmd::Flush(done)).is_ok()));
        if sent == Some(true) {
            let _ = wait.recv();
        }
        Ok(())
    }

    /// The file ends with a footer (rerun's index of the chunks) written when
    /// the sink is dropped.
    fn defers_finalization_to_shutdown(&self) -> bool {
        true
    }
}

impl Drop for RrdFile {
    fn drop(&mut self) {
        if let Ok(mut g) = self.tx.lock() {
            g.take(); // the thread finishes the file and ends
        }
        if let Some(h) = self.handle.lock().ok().and_then(|mut g| g.take()) {
            let _ = h.join();
        }
    }
}

/// Log the default layout into a blueprint stream and send it with `rec`.
fn send_blueprint(rec: &RecordingStream) -> anyhow::Result<()> {
    let (bp_rec, storage) = rerun::RecordingStreamBuilder::new(APP_ID).blueprint().memory()?;
    bp_rec.set_time_sequence("blueprint", 0);
    let view = |name: &str, class: &str, origin: &str| -> anyhow::Result<String> {
        let path = format!("view/{}", uuid_string(&uuid_for(name)));
        bp_rec.log(
            path.as_str(),
            &bp::ViewBlueprint::new(class)
                .with_display_name(name)
                .with_space_origin(origin)
                .with_visible(true),
        )?;
        bp_rec.log(format!("{path}/ViewContents"), &bp::ViewContents::new(["$origin/**"]))?;
        Ok(path)
    };
    let container = |name: &str,
                     kind: ContainerKind,
                     contents: &[String],
                     grid: Option<u32>|
     -> anyhow::Result<(String, [u8; 16])> {
        let id = uuid_for(name);
        let path = format!("container/{}", uuid_string(&id));
        let mut c = bp::ContainerBlueprint::new(kind)
            .with_display_name(name)
            .with_contents(contents.iter().map(String::as_str))
            .with_visible(true);
        if let Some(n) = grid {
            c = c.with_grid_columns(n);
        }
        bp_rec.log(path.as_str(), &c)?;
        Ok((path, id))
    };
    let cube = view("IMU (cube view) and trajectory, ENU [m]", "3D", "/world")?;
    let state = view("State and network output", "TimeSeries", "/plots/state")?;
    let left = container("left", ContainerKind::Vertical, &[cube, state], None)?.0;
    let mut plots = Vec::new();
    for (name, origin) in [
        ("Raw acceleration [g]", "/plots/raw/acc"),
        ("Calibrated acceleration [g]", "/plots/calibrated/acc"),
        ("ENU acceleration [m/s²]", "/plots/enu_acc/before_kf"),
        ("ENU acceleration after KF [m/s²]", "/plots/enu_acc/after_kf"),
        ("Raw rotation rate [deg/s]", "/plots/raw/gyr"),
        ("Calibrated rotation rate [deg/s]", "/plots/calibrated/gyr"),
        ("Raw magnetic field [µT]", "/plots/raw/mag"),
        ("Calibrated magnetic field [µT]", "/plots/calibrated/mag"),
        ("Euler angles [deg]", "/plots/euler"),
        ("Velocity ENU [m/s]", "/plots/velocity"),
        ("Position ENU [m]", "/plots/position"),
        ("Heading [deg]", "/plots/heading"),
        ("Step length [m]", "/plots/step_length"),
    ] {
        plots.push(view(name, "TimeSeries", origin)?);
    }
    let grid = container("Table 7.2", ContainerKind::Grid, &plots, Some(3))?.0;
    let (_, root) = container("root", ContainerKind::Horizontal, &[left, grid], None)?;
    bp_rec.log(
        "viewport",
        &bp::ViewportBlueprint::new()
            .with_root_container(rerun::external::re_sdk_types::datatypes::Uuid { bytes: root })
            .with_auto_layout(false)
            .with_auto_views(false),
    )?;
    let id = bp_rec.store_info().map(|i| i.store_id).context("blueprint stream is disabled")?;
    let msgs = storage.take();
    rec.send_blueprint(msgs, BlueprintActivationCommand::make_active(id));
    Ok(())
}

impl RerunSink {
    /// Open the stream: `viewer` is `Some("spawn")` (spawn or reuse a viewer
    /// on the default port), `Some(URL)` (connect), or `None`; `rrd` a file to save.
    /// `viz_rate_hz` limits the transform, the heading arrow and the
    /// trajectory (0 = every output; the time series get every frame).
    pub fn open(
        viewer: Option<&str>,
        rrd: Option<&Path>,
        meta: &SinkMeta,
        viz_rate_hz: f64,
    ) -> anyhow::Result<RerunSink> {
        let mut sinks: Vec<Box<dyn rerun::sink::LogSink>> = Vec::new();
        let mut targets = Vec::new();
        if let Some(v) = viewer {
            let url = if v == "spawn" {
                let opts = rerun::SpawnOptions::default();
                rerun::spawn(&opts).context(
                    "cannot spawn the rerun viewer (is `rerun` 0.36 on PATH? `pip install rerun-sdk==0.36.3` \
                     or `cargo install rerun-cli@0.36.3`)",
                )?;
                format!("rerun+http://{}/proxy", opts.connect_addr())
            } else {
                v.to_string()
            };
            let rerun::external::re_uri::RedapUri::Proxy(uri) =
                url.parse().with_context(|| format!("bad rerun URL {url:?}"))?
            else {
                anyhow::bail!("bad rerun URL {url:?}: expected rerun+http://HOST:PORT/proxy");
            };
            sinks.push(Box::new(rerun::sink::GrpcSink::new(uri)));
            targets.push(url);
        }
        let mut rrd_error = None;
        if let Some(p) = rrd {
            let file = RrdFile::create(p)?;
            rrd_error = Some(Arc::clone(&file.error));
            sinks.push(Box::new(file));
            targets.push(p.display().to_string());
        }
        let rec = rerun::RecordingStreamBuilder::new(APP_ID)
            .recording_name(format!("{} ({})", meta.source, meta.mode))
            .set_sinks(sinks)?;
        send_blueprint(&rec)?;
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        rec.log_static(
            "world/imu/cube",
            &rerun::Boxes3D::from_half_sizes([(0.15, 0.09, 0.03)])
                .with_colors([rerun::Color::from_u32(ORANGE)])
                .with_fill_mode(rerun::FillMode::Solid)
                .with_labels(["IMU"]),
        )?;
        rec.log_static("world/imu", &rerun::TransformAxes3D::new(0.3))?;
        rec.log_static(
            STEP_LENGTH,
            &rerun::SeriesPoints::new()
                .with_names(["step length"])
                .with_colors([rerun::Color::from_u32(ORANGE)])
                .with_marker_sizes([3.0]),
        )?;
        for (path, names) in SERIES {
            let colors: Vec<rerun::Color> = match names.len() {
                3 => [RED, GREEN, BLUE].into_iter().map(rerun::Color::from_u32).collect(),
                _ => vec![rerun::Color::from_u32(match path {
                    "plots/state/still" | "plots/state/sillystatus" => RED,
                    "plots/state/network_raw" => GREEN,
                    "plots/state/network_filtered" => BLUE,
                    _ => ORANGE,
                })],
            };
            rec.log_static(
                path,
                &rerun::SeriesLines::new().with_names(names.iter().copied()).with_colors(colors),
            )?;
        }
        Ok(RerunSink {
            rec,
            stats: RerunStats { targets, ..Default::default() },
            rrd: rrd.map(Path::to_path_buf),
            rrd_error,
            inputs: Columns::default(),
            outputs: Columns::default(),
            viz: RateLimiter::new(viz_rate_hz),
            viz_t: Vec::new(),
            skipped: None,
            translations: Vec::new(),
            rotations: Vec::new(),
            heading_vec: Vec::new(),
            trajectory: Vec::new(),
            thinned: false,
            start: None,
            step_t: Vec::new(),
            step_len: Vec::new(),
            step_points: Vec::new(),
            steps_thinned: false,
        })
    }

    /// Send `v` (`rows` rows of equal length) against the time column `time`.
    fn send_scalars(
        &self,
        time: &TimeColumn,
        rows: usize,
        path: &'static str,
        v: &[f64],
    ) -> anyhow::Result<()> {
        if rows == 0 || v.is_empty() || !v.len().is_multiple_of(rows) {
            return Ok(());
        }
        let per = v.len() / rows;
        self.rec.send_columns(
            path,
            [time.clone()],
            rerun::Scalars::new(v.iter().copied()).columns(std::iter::repeat_n(per, rows))?,
        )?;
        Ok(())
    }

    /// Send the batch built so far (the time column is built once per batch
    /// and shared by every entity).
    pub fn flush_batch(&mut self) -> anyhow::Result<()> {
        if !self.inputs.t.is_empty() {
            let time = TimeColumn::new_duration_secs(TIMELINE, self.inputs.t.iter().copied());
            let rows = self.inputs.t.len();
            for (k, v) in self.inputs.v.iter().enumerate() {
                self.send_scalars(&time, rows, SERIES[k].0, v)?;
            }
            self.inputs.clear();
            self.stats.batches += 1;
        }
        if !self.outputs.t.is_empty() {
            let t = &self.outputs.t;
            let time_column = TimeColumn::new_duration_secs(TIMELINE, t.iter().copied());
            for (k, v) in self.outputs.v.iter().enumerate() {
                // series that are absent (no network) have fewer values: skip them
                if v.len() >= t.len() {
                    self.send_scalars(&time_column, t.len(), SERIES[k].0, v)?;
                }
            }
            self.outputs.clear();
            self.stats.batches += 1;
        }
        self.flush_steps()?;
        if self.viz_t.is_empty() {
            return Ok(());
        }
        let time_column = TimeColumn::new_duration_secs(TIMELINE, self.viz_t.iter().copied());
        let time = || [time_column.clone()];
        self.rec.send_columns(
            "world/imu",
            time(),
            rerun::Transform3D::update_fields()
                .with_many_translation(self.translations.iter().copied())
                .with_many_quaternion(self.rotations.iter().map(|q| rerun::Quaternion::from_xyzw(*q)))
                .columns_of_unit_batches()?,
        )?;
        self.rec.send_columns(
            "world/heading",
            time(),
            rerun::Arrows3D::update_fields()
                .with_vectors(self.heading_vec.iter().copied())
                .with_origins(self.translations.iter().copied())
                .columns_of_unit_batches()?,
        )?;
        // the trajectory: one entity, the whole path so far (thinned to a
        // bounded size while the run goes on, so the file grows linearly)
        self.trajectory.extend_from_slice(&self.translations);
        if let Some(&t_last) = self.viz_t.last() {
            self.rec.set_duration_secs(TIMELINE, t_last);
            let strip = thin(&self.trajectory, TRAJECTORY_POINTS);
            self.thinned = strip.len() < self.trajectory.len();
            self.log_trajectory(strip)?;
        }
        self.stats.viz_logged += self.viz_t.len() as u64;
        self.viz_t.clear();
        self.translations.clear();
        self.rotations.clear();
        self.heading_vec.clear();
        Ok(())
    }

    /// The step events of the batch: their lengths as a series (every one),
    /// and the points of every step so far (thinned while the run goes on).
    fn flush_steps(&mut self) -> anyhow::Result<()> {
        let Some(&t_last) = self.step_t.last() else { return Ok(()) };
        let time = TimeColumn::new_duration_secs(TIMELINE, self.step_t.iter().copied());
        let rows = self.step_t.len();
        self.send_scalars(&time, rows, STEP_LENGTH, &self.step_len)?;
        self.rec.set_duration_secs(TIMELINE, t_last);
        let points = thin(&self.step_points, TRAJECTORY_POINTS);
        self.steps_thinned = points.len() < self.step_points.len();
        self.log_steps(points)?;
        self.stats.steps_logged += rows as u64;
        self.step_t.clear();
        self.step_len.clear();
        Ok(())
    }

    fn log_steps(&self, points: Vec<[f32; 3]>) -> anyhow::Result<()> {
        self.rec.log(
            STEPS,
            &rerun::Points3D::new(points).with_colors([rerun::Color::from_u32(ORANGE)]).with_radii([0.04]),
        )?;
        Ok(())
    }

    fn log_trajectory(&self, strip: Vec<[f32; 3]>) -> anyhow::Result<()> {
        self.rec.log(
            "world/trajectory",
            &rerun::LineStrips3D::new([strip]).with_colors([rerun::Color::from_u32(BLUE)]),
        )?;
        Ok(())
    }

    fn push_viz(&mut self, row: VizRow) {
        self.viz_t.push(row.t);
        self.translations.push(row.translation);
        self.rotations.push(row.rotation);
        self.heading_vec.push(row.heading);
    }
}

/// One row of the rate-limited entities.
#[derive(Debug, Clone, Copy)]
struct VizRow {
    t: f64,
    translation: [f32; 3],
    rotation: [f32; 4],
    heading: [f32; 3],
}

impl VizRow {
    fn of(o: &Output) -> VizRow {
        let q = o.attitude;
        let x = o.attitude * nalgebra::Vector3::x();
        let h = nalgebra::Vector3::new(x.x, x.y, 0.0);
        let h = if h.norm() > 1e-9 { h.normalize() * 0.5 } else { h };
        VizRow {
            t: o.time_s,
            translation: f32x3(&o.position_m),
            rotation: [q.i as f32, q.j as f32, q.k as f32, q.w as f32],
            heading: f32x3(&h),
        }
    }
}

fn v3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn f32x3(v: &nalgebra::Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

impl FrameSink for RerunSink {
    type Report = RerunStats;

    fn input(&mut self, r: &Record) -> anyhow::Result<()> {
        let s = &r.sample;
        let c = &mut self.inputs;
        c.t.push(s.time_s);
        c.push(RAW_ACC, &v3(&s.acc_g));
        c.push(RAW_GYR, &v3(&s.gyr_dps));
        if let Some(m) = &s.mag_ut {
            c.push(RAW_MAG, &v3(m));
        }
        self.stats.inputs_logged += 1;
        if c.t.len() >= BATCH {
            self.flush_batch()?;
        }
        Ok(())
    }

    fn output(&mut self, o: &Output) -> anyhow::Result<()> {
        let c = &mut self.outputs;
        c.t.push(o.time_s);
        c.push(CAL_ACC, &v3(&o.acc_g));
        c.push(CAL_GYR, &v3(&o.gyr_dps));
        if let Some(m) = &o.mag_ut {
            c.push(CAL_MAG, &v3(m));
        }
        c.push(ENU_BEFORE, &v3(&o.acc_nav_mps2));
        c.push(ENU_AFTER, &v3(&o.acc_nav_filtered_mps2));
        c.push(EULER, &v3(&o.euler_deg()));
        c.push(VELOCITY, &v3(&o.velocity_mps));
        c.push(POSITION, &v3(&o.position_m));
        c.push(HEADING, &[heading_deg(o)]);
        c.push(STILL, &[f64::from(u8::from(o.still))]);
        c.push(SILLY, &[f64::from(u8::from(o.silly_still))]);
        c.push(CALIBRATING, &[f64::from(u8::from(o.calibrating))]);
        if let Some(x) = o.nn_raw {
            c.push(NN_RAW, &[x]);
        }
        if let Some(x) = o.nn_filtered {
            c.push(NN_FILTERED, &[x]);
        }
        let start = *self.start.get_or_insert(v3(&o.position_m));
        let d = o.position_m - nalgebra::Vector3::from(start);
        c.push(DISTANCE, &[d.norm()]);
        if let Some(s) = o.step {
            self.step_t.push(o.time_s);
            self.step_len.push(s.length_m);
            self.step_points.push(f32x3(&o.position_m));
        }
        if self.viz.take(o.time_s) {
            self.push_viz(VizRow::of(o));
            self.skipped = None;
        } else {
            self.skipped = Some(*o);
        }
        self.stats.outputs_logged += 1;
        if self.outputs.t.len() >= BATCH {
            self.flush_batch()?;
        }
        Ok(())
    }

    fn idle(&mut self) -> anyhow::Result<()> {
        self.flush_batch()
    }

    fn finish(mut self) -> anyhow::Result<RerunStats> {
        if let Some(o) = self.skipped.take() {
            self.push_viz(VizRow::of(&o)); // the IMU ends where the run ends
        }
        self.flush_batch()?;
        if self.thinned {
            let all = self.trajectory.clone();
            self.log_trajectory(all)?;
        }
        if self.steps_thinned {
            let all = self.step_points.clone();
            self.log_steps(all)?;
        }
        // Only a viewer can fail the flush (one that went away, say): that is
        // no error of the run, whose `.rrd` the writer thread still finishes
        // (its errors are the ones reported below).
        let _ = self.rec.flush_blocking();
        drop(self.rec);
        if let Some(e) = self.rrd_error.as_ref().and_then(|e| e.lock().ok().and_then(|g| g.clone())) {
            anyhow::bail!("cannot write the rerun recording {e}");
        }
        if let Some(p) = &self.rrd {
            self.stats.rrd_bytes = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        }
        Ok(self.stats)
    }
}

/// Most points of the trajectory strip logged while a run goes on.
pub const TRAJECTORY_POINTS: usize = 4096;

/// At most `max` points of `all`, evenly spaced, the first and the last kept.
pub fn thin(all: &[[f32; 3]], max: usize) -> Vec<[f32; 3]> {
    if all.len() <= max || max < 2 {
        return all.to_vec();
    }
    let step = all.len().div_ceil(max - 1);
    let mut out: Vec<[f32; 3]> = all.iter().step_by(step).copied().collect();
    if let Some(&last) = all.last()
        && out.last() != Some(&last)
    {
        out.push(last);
    }
    out
}

/// Rows per entity path in the recording store of an `.rrd` file (blueprint
/// stores are left out), decoded with rerun's own decoder: what tests and
/// users check a saved recording with.
pub fn rrd_rows(path: &Path) -> anyhow::Result<BTreeMap<String, u64>> {
    use rerun::external::re_log_encoding::Decoder;
    use rerun::external::re_log_types::StoreKind;
    let file = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let decoder = Decoder::<LogMsg>::decode_eager(std::io::BufReader::new(file))
        .with_context(|| format!("{}", path.display()))?;
    let mut rows = BTreeMap::new();
    for msg in decoder {
        let msg = msg.with_context(|| format!("{}: undecodable message", path.display()))?;
        if let LogMsg::ArrowMsg(store, arrow) = &msg {
            if store.kind() != StoreKind::Recording {
                continue;
            }
            let chunk = rerun::log::Chunk::from_arrow_msg(arrow)?;
            *rows.entry(chunk.entity_path().to_string()).or_insert(0) += chunk.num_rows() as u64;
        }
    }
    Ok(rows)
}
