//! The classical window detectors (SHOE, ARED, AMVD, MBGTD) and the
//! gait-adapted SHOE threshold.

use super::{Detection, MotionDetector};
use crate::types::Sample;
use nalgebra::Vector3;

/// The classical zero-velocity detectors of the foot-mounted literature, as in
/// pyshoe (Wagstaff et al. 2020) and OpenShoe (Skog et al. 2010), over a sliding
/// window of `W` samples (accelerometer in m/s², gyroscope in rad/s):
///
/// - SHOE (stance hypothesis optimal detection, the GLRT):
///   `T = 1/W Σ [ ‖a_k − g·ā/‖ā‖‖² / σ_a² + ‖ω_k‖² / σ_ω² ]`
/// - ARED (angular rate energy): `T = 1/W Σ ‖ω_k‖²`
/// - AMVD (acceleration moving variance): `T = 1/W Σ ‖a_k − ā‖²`
/// - MBGTD (memory-based graph-theoretic detector, after Ramanandan, Chen and
///   Farrell 2012 as pyshoe compares it): the window's accelerations are the
///   nodes of a graph with an edge wherever two lie within γ of each other;
///   still when the graph is complete, i.e. `T = max_{i,j} ‖a_i − a_j‖ < γ`.
///   (Written from the published description; pyshoe's code was not at hand.)
/// - adaptive: the SHOE statistic against a threshold that follows the gait
///   (see [`crate::config::AdaptiveConfig`]).
///
/// Still when `T < γ`. The sums are kept incrementally (`Σ‖a‖²`, `Σa`, `Σ‖ω‖²`),
/// so a step costs O(1) whatever the window (MBGTD: O(W²), W = 5 by default);
/// the window ring is allocated once.
#[derive(Debug, Clone)]
pub struct WindowDetector {
    kind: crate::config::DetectorKind,
    cfg: crate::config::ClassicalConfig,
    adaptive: crate::config::AdaptiveConfig,
    /// Running minimum of the statistic (adaptive kind).
    floor: f64,
    /// Adaptive kind: seconds since the last still decision.
    since_still_s: f64,
    /// Adaptive kind: the last two steps `dt` and their rise factors (the
    /// power is computed again only for a new step: once at a fixed rate, and
    /// twice for millisecond stamps that alternate between two steps; see
    /// `push_vectors` for what counts as the same step).
    rise: [(f64, f64); 2],
    /// `1/σ_a²` and `1/σ_ω²` of the SHOE statistic, (m/s²)⁻² and (rad/s)⁻².
    inv_sigma2: (f64, f64),
    /// [`Self::statistic`] after the last [`Self::push_vectors`].
    last_statistic: f64,
    gravity: f64,
    acc: Vec<Vector3<f64>>,
    w2: Vec<f64>,
    next: usize,
    len: usize,
    /// `1 / len`.
    inv_len: f64,
    sum_a: Vector3<f64>,
    sum_a2: f64,
    sum_w2: f64,
    last_t: f64,
}

impl WindowDetector {
    /// New detector of `kind` (not `Sillystatus`) with gravity magnitude `gravity` (m/s²).
    pub fn new(
        kind: crate::config::DetectorKind,
        cfg: &crate::config::ClassicalConfig,
        gravity: f64,
    ) -> Self {
        Self::with_adaptive(kind, cfg, &crate::config::AdaptiveConfig::default(), gravity)
    }

    /// New detector with the settings of the adaptive threshold (used by `kind = Adaptive`).
    pub fn with_adaptive(
        kind: crate::config::DetectorKind,
        cfg: &crate::config::ClassicalConfig,
        adaptive: &crate::config::AdaptiveConfig,
        gravity: f64,
    ) -> Self {
        let w = cfg.window.max(1) as usize;
        let sigma_a =
            if kind == crate::config::DetectorKind::Adaptive { adaptive.sigma_a } else { cfg.shoe_sigma_a };
        WindowDetector {
            kind,
            cfg: *cfg,
            adaptive: *adaptive,
            floor: f64::INFINITY,
            since_still_s: 0.0,
            rise: [(f64::NAN, 1.0); 2],
            inv_sigma2: (1.0 / (sigma_a * sigma_a), 1.0 / (cfg.shoe_sigma_w * cfg.shoe_sigma_w)),
            last_statistic: f64::INFINITY,
            gravity,
            acc: vec![Vector3::zeros(); w],
            w2: vec![0.0; w],
            next: 0,
            len: 0,
            inv_len: f64::INFINITY,
            sum_a: Vector3::zeros(),
            sum_a2: 0.0,
            sum_w2: 0.0,
            last_t: 0.0,
        }
    }

    /// The test statistic of the current window.
    // Inlined into `push_vectors`, so that the sums just updated stay in
    // registers: reading them back from memory stalled on store forwarding.
    #[inline(always)]
    pub fn statistic(&self) -> f64 {
        use crate::config::DetectorKind;
        if self.len == 0 {
            return f64::INFINITY;
        }
        let inv_n = self.inv_len;
        // Written for the per-sample cost (no division, one square root):
        // Σ‖a − ā‖² = Σ‖a‖² − ‖Σa‖²/n and Σ‖a − g â‖² = Σ‖a‖² − 2 g ‖Σa‖ + n g²
        // (â = Σa/‖Σa‖), 1/n and the noise weights as precomputed reciprocals.
        match self.kind {
            DetectorKind::Ared => self.sum_w2 * inv_n,
            DetectorKind::Amvd => (self.sum_a2 - self.sum_a.norm_squared() * inv_n).max(0.0) * inv_n,
            DetectorKind::Mbgtd => self.largest_distance(),
            DetectorKind::Shoe | DetectorKind::Sillystatus | DetectorKind::Adaptive => {
                let g = self.gravity;
                let n = self.len as f64;
                let acc_term = (self.sum_a2 - 2.0 * g * self.sum_a.norm() + n * g * g).max(0.0);
                let (inv_a, inv_w) = self.inv_sigma2;
                (acc_term * inv_a + self.sum_w2 * inv_w) * inv_n
            }
        }
    }

    /// MBGTD's statistic: the largest distance between two accelerations of the window.
    #[inline(never)]
    fn largest_distance(&self) -> f64 {
        let mut d2 = 0.0f64;
        for i in 0..self.len {
            for j in 0..i {
                d2 = d2.max((self.acc[i] - self.acc[j]).norm_squared());
            }
        }
        d2.sqrt()
    }

    /// The statistic as of the last sample fed (what [`Self::statistic`] returns
    /// then, without computing it again).
    pub fn last_statistic(&self) -> f64 {
        self.last_statistic
    }

    /// The threshold the current statistic is compared with.
    pub fn threshold(&self) -> f64 {
        use crate::config::DetectorKind;
        match self.kind {
            DetectorKind::Ared => self.cfg.ared_gamma,
            DetectorKind::Amvd => self.cfg.amvd_gamma,
            DetectorKind::Mbgtd => self.cfg.mbgtd_gamma,
            DetectorKind::Shoe | DetectorKind::Sillystatus => self.cfg.shoe_gamma,
            DetectorKind::Adaptive => {
                let a = &self.adaptive;
                // before the first full window the floor is unknown: the lowest bar
                if self.floor.is_finite() {
                    (a.factor * self.floor).clamp(a.gamma_min, a.gamma_max)
                } else {
                    a.gamma_min
                }
            }
        }
    }

    /// Feed one calibrated sample (deg/s, g) that follows the previous one by
    /// `dt` seconds; returns the decision.
    pub fn push_vectors(&mut self, gyr_dps: &Vector3<f64>, acc_g: &Vector3<f64>, dt: f64) -> bool {
        let a = acc_g * self.gravity;
        const RAD_PER_DEG_SQ: f64 = (std::f64::consts::PI / 180.0) * (std::f64::consts::PI / 180.0);
        let w2 = gyr_dps.norm_squared() * RAD_PER_DEG_SQ;
        if self.len == self.acc.len() {
            let old = self.acc[self.next];
            self.sum_a -= old;
            self.sum_a2 -= old.norm_squared();
            self.sum_w2 -= self.w2[self.next];
        } else {
            self.len += 1;
            self.inv_len = 1.0 / self.len as f64;
        }
        self.acc[self.next] = a;
        self.w2[self.next] = w2;
        self.sum_a += a;
        self.sum_a2 += a.norm_squared();
        self.sum_w2 += w2;
        self.next += 1;
        if self.next == self.acc.len() {
            self.next = 0;
        }
        // running sums drift by rounding: rebuild them once per window
        if self.next == 0 {
            self.sum_a = self.acc.iter().sum();
            self.sum_a2 = self.acc.iter().map(|v| v.norm_squared()).sum();
            self.sum_w2 = self.w2.iter().sum();
        }
        let t = self.statistic();
        self.last_statistic = t;
        if self.len < self.acc.len() {
            return false;
        }
        if self.kind == crate::config::DetectorKind::Adaptive {
            // the running minimum drops to any lower value at once and rises
            // geometrically otherwise (after the hold); compare with the
            // threshold from before this sample so that a sample never lowers
            // its own bar
            let a = self.adaptive;
            let dt = dt.max(0.0);
            let still = t < self.threshold();
            // the floor holds through a swing (`hold_s` after the last still
            // sample), then rises; it never sinks below the level whose bar is
            // `gamma_min`, so a rise after standing starts from the walking bar
            self.since_still_s = if still { 0.0 } else { self.since_still_s + dt };
            let rise = if self.since_still_s >= a.hold_s {
                // a step within a millionth of a cached one reuses its factor
                // (relative error ln 10 · rate · 1e-6 · dt, 1e-8 at 400 Hz): the
                // differences of floating-point stamps differ in the last bits
                let near = |c: f64| (dt - c).abs() <= 1e-6 * c;
                if !near(self.rise[0].0) {
                    if near(self.rise[1].0) {
                        self.rise.swap(0, 1);
                    } else {
                        self.rise[1] = self.rise[0];
                        self.rise[0] = (dt, 10f64.powf(a.rise_decades_per_s * dt));
                    }
                }
                self.rise[0].1
            } else {
                1.0
            };
            let lowest = if a.factor > 0.0 { a.gamma_min / a.factor } else { 0.0 };
            self.floor = t.min(self.floor * rise).max(lowest);
            return still;
        }
        t < self.threshold()
    }
}

impl MotionDetector for WindowDetector {
    fn push(&mut self, sample: &Sample) -> Detection {
        let dt = sample.time_s - self.last_t;
        self.last_t = sample.time_s;
        Detection {
            still: self.push_vectors(&sample.gyr_dps, &sample.acc_g, dt),
            raw: Some(self.last_statistic),
            filtered: None,
        }
    }

    fn reset(&mut self) {
        self.next = 0;
        self.len = 0;
        self.inv_len = f64::INFINITY;
        self.sum_a = Vector3::zeros();
        self.sum_a2 = 0.0;
        self.sum_w2 = 0.0;
        self.floor = f64::INFINITY;
        self.since_still_s = 0.0;
        self.last_statistic = f64::INFINITY;
    }
}

#[cfg(test)]
mod window_tests {
    use super::*;
    use crate::config::{ClassicalConfig, DetectorKind};

    fn brute(kind: DetectorKind, cfg: &ClassicalConfig, acc: &[Vector3<f64>], gyr: &[Vector3<f64>]) -> f64 {
        let g = 9.80665;
        let a: Vec<Vector3<f64>> = acc.iter().map(|v| v * g).collect();
        let n = a.len() as f64;
        let mean: Vector3<f64> = a.iter().sum::<Vector3<f64>>() / n;
        let w2: Vec<f64> = gyr.iter().map(|w| w.map(f64::to_radians).norm_squared()).collect();
        match kind {
            DetectorKind::Ared => w2.iter().sum::<f64>() / n,
            DetectorKind::Amvd => a.iter().map(|v| (v - mean).norm_squared()).sum::<f64>() / n,
            _ => {
                let up = mean / mean.norm() * g;
                a.iter()
                    .zip(&w2)
                    .map(|(v, w)| {
                        (v - up).norm_squared() / cfg.shoe_sigma_a.powi(2) + w / cfg.shoe_sigma_w.powi(2)
                    })
                    .sum::<f64>()
                    / n
            }
        }
    }

    #[test]
    fn incremental_statistics_equal_the_definitions() {
        let cfg = ClassicalConfig { window: 5, ..ClassicalConfig::default() };
        let acc: Vec<Vector3<f64>> = (0..23)
            .map(|k| Vector3::new(0.01 * f64::from(k).sin(), 0.02, 1.0 + 0.03 * f64::from(k).cos()))
            .collect();
        let gyr: Vec<Vector3<f64>> = (0..23).map(|k| Vector3::new(f64::from(k), -2.0, 0.5)).collect();
        for kind in [DetectorKind::Shoe, DetectorKind::Ared, DetectorKind::Amvd] {
            let mut d = WindowDetector::new(kind, &cfg, 9.80665);
            for k in 0..23 {
                d.push_vectors(&gyr[k], &acc[k], 0.01);
                if k >= 4 {
                    let want = brute(kind, &cfg, &acc[k - 4..=k], &gyr[k - 4..=k]);
                    assert!(
                        (d.statistic() - want).abs() <= 1e-9 * want.max(1.0),
                        "{kind:?} at {k}: {} vs {want}",
                        d.statistic()
                    );
                }
            }
        }
    }

    #[test]
    fn mbgtd_is_the_largest_distance_within_the_window() {
        let cfg = ClassicalConfig { window: 3, mbgtd_gamma: 0.3, ..ClassicalConfig::default() };
        let g = 9.80665;
        let mut d = WindowDetector::new(DetectorKind::Mbgtd, &cfg, g);
        let w = Vector3::zeros();
        let acc = [1.0, 1.01, 1.0, 1.03, 1.0, 1.0, 1.0];
        let still: Vec<bool> =
            acc.iter().map(|&z| d.push_vectors(&w, &Vector3::new(0.0, 0.0, z), 0.01)).collect();
        // 0.03 g = 0.29 m/s² passes, until the window holds only 1.0 g again
        assert!(d.statistic().abs() < 1e-12);
        assert_eq!(still, [false, false, true, true, true, true, true]);
        let mut d = WindowDetector::new(
            DetectorKind::Mbgtd,
            &ClassicalConfig { window: 3, mbgtd_gamma: 0.2, ..cfg },
            g,
        );
        let still: Vec<bool> =
            acc.iter().map(|&z| d.push_vectors(&w, &Vector3::new(0.0, 0.0, z), 0.01)).collect();
        assert_eq!(still, [false, false, true, false, false, false, true]);
        let want = 0.03 * g;
        let mut d = WindowDetector::new(DetectorKind::Mbgtd, &cfg, g);
        for z in [1.0, 1.03, 1.0] {
            d.push_vectors(&w, &Vector3::new(0.0, 0.0, z), 0.01);
        }
        assert!((d.statistic() - want).abs() < 1e-9, "{} vs {want}", d.statistic());
    }

    /// SHOE statistic of a window of constant samples (ω in rad/s, specific force exactly g).
    fn shoe_of(w: f64, cfg: &ClassicalConfig) -> f64 {
        w * w / (cfg.shoe_sigma_w * cfg.shoe_sigma_w)
    }

    /// An adaptive detector over single samples: bar 1e3..1e6, factor 10, the
    /// floor rising one decade per second after `hold_s`.
    fn adaptive_one_sample(hold_s: f64) -> (ClassicalConfig, WindowDetector) {
        let cfg = ClassicalConfig { window: 1, ..ClassicalConfig::default() };
        let ad = crate::config::AdaptiveConfig {
            sigma_a: 0.01,
            gamma_min: 1e3,
            gamma_max: 1e6,
            factor: 10.0,
            rise_decades_per_s: 1.0,
            hold_s,
        };
        (cfg, WindowDetector::with_adaptive(DetectorKind::Adaptive, &cfg, &ad, 9.80665))
    }

    #[test]
    fn adaptive_threshold_follows_the_quietest_recent_stance() {
        let (cfg, mut d) = adaptive_one_sample(0.0);
        let up = Vector3::new(0.0, 0.0, 1.0);
        let push = |d: &mut WindowDetector, w_rad: f64, dt: f64| {
            d.push_vectors(&Vector3::new(w_rad.to_degrees(), 0.0, 0.0), &up, dt)
        };
        // before any sample the bar is the lowest one
        assert_eq!(d.threshold(), 1e3);
        // a quiet stance: statistic 100, threshold clamps to gamma_min
        let w_quiet = (100.0f64).sqrt() * cfg.shoe_sigma_w;
        assert!((shoe_of(w_quiet, &cfg) - 100.0).abs() < 1e-6);
        assert!(push(&mut d, w_quiet, 0.01));
        assert!((d.threshold() - 1e3).abs() < 1e-6);
        // a running stance at statistic 2e4: above the bar at first ...
        let w_run = (2e4f64).sqrt() * cfg.shoe_sigma_w;
        assert!(!push(&mut d, w_run, 0.01));
        // ... the floor rises one decade per second: after 2 s (1 decade from
        // 100 is 1e3, the 2nd decade 1e4) the bar is 10 · min(2e4, 1e4) = 1e5
        for _ in 0..199 {
            push(&mut d, w_run, 0.01);
        }
        assert!(push(&mut d, w_run, 0.01), "threshold {}", d.threshold());
        // 0.3 s later the floor reaches the stance level and holds there: 10 · 2e4
        for _ in 0..50 {
            assert!(push(&mut d, w_run, 0.01));
        }
        assert!((d.threshold() - 2e5).abs() < 1e-6 * 2e5, "{}", d.threshold());
        // a swing far above never lowers the bar, and the ceiling holds
        assert!(!push(&mut d, 100.0, 0.01));
        for _ in 0..1000 {
            push(&mut d, 100.0, 0.01);
        }
        assert_eq!(d.threshold(), 1e6);
        // a quiet sample drops the floor at once, for the next sample
        assert!(push(&mut d, w_quiet, 0.01));
        assert!((d.threshold() - 1e3).abs() < 1e-6);
        d.reset();
        assert_eq!(d.threshold(), 1e3);
    }

    #[test]
    fn adaptive_floor_holds_through_a_swing_and_starts_rising_from_the_walking_bar() {
        let (cfg, mut d) = adaptive_one_sample(0.5);
        let up = Vector3::new(0.0, 0.0, 1.0);
        let push = |d: &mut WindowDetector, t: f64| {
            let w = t.sqrt() * cfg.shoe_sigma_w;
            d.push_vectors(&Vector3::new(w.to_degrees(), 0.0, 0.0), &up, 0.01)
        };
        // standing at statistic 1: the floor stops at gamma_min / factor = 100
        for _ in 0..100 {
            assert!(push(&mut d, 1.0));
        }
        assert!((d.threshold() - 1e3).abs() < 1e-6, "{}", d.threshold());
        // a swing: for 0.5 s after the last still sample the bar stays
        for _ in 0..45 {
            assert!(!push(&mut d, 1e7));
        }
        assert!((d.threshold() - 1e3).abs() < 1e-6, "{}", d.threshold());
        // then it rises one decade per second, from the walking level 100
        // (to within the one sample at which the hold ends)
        for _ in 0..105 {
            assert!(!push(&mut d, 1e7));
        }
        assert!((d.threshold() / 1e4 - 1.0).abs() < 0.05, "{}", d.threshold());
        // a stance sample below the bar is still and brings the floor down to it
        assert!(push(&mut d, 500.0));
        assert!((d.threshold() - 5e3).abs() < 1e-6 * 5e3, "{}", d.threshold());
        // and after it the bar holds again through the next swing
        for _ in 0..40 {
            assert!(!push(&mut d, 1e7));
        }
        assert!((d.threshold() - 5e3).abs() < 1e-6 * 5e3, "{}", d.threshold());
    }

    #[test]
    fn shoe_separates_stance_from_swing() {
        let cfg = ClassicalConfig::default();
        let mut d = WindowDetector::new(DetectorKind::Shoe, &cfg, 9.80665);
        let mut still = 0;
        for _ in 0..20 {
            if d.push_vectors(&Vector3::new(0.1, -0.1, 0.05), &Vector3::new(0.0, 0.001, 1.0), 0.01) {
                still += 1;
            }
        }
        assert!(still >= 10);
        let moving = (0..20)
            .filter(|_| d.push_vectors(&Vector3::new(200.0, 30.0, 5.0), &Vector3::new(1.5, 0.2, 2.0), 0.01))
            .count();
        assert_eq!(moving, 0);
    }
}
