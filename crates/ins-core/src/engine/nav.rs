//! The `eskf` mode's step, the mount's position and the pre-walk replay.

use super::stages::Navigated;
use super::*;
use crate::mount::StandInput;

impl Engine {
    /// The mount's position: on the foot the navigation's, in the hand the sum
    /// of the steps (docs/handheld.md). The steps are counted on every mount,
    /// so `auto` can hand over either way with a continuous position.
    pub(super) fn compose_mount(&mut self, p: &Pending, out: &mut Output) {
        // the thesis' modes of Table 7.1 stay the thesis' strapdown (the
        // chapter-8 reproductions show their drift); the mount acts in `eskf`
        if self.cfg.mode != Mode::Eskf {
            return;
        }
        let filter_position = out.position_m;
        let step = if out.calibrating {
            None
        } else {
            let mag_yaw = if self.cfg.pdr.mag_tau_s > 0.0 {
                let decl = self.cfg.calibration.declination_deg.to_radians();
                match (p.mag_filtered, self.local_field) {
                    (Some(m), Some(f))
                        if attitude::field_passes_gate(&m, f, self.cfg.calibration.field_gate) =>
                    {
                        attitude::yaw_from_mag(&attitude::remove_yaw(&out.attitude), &m, decl)
                    }
                    _ => None,
                }
            } else {
                None
            };
            self.pdr.push(&crate::pdr::PdrInput {
                time_s: p.time_s,
                dt: p.dt,
                acc_g: &p.acc,
                gyr_dps: &p.gyr_unfiltered,
                mag_yaw,
                attitude: &out.attitude,
            })
        };
        let pdr_3 = |pdr: &Pdr| {
            let q = pdr.position();
            Vector3::new(q.x, q.y, 0.0)
        };
        let steps_before = self.pdr_steps_seen;
        self.pdr_steps_seen = self.pdr.stats().steps;
        let cues = Cues {
            foot_seen: p.foot || p.foot_stance,
            swing: p.swing,
            rest: p.foot_rest,
            steps: (self.pdr_steps_seen - steps_before) as u32,
            standing: self.pdr.standing(),
            dt: p.dt,
        };
        let switches = self.mount.switches();
        match self.mount.push(&cues) {
            Change::Keep => {}
            Change::ToFoot => {
                // the filter's own position: it is the foot's navigation (it
                // integrated all along, and the pre-walk replay recovers the
                // stances before the switch)
                self.foot_offset = Vector3::zeros();
                self.walk_offset = None;
                if self.mount.switches() != switches {
                    self.stats.mount_since = Some(p.index);
                }
            }
            Change::ToHand => {
                // undecided in a walk, continuous; else from the output at the
                // last swing or rest (or, undecided, the last still decision),
                // plus the steps since
                self.hand_offset = match self.walk_offset.take() {
                    Some(o) => o,
                    None => {
                        let (out_at, pdr_at) = self.at_last_swing;
                        out_at - Vector3::new(pdr_at.x, pdr_at.y, 0.0)
                    }
                };
                self.stats.mount_since = Some(p.index);
            }
            Change::Stood => {
                // still the foot, open to a walk of the steps
            }
        }
        if self.mount.open() {
            // undecided (or open) in a walk of the steps: the steps give the position
            // (a foot's first swing comes before a walk is confirmed)
            if self.pdr.walking() {
                // a walk begun without a foot's swing or rest
                if self.walk_offset.is_none() && self.last_evidence_s < self.pdr.walk_start_s() {
                    // from the output at the last still decision (or swing, or
                    // rest) before it, plus the steps since
                    let (out_at, pdr_at) = self.at_last_swing;
                    self.walk_offset = Some(out_at - Vector3::new(pdr_at.x, pdr_at.y, 0.0));
                }
            } else if self.walk_offset.take().is_some() {
                self.foot_offset = self.last_position - out.position_m;
            }
        }
        let bounded_step = step.is_some_and(|s| s.bounded);
        // a unit that steps and stops (a stop after a step within
        // `auto_hand_after_s`) is walking, whether or not its steps are seen
        let holds =
            self.mount.holds() && !self.stand.stepped_within(p.time_s, self.cfg.detector.auto_hand_after_s);
        if holds {
            // a unit that stands does not translate: held where it began to stand
            self.foot_offset = self.stand.anchor() - out.position_m;
        } else if self.held
            && let Some(f) = self.stand.still_within(p.time_s, self.cfg.pdr.max_interval_s)
        {
            // it moves again (a step candidate, at the step's peak): the step
            // began where the filter last stood still, at most a step's
            // longest interval ago; from there on the filter's displacement
            self.foot_offset = self.stand.anchor() - f;
        }
        self.held = holds;
        let hand_offset = match (self.mount.carried(), self.walk_offset) {
            (Carried::Hand, _) => Some(self.hand_offset),
            (Carried::Undecided | Carried::Foot, Some(o)) => Some(o),
            _ => None,
        };
        match hand_offset {
            None => {
                out.position_m += self.foot_offset;
                out.speed_bounded = self.bounded_now;
            }
            Some(o) => {
                out.position_m = pdr_3(&self.pdr) + o;
                let v = self.pdr.velocity();
                out.velocity_mps = Vector3::new(v.x, v.y, 0.0);
                out.speed_bounded = bounded_step;
                if self.bounded_now {
                    self.stats.filter_speed_bounded += 1;
                }
            }
        }
        if out.speed_bounded {
            self.stats.speed_bounded += 1;
        }
        self.stand.push(&StandInput {
            time_s: p.time_s,
            still: out.still,
            output: out.position_m,
            filter: filter_position,
            moving: self.pdr.walking() || p.swing,
            stepping: !self.pdr.standing(),
            holding: holds,
        });
        if p.swing || p.foot_rest {
            self.last_evidence_s = p.time_s;
        }
        if p.swing || p.foot_rest || (self.mount.open() && out.still) {
            self.at_last_swing = (out.position_m, self.pdr.position());
        }
        out.carried = self.mount.carried();
        out.step = step;
        self.last_position = out.position_m;
    }

    /// `auto` has switched to the foot limits (`detector.auto_replay_s`): go
    /// back to the filter at the start of the current moving period and run
    /// its samples again with a foot's decisions ([`prewalk`]). Their outputs
    /// were given already and stay; the counters count them once.
    pub(super) fn replay_prewalk(&mut self, force: bool) {
        let Some(mut pw) = self.prewalk.take() else { return };
        let Some((filter, items, speed)) = pw.take() else { return };
        let d = &self.cfg.detector;
        let run = force && d.auto_replay_run_window;
        let decisions = prewalk::foot_decisions(&items, d, &self.cfg.filters.gyro_lowpass, run);
        let floor = self.cfg.eskf.filter.zupt_sigma;
        if !force && !prewalk::contradicts_foot(&items, &speed, &decisions, d.auto_replay_lever_m, floor) {
            if d.auto_replay_run_s > 0.0 {
                // a walk's first stance will check the state; a run's will not come
                pw.wait_for_stance(filter, items, speed);
                self.prewalk = Some(pw);
            }
            return;
        }
        self.eskf = Some(filter);
        let stats = self.stats;
        for (p, r) in items.iter().zip(&decisions) {
            let p = Pending { gyr: r.gyr, ..*p };
            self.stage_b_eskf(&p, r.still, r.silly_still, false);
        }
        self.stats = stats;
        self.stats.prewalk_replays += 1;
        self.stats.prewalk_replayed_samples += items.len() as u64;
        if let Some(s) = self.smoother.as_mut() {
            // the state jumped: the smoother must not smooth across it
            s.break_chain();
        }
    }

    /// The sample's filtered field if it passes the strength gate (counted otherwise).
    pub(super) fn gated_mag(&mut self, p: &Pending) -> Option<Vector3<f64>> {
        let m = p.mag_filtered?;
        let f = self.local_field?;
        let ok = attitude::field_passes_gate(&m, f, self.cfg.calibration.field_gate);
        if !ok {
            self.stats.mag_gate_rejections += 1;
        }
        ok.then_some(m)
    }

    /// Stage B of the `eskf` mode: propagate, and when still apply the zero-velocity,
    /// zero-angular-rate and heading updates. `gate`: the decision passes the
    /// slow-gait confirmation (not for a replayed pre-walk, whose decisions
    /// are a foot's by construction, nor for a decision given from outside).
    pub(super) fn stage_b_eskf(&mut self, p: &Pending, still: bool, silly_still: bool, gate: bool) -> Output {
        let g = self.cfg.strapdown.gravity_mps2;
        let gated = self.gated_mag(p);
        let decl = self.cfg.calibration.declination_deg.to_radians();
        let singular_cos = self.singular_cos;
        let mag_heading = self.cfg.attitude.mag_heading;
        let zaru = self.cfg.eskf.filter.zaru && p.gyr.amax() < self.cfg.eskf.filter.zaru_max_dps;
        let (t_ref, zupt_sigma) = (self.cfg.eskf.zupt_statistic_ref, self.cfg.eskf.filter.zupt_sigma);
        let gyro_lowpass = self.cfg.eskf.gyro_lowpass;
        let (tilt_max_deg, tilt_first_s) =
            (self.cfg.eskf.still_tilt_max_deg, self.cfg.eskf.still_tilt_first_s);
        let q0 = self.q;
        let record = self.smoother.is_some();
        let f = self.eskf.get_or_insert_with(|| {
            let mut f = Eskf::new(self.cfg.eskf.filter, q0, g);
            f.record_steps(record);
            f
        });
        let mut next = prewalk::Next::Go;
        if let Some(pw) = self.prewalk.as_mut() {
            next = pw.record(p, still, silly_still, f, &self.cfg.detector);
        }
        let w_b = p.gyr.map(f64::to_radians);
        let w_prop = match gyro_lowpass {
            EskfGyroLowpass::All => w_b,
            EskfGyroLowpass::Sillystatus if silly_still => w_b,
            EskfGyroLowpass::Zaru | EskfGyroLowpass::Sillystatus => p.gyr_unfiltered.map(f64::to_radians),
        };
        let a = f.predict(&(p.acc * g), &w_prop, p.dt);
        let still =
            if gate { self.slow_gait.admit(still, silly_still, p.foot, f.v.norm(), p.dt) } else { still };
        // a stance feels gravity alone: in the first `still_tilt_first_s` of a
        // still run, a still that SillyStatus did not make is dropped where
        // the specific force leans from the vertical (a longer run is a
        // stance whatever the filter's tilt says, so a wrong tilt cannot lock
        // out the updates that would correct it)
        let still = if gate {
            self.still_run_s = if still { self.still_run_s + p.dt } else { 0.0 };
            still
                && !(p.foot
                    && !silly_still
                    && tilt_max_deg > 0.0
                    && self.still_run_s <= tilt_first_s
                    && a.x.hypot(a.y) > tilt_max_deg.to_radians().tan() * (a.z + g))
        } else {
            still
        };
        let singular = attitude::x_axis_within(&f.q, singular_cos);
        let use_mag = match mag_heading {
            MagHeading::Never => false,
            MagHeading::Still => still,
            MagHeading::Always => true,
        };
        let mut mag_heading_used = false;
        if use_mag
            && !singular
            && let Some(yaw) =
                gated.and_then(|m| attitude::yaw_from_mag(&attitude::remove_yaw(&f.q), &m, decl))
        {
            f.heading(yaw);
            mag_heading_used = true;
        }
        if still {
            let sigma = match p.window_statistic.filter(|t| t_ref > 0.0 && t.is_finite()) {
                Some(t) => zupt_sigma * (t / t_ref).sqrt().max(1.0),
                None => zupt_sigma,
            };
            f.zupt_with_sigma(sigma);
            if zaru {
                f.zaru(&w_b);
            }
        }
        f.stance_height(still);
        f.inject();
        // the filter is the foot's navigation on every mount (in the hand the
        // steps give the position and `auto` may still hand it to the foot,
        // exactly as `mount = "foot"` would have it): the foot's bound
        let vmax = self.cfg.strapdown.max_speed_foot_mps;
        let speed = f.v.norm();
        if speed > vmax {
            f.v *= vmax / speed;
            self.bounded_now = true;
        }
        match next {
            prewalk::Next::Go => {}
            prewalk::Next::Replay => self.prewalk_force = true,
            prewalk::Next::Drop => self.prewalk = None,
        }
        let (pos, vel, q) = (f.p, f.v, f.q);
        self.q = q;
        if singular {
            self.stats.singular_samples += 1;
        }
        if mag_heading_used {
            self.stats.mag_heading_updates += 1;
        }
        self.navigated_output(
            p,
            Navigated {
                position_m: pos,
                velocity_mps: vel,
                acc_nav_mps2: a,
                acc_nav_filtered_mps2: if still { Vector3::zeros() } else { a },
                attitude: q,
                still,
                silly_still,
                mag_heading_used,
            },
        )
    }
}
