//! Error-state (indirect) Kalman filter for zero-velocity-aided inertial
//! navigation, as in pyshoe and OpenShoe, propagated at the sensor rate.
//!
//! Nominal state: position `p`, velocity `v` (navigation frame, ENU, m and m/s),
//! attitude `q` (body → navigation), accelerometer bias `b_a` (m/s², body) and
//! gyroscope bias `b_g` (rad/s, body). Error state, 15 elements, in this order:
//! `δp, δv, δθ, δb_a, δb_g`, with the attitude error in the navigation frame,
//! `q_true = Exp(δθ) ⊗ q̂`. Error dynamics (`R = C(q̂)`, `f = f_b − b_a`):
//!
//! ```text
//! δṗ = δv
//! δv̇ = −[R f]× δθ − R δb_a + w_a
//! δθ̇ = −R δb_g + w_g
//! δḃ_a = w_ba,  δḃ_g = w_bg
//! ```
//!
//! Measurements (all select single error states, so they are processed as
//! sequential scalar updates, exactly equivalent to the stacked update for a
//! diagonal R):
//! - zero-velocity update (ZUPT): `z = 0`, `h = v̂`;
//! - zero-angular-rate update (ZARU): `z = ω_m`, `h = b̂_g`;
//! - magnetometer heading: `z = ψ_mag`, `h = ψ(q̂)`, `H = e_z` on `δθ`, with a
//!   time-correlated error (see [`Eskf::heading`]).
//! - stance height: in a stance on the same floor as the previous one,
//!   `z = h_floor`, `h = p̂_z` (see [`Eskf::stance_height`] and
//!   [`stance_height`]).
//!
//! Covariance: stored as its packed upper triangle ([`PackedCov`]), so it is
//! symmetric by construction; propagation `P ← F P Fᵀ + Q` with `F = I + A·dt`
//! on the 3 × 3 blocks that `F` changes (no dense 15×15 product); updates in
//! `P ← P − k cᵀ` per scalar update, which is the Joseph form
//! `(I − K h)P(I − K h)ᵀ + r K Kᵀ` to floating-point rounding for the gain
//! `k = c/s` it computes (see [`Eskf::update_scalar`]). The scalar updates of
//! one step are applied to the triangle together, in one pass, at
//! [`Eskf::inject`] (see `UpdateBatch`: same gains, same order).
//!
//! With [`Eskf::record_steps`] the filter keeps a [`StepLog`] of each step for
//! the stride smoother ([`crate::smoother`]).

mod blocks;
pub mod stance_height;

pub use stance_height::StanceHeightConfig;

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// 15 × 15 covariance.
pub type Cov15 = SMatrix<f64, 15, 15>;

/// Start of column `b` in the packed upper triangle.
const fn tri(b: usize) -> usize {
    b * (b + 1) / 2
}

/// Packed position of element `(a, b)` of a symmetric 15 × 15 matrix.
#[inline(always)]
const fn at(a: usize, b: usize) -> usize {
    if a <= b { tri(b) + a } else { tri(a) + b }
}

/// A symmetric 15 × 15 matrix stored as its upper triangle, column by column
/// (120 numbers): symmetric by construction, and every update touches each
/// independent element once, contiguously.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PackedCov([f64; 120]);

impl PackedCov {
    /// Element `(a, b)`.
    #[inline(always)]
    pub fn get(&self, a: usize, b: usize) -> f64 {
        self.0[at(a, b)]
    }

    /// The full matrix.
    pub fn to_dense(&self) -> Cov15 {
        Cov15::from_fn(|a, b| self.get(a, b))
    }

    /// The upper triangle of a matrix (assumed symmetric).
    pub fn from_dense(m: &Cov15) -> Self {
        let mut p = [0.0; 120];
        for b in 0..15 {
            for a in 0..=b {
                p[at(a, b)] = m[(a, b)];
            }
        }
        PackedCov(p)
    }
}

/// Index of the first element of each error-state block.
pub mod idx {
    /// Position error.
    pub const P: usize = 0;
    /// Velocity error.
    pub const V: usize = 3;
    /// Attitude error (navigation frame).
    pub const TH: usize = 6;
    /// Accelerometer bias error.
    pub const BA: usize = 9;
    /// Gyroscope bias error.
    pub const BG: usize = 12;
}

/// Noise and initial-uncertainty settings of the filter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EskfConfig {
    /// Accelerometer white noise, m/s²/√Hz.
    pub acc_noise: f64,
    /// Gyroscope white noise, rad/s/√Hz.
    pub gyr_noise: f64,
    /// Accelerometer bias random walk, m/s³/√Hz.
    pub acc_bias_walk: f64,
    /// Gyroscope bias random walk, rad/s²/√Hz.
    pub gyr_bias_walk: f64,
    /// Standard deviation of a zero-velocity pseudo-measurement, m/s.
    pub zupt_sigma: f64,
    /// Zero-angular-rate updates while still and the measured rate is below
    /// `zaru_max_dps` on every axis. A foot in stance still rolls by several
    /// degrees per second: an update that takes that for zero would teach the
    /// filter a false gyro bias (measured on the x-io loops: closed-loop errors
    /// grew from 0.12 m to 0.65 m and from 0.17 m to 7.3 m with an ungated ZARU).
    pub zaru: bool,
    /// Largest per-axis rate (bias-corrected) at which a ZARU is applied, deg/s.
    #[serde(skip)]
    pub zaru_max_dps: f64,
    /// Standard deviation of a zero-angular-rate pseudo-measurement, rad/s.
    pub zaru_sigma: f64,
    /// The vertical part of the ZARU (the navigation frame's z component of
    /// the gyro bias, the one that turns the heading) only from quiet periods
    /// at least this long, s: the rate (bias-corrected, every axis) must stay
    /// below `zaru_yaw_quiet_dps` throughout. The vertical parts of a quiet
    /// period's ZARUs are held until it reaches this length and then applied
    /// as one update with their mean (and each one as it comes after that);
    /// a period that ends sooner drops them. The horizontal part (roll and
    /// pitch) is updated at every ZARU. A walking stance lasts well under a
    /// second between swings of hundreds of degrees per second, so only
    /// standing teaches the filter its heading bias: the foot of a walker
    /// that pivots about the vertical, or sways before the first step, below
    /// `zaru_max_dps`, no longer passes for a gyro bias (docs/navigation.md
    /// "The ZARU's heading part only from standing"). 0: the whole ZARU at
    /// every update (before).
    #[serde(skip)]
    pub zaru_yaw_quiet_s: f64,
    /// The rate limit of `zaru_yaw_quiet_s`, deg/s.
    #[serde(skip)]
    pub zaru_yaw_quiet_dps: f64,
    /// Standard deviation of the white part of a magnetometer heading's error
    /// (sensor noise, the sample-and-hold of the magnetometer's output), rad.
    pub heading_sigma: f64,
    /// Standard deviation of the correlated part of a magnetometer heading's
    /// error (residual hard and soft iron, local disturbances of the field), rad.
    /// It is a first-order Gauss–Markov process with correlation time
    /// `heading_bias_tau_s`, so repeated headings do not average it away (see
    /// [`Eskf::heading`]). 0 treats every heading as independent.
    #[serde(skip)]
    pub heading_bias_sigma: f64,
    /// Correlation time of the correlated heading error, s.
    #[serde(skip)]
    pub heading_bias_tau_s: f64,
    /// Initial attitude uncertainty (roll, pitch), rad.
    #[serde(skip)]
    pub init_tilt_sigma: f64,
    /// Initial heading uncertainty, rad.
    #[serde(skip)]
    pub init_heading_sigma: f64,
    /// Initial accelerometer-bias uncertainty, m/s².
    pub init_acc_bias_sigma: f64,
    /// Initial gyroscope-bias uncertainty, rad/s.
    pub init_gyr_bias_sigma: f64,
    /// Which attitude rotates a sample's specific force into the navigation
    /// frame in [`Eskf::predict`] (see [`ForceAttitude`]).
    #[serde(skip)]
    pub force_attitude: ForceAttitude,
    /// `[eskf.filter.stance_height]`: the height of a stance on the same
    /// floor as the previous one is observed equal to it
    /// ([`Eskf::stance_height`], [`stance_height`]).
    pub stance_height: StanceHeightConfig,
}

/// Which attitude rotates a sample's specific force in [`Eskf::predict`]
/// (`eskf.filter.force_attitude`).
///
/// A sample at `t_k` carries the rate `ω_k` that turns the attitude from
/// `q_{k−1}` to `q_k` and the specific force `f_k` measured at `t_k`, in the
/// body frame of that instant. `f_k` belongs with `q_k`; rotating it with
/// `q_{k−1}` puts it one sample late in attitude, an error of `ω dt × f` (in a
/// swing, 5 rad/s · 5 ms · 20 m/s² = 0.5 m/s²) that is systematic over each
/// stride. pyshoe rotates with `q_k`; the engine's strapdown modes do too.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ForceAttitude {
    /// The attitude before this sample's gyro step, `q_{k−1}` (the filter's
    /// behaviour before this option existed).
    Previous,
    /// The attitude after this sample's gyro step, `q_k`: the attitude at the
    /// instant the specific force was measured (the default).
    #[default]
    Updated,
}

impl EskfConfig {
    /// Range checks ([`crate::config::Section`]): noises and measurement
    /// sigmas finite and > 0 (a zero sigma makes an update singular, a NaN or
    /// infinite one wrecks the filter), the bias walks, the initial
    /// uncertainties and the heading's correlated part finite and >= 0 (0: a
    /// constant bias, a state known at the start, independent headings).
    pub fn validate(&self, s: &crate::config::Section) -> Result<(), crate::config::ConfigError> {
        s.positive(self.acc_noise, "acc_noise")?;
        s.positive(self.gyr_noise, "gyr_noise")?;
        s.non_negative(self.acc_bias_walk, "acc_bias_walk")?;
        s.non_negative(self.gyr_bias_walk, "gyr_bias_walk")?;
        s.positive(self.zupt_sigma, "zupt_sigma")?;
        s.positive(self.zaru_max_dps, "zaru_max_dps")?;
        s.positive(self.zaru_sigma, "zaru_sigma")?;
        s.non_negative(self.zaru_yaw_quiet_s, "zaru_yaw_quiet_s")?;
        s.positive(self.zaru_yaw_quiet_dps, "zaru_yaw_quiet_dps")?;
        s.non_negative(self.heading_sigma, "heading_sigma")?;
        s.non_negative(self.heading_bias_sigma, "heading_bias_sigma")?;
        s.check(
            self.heading_sigma > 0.0 || self.heading_bias_sigma > 0.0,
            "heading_sigma",
            "heading_sigma and heading_bias_sigma must not both be 0",
        )?;
        s.positive(self.heading_bias_tau_s, "heading_bias_tau_s")?;
        // an initial uncertainty of 0 is a state known exactly (pyshoe's
        // filter, configs/pyshoe-filter.toml, starts with zero bias sigmas)
        s.non_negative(self.init_tilt_sigma, "init_tilt_sigma")?;
        s.non_negative(self.init_heading_sigma, "init_heading_sigma")?;
        s.non_negative(self.init_acc_bias_sigma, "init_acc_bias_sigma")?;
        s.non_negative(self.init_gyr_bias_sigma, "init_gyr_bias_sigma")
    }
}

impl Default for EskfConfig {
    fn default() -> Self {
        EskfConfig {
            acc_noise: 0.5,
            gyr_noise: 0.01,
            acc_bias_walk: 1e-4,
            gyr_bias_walk: 1e-5,
            zupt_sigma: 0.01,
            zaru: true,
            zaru_max_dps: 1.0,
            zaru_sigma: 0.005,
            zaru_yaw_quiet_s: 1.5,
            zaru_yaw_quiet_dps: 30.0,
            heading_sigma: 0.05,
            heading_bias_sigma: 0.05,
            heading_bias_tau_s: 60.0,
            init_tilt_sigma: 0.02,
            init_heading_sigma: 0.001,
            init_acc_bias_sigma: 0.05,
            init_gyr_bias_sigma: 0.002,
            force_attitude: ForceAttitude::Updated,
            stance_height: StanceHeightConfig::default(),
        }
    }
}

/// The filter.
#[derive(Debug, Clone)]
pub struct Eskf {
    cfg: EskfConfig,
    gravity: f64,
    /// Position, m.
    pub p: Vector3<f64>,
    /// Velocity, m/s.
    pub v: Vector3<f64>,
    /// Attitude, body → navigation.
    pub q: UnitQuaternion<f64>,
    /// Accelerometer bias, m/s².
    pub b_a: Vector3<f64>,
    /// Gyroscope bias, rad/s.
    pub b_g: Vector3<f64>,
    cov: PackedCov,
    /// Scalar updates whose gains are computed but not yet applied to `cov`.
    batch: UpdateBatch,
    dx: SVector<f64, 15>,
    pending: bool,
    /// Time since the last heading update (or since the start, whose heading is
    /// taken as one), s: the correlation of the next heading's error with it.
    heading_age_s: f64,
    /// Time since the propagated rate last exceeded `zaru_yaw_quiet_dps`, s.
    quiet_s: f64,
    /// The vertical ZARU parts held in the current quiet period.
    yaw_held: HeldRows,
    /// What the smoother needs of the current step, when recording.
    log: Option<Box<StepLog>>,
    /// The floor of the stance-height update.
    floor: stance_height::Floor,
}

/// The transition matrix of one propagation step, `F = I + A·dt`, by its
/// non-identity blocks (see [`Eskf::predict`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// The step, s (`F₀₁ = dt·I`).
    pub dt: f64,
    /// `F₁₂ = −dt [R f]×`: velocity error from attitude error.
    pub f_v_th: Matrix3<f64>,
    /// `F₁₃ = F₂₄ = −dt R`: velocity error from accelerometer bias error and
    /// attitude error from gyroscope bias error.
    pub f_r: Matrix3<f64>,
}

impl Transition {
    /// No propagation (`F = I`).
    pub fn identity() -> Self {
        Transition { dt: 0.0, f_v_th: Matrix3::zeros(), f_r: Matrix3::zeros() }
    }

    /// `Fᵀ x`.
    pub fn transpose_mul(&self, x: &SVector<f64, 15>) -> SVector<f64, 15> {
        let blk = |i: usize| -> Vector3<f64> { x.fixed_rows::<3>(3 * i).into_owned() };
        let (x0, x1, x2) = (blk(0), blk(1), blk(2));
        let mut y = *x;
        y.fixed_rows_mut::<3>(idx::V).axpy(self.dt, &x0, 1.0);
        y.fixed_rows_mut::<3>(idx::TH).gemv_tr(1.0, &self.f_v_th, &x1, 1.0);
        y.fixed_rows_mut::<3>(idx::BA).gemv_tr(1.0, &self.f_r, &x1, 1.0);
        y.fixed_rows_mut::<3>(idx::BG).gemv_tr(1.0, &self.f_r, &x2, 1.0);
        y
    }
}

/// One scalar measurement update as a smoother needs it: the measured error
/// state, the innovation over its variance `y/s`, and the gain `k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarUpdate {
    /// Index of the error state measured (the first of the block, with `row`).
    pub state: usize,
    /// The measurement's row on the 3-element block starting at `state`
    /// ([`Eskf::update_row`]); `None`: the state `state` alone.
    pub row: Option<[f64; 3]>,
    /// Innovation divided by its variance, `y/s`.
    pub innovation_over_var: f64,
    /// Gain `k = P e / s`.
    pub gain: [f64; 15],
}

/// The record of one filter step (one propagation and the updates that
/// followed it), kept when [`Eskf::record_steps`] is on.
#[derive(Debug, Clone, PartialEq)]
pub struct StepLog {
    /// The propagation into this step.
    pub transition: Transition,
    /// The scalar updates of this step, in the order applied (at most nine:
    /// heading, three ZUPT, three ZARU, the held mean of a quiet period's
    /// vertical ZARUs and the stance height; the vector keeps its capacity).
    pub updates: Vec<ScalarUpdate>,
}

/// Rows `h` and measured values `z` of scalar measurements of the gyro bias
/// held for later (the vertical ZARU parts of a quiet period not yet long
/// enough, [`EskfConfig::zaru_yaw_quiet_s`]): their sums.
#[derive(Debug, Clone, Copy, Default)]
struct HeldRows {
    n: u32,
    h: Vector3<f64>,
    z: f64,
}

impl HeldRows {
    fn push(&mut self, h: &Vector3<f64>, z: f64) {
        self.n += 1;
        self.h += h;
        self.z += z;
    }

    /// The mean row, the mean value and the count, emptying the sums; `None` if empty.
    fn take_mean(&mut self) -> Option<(Vector3<f64>, f64, f64)> {
        let held = std::mem::take(self);
        (held.n > 0).then(|| {
            let n = f64::from(held.n);
            (held.h / n, held.z / n, n)
        })
    }
}

/// Most scalar updates held before they are applied to the covariance (a
/// still sample makes at most eight: heading, three ZUPT, three ZARU, a held
/// mean of vertical ZARUs).
const MAX_BATCH: usize = 8;

/// Sequential scalar updates whose covariance changes are deferred and then
/// applied in one pass over the packed triangle.
///
/// Scalar update `m` (state `j`, column `c = P⁽ᵐ⁻¹⁾ eⱼ` of the covariance it
/// sees, gain `k = c/s`) changes the covariance by `−k cᵀ` (see
/// [`Eskf::update_scalar`] for why this is the Joseph form to rounding). A
/// later update needs only its own column of the updated covariance: the
/// stored column plus the held terms evaluated at that one column (15 · m
/// multiply-adds). The triangle itself is touched once, at [`Eskf::inject`]
/// (or before anything else reads or changes it), with all terms together:
/// `P ← P − Σₘ kₘ cₘᵀ`. Gains, error estimate and covariance are those of the
/// sequential updates in the same order; only the order of the floating-point
/// additions differs. Stored as `u_m = −kₘ`, `v_m = cₘ`, padded to 16.
#[derive(Debug, Clone)]
struct UpdateBatch {
    n: usize,
    u: [[f64; 16]; MAX_BATCH],
    v: [[f64; 16]; MAX_BATCH],
}

impl UpdateBatch {
    fn new() -> Self {
        UpdateBatch { n: 0, u: [[0.0; 16]; MAX_BATCH], v: [[0.0; 16]; MAX_BATCH] }
    }

    /// Column `j` of the covariance with the held terms applied.
    #[inline(always)]
    fn column(&self, cov: &PackedCov, j: usize) -> [f64; 15] {
        // padded to 16 and summed term by term: independent lanes that vectorise
        let mut c = [0.0; 16];
        for (i, ci) in c.iter_mut().take(15).enumerate() {
            *ci = cov.get(i, j);
        }
        for (u, v) in self.u[..self.n].iter().zip(&self.v[..self.n]) {
            let vj = v[j];
            for (ci, ui) in c.iter_mut().zip(u) {
                *ci += ui * vj;
            }
        }
        std::array::from_fn(|i| c[i])
    }

    /// Hold one update: gain `k` and the column `c` it was computed from.
    #[inline(always)]
    fn push(&mut self, k: &[f64; 15], c: &[f64; 15]) {
        let m = self.n;
        for (u, ki) in self.u[m].iter_mut().zip(k) {
            *u = -ki;
        }
        self.v[m][..15].copy_from_slice(c);
        self.n += 1;
    }

    /// Apply the held terms to `cov` and empty the batch.
    #[inline]
    fn apply(&mut self, cov: &mut PackedCov) {
        self.apply_to(cov);
        self.n = 0;
    }

    /// Apply the held terms to `cov`, keeping them, on the fastest code path
    /// this CPU has: the same source compiled for AVX2 (four lanes per
    /// instruction instead of two) where the CPU has it, with the same order
    /// of operations and no fused multiply-add, so both paths give the same
    /// bits (tested).
    #[inline]
    fn apply_to(&self, cov: &mut PackedCov) {
        if self.n == 0 {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: `apply_avx2` needs AVX2, which was just detected.
            #[allow(unsafe_code)]
            unsafe {
                self.apply_avx2(cov)
            };
            return;
        }
        self.apply_body(cov);
    }

    /// [`UpdateBatch::apply_body`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn apply_avx2(&self, cov: &mut PackedCov) {
        self.apply_body(cov);
    }

    #[inline(always)]
    fn apply_body(&self, cov: &mut PackedCov) {
        macro_rules! go {
            ($($m:literal)*) => {
                match self.n {
                    0 => {}
                    $($m => apply_terms::<$m>(cov, &self.u, &self.v),)*
                    _ => apply_terms::<MAX_BATCH>(cov, &self.u, &self.v),
                }
            };
        }
        go!(1 2 3 4 5 6 7);
    }
}

/// `P += Σ_{r<R} u_r v_rᵀ` on the packed upper triangle, one pass over it.
/// Each column's increment is summed term by term over a fixed 4, 8, 12 or 16 rows
/// (independent lanes, which vectorise and keep no long chain of dependent
/// additions), then added to the column's `b + 1` stored elements.
#[inline(always)]
fn apply_terms<const R: usize>(cov: &mut PackedCov, u: &[[f64; 16]; MAX_BATCH], v: &[[f64; 16]; MAX_BATCH]) {
    #[inline(always)]
    fn column<const R: usize, const L: usize>(
        cov: &mut PackedCov,
        u: &[[f64; 16]; MAX_BATCH],
        v: &[[f64; 16]; MAX_BATCH],
        b: usize,
    ) {
        let mut t = [0.0; L];
        for r in 0..R {
            let vb = v[r][b];
            for (ti, ui) in t.iter_mut().zip(&u[r][..L]) {
                *ti += ui * vb;
            }
        }
        for (p, ti) in cov.0[tri(b)..tri(b) + b + 1].iter_mut().zip(&t) {
            *p += ti;
        }
    }
    for b in 0..4 {
        column::<R, 4>(cov, u, v, b);
    }
    for b in 4..8 {
        column::<R, 8>(cov, u, v, b);
    }
    for b in 8..12 {
        column::<R, 12>(cov, u, v, b);
    }
    for b in 12..15 {
        column::<R, 16>(cov, u, v, b);
    }
}

#[inline]
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

impl Eskf {
    /// A filter at rest at the origin with attitude `q` and gravity magnitude `gravity` (m/s²).
    pub fn new(cfg: EskfConfig, q: UnitQuaternion<f64>, gravity: f64) -> Self {
        let mut cov = PackedCov([0.0; 120]);
        let set = |cov: &mut PackedCov, i: usize, s: f64| cov.0[at(i, i)] = s * s;
        for k in 0..3 {
            // the start defines the origin; a millimetre keeps P positive definite
            set(&mut cov, idx::P + k, 1e-3);
            set(&mut cov, idx::V + k, 1e-3);
        }
        set(&mut cov, idx::TH, cfg.init_tilt_sigma);
        set(&mut cov, idx::TH + 1, cfg.init_tilt_sigma);
        set(&mut cov, idx::TH + 2, cfg.init_heading_sigma);
        for k in 0..3 {
            set(&mut cov, idx::BA + k, cfg.init_acc_bias_sigma);
            set(&mut cov, idx::BG + k, cfg.init_gyr_bias_sigma);
        }
        Eskf {
            cfg,
            gravity,
            p: Vector3::zeros(),
            v: Vector3::zeros(),
            q,
            b_a: Vector3::zeros(),
            b_g: Vector3::zeros(),
            cov,
            batch: UpdateBatch::new(),
            dx: SVector::zeros(),
            pending: false,
            heading_age_s: 0.0,
            quiet_s: 0.0,
            yaw_held: HeldRows::default(),
            log: None,
            floor: stance_height::Floor::default(),
        }
    }

    /// Keep a [`StepLog`] of every step (for a smoother); off by default, and
    /// then the filter does no extra work.
    pub fn record_steps(&mut self, on: bool) {
        if on != self.log.is_some() {
            self.log = on.then(|| {
                Box::new(StepLog { transition: Transition::identity(), updates: Vec::with_capacity(9) })
            });
        }
    }

    /// The record of the current step (since the last [`Eskf::predict`]), when recording.
    pub fn step_log(&self) -> Option<&StepLog> {
        self.log.as_deref()
    }

    /// The covariance (a copy, as a full matrix), with the updates made so far.
    pub fn covariance(&self) -> Cov15 {
        self.packed_covariance().to_dense()
    }

    /// The covariance as it is stored, the packed upper triangle (a copy),
    /// with the updates made so far.
    pub fn packed_covariance(&self) -> PackedCov {
        let mut c = self.cov;
        self.batch.apply_to(&mut c);
        c
    }

    /// Apply the held covariance updates (see [`UpdateBatch`]).
    #[inline]
    fn flush(&mut self) {
        self.batch.apply(&mut self.cov);
    }

    /// Re-start at attitude `q` keeping position (after a recalibration).
    pub fn reset_attitude(&mut self, q: UnitQuaternion<f64>) {
        let (p, floor) = (self.p, self.floor);
        let recording = self.log.is_some();
        *self = Eskf::new(self.cfg, q, self.gravity);
        self.p = p;
        self.floor = floor;
        self.record_steps(recording);
    }

    /// Reset position (and velocity) to zero.
    pub fn reset_position(&mut self) {
        self.flush();
        self.p = Vector3::zeros();
        self.v = Vector3::zeros();
        self.floor = stance_height::Floor::default();
        for i in 0..6 {
            for j in 0..15 {
                self.cov.0[at(i, j)] = 0.0;
            }
        }
    }

    /// Linear acceleration in the navigation frame for a specific force `f_b` (m/s²).
    #[inline]
    pub fn nav_acceleration(&self, f_b: &Vector3<f64>) -> Vector3<f64> {
        let mut a = self.q * (f_b - self.b_a);
        a.z -= self.gravity;
        a
    }

    /// Propagate over `dt` with specific force `f_b` (m/s², body) and angular rate
    /// `w_b` (rad/s, body). Returns the linear acceleration used. The specific
    /// force is rotated with the attitude `force_attitude` names ([`ForceAttitude`]).
    pub fn predict(&mut self, f_b: &Vector3<f64>, w_b: &Vector3<f64>, dt: f64) -> Vector3<f64> {
        self.flush();
        let f = f_b - self.b_a;
        let q_prev = self.q;
        if dt > 0.0 {
            let w = w_b - self.b_g;
            self.q = crate::attitude::integrate_gyro(&self.q, &w, dt);
            if w.amax() > self.cfg.zaru_yaw_quiet_dps.to_radians() {
                self.quiet_s = 0.0;
                self.yaw_held = HeldRows::default();
            } else {
                self.quiet_s += dt;
            }
        }
        let q_force = match self.cfg.force_attitude {
            ForceAttitude::Previous => q_prev,
            ForceAttitude::Updated => self.q,
        };
        let r = q_force.to_rotation_matrix().into_inner();
        let rf = r * f;
        let mut a = rf;
        a.z -= self.gravity;
        if dt > 0.0 {
            self.p += self.v * dt + a * (0.5 * dt * dt);
            self.v += a * dt;
            self.heading_age_s += dt;
            self.propagate_covariance(&r, &rf, dt);
        } else if let Some(log) = self.log.as_mut() {
            log.transition = Transition::identity();
            log.updates.clear();
        }
        a
    }

    /// `P ← F P Fᵀ + Q` (see the `blocks` module: which blocks change, and
    /// how the products are vectorised).
    #[inline]
    fn propagate_covariance(&mut self, r: &Matrix3<f64>, rf: &Vector3<f64>, dt: f64) {
        // F₁₂ = [w]× with w = −dt R f; F₁₃ = F₂₄ = −dt R
        let w12 = rf * -dt;
        let fr = r * -dt;
        if let Some(log) = self.log.as_mut() {
            log.transition = Transition { dt, f_v_th: skew(&w12), f_r: fr };
            log.updates.clear();
        }
        let c = &self.cfg;
        let q = blocks::StepNoise {
            v: c.acc_noise * c.acc_noise * dt,
            theta: c.gyr_noise * c.gyr_noise * dt,
            acc_bias: c.acc_bias_walk * c.acc_bias_walk * dt,
            gyr_bias: c.gyr_bias_walk * c.gyr_bias_walk * dt,
        };
        blocks::propagate(&mut self.cov, &w12, &fr, dt, q);
    }

    /// One scalar measurement of error state `j`: innovation `y` (measured minus
    /// predicted), noise variance `var`. Accumulates the error estimate; call
    /// [`Eskf::inject`] after the last update of a batch.
    pub fn update_scalar(&mut self, j: usize, y: f64, var: f64) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: `update_scalar_avx2` needs AVX2, which was just detected.
            #[allow(unsafe_code)]
            unsafe {
                self.update_scalar_avx2(j, y, var)
            };
            return;
        }
        self.update_scalar_body(j, y, var);
    }

    /// [`Eskf::update_scalar_body`] compiled for AVX2: the same operations in
    /// the same order, four lanes at a time (the same bits, as
    /// [`UpdateBatch::apply_to`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn update_scalar_avx2(&mut self, j: usize, y: f64, var: f64) {
        self.update_scalar_body(j, y, var);
    }

    #[inline(always)]
    fn update_scalar_body(&mut self, j: usize, y: f64, var: f64) {
        if self.batch.n == MAX_BATCH {
            self.flush();
        }
        let c = self.batch.column(&self.cov, j);
        let s = c[j] + var;
        if s.is_nan() || s <= 0.0 {
            return;
        }
        // one division: k = c · (1/s), within 2 ulp of c/s
        let inv_s = 1.0 / s;
        let k: [f64; 15] = std::array::from_fn(|i| c[i] * inv_s);
        let innovation = y - self.dx[j];
        for (d, ki) in self.dx.iter_mut().zip(&k) {
            *d += ki * innovation;
        }
        if let Some(log) = self.log.as_mut() {
            log.updates.push(ScalarUpdate {
                state: j,
                row: None,
                innovation_over_var: innovation * inv_s,
                gain: k,
            });
        }
        // The Joseph form (I − k eⱼᵀ) P (I − k eⱼᵀ)ᵀ + var k kᵀ expands to
        // P − k cᵀ − c kᵀ + s k kᵀ = P − k cᵀ + d kᵀ with d = s k − c. With the
        // gain computed as k = c · (1/s), d is the rounding of that division
        // and product, |dᵢ| ≤ 2ε|cᵢ|, so d kᵀ is at the rounding of k cᵀ itself: the
        // expanded Joseph form and P − k cᵀ agree to floating-point noise (the
        // expansion never had the Joseph form's sum-of-PSD-terms property), and
        // the covariance update is P − k cᵀ on the packed upper triangle
        // (symmetric by construction), applied with the other updates of this
        // step in one pass (UpdateBatch). Positive definiteness over hour-long
        // runs is tested below.
        self.batch.push(&k, &c);
        self.pending = true;
    }

    /// Zero-velocity update.
    pub fn zupt(&mut self) {
        self.zupt_isotropic(self.cfg.zupt_sigma * self.cfg.zupt_sigma);
    }

    /// Zero-velocity update with variance `var` on each navigation axis.
    fn zupt_isotropic(&mut self, var: f64) {
        for k in 0..3 {
            self.update_scalar(idx::V + k, -self.v[k], var);
        }
    }

    /// Zero-velocity update with standard deviation `sigma` on each
    /// navigation axis ([`Eskf::zupt`] uses `zupt_sigma`).
    pub fn zupt_with_sigma(&mut self, sigma: f64) {
        self.zupt_isotropic(sigma * sigma);
    }

    /// Zero-angular-rate update with the measured rate `w_b` (rad/s). With
    /// `zaru_yaw_quiet_s` > 0 it is made in the navigation frame, `z = R ω_m`,
    /// `h = R b̂_g` row by row: with the isotropic noise `zaru_sigma` the three
    /// rows are the same update as the three body axes (to rounding), and the
    /// third, vertical row waits for a quiet period of that length (see
    /// [`EskfConfig::zaru_yaw_quiet_s`]). Where all three rows apply with the
    /// same noise (a long quiet period, nothing held) the body axes' update
    /// is used: the same to rounding, and cheaper (no rotation, one column
    /// per row).
    pub fn zaru(&mut self, w_b: &Vector3<f64>) {
        let var = self.cfg.zaru_sigma * self.cfg.zaru_sigma;
        if self.cfg.zaru_yaw_quiet_s <= 0.0 {
            for k in 0..3 {
                self.update_scalar(idx::BG + k, w_b[k] - self.b_g[k], var);
            }
            return;
        }
        if self.quiet_s >= self.cfg.zaru_yaw_quiet_s && self.yaw_held.n == 0 {
            // all three rows with the same noise: the body axes' update (to rounding)
            for k in 0..3 {
                self.update_scalar(idx::BG + k, w_b[k] - self.b_g[k], var);
            }
            return;
        }
        let r = self.q.to_rotation_matrix().into_inner();
        let row = |a: usize| Vector3::new(r[(a, 0)], r[(a, 1)], r[(a, 2)]);
        let w = w_b - self.b_g;
        // at most four rows: east, north, the held mean of a quiet period's
        // vertical rows and this sample's vertical row
        let mut rows = [(Vector3::zeros(), 0.0, var); 4];
        let mut n = 0;
        for a in 0..2 {
            let h = row(a);
            rows[n] = (h, h.dot(&w), var);
            n += 1;
        }
        let h = row(2);
        if self.quiet_s < self.cfg.zaru_yaw_quiet_s {
            self.yaw_held.push(&h, h.dot(w_b));
        } else {
            if let Some((hm, zm, count)) = self.yaw_held.take_mean() {
                // the held samples as one measurement of their mean
                rows[n] = (hm, zm - hm.dot(&self.b_g), var / count);
                n += 1;
            }
            rows[n] = (h, h.dot(&w), var);
            n += 1;
        }
        self.update_rows(idx::BG, &rows[..n]);
    }

    /// The stance-height pseudo-measurement (`[eskf.filter.stance_height]`,
    /// see [`stance_height`]): call once per sample, after the ZUPT and
    /// before [`Eskf::inject`], with the sample's still decision. In a stance
    /// whose height is within `gate_m` of the previous stance's end, each
    /// still sample observes `z = h_floor` (`h = e_z` on `δp`, σ `sigma_m`).
    pub fn stance_height(&mut self, still: bool) {
        let cfg = self.cfg.stance_height;
        if !cfg.enabled {
            return;
        }
        let z = self.p.z + self.dx[idx::P + 2];
        if let Some(h) = self.floor.step(&cfg, still, z) {
            self.update_scalar(idx::P + 2, h - self.p.z, cfg.sigma_m * cfg.sigma_m);
            self.floor.set_last(self.p.z + self.dx[idx::P + 2]);
        }
    }

    /// One scalar measurement `hᵀ δx[j..j+3]` of a 3-element block starting at
    /// `j`: innovation `y` (measured minus predicted), noise variance `var`.
    pub fn update_row(&mut self, j: usize, h: &Vector3<f64>, y: f64, var: f64) {
        self.update_rows(j, &[(*h, y, var)]);
    }

    /// Scalar measurements `(h, y, var)` of the 3-element block starting at
    /// `j`, applied in order, each as [`Eskf::update_row`]. The block's three
    /// covariance columns are read once and kept current (an update
    /// `P − k cᵀ` changes column `j + a` by `−k c[j + a]`), so a row costs
    /// little more than a scalar update on one state.
    fn update_rows(&mut self, j: usize, rows: &[(Vector3<f64>, f64, f64)]) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: `update_rows_avx2` needs AVX2, which was just detected.
            #[allow(unsafe_code)]
            unsafe {
                self.update_rows_avx2(j, rows)
            };
            return;
        }
        self.update_rows_body(j, rows);
    }

    /// [`Eskf::update_rows_body`] compiled for AVX2 (the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn update_rows_avx2(&mut self, j: usize, rows: &[(Vector3<f64>, f64, f64)]) {
        self.update_rows_body(j, rows);
    }

    #[inline(always)]
    fn update_rows_body(&mut self, j: usize, rows: &[(Vector3<f64>, f64, f64)]) {
        let mut cols = [0, 1, 2].map(|i| self.batch.column(&self.cov, j + i));
        for (h, y, var) in rows {
            if self.batch.n == MAX_BATCH {
                // moves the held terms into the covariance: `cols` stay valid
                self.flush();
            }
            let c: [f64; 15] =
                std::array::from_fn(|i| h[0] * cols[0][i] + h[1] * cols[1][i] + h[2] * cols[2][i]);
            let s = h[0] * c[j] + h[1] * c[j + 1] + h[2] * c[j + 2] + var;
            if s.is_nan() || s <= 0.0 {
                continue;
            }
            let inv_s = 1.0 / s;
            let k: [f64; 15] = std::array::from_fn(|i| c[i] * inv_s);
            let innovation = y - (h[0] * self.dx[j] + h[1] * self.dx[j + 1] + h[2] * self.dx[j + 2]);
            for (d, ki) in self.dx.iter_mut().zip(&k) {
                *d += ki * innovation;
            }
            if let Some(log) = self.log.as_mut() {
                log.updates.push(ScalarUpdate {
                    state: j,
                    row: Some([h[0], h[1], h[2]]),
                    innovation_over_var: innovation * inv_s,
                    gain: k,
                });
            }
            for (col, ca) in cols.iter_mut().zip(&c[j..j + 3]) {
                for (p, ki) in col.iter_mut().zip(&k) {
                    *p -= ki * ca;
                }
            }
            self.batch.push(&k, &c);
            self.pending = true;
        }
    }

    /// Heading update: `yaw` is the measured ENU yaw (rad).
    ///
    /// The error of a magnetometer heading is `e = b + w`: white noise `w`
    /// (σ `heading_sigma`) and a slowly varying part `b` — residual hard and
    /// soft iron, whose heading error is fixed while the unit keeps its heading,
    /// and disturbances of the local field — modelled as a first-order
    /// Gauss–Markov process (σ `heading_bias_sigma`, correlation time τ
    /// `heading_bias_tau_s`). Updating at every still sample with white noise
    /// alone would count `b` once per sample, and the filter would trust a
    /// biased heading to a fraction of a degree within a second.
    ///
    /// The correlation is accounted for in the noise: with `ρ = exp(−Δt/τ)` for
    /// the time `Δt` since the previous heading, the whitened measurement
    /// `z_k − ρ z_{k−1} = (1 − ρ) ψ + u_k` (`var u_k = σ_b² (1 − ρ²)`) carries
    /// the information `(1 − ρ) / ((1 + ρ) σ_b²)` about a constant heading `ψ`,
    /// which is what an update with `z_k` and the variance
    ///
    /// ```text
    /// r_k = σ_w² + σ_b² (1 + ρ) / (1 − ρ)
    /// ```
    ///
    /// gives. So the information the filter gathers from a run of headings is
    /// that of the correlated sequence, `(1 + T/(2τ)) / σ_b²` over a still
    /// period of `T` seconds, not `n / σ²` for its `n` samples: a long still
    /// period cannot make the filter's heading variance much smaller than
    /// `σ_b²`, while over times beyond τ the magnetometer still bounds the
    /// gyroscope's heading drift. The first heading after a long time without
    /// one (`ρ → 0`) has `r = σ_w² + σ_b²`. The start counts as a heading at
    /// `Δt = 0`: the engine's initial heading comes from the magnetometer.
    /// `heading_bias_sigma = 0` gives the white model, `r = σ_w²`.
    pub fn heading(&mut self, yaw: f64) {
        let var = self.heading_variance();
        if !var.is_finite() {
            return; // no time since the last heading: nothing new to learn
        }
        let y = crate::attitude::wrap_pi(yaw - crate::attitude::yaw_of(&self.q));
        self.update_scalar(idx::TH + 2, y, var);
        self.heading_age_s = 0.0;
    }

    /// The noise variance the next heading update would use (rad², see
    /// [`Eskf::heading`]); infinite while the correlated error allows no new
    /// information (no time has passed since the last heading).
    pub fn heading_variance(&self) -> f64 {
        let c = &self.cfg;
        let white = c.heading_sigma * c.heading_sigma;
        let sb2 = c.heading_bias_sigma * c.heading_bias_sigma;
        if sb2 == 0.0 {
            return white;
        }
        // ρ = exp(−Δt/τ); (1 + ρ)/(1 − ρ) = 1/tanh(Δt/(2τ)), computed
        // without cancellation
        let x = self.heading_age_s / (2.0 * c.heading_bias_tau_s);
        let t = x.tanh();
        if t > 0.0 { white + sb2 / t } else { f64::INFINITY }
    }

    /// Apply the accumulated error estimate to the nominal state and reset it.
    pub fn inject(&mut self) {
        self.flush();
        if !self.pending {
            return;
        }
        let d = self.dx;
        self.p += d.fixed_rows::<3>(idx::P);
        self.v += d.fixed_rows::<3>(idx::V);
        let th: Vector3<f64> = d.fixed_rows::<3>(idx::TH).into_owned();
        self.q = UnitQuaternion::from_scaled_axis(th) * self.q;
        self.b_a += d.fixed_rows::<3>(idx::BA);
        self.b_g += d.fixed_rows::<3>(idx::BG);
        self.dx = SVector::zeros();
        self.pending = false;
    }

    /// The settings.
    pub fn config(&self) -> &EskfConfig {
        &self.cfg
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn min_eig(p: &Cov15) -> f64 {
        p.symmetric_eigenvalues().iter().copied().fold(f64::MAX, f64::min)
    }

    /// A unit that turns in place about a horizontal axis at a constant rate
    /// measures at each sample the gravity reaction in its body frame of that
    /// instant. Rotated with the attitude after the sample's gyro step it is
    /// exactly gravity again; rotated with the attitude before it, it is one
    /// sample's rotation off, and the velocity drifts.
    #[test]
    fn updated_force_attitude_keeps_a_turning_unit_at_rest() {
        let (g, dt, w) = (9.80665, 0.005, Vector3::new(2.0, 0.0, 0.0));
        let drift = |force_attitude| {
            let cfg = EskfConfig { force_attitude, ..EskfConfig::default() };
            let mut f = Eskf::new(cfg, UnitQuaternion::identity(), g);
            let mut q = UnitQuaternion::identity();
            for _ in 0..200 {
                q = crate::attitude::integrate_gyro(&q, &w, dt);
                let fb = q.inverse() * Vector3::new(0.0, 0.0, g);
                f.predict(&fb, &w, dt);
            }
            f.v.norm()
        };
        let updated = drift(ForceAttitude::Updated);
        let previous = drift(ForceAttitude::Previous);
        assert!(updated < 1e-9, "updated: {updated}");
        // one sample's turn (0.01 rad) of 9.8 m/s² averages out over whole turns
        // of the unit only partly: well above rounding
        assert!(previous > 1e-3, "previous: {previous}");
    }

    #[test]
    fn covariance_propagation_equals_dense_product() {
        let q = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.9);
        let mut f = Eskf::new(EskfConfig::default(), q, 9.80665);
        // make P dense
        let mut seed = 1.0f64;
        let mut l = Cov15::zeros();
        for i in 0..15 {
            for j in 0..=i {
                seed = (seed * 16807.0) % 2147483647.0;
                l[(i, j)] = seed / 2147483647.0 - 0.3;
            }
        }
        f.cov = PackedCov::from_dense(&(l * l.transpose() * 0.01));
        let before = f.covariance();
        let fb = Vector3::new(1.0, -2.0, 9.0);
        let dt = 0.01;
        f.predict(&fb, &Vector3::zeros(), dt);
        // dense reference
        let r = q.to_rotation_matrix().into_inner();
        let mut a = Cov15::zeros();
        a.fixed_view_mut::<3, 3>(idx::P, idx::V).copy_from(&Matrix3::identity());
        a.fixed_view_mut::<3, 3>(idx::V, idx::TH).copy_from(&-skew(&(r * fb)));
        a.fixed_view_mut::<3, 3>(idx::V, idx::BA).copy_from(&-r);
        a.fixed_view_mut::<3, 3>(idx::TH, idx::BG).copy_from(&-r);
        let big_f = Cov15::identity() + a * dt;
        let mut want = big_f * before * big_f.transpose();
        let c = EskfConfig::default();
        for k in 0..3 {
            want[(idx::V + k, idx::V + k)] += c.acc_noise.powi(2) * dt;
            want[(idx::TH + k, idx::TH + k)] += c.gyr_noise.powi(2) * dt;
            want[(idx::BA + k, idx::BA + k)] += c.acc_bias_walk.powi(2) * dt;
            want[(idx::BG + k, idx::BG + k)] += c.gyr_bias_walk.powi(2) * dt;
        }
        let got = f.covariance();
        assert!((got - want).amax() < 1e-12, "{}", (got - want).amax());
    }

    /// The AVX2 builds of the scalar updates, the row updates and the batched
    /// covariance change give the bits of the baseline build.
    #[test]
    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    fn avx_updates_are_bit_identical_to_the_baseline() {
        if !std::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: only the baseline path exists here");
            return;
        }
        let mut f = Eskf::new(EskfConfig::default(), UnitQuaternion::identity(), 9.80665);
        for k in 0..200 {
            let s = f64::from(k) * 0.1;
            f.predict(&Vector3::new(s.sin(), 0.5, 9.8), &Vector3::new(0.2, -0.1 * s.cos(), 0.3), 0.01);
        }
        let (mut a, mut b) = (f.clone(), f);
        let rows = [
            (Vector3::new(0.6, 0.8, 0.0), 0.01, 1e-4),
            (Vector3::new(-0.8, 0.6, 0.1), -0.02, 2e-4),
            (Vector3::new(0.0, 0.1, 1.0), 0.003, 1e-4),
        ];
        for round in 0..3 {
            for (j, y) in [(idx::V, 0.01), (idx::V + 1, -0.02), (idx::V + 2, 0.005), (idx::TH + 2, 0.1)] {
                let y = y * f64::from(round + 1);
                a.update_scalar_body(j, y, 1e-4);
                // SAFETY: AVX2 was detected above.
                unsafe { b.update_scalar_avx2(j, y, 1e-4) };
            }
            a.update_rows_body(idx::BG, &rows);
            // SAFETY: as above.
            unsafe { b.update_rows_avx2(idx::BG, &rows) };
            let (mut ca, mut cb) = (a.cov, b.cov);
            a.batch.apply_body(&mut ca);
            // SAFETY: as above.
            unsafe { b.batch.apply_avx2(&mut cb) };
            assert_eq!(ca.0.map(f64::to_bits), cb.0.map(f64::to_bits));
            assert_eq!(a.dx.map(f64::to_bits), b.dx.map(f64::to_bits));
            a.cov = ca;
            b.cov = cb;
            a.batch.n = 0;
            b.batch.n = 0;
        }
    }

    #[test]
    fn sequential_scalar_updates_equal_the_stacked_update() {
        let mut f = Eskf::new(EskfConfig::default(), UnitQuaternion::identity(), 9.80665);
        for _ in 0..100 {
            f.predict(&Vector3::new(0.3, 0.0, 9.9), &Vector3::new(0.01, 0.0, 0.02), 0.01);
        }
        let p0 = f.covariance();
        let v0 = f.v;
        let r = 0.01f64.powi(2);
        // stacked reference: H = [0 I 0 0 0]
        let mut h = SMatrix::<f64, 3, 15>::zeros();
        h.fixed_view_mut::<3, 3>(0, idx::V).copy_from(&Matrix3::identity());
        let s = h * p0 * h.transpose() + Matrix3::identity() * r;
        let k = p0 * h.transpose() * s.try_inverse().unwrap();
        let dx = k * (-v0);
        let ikh = Cov15::identity() - k * h;
        let p_want = ikh * p0 * ikh.transpose() + k * k.transpose() * r;
        f.zupt();
        assert!((f.dx - dx).amax() < 1e-12);
        assert!((f.covariance() - p_want).amax() < 1e-12);
        f.inject();
        assert!((f.v - (v0 + dx.fixed_rows::<3>(idx::V))).norm() < 1e-12);
    }

    #[test]
    fn batched_updates_equal_sequential_joseph_updates() {
        // more updates than a batch holds (the batch flushes in between), on
        // correlated states, read mid-batch: each against the dense Joseph update
        let mut f =
            Eskf::new(EskfConfig::default(), UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3), 9.80665);
        for k in 0..50 {
            let s = f64::from(k) * 0.1;
            f.predict(&Vector3::new(s.sin(), 0.5, 9.8), &Vector3::new(0.2, -0.1 * s.cos(), 0.3), 0.01);
        }
        let mut p = f.covariance();
        let mut dx = SVector::<f64, 15>::zeros();
        let updates =
            [(3, 0.1, 1e-4), (4, -0.2, 1e-4), (5, 0.05, 1e-4), (8, 0.01, 2.5e-3), (12, 1e-3, 2.5e-5)];
        for (n, &(j, y, var)) in updates.iter().cycle().take(13).enumerate() {
            f.update_scalar(j, y, var);
            let mut h = SMatrix::<f64, 1, 15>::zeros();
            h[j] = 1.0;
            let s = p[(j, j)] + var;
            let k = p.column(j) / s;
            dx += k * (y - dx[j]);
            let ikh = Cov15::identity() - k * h;
            p = ikh * p * ikh.transpose() + k * k.transpose() * var;
            let got = f.covariance();
            assert!((got - p).amax() < 1e-12, "update {n}: {}", (got - p).amax());
            assert!((f.packed_covariance().to_dense() - p).amax() < 1e-12);
            assert!((f.dx - dx).amax() < 1e-12);
        }
        f.inject();
        assert!((f.cov.to_dense() - p).amax() < 1e-12);
        assert!(min_eig(&f.covariance()) > 0.0);
    }

    #[test]
    fn covariance_stays_symmetric_positive_definite_over_an_hour() {
        // one hour at 100 Hz: walking-like excitation with ZUPT+ZARU every second half-second
        let mut f = Eskf::new(EskfConfig::default(), UnitQuaternion::identity(), 9.80665);
        let dt = 0.01;
        for k in 0..360_000u32 {
            let t = f64::from(k) * dt;
            let phase = t % 1.0;
            let (fb, w) = if phase < 0.5 {
                (Vector3::new(0.0, 0.0, 9.80665), Vector3::zeros())
            } else {
                let s = (phase * std::f64::consts::TAU).sin();
                (Vector3::new(3.0 * s, 0.5 * s, 9.80665 + 4.0 * s), Vector3::new(0.5 * s, 5.0 * s, 0.2 * s))
            };
            f.predict(&fb, &w, dt);
            if phase < 0.5 {
                f.zupt();
                f.zaru(&w);
                if k % 50 == 0 {
                    f.heading(0.0);
                }
                f.inject();
            }
            // symmetric by construction (the packed upper triangle is all there is)
            if k % 36_000 == 0 {
                assert!(min_eig(&f.covariance()) > 0.0, "not positive definite at t = {t}");
            }
        }
        assert!(min_eig(&f.covariance()) > 0.0);
        assert!(f.cov.0.iter().all(|x| x.is_finite()));
        // velocity uncertainty collapses at every zero-velocity update
        f.zupt();
        f.inject();
        assert!(f.cov.get(idx::V, idx::V) < 1e-3, "{}", f.cov.get(idx::V, idx::V));
    }

    #[test]
    fn zupt_estimates_a_gyro_bias_and_accel_bias() {
        // a still, level unit with a gyro bias: ZARU learns it
        let bias = Vector3::new(0.002, -0.001, 0.0015);
        let mut f = Eskf::new(EskfConfig::default(), UnitQuaternion::identity(), 9.80665);
        for _ in 0..2000 {
            f.predict(&Vector3::new(0.0, 0.0, 9.80665), &bias, 0.01);
            f.zupt();
            f.zaru(&bias);
            f.inject();
        }
        assert!((f.b_g - bias).norm() < 1e-4, "{:?}", f.b_g);
        assert!(f.v.norm() < 1e-3);
    }

    /// A unit tilted by 30° (so that its body axes mix the vertical), still
    /// under a constant gyro bias for `still_s` seconds, each still sample with
    /// ZUPT and ZARU, then one sample turning at 60 °/s (a swing); repeated
    /// `periods` times. Returns the filter.
    fn quiet_periods(zaru_yaw_quiet_s: f64, bias: Vector3<f64>, still_s: f64, periods: usize) -> Eskf {
        let cfg = EskfConfig { zaru_yaw_quiet_s, ..EskfConfig::default() };
        let q = UnitQuaternion::from_euler_angles(0.4, -0.35, 1.0);
        let (g, dt) = (9.80665, 0.01);
        let fb = q.inverse() * Vector3::new(0.0, 0.0, g);
        let mut f = Eskf::new(cfg, q, g);
        for _ in 0..periods {
            for _ in 0..(still_s / dt).round() as usize {
                f.predict(&fb, &bias, dt);
                f.zupt();
                f.zaru(&bias);
                f.inject();
            }
            // a sample above zaru_yaw_quiet_dps ends the quiet period (no update:
            // the filter is told nothing, so it turns by the rate it measures)
            let w = Vector3::new(0.0, 60f64.to_radians(), 0.0);
            f.predict(&fb, &(w + bias), 0.0);
            f.predict(&fb, &(w + bias), dt);
            f.predict(&fb, &(-w + bias), dt);
            f.inject();
        }
        f
    }

    /// The vertical part of a bias in the navigation frame (rad/s).
    fn vertical(f: &Eskf, b: &Vector3<f64>) -> f64 {
        (f.q * b).z
    }

    #[test]
    fn the_navigation_frame_zaru_equals_the_body_axis_zaru_when_never_held() {
        // a quiet length below one step: no row is ever held, and the three
        // navigation-frame rows are the body-axis update (to rounding)
        let bias = Vector3::new(0.002, -0.001, 0.0015);
        let a = quiet_periods(0.0, bias, 3.0, 2);
        let b = quiet_periods(1e-6, bias, 3.0, 2);
        assert!((a.b_g - b.b_g).norm() < 1e-12, "{:?} {:?}", a.b_g, b.b_g);
        assert!((a.q.inverse() * b.q).angle() < 1e-12);
        let (pa, pb) = (a.covariance(), b.covariance());
        assert!((pa - pb).abs().max() < 1e-12 * pa.abs().max());
    }

    #[test]
    fn short_quiet_periods_teach_roll_and_pitch_but_not_the_heading_bias() {
        // 0.8 s stances with a slow pivot about the vertical (the measured rate
        // of a foot in a turn, not a bias): the full ZARU takes it for a bias,
        // the quiet rule (1.5 s) learns only its horizontal part
        let q = UnitQuaternion::from_euler_angles(0.4, -0.35, 1.0);
        let pivot = q.inverse() * Vector3::new(0.0, 0.0, 0.5f64.to_radians());
        let full = quiet_periods(0.0, pivot, 0.8, 5);
        let quiet = quiet_periods(1.5, pivot, 0.8, 5);
        let v_full = vertical(&full, &full.b_g).to_degrees();
        let v_quiet = vertical(&quiet, &quiet.b_g).to_degrees();
        assert!(v_full > 0.45, "full ZARU: vertical bias {v_full} °/s");
        assert!(v_quiet.abs() < 0.05, "quiet rule: vertical bias {v_quiet} °/s");
        // a horizontal bias is learnt by both
        let tilt = q.inverse() * Vector3::new(0.3f64.to_radians(), -0.2f64.to_radians(), 0.0);
        for f in [quiet_periods(0.0, tilt, 0.8, 5), quiet_periods(1.5, tilt, 0.8, 5)] {
            assert!((f.b_g - tilt).norm() < 0.05 * tilt.norm(), "{:?} vs {:?}", f.b_g, tilt);
        }
    }

    #[test]
    fn a_long_quiet_period_learns_the_heading_bias_and_corrects_the_heading() {
        // standing 4 s with a real bias: the held rows, applied as their mean at
        // 1.5 s, leave bias and heading where the full ZARU leaves them
        let q = UnitQuaternion::from_euler_angles(0.4, -0.35, 1.0);
        let bias = q.inverse() * Vector3::new(0.1f64.to_radians(), 0.0, 0.4f64.to_radians());
        let full = quiet_periods(0.0, bias, 4.0, 1);
        let quiet = quiet_periods(1.5, bias, 4.0, 1);
        for f in [&full, &quiet] {
            assert!((f.b_g - bias).norm() < 0.02 * bias.norm(), "{:?} vs {:?}", f.b_g, bias);
        }
        let yaw = |f: &Eskf| crate::attitude::yaw_of(&f.q).to_degrees();
        // the quiet rule's heading drifted 1.5 s at 0.4 °/s (0.6°) before the
        // held rows were applied; the update's cross-covariance takes it back
        assert!((yaw(&full) - yaw(&quiet)).abs() < 0.03, "{} vs {}", yaw(&full), yaw(&quiet));
    }

    /// A still, level unit whose gyroscope has no bias: only the heading moves.
    fn still_step(f: &mut Eskf, dt: f64) {
        f.predict(&Vector3::new(0.0, 0.0, 9.80665), &Vector3::zeros(), dt);
        f.zupt();
        f.zaru(&Vector3::zeros());
    }

    fn yaw_var(f: &Eskf) -> f64 {
        f.cov.get(idx::TH + 2, idx::TH + 2)
    }

    #[test]
    fn heading_variance_follows_the_gauss_markov_correlation() {
        let cfg = EskfConfig {
            heading_sigma: 0.02,
            heading_bias_sigma: 0.05,
            heading_bias_tau_s: 60.0,
            ..Default::default()
        };
        let mut f = Eskf::new(cfg, UnitQuaternion::identity(), 9.80665);
        // the start counts as a heading: at once nothing new can be learnt
        assert_eq!(f.heading_variance(), f64::INFINITY);
        let p0 = f.covariance();
        f.heading(0.3);
        assert_eq!(f.covariance(), p0, "an infinitely noisy heading must change nothing");
        for dt in [0.01, 1.0, 30.0, 600.0] {
            let mut g = Eskf::new(cfg, UnitQuaternion::identity(), 9.80665);
            g.predict(&Vector3::new(0.0, 0.0, 9.80665), &Vector3::zeros(), dt);
            let rho = (-dt / 60.0f64).exp();
            let want = 0.02f64.powi(2) + 0.05f64.powi(2) * (1.0 + rho) / (1.0 - rho);
            assert!(
                (g.heading_variance() / want - 1.0).abs() < 1e-9,
                "dt {dt}: {} vs {want}",
                g.heading_variance()
            );
            // an update restarts the correlation
            g.heading(0.0);
            assert_eq!(g.heading_variance(), f64::INFINITY);
        }
        // long after the last heading the error is independent: σ_w² + σ_b²
        let mut g = Eskf::new(cfg, UnitQuaternion::identity(), 9.80665);
        g.predict(&Vector3::new(0.0, 0.0, 9.80665), &Vector3::zeros(), 1e4);
        assert!((g.heading_variance() - (0.02f64.powi(2) + 0.05f64.powi(2))).abs() < 1e-12);
        // without a correlated part every heading is white
        let white = EskfConfig { heading_bias_sigma: 0.0, ..cfg };
        assert_eq!(Eskf::new(white, UnitQuaternion::identity(), 9.80665).heading_variance(), 0.02f64.powi(2));
    }

    /// 30 s still at 100 Hz, a heading at every sample that is 0.05 rad off (a
    /// biased magnetometer), from an uncertain start.
    fn biased_still_period(cfg: EskfConfig) -> Eskf {
        let cfg = EskfConfig { init_heading_sigma: 0.5, ..cfg };
        let mut f = Eskf::new(cfg, UnitQuaternion::identity(), 9.80665);
        for _ in 0..3000 {
            still_step(&mut f, 0.01);
            f.heading(0.05);
            f.inject();
        }
        f
    }

    #[test]
    fn a_long_biased_still_period_does_not_make_the_filter_overconfident() {
        let cfg = EskfConfig::default();
        let (sb, tau, t) = (cfg.heading_bias_sigma, cfg.heading_bias_tau_s, 30.0);
        let f = biased_still_period(cfg);
        // the information of a correlated sequence over T seconds is at most
        // (1 + T/(2τ))/σ_b², whatever the number of samples
        let floor = sb * sb / (1.0 + t / (2.0 * tau));
        assert!(yaw_var(&f) >= floor, "heading variance {} below {floor}", yaw_var(&f));
        assert!(yaw_var(&f).sqrt() >= 0.85 * sb, "σ_ψ {} rad", yaw_var(&f).sqrt());
        // the white model of every sample (the old filter) would claim a fraction of that
        let white = biased_still_period(EskfConfig { heading_bias_sigma: 0.0, ..cfg });
        assert!(yaw_var(&white) < 0.05 * floor, "{}", yaw_var(&white));
    }

    #[test]
    fn the_magnetometer_still_bounds_the_heading_over_long_times() {
        // the filter starts 0.2 rad off the magnetometer's heading and stays
        // still for 10 correlation times: the heading follows the magnetometer
        let mut f = Eskf::new(EskfConfig::default(), UnitQuaternion::identity(), 9.80665);
        let mut yaw_at_10s = 0.0;
        for k in 0..60_000 {
            still_step(&mut f, 0.01);
            f.heading(0.2);
            f.inject();
            if k == 999 {
                yaw_at_10s = crate::attitude::yaw_of(&f.q);
            }
        }
        let yaw = crate::attitude::yaw_of(&f.q);
        assert!((yaw - 0.2).abs() < 0.01, "yaw {yaw}");
        // … but not within seconds, as 0.05 rad of white noise per sample did
        assert!(yaw_at_10s < 0.1, "yaw after 10 s {yaw_at_10s}");
    }

    #[test]
    fn the_heading_variance_is_consistent_with_correlated_errors() {
        // Monte Carlo: headings with a Gauss–Markov error (σ_b, τ) plus white
        // noise, one per sample for 20 s; the filter's variance must match the
        // spread of its heading errors (a white model is off by a factor > 20)
        fn spread(correlated_model: bool, trials: u32) -> f64 {
            let (sb, tau, sw, dt) = (0.05, 60.0, 0.05, 0.01);
            let mut seed = 12345u64;
            let mut gauss = move || {
                let mut u = || {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    ((seed >> 11) as f64 + 0.5) / (1u64 << 53) as f64
                };
                let (a, b) = (u(), u());
                (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
            };
            let cfg = EskfConfig {
                gyr_noise: 0.0,
                gyr_bias_walk: 0.0,
                init_gyr_bias_sigma: 1e-9,
                init_heading_sigma: 0.5,
                heading_sigma: sw,
                heading_bias_sigma: if correlated_model { sb } else { 0.0 },
                heading_bias_tau_s: tau,
                ..Default::default()
            };
            // a filter long after its start, so that its start is independent of the first heading
            let start = |yaw0: f64| {
                let mut f = Eskf::new(cfg, UnitQuaternion::from_euler_angles(0.0, 0.0, yaw0), 9.80665);
                f.predict(&Vector3::new(0.0, 0.0, 9.80665), &Vector3::zeros(), 100.0 * tau);
                f
            };
            let rho = (-dt / tau).exp();
            let mut sum_sq = 0.0;
            for _ in 0..trials {
                // the true heading is 0; the start is off by N(0, 0.5²) as the filter assumes
                let mut f = start(0.5 * gauss());
                let mut b = gauss() * sb;
                for _ in 0..2000 {
                    still_step(&mut f, dt);
                    b = rho * b + gauss() * sb * (1.0 - rho * rho).sqrt();
                    f.heading(b + gauss() * sw);
                    f.inject();
                }
                sum_sq += crate::attitude::yaw_of(&f.q).powi(2);
            }
            // the variance does not depend on the data: that of one run
            let mut f = start(0.0);
            for _ in 0..2000 {
                still_step(&mut f, dt);
                f.heading(0.0);
                f.inject();
            }
            // mean squared error over the filter's variance
            sum_sq / f64::from(trials) / yaw_var(&f)
        }
        let correlated = spread(true, 300);
        assert!((0.6..1.6).contains(&correlated), "squared error / variance {correlated}");
        let white = spread(false, 100);
        assert!(white > 20.0, "{white}");
    }
}
