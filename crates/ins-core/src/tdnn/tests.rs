//! Unit tests: the optimised forward pass against the plain `f64` reference, both
//! kernel variants, and the scorer's resampling.

use super::*;
use crate::config::KalmanConstants;
use crate::motion::{NetworkDetector, ScoreModel};
use crate::types::Sample;
use nalgebra::{DMatrix, DVector, Vector3};
use std::sync::Arc;

/// Small deterministic generator (xorshift), values in −1..1.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn vec(&mut self, n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|_| self.next() * scale).collect()
    }
}

fn spec(
    rng: &mut Rng,
    channels: &[Channel],
    delays: Vec<usize>,
    h: usize,
    k: usize,
    f1: Transfer,
    f2: Transfer,
) -> TdnnSpec {
    let c = channels.len();
    let cols = delays.len() * c;
    TdnnSpec {
        name: "test".into(),
        channels: channels.to_vec(),
        sample_rate_hz: 86.0,
        input_keep: (0..c).collect(),
        input_map: Some(MapMinMax::new(vec![-3.0; c], vec![3.0; c])),
        iw: DMatrix::from_row_slice(h, cols, &rng.vec(h * cols, 0.3)),
        input_delays: delays,
        b1: DVector::from_vec(rng.vec(h, 0.5)),
        hidden_transfer: f1,
        lw: DMatrix::from_row_slice(k, h, &rng.vec(k * h, 0.8)),
        b2: DVector::from_vec(rng.vec(k, 0.2)),
        output_transfer: f2,
        output_map: None,
        output_constants: None,
        feedback: None,
        score_output: None,
    }
}

fn compare(spec: TdnnSpec, n: usize, tol: f64) {
    let mut rng = Rng(99);
    let c = spec.channels.len();
    let x = rng.vec(n * c, 2.5);
    let want = spec.reference_forward(&x);
    // both kernels × the direct window and the fast FIR split; the batch also
    // over a length that ends mid-pair and mid-block
    for (portable, ffa, fft) in (0..8).map(|i| (i & 1 == 1, i & 2 == 2, i & 4 == 4)) {
        let mut m = TdnnModel::new(spec.clone()).unwrap().with_ffa(ffa).with_fft(fft);
        if portable {
            m = m.with_portable_kernel();
        }
        let m = Arc::new(m);
        let mut st = m.state();
        let got: Vec<f64> = x.chunks_exact(c).flat_map(|s| st.push(s).to_vec()).collect();
        let mut batch = vec![0.0; want.len()];
        m.predict_batch(&x, &mut batch).unwrap();
        let odd = (n - 1) / 2 * 2 + 1;
        let k = want.len() / n;
        let mut part = vec![0.0; odd * k];
        m.predict_batch(&x[..odd * c], &mut part).unwrap();
        let how = format!("portable={portable} ffa={ffa} fft={fft}");
        for (i, ((g, b), w)) in got.iter().zip(&batch).zip(&want).enumerate() {
            assert!((g - w).abs() < tol, "{how} stream [{i}] {g} vs {w}");
            assert!((b - w).abs() < tol, "{how} batch [{i}] {b} vs {w}");
        }
        for (i, (p, w)) in part.iter().zip(&want).enumerate() {
            assert!((p - w).abs() < tol, "{how} odd batch [{i}] {p} vs {w}");
        }
    }
}

#[test]
fn thesis_shape_matches_reference_both_kernels() {
    let mut rng = Rng(1);
    let s = spec(&mut rng, &Channel::THESIS, (0..=40).collect(), 15, 1, Transfer::Tansig, Transfer::Purelin);
    compare(s, 1500, 1e-5);
}

#[test]
fn fft_batch_falls_back_on_outliers_and_keeps_nan_local() {
    // a NaN and an outlier (preprocessed ~33, past fft::INPUT_LIMIT) in
    // different rounds: the batch equals the stream, NaN exactly where the
    // window holds the NaN (the stream's fast FIR split may carry it one
    // sample longer through its pair sums)
    let mut rng = Rng(7);
    let s = spec(&mut rng, &Channel::THESIS, (0..=40).collect(), 15, 1, Transfer::Tansig, Transfer::Purelin);
    let m = Arc::new(TdnnModel::new(s).unwrap().with_fft(true));
    let mut x = Rng(8).vec(1500 * 6, 2.5);
    x[700 * 6 + 2] = f64::NAN;
    x[1100 * 6] = 100.0;
    let mut st = m.state();
    let want: Vec<f64> = x.chunks_exact(6).map(|s| st.push(s)[0]).collect();
    let mut got = vec![0.0; 1500];
    m.predict_batch(&x, &mut got).unwrap();
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g.is_nan(), (700..741).contains(&i), "[{i}] {g}");
        assert!(g.is_nan() || w.is_nan() && i == 741 || (g - w).abs() < 1e-5, "[{i}] {g} vs {w}");
    }
}

#[test]
fn every_transfer_function_and_odd_sizes() {
    let mut rng = Rng(2);
    for (f1, f2) in [
        (Transfer::Logsig, Transfer::Tansig),
        (Transfer::Purelin, Transfer::Logsig),
        (Transfer::Tansig, Transfer::Softmax),
    ] {
        let s = spec(&mut rng, &Channel::ALL[..7], vec![0, 3, 5, 11], 9, 3, f1, f2);
        compare(s, 700, 1e-5);
    }
    // delays without 0, a single hidden neuron
    let s = spec(&mut rng, &[Channel::AccNorm], vec![2, 4], 1, 1, Transfer::Tansig, Transfer::Purelin);
    compare(s, 50, 1e-5);
}

#[test]
fn hardlims_hidden_layer() {
    // weights on a coarse grid and inputs that keep every pre-activation away
    // from 0, so f32 rounding cannot flip a sign
    let mut s = spec(
        &mut Rng(3),
        &[Channel::GyrX, Channel::GyrY],
        vec![0, 1],
        3,
        1,
        Transfer::Hardlims,
        Transfer::Purelin,
    );
    s.input_map = None;
    s.iw = DMatrix::from_row_slice(3, 4, &[1.0, 0.0, 0.5, 0.0, 0.0, -1.0, 0.0, 0.25, 1.0, 1.0, -1.0, -1.0]);
    s.b1 = DVector::from_vec(vec![0.125, 0.0625, -0.03125]);
    let m = Arc::new(TdnnModel::new(s.clone()).unwrap());
    let x: Vec<f64> =
        (0..40).map(|i| [1.0, -2.0, 3.0, 0.5][i % 4] * if i % 7 < 3 { 1.0 } else { -1.0 }).collect();
    let want = s.reference_forward(&x);
    let mut st = m.state();
    let got: Vec<f64> = x.chunks_exact(2).map(|v| st.push(v)[0]).collect();
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-6, "{g} vs {w}");
    }
}

#[test]
fn feedback_and_constant_rows_match_reference() {
    let mut rng = Rng(4);
    let mut s = spec(&mut rng, &Channel::THESIS, (0..=5).collect(), 6, 2, Transfer::Tansig, Transfer::Tansig);
    s.output_constants = Some(ConstantRows { keep: vec![0, 2], values: vec![0.0, -0.75, 0.0] });
    s.output_map = Some(MapMinMax::new(vec![0.0, -2.0], vec![1.0, 2.0]));
    s.feedback = Some(Feedback {
        delays: vec![1, 3],
        weights: DMatrix::from_row_slice(6, 6, &rng.vec(36, 0.5)),
        map: Some(MapMinMax::new(vec![-1.0; 3], vec![2.0; 3])),
    });
    compare(s, 300, 1e-5);
}

#[test]
fn linear_output_layer_absorbs_the_output_mapminmax() {
    // purelin output with a mapminmax: folded into LW and b2 at load time
    let mut rng = Rng(11);
    let mut s =
        spec(&mut rng, &Channel::THESIS, (0..=40).collect(), 15, 2, Transfer::Tansig, Transfer::Purelin);
    s.output_map = Some(MapMinMax::new(vec![-1.0, 0.5], vec![1.0, 4.0]));
    assert!(TdnnModel::new(s.clone()).unwrap().out_map.is_none());
    compare(s.clone(), 400, 1e-5);
    // with output feedback, whose own mapminmax reads the outputs after the reverse map
    s.feedback = Some(Feedback {
        delays: vec![1, 2],
        weights: DMatrix::from_row_slice(15, 4, &rng.vec(60, 0.3)),
        map: Some(MapMinMax::new(vec![-1.0; 2], vec![2.0; 2])),
    });
    compare(s.clone(), 300, 1e-5);
    // a non-linear output layer keeps the map as a step of its own
    s.output_transfer = Transfer::Tansig;
    assert!(TdnnModel::new(s).unwrap().out_map.is_some());
}

#[test]
fn removeconstantrows_on_inputs() {
    let mut rng = Rng(5);
    let mut s =
        spec(&mut rng, &Channel::THESIS, (0..=10).collect(), 4, 1, Transfer::Tansig, Transfer::Purelin);
    s.input_keep = vec![0, 2, 5];
    s.input_map = Some(MapMinMax::new(vec![-1.0, 0.0, 2.0], vec![1.0, 0.0, 4.0])); // row 1: xmax == xmin, gain 1
    s.iw = DMatrix::from_row_slice(4, 33, &rng.vec(4 * 33, 0.3));
    compare(s, 200, 1e-5);
}

#[test]
fn mapminmax_matches_matlab_formula() {
    let m = MapMinMax { xmin: vec![2.0, 5.0], xmax: vec![6.0, 5.0], ymin: -1.0, ymax: 1.0 };
    assert_eq!(m.apply(0, 2.0), -1.0);
    assert_eq!(m.apply(0, 6.0), 1.0);
    assert_eq!(m.apply(0, 4.0), 0.0);
    assert_eq!(m.apply(1, 7.0), 1.0, "xmax == xmin: gain 1, y = x − xmin + ymin");
    assert_eq!(m.reverse(0, m.apply(0, 3.3)), 3.3);
    let fit = MapMinMax::fit([[1.0, f64::NAN, -2.0].as_slice(), [4.0, 4.0].as_slice()]);
    assert_eq!((fit.xmin, fit.xmax), (vec![-2.0, 4.0], vec![1.0, 4.0]));
}

fn sample(t: f64, gx: f64) -> Sample {
    Sample {
        time_s: t,
        gyr_dps: Vector3::new(gx, 0.5 * gx, -gx),
        acc_g: Vector3::new(0.0, 0.1 * gx, 1.0),
        ..Default::default()
    }
}

fn thesis_model() -> Arc<TdnnModel> {
    let mut rng = Rng(6);
    Arc::new(
        TdnnModel::new(spec(
            &mut rng,
            &Channel::THESIS,
            (0..=40).collect(),
            15,
            1,
            Transfer::Tansig,
            Transfer::Purelin,
        ))
        .unwrap(),
    )
}

/// A signal evaluated at time t.
fn sig(t: f64) -> f64 {
    (7.0 * t).sin() * 2.0 + (1.3 * t).cos()
}

#[test]
fn scorer_at_model_rate_equals_state() {
    let m = thesis_model();
    let mut sc = TdnnScorer::new(Arc::clone(&m));
    let mut st = m.state();
    for i in 0..300 {
        let s = sample(10.0 + i as f64 / 86.0, sig(i as f64 / 86.0));
        let x: Vec<f64> = m.channels().iter().map(|c| c.extract(&s)).collect();
        let want = st.push(&x)[0];
        let got = sc.push_sample(&s);
        assert!((got - want).abs() < 1e-9, "sample {i}: {got} vs {want}");
    }
    assert_eq!(sc.ticks(), 300);
}

#[test]
fn scorer_resamples_faster_input_and_holds_the_output() {
    let m = thesis_model();
    // 172 Hz: every other input sample falls exactly on a model tick
    let mut sc = TdnnScorer::new(Arc::clone(&m));
    let mut st = m.state();
    for i in 0..400 {
        let t = i as f64 / 172.0;
        let got = sc.push_sample(&sample(t, sig(t)));
        if i % 2 == 0 {
            let s = sample(t, sig(t));
            let x: Vec<f64> = m.channels().iter().map(|c| c.extract(&s)).collect();
            let want = st.push(&x)[0];
            assert!((got - want).abs() < 1e-6, "tick {i}: {got} vs {want}");
        } else {
            assert_eq!(got, st.last()[0], "held between ticks");
        }
    }
    assert_eq!(sc.ticks(), 200);
    // 400 Hz and 200 Hz: one tick per 1/86 s
    for rate in [200.0, 400.0] {
        let mut sc = TdnnScorer::new(Arc::clone(&m));
        let n = (rate * 3.0) as usize;
        for i in 0..n {
            let t = i as f64 / rate;
            sc.push_sample(&sample(t, sig(t)));
        }
        let last_t = (n - 1) as f64 / rate;
        assert_eq!(sc.ticks(), (last_t * 86.0).floor() as u64 + 1, "{rate} Hz");
    }
}

#[test]
fn scorer_interpolates_linearly_between_samples() {
    // a linear signal sampled at 200 Hz resamples exactly to its 86 Hz values
    let m = thesis_model();
    let mut sc = TdnnScorer::new(Arc::clone(&m));
    let mut st = m.state();
    let lin = |t: f64| 3.0 * t - 1.0;
    let mut next_tick = 0u64;
    for i in 0..600 {
        let t = i as f64 / 200.0;
        let got = sc.push_sample(&sample(t, lin(t)));
        while next_tick as f64 / 86.0 <= t + 1e-12 {
            let tt = next_tick as f64 / 86.0;
            let s = sample(tt, lin(tt));
            let x: Vec<f64> = m.channels().iter().map(|c| c.extract(&s)).collect();
            st.push(&x);
            next_tick += 1;
        }
        assert!((got - st.last()[0]).abs() < 1e-5, "sample {i}");
    }
}

#[test]
fn scorer_bounds_work_after_a_gap_and_handles_odd_times() {
    let m = thesis_model();
    let mut sc = TdnnScorer::new(Arc::clone(&m));
    sc.push_sample(&sample(0.0, 1.0));
    sc.push_sample(&sample(3600.0, 1.0)); // an hour later: only a window's worth of ticks
    assert!(sc.ticks() > 3600 * 86);
    let before = sc.score();
    assert_eq!(sc.push_sample(&sample(f64::NAN, 5.0)), before, "non-finite time ignored");
    sc.push_sample(&sample(100.0, 1.0)); // time going back restarts the grid
    assert_eq!(sc.ticks(), 1);
    sc.reset();
    assert_eq!(sc.ticks(), 0);
    let direct = TdnnScorer::for_rate(Arc::clone(&m), 86.5);
    assert!(!direct.resamples());
    assert!(TdnnScorer::for_rate(m, 200.0).resamples());
}

#[test]
fn scorer_drives_the_network_detector() {
    let m = thesis_model();
    let sc: Box<dyn ScoreModel> = Box::new(TdnnScorer::new(m));
    let mut det = NetworkDetector::new(sc, KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 }, -0.99);
    use crate::motion::MotionDetector;
    let d = det.push(&sample(0.0, 0.0));
    assert!(d.raw.is_some_and(f64::is_finite));
}

#[test]
fn classifier_score_is_two_p_minus_one() {
    let mut rng = Rng(7);
    let s = spec(&mut rng, &Channel::THESIS, vec![0, 1], 3, 2, Transfer::Tansig, Transfer::Softmax);
    let m = Arc::new(TdnnModel::new(s).unwrap());
    let mut sc = TdnnScorer::without_resampling(Arc::clone(&m));
    let score = sc.push_sample(&sample(0.0, 1.0));
    let p = sc.state().last()[1];
    assert!((score - (2.0 * p - 1.0)).abs() < 1e-15);
}

#[test]
fn push_does_not_depend_on_ring_position() {
    // the doubled ring: the same window gives the same output wherever it sits
    let m = Arc::new(Arc::unwrap_or_clone(thesis_model()).with_ffa(false));
    let mut st = m.state();
    let x = [1.0, -2.0, 0.5, 0.1, 0.2, 0.9];
    let first = st.push(&x)[0];
    for _ in 0..200 {
        assert_eq!(st.push(&x)[0], first);
    }
    // the fast FIR split sums even and odd samples differently: bit-identical
    // within a parity, equal to f32 rounding across
    let m = Arc::new(Arc::unwrap_or_clone(thesis_model()).with_ffa(true));
    let mut st = m.state();
    let even = st.push(&x)[0];
    let odd = st.push(&x)[0];
    assert!((even - first).abs() < 1e-6 && (odd - first).abs() < 1e-6, "{even} {odd} vs {first}");
    for _ in 0..100 {
        assert_eq!(st.push(&x)[0], even);
        assert_eq!(st.push(&x)[0], odd);
    }
}

#[test]
fn thesis_model_runs_the_fast_fir_split_and_fft_batch_by_default() {
    // 41 taps × 6 channels: 23.5 chunks per sample on average instead of 31
    let m = thesis_model();
    assert!(m.use_ffa);
    assert_eq!((m.ffa.taps0, m.ffa.taps1), (21, 20));
    // and the batch runs the FFT path: n = 256, two blocks of 216 per round
    let f = m.fft.as_ref().unwrap();
    assert_eq!((f.n, f.valid), (256, 216));
    // a short window pays for neither
    let mut rng = Rng(8);
    let s = spec(&mut rng, &Channel::THESIS, vec![0, 1, 2], 4, 1, Transfer::Tansig, Transfer::Purelin);
    let short = TdnnModel::new(s).unwrap();
    assert!(!short.use_ffa && short.fft.is_none());
}

#[test]
fn reset_restarts_the_fast_fir_phase() {
    // after a reset mid-pair, the stream equals a fresh one
    let m = thesis_model();
    let mut rng = Rng(9);
    let x = rng.vec(60 * 6, 2.0);
    let mut a = m.state();
    for s in x.chunks_exact(6).take(7) {
        a.push(s);
    }
    a.reset();
    let mut b = m.state();
    for s in x.chunks_exact(6) {
        assert_eq!(a.push(s)[0], b.push(s)[0]);
    }
}
