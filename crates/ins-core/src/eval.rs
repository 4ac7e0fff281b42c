//! Accuracy metrics, computed exactly as the independent evaluator
//! `../shared/tools/ins_eval.py` does so that both agree on the same trajectory:
//!
//! - [`loop_metrics`]: closed-loop error `|p_end − p_start|` (2D, 3D) and the 2D path length.
//! - [`armse`]: pyshoe's ARMSE-2D/3D against a per-sample truth: both tracks are
//!   shifted to start at the origin, the estimate is rotated about the start so
//!   its heading matches the truth at the first sample 0.8 m from the start
//!   (pyshoe's `align_plots`), then the per-sample RMS over the coordinates is
//!   averaged over samples. [`truth_to_enu`] first brings a truth whose axes
//!   are not East-North-Up (the pyshoe VICON truth is North-East-Up) into
//!   the estimate's frame.
//! - [`detector_metrics`]: agreement of still labels with a truth column:
//!   precision, recall, F1 and the dangerous error, the share of truly moving
//!   samples called still.

use nalgebra::Vector3;
use serde::Serialize;

/// Closed-loop figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoopMetrics {
    /// Horizontal distance between the last and the first position, m.
    pub loop_error_2d_m: f64,
    /// 3D distance, m.
    pub loop_error_3d_m: f64,
    /// Horizontal path length, m.
    pub path_length_2d_m: f64,
}

/// Closed-loop error and path length of a trajectory.
pub fn loop_metrics(p: &[Vector3<f64>]) -> LoopMetrics {
    let mut acc = LoopAccumulator::default();
    p.iter().for_each(|v| acc.push(*v));
    acc.finish()
}

/// [`loop_metrics`] of a trajectory that streams by, one position at a time
/// (the same figures, bit for bit).
#[derive(Debug, Clone, Copy)]
pub struct LoopAccumulator {
    first: Option<Vector3<f64>>,
    last: Option<Vector3<f64>>,
    path: f64,
}

impl Default for LoopAccumulator {
    fn default() -> Self {
        // the empty sum of the slice form (`Iterator::sum`), whatever its sign
        LoopAccumulator { first: None, last: None, path: std::iter::empty::<f64>().sum() }
    }
}

impl LoopAccumulator {
    /// The next position.
    pub fn push(&mut self, p: Vector3<f64>) {
        if let Some(l) = self.last {
            self.path += (p.x - l.x).hypot(p.y - l.y);
        }
        self.first.get_or_insert(p);
        self.last = Some(p);
    }

    /// The figures so far.
    pub fn finish(&self) -> LoopMetrics {
        let (Some(first), Some(last)) = (self.first, self.last) else {
            return LoopMetrics { loop_error_2d_m: 0.0, loop_error_3d_m: 0.0, path_length_2d_m: 0.0 };
        };
        let d = last - first;
        LoopMetrics {
            loop_error_2d_m: d.x.hypot(d.y),
            loop_error_3d_m: d.norm(),
            path_length_2d_m: self.path,
        }
    }
}

/// pyshoe's ARMSE figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ArmseMetrics {
    /// Mean over samples of the 2D RMS error after heading alignment, m.
    pub armse_2d_m: f64,
    /// The same with the vertical coordinate, m.
    pub armse_3d_m: f64,
    /// Horizontal error at the last sample, m.
    pub final_error_2d_m: f64,
    /// Time of the sample whose bearing sets pyshoe's heading alignment (the
    /// first where the estimate is 0.8 m from its start), truth clock, s.
    pub alignment_time_s: f64,
    /// The rotation that alignment applied to the estimate, degrees
    /// (counter-clockwise, in (−180, 180]).
    pub alignment_rotation_deg: f64,
    /// Diagnostic, not pyshoe's figure: the ARMSE-2D with the heading that
    /// fits the whole track best in the least-squares sense (2D Procrustes
    /// about the start) instead of the bearing of one sample. A large gap to
    /// [`ArmseMetrics::armse_2d_m`] means that the alignment sample fell on a
    /// transient error (docs/navigation.md, "pyshoe's ARMSE is decided early").
    pub armse_2d_fitted_heading_m: f64,
}

/// A still label per time of `at` from a truth label column (`label` at
/// `truth_t`, still when above 0.5), interpolated as [`interp`] (exact where
/// the times coincide, held at the ends).
pub fn labels_at(truth_t: &[f64], label: &[f64], at: &[f64]) -> Vec<bool> {
    interp(truth_t, label, at).into_iter().map(|v| v > 0.5).collect()
}

/// Linear interpolation of `v` sampled at `t` (increasing) onto `at`, holding the
/// end values outside (numpy's `interp`).
pub fn interp(t: &[f64], v: &[f64], at: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(at.len());
    let mut j = 0;
    for &x in at {
        if t.is_empty() {
            out.push(f64::NAN);
            continue;
        }
        if x <= t[0] {
            out.push(v[0]);
            continue;
        }
        if x >= t[t.len() - 1] {
            out.push(v[v.len() - 1]);
            continue;
        }
        while j + 1 < t.len() && t[j + 1] < x {
            j += 1;
        }
        while j > 0 && t[j] > x {
            j -= 1;
        }
        let (t0, t1) = (t[j], t[j + 1]);
        let w = if t1 > t0 { (x - t0) / (t1 - t0) } else { 0.0 };
        out.push(v[j] + w * (v[j + 1] - v[j]));
    }
    out
}

fn resample(t: &[f64], p: &[Vector3<f64>], at: &[f64]) -> Vec<Vector3<f64>> {
    let col = |k: usize| interp(t, &p.iter().map(|v| v[k]).collect::<Vec<_>>(), at);
    let (x, y, z) = (col(0), col(1), col(2));
    (0..at.len()).map(|i| Vector3::new(x[i], y[i], z[i])).collect()
}

/// pyshoe's ARMSE of an estimated track (`est_t`, `est_p`) against the truth
/// (`gt_t`, `gt_p`). The estimate is resampled onto the truth times when the
/// lengths differ. Computed with [`ArmseFirstPass`] and [`ArmseSecondPass`],
/// the form for tracks that stream by.
pub fn armse(
    est_t: &[f64],
    est_p: &[Vector3<f64>],
    gt_t: &[f64],
    gt_p: &[Vector3<f64>],
) -> Option<ArmseMetrics> {
    if gt_p.len() < 2 || est_p.len() < 2 {
        return None;
    }
    let est = if est_p.len() != gt_p.len() { resample(est_t, est_p, gt_t) } else { est_p.to_vec() };
    let mut first = ArmseFirstPass::default();
    for (k, (e, g)) in est.iter().zip(gt_p).enumerate() {
        first.push(gt_t.get(k).copied().unwrap_or(f64::NAN), *e, *g);
    }
    let mut second = first.finish()?;
    for (e, g) in est.iter().zip(gt_p) {
        second.push(*e, *g);
    }
    Some(second.finish())
}

/// The first of the two passes of [`armse`] over the paired samples (the
/// estimate already on the truth's samples): the start of both tracks, the
/// sample of pyshoe's heading alignment and the sums of the least-squares
/// heading. Holds a few numbers, whatever the length of the tracks.
#[derive(Debug, Clone, Copy, Default)]
pub struct ArmseFirstPass {
    n: usize,
    e0: Vector3<f64>,
    g0: Vector3<f64>,
    /// `(truth time, est, truth)` relative to the starts: the sample before,
    /// the alignment sample once found, sample 300 (the fallback).
    prev: Option<(f64, Vector3<f64>, Vector3<f64>)>,
    aligned: Option<(f64, Vector3<f64>, Vector3<f64>)>,
    at_300: Option<(f64, Vector3<f64>, Vector3<f64>)>,
    cross: f64,
    dot: f64,
}

impl ArmseFirstPass {
    /// The next pair: the truth time, the estimated and the true position.
    pub fn push(&mut self, gt_t: f64, e: Vector3<f64>, g: Vector3<f64>) {
        if self.n == 0 {
            (self.e0, self.g0) = (e, g);
        }
        let (e, g) = (e - self.e0, g - self.g0);
        // pyshoe: the first sample (after the start) 0.8 m from the start
        // gives the index of the sample *before* it
        if self.n >= 1 && self.aligned.is_none() && e.x.hypot(e.y) >= 0.8 {
            self.aligned = self.prev;
        }
        if self.n == 300 {
            self.at_300 = Some((gt_t, e, g));
        }
        // the evaluation order of the slice form's fold, `(cr + a) − b`
        #[allow(clippy::assign_op_pattern)]
        {
            self.cross = self.cross + e.x * g.y - e.y * g.x;
            self.dot = self.dot + e.x * g.x + e.y * g.y;
        }
        self.prev = Some((gt_t, e, g));
        self.n += 1;
    }

    /// The second pass, `None` with fewer than two pairs.
    pub fn finish(self) -> Option<ArmseSecondPass> {
        if self.n < 2 {
            return None;
        }
        // never 0.8 m away: sample min(300, n − 1)
        let (t, v1, v2) = self.aligned.or(self.at_300).or(self.prev)?;
        let ang = v2.y.atan2(v2.x) - v1.y.atan2(v1.x);
        let wrapped = ang.sin().atan2(ang.cos()).to_degrees();
        Some(ArmseSecondPass {
            e0: self.e0,
            g0: self.g0,
            rot: ang.sin_cos(),
            fitted_rot: self.cross.atan2(self.dot).sin_cos(),
            alignment_time_s: t,
            alignment_rotation_deg: if wrapped <= -180.0 { wrapped + 360.0 } else { wrapped },
            n: 0,
            sum2: 0.0,
            sum3: 0.0,
            last: 0.0,
            fitted2: 0.0,
        })
    }
}

/// The second pass of [`armse`]: the same pairs again, rotated by the
/// heading the first pass found.
#[derive(Debug, Clone, Copy)]
pub struct ArmseSecondPass {
    e0: Vector3<f64>,
    g0: Vector3<f64>,
    rot: (f64, f64),
    fitted_rot: (f64, f64),
    alignment_time_s: f64,
    alignment_rotation_deg: f64,
    n: usize,
    sum2: f64,
    sum3: f64,
    last: f64,
    fitted2: f64,
}

impl ArmseSecondPass {
    /// The next pair, as given to the first pass.
    pub fn push(&mut self, e: Vector3<f64>, g: Vector3<f64>) {
        let (e, g) = (e - self.e0, g - self.g0);
        let (s, c) = self.rot;
        let x = c * e.x - s * e.y - g.x;
        let y = s * e.x + c * e.y - g.y;
        let z = e.z - g.z;
        self.sum2 += ((x * x + y * y) / 2.0).sqrt();
        self.sum3 += ((x * x + y * y + z * z) / 3.0).sqrt();
        self.last = x.hypot(y);
        let (s, c) = self.fitted_rot;
        let x = c * e.x - s * e.y - g.x;
        let y = s * e.x + c * e.y - g.y;
        self.fitted2 += ((x * x + y * y) / 2.0).sqrt();
        self.n += 1;
    }

    /// The figures.
    pub fn finish(self) -> ArmseMetrics {
        let n = self.n as f64;
        ArmseMetrics {
            armse_2d_m: self.sum2 / n,
            armse_3d_m: self.sum3 / n,
            final_error_2d_m: self.last,
            alignment_time_s: self.alignment_time_s,
            alignment_rotation_deg: self.alignment_rotation_deg,
            armse_2d_fitted_heading_m: self.fitted2 / n,
        }
    }
}

/// Values that [`Interp`] interpolates, component by component as [`interp`].
pub trait Lerp: Copy {
    /// `a + w (b − a)`.
    fn lerp(a: Self, b: Self, w: f64) -> Self;
}

impl Lerp for f64 {
    fn lerp(a: f64, b: f64, w: f64) -> f64 {
        a + w * (b - a)
    }
}

impl<const N: usize> Lerp for [f64; N] {
    fn lerp(a: Self, b: Self, w: f64) -> Self {
        std::array::from_fn(|k| a[k] + w * (b[k] - a[k]))
    }
}

/// [`interp`] of a series that streams by: `(t, v)` points in time order
/// from `source`, queried at times that do not decrease. Holds two points
/// (and a run of points at one time while it looks for the last), and gives
/// exactly [`interp`]'s values for such a series and such queries.
#[derive(Debug)]
pub struct Interp<V, I> {
    source: I,
    ahead: std::collections::VecDeque<(f64, V)>,
    first: Option<(f64, V)>,
    a: Option<(f64, V)>,
    b: Option<(f64, V)>,
    started: bool,
}

impl<V: Lerp, I: Iterator<Item = (f64, V)>> Interp<V, I> {
    /// Interpolate the points of `source`.
    pub fn new(source: I) -> Self {
        Interp { source, ahead: Default::default(), first: None, a: None, b: None, started: false }
    }

    /// The source (to read an error it kept).
    pub fn source(&self) -> &I {
        &self.source
    }

    fn pull(&mut self) -> Option<(f64, V)> {
        self.ahead.pop_front().or_else(|| self.source.next())
    }

    /// The value at `x` (held at the ends); `None` when the source is empty.
    pub fn at(&mut self, x: f64) -> Option<V> {
        if !self.started {
            self.started = true;
            self.first = self.pull();
            self.a = self.first;
            self.b = self.pull();
        }
        let (t0, v0) = self.first?;
        if x <= t0 {
            return Some(v0);
        }
        while let Some(b) = self.b
            && b.0 < x
        {
            self.a = self.b;
            self.b = self.pull();
        }
        let (ta, va) = self.a?;
        let Some((tb, vb)) = self.b else {
            // past the last point
            return Some(va);
        };
        if tb == x {
            // at the last time (a run of points at `x` that ends the series):
            // the last value, as `interp` holds it
            let mut k = 0;
            loop {
                let p = match self.ahead.get(k) {
                    Some(p) => Some(*p),
                    None => self.source.next().inspect(|p| self.ahead.push_back(*p)),
                };
                match p {
                    None => return Some(self.ahead.back().map_or(vb, |p| p.1)),
                    Some(p) if p.0 == x => k += 1,
                    Some(_) => break,
                }
            }
        }
        let w = if tb > ta { (x - ta) / (tb - ta) } else { 0.0 };
        Some(V::lerp(va, vb, w))
    }
}

/// [`detector_metrics`] of labels that stream by (the estimate already on
/// the truth's samples).
#[derive(Debug, Clone, Copy, Default)]
pub struct DetectorAccumulator {
    tp: f64,
    fp: f64,
    fn_: f64,
    moving: f64,
}

impl DetectorAccumulator {
    /// The next pair: the estimated still label and the truth's column value.
    pub fn push(&mut self, e: bool, t: f64) {
        let t = t > 0.5;
        match (e, t) {
            (true, true) => self.tp += 1.0,
            (true, false) => self.fp += 1.0,
            (false, true) => self.fn_ += 1.0,
            (false, false) => {}
        }
        if !t {
            self.moving += 1.0;
        }
    }

    /// The figures.
    pub fn finish(&self) -> DetectorMetrics {
        let (tp, fp, fn_, moving) = (self.tp, self.fp, self.fn_, self.moving);
        let precision = tp / f64::max(tp + fp, 1.0);
        let recall = tp / f64::max(tp + fn_, 1.0);
        let f1 = 2.0 * precision * recall / f64::max(precision + recall, 1e-12);
        DetectorMetrics { precision, recall, f1, false_still_of_moving: fp / f64::max(moving, 1.0) }
    }
}

/// How the horizontal axes of a truth track relate to East-North-Up.
///
/// The pyshoe VICON truth is `X, Y` horizontal and `Z` up, but left-handed
/// (`X × Y = −Z`): its `X, Y` pair is a North-East pair, which is what pyshoe's
/// filter estimates (it navigates in a z-down frame, so its `x, y` are North,
/// East) and compares with a rotation only. An ENU estimate of the same walk
/// is the mirror image of that truth, which no rotation aligns: on the 40
/// trials the walking ARMSE-2D was ~0.9 m compared as ENU and ~0.07 m compared
/// as North-East (measured with the same trajectories, docs/navigation.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TruthAxes {
    /// `X, Y, Z` are East, North, Up.
    Enu,
    /// `X, Y, Z` are North, East, Up (pyshoe VICON).
    Neu,
}

impl std::str::FromStr for TruthAxes {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "enu" => Ok(TruthAxes::Enu),
            "neu" => Ok(TruthAxes::Neu),
            _ => Err(format!("unknown truth axes {s:?}; expected enu or neu")),
        }
    }
}

/// Truth positions in East-North-Up.
pub fn truth_to_enu(p: &[Vector3<f64>], axes: TruthAxes) -> Vec<Vector3<f64>> {
    match axes {
        TruthAxes::Enu => p.to_vec(),
        TruthAxes::Neu => p.iter().map(|v| Vector3::new(v.y, v.x, v.z)).collect(),
    }
}

/// Detector agreement with a truth label.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DetectorMetrics {
    /// Of the samples called still, the share truly still.
    pub precision: f64,
    /// Of the truly still samples, the share called still.
    pub recall: f64,
    /// Harmonic mean of precision and recall.
    pub f1: f64,
    /// Share of truly moving samples called still (the thesis' unacceptable error).
    pub false_still_of_moving: f64,
}

/// Compare still labels (`est_still` at `est_t`) with a truth label column
/// (`truth` at `truth_t`, still when > 0.5); resampled onto the truth times when
/// the lengths differ.
pub fn detector_metrics(
    est_t: &[f64],
    est_still: &[bool],
    truth_t: &[f64],
    truth: &[f64],
) -> DetectorMetrics {
    let est: Vec<bool> = if est_still.len() != truth.len() {
        let as_f: Vec<f64> = est_still.iter().map(|&b| f64::from(u8::from(b))).collect();
        labels_at(est_t, &as_f, truth_t)
    } else {
        est_still.to_vec()
    };
    let mut acc = DetectorAccumulator::default();
    for (&e, &t) in est.iter().zip(truth) {
        acc.push(e, t);
    }
    acc.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loop_of_a_square() {
        let p: Vec<Vector3<f64>> =
            [[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [4.0, 4.0, 0.0], [0.0, 4.0, 0.0], [0.1, 0.0, 0.2]]
                .iter()
                .map(|a| Vector3::from(*a))
                .collect();
        let m = loop_metrics(&p);
        assert!((m.loop_error_2d_m - 0.1).abs() < 1e-12);
        assert!((m.loop_error_3d_m - (0.01f64 + 0.04).sqrt()).abs() < 1e-12);
        assert!((m.path_length_2d_m - (12.0 + (0.01f64 + 16.0).sqrt())).abs() < 1e-12);
    }

    #[test]
    fn armse_is_zero_for_a_rotated_copy_and_grows_with_error() {
        let t: Vec<f64> = (0..400).map(|k| k as f64 * 0.01).collect();
        let gt: Vec<Vector3<f64>> = t.iter().map(|&s| Vector3::new(s, 0.5 * s * s, 0.1 * s)).collect();
        let rot = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 1.1);
        let est: Vec<Vector3<f64>> = gt.iter().map(|v| rot * v + Vector3::new(5.0, -2.0, 1.0)).collect();
        let m = armse(&t, &est, &t, &gt).unwrap();
        assert!(m.armse_2d_m < 1e-9 && m.final_error_2d_m < 1e-9, "{m:?}");
        assert!(m.armse_2d_fitted_heading_m < 1e-9, "{m:?}");
        assert!((m.alignment_rotation_deg + 1.1f64.to_degrees()).abs() < 1e-9, "{m:?}");
        // a vertical error of 0.3 m on every sample but the first (the start is the origin of both)
        let off: Vec<Vector3<f64>> = gt
            .iter()
            .enumerate()
            .map(|(k, v)| v + Vector3::new(0.0, 0.0, if k > 0 { 0.3 } else { 0.0 }))
            .collect();
        let m = armse(&t, &off, &t, &gt).unwrap();
        assert!(m.armse_2d_m < 1e-9);
        assert!((m.armse_3d_m - 399.0 / 400.0 * 0.3 / 3f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn a_transient_at_the_alignment_sample_turns_the_whole_track() {
        // a straight 4 m walk along x; the estimate is exact except for a 0.1 m
        // sideways excursion around the sample where it first reaches 0.8 m
        let t: Vec<f64> = (0..401).map(|k| k as f64 * 0.01).collect();
        let gt: Vec<Vector3<f64>> = t.iter().map(|&s| Vector3::new(s, 0.0, 0.0)).collect();
        let est: Vec<Vector3<f64>> = t
            .iter()
            .map(|&s| Vector3::new(s, if (0.7..0.9).contains(&s) { 0.1 } else { 0.0 }, 0.0))
            .collect();
        let m = armse(&t, &est, &t, &gt).unwrap();
        // the sample of the bearing: the first at 0.8 m (d[i] indexes est[i + 1], as pyshoe)
        let ind = est[1..].iter().position(|v| v.x.hypot(v.y) >= 0.8).unwrap();
        assert!((m.alignment_time_s - t[ind]).abs() < 1e-12, "{m:?}");
        let expected = -(0.1f64.atan2(est[ind].x)).to_degrees();
        assert!((m.alignment_rotation_deg - expected).abs() < 1e-9, "{m:?} vs {expected}");
        // rotated by ~7 deg, the far end of the walk is ~0.5 m off; the fitted
        // heading is nearly zero and leaves only the excursion itself
        assert!(m.final_error_2d_m > 0.4, "{m:?}");
        assert!(m.armse_2d_fitted_heading_m < 0.01, "{m:?}");
        assert!(m.armse_2d_m > 10.0 * m.armse_2d_fitted_heading_m, "{m:?}");
    }

    #[test]
    fn a_mirrored_truth_aligns_only_once_converted() {
        let t: Vec<f64> = (0..400).map(|k| k as f64 * 0.01).collect();
        // an L-shaped walk: 2 m along x, then 2 m along y
        let est: Vec<Vector3<f64>> = t
            .iter()
            .map(|&s| if s < 2.0 { Vector3::new(s, 0.0, 0.0) } else { Vector3::new(2.0, s - 2.0, 0.0) })
            .collect();
        // the same walk in a North-East-Up truth
        let neu: Vec<Vector3<f64>> = est.iter().map(|v| Vector3::new(v.y, v.x, v.z)).collect();
        let raw = armse(&t, &est, &t, &neu).unwrap();
        assert!(raw.armse_2d_m > 0.3, "a mirror image cannot be rotated onto the walk: {raw:?}");
        let m = armse(&t, &est, &t, &truth_to_enu(&neu, TruthAxes::Neu)).unwrap();
        assert!(m.armse_2d_m < 1e-9, "{m:?}");
        assert_eq!(truth_to_enu(&neu, TruthAxes::Enu), neu);
    }

    #[test]
    fn detector_counts() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let est = [true, true, false, false, true];
        let truth = [1.0, 0.0, 1.0, 0.0, 1.0];
        let m = detector_metrics(&t, &est, &t, &truth);
        assert!((m.precision - 2.0 / 3.0).abs() < 1e-12);
        assert!((m.recall - 2.0 / 3.0).abs() < 1e-12);
        assert!((m.false_still_of_moving - 0.5).abs() < 1e-12);
    }

    #[test]
    fn streamed_interp_is_interp_for_increasing_series() {
        // times with repeats, also at the end; queries on, between and beyond them
        let t = [0.0, 0.1, 0.1, 0.25, 0.3, 0.3, 0.3, 0.5, 0.5];
        let v: Vec<f64> = (0..t.len()).map(|k| (k as f64 * 0.37).sin() * 3.1).collect();
        let at = [-1.0, 0.0, 0.05, 0.1, 0.1, 0.2, 0.3, 0.31, 0.4999, 0.5, 0.5, 0.7];
        let want = interp(&t, &v, &at);
        for n in 1..=t.len() {
            let want = interp(&t[..n], &v[..n], &at);
            let mut s = Interp::new(t[..n].iter().copied().zip(v[..n].iter().copied()));
            let got: Vec<f64> = at.iter().map(|&x| s.at(x).unwrap()).collect();
            assert_eq!(
                got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                want.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                "n = {n}"
            );
        }
        let mut s = Interp::new(t.iter().copied().zip(v.iter().map(|&x| [x, -x])));
        for (k, &x) in at.iter().enumerate() {
            assert_eq!(
                s.at(x).unwrap(),
                [want[k], interp(&t, &v.iter().map(|x| -x).collect::<Vec<_>>(), &[x])[0]]
            );
        }
        assert!(Interp::new(std::iter::empty::<(f64, f64)>()).at(1.0).is_none());
    }

    #[test]
    fn interp_matches_numpy_semantics() {
        let y = interp(&[0.0, 1.0, 2.0], &[0.0, 10.0, 0.0], &[-1.0, 0.5, 1.0, 1.5, 3.0]);
        assert_eq!(y, vec![0.0, 5.0, 10.0, 5.0, 0.0]);
    }
}
