//! The experiments of the thesis' chapter 8 as scripts.

use super::trajectory::Script;
use std::fmt;
use std::str::FromStr;

/// A simulated experiment (thesis chapter 8, plus shaking of Figure 4.17).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Scenario {
    /// Case I (8.1): still on a table, not quite level (4.4.1: elevation 9.2°, bank −1.6°).
    Table,
    /// Case II (8.2): still in the hand: tremor and slow sway of a few mm / mrad.
    Hand,
    /// Case III (8.3): step and stop on the 4 m square A→B→C→D→A of Table 8.7,
    /// 0.8 m steps with still phases between them, 40 steps, back at A.
    StepAndStop,
    /// Case IV (8.4): walking interrupted by stops: north in double steps (5×),
    /// turn, south in triple steps (3×); ends one step north of the start.
    Discontinuous,
    /// Case V (8.5): still, then continuous walking 24 m out, turn, 24 m back, still.
    Fluent,
    /// Still – shake – still, twice (Figure 4.17); saturates the accelerometer.
    Shaking,
    /// Not in the thesis: step and stop up a flight of stairs, 12 steps of
    /// 0.17 m rise and 0.28 m run (2.04 m up), then 5 level steps of 0.8 m on
    /// the landing, still phases between the steps (the vertical channel,
    /// `eskf.filter.stance_height`, must not flatten the climb).
    Stairs,
    /// Calibration (4.4.3, B.3): the unit turned in the hand through the 26
    /// directions of gravity of a cube (faces, edges, corners: pitch −90°, −45°,
    /// 0°, 45°, 90° × roll in 45° steps) and held still 2.5 s in each, for
    /// `ins-cli calibrate`.
    Tumble,
}

impl Scenario {
    /// All scenarios, in chapter order.
    pub const ALL: [Scenario; 8] = [
        Scenario::Table,
        Scenario::Hand,
        Scenario::StepAndStop,
        Scenario::Discontinuous,
        Scenario::Fluent,
        Scenario::Shaking,
        Scenario::Tumble,
        Scenario::Stairs,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Table => "table",
            Scenario::Hand => "hand",
            Scenario::StepAndStop => "step-and-stop",
            Scenario::Discontinuous => "discontinuous",
            Scenario::Fluent => "fluent",
            Scenario::Shaking => "shaking",
            Scenario::Tumble => "tumble",
            Scenario::Stairs => "stairs",
        }
    }

    /// Whether the unit is held in the hand (tremor, sway, lever arm).
    pub fn hand_held(self) -> bool {
        self != Scenario::Table
    }

    /// Mean (roll, pitch) of the unit, degrees. Table: 4.4.1 (BK −1.60°, EL
    /// 9.22°); in the hand: the initial tilts of Table 8.8 (−1.71°, −5.92°).
    pub fn tilt_deg(self) -> [f64; 2] {
        match self {
            Scenario::Table => [-1.597_682, 9.219_442],
            _ => [-1.71, -5.92],
        }
    }

    /// The scripted motion. Its end is the scenario's default duration.
    pub(crate) fn script(self) -> Script {
        match self {
            Scenario::Table => {
                let mut s = Script::new(0.128_828);
                s.still(120.0);
                s
            }
            Scenario::Hand => {
                let mut s = Script::new(30.0);
                s.still(120.0);
                s
            }
            Scenario::StepAndStop => {
                // 2 laps × 4 sides × 5 steps of 0.8 m = 40 steps, 32 m (Table 8.8).
                let mut s = Script::new(30.0);
                s.still(5.0);
                for lap in 0..2 {
                    for side in 0..4 {
                        if lap + side > 0 {
                            s.turn(90.0, 1.5).still(1.0);
                        }
                        for _ in 0..5 {
                            s.walk(0.8, 1, 1.0).still(1.2);
                        }
                    }
                }
                // face A→B again, so the unit is exactly back at its start
                s.turn(90.0, 1.5).still(3.8);
                s
            }
            Scenario::Discontinuous => {
                let mut s = Script::new(0.0);
                s.still(5.0);
                for _ in 0..5 {
                    s.walk(1.6, 2, 1.6).still(2.0);
                }
                s.turn(180.0, 2.0).still(2.0);
                for _ in 0..3 {
                    s.walk(2.4, 3, 2.4).still(2.0);
                }
                s.still(3.0);
                s
            }
            Scenario::Fluent => {
                let mut s = Script::new(30.0);
                s.still(10.0)
                    .walk(24.0, 30, 16.5)
                    .turn(180.0, 2.0)
                    .walk(24.0, 30, 16.5)
                    .turn(180.0, 2.0)
                    .still(10.0);
                s
            }
            Scenario::Stairs => {
                let mut s = Script::new(30.0);
                s.still(5.0);
                for _ in 0..STAIR_STEPS {
                    s.climb(STAIR_RUN_M, STAIR_RISE_M, 1, 1.0).still(1.2);
                }
                for _ in 0..5 {
                    s.walk(0.8, 1, 1.0).still(1.2);
                }
                s.still(3.0);
                s
            }
            Scenario::Shaking => {
                let mut s = Script::new(30.0);
                s.still(10.0).shake(5.0).still(10.0).shake(5.0).still(10.0);
                s
            }
            Scenario::Tumble => {
                let mut s = Script::new(30.0);
                s.still(5.0);
                for (roll, pitch) in TUMBLE_POSES {
                    s.reorient(roll, pitch, 1.5).still(2.5);
                }
                s.reorient(360.0, 0.0, 1.5).still(3.0);
                s
            }
        }
    }

    /// Default duration, s (the end of the scripted motion).
    pub fn default_duration_s(self) -> f64 {
        self.script().end()
    }
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Steps of the flight of [`Scenario::Stairs`].
pub const STAIR_STEPS: u32 = 12;
/// Rise of one stair, m.
pub const STAIR_RISE_M: f64 = 0.17;
/// Run (tread) of one stair, m.
pub const STAIR_RUN_M: f64 = 0.28;

/// The poses of [`Scenario::Tumble`] after the flat start, (roll, pitch)
/// degrees: gravity in body axes is (−sin θ, sin φ cos θ, cos φ cos θ), so the
/// θ = 0 ring gives the 8 directions with x = 0, the θ = ±45° rings the 16
/// with x ≠ 0 and y or z ≠ 0, and θ = ±90° the two x faces: all 26 bins.
const TUMBLE_POSES: [(f64, f64); 25] = [
    (45.0, 0.0),
    (90.0, 0.0),
    (135.0, 0.0),
    (180.0, 0.0),
    (225.0, 0.0),
    (270.0, 0.0),
    (315.0, 0.0),
    (315.0, 45.0),
    (270.0, 45.0),
    (225.0, 45.0),
    (180.0, 45.0),
    (135.0, 45.0),
    (90.0, 45.0),
    (45.0, 45.0),
    (0.0, 45.0),
    (0.0, 90.0),
    (0.0, -45.0),
    (45.0, -45.0),
    (90.0, -45.0),
    (135.0, -45.0),
    (180.0, -45.0),
    (225.0, -45.0),
    (270.0, -45.0),
    (315.0, -45.0),
    (315.0, -90.0),
];

/// Error parsing a [`Scenario`] name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown scenario {0:?}; expected one of table, hand, step-and-stop, discontinuous, fluent, shaking, tumble, stairs"
)]
pub struct ScenarioError(pub String);

impl FromStr for Scenario {
    type Err = ScenarioError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Scenario::ALL.into_iter().find(|c| c.name() == s).ok_or_else(|| ScenarioError(s.to_string()))
    }
}
