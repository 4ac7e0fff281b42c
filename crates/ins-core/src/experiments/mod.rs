//! The experiments of the thesis' chapter 8 on simulated recordings: cases I–V,
//! the time tables 8.1–8.6 (velocity and position at 5, 10, 30, 60 and 120 s),
//! the square of Table 8.7 and the step-and-stop outputs of Table 8.8, for any
//! set of modes, with the thesis' own numbers ([`thesis`]) side by side.
//!
//! ```text
//! Case ─▶ sim::Scenario ─▶ Simulator (seeded) ─▶ firmware lines (RawSample, millis)
//!      ─▶ the replay's view: Units::to_sample, time from the unwrapped millis
//!      ─▶ one Engine per mode (default configuration, mode set) ─▶ Output per line
//!      ─▶ snapshots at times / after N steps, against the truth ─▶ Tables
//! ```
//!
//! The engine sees exactly what `ins-cli replay` of `ins-cli simulate`'s file
//! sees (the same `RawSample`s, the same time stamps), so every number here can
//! be reproduced with those two commands. Everything is pure and deterministic
//! given the seed; nothing is read or written.
//!
//! Frames: Tables 8.1–8.6 and ours are in ENU (x East, y North, z Up). Table 8.8
//! uses the thesis' axes (x North, y −East, z Up) and heading α = −azimuth of
//! the unit's x axis, so its rows line up with the thesis' (see [`thesis`]).

pub mod table;
pub mod thesis;

pub use table::{Cell, Row, Table};

use crate::attitude::wrap_pi;
use crate::config::{Config, Mode};
use crate::engine::{Engine, EngineError, run_all};
use crate::mount::Mount;
use crate::sim::{
    Scenario, SegmentInfo, SegmentKind, SensorErrors, SimConfig, SimError, SimSample, Simulator, Trajectory,
    Truth,
};
use crate::tdnn::TdnnModel;
use crate::timing::MillisUnwrap;
use crate::types::{Output, Sample};
use crate::units::Units;
use nalgebra::{UnitQuaternion, Vector3};
use std::sync::Arc;
use thesis::{StepRow, TimeRow, Value};

/// Errors running the experiments.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The simulator refused its configuration.
    #[error("simulator: {0}")]
    Sim(#[from] SimError),
    /// The engine refused its configuration (or an ANN mode lacks a model).
    #[error("engine, mode `{mode}`: {source}")]
    Engine {
        /// The mode.
        mode: &'static str,
        /// Why.
        source: EngineError,
    },
    /// A setting is out of range.
    #[error("experiments setting `{field}`: {reason}")]
    Invalid {
        /// The setting.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
}

/// The five cases of chapter 8, and a staircase (not in the thesis).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Case {
    /// 8.1: the IMU stayed still on the table.
    I,
    /// 8.2: still, held in the hand.
    II,
    /// 8.3: held in the hand during step-and-stop motion (the 4 m square, 40 steps).
    III,
    /// 8.4: held in the hand during discontinuous walking.
    IV,
    /// 8.5: held in the hand during fluent walking.
    V,
    /// Not in the thesis: held in the hand, step and stop up a flight of 12
    /// stairs (2.04 m), then on the landing ([`Scenario::Stairs`]): the
    /// vertical channel must follow the climb.
    VI,
}

impl Case {
    /// All cases, in chapter order.
    pub const ALL: [Case; 6] = [Case::I, Case::II, Case::III, Case::IV, Case::V, Case::VI];

    /// The simulated scenario.
    pub fn scenario(self) -> Scenario {
        match self {
            Case::I => Scenario::Table,
            Case::II => Scenario::Hand,
            Case::III => Scenario::StepAndStop,
            Case::IV => Scenario::Discontinuous,
            Case::V => Scenario::Fluent,
            Case::VI => Scenario::Stairs,
        }
    }

    /// Roman numeral, as the thesis names the cases.
    pub fn roman(self) -> &'static str {
        match self {
            Case::I => "I",
            Case::II => "II",
            Case::III => "III",
            Case::IV => "IV",
            Case::V => "V",
            Case::VI => "VI",
        }
    }

    /// The thesis' section.
    pub fn section(self) -> &'static str {
        match self {
            Case::I => "8.1",
            Case::II => "8.2",
            Case::III => "8.3",
            Case::IV => "8.4",
            Case::V => "8.5",
            Case::VI => "(not in the thesis)",
        }
    }

    /// The thesis' section title.
    pub fn title(self) -> &'static str {
        match self {
            Case::I => "IMU stayed still on the table",
            Case::II => "IMU stayed still held in the hand",
            Case::III => "IMU held in the hand during Step and Stop motion",
            Case::IV => "IMU held in the hand during discontinuous walking",
            Case::V => "IMU held in the hand during fluent walking",
            Case::VI => "IMU held in the hand during step and stop up a flight of stairs",
        }
    }

    /// The thesis' time table for this case and mode (Tables 8.1–8.6; the
    /// thesis' "ANN applied" is matched by both ANN modes).
    pub fn thesis_time_table(self, mode: Mode) -> Option<&'static thesis::TimeTable> {
        let k = thesis_column(mode)?;
        match self {
            Case::I => Some([&thesis::TABLE_8_1, &thesis::TABLE_8_2, &thesis::TABLE_8_3][k]),
            Case::II => Some([&thesis::TABLE_8_4, &thesis::TABLE_8_5, &thesis::TABLE_8_6][k]),
            _ => None,
        }
    }
}

impl std::fmt::Display for Case {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.roman())
    }
}

impl std::str::FromStr for Case {
    type Err = String;
    /// `I`..`V`, `1`..`5` or the scenario name (`table`, `hand`, ...).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Case::ALL
            .into_iter()
            .enumerate()
            .find(|(i, c)| {
                s.eq_ignore_ascii_case(c.roman()) || s == (i + 1).to_string() || s == c.scenario().name()
            })
            .map(|(_, c)| c)
            .ok_or_else(|| {
                format!(
                    "unknown case {s:?}; expected I..VI, 1..6 or table, hand, step-and-stop, discontinuous, fluent, stairs"
                )
            })
    }
}

/// Column of the thesis' three modes (UOG, SillyStatus, ANN applied) for a mode.
/// The thesis evaluates "the ANN decision whether the IMU is still or walking
/// supported by SillyStatus" (chapter 8): its "ANN applied" is both ANN rows of
/// Table 7.1.
pub fn thesis_column(mode: Mode) -> Option<usize> {
    match mode {
        Mode::Uog => Some(0),
        Mode::Sillystatus => Some(1),
        Mode::Ann | Mode::AnnSillystatus => Some(2),
        Mode::Zupt | Mode::Eskf => None,
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Seed of the simulated recordings.
    pub seed: u64,
    /// Cases to run.
    pub cases: Vec<Case>,
    /// Modes to run, one engine each (table columns in this order).
    pub modes: Vec<Mode>,
    /// Length of every recording, s. `None`: the longer of 120 s (the last
    /// time of Tables 8.1–8.6) and the scenario's script; past its script the
    /// unit stays still. A shorter value runs faster and drops the later times
    /// and Table 8.8 blocks.
    pub duration_s: Option<f64>,
    /// Sampling times of the time tables, s.
    pub times_s: Vec<f64>,
    /// Engine configuration; each run sets its own `mode`. The targets are
    /// measured in this configuration's mode (the default: `eskf`).
    pub config: Config,
    /// Network model for the ANN modes (and an `eskf` with a network detector).
    pub model: Option<Arc<TdnnModel>>,
    /// Sensor error levels of the simulator.
    pub errors: SensorErrors,
    /// Hand tremor scale of the simulator (1 = its documented level).
    pub tremor_scale: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            seed: 1,
            cases: Case::ALL.to_vec(),
            modes: vec![Mode::Uog, Mode::Sillystatus, Mode::AnnSillystatus, Mode::Eskf],
            duration_s: None,
            times_s: thesis::TIMES_S.to_vec(),
            config: Config::default(),
            model: None,
            errors: SensorErrors::default(),
            tremor_scale: 1.0,
        }
    }
}

impl Settings {
    fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |field, reason: &str| Err(ExperimentError::Invalid { field, reason: reason.into() });
        if self.cases.is_empty() {
            return bad("cases", "no case to run");
        }
        if self.modes.is_empty() {
            return bad("modes", "no mode to run");
        }
        if let Some(d) = self.duration_s
            && !(d.is_finite() && d > 0.0 && d <= 3600.0)
        {
            return bad("duration_s", "must be in (0, 3600] s");
        }
        if !self.times_s.iter().all(|t| t.is_finite() && *t >= 0.0) {
            return bad("times_s", "times must be finite and ≥ 0");
        }
        Ok(())
    }

    /// The modes run: [`Settings::modes`] plus the configuration's own mode
    /// (for the targets) when it is not among them.
    pub fn modes_run(&self) -> Vec<Mode> {
        let mut m = self.modes.clone();
        if !m.contains(&self.config.mode) {
            m.push(self.config.mode);
        }
        m
    }
}

/// One mode's outputs over one recording, one per line (`outputs[k]` belongs to `truth[k]`).
#[derive(Debug, Clone)]
pub struct ModeRun {
    /// The mode.
    pub mode: Mode,
    /// The engine's outputs.
    pub outputs: Vec<Output>,
    /// Cumulative horizontal path length of the estimate up to each output, m.
    pub path_2d_m: Vec<f64>,
}

/// One case: its recording's truth, its script and a run per mode.
#[derive(Debug, Clone)]
pub struct CaseRun {
    /// The case.
    pub case: Case,
    /// Ground truth at each line.
    pub truth: Vec<Truth>,
    /// Cumulative horizontal path length of the truth, m.
    pub truth_path_2d_m: Vec<f64>,
    /// The scripted segments.
    pub segments: Vec<SegmentInfo>,
    /// End of the script, s.
    pub scripted_end_s: f64,
    /// The simulated trajectory (evaluate the truth, or the walker, at any time).
    pub trajectory: Trajectory,
    /// One run per mode, in [`Settings::modes_run`] order.
    pub runs: Vec<ModeRun>,
    /// Case VI: the configuration's mode again with the stance-height
    /// constraint off (`eskf.filter.stance_height.enabled = false`), when
    /// the configuration has it on: what the constraint changes on stairs.
    pub vertical_off: Option<ModeRun>,
    /// Case V: the configuration's mode again with `mount = "hand"` and
    /// `mount = "auto"` (the position from the steps; docs/handheld.md), in
    /// that order, leaving out the configuration's own mount.
    pub mounts: Vec<(Mount, ModeRun)>,
}

/// Everything the experiments produced.
#[derive(Debug, Clone)]
pub struct Experiments {
    /// The settings used.
    pub settings: Settings,
    /// One entry per case.
    pub cases: Vec<CaseRun>,
}

/// The recording of a case, as the firmware sends it.
pub fn simulate(case: Case, settings: &Settings) -> Result<Simulator, ExperimentError> {
    let mut cfg = SimConfig::new(case.scenario()).with_seed(settings.seed).with_errors(settings.errors);
    cfg.tremor_scale = settings.tremor_scale;
    let duration = settings.duration_s.unwrap_or_else(|| 120f64.max(case.scenario().default_duration_s()));
    cfg.duration_s = Some(duration);
    Ok(Simulator::new(cfg)?)
}

/// What `ins-cli replay` makes of the firmware's lines: physical units, and the
/// time from the unwrapped `millis` counter relative to the first line.
pub fn replay_inputs(samples: &[SimSample], units: &Units) -> Vec<Sample> {
    let mut unwrap = MillisUnwrap::new();
    let mut origin = None;
    samples
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let t = match s.raw.millis {
                Some(m) => {
                    let ms = unwrap.push(m);
                    let ms0 = *origin.get_or_insert(ms);
                    (ms as f64 - ms0 as f64) / 1000.0
                }
                // the simulator always sends millis; keep a sane clock regardless
                None => k as f64 / 86.0,
            };
            units.to_sample(&s.raw, t)
        })
        .collect()
}

/// Run `inputs` through a fresh engine in `mode`.
pub fn run_mode(
    inputs: &[Sample],
    config: &Config,
    mode: Mode,
    model: Option<&Arc<TdnnModel>>,
) -> Result<Vec<Output>, ExperimentError> {
    let mut cfg = config.clone();
    cfg.mode = mode;
    let err = |source| ExperimentError::Engine { mode: mode.name(), source };
    let mut engine = match model {
        Some(m) => crate::tdnn::engine_with_model(cfg, Arc::clone(m)).map_err(err)?,
        None => Engine::new(cfg).map_err(err)?,
    };
    Ok(run_all(&mut engine, inputs))
}

fn cumulative_path(p: impl Iterator<Item = Vector3<f64>>) -> Vec<f64> {
    let mut last: Option<Vector3<f64>> = None;
    let mut sum = 0.0;
    p.map(|v| {
        if let Some(l) = last {
            sum += (v.x - l.x).hypot(v.y - l.y);
        }
        last = Some(v);
        sum
    })
    .collect()
}

/// Run every case of `settings` in every mode.
pub fn run(settings: &Settings) -> Result<Experiments, ExperimentError> {
    settings.validate()?;
    let modes = settings.modes_run();
    let mut cases = Vec::new();
    for &case in &settings.cases {
        let sim = simulate(case, settings)?;
        let trajectory = sim.trajectory().clone();
        let segments = trajectory.segments();
        let scripted_end_s = trajectory.scripted_end_s();
        let samples: Vec<SimSample> = sim.collect();
        let inputs = replay_inputs(&samples, &settings.config.units);
        let truth: Vec<Truth> = samples.iter().map(|s| s.truth).collect();
        let mut runs = Vec::new();
        for &mode in &modes {
            let outputs = run_mode(&inputs, &settings.config, mode, settings.model.as_ref())?;
            if outputs.len() != truth.len() || outputs.iter().enumerate().any(|(k, o)| o.index != k as u64) {
                return Err(ExperimentError::Invalid {
                    field: "engine",
                    reason: format!(
                        "mode {}: {} outputs for {} lines (one per line expected)",
                        mode.name(),
                        outputs.len(),
                        truth.len()
                    ),
                });
            }
            let path_2d_m = cumulative_path(outputs.iter().map(|o| o.position_m));
            runs.push(ModeRun { mode, outputs, path_2d_m });
        }
        let vertical_off = if case == Case::VI && settings.config.eskf.filter.stance_height.enabled {
            let mut cfg = settings.config.clone();
            cfg.eskf.filter.stance_height.enabled = false;
            let mode = settings.config.mode;
            let outputs = run_mode(&inputs, &cfg, mode, settings.model.as_ref())?;
            let path_2d_m = cumulative_path(outputs.iter().map(|o| o.position_m));
            Some(ModeRun { mode, outputs, path_2d_m })
        } else {
            None
        };
        let mut mounts = Vec::new();
        if case == Case::V {
            for mount in [Mount::Foot, Mount::Hand, Mount::Auto] {
                if mount == settings.config.mount {
                    continue;
                }
                let cfg = Config { mount, ..settings.config.clone() };
                let mode = settings.config.mode;
                let outputs = run_mode(&inputs, &cfg, mode, settings.model.as_ref())?;
                let path_2d_m = cumulative_path(outputs.iter().map(|o| o.position_m));
                mounts.push((mount, ModeRun { mode, outputs, path_2d_m }));
            }
        }
        let truth_path_2d_m = cumulative_path(truth.iter().map(|t| t.position));
        cases.push(CaseRun {
            case,
            truth,
            truth_path_2d_m,
            segments,
            scripted_end_s,
            trajectory,
            runs,
            vertical_off,
            mounts,
        });
    }
    Ok(Experiments { settings: settings.clone(), cases })
}

impl CaseRun {
    /// Case VI: the last line before the walker walks on from the top stair
    /// (after the climb's 12 steps).
    pub fn top_of_stairs_index(&self) -> Option<usize> {
        (self.case == Case::VI)
            .then(|| self.after_steps_s(crate::sim::STAIR_STEPS))
            .flatten()
            .and_then(|t| self.index_at(t))
    }

    /// Index of the last line at or before `t` (true time), if the recording reaches `t`.
    pub fn index_at(&self, t: f64) -> Option<usize> {
        let last = self.truth.last()?;
        // the last line lies within one period of the recording's end
        if t > last.time_s + 0.02 {
            return None;
        }
        let k = self.truth.partition_point(|x| x.time_s <= t + 1e-9);
        Some(k.saturating_sub(1))
    }

    /// The run of a mode.
    pub fn mode(&self, mode: Mode) -> Option<&ModeRun> {
        self.runs.iter().find(|r| r.mode == mode)
    }

    /// Steps walked in the script up to `t`.
    pub fn steps_by(&self, t: f64) -> u32 {
        self.segments
            .iter()
            .filter(|s| s.t1 <= t + 1e-9)
            .map(|s| match s.kind {
                SegmentKind::Walk { steps, .. } => steps,
                _ => 0,
            })
            .sum()
    }

    /// The time at which the walker has finished `n` steps and stands before
    /// walking on: the end of the still periods and turns that follow the walk
    /// that completes step `n`, or the end of the script after the last walk.
    /// `None` when the script has fewer steps (or `n` falls inside a walk).
    pub fn after_steps_s(&self, n: u32) -> Option<f64> {
        let mut done = 0;
        for (i, s) in self.segments.iter().enumerate() {
            if let SegmentKind::Walk { steps, .. } = s.kind {
                done += steps;
                if done == n {
                    let next_walk = self.segments[i + 1..]
                        .iter()
                        .find(|x| matches!(x.kind, SegmentKind::Walk { .. }))
                        .map(|x| x.t0);
                    return Some(next_walk.unwrap_or(self.scripted_end_s));
                }
                if done > n {
                    return None;
                }
            }
        }
        None
    }
}

/// Error of an output against the truth at the same line: (2D, 3D), m.
pub fn position_error(o: &Output, t: &Truth) -> (f64, f64) {
    let d = o.position_m - t.position;
    (d.x.hypot(d.y), d.norm())
}

// ---------------------------------------------------------------- tables

fn mode_label(mode: Mode) -> String {
    match mode {
        Mode::Uog => "UOG".into(),
        Mode::Sillystatus => "SillyStatus".into(),
        Mode::Ann => "ANN".into(),
        Mode::AnnSillystatus => "ANN&SillyStatus".into(),
        Mode::Zupt => "zupt".into(),
        Mode::Eskf => "eskf".into(),
    }
}

fn time_header(t: f64) -> String {
    if (t - t.round()).abs() < 1e-9 { format!("{t:.0}") } else { format!("{t}") }
}

/// The time table of one case and mode (the shape of Tables 8.1–8.6), with the
/// thesis' values in a column beside each time where the thesis has the table.
/// Below the thesis' rows: the truth and the error against it.
pub fn time_table(cr: &CaseRun, run: &ModeRun, times: &[f64]) -> Table {
    let thesis = cr.case.thesis_time_table(run.mode);
    let times: Vec<(usize, f64)> = thesis::TIMES_S
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, t)| times.iter().any(|x| (x - t).abs() < 1e-9))
        .chain(
            times
                .iter()
                .copied()
                .filter(|t| !thesis::TIMES_S.iter().any(|x| (x - t).abs() < 1e-9))
                .map(|t| (usize::MAX, t)),
        )
        .filter(|(_, t)| cr.index_at(*t).is_some())
        .collect();
    let mut columns = Vec::new();
    for (_, t) in &times {
        columns.push(time_header(*t));
        if thesis.is_some() {
            columns.push(format!("thesis {}", time_header(*t)));
        }
    }
    let at: Vec<(usize, usize)> = times.iter().filter_map(|(i, t)| Some((*i, cr.index_at(*t)?))).collect();
    let mut rows = Vec::new();
    let ours = |r: TimeRow, o: &Output| -> f64 {
        let (v, s) = (o.velocity_mps, o.position_m);
        match r {
            TimeRow::Vx => v.x,
            TimeRow::Vy => v.y,
            TimeRow::Vz => v.z,
            TimeRow::Dv => v.norm(),
            TimeRow::Sx => s.x,
            TimeRow::Sy => s.y,
            TimeRow::Sz => s.z,
            TimeRow::Ds => s.norm(),
        }
    };
    for r in TimeRow::ALL {
        let mut cells = Vec::new();
        for &(ti, k) in &at {
            cells.push(Cell::Num(ours(r, &run.outputs[k])));
            if let Some(th) = thesis {
                cells.push(match th.row(r) {
                    Some(v) if ti < 5 => Cell::Thesis(v[ti]),
                    _ => Cell::Empty,
                });
            }
        }
        rows.push(Row { group: None, label: r.label().into(), cells });
    }
    let mut extra: Vec<(String, Vec<f64>)> = Vec::new();
    for (i, axis) in ["x", "y", "z"].into_iter().enumerate() {
        extra.push((
            format!("true s in {axis}-axis [m]"),
            at.iter().map(|&(_, k)| cr.truth[k].position[i]).collect(),
        ));
    }
    extra.push((
        "error |v − v_true| [m/s]".into(),
        at.iter().map(|&(_, k)| (run.outputs[k].velocity_mps - cr.truth[k].velocity).norm()).collect(),
    ));
    extra.push((
        "error |s − s_true| 2D [m]".into(),
        at.iter().map(|&(_, k)| position_error(&run.outputs[k], &cr.truth[k]).0).collect(),
    ));
    extra.push((
        "error |s − s_true| 3D [m]".into(),
        at.iter().map(|&(_, k)| position_error(&run.outputs[k], &cr.truth[k]).1).collect(),
    ));
    for (label, vals) in extra {
        let mut cells = Vec::new();
        for v in vals {
            cells.push(Cell::Num(v));
            if thesis.is_some() {
                cells.push(Cell::Empty);
            }
        }
        rows.push(Row { group: Some("against the simulated truth".into()), label, cells });
    }
    // the thesis' rows come first without a group; give them one once the truth block exists
    for r in rows.iter_mut().take(TimeRow::ALL.len()) {
        r.group = Some("as the thesis' table (ENU: x East, y North, z Up)".into());
    }
    let number = thesis.map(|t| t.number.to_string());
    let id = match &number {
        Some(n) => format!("table-{n}-case-{}-{}", cr.case.roman(), run.mode.name()),
        None => format!("case-{}-{}", cr.case.roman(), run.mode.name()),
    };
    let title = match thesis {
        Some(t) => format!(
            "TABLE {} (regenerated) — case {} ({}), mode {}: {}",
            t.number,
            cr.case.roman(),
            cr.case.scenario().name(),
            run.mode.name(),
            t.caption
        ),
        None => format!(
            "Case {} ({}, thesis {}: {}), mode {}: velocity and position (no thesis table)",
            cr.case.roman(),
            cr.case.scenario().name(),
            cr.case.section(),
            cr.case.title(),
            run.mode.name()
        ),
    };
    let mut notes = Vec::new();
    if let Some(t) = thesis
        && t.rows.len() < TimeRow::ALL.len()
    {
        notes.push(format!("Table {} prints only Δv and Δs (its other values are zero).", t.number));
    }
    Table { id, thesis_number: number, title, label_header: "Time [s]".into(), columns, rows, notes }
}

/// ENU → the thesis' Table 8.8 axes (x North, y −East, z Up).
fn thesis_axes(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.y, -v.x, v.z)
}

/// Heading α of Table 8.8 (−azimuth of the unit's x axis), roll, pitch, degrees.
fn heading_tilt(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let (roll, pitch, yaw) = q.euler_angles();
    // azimuth = 90° − yaw, α = −azimuth
    [wrap_pi(yaw - std::f64::consts::FRAC_PI_2).to_degrees(), roll.to_degrees(), pitch.to_degrees()]
}

struct Snap {
    steps: u32,
    att: [f64; 3],
    a: Vector3<f64>,
    v: Vector3<f64>,
    p: Vector3<f64>,
    s2d: f64,
}

impl Snap {
    fn value(&self, r: StepRow) -> f64 {
        let (a, v, p) = (thesis_axes(&self.a), thesis_axes(&self.v), thesis_axes(&self.p));
        match r {
            StepRow::Heading => self.att[0],
            StepRow::TiltX => self.att[1],
            StepRow::TiltY => self.att[2],
            StepRow::Ax => a.x,
            StepRow::Ay => a.y,
            StepRow::Az => a.z,
            StepRow::Vx => v.x,
            StepRow::Vy => v.y,
            StepRow::Vz => v.z,
            StepRow::Px => p.x,
            StepRow::Py => p.y,
            StepRow::Pz => p.z,
            StepRow::P2d => p.x.hypot(p.y),
            StepRow::P3d => p.norm(),
            StepRow::S2d => self.s2d,
            StepRow::StepLength => {
                if self.steps > 0 {
                    self.s2d / f64::from(self.steps)
                } else {
                    f64::NAN
                }
            }
        }
    }
}

/// The snapshots of Table 8.8 that the recording reaches: (block, line index).
/// The initial block is the first line after the start-up calibration of the
/// first mode; the others are [`CaseRun::after_steps_s`].
pub fn step_snapshots(cr: &CaseRun) -> Vec<(&'static thesis::StepBlock, usize)> {
    let mut out = Vec::new();
    for b in &thesis::TABLE_8_8 {
        let k = if b.steps == 0 {
            cr.runs.first().and_then(|r| r.outputs.iter().position(|o| !o.calibrating))
        } else {
            cr.after_steps_s(b.steps).and_then(|t| cr.index_at(t))
        };
        if let Some(k) = k {
            out.push((b, k));
        }
    }
    out
}

/// Table 8.8 regenerated: the estimated outputs of every mode at the initial
/// state and after 3, 20 and 40 steps, the truth, and the thesis' columns.
pub fn step_table(cr: &CaseRun) -> Table {
    let mut columns: Vec<String> = cr.runs.iter().map(|r| mode_label(r.mode)).collect();
    columns.push("truth".into());
    for h in ["UOG", "SillyStatus", "ANN applied", "expected"] {
        columns.push(format!("thesis {h}"));
    }
    let mut rows = Vec::new();
    for (block, k) in step_snapshots(cr) {
        let t = cr.truth[k];
        let steps = cr.steps_by(t.time_s);
        let group = format!("{} — ours at {:.1} s, {} steps", block.title, t.time_s, steps);
        let truth = Snap {
            steps,
            att: heading_tilt(&t.attitude),
            a: t.acceleration,
            v: t.velocity,
            p: t.position,
            s2d: cr.truth_path_2d_m[k],
        };
        let row_set: &[StepRow] = if block.steps == 0 { &StepRow::INITIAL } else { &StepRow::ALL };
        for &r in row_set {
            let mut cells = Vec::new();
            for run in &cr.runs {
                let o = &run.outputs[k];
                let s = Snap {
                    steps,
                    att: heading_tilt(&o.attitude),
                    a: o.acc_nav_mps2,
                    v: o.velocity_mps,
                    p: o.position_m,
                    s2d: run.path_2d_m[k],
                };
                cells.push(Cell::Num(s.value(r)));
            }
            cells.push(Cell::Num(truth.value(r)));
            let th = block.row(r);
            for i in 0..4 {
                cells.push(th.map_or(Cell::Empty, |v| Cell::Thesis(v[i])));
            }
            rows.push(Row { group: Some(group.clone()), label: r.label().into(), cells });
        }
    }
    Table {
        id: "table-8.8-case-III-step-and-stop".into(),
        thesis_number: Some("8.8".into()),
        title: "TABLE 8.8 (regenerated) — Estimated outputs of the system in particular modes (case III, step and stop)"
            .into(),
        label_header: "mode".into(),
        columns,
        rows,
        notes: vec![
            "Axes as the thesis' Table 8.8: x North, y −East, z Up; heading α = −azimuth of the unit's x axis."
                .into(),
            "Ours: after N steps = the last line before the walker walks on (after the turn at a corner), or the end of the script after step 40."
                .into(),
            "truth: the simulated unit (0.3 m in front of the walker: its track includes the arcs it sweeps at the corners, so |s_2D| exceeds the walker's 0.8 m per step)."
                .into(),
            "Thesis values as printed, inconsistencies included (UOG |p_2D| after three steps; the expected heading's sign).".into(),
        ],
    }
}

/// Case VI: the height at the top of the stairs and at the end (on the
/// landing), with the stance-height constraint on (the configuration's mode)
/// and off.
pub fn stairs_table(cr: &CaseRun, mode: Mode) -> Table {
    let on = cr.mode(mode);
    let runs: Vec<(&str, Option<&ModeRun>)> =
        vec![("constraint on", on), ("constraint off", cr.vertical_off.as_ref())];
    let columns: Vec<String> = runs.iter().map(|(l, _)| format!("{} {l}", mode_label(mode))).collect();
    let mut rows = Vec::new();
    let points = [
        ("top of the stairs", cr.top_of_stairs_index()),
        ("end (on the landing)", cr.truth.len().checked_sub(1)),
    ];
    for (group, k) in points {
        let Some(k) = k else { continue };
        let truth = cr.truth[k].position;
        let cell = |f: &dyn Fn(&Output) -> f64| -> Vec<Cell> {
            runs.iter().map(|(_, r)| r.map_or(Cell::Empty, |r| Cell::Num(f(&r.outputs[k])))).collect()
        };
        let lines: Vec<(&str, Vec<Cell>)> = vec![
            ("true height [m]", runs.iter().map(|_| Cell::Num(truth.z)).collect()),
            ("estimated height [m]", cell(&|o| o.position_m.z)),
            ("height error [m]", cell(&|o| o.position_m.z - truth.z)),
            (
                "height error [% of the climb]",
                cell(&|o| 100.0 * (o.position_m.z - truth.z) / truth.z.abs().max(1e-9)),
            ),
            ("error 2D [m]", cell(&|o| (o.position_m.xy() - truth.xy()).norm())),
        ];
        for (label, cells) in lines {
            rows.push(Row { group: Some(group.into()), label: label.into(), cells });
        }
    }
    Table {
        id: "stairs".into(),
        thesis_number: None,
        title: format!(
            "Case VI (not in the thesis): {} stairs of {} m rise and {} m run, step and stop, in the hand",
            crate::sim::STAIR_STEPS,
            crate::sim::STAIR_RISE_M,
            crate::sim::STAIR_RUN_M
        ),
        label_header: "quantity".into(),
        columns,
        rows,
        notes: vec![
            "The stance-height constraint (eskf.filter.stance_height) observes the height of a stance within gate_m of the previous stance's; each stair rises more than the gate, so every step of the climb passes unconstrained, and the landing's stances are held to the top stair's height."
                .into(),
        ],
    }
}

/// The sides of the walked polygon: (first walk start, last walk end) of each
/// run of walks between turns.
fn sides(segments: &[SegmentInfo]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut turned = true;
    for s in segments {
        match s.kind {
            SegmentKind::Walk { .. } => {
                if turned {
                    out.push((s.t0, s.t1));
                    turned = false;
                } else if let Some(last) = out.last_mut() {
                    last.1 = s.t1;
                }
            }
            SegmentKind::Turn { .. } => turned = true,
            SegmentKind::Still | SegmentKind::Shake | SegmentKind::Reorient { .. } => {}
        }
    }
    out
}

/// Table 8.7 regenerated: the simulated square (case III's walker at the start
/// of each side) beside the thesis' positions.
pub fn square_table(cr: &CaseRun) -> Table {
    let sides = sides(&cr.segments);
    let mut rows = Vec::new();
    for (part, &(t0, t1)) in thesis::TABLE_8_7.iter().zip(&sides) {
        let (c, az) = cr.trajectory.walker_at(t0);
        let (end, _) = cr.trajectory.walker_at(t1);
        let cells = vec![
            Cell::Num(part.length_sum_m),
            Cell::Num(c.y),
            Cell::Num(c.x),
            Cell::Num(az),
            Cell::Num((end - c).norm()),
            Cell::Thesis(Value::Num(part.position_ne_m[0])),
            Cell::Thesis(Value::Num(part.position_ne_m[1])),
            Cell::Thesis(Value::Num(part.azimuth_deg)),
        ];
        rows.push(Row { group: None, label: format!("{} ({})", part.part, part.corner), cells });
    }
    Table {
        id: "table-8.7-square".into(),
        thesis_number: Some("8.7".into()),
        title: "TABLE 8.7 (regenerated) — Positions of Step and Stop measurement: the simulated square".into(),
        label_header: "square part".into(),
        columns: [
            "length sum [m]",
            "corner North [m]",
            "corner East [m]",
            "azimuth [°]",
            "side [m]",
            "thesis North [m]",
            "thesis East [m]",
            "thesis azimuth [°]",
        ]
        .map(String::from)
        .to_vec(),
        rows,
        notes: vec![
            "The simulated walker at the start of each side of the first lap (the unit is held 0.3 m in front of it)."
                .into(),
        ],
    }
}

/// Case IV in the thesis' words (8.4): the position after six steps and at the end.
pub fn case_iv_table(cr: &CaseRun) -> Table {
    let mut columns: Vec<String> = cr.runs.iter().map(|r| mode_label(r.mode)).collect();
    columns.push("truth".into());
    columns.push("thesis ANN".into());
    columns.push("thesis expected".into());
    let mut rows = Vec::new();
    let mut push =
        |group: String, label: &str, ours: Vec<f64>, truth: f64, th: Option<f64>, exp: Option<f64>| {
            let mut cells: Vec<Cell> = ours.into_iter().map(Cell::Num).collect();
            cells.push(Cell::Num(truth));
            cells.push(th.map_or(Cell::Empty, |v| Cell::Thesis(Value::Num(v))));
            cells.push(exp.map_or(Cell::Empty, |v| Cell::Thesis(Value::Num(v))));
            rows.push(Row { group: Some(group), label: label.into(), cells });
        };
    if let Some(k) = cr.after_steps_s(6).and_then(|t| cr.index_at(t)) {
        let g = format!("after six steps (ours at {:.1} s)", cr.truth[k].time_s);
        let nwd = |p: &Vector3<f64>| [p.y, -p.x, -p.z];
        let th = thesis::CASE_IV_AFTER_SIX_STEPS_NWD_M;
        for (i, label) in ["North [m]", "West [m]", "Down [m]"].into_iter().enumerate() {
            let ours = cr.runs.iter().map(|r| nwd(&r.outputs[k].position_m)[i]).collect();
            push(g.clone(), label, ours, nwd(&cr.truth[k].position)[i], Some(th[i]), None);
        }
    }
    if let Some(k) = cr.index_at(cr.scripted_end_s) {
        let g = format!("final position (ours at {:.1} s; thesis after 50 s)", cr.truth[k].time_s);
        let nwd = |p: &Vector3<f64>| [p.y, -p.x, p.z];
        let (th, exp) = (thesis::CASE_IV_FINAL_M, thesis::CASE_IV_EXPECTED_FINAL_M);
        for (i, label) in ["x North [m]", "y West [m]", "z Up [m]"].into_iter().enumerate() {
            let ours = cr.runs.iter().map(|r| nwd(&r.outputs[k].position_m)[i]).collect();
            push(g.clone(), label, ours, nwd(&cr.truth[k].position)[i], Some(th[i]), Some(exp[i]));
        }
        let ours = cr.runs.iter().map(|r| position_error(&r.outputs[k], &cr.truth[k]).0).collect();
        let th_err = (th[0] - exp[0]).hypot(th[1] - exp[1]);
        push(g, "error 2D [m]", ours, 0.0, Some(th_err), None);
    }
    Table {
        id: "case-IV-positions".into(),
        thesis_number: None,
        title: "Case IV (8.4, discontinuous walking): positions the thesis gives in its text".into(),
        label_header: "position".into(),
        columns,
        rows,
        notes: vec![
            "The thesis prints its final position as (2.6; −1.55; −2.0) m without naming the last two axes; they are shown here as in its Table 8.8 (y −East, z Up)."
                .into(),
            "Our walk ends 0.8 m (one step) North of the start; the thesis expected 1 m.".into(),
        ],
    }
}

/// Case V scored as a closed loop: where a run is when the walker is back
/// at the start (the end of the script), against the truth's path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopScore {
    /// Error at the end of the script, 2D and 3D, m.
    pub error_m: (f64, f64),
    /// The same in % of the truth's horizontal path up to then.
    pub error_percent: (f64, f64),
    /// The truth's horizontal path up to then, m.
    pub truth_path_2d_m: f64,
    /// Error halfway, after half the script's steps (at the far end of an
    /// out-and-back walk, where a wrong step length shows), 2D and 3D, m,
    /// and the truth's path up to then.
    pub halfway_m: Option<((f64, f64), f64)>,
    /// Largest error up to the end of the script, 2D and 3D, m.
    pub max_error_m: (f64, f64),
    /// Horizontal path length of the estimate up to then, m.
    pub path_2d_m: f64,
    /// Steps the run took up to then (the dead reckoning's step events).
    pub steps: u64,
}

impl CaseRun {
    /// The closed-loop score of `run` at the end of the script (`None` when
    /// the recording is shorter).
    pub fn loop_score(&self, run: &ModeRun) -> Option<LoopScore> {
        let k = self.index_at(self.scripted_end_s)?;
        let (e2, e3) = position_error(&run.outputs[k], &self.truth[k]);
        let path = self.truth_path_2d_m[k];
        let steps = run.outputs[..=k].iter().filter_map(|o| o.step).map(|e| u64::from(e.steps)).sum();
        let halfway = self
            .after_steps_s(self.steps_by(self.scripted_end_s) / 2)
            .and_then(|t| self.index_at(t))
            .map(|h| (position_error(&run.outputs[h], &self.truth[h]), self.truth_path_2d_m[h]));
        let max_error_m = run.outputs[..=k]
            .iter()
            .zip(&self.truth)
            .map(|(o, t)| position_error(o, t))
            .fold((0.0, 0.0), |m: (f64, f64), e| (m.0.max(e.0), m.1.max(e.1)));
        Some(LoopScore {
            error_m: (e2, e3),
            error_percent: (100.0 * e2 / path, 100.0 * e3 / path),
            truth_path_2d_m: path,
            halfway_m: halfway,
            max_error_m,
            path_2d_m: run.path_2d_m[k],
            steps,
        })
    }

    /// Case V's run of the configuration's mode in the hand: the one of
    /// [`CaseRun::mounts`], or the configuration's own when its mount is `hand`.
    pub fn hand_run(&self, config: &Config) -> Option<&ModeRun> {
        if self.case != Case::V {
            return None;
        }
        if config.mount == Mount::Hand {
            return self.mode(config.mode);
        }
        self.mounts.iter().find(|(m, _)| *m == Mount::Hand).map(|(_, r)| r)
    }
}

/// Case V (8.5, continuous walking in the hand, out and back): the error when
/// the walker is back at the start, in metres and in % of the path, 2D and
/// 3D, for every mode, the configuration's mode with each other mount, and
/// what the thesis reports.
pub fn case_v_table(cr: &CaseRun, config: &Config) -> Table {
    let mut runs: Vec<(String, &ModeRun)> = cr
        .runs
        .iter()
        .map(|r| {
            let label = mode_label(r.mode);
            let label =
                if r.mode == config.mode { format!("{label}, mount {}", config.mount.name()) } else { label };
            (label, r)
        })
        .collect();
    for (m, r) in &cr.mounts {
        runs.push((format!("{}, mount {}", mode_label(r.mode), m.name()), r));
    }
    let mut columns: Vec<String> = runs.iter().map(|(l, _)| l.clone()).collect();
    columns.push("truth".into());
    columns.push("thesis".into());
    let scores: Vec<Option<LoopScore>> = runs.iter().map(|(_, r)| cr.loop_score(r)).collect();
    let truth_path = scores.iter().flatten().next().map_or(f64::NAN, |s| s.truth_path_2d_m);
    let truth_steps = f64::from(cr.steps_by(cr.scripted_end_s));
    let group = format!("back at the start ({:.1} s)", cr.scripted_end_s);
    let mut rows = Vec::new();
    let mut push = |label: &str, f: &dyn Fn(&LoopScore) -> f64, truth: f64, thesis: Cell| {
        let mut cells: Vec<Cell> =
            scores.iter().map(|s| s.as_ref().map_or(Cell::Empty, |s| Cell::Num(f(s)))).collect();
        cells.push(Cell::Num(truth));
        cells.push(thesis);
        rows.push(Row { group: Some(group.clone()), label: label.into(), cells });
    };
    let failed = || Cell::Text("fails: a simple DR".into());
    push("error 2D [m]", &|s| s.error_m.0, 0.0, failed());
    push("error 3D [m]", &|s| s.error_m.1, 0.0, failed());
    push("error 2D [% of the path]", &|s| s.error_percent.0, 0.0, Cell::Empty);
    push("error 3D [% of the path]", &|s| s.error_percent.1, 0.0, Cell::Empty);
    let nan = f64::NAN;
    push("halfway: error 2D [m]", &|s| s.halfway_m.map_or(nan, |h| h.0.0), 0.0, Cell::Empty);
    push("halfway: error 3D [m]", &|s| s.halfway_m.map_or(nan, |h| h.0.1), 0.0, Cell::Empty);
    push(
        "halfway: error 2D [% of the path]",
        &|s| s.halfway_m.map_or(nan, |h| 100.0 * h.0.0 / h.1),
        0.0,
        Cell::Empty,
    );
    push("largest error 2D [m]", &|s| s.max_error_m.0, 0.0, Cell::Empty);
    push("largest error 3D [m]", &|s| s.max_error_m.1, 0.0, Cell::Empty);
    push("path 2D [m]", &|s| s.path_2d_m, truth_path, Cell::Empty);
    push("steps", &|s| s.steps as f64, truth_steps, Cell::Empty);
    Table {
        id: "case-V-hand".into(),
        thesis_number: None,
        title: "Case V (8.5, continuous walking in the hand, out and back): closed-loop error".into(),
        label_header: "back at the start".into(),
        columns,
        rows,
        notes: vec![
            "The thesis prints no number for case V, only its Figures 8.17–8.19: \"the improvement is not achieved when the walking is present only\" (8.5); \"When the walking motion is present during the measurement only, this method fails and the INS works as a simple DR system\" (chapter 9).".into(),
            "Halfway: after half the script's steps and the turn that follows (the far end of the walk). Path: the truth's horizontal path up to the end of the script (the hand's sway and the arcs it sweeps at the turns included). Steps: the dead reckoning's, which runs on every mount in the eskf mode (truth: the script's).".into(),
        ],
    }
}

/// The targets of issue 7 and the thesis' figures, measured in the
/// configuration's mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// What is measured.
    pub name: &'static str,
    /// The mode measured.
    pub mode: Mode,
    /// Our value, m.
    pub value_m: f64,
    /// The target, m.
    pub target_m: f64,
    /// The thesis' value, m.
    pub thesis_m: f64,
}

impl Target {
    /// Whether the target is met.
    pub fn met(&self) -> bool {
        self.value_m <= self.target_m
    }
}

impl Experiments {
    /// The run of a case.
    pub fn case(&self, case: Case) -> Option<&CaseRun> {
        self.cases.iter().find(|c| c.case == case)
    }

    /// The targets that the recordings reach: case II, 3D error after 120 s
    /// (≤ 0.05 m; thesis 0.23 m), and case III, 2D error back at A after 40
    /// steps (≤ 0.10 m; thesis 0.21 m).
    pub fn targets(&self) -> Vec<Target> {
        let mode = self.settings.config.mode;
        let mut out = Vec::new();
        if let Some(cr) = self.case(Case::II)
            && let (Some(k), Some(run)) = (cr.index_at(120.0), cr.mode(mode))
        {
            out.push(Target {
                name: "case II, still in the hand, 3D error after 120 s",
                mode,
                value_m: position_error(&run.outputs[k], &cr.truth[k]).1,
                target_m: 0.05,
                thesis_m: thesis::CASE_II_ANN_ERROR_120_S_M,
            });
        }
        if let Some(cr) = self.case(Case::III)
            && let (Some(k), Some(run)) = (cr.after_steps_s(40).and_then(|t| cr.index_at(t)), cr.mode(mode))
        {
            out.push(Target {
                name: "case III, step and stop, 2D error back at A after 40 steps",
                mode,
                value_m: position_error(&run.outputs[k], &cr.truth[k]).0,
                target_m: 0.10,
                thesis_m: thesis::CASE_III_ANN_P2D_40_STEPS_M,
            });
        }
        if let Some(cr) = self.case(Case::V)
            && let Some(score) = cr.hand_run(&self.settings.config).and_then(|r| cr.loop_score(r))
        {
            out.push(Target {
                name: "case V, continuous walking, mount hand, 2D error back at the start (3 % of the path)",
                mode,
                value_m: score.error_m.0,
                target_m: 0.03 * score.truth_path_2d_m,
                thesis_m: f64::NAN,
            });
        }
        if let Some(cr) = self.case(Case::VI)
            && let (Some(k), Some(run)) = (cr.top_of_stairs_index(), cr.mode(mode))
        {
            let climb = cr.truth[k].position.z;
            out.push(Target {
                name: "case VI, stairs, height error at the top (5 % of the climb)",
                mode,
                value_m: (run.outputs[k].position_m.z - climb).abs(),
                target_m: 0.05 * climb,
                thesis_m: f64::NAN,
            });
        }
        out
    }

    /// Summary: per case and mode the error at the end of the recording and how
    /// the still detection agrees with the script.
    pub fn summary_table(&self) -> Table {
        let modes: Vec<Mode> =
            self.cases.first().map(|c| c.runs.iter().map(|r| r.mode).collect()).unwrap_or_default();
        let columns: Vec<String> = modes.iter().map(|m| mode_label(*m)).collect();
        let mut rows = Vec::new();
        for cr in &self.cases {
            let group = format!(
                "case {} ({}, {:.1} s)",
                cr.case.roman(),
                cr.case.scenario().name(),
                cr.truth.last().map_or(0.0, |t| t.time_s)
            );
            let k = cr.truth.len().saturating_sub(1);
            let t: Vec<f64> = cr.truth.iter().map(|x| x.time_s).collect();
            let still: Vec<f64> = cr.truth.iter().map(|x| f64::from(u8::from(x.still))).collect();
            let mut lines: Vec<(&str, Vec<f64>)> = vec![
                ("error at the end, 2D [m]", Vec::new()),
                ("error at the end, 3D [m]", Vec::new()),
                ("still lines found (recall)", Vec::new()),
                ("moving lines called still", Vec::new()),
            ];
            for r in &cr.runs {
                let (e2, e3) = position_error(&r.outputs[k], &cr.truth[k]);
                let est: Vec<bool> = r.outputs.iter().map(|o| o.still).collect();
                let d = crate::eval::detector_metrics(&t, &est, &t, &still);
                lines[0].1.push(e2);
                lines[1].1.push(e3);
                lines[2].1.push(d.recall);
                lines[3].1.push(if still.iter().all(|&s| s > 0.5) {
                    f64::NAN
                } else {
                    d.false_still_of_moving
                });
            }
            for (label, vals) in lines {
                rows.push(Row {
                    group: Some(group.clone()),
                    label: label.into(),
                    cells: vals.into_iter().map(Cell::Num).collect(),
                });
            }
        }
        Table {
            id: "summary".into(),
            thesis_number: None,
            title: format!("Summary (seed {}): errors against the simulated truth, still detection against the script", self.settings.seed),
            label_header: "case".into(),
            columns,
            rows,
            notes: vec![
                "The engine's still decision (the mode's detector) against the script's still segments; the hand trembles in every one of them (docs/simulator.md)."
                    .into(),
            ],
        }
    }

    /// The targets as a table.
    pub fn targets_table(&self) -> Table {
        let rows = self
            .targets()
            .into_iter()
            .map(|t| Row {
                group: None,
                label: t.name.into(),
                cells: vec![
                    Cell::Text(t.mode.name().into()),
                    Cell::Num(t.value_m),
                    Cell::Num(t.target_m),
                    Cell::Num(t.thesis_m),
                    Cell::Text(if t.met() { "met" } else { "NOT met" }.into()),
                ],
            })
            .collect();
        Table {
            id: "targets".into(),
            thesis_number: None,
            title: format!("Targets (issue 7), default configuration, seed {}", self.settings.seed),
            label_header: "target".into(),
            columns: ["mode", "ours [m]", "target [m]", "thesis [m]", ""].map(String::from).to_vec(),
            rows,
            notes: Vec::new(),
        }
    }

    /// Every table, in chapter order: per case its time tables (one per mode),
    /// Tables 8.7 and 8.8 with case III, the positions of case IV, then the
    /// summary and the targets.
    pub fn tables(&self) -> Vec<Table> {
        let mut out = Vec::new();
        for cr in &self.cases {
            for run in &cr.runs {
                out.push(time_table(cr, run, &self.settings.times_s));
            }
            match cr.case {
                Case::III => {
                    out.push(square_table(cr));
                    out.push(step_table(cr));
                }
                Case::IV => out.push(case_iv_table(cr)),
                Case::V => out.push(case_v_table(cr, &self.settings.config)),
                Case::VI => out.push(stairs_table(cr, self.settings.config.mode)),
                _ => {}
            }
        }
        out.push(self.summary_table());
        out.push(self.targets_table());
        out
    }
}

#[cfg(test)]
mod tests;
