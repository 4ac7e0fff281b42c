//! Pedestrian dead reckoning for a unit carried in the hand (docs/handheld.md).
//!
//! A hand that does not step does not translate: the position of a hand-held
//! unit is the sum of its steps, each `length` metres along the walking
//! heading. Three stages, each a value with a per-sample step method:
//!
//! 1. [`StepDetector`]: peaks of the norm of the specific force, which does not
//!    depend on how the unit is held. The norm is low-passed (second-order
//!    Butterworth, `lowpass_hz`, which takes the 8–12 Hz tremor out) and its
//!    slow mean (`mean_tau_s`) removed; a peak above `peak_min_g`, at least
//!    `min_interval_s` after the previous one, is a step candidate. A walk
//!    starts only after `confirm_steps` candidates in a rhythm (each within
//!    `max_interval_s` of the one before): a fidget, a tap or a tremor is not
//!    a gait. The candidates that confirmed a walk are emitted together when it
//!    is confirmed (causal, late by up to `confirm_steps` steps).
//! 2. Step length: Weinberg's `K·(a_max − a_min)^¼` with the band-passed norm's
//!    peak and the lowest value since the previous step, in g; `K`
//!    (`weinberg_k`) is fitted by `tools/pdr_fit.py` on the hand-held
//!    recordings with cross-validation over whole routes. The length is bounded
//!    by what a walking hand can do (`max_speed_mps` times the step interval);
//!    every step so bounded is counted.
//! 3. Heading ([`HeadingFilter`]): the gyroscope's rate about the vertical
//!    (so it does not matter how the unit is held; the vertical is turned
//!    with the gyroscope and pulled towards the specific force, a
//!    complementary filter that follows a tilting hand without lag) less a
//!    bias re-learnt whenever the hand stands, integrated from the attitude
//!    filter's yaw at the first sample, pulled towards the
//!    magnetometer's heading where the field passes the ±8 % gate
//!    (`mag_tau_s`); the step's heading is its mean over the step, turned by
//!    `heading_offset_deg` (the walking direction against the body x axis).
//!
//! Nothing here allocates; the pending candidates of a walk not yet confirmed
//! sit in a fixed array.

use crate::config::{ConfigError, Section};
use nalgebra::{UnitQuaternion, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Most candidates a walk may need for its confirmation.
pub const MAX_CONFIRM: usize = 8;

/// Settings of the pedestrian dead reckoning (`[pdr]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PdrConfig {
    /// Cut-off of the low-pass on the specific-force norm, Hz.
    #[serde(skip)]
    pub lowpass_hz: f64,
    /// Time constant of the slow mean removed from it, s.
    #[serde(skip)]
    pub mean_tau_s: f64,
    /// A step's peak must rise this far above the mean, g.
    #[serde(skip)]
    pub peak_min_g: f64,
    /// Shortest time between two steps, s.
    #[serde(skip)]
    pub min_interval_s: f64,
    /// Longest time between two steps of one walk, s; a longer pause ends the walk.
    #[serde(skip)]
    pub max_interval_s: f64,
    /// Candidates in a rhythm that start a walk (1 = every candidate is a step).
    #[serde(skip)]
    pub confirm_steps: u32,
    /// Weinberg's constant K, metres per g^¼.
    pub weinberg_k: f64,
    /// Speed bound of a walking hand, m/s: a step is at most this times its interval.
    #[serde(skip)]
    pub max_speed_mps: f64,
    /// The walking direction relative to the body x axis, degrees about the
    /// vertical, counter-clockwise seen from above.
    pub heading_offset_deg: f64,
    /// Time constant with which the specific force pulls the vertical the
    /// heading filter turns about (between samples the vertical turns with
    /// the gyroscope), s.
    #[serde(skip)]
    pub vertical_tau_s: f64,
    /// Time constant of the gyro-bias estimate, s, updated while no walk is
    /// under way, the specific force is within 0.05 g of 1 g and the rate
    /// within `bias_gate_dps` of the estimate.
    #[serde(skip)]
    pub bias_tau_s: f64,
    /// See `bias_tau_s`, deg/s.
    #[serde(skip)]
    pub bias_gate_dps: f64,
    /// Time constant with which the magnetometer's heading pulls the heading,
    /// s, where the field passes the strength gate (`calibration.field_gate`);
    /// 0 = the gyroscope alone.
    pub mag_tau_s: f64,
}

impl Default for PdrConfig {
    fn default() -> Self {
        PdrConfig {
            lowpass_hz: 3.0,
            mean_tau_s: 1.0,
            peak_min_g: 0.07,
            min_interval_s: 0.3,
            max_interval_s: 1.0,
            confirm_steps: 4,
            weinberg_k: 0.874,
            max_speed_mps: 2.5,
            heading_offset_deg: 0.0,
            vertical_tau_s: 0.5,
            bias_tau_s: 10.0,
            bias_gate_dps: 10.0,
            mag_tau_s: 0.0,
        }
    }
}

impl PdrConfig {
    /// Range checks ([`Section`]; every error names `pdr.<field>`).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.positive_up_to(self.lowpass_hz, 50.0, "lowpass_hz")?;
        s.positive_up_to(self.mean_tau_s, 60.0, "mean_tau_s")?;
        s.positive_up_to(self.peak_min_g, 10.0, "peak_min_g")?;
        s.within(self.min_interval_s, 0.0, 10.0, "min_interval_s")?;
        s.check(
            self.max_interval_s.is_finite()
                && self.max_interval_s > self.min_interval_s
                && self.max_interval_s <= 10.0,
            "max_interval_s",
            "must be above min_interval_s and at most 10 s",
        )?;
        s.count(self.confirm_steps, 1, MAX_CONFIRM as u32, "confirm_steps")?;
        s.positive_up_to(self.weinberg_k, 10.0, "weinberg_k")?;
        s.positive_up_to(self.max_speed_mps, 100.0, "max_speed_mps")?;
        s.within(self.heading_offset_deg, -360.0, 360.0, "heading_offset_deg")?;
        s.positive_up_to(self.vertical_tau_s, 60.0, "vertical_tau_s")?;
        s.positive_up_to(self.bias_tau_s, 3600.0, "bias_tau_s")?;
        s.positive_up_to(self.bias_gate_dps, 1000.0, "bias_gate_dps")?;
        s.within(self.mag_tau_s, 0.0, 3600.0, "mag_tau_s")
    }
}

/// One step of the walk.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepEvent {
    /// Time of the step's peak, s.
    pub time_s: f64,
    /// Length, m (after the speed bound).
    pub length_m: f64,
    /// Walking heading, radians counter-clockwise from East (ENU).
    pub heading_rad: f64,
    /// The speed bound shortened this step.
    pub bounded: bool,
    /// Steps taken into the position at this sample: 1, or the
    /// `confirm_steps` candidates of a walk taken together when it is
    /// confirmed (the event's time, length and heading are the newest's).
    pub steps: u32,
    /// Total length of those steps, m (`length_m` when `steps` is 1).
    pub distance_m: f64,
}

/// A second-order Butterworth low-pass (bilinear transform), coefficients
/// recomputed when the sample period changes by more than 2 %.
#[derive(Debug, Clone, Copy, Default)]
struct Biquad {
    dt: f64,
    b: [f64; 3],
    a: [f64; 2],
    x: [f64; 2],
    y: [f64; 2],
    primed: bool,
    /// The coefficients of the period before (`dt`, `b`, `a`): a stream
    /// stamped in whole milliseconds alternates between two periods (11 and
    /// 12 ms at 86 Hz), 9 % apart, and would recompute them (a `tan`) at
    /// nearly every sample. A period seen last time gets its coefficients
    /// back, the same bits as computing them again.
    before: Option<(f64, [f64; 3], [f64; 2])>,
    fc: f64,
}

impl Biquad {
    fn set(&mut self, fc: f64, dt: f64) {
        let now = (self.dt, self.b, self.a);
        if fc.to_bits() != self.fc.to_bits() {
            self.before = None;
        }
        match self.before {
            Some((d, b, a)) if d.to_bits() == dt.to_bits() => {
                self.b = b;
                self.a = a;
            }
            _ => {
                let w = (std::f64::consts::PI * fc * dt).tan();
                let k = w * w;
                let s2 = std::f64::consts::SQRT_2;
                let n = 1.0 / (1.0 + s2 * w + k);
                let b0 = k * n;
                self.b = [b0, 2.0 * b0, b0];
                self.a = [2.0 * (k - 1.0) * n, (1.0 - s2 * w + k) * n];
            }
        }
        // (the state of a filter never set holds no coefficients to keep)
        self.before = (self.fc.to_bits() == fc.to_bits()).then_some(now);
        self.fc = fc;
        self.dt = dt;
    }

    fn update(&mut self, v: f64, fc: f64, dt: f64) -> f64 {
        // a cut-off at or above Nyquist (a very slow stream) passes the norm through
        let dt = dt.min(0.45 / fc);
        if (dt - self.dt).abs() > 0.02 * self.dt {
            self.set(fc, dt);
        }
        if !self.primed {
            self.x = [v, v];
            self.y = [v, v];
            self.primed = true;
        }
        let o = self.b[0] * v + self.b[1] * self.x[0] + self.b[2] * self.x[1]
            - self.a[0] * self.y[0]
            - self.a[1] * self.y[1];
        self.x = [v, self.x[0]];
        self.y = [o, self.y[0]];
        o
    }
}

/// A step candidate: its time and its Weinberg amplitude (peak − valley, g).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Candidate {
    /// Time of the peak, s.
    pub time_s: f64,
    /// Peak minus the lowest value since the previous candidate, g.
    pub swing_g: f64,
    /// Time since the previous candidate, s (`max_interval_s` for the first of a walk).
    pub interval_s: f64,
}

/// Causal step-candidate detector on the specific-force norm.
#[derive(Debug, Clone)]
pub struct StepDetector {
    cfg: PdrConfig,
    lp: Biquad,
    mean: Option<f64>,
    /// The two previous band-passed values and the time of the last one.
    prev: [f64; 2],
    prev_t: f64,
    seen: u8,
    valley: f64,
    last_peak_t: f64,
}

impl StepDetector {
    /// A detector with these settings.
    pub fn new(cfg: PdrConfig) -> Self {
        StepDetector {
            cfg,
            lp: Biquad::default(),
            mean: None,
            prev: [0.0; 2],
            prev_t: f64::NEG_INFINITY,
            seen: 0,
            valley: f64::INFINITY,
            last_peak_t: f64::NEG_INFINITY,
        }
    }

    /// Forget the signal history.
    pub fn reset(&mut self) {
        *self = StepDetector::new(self.cfg);
    }

    /// The band-passed norm of the last sample, g.
    pub fn last_value(&self) -> f64 {
        self.prev[0]
    }

    /// Feed one sample (time s, period s, specific-force norm g); returns a
    /// candidate when the previous sample was a peak.
    pub fn push(&mut self, time_s: f64, dt: f64, acc_norm_g: f64) -> Option<Candidate> {
        let c = self.cfg;
        if dt.is_nan() || dt <= 0.0 {
            return None;
        }
        let lp = self.lp.update(acc_norm_g, c.lowpass_hz, dt);
        let mean = self.mean.get_or_insert(lp);
        *mean += (dt / c.mean_tau_s).min(1.0) * (lp - *mean);
        let b = lp - *mean;
        let mut out = None;
        if self.seen >= 2 {
            let [p1, p2] = self.prev;
            if p1 > c.peak_min_g && p1 >= p2 && p1 > b && self.prev_t - self.last_peak_t >= c.min_interval_s {
                let interval = (self.prev_t - self.last_peak_t).min(c.max_interval_s);
                let valley = self.valley.min(p1);
                out = Some(Candidate { time_s: self.prev_t, swing_g: p1 - valley, interval_s: interval });
                self.last_peak_t = self.prev_t;
                self.valley = f64::INFINITY;
            }
        }
        self.valley = self.valley.min(b);
        self.prev = [b, self.prev[0]];
        self.prev_t = time_s;
        self.seen = self.seen.saturating_add(1);
        out
    }
}

/// What the dead reckoning needs of one sample.
#[derive(Debug, Clone, Copy)]
pub struct PdrInput<'a> {
    /// Time, s.
    pub time_s: f64,
    /// Period, s.
    pub dt: f64,
    /// Specific force, body, g.
    pub acc_g: &'a Vector3<f64>,
    /// Angular rate, body, deg/s (start-up bias removed).
    pub gyr_dps: &'a Vector3<f64>,
    /// Magnetometer heading of the body x axis (ENU yaw, rad), where the
    /// field passes the strength gate.
    pub mag_yaw: Option<f64>,
    /// The attitude filter's attitude (body to ENU): the heading starts from
    /// its yaw.
    pub attitude: &'a UnitQuaternion<f64>,
}

/// The walking heading: the gyroscope's rate about the vertical (whichever
/// way the unit is held: the vertical turned by the gyroscope and pulled
/// towards the specific force with `vertical_tau_s`), less a bias
/// re-estimated whenever the hand stands, integrated from the attitude
/// filter's yaw at the first sample; the magnetometer pulls it where the
/// field is plausible (`mag_tau_s`).
#[derive(Debug, Clone, Copy)]
pub struct HeadingFilter {
    up: Option<Vector3<f64>>,
    bias: Vector3<f64>,
    yaw: Option<f64>,
}

impl HeadingFilter {
    /// A filter that starts at the next sample.
    pub fn new() -> Self {
        HeadingFilter { up: None, bias: Vector3::zeros(), yaw: None }
    }

    /// The heading of the body x axis, ENU yaw, rad (once started).
    pub fn yaw(&self) -> Option<f64> {
        self.yaw
    }

    /// The gyro bias it estimates, deg/s.
    pub fn bias_dps(&self) -> Vector3<f64> {
        self.bias
    }

    /// One sample; `standing`: no walk is under way.
    pub fn push(&mut self, cfg: &PdrConfig, x: &PdrInput<'_>, standing: bool) -> f64 {
        let n = x.acc_g.norm();
        let w = x.gyr_dps - self.bias;
        let up = self.up.get_or_insert(*x.acc_g);
        // the vertical seen from the body turns by −ω dt as the body turns
        *up -= w.map(f64::to_radians).cross(up) * x.dt;
        *up += (x.dt / cfg.vertical_tau_s).min(1.0) * (x.acc_g - *up);
        let up_n = up.norm();
        if standing && (n - 1.0).abs() < 0.05 && w.norm() < cfg.bias_gate_dps {
            self.bias += (x.dt / cfg.bias_tau_s).min(1.0) * w;
        }
        let yaw = self.yaw.get_or_insert_with(|| crate::attitude::yaw_of(x.attitude));
        if up_n > 1e-6 {
            *yaw += (x.gyr_dps - self.bias).dot(&(*up / up_n)).to_radians() * x.dt;
        }
        if let (Some(m), true) = (x.mag_yaw, cfg.mag_tau_s > 0.0) {
            *yaw += (x.dt / cfg.mag_tau_s).min(1.0) * crate::attitude::wrap_pi(m - *yaw);
        }
        *yaw = crate::attitude::wrap_pi(*yaw);
        *yaw
    }
}

impl Default for HeadingFilter {
    fn default() -> Self {
        HeadingFilter::new()
    }
}

/// Counters of the dead reckoning.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PdrStats {
    /// Steps taken into the position.
    pub steps: u64,
    /// Candidates that started no walk (fidgets, taps).
    pub candidates_dropped: u64,
    /// Steps the speed bound shortened.
    pub speed_bounded_steps: u64,
    /// Distance walked, m.
    pub distance_m: f64,
}

/// What a run's step events add up to (`ins-cli report`'s steps section):
/// fed one event at a time, in time order, at the time of the output that
/// took it.
///
/// Walks are split where two events are more than `gap_s` apart (the dead
/// reckoning's `max_interval_s`: a pause that long ends its walk). The
/// walking time is, summed over the walks, the time from a walk's first
/// event to its last; the cadence counts the steps after each walk's first
/// event (one interval each) over that time. The first event of a walk is
/// late by the walk's confirmation and may stand for several steps
/// ([`StepEvent::steps`]), which is why it starts the clock instead of
/// adding to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepSummary {
    gap_s: f64,
    /// Step events.
    pub events: u64,
    /// Steps (the sum of [`StepEvent::steps`]).
    pub steps: u64,
    /// Walks (runs of events no more than `gap_s` apart).
    pub walks: u64,
    /// Distance by steps, m (the sum of [`StepEvent::distance_m`]).
    pub distance_m: f64,
    /// Shortest and longest step length of the events, m.
    pub min_length_m: f64,
    /// See `min_length_m`.
    pub max_length_m: f64,
    /// Walking time, s (see the type's docs).
    pub walking_s: f64,
    /// Steps within the walking time (after each walk's first event).
    timed_steps: u64,
    last_t: Option<f64>,
}

impl StepSummary {
    /// Nothing yet; walks split at pauses above `gap_s`.
    pub fn new(gap_s: f64) -> Self {
        StepSummary {
            gap_s,
            events: 0,
            steps: 0,
            walks: 0,
            distance_m: 0.0,
            min_length_m: f64::INFINITY,
            max_length_m: f64::NEG_INFINITY,
            walking_s: 0.0,
            timed_steps: 0,
            last_t: None,
        }
    }

    /// One step event, taken by the output at `time_s`.
    pub fn push(&mut self, time_s: f64, e: &StepEvent) {
        self.events += 1;
        self.steps += u64::from(e.steps.max(1));
        self.distance_m += e.distance_m;
        self.min_length_m = self.min_length_m.min(e.length_m);
        self.max_length_m = self.max_length_m.max(e.length_m);
        match self.last_t {
            Some(t) if time_s - t <= self.gap_s => {
                self.walking_s += time_s - t;
                self.timed_steps += u64::from(e.steps.max(1));
            }
            _ => self.walks += 1,
        }
        self.last_t = Some(time_s);
    }

    /// Mean step length, m (distance over steps; NaN without a step).
    pub fn mean_length_m(&self) -> f64 {
        if self.steps == 0 { f64::NAN } else { self.distance_m / self.steps as f64 }
    }

    /// Cadence, steps per minute (NaN without walking time).
    pub fn cadence_per_min(&self) -> f64 {
        if self.walking_s > 0.0 { 60.0 * self.timed_steps as f64 / self.walking_s } else { f64::NAN }
    }
}

/// The dead reckoning of a hand-held unit: steps, lengths, headings, position.
#[derive(Debug, Clone)]
pub struct Pdr {
    cfg: PdrConfig,
    detector: StepDetector,
    /// Horizontal position, m (East, North).
    position: Vector2<f64>,
    /// Sum of the forward axis' horizontal directions since the last candidate.
    heading_sum: Vector2<f64>,
    heading: HeadingFilter,
    pending: [(Candidate, f64); MAX_CONFIRM],
    pending_n: usize,
    walking: bool,
    /// Time of the first step of the walk under way (or the last one).
    walk_start_t: f64,
    last_step_t: f64,
    last_step: Option<StepEvent>,
    /// Velocity of the last step (length / interval along its heading).
    velocity: Vector2<f64>,
    stats: PdrStats,
}

impl Pdr {
    /// Dead reckoning with these settings, at the origin.
    pub fn new(cfg: PdrConfig) -> Self {
        Pdr {
            cfg,
            detector: StepDetector::new(cfg),
            position: Vector2::zeros(),
            heading_sum: Vector2::zeros(),
            heading: HeadingFilter::new(),
            pending: [(Candidate::default(), 0.0); MAX_CONFIRM],
            pending_n: 0,
            walking: false,
            walk_start_t: f64::NEG_INFINITY,
            last_step_t: f64::NEG_INFINITY,
            last_step: None,
            velocity: Vector2::zeros(),
            stats: PdrStats::default(),
        }
    }

    /// Horizontal position, m (East, North).
    pub fn position(&self) -> Vector2<f64> {
        self.position
    }

    /// Move the origin so that the position is `p` now (hand-overs between mounts).
    pub fn set_position(&mut self, p: Vector2<f64>) {
        self.position = p;
    }

    /// Velocity of the walk, m/s (East, North): the last step's length over its
    /// interval while walking, zero otherwise.
    pub fn velocity(&self) -> Vector2<f64> {
        if self.walking { self.velocity } else { Vector2::zeros() }
    }

    /// Whether a walk is under way (confirmed and not paused for `max_interval_s`).
    pub fn walking(&self) -> bool {
        self.walking
    }

    /// Time of the first step of the walk under way (or of the last walk), s.
    pub fn walk_start_s(&self) -> f64 {
        self.walk_start_t
    }

    /// Neither a walk nor a candidate that might start one.
    pub fn standing(&self) -> bool {
        !self.walking && self.pending_n == 0
    }

    /// Counters so far.
    pub fn stats(&self) -> PdrStats {
        self.stats
    }

    /// Forget the walk and the signal history; the position stays.
    pub fn reset_detector(&mut self) {
        self.detector.reset();
        self.pending_n = 0;
        self.walking = false;
        self.heading_sum = Vector2::zeros();
        self.velocity = Vector2::zeros();
    }

    /// Reset the position to the origin.
    pub fn reset_position(&mut self) {
        self.position = Vector2::zeros();
    }

    /// The heading filter.
    pub fn heading(&self) -> &HeadingFilter {
        &self.heading
    }

    /// Feed one sample. Returns the last step taken into the position at this
    /// sample, if any (a confirmation takes several at once: the position
    /// holds them all, the event is the newest).
    pub fn push(&mut self, x: &PdrInput<'_>) -> Option<StepEvent> {
        let time_s = x.time_s;
        if self.walking && time_s - self.last_step_t > self.cfg.max_interval_s {
            self.walking = false;
        }
        if self.pending_n > 0 && time_s - self.pending[self.pending_n - 1].0.time_s > self.cfg.max_interval_s
        {
            // a fidget: the rhythm broke before it became a walk
            self.stats.candidates_dropped += self.pending_n as u64;
            self.pending_n = 0;
        }
        let standing = !self.walking && self.pending_n == 0;
        let yaw = self.heading.push(&self.cfg, x, standing) + self.cfg.heading_offset_deg.to_radians();
        let h = Vector2::new(yaw.cos(), yaw.sin());
        self.heading_sum += h;
        let cand = self.detector.push(time_s, x.dt, x.acc_g.norm())?;
        let heading = if self.heading_sum.norm() > 1e-9 {
            self.heading_sum.y.atan2(self.heading_sum.x)
        } else {
            h.y.atan2(h.x)
        };
        self.heading_sum = Vector2::zeros();
        let in_rhythm = cand.time_s - self.last_cand_time() <= self.cfg.max_interval_s;
        if self.walking && in_rhythm {
            self.last_step = Some(self.take(cand, heading));
            return self.last_step;
        }
        if !in_rhythm {
            self.stats.candidates_dropped += self.pending_n as u64;
            self.pending_n = 0;
            self.walking = false;
        }
        self.pending[self.pending_n] = (cand, heading);
        self.pending_n += 1;
        if self.pending_n < self.cfg.confirm_steps as usize {
            return None;
        }
        self.walking = true;
        self.walk_start_t = self.pending[0].0.time_s;
        let mut last: Option<StepEvent> = None;
        for k in 0..self.pending_n {
            let (c, hd) = self.pending[k];
            let e = self.take(c, hd);
            let (steps, distance_m) = last.map_or((0, 0.0), |l| (l.steps, l.distance_m));
            last = Some(StepEvent { steps: steps + 1, distance_m: distance_m + e.length_m, ..e });
        }
        self.pending_n = 0;
        self.last_step = last;
        last
    }

    fn last_cand_time(&self) -> f64 {
        if self.pending_n > 0 { self.pending[self.pending_n - 1].0.time_s } else { self.last_step_t }
    }

    fn take(&mut self, c: Candidate, heading: f64) -> StepEvent {
        let raw = self.cfg.weinberg_k * c.swing_g.max(0.0).powf(0.25);
        let limit = self.cfg.max_speed_mps * c.interval_s;
        let bounded = raw > limit;
        let length = raw.min(limit);
        if bounded {
            self.stats.speed_bounded_steps += 1;
        }
        let dir = Vector2::new(heading.cos(), heading.sin());
        self.position += length * dir;
        self.velocity = dir * (length / c.interval_s.max(1e-3));
        self.stats.steps += 1;
        self.stats.distance_m += length;
        self.last_step_t = c.time_s;
        StepEvent {
            time_s: c.time_s,
            length_m: length,
            heading_rad: heading,
            bounded,
            steps: 1,
            distance_m: length,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A walk: 1 g plus a step bounce of `amp_g` at `hz`, with tremor at 10 Hz.
    fn run(pdr: &mut Pdr, secs: f64, amp_g: f64, hz: f64, tremor_g: f64, yaw: f64) -> u64 {
        let dt = 0.01;
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
        let w = Vector3::zeros();
        let n0 = pdr.stats().steps;
        let t0 = pdr.last_step_t.max(0.0);
        for k in 0..(secs / dt) as usize {
            let t = t0 + k as f64 * dt;
            let z = 1.0
                + amp_g * (std::f64::consts::TAU * hz * t).sin()
                + tremor_g * (std::f64::consts::TAU * 10.0 * t).sin();
            let a = Vector3::new(0.3 * tremor_g * (std::f64::consts::TAU * 9.3 * t).cos(), 0.0, z);
            pdr.push(&PdrInput { time_s: t, dt, acc_g: &a, gyr_dps: &w, mag_yaw: None, attitude: &q });
        }
        pdr.stats().steps - n0
    }

    /// The coefficients kept for the period before are those a recomputation
    /// gives: a low-pass on a stream stamped in whole milliseconds, 11 and 12
    /// ms alternating, keeps the bits of one that recomputes every time.
    #[test]
    fn the_kept_coefficients_keep_the_bits() {
        let (mut kept, mut fresh) = (Biquad::default(), Biquad::default());
        let mut restored = 0;
        for k in 0..2000 {
            let dt = if k % 3 == 0 { 0.012 } else { 0.011 };
            let v = 1.0 + 0.3 * (0.1 * f64::from(k)).sin();
            fresh.before = None;
            let had = kept.before.is_some_and(|(d, ..)| d == dt) && (dt - kept.dt).abs() > 0.02 * kept.dt;
            restored += usize::from(had);
            assert_eq!(kept.update(v, 3.0, dt).to_bits(), fresh.update(v, 3.0, dt).to_bits(), "sample {k}");
        }
        assert!(restored > 1000, "{restored}");
    }

    #[test]
    fn tremor_alone_takes_no_step() {
        for tremor in [0.014, 0.042, 0.14, 0.3] {
            let mut p = Pdr::new(PdrConfig::default());
            assert_eq!(run(&mut p, 120.0, 0.0, 2.0, tremor, 0.0), 0, "tremor {tremor} g");
            assert_eq!(p.position(), Vector2::zeros());
        }
    }

    #[test]
    fn a_walk_counts_its_steps_along_the_heading() {
        let mut p = Pdr::new(PdrConfig::default());
        let n = run(&mut p, 10.0, 0.2, 2.0, 0.014, std::f64::consts::FRAC_PI_2);
        // 20 bounces in 10 s; the first peak needs two samples of history
        assert!((19..=20).contains(&n), "{n} steps");
        let pos = p.position();
        assert!(pos.x.abs() < 1e-6 && pos.y > 0.0, "north: {pos:?}");
        let len = pos.y / n as f64;
        let want = PdrConfig::default().weinberg_k * (0.4f64 * 0.9).powf(0.25);
        assert!((len - want).abs() < 0.1, "length {len} vs about {want}");
    }

    /// The events account for every step: a walk's confirmation is one event
    /// standing for `confirm_steps` steps, the others one step each, and their
    /// distances sum to the position's path.
    #[test]
    fn the_events_carry_every_step_and_its_distance() {
        let mut p = Pdr::new(PdrConfig::default());
        let q = UnitQuaternion::identity();
        let w = Vector3::zeros();
        let (mut events, mut steps, mut dist, mut first) = (0, 0, 0.0, None);
        for k in 0..1000 {
            let t = k as f64 * 0.01;
            let a = Vector3::new(0.0, 0.0, 1.0 + 0.2 * (std::f64::consts::TAU * 2.0 * t).sin());
            let x = PdrInput { time_s: t, dt: 0.01, acc_g: &a, gyr_dps: &w, mag_yaw: None, attitude: &q };
            if let Some(e) = p.push(&x) {
                events += 1;
                steps += e.steps;
                dist += e.distance_m;
                first.get_or_insert(e);
                if e.steps == 1 {
                    assert_eq!(e.distance_m, e.length_m);
                }
            }
        }
        let s = p.stats();
        assert_eq!(u64::from(steps), s.steps);
        assert_eq!(first.map(|e| e.steps), Some(PdrConfig::default().confirm_steps));
        assert_eq!(events, s.steps - u64::from(PdrConfig::default().confirm_steps) + 1);
        assert!((dist - s.distance_m).abs() < 1e-9 && (dist - p.position().norm()).abs() < 1e-9);
    }

    #[test]
    fn the_summary_adds_up_walks_cadence_and_distance() {
        let ev = |len: f64, steps: u32| StepEvent {
            length_m: len,
            steps,
            distance_m: len * f64::from(steps),
            ..StepEvent::default()
        };
        let mut s = StepSummary::new(1.0);
        assert!(s.mean_length_m().is_nan() && s.cadence_per_min().is_nan());
        // a walk confirmed at 2.0 s with 4 steps, then 10 steps every 0.5 s
        s.push(2.0, &ev(0.6, 4));
        for k in 1..=10 {
            s.push(2.0 + 0.5 * f64::from(k), &ev(0.5 + 0.01 * f64::from(k), 1));
        }
        // a pause of 3 s, another walk of one event and two steps
        s.push(10.0, &ev(0.7, 4));
        s.push(10.5, &ev(0.8, 1));
        assert_eq!((s.events, s.steps, s.walks), (13, 19, 2));
        assert!((s.walking_s - 5.5).abs() < 1e-12, "{}", s.walking_s);
        assert!((s.cadence_per_min() - 60.0 * 11.0 / 5.5).abs() < 1e-9);
        let dist = 2.4 + (1..=10).map(|k| 0.5 + 0.01 * f64::from(k)).sum::<f64>() + 2.8 + 0.8;
        assert!((s.distance_m - dist).abs() < 1e-12);
        assert!((s.mean_length_m() - dist / 19.0).abs() < 1e-12);
        assert_eq!((s.min_length_m, s.max_length_m), (0.51, 0.8));
    }

    #[test]
    fn a_fidget_is_not_a_walk() {
        let mut p = Pdr::new(PdrConfig::default());
        // three bounces, then quiet: fewer than confirm_steps in a rhythm
        run(&mut p, 1.4, 0.2, 2.0, 0.0, 0.0);
        run(&mut p, 5.0, 0.0, 2.0, 0.0, 0.0);
        assert_eq!(p.stats().steps, 0);
        assert!(p.stats().candidates_dropped >= 2);
        assert_eq!(p.position(), Vector2::zeros());
    }

    #[test]
    fn the_speed_bound_shortens_impossible_steps() {
        let cfg = PdrConfig { weinberg_k: 5.0, ..PdrConfig::default() };
        let mut p = Pdr::new(cfg);
        let n = run(&mut p, 10.0, 0.2, 2.0, 0.0, 0.0);
        assert!(n > 10);
        // the first step of the walk counts a full max_interval_s (2.5 m at
        // most); every later one is bounded to 2.5 m/s over its 0.5 s
        assert!(p.stats().speed_bounded_steps >= n - 1, "{} of {n}", p.stats().speed_bounded_steps);
        assert!(p.position().norm() <= 2.5 + 1.25 * (n - 1) as f64 + 1e-9);
    }

    #[test]
    fn the_heading_turns_with_the_rate_about_the_vertical_whichever_way_the_unit_is_held() {
        let cfg = PdrConfig::default();
        // held upright: the vertical is body y; 90 deg/s about it for 1 s
        let mut h = HeadingFilter::new();
        let q = UnitQuaternion::identity();
        let up = Vector3::new(0.0, 1.0, 0.0);
        let w = Vector3::new(0.0, 90.0, 0.0);
        let mut yaw = 0.0;
        for k in 0..100 {
            let x = PdrInput {
                time_s: k as f64 * 0.01,
                dt: 0.01,
                acc_g: &up,
                gyr_dps: &w,
                mag_yaw: None,
                attitude: &q,
            };
            yaw = h.push(&cfg, &x, false);
        }
        assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 0.02, "{yaw}");
        // standing with a bias of 0.5 deg/s about the vertical: learnt, not integrated
        let mut h = HeadingFilter::new();
        let z = Vector3::z();
        let b = Vector3::new(0.0, 0.0, 0.5);
        for k in 0..12000 {
            let x = PdrInput {
                time_s: k as f64 * 0.01,
                dt: 0.01,
                acc_g: &z,
                gyr_dps: &b,
                mag_yaw: None,
                attitude: &q,
            };
            yaw = h.push(&cfg, &x, true);
        }
        assert!((h.bias_dps() - b).norm() < 0.01, "{:?}", h.bias_dps());
        // 120 s at 0.5 deg/s would be 60 deg; learnt in ~10 s it is about 5
        assert!(yaw.to_degrees().abs() < 6.0, "{}", yaw.to_degrees());
    }

    #[test]
    fn a_hand_that_tilts_in_a_turn_turns_by_the_turn() {
        // the walker turns 90 deg about the vertical in 1 s while the hand
        // rolls 60 deg and back; attitude Rz(psi) Rx(phi): the body rate is
        // psi' (0, sin phi, cos phi) + (phi', 0, 0), gravity in the body
        // (0, sin phi, cos phi). A vertical that only low-passed the specific
        // force would lag the roll and read psi' cos(lag): part of the turn lost
        let cfg = PdrConfig::default();
        let q = UnitQuaternion::identity();
        let mut h = HeadingFilter::new();
        let dt = 0.01;
        let (mut psi, mut phi): (f64, f64) = (0.0, 0.0);
        let mut yaw = 0.0;
        for k in 0..300 {
            let psi_rate = if (50..150).contains(&k) { 90.0_f64.to_radians() } else { 0.0 };
            let phi_rate = match k {
                50..100 => 120.0_f64.to_radians(),
                100..150 => -120.0_f64.to_radians(),
                _ => 0.0,
            };
            let acc = Vector3::new(0.0, phi.sin(), phi.cos());
            let w = (Vector3::new(0.0, phi.sin(), phi.cos()) * psi_rate + Vector3::new(phi_rate, 0.0, 0.0))
                .map(f64::to_degrees);
            let x =
                PdrInput { time_s: k as f64 * dt, dt, acc_g: &acc, gyr_dps: &w, mag_yaw: None, attitude: &q };
            yaw = h.push(&cfg, &x, false);
            psi += psi_rate * dt;
            phi += phi_rate * dt;
        }
        assert!((yaw - psi).to_degrees().abs() < 1.0, "{} against {}", yaw.to_degrees(), psi.to_degrees());
    }

    #[test]
    fn config_ranges() {
        let s = Section::new("pdr");
        assert!(PdrConfig::default().validate(&s).is_ok());
        let bad = PdrConfig { confirm_steps: 0, ..PdrConfig::default() };
        assert!(
            matches!(bad.validate(&s), Err(ConfigError::Invalid { field, .. }) if field == "pdr.confirm_steps")
        );
        let bad = PdrConfig { max_interval_s: 0.1, ..PdrConfig::default() };
        assert!(
            matches!(bad.validate(&s), Err(ConfigError::Invalid { field, .. }) if field == "pdr.max_interval_s")
        );
    }
}
