//! Estimating calibration parameters from a recording (the piece the thesis
//! typed into its source by hand, 4.4.3 and appendix B.3).
//!
//! Pure functions over slices of samples; no I/O.
//!
//! - [`ellipsoid_fit`]: linear least squares on the quadric
//!   `xᵀAx + 2bᵀx = 1` (9 parameters, or 6 for an axis-aligned ellipsoid),
//!   centre `c = −A⁻¹b`, then the symmetric square root of `A/k` scaled to the
//!   wanted radius gives a correction `W·(raw − c)` whose output lies on a
//!   sphere. Used for the magnetometer (hard iron `c`, soft iron `W`, scaled to
//!   the local field) and for the accelerometer over still poses (offset, scale
//!   on the diagonal, cross-axis misalignment off it, scaled to 1 g).
//! - [`minmax_fit`]: the thesis' per-axis min/max (4.4.14–15) as the simple option.
//! - [`still_poses`]: still periods (low angular rate for at least a minimum
//!   time) with their mean specific force and field; [`gyro_bias`] from them.
//! - [`coverage`]: share of 26 direction bins (faces, edges and corners of a
//!   cube) visited.
//!
//! Every fit refuses with a [`FitError`] when the data cannot support it.

use crate::calibration::{Affine, MinMax};
use nalgebra::{DMatrix, DVector, Matrix3, SymmetricEigen, Vector3};

/// Why a calibration could not be estimated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Not enough distinct still poses (or points) for the fit.
    #[error("{what}: {got} usable, at least {need} needed")]
    TooFew {
        /// What was counted (e.g. "accelerometer still poses").
        what: &'static str,
        /// How many were usable.
        got: usize,
        /// How many the fit needs.
        need: usize,
    },
    /// Still poses were rejected because the specific force varied within them.
    #[error(
        "motion during still poses: {moving} of {total} still periods had an acceleration spread above {limit_g} g; \
         hold the unit steady in each pose"
    )]
    MotionInPoses {
        /// Poses rejected.
        moving: usize,
        /// Still periods found.
        total: usize,
        /// The spread limit, g.
        limit_g: f64,
    },
    /// Samples sit at a sensor's limit (a plateau of identical extreme values).
    #[error(
        "{sensor} saturated: {count} samples at the extreme of axis {axis}; lower the motion or widen the range"
    )]
    Saturated {
        /// Which sensor.
        sensor: &'static str,
        /// Axis index (0 = x).
        axis: usize,
        /// Samples at the plateau.
        count: usize,
    },
    /// The points do not determine an ellipsoid (too little of the sphere covered,
    /// all in one plane, or a non-ellipsoidal quadric).
    #[error(
        "{what}: the data do not determine an ellipsoid ({why}); turn the unit through more orientations"
    )]
    Degenerate {
        /// Which fit.
        what: &'static str,
        /// Why.
        why: &'static str,
    },
    /// A non-finite value in the input.
    #[error("{what}: non-finite input")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
}

/// Model of an ellipsoid fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EllipsoidModel {
    /// Offset and one scale (hard iron only, 4 parameters): what a recording
    /// that covers only part of the sphere supports.
    Sphere,
    /// Offset and per-axis scale (6 parameters).
    AxisAligned,
    /// Offset and a symmetric 3×3 (scale and cross-axis terms, 9 parameters).
    Full,
}

/// A fitted correction with its quality.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// `corrected = matrix · (raw − offset)`.
    pub correction: Affine,
    /// RMS of `|corrected| − radius` over the points, in output units.
    pub residual_rms: f64,
    /// Largest `||corrected| − radius|`.
    pub residual_max: f64,
    /// Points used.
    pub points: usize,
}

fn residuals(points: &[Vector3<f64>], radius: f64, f: impl Fn(&Vector3<f64>) -> Vector3<f64>) -> (f64, f64) {
    let mut ss = 0.0;
    let mut mx = 0.0f64;
    for p in points {
        let r = f(p).norm() - radius;
        ss += r * r;
        mx = mx.max(r.abs());
    }
    ((ss / points.len().max(1) as f64).sqrt(), mx)
}

/// Fit an ellipsoid through `points` and return the correction mapping them to
/// a sphere of `radius`.
pub fn ellipsoid_fit(
    points: &[Vector3<f64>],
    radius: f64,
    model: EllipsoidModel,
    what: &'static str,
) -> Result<Fit, FitError> {
    let need = match model {
        EllipsoidModel::Sphere => 4,
        EllipsoidModel::AxisAligned => 6,
        EllipsoidModel::Full => 9,
    };
    if points.len() < need {
        return Err(FitError::TooFew { what, got: points.len(), need });
    }
    if points.iter().any(|p| !p.iter().all(|x| x.is_finite())) || !radius.is_finite() || radius <= 0.0 {
        return Err(FitError::NonFinite { what });
    }
    // condition: centre on the mean and scale to unit spread
    let n = points.len() as f64;
    let mean = points.iter().sum::<Vector3<f64>>() / n;
    let scale = (points.iter().map(|p| (p - mean).norm_squared()).sum::<f64>() / n).sqrt();
    if scale <= 0.0 || !scale.is_finite() {
        return Err(FitError::Degenerate { what, why: "all points equal" });
    }
    let cols = need;
    let mut d = DMatrix::<f64>::zeros(points.len(), cols + 1);
    for (i, p) in points.iter().enumerate() {
        let q = (p - mean) / scale;
        let (x, y, z) = (q.x, q.y, q.z);
        let full: [f64; 9] =
            [x * x, y * y, z * z, 2.0 * x, 2.0 * y, 2.0 * z, 2.0 * x * y, 2.0 * x * z, 2.0 * y * z];
        let sphere: [f64; 4] = [x * x + y * y + z * z, 2.0 * x, 2.0 * y, 2.0 * z];
        let row: &[f64] = if model == EllipsoidModel::Sphere { &sphere } else { &full[..cols] };
        for (j, v) in row.iter().enumerate() {
            d[(i, j)] = *v;
        }
        d[(i, cols)] = 1.0;
    }
    // homogeneous least squares: the coefficient vector (with the constant
    // term) of unit length minimising |D·p|, the eigenvector of DᵀD with the
    // smallest eigenvalue; a second small eigenvalue means the points do not
    // determine the quadric (a circle, a plane, too small a cap)
    let eig = SymmetricEigen::new(d.transpose() * &d);
    let mut order: Vec<usize> = (0..=cols).collect();
    order.sort_by(|&x, &y| eig.eigenvalues[x].total_cmp(&eig.eigenvalues[y]));
    let (lmin2, lmax) = (eig.eigenvalues[order[1]], eig.eigenvalues[order[cols]]);
    if lmin2.is_nan() || lmin2 <= 1e-10 * lmax {
        return Err(FitError::Degenerate { what, why: "the least-squares system is singular" });
    }
    let mut p: DVector<f64> = eig.eigenvectors.column(order[0]).into_owned();
    let trace = if model == EllipsoidModel::Sphere { p[0] } else { p[0] + p[1] + p[2] };
    if trace < 0.0 {
        p = -p;
    }
    let d0 = p[cols];
    // back to the 9 quadric coefficients (a, b, c, g, h, i, d, e, f)
    let q: [f64; 9] = match model {
        EllipsoidModel::Sphere => [p[0], p[0], p[0], p[1], p[2], p[3], 0.0, 0.0, 0.0],
        _ => std::array::from_fn(|j| if j < cols { p[j] } else { 0.0 }),
    };
    let g = |j: usize| q[j];
    let a = Matrix3::new(g(0), g(6), g(7), g(6), g(1), g(8), g(7), g(8), g(2));
    let b = Vector3::new(g(3), g(4), g(5));
    let a_inv = a.try_inverse().ok_or(FitError::Degenerate { what, why: "singular quadric" })?;
    let c = -(a_inv * b);
    let k = c.dot(&(a * c)) - d0;
    if k.is_nan() || k <= 0.0 {
        return Err(FitError::Degenerate { what, why: "not an ellipsoid" });
    }
    let m = a / k;
    let eig = SymmetricEigen::new(m);
    if eig.eigenvalues.iter().any(|&l| l.is_nan() || l <= 0.0) {
        return Err(FitError::Degenerate { what, why: "not an ellipsoid" });
    }
    let sqrt_l = Matrix3::from_diagonal(&eig.eigenvalues.map(f64::sqrt));
    let w_unit = eig.eigenvectors * sqrt_l * eig.eigenvectors.transpose();
    // back to input units: x = mean + scale·q
    let offset = mean + c * scale;
    let matrix = w_unit * (radius / scale);
    let correction = Affine { offset, matrix };
    let (residual_rms, residual_max) = residuals(points, radius, |v| correction.apply(v));
    Ok(Fit { correction, residual_rms, residual_max, points: points.len() })
}

/// The thesis' min/max calibration of a point set, as an [`Affine`] with its
/// residual against `radius`.
pub fn minmax_fit(
    points: &[Vector3<f64>],
    radius: f64,
    what: &'static str,
) -> Result<(MinMax, Fit), FitError> {
    if points.len() < 2 {
        return Err(FitError::TooFew { what, got: points.len(), need: 2 });
    }
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        if !p.iter().all(|x| x.is_finite()) {
            return Err(FitError::NonFinite { what });
        }
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let mm = MinMax::new(lo.into(), hi.into(), radius)
        .ok_or(FitError::Degenerate { what, why: "an axis never changed" })?;
    let correction = Affine::from_minmax(&mm);
    let (residual_rms, residual_max) = residuals(points, radius, |v| mm.apply(v));
    Ok((mm, Fit { correction, residual_rms, residual_max, points: points.len() }))
}

/// One still pose: the means over a still period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Start time, s.
    pub t0: f64,
    /// Length, s.
    pub duration_s: f64,
    /// Samples.
    pub samples: usize,
    /// Mean specific force, g.
    pub acc_g: Vector3<f64>,
    /// RMS deviation of the specific force from its mean, g.
    pub acc_spread_g: f64,
    /// Mean field, µT.
    pub mag_ut: Option<Vector3<f64>>,
    /// Mean angular rate, deg/s.
    pub gyr_dps: Vector3<f64>,
}

/// Options of the still-pose search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseOptions {
    /// A sample is still when every axis of the angular rate (minus the
    /// median rate of the recording) is below this, deg/s.
    pub gyro_limit_dps: f64,
    /// Shortest still period, s.
    pub min_still_s: f64,
    /// A pose whose specific force spread exceeds this is motion, g.
    pub max_acc_spread_g: f64,
    /// Poses whose directions are closer than this are merged, degrees.
    pub merge_deg: f64,
}

impl Default for PoseOptions {
    fn default() -> Self {
        PoseOptions { gyro_limit_dps: 3.0, min_still_s: 0.5, max_acc_spread_g: 0.02, merge_deg: 15.0 }
    }
}

/// A sample as the fits see it: time, gyro (deg/s), acc (g), mag (µT).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSample {
    /// Time, s.
    pub t: f64,
    /// Angular rate, deg/s.
    pub gyr: Vector3<f64>,
    /// Specific force, g.
    pub acc: Vector3<f64>,
    /// Field, µT.
    pub mag: Option<Vector3<f64>>,
}

impl FitSample {
    /// An engine sample in the body frame of `body` (the alignment the engine
    /// applies before calibration, so the parameters fit the engine's frame).
    pub fn aligned(s: &crate::Sample, body: &crate::units::AxisMap) -> FitSample {
        FitSample {
            t: s.time_s,
            gyr: body.apply(&s.gyr_dps),
            acc: body.apply(&s.acc_g),
            mag: s.mag_ut.map(|m| body.apply(&m)),
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The still poses of a recording, and the number of still periods rejected as
/// motion. Poses pointing the same way (within `merge_deg`) are merged.
pub fn still_poses(samples: &[FitSample], opt: &PoseOptions) -> (Vec<Pose>, usize, usize) {
    let med = Vector3::from_fn(|i, _| median(samples.iter().map(|s| s.gyr[i]).collect()));
    let mut periods: Vec<(usize, usize)> = Vec::new();
    let mut start: Option<usize> = None;
    for (i, s) in samples.iter().enumerate() {
        let still = (s.gyr - med).amax() < opt.gyro_limit_dps;
        match (still, start) {
            (true, None) => start = Some(i),
            (false, Some(a)) => {
                periods.push((a, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start {
        periods.push((a, samples.len()));
    }
    let mut poses: Vec<Pose> = Vec::new();
    let mut total = 0;
    let mut moving = 0;
    let cos_merge = opt.merge_deg.to_radians().cos();
    for (a, b) in periods {
        let w = &samples[a..b];
        let (Some(first), Some(last)) = (w.first(), w.last()) else { continue };
        if last.t - first.t < opt.min_still_s || w.len() < 2 {
            continue;
        }
        total += 1;
        let n = w.len() as f64;
        let acc = w.iter().map(|s| s.acc).sum::<Vector3<f64>>() / n;
        let spread = (w.iter().map(|s| (s.acc - acc).norm_squared()).sum::<f64>() / n).sqrt();
        if spread > opt.max_acc_spread_g {
            moving += 1;
            continue;
        }
        let mags: Vec<Vector3<f64>> = w.iter().filter_map(|s| s.mag).collect();
        let mag = (!mags.is_empty()).then(|| mags.iter().sum::<Vector3<f64>>() / mags.len() as f64);
        let pose = Pose {
            t0: first.t,
            duration_s: last.t - first.t,
            samples: w.len(),
            acc_g: acc,
            acc_spread_g: spread,
            mag_ut: mag,
            gyr_dps: w.iter().map(|s| s.gyr).sum::<Vector3<f64>>() / n,
        };
        let near = poses.iter_mut().find(|p| p.acc_g.normalize().dot(&acc.normalize()) > cos_merge);
        match near {
            Some(p) if p.samples < pose.samples => *p = pose,
            Some(_) => {}
            None => poses.push(pose),
        }
    }
    (poses, total, moving)
}

/// Gyroscope bias and per-axis standard deviation over the still samples
/// (weighted by pose length).
pub fn gyro_bias(samples: &[FitSample], opt: &PoseOptions) -> Option<(Vector3<f64>, Vector3<f64>, usize)> {
    let med = Vector3::from_fn(|i, _| median(samples.iter().map(|s| s.gyr[i]).collect()));
    let still: Vec<Vector3<f64>> =
        samples.iter().filter(|s| (s.gyr - med).amax() < opt.gyro_limit_dps).map(|s| s.gyr).collect();
    if still.len() < 2 {
        return None;
    }
    let n = still.len() as f64;
    let mean = still.iter().sum::<Vector3<f64>>() / n;
    let var = still.iter().map(|g| (g - mean).component_mul(&(g - mean))).sum::<Vector3<f64>>() / (n - 1.0);
    Some((mean, var.map(f64::sqrt), still.len()))
}

/// The 26 bin directions: 6 faces, 12 edges and 8 corners of a cube.
pub fn bins() -> Vec<Vector3<f64>> {
    let mut out = Vec::with_capacity(26);
    for x in -1..=1 {
        for y in -1..=1 {
            for z in -1..=1 {
                if (x, y, z) != (0, 0, 0) {
                    out.push(Vector3::new(f64::from(x), f64::from(y), f64::from(z)).normalize());
                }
            }
        }
    }
    out
}

/// Which of the 26 [`bins`] the directions visit (a direction falls into the
/// nearest bin).
pub fn visited_bins(directions: impl IntoIterator<Item = Vector3<f64>>) -> [bool; 26] {
    let b = bins();
    let mut seen = [false; 26];
    for d in directions {
        let n = d.norm();
        if n <= 0.0 || !n.is_finite() {
            continue;
        }
        let u = d / n;
        let mut best = 0;
        let mut best_dot = f64::NEG_INFINITY;
        for (i, v) in b.iter().enumerate() {
            let dot = u.dot(v);
            if dot > best_dot {
                best_dot = dot;
                best = i;
            }
        }
        seen[best] = true;
    }
    seen
}

/// Share of the 26 direction bins visited, 0..1.
pub fn coverage(directions: impl IntoIterator<Item = Vector3<f64>>) -> f64 {
    visited_bins(directions).iter().filter(|&&v| v).count() as f64 / 26.0
}

/// A plateau of identical extreme values on an axis: at least `max(3, n/500)`
/// samples exactly at the axis' minimum or maximum. Returns the first one.
pub fn saturation(points: &[Vector3<f64>], sensor: &'static str) -> Result<(), FitError> {
    if points.is_empty() {
        return Ok(());
    }
    let limit = (points.len() / 500).max(3);
    for axis in 0..3 {
        let lo = points.iter().map(|p| p[axis]).fold(f64::INFINITY, f64::min);
        let hi = points.iter().map(|p| p[axis]).fold(f64::NEG_INFINITY, f64::max);
        for ext in [lo, hi] {
            let count = points.iter().filter(|p| p[axis] == ext).count();
            if count >= limit && lo < hi {
                return Err(FitError::Saturated { sensor, axis, count });
            }
        }
    }
    Ok(())
}

/// Mean, standard deviation, minimum and maximum of `|v|`.
pub fn magnitude_stats(points: impl IntoIterator<Item = Vector3<f64>>) -> Option<[f64; 4]> {
    let m: Vec<f64> = points.into_iter().map(|v| v.norm()).collect();
    if m.is_empty() {
        return None;
    }
    let n = m.len() as f64;
    let mean = m.iter().sum::<f64>() / n;
    let std = (m.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    let lo = m.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = m.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some([mean, std, lo, hi])
}

/// Options of [`estimate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateOptions {
    /// Still-pose search.
    pub poses: PoseOptions,
    /// Local field the magnetometer is scaled to, µT.
    pub local_field_ut: f64,
    /// Distinct still poses for the accelerometer sphere fit with misalignment
    /// (below it, and from 6 on, offset and scale only).
    pub acc_full_poses: usize,
    /// Least share of the 26 direction bins the magnetometer must visit.
    pub min_mag_coverage: f64,
    /// Share of the bins from which the full soft-iron matrix is fitted (from
    /// 0.4 on, per-axis scale only; below, hard iron only).
    pub full_mag_coverage: f64,
}

impl Default for EstimateOptions {
    fn default() -> Self {
        EstimateOptions {
            poses: PoseOptions::default(),
            local_field_ut: 48.9151,
            acc_full_poses: 12,
            min_mag_coverage: 0.2,
            full_mag_coverage: 0.6,
        }
    }
}

/// Accelerometer estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccEstimate {
    /// The thesis' min/max over the still-pose means.
    pub minmax: MinMax,
    /// Its residual.
    pub minmax_fit: Fit,
    /// Sphere fit over the still poses (`None` with fewer than 6 poses).
    pub sphere: Option<Fit>,
    /// Model of the sphere fit.
    pub model: EllipsoidModel,
    /// Share of the 26 bins the poses visit.
    pub coverage: f64,
    /// Distinct still poses used.
    pub poses: usize,
}

/// Magnetometer estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagEstimate {
    /// The thesis' min/max over all samples.
    pub minmax: MinMax,
    /// Its residual.
    pub minmax_fit: Fit,
    /// Ellipsoid fit (hard and soft iron).
    pub ellipsoid: Fit,
    /// Model of the ellipsoid fit the coverage allowed.
    pub model: EllipsoidModel,
    /// Share of the 26 bins the (corrected) field directions visit.
    pub coverage: f64,
    /// `[mean, std, min, max]` of |B| before calibration, µT.
    pub raw_field: [f64; 4],
    /// The same after the min/max calibration.
    pub minmax_field: [f64; 4],
    /// The same after the ellipsoid fit.
    pub ellipsoid_field: [f64; 4],
}

/// Gyroscope estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroEstimate {
    /// Mean rate while still, deg/s.
    pub bias_dps: Vector3<f64>,
    /// Its per-axis standard deviation, deg/s.
    pub std_dps: Vector3<f64>,
    /// Still samples used.
    pub samples: usize,
}

/// Everything [`estimate`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Accelerometer (refusal when the data cannot support it).
    pub acc: Result<AccEstimate, FitError>,
    /// Magnetometer (`None` without magnetometer data).
    pub mag: Option<Result<MagEstimate, FitError>>,
    /// Gyroscope bias.
    pub gyro: Option<GyroEstimate>,
    /// Still periods found and rejected as motion.
    pub still_periods: usize,
    /// Of those, rejected as motion.
    pub moving_periods: usize,
    /// The distinct still poses.
    pub poses: Vec<Pose>,
}

fn estimate_acc(
    poses: &[Pose],
    total: usize,
    moving: usize,
    opt: &EstimateOptions,
) -> Result<AccEstimate, FitError> {
    let pts: Vec<Vector3<f64>> = poses.iter().map(|p| p.acc_g).collect();
    if pts.len() < 6 {
        if moving > 0 && pts.len() + moving >= 6 {
            return Err(FitError::MotionInPoses { moving, total, limit_g: opt.poses.max_acc_spread_g });
        }
        return Err(FitError::TooFew { what: "accelerometer still poses", got: pts.len(), need: 6 });
    }
    let (minmax, minmax_fit) = minmax_fit(&pts, 1.0, "accelerometer min/max")?;
    let model =
        if pts.len() >= opt.acc_full_poses { EllipsoidModel::Full } else { EllipsoidModel::AxisAligned };
    let sphere = ellipsoid_fit(&pts, 1.0, model, "accelerometer sphere").ok();
    Ok(AccEstimate {
        minmax,
        minmax_fit,
        sphere,
        model,
        coverage: coverage(pts.iter().copied()),
        poses: pts.len(),
    })
}

/// Least standard deviation of the raw field along its principal direction,
/// relative to the fitted radius, for a magnetometer fit.
const MIN_MAG_SPREAD: f64 = 0.2;

/// Whether the field samples span enough of a sphere about `centre` (and of
/// the local `field`, µT) to be fitted at all (see `estimate_mag`).
pub(crate) fn mag_turned(mags: &[Vector3<f64>], centre: &Vector3<f64>, field: f64) -> bool {
    let spread = principal_spread(mags);
    let radius = mags.iter().map(|m| (m - centre).norm()).sum::<f64>() / mags.len().max(1) as f64;
    spread >= MIN_MAG_SPREAD * radius.max(0.5 * field)
}

/// Standard deviation of points along their principal direction.
fn principal_spread(points: &[Vector3<f64>]) -> f64 {
    let n = points.len() as f64;
    if points.len() < 2 {
        return 0.0;
    }
    let mean = points.iter().sum::<Vector3<f64>>() / n;
    let cov = points.iter().map(|p| (p - mean) * (p - mean).transpose()).sum::<Matrix3<f64>>() / n;
    SymmetricEigen::new(cov).eigenvalues.max().max(0.0).sqrt()
}

fn estimate_mag(mags: &[Vector3<f64>], opt: &EstimateOptions) -> Result<MagEstimate, FitError> {
    saturation(mags, "magnetometer")?;
    let field = opt.local_field_ut;
    let (minmax, minmax_fit) = minmax_fit(mags, field, "magnetometer min/max")?;
    // the hard iron from a sphere fit decides how much of the sphere was seen,
    // and so how many parameters the data support
    let sphere = ellipsoid_fit(mags, field, EllipsoidModel::Sphere, "magnetometer sphere")?;
    // A board that was hardly turned gives a cluster of points through which
    // some sphere always fits, with its centre anywhere: the directions about
    // that centre then look well spread. Demand that the points themselves
    // span a fair part of the fitted sphere (a tumbled board: about 0.58 of
    // the radius along each axis; a still one: the noise only), and of the
    // local field (a raw scale within a factor of about two of the truth),
    // since a fit may also shrink the sphere onto the cluster.
    if !mag_turned(mags, &sphere.correction.offset, field) {
        return Err(FitError::Degenerate {
            what: "magnetometer",
            why: "the field direction barely changed (turn the unit through many orientations)",
        });
    }
    let cov = coverage(mags.iter().map(|m| sphere.correction.apply(m)));
    if cov < opt.min_mag_coverage {
        return Err(FitError::Degenerate { what: "magnetometer", why: "too little of the sphere visited" });
    }
    let mut models = vec![EllipsoidModel::Sphere];
    if cov >= 0.4 {
        models.insert(0, EllipsoidModel::AxisAligned);
    }
    if cov >= opt.full_mag_coverage {
        models.insert(0, EllipsoidModel::Full);
    }
    let (model, ellipsoid) = models
        .iter()
        .find_map(|&m| ellipsoid_fit(mags, field, m, "magnetometer ellipsoid").ok().map(|f| (m, f)))
        .unwrap_or((EllipsoidModel::Sphere, sphere));
    let stats = |f: &dyn Fn(&Vector3<f64>) -> Vector3<f64>| {
        magnitude_stats(mags.iter().map(f)).unwrap_or([f64::NAN; 4])
    };
    Ok(MagEstimate {
        minmax,
        minmax_fit,
        ellipsoid,
        model,
        coverage: cov,
        raw_field: stats(&|m| *m),
        minmax_field: stats(&|m| minmax.apply(m)),
        ellipsoid_field: stats(&|m| ellipsoid.correction.apply(m)),
    })
}

/// Estimate every calibration a recording supports. Each sensor succeeds or
/// refuses on its own; saturated accelerometer samples refuse the accelerometer.
pub fn estimate(samples: &[FitSample], opt: &EstimateOptions) -> Estimate {
    let (poses, total, moving) = still_poses(samples, &opt.poses);
    let accs: Vec<Vector3<f64>> = samples.iter().map(|s| s.acc).collect();
    let acc = saturation(&accs, "accelerometer").and_then(|()| estimate_acc(&poses, total, moving, opt));
    let mags: Vec<Vector3<f64>> = samples.iter().filter_map(|s| s.mag).collect();
    let mag = (!mags.is_empty()).then(|| estimate_mag(&mags, opt));
    let gyro = gyro_bias(samples, &opt.poses).map(|(bias_dps, std_dps, samples)| GyroEstimate {
        bias_dps,
        std_dps,
        samples,
    });
    Estimate { acc, mag, gyro, still_periods: total, moving_periods: moving, poses }
}

mod guidance;
pub use guidance::{Progress, bin_name, progress};

#[cfg(test)]
mod tests;
