//! Ground-truth motion: scripted segments (still, walk, turn, shake) of a walker
//! holding the unit, plus hand tremor and sway, written as [`Jet`] formulas so
//! that position, velocity and acceleration (and attitude and body angular rate)
//! are mutually exact.
//!
//! Frames: navigation ENU with the origin at the unit's position at t = 0;
//! body frame RPY as in the engine (x forward, z up when flat, so a flat unit at
//! rest measures +1 g on z). The attitude is the ZYX composition
//! `Rz(yaw) · Ry(pitch) · Rx(roll)` (nalgebra's `from_euler_angles(roll, pitch,
//! yaw)`); it rotates body vectors into ENU. Yaw is counter-clockwise from East,
//! azimuth clockwise from North: `yaw = 90° − azimuth`.

use super::jet::{Jet, envelope, min_jerk, progress};
use super::rng::Rng;
use nalgebra::{UnitQuaternion, Vector3};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The true state of the unit at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// Time from the start of the simulation, s.
    pub time_s: f64,
    /// Position in ENU, m, relative to the unit's position at t = 0.
    pub position: Vector3<f64>,
    /// Velocity in ENU, m/s.
    pub velocity: Vector3<f64>,
    /// Acceleration in ENU (kinematic, gravity not included), m/s².
    pub acceleration: Vector3<f64>,
    /// Attitude: rotates body vectors into ENU.
    pub attitude: UnitQuaternion<f64>,
    /// Angular rate of the body relative to the navigation frame, in body axes, rad/s.
    pub angular_rate: Vector3<f64>,
    /// No intentional motion (the walker stands still; the hand may still tremble).
    pub still: bool,
    /// The walker presses the button: set during every intentional motion
    /// (steps, turns, shaking), the thesis' labelling of moving samples.
    pub button: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Motion {
    Still,
    /// Walk `distance` metres straight ahead in `steps` steps, climbing
    /// `rise` metres (0 on a level floor; a flight of stairs otherwise).
    Walk {
        distance: f64,
        steps: u32,
        rise: f64,
    },
    /// Turn on the spot by `delta` radians of yaw (negative = clockwise = right).
    Turn {
        delta: f64,
    },
    /// Shake the unit vigorously in place.
    Shake,
    /// Turn the unit in the hand to another (roll, pitch) pose: add `roll` and
    /// `pitch` radians to the pose offset (calibration, 4.4.3).
    Reorient {
        roll: f64,
        pitch: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    t0: f64,
    t1: f64,
    /// Walker position (E, N) at the start of the segment.
    pos: [f64; 2],
    /// Height of the floor the walker stands on at the start of the segment, m.
    height: f64,
    /// Walker yaw at the start of the segment.
    yaw: f64,
    /// (roll, pitch) offset of the unit at the start of the segment, rad.
    orient: [f64; 2],
    motion: Motion,
}

/// Sum of sinusoids `Σ a·sin(2π f t + φ)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Wave {
    parts: [(f64, f64, f64); 4],
}

impl Wave {
    fn eval(&self, t: Jet) -> Jet {
        self.parts.iter().fold(Jet::c(0.0), |acc, &(a, f, phi)| acc + ((t * (TAU * f)) + phi).sin() * a)
    }
}

/// Physiological tremor and postural sway of a hand-held unit: per axis two
/// tremor lines in 8–12 Hz and two sway lines in 0.1–0.4 Hz with seeded
/// frequencies and phases. Amplitudes: see `docs/simulator.md`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct HandMotion {
    pos: [Wave; 3],
    ang: [Wave; 3],
}

/// Tremor displacement amplitude per line, m (acceleration ≈ 0.05 m/s² per
/// line at 10 Hz). Chosen with [`TREMOR_ANG_RAD`] so that the thesis' SillyStatus
/// limits (0.01 g, 2 °/s) are crossed now and then in the hand, as observed in 8.2.
const TREMOR_POS_M: f64 = 12e-6;
/// Tremor rotation amplitude per line, rad (≈ 0.5 °/s per line at 10 Hz).
const TREMOR_ANG_RAD: f64 = 1.5e-4;
/// Sway displacement amplitude per line, m.
const SWAY_POS_M: f64 = 2e-3;
/// Sway rotation amplitude per line, rad.
const SWAY_ANG_RAD: f64 = 2e-3;

impl HandMotion {
    fn new(rng: &mut Rng, tremor_scale: f64) -> HandMotion {
        let mut wave = |tremor: f64, sway: f64| {
            let tremor = tremor * tremor_scale;
            let mut line =
                |a: f64, lo: f64, hi: f64| (a, lo + (hi - lo) * rng.uniform(), TAU * rng.uniform());
            Wave {
                parts: [
                    line(tremor, 8.0, 12.0),
                    line(tremor, 8.0, 12.0),
                    line(sway, 0.1, 0.4),
                    line(sway, 0.1, 0.4),
                ],
            }
        };
        let pos =
            [wave(TREMOR_POS_M, SWAY_POS_M), wave(TREMOR_POS_M, SWAY_POS_M), wave(TREMOR_POS_M, SWAY_POS_M)];
        let ang = [
            wave(TREMOR_ANG_RAD, SWAY_ANG_RAD),
            wave(TREMOR_ANG_RAD, SWAY_ANG_RAD),
            wave(TREMOR_ANG_RAD, SWAY_ANG_RAD),
        ];
        HandMotion { pos, ang }
    }
}

/// Step bounce (peak-to-peak vertical motion per step), m.
const STEP_BOUNCE_M: f64 = 0.03;
/// Lateral sway per stride (left–right), m.
const STEP_SWAY_M: f64 = 0.015;
/// Speed surge per step, relative to the cruise speed.
const STEP_SURGE: f64 = 0.15;
/// Pitch / roll / yaw wobble of the hand per step, rad.
const STEP_WOBBLE_RAD: [f64; 3] = [0.026, 0.035, 0.035];
/// Shaking: displacement amplitudes (E, N, U), m, and frequencies, Hz.
const SHAKE_POS: [(f64, f64); 3] = [(0.05, 3.1), (0.04, 2.7), (0.06, 3.4)];
/// Shaking: rotation amplitudes (roll, pitch, yaw), rad, and frequencies, Hz.
const SHAKE_ANG: [(f64, f64); 3] = [(0.44, 2.3), (0.35, 2.9), (0.52, 2.6)];

/// Builds a script of segments.
#[derive(Debug, Clone)]
pub(crate) struct Script {
    segments: Vec<Segment>,
    t: f64,
    pos: [f64; 2],
    height: f64,
    yaw: f64,
    orient: [f64; 2],
}

impl Script {
    /// Start at the origin facing `azimuth_deg`.
    pub(crate) fn new(azimuth_deg: f64) -> Script {
        Script {
            segments: Vec::new(),
            t: 0.0,
            pos: [0.0, 0.0],
            height: 0.0,
            yaw: FRAC_PI_2 - azimuth_deg.to_radians(),
            orient: [0.0, 0.0],
        }
    }

    fn push(&mut self, duration: f64, motion: Motion) -> &mut Script {
        let seg = Segment {
            t0: self.t,
            t1: self.t + duration,
            pos: self.pos,
            height: self.height,
            yaw: self.yaw,
            orient: self.orient,
            motion,
        };
        self.t += duration;
        match motion {
            Motion::Walk { distance, rise, .. } => {
                self.pos[0] += distance * self.yaw.cos();
                self.pos[1] += distance * self.yaw.sin();
                self.height += rise;
            }
            Motion::Turn { delta } => self.yaw += delta,
            Motion::Reorient { roll, pitch } => {
                self.orient[0] += roll;
                self.orient[1] += pitch;
            }
            Motion::Still | Motion::Shake => {}
        }
        self.segments.push(seg);
        self
    }

    /// Stand still.
    pub(crate) fn still(&mut self, duration: f64) -> &mut Script {
        self.push(duration, Motion::Still)
    }

    /// Walk straight ahead.
    pub(crate) fn walk(&mut self, distance: f64, steps: u32, duration: f64) -> &mut Script {
        self.push(duration, Motion::Walk { distance, steps: steps.max(1), rise: 0.0 })
    }

    /// Walk straight ahead up (`rise` > 0) or down a flight of stairs:
    /// `steps` steps covering `distance` metres and climbing `rise` metres.
    pub(crate) fn climb(&mut self, distance: f64, rise: f64, steps: u32, duration: f64) -> &mut Script {
        self.push(duration, Motion::Walk { distance, steps: steps.max(1), rise })
    }

    /// Turn on the spot by `delta_deg` of azimuth (positive = clockwise = right turn).
    pub(crate) fn turn(&mut self, delta_azimuth_deg: f64, duration: f64) -> &mut Script {
        self.push(duration, Motion::Turn { delta: -delta_azimuth_deg.to_radians() })
    }

    /// Shake in place.
    pub(crate) fn shake(&mut self, duration: f64) -> &mut Script {
        self.push(duration, Motion::Shake)
    }

    /// Turn the unit in the hand (minimum jerk) until its roll and pitch
    /// offsets are `roll_deg` and `pitch_deg`.
    pub(crate) fn reorient(&mut self, roll_deg: f64, pitch_deg: f64, duration: f64) -> &mut Script {
        let roll = roll_deg.to_radians() - self.orient[0];
        let pitch = pitch_deg.to_radians() - self.orient[1];
        self.push(duration, Motion::Reorient { roll, pitch })
    }

    /// End time of the script, s.
    pub(crate) fn end(&self) -> f64 {
        self.t
    }
}

/// What a scripted segment does (public view of the script, for experiments
/// that sample the run at events such as "after three steps").
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SegmentKind {
    /// The walker stands still.
    Still,
    /// Walks `distance_m` straight ahead in `steps` steps, climbing `rise_m`.
    Walk {
        /// Distance, m.
        distance_m: f64,
        /// Steps.
        steps: u32,
        /// Height climbed (stairs), m; 0 on a level floor.
        rise_m: f64,
    },
    /// Turns on the spot by `azimuth_deg` (positive = clockwise = right).
    Turn {
        /// Change of azimuth, degrees.
        azimuth_deg: f64,
    },
    /// Shakes the unit in place.
    Shake,
    /// Turns the unit in the hand to another pose.
    Reorient {
        /// Change of roll, degrees.
        roll_deg: f64,
        /// Change of pitch, degrees.
        pitch_deg: f64,
    },
}

/// One scripted segment: `[t0, t1)` and what happens in it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentInfo {
    /// Start, s.
    pub t0: f64,
    /// End, s.
    pub t1: f64,
    /// The motion.
    pub kind: SegmentKind,
}

/// A ground-truth trajectory (immutable; evaluate at any time).
#[derive(Debug, Clone)]
pub struct Trajectory {
    segments: Vec<Segment>,
    end_pos: [f64; 2],
    end_height: f64,
    end_yaw: f64,
    end_orient: [f64; 2],
    end_t: f64,
    hand: Option<HandMotion>,
    /// Unit position in front of the walker's vertical axis, in the walker's
    /// heading frame (forward, left), m.
    lever: [f64; 2],
    /// Mean roll and pitch of the unit, rad.
    tilt: [f64; 2],
    origin: Vector3<f64>,
}

impl Trajectory {
    /// Build from a script. `hand_held` adds sway and tremor (the tremor's
    /// amplitudes multiplied by `tremor_scale`), seeded by `rng`.
    pub(crate) fn new(
        script: &Script,
        hand_held: bool,
        tremor_scale: f64,
        lever_m: f64,
        tilt_deg: [f64; 2],
        rng: &mut Rng,
    ) -> Trajectory {
        let mut tr = Trajectory {
            segments: script.segments.clone(),
            end_pos: script.pos,
            end_height: script.height,
            end_yaw: script.yaw,
            end_orient: script.orient,
            end_t: script.t,
            hand: hand_held.then(|| HandMotion::new(rng, tremor_scale)),
            lever: [lever_m, 0.0],
            tilt: [tilt_deg[0].to_radians(), tilt_deg[1].to_radians()],
            origin: Vector3::zeros(),
        };
        let (p0, _) = tr.raw(0.0);
        tr.origin = Vector3::new(p0[0].v, p0[1].v, p0[2].v);
        tr
    }

    /// End of the scripted motion, s (the unit stays still afterwards).
    pub fn scripted_end_s(&self) -> f64 {
        self.end_t
    }

    /// The scripted segments, in time order.
    pub fn segments(&self) -> Vec<SegmentInfo> {
        self.segments
            .iter()
            .map(|s| SegmentInfo {
                t0: s.t0,
                t1: s.t1,
                kind: match s.motion {
                    Motion::Still => SegmentKind::Still,
                    Motion::Walk { distance, steps, rise } => {
                        SegmentKind::Walk { distance_m: distance, steps, rise_m: rise }
                    }
                    Motion::Turn { delta } => SegmentKind::Turn { azimuth_deg: -delta.to_degrees() },
                    Motion::Shake => SegmentKind::Shake,
                    Motion::Reorient { roll, pitch } => {
                        SegmentKind::Reorient { roll_deg: roll.to_degrees(), pitch_deg: pitch.to_degrees() }
                    }
                },
            })
            .collect()
    }

    /// Position jets (ENU) and Euler jets (roll, pitch, yaw) at `t`, before the origin shift.
    fn raw(&self, t: f64) -> ([Jet; 3], [Jet; 3]) {
        let (walker, yaw, extra, wobble, orient) = self.walker_motion(t);
        let (c, s) = (yaw.cos(), yaw.sin());
        let [lf, ll] = self.lever;
        let mut pos = [
            walker[0] + c * lf - s * ll + extra[0],
            walker[1] + s * lf + c * ll + extra[1],
            walker[2] + extra[2],
        ];
        let mut euler = [
            Jet::c(self.tilt[0]) + orient[0] + wobble[0],
            Jet::c(self.tilt[1]) + orient[1] + wobble[1],
            yaw + wobble[2],
        ];
        if let Some(h) = &self.hand {
            let tj = Jet { v: t, d: 1.0, dd: 0.0 };
            for k in 0..3 {
                pos[k] = pos[k] + h.pos[k].eval(tj);
                euler[k] = euler[k] + h.ang[k].eval(tj);
            }
        }
        (pos, euler)
    }

    /// The walker at `t`: position (E, N) on the ground, yaw, and the unit's
    /// extra displacement (bounce, sway, shaking), attitude wobble and
    /// (roll, pitch) pose offset.
    fn walker_motion(&self, t: f64) -> ([Jet; 3], Jet, [Jet; 3], [Jet; 3], [Jet; 2]) {
        let i = self.segments.partition_point(|s| s.t1 <= t);
        let seg = self.segments.get(i).copied().unwrap_or(Segment {
            t0: self.end_t,
            t1: f64::INFINITY,
            pos: self.end_pos,
            height: self.end_height,
            yaw: self.end_yaw,
            orient: self.end_orient,
            motion: Motion::Still,
        });
        let zero = Jet::c(0.0);
        let mut walker = [Jet::c(seg.pos[0]), Jet::c(seg.pos[1]), Jet::c(seg.height)];
        let mut extra = [zero; 3];
        let mut yaw = Jet::c(seg.yaw);
        let mut wobble = [zero; 3];
        let mut orient = [Jet::c(seg.orient[0]), Jet::c(seg.orient[1])];
        let span = seg.t1 - seg.t0;
        match seg.motion {
            Motion::Still => {}
            Motion::Walk { distance, steps, rise } => {
                let tau = Jet::normalised(t, seg.t0, span);
                let n = f64::from(steps);
                let r = (1.0 / n).min(0.5);
                let e = envelope(tau, r);
                let phase = tau * (TAU * n);
                let along =
                    progress(tau, r) * distance + e * phase.sin() * (distance * STEP_SURGE / (TAU * n));
                let lateral = e * (tau * (PI * n)).sin() * STEP_SWAY_M;
                let (c, s) = (seg.yaw.cos(), seg.yaw.sin());
                walker[0] = walker[0] + along * c - lateral * s;
                walker[1] = walker[1] + along * s + lateral * c;
                walker[2] = walker[2] + progress(tau, r) * rise;
                extra[2] = e * (Jet::c(1.0) - phase.cos()) * (0.5 * STEP_BOUNCE_M);
                wobble[0] = e * (tau * (PI * n)).sin() * STEP_WOBBLE_RAD[1];
                wobble[1] = e * (phase + 0.4).sin() * STEP_WOBBLE_RAD[0];
                wobble[2] = e * ((tau * (PI * n)) + 1.2).sin() * STEP_WOBBLE_RAD[2];
            }
            Motion::Turn { delta } => {
                let tau = Jet::normalised(t, seg.t0, span);
                yaw = yaw + min_jerk(tau) * delta;
                let e = envelope(tau, 0.5);
                // two small shuffling steps while turning
                extra[2] = e * (Jet::c(1.0) - (tau * (2.0 * TAU)).cos()) * (0.5 * STEP_BOUNCE_M / 3.0);
                wobble[0] = e * (tau * TAU).sin() * (0.5 * STEP_WOBBLE_RAD[1]);
            }
            Motion::Shake => {
                let tau = Jet::normalised(t, seg.t0, span);
                let local = tau * span;
                let e = envelope(tau, 0.1);
                for k in 0..3 {
                    let (a, f) = SHAKE_POS[k];
                    extra[k] = e * (local * (TAU * f)).sin() * a;
                    let (a, f) = SHAKE_ANG[k];
                    wobble[k] = e * ((local * (TAU * f)) + 0.7 * k as f64).sin() * a;
                }
            }
            Motion::Reorient { roll, pitch } => {
                let s = min_jerk(Jet::normalised(t, seg.t0, span));
                orient[0] = orient[0] + s * roll;
                orient[1] = orient[1] + s * pitch;
            }
        }
        (walker, yaw, extra, wobble, orient)
    }

    /// The walker (not the unit) at `t`: its position on the ground (East,
    /// North, floor height) relative to its own start, m, and the azimuth it faces,
    /// degrees in [0, 360). The unit is `lever_arm_m` in front of it, plus the
    /// step bounce, sway and tremor.
    pub fn walker_at(&self, t: f64) -> (Vector3<f64>, f64) {
        let (w, yaw, _, _, _) = self.walker_motion(t);
        (Vector3::new(w[0].v, w[1].v, w[2].v), (90.0 - yaw.v.to_degrees()).rem_euclid(360.0))
    }

    /// The true state at time `t` (seconds from the start).
    pub fn at(&self, t: f64) -> Truth {
        let (p, [roll, pitch, yaw]) = self.raw(t);
        let moving = self
            .segments
            .get(self.segments.partition_point(|s| s.t1 <= t))
            .is_some_and(|s| s.motion != Motion::Still);
        let (sr, cr) = roll.v.sin_cos();
        let (sp, cp) = pitch.v.sin_cos();
        // ZYX Euler kinematics: body rates from Euler rates
        let omega = Vector3::new(
            roll.d - yaw.d * sp,
            pitch.d * cr + yaw.d * sr * cp,
            -pitch.d * sr + yaw.d * cr * cp,
        );
        Truth {
            time_s: t,
            position: Vector3::new(p[0].v, p[1].v, p[2].v) - self.origin,
            velocity: Vector3::new(p[0].d, p[1].d, p[2].d),
            acceleration: Vector3::new(p[0].dd, p[1].dd, p[2].dd),
            attitude: UnitQuaternion::from_euler_angles(roll.v, pitch.v, yaw.v),
            angular_rate: omega,
            still: !moving,
            button: moving,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk_script() -> Script {
        let mut s = Script::new(30.0);
        s.still(1.0).walk(0.8, 1, 1.0).still(0.5).turn(90.0, 1.5).walk(2.4, 3, 2.4).shake(3.0).still(1.0);
        s
    }

    #[test]
    fn double_differentiated_position_is_the_acceleration() {
        let mut rng = Rng::new(1, 0);
        let tr = Trajectory::new(&walk_script(), true, 1.0, 0.3, [-1.7, -5.9], &mut rng);
        let h = 2e-5;
        let mut t = 0.05;
        while t < tr.scripted_end_s() + 1.0 {
            let (m, z, p) = (tr.at(t - h), tr.at(t), tr.at(t + h));
            let v = (p.position - m.position) / (2.0 * h);
            let a = (p.position - 2.0 * z.position + m.position) / (h * h);
            assert!((v - z.velocity).norm() < 1e-6 * (1.0 + v.norm()), "v at {t}: {v} vs {}", z.velocity);
            assert!(
                (a - z.acceleration).norm() < 2e-3 * (1.0 + a.norm()),
                "a at {t}: {a} vs {}",
                z.acceleration
            );
            // the body rate integrates the attitude: q(t+h) ≈ q(t-h) ⊗ exp(ω 2h)
            let dq = m.attitude.inverse() * p.attitude;
            let w = dq.scaled_axis() / (2.0 * h);
            assert!(
                (w - z.angular_rate).norm() < 1e-5 * (1.0 + w.norm()),
                "ω at {t}: {w} vs {}",
                z.angular_rate
            );
            t += 0.0137;
        }
    }

    #[test]
    fn walks_and_turns_land_where_scripted() {
        let mut rng = Rng::new(1, 0);
        let mut s = Script::new(30.0);
        // the 4 m square, one side per segment, right turns, back to A facing 30°
        s.still(1.0);
        for _ in 0..4 {
            s.walk(4.0, 5, 5.0).turn(90.0, 1.5);
        }
        s.still(1.0);
        let tr = Trajectory::new(&s, false, 1.0, 0.3, [0.0, 0.0], &mut rng);
        let b = tr.at(6.0 - 1e-9).position;
        // B = A + 4 m at azimuth 30° (Table 8.7: 3.464 N, 2.000 E)
        assert!((b - Vector3::new(2.0, 3.464_101_6, 0.0)).norm() < 1e-6, "{b}");
        // the walker (not the unit, 0.3 m ahead of it) at B, still facing 30°, then turning right
        let (w, az) = tr.walker_at(6.0 - 1e-9);
        assert!(
            (w - Vector3::new(2.0, 3.464_101_6, 0.0)).norm() < 1e-6 && (az - 30.0).abs() < 1e-9,
            "{w} {az}"
        );
        assert!((tr.walker_at(7.5).1 - 120.0).abs() < 1e-9);
        let segs = tr.segments();
        assert_eq!(segs.len(), 10);
        assert_eq!(segs[1].kind, SegmentKind::Walk { distance_m: 4.0, steps: 5, rise_m: 0.0 });
        assert!(
            matches!(segs[2].kind, SegmentKind::Turn { azimuth_deg } if (azimuth_deg - 90.0).abs() < 1e-9)
        );
        assert!((segs[2].t0 - 6.0).abs() < 1e-12 && (segs[2].t1 - 7.5).abs() < 1e-12);
        let end = tr.at(tr.scripted_end_s() + 10.0);
        assert!(end.position.norm() < 1e-9, "{}", end.position);
        assert!(end.still && !end.button);
        assert!(tr.at(3.0).button && !tr.at(3.0).still);
        assert_eq!(tr.at(0.0).position, Vector3::zeros());
    }
}
