//! The engine's two stages: stage A (units, calibration, detectors) and
//! stage B (the consequences of a still decision, the thesis' modes).

use super::*;

impl Engine {
    /// Stage A; returns the pending item and the SillyStatus decision.
    pub(super) fn stage_a(&mut self, s: &Sample) -> (Pending, bool) {
        self.stats.samples_in += 1;
        let index = self.next_index;
        self.next_index += 1;
        let body = self.cfg.alignment.body;
        let gyr_aligned = body.apply(&s.gyr_dps);
        let mut acc = body.apply(&s.acc_g);
        if let Some(c) = &self.acc_cal {
            acc = c.apply(&acc);
        }
        let mag = s.mag_ut.map(|m| {
            let m = body.apply(&m);
            match &self.mag_cal {
                Some(c) => c.apply(&m),
                None => m,
            }
        });

        let step = self.timing.step(s.time_s);
        let (dt, kind, raw_dt) = (step.dt, step.kind, step.raw_dt);
        // the re-anchored time: the input's until a clock restart
        let time_s = step.time_s;
        let mut zero_velocity = false;
        if kind == StepKind::Gap && raw_dt > self.cfg.strapdown.recalibrate_after_gap_s {
            self.want_recalibration = true;
            zero_velocity = true;
        }
        let reset_position = std::mem::take(&mut self.want_position_reset);
        if std::mem::take(&mut self.want_recalibration) {
            self.restart_calibration();
            zero_velocity = true;
        }

        let mut init = None;
        let mut calibrating = !self.startup_done;
        let mut provisional = self.q;
        if calibrating {
            if let Some(r) = self.startup.push(time_s, &gyr_aligned, &acc, mag.as_ref()) {
                self.startup_done = true;
                self.stats.calibrations += 1;
                if r.timed_out {
                    self.stats.startup_timeouts += 1;
                }
                let full = !(r.shortened || r.timed_out);
                let bias = match self.cfg.calibration.startup_gyro_bias {
                    StartupBias::AnyWindow => r.gyro_bias_dps,
                    StartupBias::FullWindow if full => r.gyro_bias_dps,
                    StartupBias::FullWindow | StartupBias::Zero => Vector3::zeros(),
                };
                self.gyro_bias = bias;
                self.startup_bias = bias;
                let field = match self.cfg.calibration.local_field_source {
                    FieldSource::Startup => r.field_strength_ut,
                    FieldSource::Configured => Some(self.cfg.calibration.local_field_ut),
                };
                let flat = attitude::remove_yaw(&attitude::tilt_from_accel(&r.acc_mean_g));
                let decl = self.cfg.calibration.declination_deg.to_radians();
                let yaw = r
                    .mag_mean_ut
                    .filter(|m| {
                        field.is_some_and(|f| {
                            attitude::field_passes_gate(m, f, self.cfg.calibration.field_gate)
                        })
                    })
                    .filter(|_| !attitude::x_axis_within(&flat, self.singular_cos))
                    .and_then(|m| attitude::yaw_from_mag(&flat, &m, decl))
                    .unwrap_or(0.0);
                let q0 = attitude::with_yaw(&flat, yaw);
                init = Some(Init { attitude: q0, field_ut: field });
                provisional = q0;
                calibrating = true; // this last window sample still reports as calibrating
            } else if let Some(m) = self.startup.acc_mean() {
                provisional = attitude::remove_yaw(&attitude::tilt_from_accel(&m));
            }
        }

        let gyr_corrected = gyr_aligned - self.gyro_bias;
        let alpha = if self.last_detector_still {
            self.cfg.filters.gyro_lowpass.alpha_still
        } else {
            self.cfg.filters.gyro_lowpass.alpha_moving
        };
        let gyr = self.gyro_lpf.update(&gyr_corrected, alpha);
        let mag_filtered = match (mag, self.mag_kf.as_mut()) {
            (Some(m), Some(kf)) => Some(kf.update(&m)),
            (m, _) => m,
        };

        let detector_input =
            Sample { time_s, gyr_dps: gyr_corrected, acc_g: acc, mag_ut: mag, button: s.button };
        self.detector_input = detector_input;
        let h = &self.cfg.detector.handheld;
        let dead_still =
            (acc.norm() - 1.0).abs() <= h.acc_limit_g && gyr_corrected.norm() <= h.gyro_limit_dps;
        let foot_stance = self.foot_stance.push(&gyr_corrected, &acc, dead_still, dt);
        let (nn_raw, nn_filtered, nn_still) = match self.network.as_mut() {
            Some(n) => {
                let d = n.push(&detector_input);
                (d.raw, d.filtered, Some(d.still))
            }
            None => (None, None, None),
        };
        let (window_still, window_statistic) = match self.window.as_mut() {
            Some(w) => {
                let still = w.push_vectors(&gyr_corrected, &acc, dt);
                (Some(still), Some(w.last_statistic()))
            }
            None => (None, None),
        };
        // SillyStatus' fallback for runs: the window detector, or the network
        // with `eskf.detector = "ann-fallback"`
        let ann_fallback = self.cfg.mode == Mode::Eskf && self.cfg.eskf.detector == EskfDetector::AnnFallback;
        let chain = self.chain.push(&ChainInput {
            gyr_dps: &gyr_corrected,
            acc_g: &acc,
            fallback: if ann_fallback { Some(nn_still.unwrap_or(false)) } else { window_still },
            statistic: window_statistic.unwrap_or(f64::NAN),
            dt,
        });
        let silly = chain.silly;
        // without a network its decision is SillyStatus'
        let nn_still = nn_still.unwrap_or(silly);
        if chain.became_foot {
            // the motion since the last still was a foot's: replay it as one
            self.prewalk_due = self.prewalk.is_some();
        }
        let classical = chain.still;
        self.last_detector_still = match self.cfg.mode {
            Mode::Ann | Mode::AnnSillystatus => nn_still,
            Mode::Uog | Mode::Sillystatus => silly,
            Mode::Zupt => classical,
            Mode::Eskf => match self.cfg.eskf.detector {
                EskfDetector::Sillystatus | EskfDetector::AnnFallback => classical,
                EskfDetector::Ann => nn_still,
                EskfDetector::AnnSillystatus => nn_still && classical,
            },
        };

        let pending = Pending {
            index,
            time_s,
            dt,
            gyr_uncorrected: gyr_aligned,
            gyr,
            gyr_unfiltered: gyr_corrected,
            acc,
            mag_filtered,
            calibrating,
            provisional,
            init,
            nn_raw,
            nn_filtered,
            window_statistic,
            window_still,
            reset_position,
            zero_velocity,
            foot: self.chain.is_foot(),
            swing: gyr_corrected.norm() > self.cfg.detector.auto_foot_gyro_dps
                || acc.norm() > self.cfg.detector.auto_foot_acc_g
                || foot_stance,
            foot_stance,
            foot_rest: self.foot_stance.ended(),
            external_still: None,
            fallback_still: if ann_fallback { Some(nn_still) } else { window_still },
            run_latched: self.chain.running(),
        };
        (pending, silly)
    }

    /// Stage B: navigation of a delayed sample with its look-ahead decisions
    /// `[mode detector, SillyStatus]`.
    pub(super) fn stage_b(&mut self, p: &Pending, delayed: [bool; 2]) -> Output {
        let [detector_still, silly_still] = delayed;
        let detector_still = p.external_still.unwrap_or(detector_still);
        if std::mem::take(&mut self.prewalk_due) {
            self.replay_prewalk(false);
        }
        if std::mem::take(&mut self.prewalk_force) {
            self.replay_prewalk(true);
        }
        if let Some(s) = self.smoother.as_mut()
            && (p.reset_position || p.zero_velocity || p.init.is_some())
        {
            s.break_chain();
        }
        self.bounded_now = false;
        let mut out = self.stage_b_causal(p, detector_still, silly_still);
        self.compose_mount(p, &mut out);
        if let Some(s) = self.smoother.as_mut() {
            match self.eskf.as_ref().and_then(|f| Some((f, f.step_log()?))) {
                Some((f, log)) if self.cfg.mode == Mode::Eskf && !out.calibrating => {
                    s.push(&out, &f.packed_covariance(), log)
                }
                _ => s.pass(&out),
            }
        }
        out
    }

    pub(super) fn stage_b_causal(&mut self, p: &Pending, detector_still: bool, silly_still: bool) -> Output {
        if p.reset_position {
            self.pdr.reset_position();
            self.hand_offset = Vector3::zeros();
            self.foot_offset = Vector3::zeros();
            self.at_last_swing = (Vector3::zeros(), Vector2::zeros());
            self.stand = StandAnchor::default();
            self.walk_offset = None;
            self.nav.reset();
            if let Some(f) = self.eskf.as_mut() {
                f.reset_position();
            }
        }
        if p.zero_velocity {
            self.nav.zero_velocity();
            if let Some(f) = self.eskf.as_mut() {
                f.v = Vector3::zeros();
            }
        }
        if let Some(init) = p.init {
            if self.cfg.mode == Mode::Eskf {
                match self.eskf.as_mut() {
                    Some(f) => f.reset_attitude(init.attitude),
                    None => {
                        let mut f =
                            Eskf::new(self.cfg.eskf.filter, init.attitude, self.cfg.strapdown.gravity_mps2);
                        f.record_steps(self.smoother.is_some());
                        self.eskf = Some(f);
                    }
                }
            }
            self.q = init.attitude;
            self.local_field = init.field_ut;
            self.nav.zero_velocity();
            self.in_attitude_reset = false;
            self.soft_still = false;
            if let Some(kf) = self.acc_kf.as_mut() {
                kf.reset();
            }
        }
        if p.calibrating {
            self.stats.outputs += 1;
            self.stats.still_outputs += 1;
            return Output {
                index: p.index,
                time_s: p.time_s,
                position_m: self.nav.position,
                velocity_mps: self.nav.velocity,
                acc_nav_mps2: Vector3::zeros(),
                acc_nav_filtered_mps2: Vector3::zeros(),
                attitude: if p.init.is_some() { self.q } else { p.provisional },
                gyr_dps: p.gyr,
                acc_g: p.acc,
                mag_ut: p.mag_filtered,
                still: true,
                silly_still,
                nn_raw: p.nn_raw,
                nn_filtered: p.nn_filtered,
                mag_heading_used: false,
                calibrating: true,
                carried: self.mount.carried(),
                step: None,
                speed_bounded: false,
            };
        }

        if self.cfg.mode == Mode::Eskf {
            return self.stage_b_eskf(p, detector_still, silly_still, p.external_still.is_none());
        }
        let mode = self.cfg.mode;
        let (attitude_reset, zero_velocity) = match mode {
            Mode::Uog => (false, false),
            Mode::Sillystatus => (silly_still, false),
            Mode::Ann => (false, detector_still),
            Mode::AnnSillystatus => (detector_still && silly_still, detector_still),
            Mode::Zupt => (detector_still, detector_still),
            Mode::Eskf => (false, false),
        };
        let state_still = match mode {
            Mode::Uog | Mode::Sillystatus => silly_still,
            Mode::Zupt | Mode::Ann | Mode::AnnSillystatus | Mode::Eskf => detector_still,
        };

        // soft recalibration of the gyro bias over SillyStatus still periods
        // (the eskf mode estimates the bias in the filter instead)
        if self.cfg.calibration.soft {
            if silly_still {
                self.soft.push_still(&p.gyr_uncorrected, p.dt);
                self.soft_still = true;
            } else if self.soft_still {
                self.soft_still = false;
                if let Some(b) = self.soft.end_still(&self.startup_bias) {
                    self.gyro_bias = b;
                }
            }
        }

        let singular = attitude::x_axis_within(&self.q, self.singular_cos);
        if singular {
            self.stats.singular_samples += 1;
        }
        let decl = self.cfg.calibration.declination_deg.to_radians();
        let gated_mag = self.gated_mag(p);
        let mut mag_heading_used = false;
        let acc_for_nav;
        if attitude_reset {
            if !self.in_attitude_reset {
                self.in_attitude_reset = true;
                self.still_acc_sum = Vector3::zeros();
                self.still_n = 0;
            }
            self.still_acc_sum += p.acc;
            self.still_n += 1;
            let mean = self.still_acc_sum / self.still_n as f64;
            if singular {
                self.q = attitude::correct_tilt(&self.q, &mean);
            } else {
                let flat = attitude::remove_yaw(&attitude::tilt_from_accel(&mean));
                let mag_yaw = if self.cfg.attitude.mag_heading == MagHeading::Never {
                    None
                } else {
                    gated_mag.and_then(|m| attitude::yaw_from_mag(&flat, &m, decl))
                };
                let yaw = match mag_yaw {
                    Some(y) => {
                        mag_heading_used = true;
                        self.stats.mag_heading_updates += 1;
                        y
                    }
                    None => attitude::yaw_of(&self.q),
                };
                self.q = attitude::with_yaw(&flat, yaw);
            }
            // the still sample's specific force is taken as exactly gravity
            acc_for_nav = self.q.inverse() * Vector3::z();
        } else {
            self.in_attitude_reset = false;
            let omega = p.gyr.map(f64::to_radians);
            self.q = attitude::integrate_gyro(&self.q, &omega, p.dt);
            if self.cfg.attitude.mag_heading == MagHeading::Always && !singular {
                let flat = attitude::remove_yaw(&self.q);
                if let Some(y) = gated_mag.and_then(|m| attitude::yaw_from_mag(&flat, &m, decl)) {
                    self.q = attitude::with_yaw(&flat, y);
                    mag_heading_used = true;
                }
            }
            acc_for_nav = p.acc;
        }

        let a_nav = linear_acceleration(&self.q, &acc_for_nav, self.cfg.strapdown.gravity_mps2);
        let mut a_used = match self.acc_kf.as_mut() {
            Some(kf) => kf.update(&a_nav),
            None => a_nav,
        };
        if zero_velocity {
            a_used = Vector3::zeros();
            self.nav.zero_velocity();
        } else {
            self.nav.step(&a_used, p.dt);
        }

        self.navigated_output(
            p,
            Navigated {
                position_m: self.nav.position,
                velocity_mps: self.nav.velocity,
                acc_nav_mps2: a_nav,
                acc_nav_filtered_mps2: a_used,
                attitude: self.q,
                still: state_still,
                silly_still,
                mag_heading_used,
            },
        )
    }

    /// The output of a navigated sample (past the start-up calibration),
    /// counted in the stats; the mount's position comes after
    /// ([`Engine::compose_mount`]).
    pub(super) fn navigated_output(&mut self, p: &Pending, n: Navigated) -> Output {
        self.stats.outputs += 1;
        if n.still {
            self.stats.still_outputs += 1;
        }
        Output {
            index: p.index,
            time_s: p.time_s,
            position_m: n.position_m,
            velocity_mps: n.velocity_mps,
            acc_nav_mps2: n.acc_nav_mps2,
            acc_nav_filtered_mps2: n.acc_nav_filtered_mps2,
            attitude: n.attitude,
            gyr_dps: p.gyr,
            acc_g: p.acc,
            mag_ut: p.mag_filtered,
            still: n.still,
            silly_still: n.silly_still,
            nn_raw: p.nn_raw,
            nn_filtered: p.nn_filtered,
            mag_heading_used: n.mag_heading_used,
            calibrating: false,
            carried: self.mount.carried(),
            step: None,
            speed_bounded: false,
        }
    }
}

/// What a navigated sample's output takes from its stage B.
pub(super) struct Navigated {
    pub position_m: Vector3<f64>,
    pub velocity_mps: Vector3<f64>,
    pub acc_nav_mps2: Vector3<f64>,
    pub acc_nav_filtered_mps2: Vector3<f64>,
    pub attitude: UnitQuaternion<f64>,
    pub still: bool,
    pub silly_still: bool,
    pub mag_heading_used: bool,
}
