//! Tests of the detectors, the hand-over, the slow-gait gate and the look-ahead.

use super::*;
use crate::config::{DetectorConfig, KalmanConstants, LookaheadRule, Profile};
use nalgebra::Vector3;

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

#[test]
fn slow_gait_gate_confirms_stances_only_in_a_slow_gait() {
    let dt = 0.005;
    // off: every decision passes
    let mut off = SlowGaitGate::new(0.0, 2.0, 0.05, true);
    assert!(off.admit(true, true, true, 0.0, dt));
    let mut g = SlowGaitGate::new(0.8, 2.0, 0.05, false);
    // from the start the gait counts as slow: a still run is confirmed
    // after 0.05 s (10 samples), its first 9 samples count as motion
    let run: Vec<bool> = (0..20).map(|_| g.admit(true, true, true, 0.0, dt)).collect();
    assert_eq!(run.iter().filter(|s| !**s).count(), 9, "{run:?}");
    assert!(run[9..].iter().all(|s| *s));
    // a 5-sample blip in a slow swing is dropped whole
    assert!(!g.admit(false, false, true, 0.2, dt));
    assert!((0..5).all(|_| !g.admit(true, true, true, 0.2, dt)));
    assert!(!g.admit(false, false, true, 0.2, dt));
    // a normal swing (1.5 m/s) makes the gait fast: the next stance
    // counts from its first sample
    for _ in 0..100 {
        g.admit(false, false, true, 1.5, dt);
    }
    assert!(!g.slow());
    assert!(g.admit(true, true, true, 0.0, dt));
    // the decision holds for the whole run, even once the window passes
    for _ in 0..600 {
        assert!(g.admit(true, true, true, 0.0, dt));
    }
    assert!(g.slow());
    // 3 s below the speed: slow again; a hand (not a foot) is never gated
    assert!(!g.admit(false, false, true, 0.3, dt));
    assert!(g.admit(true, true, false, 0.0, dt));
    assert!(!g.admit(false, false, false, 0.3, dt));
    assert!(!g.admit(true, true, true, 0.0, dt));
    g.reset();
    assert!(g.slow());
}

#[test]
fn slow_gait_gate_takes_only_sillystatus_stills_in_a_slow_gait() {
    let dt = 0.005;
    let mut g = SlowGaitGate::new(1.0, 2.0, 0.0, true);
    // slow gait (from the start): the window detector's still alone is motion
    assert!(!g.admit(true, false, true, 0.2, dt));
    assert!(g.admit(true, true, true, 0.2, dt));
    // a hand is not gated
    assert!(g.admit(true, false, false, 0.2, dt));
    // after a fast swing the fallback's stills count again (a run)
    assert!(!g.admit(false, false, true, 3.0, dt));
    assert!(g.admit(true, false, true, 0.0, dt));
    // without the option (and no confirmation time) the gate is off
    let mut h = SlowGaitGate::new(1.0, 2.0, 0.0, false);
    assert!(!h.enabled());
    assert!(h.admit(true, false, true, 0.2, dt));
}

#[test]
fn sillystatus_needs_still_limit_consecutive_samples() {
    let cfg = DetectorConfig { profile: Profile::Handheld, ..Default::default() };
    let mut s = SillyStatus::new(&cfg);
    let g = v(0.0, 0.0, 1.0);
    let decisions: Vec<bool> = (0..6).map(|_| s.push_vectors(&v(0.5, -0.5, 0.1), &g)).collect();
    assert_eq!(decisions, [false, false, false, true, true, true]);
    // one sample out of range resets the count
    assert!(!s.push_vectors(&v(0.0, -2.5, 0.0), &g), "negative rate beyond the limit is motion");
    assert!(!s.push_vectors(&v(0.0, 0.0, 0.0), &v(0.0, 0.0, 1.02)));
    for _ in 0..3 {
        assert!(!s.push_vectors(&v(0.0, 0.0, 0.0), &g));
    }
    assert!(s.push_vectors(&v(0.0, 0.0, 0.0), &g));
}

#[test]
fn auto_profile_switches_on_foot_dynamics_once() {
    let mut s = SillyStatus::new(&DetectorConfig::default());
    assert!(!s.is_foot());
    let g = v(0.0, 0.0, 1.0);
    for _ in 0..10 {
        s.push_vectors(&v(5.0, 0.0, 0.0), &g);
    }
    assert!(!s.is_foot());
    s.push_vectors(&v(300.0, 0.0, 0.0), &g);
    assert_eq!(s.switched_to_foot_at(), Some(10));
    assert_eq!(s.thresholds().gyro_limit_dps, 20.0);
    let d: Vec<bool> = (0..4).map(|_| s.push_vectors(&v(5.0, 0.0, 0.0), &v(0.0, 0.0, 1.03))).collect();
    assert_eq!(d, [false, false, false, true]);
}

/// The hand-over's cues of one sample.
fn cues(statistic: f64, foot: bool, acc_norm_g: f64, gyr_norm_dps: f64, dt: f64) -> HandoverCues {
    HandoverCues { statistic, foot, acc_norm_g, gyr_norm_dps, dt }
}

/// Feed `(silly, window)` pairs at 100 Hz to a foot-mounted hand-over.
fn handover_run(h: &mut Handover, seq: &[(bool, bool)]) -> Vec<bool> {
    seq.iter().map(|&(s, w)| h.push(s, w, &cues(0.0, true, 1.0, 0.0, 0.01))).collect()
}

#[test]
fn handover_counts_the_window_detector_after_the_silence() {
    let mut h = Handover::new(0.05, 0.0);
    // SillyStatus still: still; then 5 samples of silence (0.05 s) with the
    // window detector still: it counts from the 5th on
    let d = handover_run(&mut h, &[(true, true), (false, true), (false, true), (false, true), (false, true)]);
    assert_eq!(d, [true, false, false, false, false]);
    assert!(!h.handed_over());
    assert_eq!(handover_run(&mut h, &[(false, true), (false, false), (false, true)]), [true, false, true]);
    // any SillyStatus still hands back
    assert_eq!(handover_run(&mut h, &[(true, true), (false, true)]), [true, false]);
    // never for a hand
    let mut hand = Handover::new(0.0, 0.0);
    assert!(!hand.push(false, true, &cues(0.0, false, 1.0, 0.0, 0.01)));
    assert!(hand.push(false, true, &cues(0.0, true, 1.0, 0.0, 0.01)));
    h.restart_clock();
    assert_eq!(h.quiet_s(), 0.0);
}

#[test]
fn handover_ignores_short_sillystatus_stills() {
    // stills shorter than 0.03 s (3 samples at 100 Hz) do not restart the clock
    let mut h = Handover::new(0.05, 0.03);
    let silent = [(false, false); 5];
    handover_run(&mut h, &silent);
    assert!(h.handed_over());
    // a 2-sample still: still itself, but the fallback stays in charge
    assert_eq!(handover_run(&mut h, &[(true, false), (true, false), (false, true)]), [true, true, true]);
    assert!(h.handed_over());
    // a 3-sample still counts: the window detector waits again
    assert_eq!(
        handover_run(&mut h, &[(true, false), (true, false), (true, false), (false, true)]),
        [true, true, true, false]
    );
    assert!(!h.handed_over());
    // with 0 every still sample counts
    let mut any = Handover::new(0.05, 0.0);
    handover_run(&mut any, &silent);
    assert_eq!(handover_run(&mut any, &[(true, false), (false, true)]), [true, false]);
}

#[test]
fn handover_run_latch_hands_over_at_a_running_impact() {
    // clock far away (10 s); the latch holds 0.05 s (5 samples at 100 Hz)
    let mut h = Handover::new(10.0, 0.0).with_run_latch(7.0, 0.05);
    let push = |h: &mut Handover, silly: bool, window: bool, acc_g: f64| {
        h.push(silly, window, &cues(0.0, true, acc_g, 0.0, 0.01))
    };
    // walking heel strikes below the limit: the window detector waits
    assert!(!push(&mut h, false, true, 6.9));
    assert!(!h.running());
    // a running impact: the window detector's still counts at once, for 0.05 s
    assert!(!push(&mut h, false, false, 7.5));
    assert!(h.running());
    let d: Vec<bool> = (0..6).map(|_| push(&mut h, false, true, 1.1)).collect();
    assert_eq!(d, [true, true, true, true, false, false]);
    assert!(!h.running());
    // SillyStatus' stills inside the latch keep the clock running
    push(&mut h, false, false, 8.0);
    let before = h.quiet_s();
    assert!(push(&mut h, true, false, 1.0));
    assert!(h.quiet_s() > before);
    // outside it they restart the clock as before
    for _ in 0..6 {
        push(&mut h, false, false, 1.0);
    }
    assert!(push(&mut h, true, false, 1.0));
    assert_eq!(h.quiet_s(), 0.0);
    // not in a hand, and off with impact_g 0
    let mut hand = Handover::new(10.0, 0.0).with_run_latch(7.0, 1.0);
    hand.push(false, false, &cues(0.0, false, 9.0, 0.0, 0.01));
    assert!(!hand.running());
    assert!(!hand.push(false, true, &cues(0.0, true, 1.0, 0.0, 0.01)));
    let mut off = Handover::new(10.0, 0.0);
    off.push(false, false, &cues(0.0, true, 12.0, 0.0, 0.01));
    assert!(!off.running());
    assert!(!off.push(false, true, &cues(0.0, true, 1.0, 0.0, 0.01)));
}

#[test]
fn handover_counts_only_impacts_that_end_a_swing() {
    // an impact counts within 0.05 s after a rate of 250 deg/s
    let mut h = Handover::new(10.0, 0.0).with_run_latch(7.0, 1.0).with_impact_swing(250.0, 0.05);
    // a knock of a slowly turning foot (100 deg/s): no run
    h.push(false, false, &cues(0.0, true, 1.0, 100.0, 0.01));
    h.push(false, false, &cues(0.0, true, 8.0, 120.0, 0.01));
    assert!(!h.running());
    // a swing at 400 deg/s, then the heel strike 0.03 s later: a run
    h.push(false, false, &cues(0.0, true, 1.0, 400.0, 0.01));
    for _ in 0..2 {
        h.push(false, false, &cues(0.0, true, 1.5, 150.0, 0.01));
    }
    h.push(false, false, &cues(0.0, true, 8.0, 200.0, 0.01));
    assert!(h.running());
    // too long after the swing (0.1 s): none
    let mut late = Handover::new(10.0, 0.0).with_run_latch(7.0, 1.0).with_impact_swing(250.0, 0.05);
    late.push(false, false, &cues(0.0, true, 1.0, 400.0, 0.01));
    for _ in 0..10 {
        late.push(false, false, &cues(0.0, true, 1.5, 100.0, 0.01));
    }
    late.push(false, false, &cues(0.0, true, 8.0, 100.0, 0.01));
    assert!(!late.running());
    // swing_dps 0: any impact, as before
    let mut any = Handover::new(10.0, 0.0).with_run_latch(7.0, 1.0);
    any.push(false, false, &cues(0.0, true, 8.0, 0.0, 0.01));
    assert!(any.running());
}

#[test]
fn the_running_stance_widens_the_rate_limit_and_waives_the_force_after_a_heel_strike() {
    let d = DetectorConfig {
        run_still_gyro_dps: 50.0,
        run_contact_s: 0.1,
        run_impact_swing_dps: 0.0,
        ..DetectorConfig::default()
    };
    let n = d.foot.still_limit as usize;
    let mut h = Handover::from_config(&d);
    // step: (rate deg/s, |a| g); push first (it sees the impact), then the stance
    let step = |h: &mut Handover, w: f64, a: f64| {
        let c = cues(f64::NAN, true, a, w, 0.01);
        h.push(false, false, &c);
        h.run_stance(w, &c)
    };
    // 40 deg/s within 0.05 g: a running stance after `still_limit` samples
    let s: Vec<bool> = (0..n + 1).map(|_| step(&mut h, 40.0, 1.02)).collect();
    assert!(s[..n - 1].iter().all(|&x| !x) && s[n - 1] && s[n], "{s:?}");
    // 60 deg/s or 0.1 g off: not
    assert!(!(0..n + 1).any(|_| step(&mut h, 60.0, 1.0)));
    assert!(!(0..n + 1).any(|_| step(&mut h, 10.0, 1.1)));
    // right after a heel strike (7 g) the foot is on the floor: 0.1 g is allowed ...
    step(&mut h, 300.0, 8.0);
    let s: Vec<bool> = (0..n + 1).map(|_| step(&mut h, 10.0, 1.1)).collect();
    assert!(s[n - 1] && s[n], "{s:?}");
    // ... until that stance ends: the next one needs the force limit again
    step(&mut h, 300.0, 1.5);
    assert!(!(0..n + 1).any(|_| step(&mut h, 10.0, 1.1)));
    // and only for `run_contact_s` (0.1 s) after the strike
    step(&mut h, 300.0, 8.0);
    for _ in 0..12 {
        step(&mut h, 300.0, 1.5);
    }
    assert!(!(0..n + 1).any(|_| step(&mut h, 10.0, 1.1)));
    // off with run_still_gyro_dps 0
    let mut off = Handover::from_config(&DetectorConfig { run_still_gyro_dps: 0.0, ..d });
    assert!(!(0..n + 1).any(|_| off.run_stance(0.0, &cues(f64::NAN, true, 1.0, 0.0, 0.01))));
}

#[test]
fn handover_missed_stance_sets_the_run_latch() {
    // swing above 100, stance candidates below 10; latch 0.05 s
    let mut h = Handover::new(10.0, 0.0).with_run_latch(0.0, 0.05).with_missed_stance(100.0, 10.0);
    let push = |h: &mut Handover, silly: bool, window: bool, t: f64| {
        h.push(silly, window, &cues(t, true, 1.0, 0.0, 0.01))
    };
    // a dip before any swing (standing, the pre-walk) is no candidate
    push(&mut h, false, true, 5.0);
    push(&mut h, false, false, 500.0);
    assert!(!h.running());
    // a walking stance: SillyStatus finds it, the next swing sets nothing
    push(&mut h, false, true, 5.0);
    assert!(push(&mut h, true, true, 1.0));
    push(&mut h, false, false, 50.0);
    push(&mut h, false, false, 500.0);
    assert!(!h.running());
    // a running stance: the window detector sees it, SillyStatus does not;
    // it does not count yet (the clock is far) but the next swing latches
    assert!(!push(&mut h, false, true, 5.0));
    assert!(!push(&mut h, false, true, 8.0));
    assert!(!h.running());
    push(&mut h, false, false, 500.0);
    assert!(h.running());
    // the next stance is the window detector's
    assert!(push(&mut h, false, true, 5.0));
    // a shallow dip (never below the stance level) is no candidate
    let mut g = Handover::new(10.0, 0.0).with_run_latch(0.0, 0.05).with_missed_stance(100.0, 10.0);
    for t in [500.0, 50.0, 20.0, 500.0] {
        g.push(false, false, &cues(t, true, 1.0, 0.0, 0.01));
    }
    assert!(!g.running());
    // not in a hand, and off with stance 0
    for (foot, stance) in [(false, 10.0), (true, 0.0)] {
        let mut o = Handover::new(10.0, 0.0).with_run_latch(0.0, 0.05).with_missed_stance(100.0, stance);
        for t in [500.0, 5.0, 500.0] {
            o.push(false, false, &cues(t, foot, 1.0, 0.0, 0.01));
        }
        assert!(!o.running(), "foot {foot}, stance {stance}");
    }
}

#[test]
fn lookahead_marks_samples_before_motion_as_moving() {
    let mut la = LookAhead::new(2);
    let states = [true, true, true, true, false, true, true, true];
    let mut out = vec![];
    for (i, &s) in states.iter().enumerate() {
        if let Some((item, d)) = la.push(i, [s, true]) {
            out.push((item, d[0]));
        }
    }
    while let Some((item, d)) = la.finish() {
        out.push((item, d[0]));
    }
    let items: Vec<usize> = out.iter().map(|x| x.0).collect();
    assert_eq!(items, (0..8).collect::<Vec<_>>());
    let still: Vec<bool> = out.iter().map(|x| x.1).collect();
    // items 2 and 3 see the motion at 4 within their look-ahead of 2
    assert_eq!(still, [true, true, false, false, false, true, true, true]);
}

/// Run `states` through a look-ahead of `n` with `rule`, draining at the end.
fn delayed(n: usize, rule: LookaheadRule, states: &[bool]) -> Vec<bool> {
    let mut la = LookAhead::with_rule(n, rule);
    let mut out = vec![];
    for (i, &s) in states.iter().enumerate() {
        if let Some((item, d)) = la.push(i, [s, !s]) {
            assert_eq!(item, out.len(), "items leave in order");
            out.push(d);
        }
    }
    while let Some((item, d)) = la.finish() {
        assert_eq!(item, out.len());
        out.push(d);
    }
    assert_eq!(out.len(), states.len());
    out.iter().map(|d| d[0]).collect()
}

/// The morphological opening with a run of `n + 1`, written out plainly:
/// still where some window of `n + 1` samples containing the sample is
/// all still (windows may run past the end: the unknown future does not veto).
fn opening_reference(n: usize, states: &[bool]) -> Vec<bool> {
    let len = states.len();
    (0..len)
        .map(|t| (t.saturating_sub(n)..=t).any(|start| (start..(start + n + 1).min(len)).all(|k| states[k])))
        .collect()
}

#[test]
fn lookahead_open_keeps_long_stances_whole_and_drops_short_runs() {
    let (t, f) = (true, false);
    // runs of still: 5 (kept whole), 2 (dropped), 3 (= n + 1, kept), 1 (dropped)
    let states = [t, t, t, t, t, f, t, t, f, f, t, t, t, f, t, f, f];
    let open = delayed(2, LookaheadRule::Open, &states);
    assert_eq!(open, [t, t, t, t, t, f, f, f, f, f, t, t, t, f, f, f, f]);
    // the thesis' rule erodes every run instead
    let erode = delayed(2, LookaheadRule::Erode, &states);
    assert_eq!(erode, [t, t, t, f, f, f, f, f, f, f, t, f, f, f, f, f, f]);
    // at n = 0 both are transparent
    assert_eq!(delayed(0, LookaheadRule::Open, &states), states);
}

#[test]
fn lookahead_open_equals_the_opening_on_random_decisions() {
    let mut x = 0x2545_f491_4f6c_dd1du64;
    for n in [1, 3, 4, 8, 16] {
        let states: Vec<bool> = (0..400)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x % 7 < 5
            })
            .collect();
        let got = delayed(n, LookaheadRule::Open, &states);
        assert_eq!(got, opening_reference(n, &states), "n = {n}");
        // opening never adds still and never removes more than erosion does
        let erode = delayed(n, LookaheadRule::Erode, &states);
        for k in 0..states.len() {
            assert!(!got[k] || states[k], "n = {n}, sample {k}");
            assert!(got[k] || !erode[k], "n = {n}, sample {k}");
        }
    }
}

#[test]
fn lookahead_open_decides_each_channel_on_its_own() {
    let mut la = LookAhead::with_rule(1, LookaheadRule::Open);
    let input = [[true, false], [true, true], [false, true], [true, false]];
    let mut out: Vec<[bool; 2]> = input.iter().filter_map(|&s| la.push((), s)).map(|x| x.1).collect();
    out.extend(std::iter::from_fn(|| la.finish()).map(|x| x.1));
    assert_eq!(out, [[true, false], [true, true], [false, true], [true, false]]);
    assert_eq!(la.rule(), LookaheadRule::Open);
}

#[test]
fn lookahead_zero_is_transparent() {
    let mut la = LookAhead::new(0);
    assert_eq!(la.push(7, [false, true]), Some((7, [false, true])));
    assert_eq!(la.push(8, [true, true]), Some((8, [true, true])));
    assert_eq!(la.finish(), None);
}

struct Const(f64);
impl ScoreModel for Const {
    fn push(&mut self, _: &Sample) -> f64 {
        self.0
    }
    fn reset(&mut self) {}
}

#[test]
fn network_detector_filters_and_applies_boundary() {
    let mut d =
        NetworkDetector::new(Box::new(Const(-1.0)), KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 }, -0.99);
    let det = d.push(&Sample::default());
    assert_eq!(det.raw, Some(-1.0));
    assert!(det.still);
    let mut d =
        NetworkDetector::new(Box::new(Const(-0.9)), KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 }, -0.99);
    assert!(!d.push(&Sample::default()).still);
}
