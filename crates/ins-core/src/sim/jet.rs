//! Second-order forward-mode differentiation: a [`Jet`] carries a value and its
//! first and second time derivatives, so every trajectory is written once, as a
//! formula, and its velocity and acceleration follow exactly (no finite
//! differences, no inconsistency between position and acceleration).

use std::ops::{Add, Mul, Neg, Sub};

/// `f(t)`, `f'(t)`, `f''(t)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jet {
    /// Value.
    pub v: f64,
    /// First derivative.
    pub d: f64,
    /// Second derivative.
    pub dd: f64,
}

impl Jet {
    /// A constant.
    #[inline]
    pub const fn c(v: f64) -> Jet {
        Jet { v, d: 0.0, dd: 0.0 }
    }

    /// The affine variable `(t − t0) / span`, i.e. normalised time in a segment.
    #[inline]
    pub fn normalised(t: f64, t0: f64, span: f64) -> Jet {
        Jet { v: (t - t0) / span, d: 1.0 / span, dd: 0.0 }
    }

    /// Sine.
    #[inline]
    pub fn sin(self) -> Jet {
        let (s, c) = self.v.sin_cos();
        Jet { v: s, d: c * self.d, dd: -s * self.d * self.d + c * self.dd }
    }

    /// Cosine.
    #[inline]
    pub fn cos(self) -> Jet {
        let (s, c) = self.v.sin_cos();
        Jet { v: c, d: -s * self.d, dd: -c * self.d * self.d - s * self.dd }
    }

    /// Integer power.
    #[inline]
    pub fn powi(self, n: i32) -> Jet {
        match n {
            0 => Jet::c(1.0),
            1 => self,
            _ => {
                let nf = f64::from(n);
                let p2 = self.v.powi(n - 2);
                let p1 = p2 * self.v;
                Jet {
                    v: p1 * self.v,
                    d: nf * p1 * self.d,
                    dd: nf * (nf - 1.0) * p2 * self.d * self.d + nf * p1 * self.dd,
                }
            }
        }
    }
}

impl Add for Jet {
    type Output = Jet;
    #[inline]
    fn add(self, o: Jet) -> Jet {
        Jet { v: self.v + o.v, d: self.d + o.d, dd: self.dd + o.dd }
    }
}

impl Sub for Jet {
    type Output = Jet;
    #[inline]
    fn sub(self, o: Jet) -> Jet {
        Jet { v: self.v - o.v, d: self.d - o.d, dd: self.dd - o.dd }
    }
}

impl Neg for Jet {
    type Output = Jet;
    #[inline]
    fn neg(self) -> Jet {
        Jet { v: -self.v, d: -self.d, dd: -self.dd }
    }
}

impl Mul for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, o: Jet) -> Jet {
        Jet {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
            dd: self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd,
        }
    }
}

impl Mul<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, k: f64) -> Jet {
        Jet { v: self.v * k, d: self.d * k, dd: self.dd * k }
    }
}

impl Add<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn add(self, k: f64) -> Jet {
        Jet { v: self.v + k, ..self }
    }
}

/// Minimum-jerk ramp `10x³ − 15x⁴ + 6x⁵` on [0, 1] (0 → 1 with zero velocity and
/// acceleration at both ends); clamped outside.
pub fn min_jerk(x: Jet) -> Jet {
    if x.v <= 0.0 {
        return Jet::c(0.0);
    }
    if x.v >= 1.0 {
        return Jet::c(1.0);
    }
    x.powi(3) * 10.0 - x.powi(4) * 15.0 + x.powi(5) * 6.0
}

/// Integral of [`min_jerk`] from 0 to `x`: `2.5x⁴ − 3x⁵ + x⁶` (0.5 at x = 1).
pub fn min_jerk_integral(x: Jet) -> Jet {
    if x.v <= 0.0 {
        return Jet::c(0.0);
    }
    if x.v >= 1.0 {
        return Jet { v: 0.5 + (x.v - 1.0), d: x.d, dd: x.dd };
    }
    x.powi(4) * 2.5 - x.powi(5) * 3.0 + x.powi(6)
}

/// Envelope on τ ∈ [0, 1]: rises from 0 to 1 over the first `r` with a
/// minimum-jerk ramp, stays 1, and falls back over the last `r` (r ≤ 0.5). Zero
/// with zero first and second derivatives at both ends.
pub fn envelope(tau: Jet, r: f64) -> Jet {
    if tau.v < 0.5 { min_jerk(tau * (1.0 / r)) } else { min_jerk((Jet::c(1.0) - tau) * (1.0 / r)) }
}

/// Progress along a path on τ ∈ [0, 1]: the integral of [`envelope`], normalised
/// to end at 1, i.e. ramp up to a cruise speed, cruise, ramp down.
pub fn progress(tau: Jet, r: f64) -> Jet {
    let total = 1.0 - r;
    let p = if tau.v <= r {
        min_jerk_integral(tau * (1.0 / r)) * r
    } else if tau.v < 1.0 - r {
        tau + (-0.5 * r)
    } else {
        Jet::c(total) - min_jerk_integral((Jet::c(1.0) - tau) * (1.0 / r)) * r
    };
    p * (1.0 / total)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of `f` agree with the jet's derivatives.
    fn check(f: impl Fn(Jet) -> Jet, t: f64) {
        let h = 2e-5;
        let at = |t: f64| f(Jet { v: t, d: 1.0, dd: 0.0 });
        let (m, z, p) = (at(t - h), at(t), at(t + h));
        let d = (p.v - m.v) / (2.0 * h);
        let dd = (p.v - 2.0 * z.v + m.v) / (h * h);
        assert!((d - z.d).abs() < 1e-6 * (1.0 + d.abs()), "d at {t}: {d} vs {}", z.d);
        assert!((dd - z.dd).abs() < 1e-3 * (1.0 + dd.abs()), "dd at {t}: {dd} vs {}", z.dd);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for &t in &[0.13, 0.37, 0.5, 0.71, 0.93] {
            check(|x| (x * 3.0).sin() * x.powi(3) + (x * x).cos(), t);
            check(min_jerk, t);
            check(|x| envelope(x, 0.3), t);
            check(|x| progress(x, 0.25), t);
            check(|x| progress(x, 0.5), t);
        }
    }

    #[test]
    fn ramps_end_flat() {
        let at = |f: &dyn Fn(Jet) -> Jet, t: f64| f(Jet { v: t, d: 1.0, dd: 0.0 });
        for r in [0.1, 0.5] {
            let p0 = at(&|x| progress(x, r), 0.0);
            let p1 = at(&|x| progress(x, r), 1.0);
            assert!(p0.v.abs() < 1e-12 && (p1.v - 1.0).abs() < 1e-12, "{p0:?} {p1:?}");
            assert!(p1.d.abs() < 1e-12 && p1.dd.abs() < 1e-12);
            let e = at(&|x| envelope(x, r), 1.0);
            assert!(e.v.abs() < 1e-12 && e.d.abs() < 1e-12 && e.dd.abs() < 1e-12);
            let mid = at(&|x| progress(x, r), 0.5);
            assert!((mid.v - 0.5).abs() < 1e-12);
        }
    }
}
