//! Smoother tests: equivalence with the textbook RTS recursion, and a stride
//! whose truth is known.

use super::*;
use crate::kalman::{Cov15, Eskf, EskfConfig, idx};
use nalgebra::Matrix3;

const G: f64 = 9.80665;

fn output(k: u64, f: &Eskf, still: bool) -> Output {
    Output {
        index: k,
        time_s: k as f64 * 0.01,
        position_m: f.p,
        velocity_mps: f.v,
        attitude: f.q,
        still,
        silly_still: still,
        ..Output::default()
    }
}

/// The error-state difference `a ⊖ b` of the filter's nominal states (all 15).
fn diff(a: &Nominal, b: &Nominal) -> SVector<f64, 15> {
    let mut d = SVector::<f64, 15>::zeros();
    d.fixed_rows_mut::<3>(idx::P).copy_from(&(a.p - b.p));
    d.fixed_rows_mut::<3>(idx::V).copy_from(&(a.v - b.v));
    d.fixed_rows_mut::<3>(idx::TH).copy_from(&(a.q * b.q.inverse()).scaled_axis());
    d.fixed_rows_mut::<3>(idx::BA).copy_from(&(a.b_a - b.b_a));
    d.fixed_rows_mut::<3>(idx::BG).copy_from(&(a.b_g - b.b_g));
    d
}

#[derive(Clone, Copy)]
struct Nominal {
    p: Vector3<f64>,
    v: Vector3<f64>,
    q: UnitQuaternion<f64>,
    b_a: Vector3<f64>,
    b_g: Vector3<f64>,
}

fn nominal(f: &Eskf) -> Nominal {
    Nominal { p: f.p, v: f.v, q: f.q, b_a: f.b_a, b_g: f.b_g }
}

/// Dense `F = I + A dt` of a transition.
fn dense(t: &Transition) -> Cov15 {
    let mut f = Cov15::identity();
    f.fixed_view_mut::<3, 3>(idx::P, idx::V).copy_from(&(Matrix3::identity() * t.dt));
    f.fixed_view_mut::<3, 3>(idx::V, idx::TH).copy_from(&t.f_v_th);
    f.fixed_view_mut::<3, 3>(idx::V, idx::BA).copy_from(&t.f_r);
    f.fixed_view_mut::<3, 3>(idx::TH, idx::BG).copy_from(&t.f_r);
    f
}

/// One sample of a rocking, accelerating motion, or still (`None`).
fn motion(k: usize, moving: bool) -> (Vector3<f64>, Vector3<f64>) {
    if !moving {
        return (Vector3::new(0.02, -0.01, G), Vector3::new(0.001, -0.002, 0.0005));
    }
    let s = (k as f64 * 0.21).sin();
    (Vector3::new(3.0 * s, 1.0 - s, G + 2.0 * s), Vector3::new(0.4 * s, 1.5 * s, -0.3 * s))
}

#[test]
fn backward_pass_equals_the_rts_recursion() {
    // the body-axis ZARU, and the navigation-frame one whose vertical rows wait
    // 0.195 s and are then applied as their mean (rows on the bias block)
    for quiet in [0.0, 0.195] {
        backward_pass_equals_the_rts_recursion_with(quiet);
    }
}

fn backward_pass_equals_the_rts_recursion_with(zaru_yaw_quiet_s: f64) {
    let cfg = EskfConfig { zaru_sigma: 0.01, zaru_yaw_quiet_s, ..EskfConfig::default() };
    let q0 = UnitQuaternion::from_euler_angles(0.05, -0.03, 0.4);
    let mut f = Eskf::new(cfg, q0, G);
    f.record_steps(true);
    let mut sm = Smoother::new(SmootherConfig { enabled: true, still_samples: 3, max_samples: 1000 });
    // per sample: nominal and covariance before and after the updates, transition
    let mut prior = vec![];
    let mut post = vec![];
    let mut p_prior = vec![];
    let mut p_post = vec![];
    let mut trans = vec![];
    let mut outs = vec![];
    let still_until = 40;
    let moving_until = 100;
    for k in 0..103 {
        let moving = (still_until..moving_until).contains(&k);
        let (fb, w) = motion(k, moving);
        f.predict(&fb, &w, 0.01);
        prior.push(nominal(&f));
        p_prior.push(f.covariance());
        if !moving {
            f.heading(0.41);
            f.zupt();
            f.zaru(&w);
        }
        f.inject();
        post.push(nominal(&f));
        p_post.push(f.covariance());
        let log = f.step_log().unwrap();
        trans.push(log.transition);
        // heading, 3 ZUPT, 3 ZARU; with the quiet rule the vertical ZARU row is
        // held over the first 19 samples of a still period and its mean added once
        let quiet = match k {
            _ if zaru_yaw_quiet_s == 0.0 => 7,
            0..19 | 100.. => 6,
            19 => 8,
            _ => 7,
        };
        assert_eq!(log.updates.len(), if moving { 0 } else { quiet }, "sample {k}");
        let o = output(k as u64, &f, !moving);
        outs.push(o);
        sm.push(&o, &f.packed_covariance(), log);
    }
    let smoothed: Vec<Output> = std::iter::from_fn(|| sm.pop()).collect();
    assert_eq!(smoothed.len(), outs.len(), "one smoothed output per sample");
    assert_eq!(sm.stats().strides, 1);
    // the reference: e_n = 0 at the trigger (the third still sample),
    // e_k = C_k (e_{k+1} + d_{k+1}) with C_k = P_k|k F_{k+1}ᵀ P_{k+1|k}⁻¹
    let n = moving_until + 2;
    let anchor = still_until - 1;
    let mut e = SVector::<f64, 15>::zeros();
    let mut checked = 0;
    for k in (anchor + 1..n).rev() {
        let fk = dense(&trans[k + 1]);
        let inv = p_prior[k + 1].try_inverse().unwrap();
        let c = p_post[k] * fk.transpose() * inv;
        let d = diff(&post[k + 1], &prior[k + 1]);
        e = c * (e + d);
        let s = &smoothed[k];
        let got_p = s.position_m - outs[k].position_m;
        let got_v = s.velocity_mps - outs[k].velocity_mps;
        let got_th = (s.attitude * outs[k].attitude.inverse()).scaled_axis();
        let want_p: Vector3<f64> = e.fixed_rows::<3>(idx::P).into_owned();
        let want_v: Vector3<f64> = e.fixed_rows::<3>(idx::V).into_owned();
        let want_th: Vector3<f64> = e.fixed_rows::<3>(idx::TH).into_owned();
        let tol = 1e-7 * (1.0 + want_p.norm() + want_v.norm());
        assert!((got_p - want_p).norm() < tol, "k {k}: position {got_p:?} vs {want_p:?}");
        assert!((got_v - want_v).norm() < tol, "k {k}: velocity {got_v:?} vs {want_v:?}");
        assert!((got_th - want_th).norm() < 1e-9, "k {k}: attitude {got_th:?} vs {want_th:?}");
        checked += 1;
    }
    assert_eq!(checked, n - anchor - 1);
    // the correction is not trivially zero inside the stride
    let mid = (still_until + moving_until) / 2;
    assert!((smoothed[mid].position_m - outs[mid].position_m).norm() > 1e-4);
    // outside the stride the outputs pass through
    for k in (0..=anchor).chain(n..outs.len()) {
        assert_eq!(smoothed[k], outs[k], "sample {k}");
    }
}

/// Level unit, still 1 s, pushed 1 m along x (raised-cosine velocity over 1 s),
/// still 1 s, with an accelerometer error during the push only (vibration, say):
/// the causal velocity drifts through the push, the zero-velocity update at its
/// end reveals the drift, and the smoother spreads the correction back.
#[test]
fn a_stride_with_an_unknown_bias_is_corrected_backwards() {
    let rate = 100.0;
    let dt = 1.0 / rate;
    let bias = Vector3::new(0.2, -0.1, 0.0);
    let mut f = Eskf::new(EskfConfig::default(), UnitQuaternion::identity(), G);
    f.record_steps(true);
    let mut sm = Smoother::new(SmootherConfig { enabled: true, still_samples: 1, max_samples: 1000 });
    let mut truth = vec![];
    let mut outs = vec![];
    for k in 0..300usize {
        let t = k as f64 * dt;
        let (a, p) = if (1.0..2.0).contains(&t) {
            let u = t - 1.0;
            let w = std::f64::consts::TAU;
            // v = 1 − cos(2πu), p = u − sin(2πu)/2π, a = 2π sin(2πu)
            (w * (w * u).sin(), u - (w * u).sin() / w)
        } else {
            (0.0, if t < 1.0 { 0.0 } else { 1.0 })
        };
        let still = !(1.0..2.0).contains(&t);
        let err = if still { Vector3::zeros() } else { bias };
        f.predict(&(Vector3::new(a, 0.0, G) + err), &Vector3::zeros(), dt);
        if still {
            f.zupt();
        }
        f.inject();
        let o = output(k as u64, &f, still);
        outs.push(o);
        truth.push(Vector3::new(p, 0.0, 0.0));
        sm.push(&o, &f.packed_covariance(), f.step_log().unwrap());
    }
    sm.finish();
    let smoothed: Vec<Output> = std::iter::from_fn(|| sm.pop()).collect();
    assert_eq!(smoothed.len(), outs.len());
    let rms = |o: &[Output]| {
        let s: f64 = (100..200).map(|k| (o[k].position_m - truth[k]).norm_squared()).sum();
        (s / 100.0).sqrt()
    };
    let (causal, smooth) = (rms(&outs), rms(&smoothed));
    assert!(causal > 0.02, "the bias should make the causal stride drift: {causal}");
    assert!(smooth < 0.25 * causal, "smoothed {smooth} vs causal {causal}");
    // the stride's end is where the causal filter is: no jump at the junction
    assert_eq!(smoothed[200].position_m, outs[200].position_m);
}

#[test]
fn memory_is_bounded_and_every_sample_comes_out_once() {
    let mut f = Eskf::new(EskfConfig::default(), UnitQuaternion::identity(), G);
    f.record_steps(true);
    let max = 50;
    let mut sm = Smoother::new(SmootherConfig { enabled: true, still_samples: 2, max_samples: max });
    let mut n_out = 0;
    let mut indices = vec![];
    for k in 0..1000usize {
        // still 20, moving 130 (longer than the buffer), repeated
        let moving = k % 150 >= 20;
        let (fb, w) = motion(k, moving);
        f.predict(&fb, &w, 0.01);
        if !moving {
            f.zupt();
        }
        f.inject();
        sm.push(&output(k as u64, &f, !moving), &f.packed_covariance(), f.step_log().unwrap());
        assert!(sm.held() <= max as usize);
        while let Some(o) = sm.pop() {
            indices.push(o.index);
            n_out += 1;
        }
    }
    sm.finish();
    while let Some(o) = sm.pop() {
        indices.push(o.index);
        n_out += 1;
    }
    assert_eq!(n_out, 1000);
    assert!(indices.windows(2).all(|w| w[1] == w[0] + 1));
    let s = sm.stats();
    assert!(s.overflows >= 6, "{s:?}");
    assert!(s.strides >= 6, "{s:?}");
}

/// A full buffer whose moving period contains a short still run (fewer than
/// `still_samples`: it does not close the span) is smoothed up to that still
/// sample, which anchors what stays held: from there on the output is exactly
/// that of a smoother started at that sample.
#[test]
fn a_full_buffer_is_smoothed_up_to_its_last_still_sample() {
    let mut f = Eskf::new(EskfConfig::default(), UnitQuaternion::identity(), G);
    f.record_steps(true);
    let cfg = SmootherConfig { enabled: true, still_samples: 4, max_samples: 60 };
    let mut whole = Smoother::new(cfg);
    let mut from_anchor = Smoother::new(cfg);
    // still 0..20, moving 20..35, still 35..38, moving 38..90, still 90..200
    let moving = |k: usize| (20..35).contains(&k) || (38..90).contains(&k);
    let anchor = 37;
    let mut causal = vec![];
    for k in 0..200usize {
        let (fb, w) = motion(k, moving(k));
        f.predict(&fb, &w, 0.01);
        if !moving(k) {
            f.zupt();
        }
        f.inject();
        let o = output(k as u64, &f, !moving(k));
        causal.push(o);
        let (cov, log) = (f.packed_covariance(), f.step_log().unwrap());
        whole.push(&o, &cov, log);
        if k >= anchor {
            from_anchor.push(&o, &cov, log);
        }
        assert!(whole.held() <= 60);
    }
    whole.finish();
    from_anchor.finish();
    let a: Vec<Output> = std::iter::from_fn(|| whole.pop()).collect();
    let b: Vec<Output> = std::iter::from_fn(|| from_anchor.pop()).collect();
    assert_eq!(a.len(), 200);
    assert!(a.iter().enumerate().all(|(k, o)| o.index == k as u64));
    let s = whole.stats();
    assert_eq!(s.overflows, 1, "{s:?}");
    assert_eq!(s.strides, 2, "{s:?}");
    // the first moving period was smoothed (not emitted as it was)
    assert!((20..35).any(|k| (a[k].position_m - causal[k].position_m).norm() > 1e-6));
    // the anchor keeps its filtered state; after it, the same as a fresh start there
    assert_eq!(a[anchor], causal[anchor]);
    assert_eq!(&a[anchor..], &b[..]);
}
