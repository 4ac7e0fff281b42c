//! A physically sound simulator of the thesis' Arduino IMU (X-NUCLEO-IKS01A1 on
//! an Arduino Uno, chapter 4, appendices C and D).
//!
//! Pure and deterministic given a seed: no I/O, no clock, no global state. A
//! [`Simulator`] is an [`Iterator`] of [`SimSample`]s, each the exact firmware
//! view ([`RawSample`]: LSB values, `millis`, button) with the ground truth
//! beside it, so a file writer and a live feeder pulling at wall-clock pace use
//! the same stream.
//!
//! ```text
//! Scenario ─script─▶ Trajectory (Jet formulas: p, v, a, attitude, ω, still/button)
//!     ─▶ physics in body axes: f = Cᵀ(a + g·up)/g₀, ω + Cᵀ Ω_ie, m = Cᵀ B_WMM2015
//!     ─▶ sensor errors: M·x + b₀ + b_GM + w  (LSM6DS0, LIS3MDL; sample-and-hold at their ODR)
//!     ─▶ firmware: Units::to_raw (quantisation, i16 saturation, magnetometer remap)
//!     ─▶ loop timing: delay(7) + I²C + serial ≈ 1/86 s with jitter; millis() integer ms
//! ```
//!
//! Every number and its source is in `docs/simulator.md`.
//!
//! ```
//! use ins_core::sim::{Scenario, SimConfig, Simulator};
//! let sim = Simulator::new(SimConfig::new(Scenario::Table).with_duration(1.0)).unwrap();
//! let samples: Vec<_> = sim.collect();
//! assert!((80..=92).contains(&samples.len()));
//! assert!(samples.iter().all(|s| s.truth.still && s.raw.button == Some(false)));
//! ```

pub mod jet;
pub mod rng;
mod scenario;
pub mod sensors;
pub mod trajectory;

pub use scenario::{STAIR_RISE_M, STAIR_RUN_M, STAIR_STEPS, Scenario, ScenarioError};
pub use sensors::{DrawnSensor, SensorErrors, SensorSpec};
pub use trajectory::{SegmentInfo, SegmentKind, Trajectory, Truth};

use crate::STANDARD_GRAVITY;
use crate::types::{RawSample, Sample};
use crate::units::Units;
use nalgebra::Vector3;
use rng::Rng;

/// Errors in a [`SimConfig`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A value is out of its valid range.
    #[error("simulator setting `{field}`: {reason}")]
    Invalid {
        /// Name of the setting.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
}

/// The firmware loop's timing (4.2, appendix D, Figure 4.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingModel {
    /// 1σ of the loop-period jitter, ms (interrupts, `String` allocation, the
    /// serial TX buffer filling).
    pub jitter_ms: f64,
    /// `millis()` at the first line (the board booted before the host connected).
    pub start_millis: u32,
    /// LSM6DS0 output data rate, Hz (appendix C.2: 238 Hz).
    pub acc_gyr_odr_hz: f64,
    /// LIS3MDL output data rate, Hz (appendix C.2: 80 Hz).
    pub mag_odr_hz: f64,
    /// Offsets within one loop from its start, ms: magnetometer read, gyroscope
    /// read, accelerometer read, `millis()` call (three 6-byte I²C reads at 100 kHz).
    pub offsets_ms: [f64; 4],
}

impl Default for TimingModel {
    fn default() -> Self {
        TimingModel {
            jitter_ms: 0.15,
            start_millis: 2_000,
            acc_gyr_odr_hz: 238.0,
            mag_odr_hz: 80.0,
            offsets_ms: [0.45, 1.35, 2.25, 2.7],
        }
    }
}

/// Everything that defines one simulated recording.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// The experiment.
    pub scenario: Scenario,
    /// Mean line rate, Hz (thesis 4.3: about 86 Hz).
    pub rate_hz: f64,
    /// Seed of every random draw (trajectory details, sensor errors, noise, timing).
    pub seed: u64,
    /// Length of the recording, s; `None` for the scenario's default. Past the
    /// scripted motion the unit stays still.
    pub duration_s: Option<f64>,
    /// Sensor error levels.
    pub errors: SensorErrors,
    /// Firmware loop timing.
    pub timing: TimingModel,
    /// Distance of the hand-held unit in front of the walker's vertical axis, m
    /// (the unit sweeps an arc when the walker turns).
    pub lever_arm_m: f64,
    /// Multiplies the hand tremor amplitudes (1 = the documented levels, 0 = no tremor).
    pub tremor_scale: f64,
    /// Sensor sensitivities and magnetometer remap of the firmware view.
    pub units: Units,
}

impl SimConfig {
    /// Defaults for a scenario: 86 Hz, seed 1, default duration and errors.
    pub fn new(scenario: Scenario) -> SimConfig {
        SimConfig {
            scenario,
            rate_hz: 86.0,
            seed: 1,
            duration_s: None,
            errors: SensorErrors::default(),
            timing: TimingModel::default(),
            lever_arm_m: if scenario.hand_held() { 0.3 } else { 0.0 },
            tremor_scale: 1.0,
            units: Units::default(),
        }
    }

    /// With another seed.
    pub fn with_seed(mut self, seed: u64) -> SimConfig {
        self.seed = seed;
        self
    }

    /// With a duration, s.
    pub fn with_duration(mut self, duration_s: f64) -> SimConfig {
        self.duration_s = Some(duration_s);
        self
    }

    /// With other error levels.
    pub fn with_errors(mut self, errors: SensorErrors) -> SimConfig {
        self.errors = errors;
        self
    }

    /// The duration that will be simulated, s.
    pub fn duration(&self) -> f64 {
        self.duration_s.unwrap_or_else(|| self.scenario.default_duration_s())
    }

    /// Check every value.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |field, reason: &str| Err(SimError::Invalid { field, reason: reason.to_string() });
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 1000.0) {
            return bad("rate_hz", "must be in (0, 1000] Hz");
        }
        if let Some(d) = self.duration_s
            && !(d.is_finite() && (0.0..=1.0e6).contains(&d))
        {
            return bad("duration_s", "must be finite, between 0 and 1e6 s");
        }
        let t = &self.timing;
        if !(t.jitter_ms.is_finite() && t.jitter_ms >= 0.0 && t.jitter_ms * 4.0 < 1000.0 / self.rate_hz) {
            return bad("timing.jitter_ms", "must be finite, ≥ 0 and under a quarter of the period");
        }
        if !(t.acc_gyr_odr_hz.is_finite()
            && t.acc_gyr_odr_hz > 0.0
            && t.mag_odr_hz.is_finite()
            && t.mag_odr_hz > 0.0)
        {
            return bad("timing.*_odr_hz", "must be finite and positive");
        }
        if !t.offsets_ms.iter().all(|o| o.is_finite() && *o >= 0.0) {
            return bad("timing.offsets_ms", "must be finite and ≥ 0");
        }
        if !(self.lever_arm_m.is_finite() && self.lever_arm_m.abs() <= 2.0) {
            return bad("lever_arm_m", "must be finite, at most 2 m");
        }
        if !(self.tremor_scale.is_finite() && (0.0..=20.0).contains(&self.tremor_scale)) {
            return bad("tremor_scale", "must be finite, between 0 and 20");
        }
        let e = &self.errors;
        for (name, s) in [("errors.acc", &e.acc), ("errors.gyr", &e.gyr), ("errors.mag", &e.mag)] {
            let vals = [
                s.noise_density,
                s.bandwidth_hz,
                s.bias_sigma,
                s.instability_sigma,
                s.instability_tau_s,
                s.scale_sigma,
                s.misalignment_sigma,
            ];
            if !vals.iter().all(|v| v.is_finite() && *v >= 0.0) || s.instability_tau_s <= 0.0 {
                return bad(name, "error levels must be finite and ≥ 0, tau > 0");
            }
        }
        Ok(())
    }
}

/// One simulated line with its ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSample {
    /// Exactly what the firmware sends (LSB, `millis`, button).
    pub raw: RawSample,
    /// The measurement before quantisation, in physical units and body axes
    /// (`time_s` is the true time of the accelerometer/gyroscope sample).
    pub measured: Sample,
    /// Ground truth at the accelerometer/gyroscope sampling instant.
    pub truth: Truth,
}

/// Random streams derived from the seed, one per concern, so that e.g. changing
/// the timing model leaves the noise untouched.
const STREAM_TRAJECTORY: u64 = 1;
const STREAM_ERRORS: u64 = 2;
const STREAM_NOISE: u64 = 3;
const STREAM_TIMING: u64 = 4;

/// The sensors' current outputs, held between their output-data-rate ticks.
#[derive(Debug, Clone, Copy)]
struct Held {
    tick: i64,
    value: Vector3<f64>,
    truth: Option<Truth>,
    gyr: Vector3<f64>,
}

/// The simulator: an iterator of [`SimSample`]s.
#[derive(Debug, Clone)]
pub struct Simulator {
    cfg: SimConfig,
    trajectory: Trajectory,
    duration: f64,
    gravity_g: f64,
    acc: DrawnSensor,
    gyr: DrawnSensor,
    mag: DrawnSensor,
    noise: Rng,
    timing: Rng,
    /// Start of the current firmware loop, s.
    t_loop: f64,
    ag: Option<Held>,
    m: Option<Held>,
    emitted: u64,
}

impl Simulator {
    /// Build a simulator (validates the configuration).
    pub fn new(cfg: SimConfig) -> Result<Simulator, SimError> {
        cfg.validate()?;
        let script = cfg.scenario.script();
        let mut rng_traj = Rng::new(cfg.seed, STREAM_TRAJECTORY);
        let trajectory = Trajectory::new(
            &script,
            cfg.scenario.hand_held(),
            cfg.tremor_scale,
            cfg.lever_arm_m,
            cfg.scenario.tilt_deg(),
            &mut rng_traj,
        );
        let mut rng_err = Rng::new(cfg.seed, STREAM_ERRORS);
        let acc = DrawnSensor::draw(&cfg.errors.acc, &mut rng_err);
        let gyr = DrawnSensor::draw(&cfg.errors.gyr, &mut rng_err);
        let mag = DrawnSensor::draw(&cfg.errors.mag, &mut rng_err);
        let gravity_g =
            sensors::normal_gravity(sensors::SITE_LATITUDE_DEG, sensors::SITE_ELEVATION_M) / STANDARD_GRAVITY;
        Ok(Simulator {
            duration: cfg.duration(),
            trajectory,
            gravity_g,
            acc,
            gyr,
            mag,
            noise: Rng::new(cfg.seed, STREAM_NOISE),
            timing: Rng::new(cfg.seed, STREAM_TIMING),
            t_loop: 0.0,
            ag: None,
            m: None,
            emitted: 0,
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// The ground-truth trajectory (evaluate it at any time).
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// The drawn accelerometer, gyroscope and magnetometer errors (current
    /// Gauss–Markov state included).
    pub fn sensors(&self) -> [&DrawnSensor; 3] {
        [&self.acc, &self.gyr, &self.mag]
    }

    /// Local gravity in units of standard gravity (what a perfect accelerometer
    /// reads at rest at the site).
    pub fn gravity_g(&self) -> f64 {
        self.gravity_g
    }

    /// Simulated duration, s.
    pub fn duration_s(&self) -> f64 {
        self.duration
    }

    /// Lines emitted so far.
    pub fn emitted(&self) -> u64 {
        self.emitted
    }

    /// Time of the next line's loop start, s (for a live feeder's pacing).
    pub fn next_time_s(&self) -> f64 {
        self.t_loop
    }

    /// Specific force, g, and angular rate, deg/s, in body axes for a true state.
    pub fn ideal_acc_gyr(&self, truth: &Truth) -> (Vector3<f64>, Vector3<f64>) {
        let c_bn = truth.attitude.inverse();
        let f = c_bn * (truth.acceleration / STANDARD_GRAVITY + Vector3::z() * self.gravity_g);
        let mut w = truth.angular_rate;
        if self.cfg.errors.earth_rate {
            w += c_bn * sensors::earth_rate_enu();
        }
        (f, w.map(f64::to_degrees))
    }

    /// The Earth's field in body axes for a true state, µT.
    pub fn ideal_mag(truth: &Truth) -> Vector3<f64> {
        truth.attitude.inverse() * sensors::field_enu_ut()
    }

    /// Sample-and-hold of the LSM6DS0 at its ODR: a new tick draws fresh noise.
    fn read_acc_gyr(&mut self, t_read: f64) -> Held {
        let odr = self.cfg.timing.acc_gyr_odr_hz;
        let tick = (t_read * odr).floor() as i64;
        if let Some(h) = self.ag
            && h.tick == tick
        {
            return h;
        }
        let t_tick = tick as f64 / odr;
        let dt = self.ag.map_or(0.0, |h| (tick - h.tick) as f64 / odr);
        self.acc.advance(dt, &mut self.noise);
        self.gyr.advance(dt, &mut self.noise);
        let truth = self.trajectory.at(t_tick.max(0.0));
        let (f, w) = self.ideal_acc_gyr(&truth);
        let acc = self.acc.measure(&f, &mut self.noise);
        let gyr = self.gyr.measure(&w, &mut self.noise);
        let h = Held { tick, value: acc, truth: Some(truth), gyr };
        self.ag = Some(h);
        h
    }

    /// Sample-and-hold of the LIS3MDL at its ODR.
    fn read_mag(&mut self, t_read: f64) -> Vector3<f64> {
        let odr = self.cfg.timing.mag_odr_hz;
        let tick = (t_read * odr).floor() as i64;
        if let Some(h) = self.m
            && h.tick == tick
        {
            return h.value;
        }
        let dt = self.m.map_or(0.0, |h| (tick - h.tick) as f64 / odr);
        self.mag.advance(dt, &mut self.noise);
        let truth = self.trajectory.at((tick as f64 / odr).max(0.0));
        let value = self.mag.measure(&Self::ideal_mag(&truth), &mut self.noise);
        self.m = Some(Held { tick, value, truth: None, gyr: Vector3::zeros() });
        value
    }
}

impl Iterator for Simulator {
    type Item = SimSample;

    fn next(&mut self) -> Option<SimSample> {
        if self.t_loop > self.duration {
            return None;
        }
        let t0 = self.t_loop;
        let [off_mag, off_gyr, _off_acc, off_millis] = self.cfg.timing.offsets_ms.map(|o| o * 1e-3);
        let mag = self.read_mag(t0 + off_mag);
        // gyroscope and accelerometer share the LSM6DS0's ODR tick (read 0.9 ms apart)
        let ag = self.read_acc_gyr(t0 + off_gyr);
        let truth = ag.truth.unwrap_or_else(|| self.trajectory.at(t0));
        let measured = Sample {
            time_s: truth.time_s,
            gyr_dps: ag.gyr,
            acc_g: ag.value,
            mag_ut: Some(mag),
            button: Some(truth.button),
        };
        let ms = ((t0 + off_millis) * 1000.0).floor();
        let millis =
            u32::try_from(ms as u64 % (1u64 << 32)).unwrap_or(0).wrapping_add(self.cfg.timing.start_millis);
        let raw = self.cfg.units.to_raw(&measured, Some(millis));
        let period = 1.0 / self.cfg.rate_hz;
        let jitter = self.timing.gauss(self.cfg.timing.jitter_ms * 1e-3);
        self.t_loop += (period + jitter).max(0.5 * period);
        self.emitted += 1;
        Some(SimSample { raw, measured, truth })
    }
}

#[cfg(test)]
mod tests;
