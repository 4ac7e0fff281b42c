//! Replaying the pre-walk (`detector.auto_replay_s`; docs/navigation.md,
//! "Replaying the pre-walk").
//!
//! The `auto` profile judges every sample on SillyStatus' hand-held limits
//! until the first foot dynamics (`auto_foot_gyro_dps`, `auto_foot_acc_g`),
//! because until then the unit may be in a hand, where the foot limits and
//! the window detector would call fluent motion still. A foot that shuffles
//! or shifts its weight before its first step therefore gets no
//! zero-velocity update: the filter integrates its tilt error for seconds
//! (2018-02-22-10-10-56 of the pyshoe trials: 0.5 m in 2 s while the foot
//! stays within 6 mm). Once the switch shows the unit is on a foot, those
//! samples are known to be a foot's. [`Prewalk`] keeps, while the profile is
//! still hand-held, the samples since the end of the last still period and
//! the filter as it was then; at the switch the engine restores that filter
//! and runs the samples once more with the decisions a foot mounting gives
//! them ([`foot_decisions`]: the engine's [`StillChain`] on the foot's thresholds,
//! the one composition of the still decision). Outputs already given are not changed: the
//! replay corrects the state from which the first step is tracked.
//!
//! Two conditions, either of which replays: the hand-held run contradicts a
//! foot ([`contradicts_foot`]: faster than a foot on the floor can be where
//! the foot decisions call still), or no SillyStatus still follows the
//! switch within `detector.auto_replay_run_s`, or the hand-over's run latch
//! recognises a run before that (`auto_replay_on_run`): a run, whose stances
//! the fixed limits miss, so nothing else checks the state it started from;
//! then the samples since the switch are replayed too, and with
//! `auto_replay_run_window` the window detector's stills count throughout.
//! A walk's first stance (a SillyStatus still), found within a stride, drops
//! the period instead.
//!
//! A hand-held unit never switches, so nothing of this changes its outputs;
//! the cost is a copy of each moving sample's stage-A data into a buffer
//! and one copy of the filter at the start of each moving period.

use super::Pending;
use crate::config::{DetectorConfig, GyroLowPassConfig};
use crate::filters::LowPass;
use crate::kalman::Eskf;
use crate::motion::{ChainInput, LookAhead, StillChain};
use nalgebra::Vector3;

/// A replayed sample's decisions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Replayed {
    /// The mode detector's decision after the look-ahead.
    pub still: bool,
    /// SillyStatus' (foot limits) decision after the look-ahead.
    pub silly_still: bool,
    /// The gyro with the low-pass that these decisions give it, deg/s.
    pub gyr: Vector3<f64>,
}

/// The samples of the current moving period and the filter at its start.
#[derive(Debug, Clone)]
pub(super) struct Prewalk {
    max_s: f64,
    checkpoint: Option<Eskf>,
    items: Vec<Pending>,
    /// The filter's speed before each item, m/s.
    speed: Vec<f64>,
    span_s: f64,
    /// The period outgrew `max_s` or crossed a reset: nothing to replay
    /// until the next still sample.
    broken: bool,
    /// Still decisions come from outside (`Engine::step_with_still`): they
    /// replace every detector, so there is nothing to re-decide.
    labelled: bool,
    /// After the switch, waiting for the first SillyStatus still: seconds
    /// waited so far (`detector.auto_replay_run_s`).
    waiting_s: Option<f64>,
}

/// What the engine does after [`Prewalk::record`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Next {
    /// Keep going.
    Go,
    /// Replay now, whether or not the hand-held run contradicts a foot.
    Replay,
    /// The first stance came: nothing to replay, ever.
    Drop,
}

impl Prewalk {
    /// Keep moving periods of at most `max_s` seconds.
    pub fn new(max_s: f64) -> Self {
        Prewalk {
            max_s,
            checkpoint: None,
            items: Vec::new(),
            speed: Vec::new(),
            span_s: 0.0,
            broken: false,
            labelled: false,
            waiting_s: None,
        }
    }

    /// After the switch, keep the period going until SillyStatus finds a
    /// still or `wait_s` have passed ([`Prewalk::record`] then says so).
    pub fn wait_for_stance(&mut self, filter: Eskf, items: Vec<Pending>, speed: Vec<f64>) {
        self.checkpoint = Some(filter);
        self.items = items;
        self.speed = speed;
        self.waiting_s = Some(0.0);
    }

    /// A sample about to be processed with decision `still` (SillyStatus':
    /// `silly_still`); `filter` is the filter before it. After the switch
    /// the engine waits `d.auto_replay_run_s` for the first stance: a
    /// SillyStatus still drops the period; with `d.auto_replay_on_run` the hand-over's
    /// run latch (`p.run_latched`: a run is recognised, so no walking stance
    /// will check the state) replays it at once.
    #[inline]
    pub fn record(
        &mut self,
        p: &Pending,
        still: bool,
        silly_still: bool,
        filter: &Eskf,
        d: &DetectorConfig,
    ) -> Next {
        if let Some(w) = self.waiting_s.as_mut() {
            if silly_still
                || p.external_still.is_some()
                || p.reset_position
                || p.zero_velocity
                || p.init.is_some()
            {
                return Next::Drop;
            }
            *w += p.dt;
            self.items.push(*p);
            self.speed.push(filter.v.norm());
            return if *w >= d.auto_replay_run_s || (d.auto_replay_on_run && p.run_latched) {
                Next::Replay
            } else {
                Next::Go
            };
        }
        self.record_hand_held(p, still, filter);
        Next::Go
    }

    fn record_hand_held(&mut self, p: &Pending, still: bool, filter: &Eskf) {
        if p.external_still.is_some() {
            self.labelled = true;
            self.clear();
        }
        if self.labelled {
            return;
        }
        if still {
            self.clear();
            self.broken = false;
            return;
        }
        if p.reset_position || p.zero_velocity || p.init.is_some() {
            self.clear();
            self.broken = true;
        }
        if self.broken {
            return;
        }
        if self.items.is_empty() {
            self.checkpoint = Some(filter.clone());
            self.span_s = 0.0;
        }
        self.span_s += p.dt;
        if self.span_s > self.max_s {
            self.clear();
            self.broken = true;
            return;
        }
        self.items.push(*p);
        self.speed.push(filter.v.norm());
    }

    /// The filter at the start of the current moving period, the samples
    /// since and the filter's speed before each, if there is a period to
    /// replay.
    pub fn take(&mut self) -> Option<(Eskf, Vec<Pending>, Vec<f64>)> {
        if self.items.is_empty() {
            return None;
        }
        let f = self.checkpoint.take()?;
        Some((f, std::mem::take(&mut self.items), std::mem::take(&mut self.speed)))
    }

    fn clear(&mut self) {
        self.items.clear();
        self.speed.clear();
        self.checkpoint = None;
        self.span_s = 0.0;
    }
}

/// SillyStatus' per-sample test (6.3) with the given limits.
/// The decisions the default detector gives `items` (consecutive samples
/// that follow a still sample) on a foot: SillyStatus with the foot limits,
/// the window detector's stored decisions and statistics through a fresh
/// hand-over with the engine's settings (run latch included; its clock
/// starting at the still sample before), the look-ahead with its rule
/// (over the items alone: the last `lookahead` are decided on what follows
/// them within `items`, as at the end of a stream), and the gyro low-pass
/// driven by these decisions, seeded with the first item's filtered rate.
/// `run`: the period is a run's (`auto_replay_run_window`): the window
/// detector's stills and the running stance count from its first sample;
/// if the run latch holds at the last item (the latch ended the wait), the
/// running stance needs the specific force only within
/// `detector.run_replay_acc_g` of 1 g.
pub(super) fn foot_decisions(
    items: &[Pending],
    d: &DetectorConfig,
    lowpass: &GyroLowPassConfig,
    run: bool,
) -> Vec<Replayed> {
    let mut chain = StillChain::foot(d);
    let mut ahead = LookAhead::with_rule(d.lookahead as usize, d.lookahead_rule);
    let mut lpf = LowPass::new();
    let mut prev_still = true;
    // a run the latch recognised: its running stances may be loaded
    let loaded = run
        && d.run_replay_acc_g > 0.0
        && d.run_still_gyro_dps > 0.0
        && items.last().is_some_and(|p| p.run_latched);
    let mut loaded_count = 0u32;
    let mut gyr = Vec::with_capacity(items.len());
    let mut delayed = Vec::with_capacity(items.len());
    for (i, p) in items.iter().enumerate() {
        let g = if i == 0 {
            lpf.update(&p.gyr, 0.0)
        } else {
            let alpha = if prev_still { lowpass.alpha_still } else { lowpass.alpha_moving };
            lpf.update(&p.gyr_unfiltered, alpha)
        };
        gyr.push(g);
        // the engine's chain, on the foot's thresholds
        let c = chain.push(&ChainInput {
            gyr_dps: &p.gyr_unfiltered,
            acc_g: &p.acc,
            fallback: p.fallback_still,
            statistic: p.window_statistic.unwrap_or(f64::NAN),
            dt: p.dt,
        });
        // a run (`run`): its stances on the wider limits and the window
        // detector's whether or not the latch holds, and a loaded run's
        let within = loaded
            && p.gyr_unfiltered.amax() <= d.run_still_gyro_dps
            && (p.acc.norm() - 1.0).abs() <= d.run_replay_acc_g;
        loaded_count = if within { loaded_count.saturating_add(1) } else { 0 };
        let loaded_stance = loaded_count >= d.foot.still_limit;
        let still = c.still || (run && (c.run_stance || p.window_still == Some(true))) || loaded_stance;
        prev_still = still;
        delayed.extend(ahead.push(i, [still, c.silly]));
    }
    delayed.extend(std::iter::from_fn(|| ahead.finish()));
    delayed
        .into_iter()
        .map(|(i, [still, silly_still])| Replayed { still, silly_still, gyr: gyr[i] })
        .collect()
}

/// Whether the hand-held run contradicts a foot: at more than half of the
/// samples the foot decisions call still, its speed (`speed`, m/s) exceeds
/// what a foot on the floor can have, `lever_m · |ω| + floor_mps`. A foot
/// that touches the floor turns about a point of its sole, so its IMU moves
/// at most at the rate times the largest distance from the IMU to the sole
/// (`lever_m`); a faster estimate there is the hand-held run's drift. A
/// period with no still sample among the foot decisions has nothing to
/// take back (false); `lever_m` 0 accepts every period with one.
pub(super) fn contradicts_foot(
    items: &[Pending],
    speed: &[f64],
    decisions: &[Replayed],
    lever_m: f64,
    floor_mps: f64,
) -> bool {
    let mut still = 0usize;
    let mut fast = 0usize;
    for ((p, &v), r) in items.iter().zip(speed).zip(decisions) {
        if r.still {
            still += 1;
            if v > lever_m * p.gyr_unfiltered.norm().to_radians() + floor_mps {
                fast += 1;
            }
        }
    }
    still > 0 && (lever_m == 0.0 || 2 * fast > still)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use nalgebra::UnitQuaternion;

    /// A sample of rate `w` deg/s about z and specific force `acc` g, 200 Hz.
    fn item(k: usize, w: f64, acc: Vector3<f64>, window_still: Option<bool>) -> Pending {
        let gyr = Vector3::new(0.0, 0.0, w);
        Pending {
            index: k as u64,
            time_s: k as f64 / 200.0,
            dt: 1.0 / 200.0,
            gyr_uncorrected: gyr,
            gyr,
            gyr_unfiltered: gyr,
            acc,
            mag_filtered: None,
            calibrating: false,
            provisional: UnitQuaternion::identity(),
            init: None,
            nn_raw: None,
            nn_filtered: None,
            window_statistic: None,
            window_still,
            reset_position: false,
            zero_velocity: false,
            foot: false,
            swing: false,
            foot_stance: false,
            foot_rest: false,
            external_still: None,
            run_latched: false,
            fallback_still: window_still,
        }
    }

    #[test]
    fn foot_decisions_apply_the_foot_limits_and_the_lookahead() {
        let cfg = Config::default();
        let d = &cfg.detector;
        let up = Vector3::z();
        // 10 deg/s: moving on the hand-held limits, still on the foot's; then
        // 30 deg/s from sample 100 on
        let items: Vec<Pending> =
            (0..150).map(|k| item(k, if k < 100 { 10.0 } else { 30.0 }, up, Some(false))).collect();
        let r = foot_decisions(&items, d, &cfg.filters.gyro_lowpass, false);
        assert_eq!(r.len(), items.len(), "one decision per item, in order");
        let n = d.lookahead as usize;
        assert!(r[..100 - n].iter().all(|x| x.still && x.silly_still), "within the foot limits: still");
        // the look-ahead (erode) takes the last `lookahead` samples before motion out
        assert!(r[100 - n..].iter().all(|x| !x.still && !x.silly_still));
        // a specific force 0.06 g off 1 g is outside the foot limits
        let items: Vec<Pending> = (0..50).map(|k| item(k, 5.0, up * 1.06, Some(false))).collect();
        let r = foot_decisions(&items, d, &cfg.filters.gyro_lowpass, false);
        assert!(r.iter().all(|x| !x.still), "0.06 g is motion on the foot limits too");
    }

    #[test]
    fn foot_decisions_hand_over_to_the_window_detector_after_its_clock() {
        let cfg = Config::default();
        let d = &cfg.detector;
        // 40 deg/s (outside the foot limits) for 3 s while the window detector says still:
        // SillyStatus finds nothing, so the window detector counts after `fallback_after_s`
        let items: Vec<Pending> = (0..600).map(|k| item(k, 40.0, Vector3::z(), Some(true))).collect();
        let r = foot_decisions(&items, d, &cfg.filters.gyro_lowpass, false);
        let first = r.iter().position(|x| x.still).unwrap();
        let t = items[first].time_s;
        assert!((t - d.fallback_after_s).abs() < 0.02, "handed over at {t} s");
        assert!(r[first..].iter().all(|x| x.still && !x.silly_still));
        // without a window detector only SillyStatus decides
        let items: Vec<Pending> = (0..600).map(|k| item(k, 40.0, Vector3::z(), None)).collect();
        assert!(foot_decisions(&items, d, &cfg.filters.gyro_lowpass, false).iter().all(|x| !x.still));
    }

    #[test]
    fn a_replayed_run_the_latch_recognised_takes_loaded_running_stances() {
        let cfg = Config::default();
        let d = &cfg.detector;
        let lp = cfg.filters.gyro_lowpass;
        // 30 deg/s with the sole loaded (1.15 g): outside the foot limits and
        // the running stance's 0.05 g, the window detector silent
        let loaded = |latched: bool| -> Vec<Pending> {
            let mut items: Vec<Pending> =
                (0..40).map(|k| item(k, 30.0, Vector3::z() * 1.15, Some(false))).collect();
            items.push(Pending { run_latched: latched, ..item(40, 400.0, Vector3::z(), Some(false)) });
            items
        };
        let n = |r: &[Replayed]| r.iter().filter(|x| x.still).count();
        // the latch ended the wait: a running foot's loaded stance
        let r = foot_decisions(&loaded(true), d, &lp, true);
        assert!(n(&r) >= 30, "{} still", n(&r));
        assert!(r.iter().all(|x| !x.silly_still));
        // without the rule, without the latch, or outside a run replay: motion
        let mut off = d.clone();
        off.run_replay_acc_g = 0.0;
        assert_eq!(n(&foot_decisions(&loaded(true), &off, &lp, true)), 0);
        assert_eq!(n(&foot_decisions(&loaded(false), d, &lp, true)), 0);
        assert_eq!(n(&foot_decisions(&loaded(true), d, &lp, false)), 0);
        // and the rate limit still holds (60 deg/s is above `run_still_gyro_dps`)
        let fast: Vec<Pending> = (0..40)
            .map(|k| Pending { run_latched: true, ..item(k, 60.0, Vector3::z() * 1.15, Some(false)) })
            .collect();
        assert_eq!(n(&foot_decisions(&fast, d, &lp, true)), 0);
    }

    #[test]
    fn foot_decisions_low_pass_the_gyro_where_still() {
        let cfg = Config::default();
        let lp = cfg.filters.gyro_lowpass;
        // a step from 10 to 15 deg/s while still: the low-pass (alpha_still) lags it
        let items: Vec<Pending> =
            (0..20).map(|k| item(k, if k < 10 { 10.0 } else { 15.0 }, Vector3::z(), Some(false))).collect();
        let r = foot_decisions(&items, &cfg.detector, &lp, false);
        assert_eq!(r[9].gyr.z, 10.0);
        let want = 10.0 * lp.alpha_still + 15.0 * (1.0 - lp.alpha_still);
        assert!((r[10].gyr.z - want).abs() < 1e-12, "{} against {want}", r[10].gyr.z);
    }

    #[test]
    fn a_period_is_taken_back_only_where_the_hand_held_run_outran_a_foot() {
        let items: Vec<Pending> = (0..10).map(|k| item(k, 10.0, Vector3::z(), None)).collect();
        let still = |s: bool| Replayed { still: s, silly_still: s, gyr: Vector3::zeros() };
        let decisions: Vec<Replayed> = (0..10).map(|k| still(k < 8)).collect();
        // the bound at 10 deg/s and 0.3 m: 0.3 * 0.1745 + 0.01 = 0.062 m/s
        let slow = vec![0.05; 10];
        let fast: Vec<f64> = (0..10).map(|k| if k < 5 { 0.1 } else { 0.05 }).collect();
        assert!(!contradicts_foot(&items, &slow, &decisions, 0.3, 0.01));
        assert!(contradicts_foot(&items, &fast, &decisions, 0.3, 0.01), "5 of 8 still samples too fast");
        let fast4: Vec<f64> = (0..10).map(|k| if k < 4 { 0.1 } else { 0.05 }).collect();
        assert!(!contradicts_foot(&items, &fast4, &decisions, 0.3, 0.01), "half is no majority");
        assert!(contradicts_foot(&items, &slow, &decisions, 0.0, 0.01), "lever 0: always");
        let none: Vec<Replayed> = (0..10).map(|_| still(false)).collect();
        assert!(!contradicts_foot(&items, &fast, &none, 0.0, 0.01), "no stance to take back");
    }

    /// The detector configuration with `auto_replay_run_s` = `wait_s`.
    fn waiting(wait_s: f64) -> DetectorConfig {
        DetectorConfig { auto_replay_run_s: wait_s, ..DetectorConfig::default() }
    }

    /// A still sample, ten moving ones, and the switch: the period kept
    /// waiting for a stance.
    fn wait_after_switch(pw: &mut Prewalk, f: &Eskf, d: &DetectorConfig) {
        let up = Vector3::z();
        pw.record(&item(0, 0.0, up, None), true, true, f, d);
        for k in 1..=10 {
            pw.record(&item(k, 10.0, up, None), false, false, f, d);
        }
        let (c, items, speed) = pw.take().unwrap();
        pw.wait_for_stance(c, items, speed);
    }

    #[test]
    fn the_buffer_holds_one_moving_period_and_breaks_on_overflow_and_resets() {
        let f = Eskf::new(crate::kalman::EskfConfig::default(), UnitQuaternion::identity(), 9.81);
        let d = &waiting(1.0);
        let mut pw = Prewalk::new(0.1);
        let up = Vector3::z();
        pw.record(&item(0, 0.0, up, None), true, true, &f, d);
        assert!(pw.take().is_none(), "nothing moving yet");
        for k in 1..=10 {
            pw.record(&item(k, 10.0, up, None), false, false, &f, d);
        }
        let (_, items, speed) = pw.take().unwrap();
        assert_eq!((items.len(), speed.len()), (10, 10));
        assert_eq!(items[0].index, 1);
        // more than 0.1 s of motion: broken until the next still
        pw.record(&item(20, 0.0, up, None), true, true, &f, d);
        for k in 21..=45 {
            pw.record(&item(k, 10.0, up, None), false, false, &f, d);
        }
        assert!(pw.take().is_none(), "a period longer than max_s is not kept");
        pw.record(&item(46, 0.0, up, None), true, true, &f, d);
        pw.record(&item(47, 10.0, up, None), false, false, &f, d);
        let mut reset = item(48, 10.0, up, None);
        reset.zero_velocity = true;
        pw.record(&reset, false, false, &f, d);
        pw.record(&item(49, 10.0, up, None), false, false, &f, d);
        assert!(pw.take().is_none(), "no replay across a reset");
        // outside labels switch it off for good
        pw.record(&item(50, 0.0, up, None), true, true, &f, d);
        let mut labelled = item(51, 10.0, up, None);
        labelled.external_still = Some(false);
        pw.record(&labelled, false, false, &f, d);
        pw.record(&item(52, 0.0, up, None), true, true, &f, d);
        pw.record(&item(53, 10.0, up, None), false, false, &f, d);
        assert!(pw.take().is_none());
    }

    #[test]
    fn after_the_switch_the_period_waits_for_a_stance() {
        let f = Eskf::new(crate::kalman::EskfConfig::default(), UnitQuaternion::identity(), 9.81);
        let up = Vector3::z();
        let d = &waiting(0.0475);
        let period = |pw: &mut Prewalk| wait_after_switch(pw, &f, d);
        let mut pw = Prewalk::new(10.0);
        period(&mut pw);
        // 0.05 s at 200 Hz without a SillyStatus still (more than 0.0475 s): replay, every sample kept
        let next: Vec<Next> =
            (11..=20).map(|k| pw.record(&item(k, 40.0, up, Some(true)), true, false, &f, d)).collect();
        assert!(next[..9].iter().all(|&n| n == Next::Go), "{next:?}");
        assert_eq!(next[9], Next::Replay);
        assert_eq!(pw.take().unwrap().1.len(), 20);
        // a SillyStatus still first: drop
        let mut pw = Prewalk::new(10.0);
        period(&mut pw);
        assert_eq!(pw.record(&item(11, 40.0, up, None), false, false, &f, d), Next::Go);
        assert_eq!(pw.record(&item(12, 1.0, up, None), true, true, &f, d), Next::Drop);
    }

    #[test]
    fn a_recognised_run_replays_the_waiting_period_at_once() {
        let f = Eskf::new(crate::kalman::EskfConfig::default(), UnitQuaternion::identity(), 9.81);
        let up = Vector3::z();
        let d = &waiting(1.0);
        let mut pw = Prewalk::new(10.0);
        wait_after_switch(&mut pw, &f, d);
        assert_eq!(pw.record(&item(11, 300.0, up, None), false, false, &f, d), Next::Go);
        // the run latch holds (a heel strike of 7 g): no walking stance will come
        let latched = Pending { run_latched: true, ..item(12, 300.0, up, None) };
        assert_eq!(pw.record(&latched, false, false, &f, d), Next::Replay);
        assert_eq!(pw.take().unwrap().1.len(), 12, "the period and the samples since the switch");
        // with `auto_replay_on_run` false it waits the whole `auto_replay_run_s`
        let late = &DetectorConfig { auto_replay_on_run: false, ..waiting(1.0) };
        let mut pw = Prewalk::new(10.0);
        wait_after_switch(&mut pw, &f, late);
        assert_eq!(pw.record(&latched, false, false, &f, late), Next::Go);
    }

    #[test]
    fn a_run_replay_counts_the_window_detector_from_the_start() {
        let cfg = Config::default();
        let d = &cfg.detector;
        // 30 deg/s: moving on SillyStatus' foot limits; the window detector says still
        let items: Vec<Pending> = (0..40).map(|k| item(k, 30.0, Vector3::z(), Some(true))).collect();
        let walk = foot_decisions(&items, d, &cfg.filters.gyro_lowpass, false);
        assert!(walk.iter().all(|x| !x.still), "before the hand-over's clock runs out: SillyStatus decides");
        let run = foot_decisions(&items, d, &cfg.filters.gyro_lowpass, true);
        let n = d.lookahead as usize;
        assert!(
            run[..40 - n].iter().all(|x| x.still && !x.silly_still),
            "a run's period: the window detector's"
        );
    }
}
