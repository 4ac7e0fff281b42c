//! Live guidance for a calibration in progress: what the data collected so far
//! already supports, which orientations are still missing, and when to stop
//! (`ins-cli calibrate PORT`, docs/calibration.md).
//!
//! The same [`estimate`](super::estimate) runs on the growing recording; this
//! module only summarises it for a person holding the board.

use super::{
    EllipsoidModel, Estimate, EstimateOptions, FitSample, bins, ellipsoid_fit, mag_turned, minmax_fit,
    visited_bins,
};
use nalgebra::Vector3;

/// Name of a direction bin as the signed body axes it points along, e.g. `+x`,
/// `-y+z`, `+x-y+z` (the components of a [`bins`] vector, 0 omitted).
pub fn bin_name(b: &Vector3<f64>) -> String {
    let mut s = String::new();
    for (v, axis) in [(b.x, 'x'), (b.y, 'y'), (b.z, 'z')] {
        if v > 0.1 {
            s.push('+');
            s.push(axis);
        } else if v < -0.1 {
            s.push('-');
            s.push(axis);
        }
    }
    s
}

/// Where a calibration in progress stands.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    /// Samples collected.
    pub samples: usize,
    /// Distinct still poses found (accelerometer).
    pub acc_poses: usize,
    /// Poses wanted for the full accelerometer fit (offset, scale, misalignment).
    pub acc_poses_wanted: usize,
    /// Directions of gravity (the body axis pointing up, [`bin_name`]) no still
    /// pose has visited yet: faces first, then edges, then corners.
    pub gravity_missing: Vec<String>,
    /// RMS residual of the accelerometer sphere fit so far, g.
    pub acc_residual_g: Option<f64>,
    /// Share of the 26 field directions visited (`None` without a magnetometer).
    pub mag_coverage: Option<f64>,
    /// Coverage wanted for the full soft-iron fit.
    pub mag_coverage_wanted: f64,
    /// Field directions (in body axes) not visited yet, as [`bin_name`]s.
    pub mag_missing: Vec<String>,
    /// RMS residual of the magnetometer fit so far, µT.
    pub mag_residual_ut: Option<f64>,
    /// Standard deviation of |B| before and after the fit so far, µT.
    pub mag_field_std_ut: Option<(f64, f64)>,
    /// Overall progress 0..1 (the mean of the accelerometer and magnetometer shares).
    pub fraction: f64,
    /// Every sensor present has enough data for its full fit: the wanted
    /// accelerometer poses with each of the six faces up once, and the wanted
    /// magnetometer coverage.
    pub ready: bool,
}

impl Progress {
    /// What to do next, in one line for the person holding the unit.
    pub fn hint(&self) -> String {
        let face_missing = self.gravity_missing.first().is_some_and(|d| d.len() == 2);
        if let Some(d) = self.gravity_missing.first()
            && (self.acc_poses < self.acc_poses_wanted || face_missing)
        {
            let kind = match d.matches(['x', 'y', 'z']).count() {
                1 => "",
                2 => " (tilted 45° between the two)",
                _ => " (a corner up)",
            };
            return format!("turn the unit so that {d} points up{kind} and hold it still for a second");
        }
        if let Some(c) = self.mag_coverage
            && c < self.mag_coverage_wanted
        {
            let d = self.mag_missing.first().map(String::as_str).unwrap_or("");
            return format!(
                "rotate the unit slowly about all its axes (the field has not been seen along {d})"
            );
        }
        if self.ready { "enough data: stop now (Enter or q)".into() } else { "keep going".into() }
    }
}

/// Indices into [`bins`] in guidance order: the 6 faces, then the 12 edges,
/// then the 8 corners.
fn guidance_order() -> Vec<usize> {
    let b = bins();
    let mut order: Vec<usize> = (0..b.len()).collect();
    order.sort_by_key(|&i| b[i].iter().filter(|c| c.abs() > 0.1).count());
    order
}

fn missing(seen: &[bool; 26]) -> Vec<String> {
    let b = bins();
    guidance_order().into_iter().filter(|&i| !seen[i]).map(|i| bin_name(&b[i])).collect()
}

/// Summarise an [`Estimate`] of `samples` (the same samples it was made from)
/// for guidance.
pub fn progress(est: &Estimate, samples: &[FitSample], opt: &EstimateOptions) -> Progress {
    let acc_seen = visited_bins(est.poses.iter().map(|p| p.acc_g));
    let acc_poses = est.poses.len();
    let acc_residual_g = est.acc.as_ref().ok().and_then(|a| a.sphere.map(|s| s.residual_rms));
    let acc_share = (acc_poses as f64 / opt.acc_full_poses.max(1) as f64).min(1.0);
    let gravity_missing = missing(&acc_seen);
    // every face up once as well: the sphere is then pinned on every axis (and
    // the thesis' min/max method has its six extremes)
    let faces_missing = gravity_missing.iter().filter(|n| n.len() == 2).count();
    let acc_ok = acc_poses >= opt.acc_full_poses && faces_missing == 0 && acc_residual_g.is_some();

    let mags: Vec<Vector3<f64>> = samples.iter().filter_map(|s| s.mag).collect();
    let (mag_coverage, mag_missing, mag_residual_ut, mag_field_std_ut) = if mags.is_empty() {
        (None, Vec::new(), None, None)
    } else {
        // the field directions around the best centre so far: the estimate's
        // when it has one, else a sphere fit, else the min/max midpoint
        // when the board has hardly been turned yet, no direction counts
        let field = opt.local_field_ut;
        let centred: Vec<Vector3<f64>> = match &est.mag {
            Some(Ok(m)) => mags.iter().map(|v| m.ellipsoid.correction.apply(v)).collect(),
            _ => match ellipsoid_fit(&mags, field, EllipsoidModel::Sphere, "magnetometer") {
                Ok(f) if mag_turned(&mags, &f.correction.offset, field) => {
                    mags.iter().map(|v| f.correction.apply(v)).collect()
                }
                _ => match minmax_fit(&mags, field, "magnetometer") {
                    Ok((mm, _)) if mag_turned(&mags, &mm.offset(), field) => {
                        mags.iter().map(|v| mm.apply(v)).collect()
                    }
                    _ => Vec::new(),
                },
            },
        };
        let seen = visited_bins(centred.iter().copied());
        let cov = seen.iter().filter(|&&s| s).count() as f64 / 26.0;
        let (res, std) = match &est.mag {
            Some(Ok(m)) => (Some(m.ellipsoid.residual_rms), Some((m.raw_field[1], m.ellipsoid_field[1]))),
            _ => (None, None),
        };
        (Some(cov), missing(&seen), res, std)
    };
    let mag_share = mag_coverage.map(|c| (c / opt.full_mag_coverage.max(1e-9)).min(1.0));
    let mag_ok = match mag_coverage {
        None => true,
        Some(c) => c >= opt.full_mag_coverage && mag_residual_ut.is_some(),
    };
    let fraction = match mag_share {
        Some(m) => 0.5 * (acc_share + m),
        None => acc_share,
    };
    Progress {
        samples: samples.len(),
        acc_poses,
        acc_poses_wanted: opt.acc_full_poses,
        gravity_missing,
        acc_residual_g,
        mag_coverage,
        mag_coverage_wanted: opt.full_mag_coverage,
        mag_missing,
        mag_residual_ut,
        mag_field_std_ut,
        fraction,
        ready: acc_ok && mag_ok,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration_fit::estimate;

    #[test]
    fn bins_are_named_by_their_axes_and_ordered_faces_first() {
        let b = bins();
        let names: Vec<String> = guidance_order().iter().map(|&i| bin_name(&b[i])).collect();
        assert_eq!(names.len(), 26);
        assert_eq!(&names[..6], ["-x", "-y", "-z", "+z", "+y", "+x"].map(String::from));
        assert!(names[6..18].iter().all(|n| n.len() == 4), "{names:?}");
        assert!(names[18..].iter().all(|n| n.len() == 6), "{names:?}");
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 26, "names are unique");
    }

    fn still(t0: f64, up: Vector3<f64>, n: usize, out: &mut Vec<FitSample>) {
        for k in 0..n {
            // a little deterministic noise: identical extreme values would read as saturation
            let w = 1e-4 * (k as f64 * 1.7 + t0).sin();
            out.push(FitSample {
                t: t0 + k as f64 * 0.01,
                gyr: Vector3::zeros(),
                acc: up.normalize() + Vector3::new(w, -w, 0.5 * w),
                mag: None,
            });
        }
    }

    fn turn(t0: f64, n: usize, out: &mut Vec<FitSample>) {
        for k in 0..n {
            out.push(FitSample {
                t: t0 + k as f64 * 0.01,
                gyr: Vector3::new(90.0, 0.0, 0.0),
                acc: Vector3::z(),
                mag: None,
            });
        }
    }

    #[test]
    fn guidance_asks_for_the_missing_faces_until_ready() {
        let opt = EstimateOptions::default();
        let mut s = Vec::new();
        still(0.0, Vector3::z(), 100, &mut s);
        let p = progress(&estimate(&s, &opt), &s, &opt);
        assert_eq!(p.acc_poses, 1);
        assert!(!p.ready);
        assert!(!p.gravity_missing.contains(&"+z".to_string()));
        assert_eq!(p.gravity_missing.len(), 25);
        assert!(p.hint().contains("-x points up"), "{}", p.hint());
        assert!(p.mag_coverage.is_none());
        assert!((p.fraction - 1.0 / 12.0).abs() < 1e-12);

        // every bin, one after the other, with turns between
        let mut t = 1.0;
        for b in bins() {
            turn(t, 20, &mut s);
            still(t + 0.2, b, 100, &mut s);
            t += 1.2;
        }
        let p = progress(&estimate(&s, &opt), &s, &opt);
        assert_eq!(p.acc_poses, 26);
        assert!(p.gravity_missing.is_empty(), "{:?}", p.gravity_missing);
        assert!(p.acc_residual_g.is_some_and(|r| r < 1e-3), "{:?}", p.acc_residual_g);
        assert!(p.ready);
        assert_eq!(p.fraction, 1.0);
        assert!(p.hint().contains("stop"), "{}", p.hint());
    }

    #[test]
    fn a_magnetometer_must_also_be_turned_around() {
        let opt = EstimateOptions::default();
        let mut s = Vec::new();
        let mut t = 0.0;
        for b in bins() {
            turn(t, 20, &mut s);
            still(t + 0.2, b, 100, &mut s);
            t += 1.2;
        }
        // a field that never changes direction: the board was not turned for it
        for x in &mut s {
            x.mag = Some(Vector3::new(20.0, 1.0, -44.0));
        }
        let p = progress(&estimate(&s, &opt), &s, &opt);
        assert!(p.mag_coverage.is_some_and(|c| c < 0.1), "{:?}", p.mag_coverage);
        assert!(!p.ready);
        assert!(p.hint().contains("rotate"), "{}", p.hint());
        assert!(p.fraction < 0.6);
    }
}
