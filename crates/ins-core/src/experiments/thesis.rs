//! The thesis' own results of chapter 8, transcribed from the text
//! (`../shared/seed/thesis-neural-networks-in-ins.txt`, sections 8.1–8.4), so
//! that every regenerated table can print them side by side.
//!
//! Transcription rules:
//! - numbers exactly as printed, including the thesis' inconsistencies (they
//!   are the reference, not something to correct): e.g. Table 8.8 gives the UOG
//!   |p₂D| after three steps as 8.81 m where its own p₁x, p₁y give 13.76 m, and
//!   its "expected" heading is −30° initially but +30° after three steps on the
//!   same side of the square;
//! - `>999` is [`Value::Above`]`(999.0)`, `NA` is [`Value::NotAvailable`];
//! - a row the thesis does not print is absent (Table 8.3 prints only Δv and Δs:
//!   "because of the zero values ... the absolute values are presented in the
//!   third table only").
//!
//! Axes. Tables 8.1–8.6 give x, y, z without naming them; the text says the
//! velocity and position are in ENU. Table 8.7 gives positions as (North, East,
//! 0). Table 8.8 uses x = North, y = −East ("the direction to the East (y-axis
//! of the IMU) is negative. That is reason why the minus is present"), z = Up,
//! and a heading α that is the negative azimuth of the unit's x axis. Case IV
//! (8.4) is given in words (North, West, Down).

/// One number as printed in the thesis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A number.
    Num(f64),
    /// Printed as `>X` (the Tracker's display overflowed).
    Above(f64),
    /// Printed as `NA`.
    NotAvailable,
}

impl Value {
    /// The number, if there is one.
    pub fn num(self) -> Option<f64> {
        match self {
            Value::Num(x) => Some(x),
            _ => None,
        }
    }
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Num(x) => write!(f, "{x}"),
            Value::Above(x) => write!(f, ">{x}"),
            Value::NotAvailable => f.write_str("NA"),
        }
    }
}

use Value::{Above, NotAvailable as NA, Num};

/// The sampling times of Tables 8.1–8.6, s.
pub const TIMES_S: [f64; 5] = [5.0, 10.0, 30.0, 60.0, 120.0];

/// The rows of a time table (Tables 8.1–8.6), in the thesis' order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TimeRow {
    /// v in x-axis, m/s.
    Vx,
    /// v in y-axis, m/s.
    Vy,
    /// v in z-axis, m/s.
    Vz,
    /// Δv = |v|, m/s.
    Dv,
    /// s in x-axis, m.
    Sx,
    /// s in y-axis, m.
    Sy,
    /// s in z-axis, m.
    Sz,
    /// Δs = |s|, m.
    Ds,
}

impl TimeRow {
    /// All rows, in the thesis' order.
    pub const ALL: [TimeRow; 8] = [
        TimeRow::Vx,
        TimeRow::Vy,
        TimeRow::Vz,
        TimeRow::Dv,
        TimeRow::Sx,
        TimeRow::Sy,
        TimeRow::Sz,
        TimeRow::Ds,
    ];

    /// The thesis' row label.
    pub fn label(self) -> &'static str {
        match self {
            TimeRow::Vx => "v in x-axis [m/s]",
            TimeRow::Vy => "v in y-axis [m/s]",
            TimeRow::Vz => "v in z-axis [m/s]",
            TimeRow::Dv => "Δv [m/s]",
            TimeRow::Sx => "s in x-axis [m]",
            TimeRow::Sy => "s in y-axis [m]",
            TimeRow::Sz => "s in z-axis [m]",
            TimeRow::Ds => "Δs [m]",
        }
    }
}

/// A transcribed time table: its number, caption, and rows at [`TIMES_S`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeTable {
    /// Thesis table number, e.g. `"8.1"`.
    pub number: &'static str,
    /// The thesis' caption.
    pub caption: &'static str,
    /// The rows printed, with their values at 5, 10, 30, 60 and 120 s.
    pub rows: &'static [(TimeRow, [Value; 5])],
}

impl TimeTable {
    /// The row, if the thesis prints it.
    pub fn row(&self, r: TimeRow) -> Option<&[Value; 5]> {
        self.rows.iter().find(|(k, _)| *k == r).map(|(_, v)| v)
    }
}

const Z5: [Value; 5] = [Num(0.0); 5];

/// TABLE 8.1 Velocity and position, UOG mode still on the table.
pub const TABLE_8_1: TimeTable = TimeTable {
    number: "8.1",
    caption: "Velocity and position, UOG mode still on the table.",
    rows: &[
        (TimeRow::Vx, [Num(-0.012), Num(-0.077), Num(-1.504), Num(-5.812), Num(-24.846)]),
        (TimeRow::Vy, [Num(-0.005), Num(-0.083), Num(-2.259), Num(-10.911), Num(-48.498)]),
        (TimeRow::Vz, [Num(-0.147), Num(-0.351), Num(-1.412), Num(-3.126), Num(-7.882)]),
        (TimeRow::Dv, [Num(0.1475737), Num(0.368808), Num(3.059222), Num(12.75152), Num(55.05911)]),
        (TimeRow::Sx, [Num(-0.012), Num(-0.177), Num(-12.372), Num(-120.881), Num(-936.0)]),
        (TimeRow::Sy, [Num(-0.004), Num(-0.14), Num(-17.331), Num(-202.286), Above(999.0)]),
        (TimeRow::Sz, [Num(-0.213), Num(-1.208), Num(-18.86), Num(-86.95), Num(-403.975)]),
        (TimeRow::Ds, [Num(0.21337526), Num(1.2288991), Num(28.445202), Num(251.1815), Above(999.0)]),
    ],
};

/// TABLE 8.2 Velocity and position, SillyStatus filter used only still on the table.
pub const TABLE_8_2: TimeTable = TimeTable {
    number: "8.2",
    caption: "Velocity and position, SillyStatus filter used only still on the table.",
    rows: &[
        (TimeRow::Vx, Z5),
        (TimeRow::Vy, Z5),
        (TimeRow::Vz, Z5),
        (TimeRow::Dv, Z5),
        (TimeRow::Sx, [Num(0.0), Num(0.0), Num(0.0), Num(0.001), Num(0.001)]),
        (TimeRow::Sy, Z5),
        (TimeRow::Sz, [Num(0.0), Num(0.0), Num(0.0), Num(-0.001), Num(-0.001)]),
        (TimeRow::Ds, [Num(0.0), Num(0.0), Num(0.0), Num(0.0014142), Num(0.0014142)]),
    ],
};

/// TABLE 8.3 Velocity and position, ANN applied still on the table (Δv and Δs only).
pub const TABLE_8_3: TimeTable = TimeTable {
    number: "8.3",
    caption: "Velocity and position, ANN applied still on the table.",
    rows: &[(TimeRow::Dv, Z5), (TimeRow::Ds, Z5)],
};

/// TABLE 8.4 Velocity and position, UOG mode still in the hand.
pub const TABLE_8_4: TimeTable = TimeTable {
    number: "8.4",
    caption: "Velocity and position, UOG mode still in the hand.",
    rows: &[
        (TimeRow::Vx, [Num(0.046), Num(0.358), Num(3.264), Num(10.72), Num(45.923)]),
        (TimeRow::Vy, [Num(0.038), Num(0.197), Num(2.161), Num(9.677), Num(34.569)]),
        (TimeRow::Vz, [Num(-0.094), Num(-0.382), Num(-1.48), Num(-3.301), Num(-8.518)]),
        (TimeRow::Dv, [Num(0.111337), Num(0.559372), Num(4.184975), Num(14.81416), Num(58.10761)]),
        (TimeRow::Sx, [Num(0.036), Num(0.959), Num(32.02), Num(239.678), Above(999.0)]),
        (TimeRow::Sy, [Num(0.027), Num(0.569), Num(22.346), Num(187.27), Above(999.0)]),
        (TimeRow::Sz, [Num(-0.08), Num(-1.313), Num(-20.272), Num(-92.479), Num(-443.554)]),
        (TimeRow::Ds, [Num(0.0917878), Num(1.7226175), Num(43.995205), Num(317.91188), Above(999.0)]),
    ],
};

/// TABLE 8.5 Velocity and position, SillyStatus filter used only still in the hand.
pub const TABLE_8_5: TimeTable = TimeTable {
    number: "8.5",
    caption: "Velocity and position, SillyStatus filter used only still in the hand.",
    rows: &[
        (TimeRow::Vx, [Num(0.0), Num(-0.006), Num(-0.012), Num(-0.01), Num(0.0)]),
        (TimeRow::Vy, [Num(0.0), Num(-0.005), Num(-0.005), Num(-0.01), Num(0.0)]),
        (TimeRow::Vz, [Num(0.0), Num(-0.008), Num(-0.004), Num(-0.006), Num(0.0)]),
        (TimeRow::Dv, [Num(0.0), Num(0.01118), Num(0.013601), Num(0.015362), Num(0.0)]),
        (TimeRow::Sx, [Num(0.001), Num(-0.015), Num(-0.203), Num(-0.506), Num(-2.042)]),
        (TimeRow::Sy, [Num(0.001), Num(-0.004), Num(-0.149), Num(-0.421), Num(-1.495)]),
        (TimeRow::Sz, [Num(-0.002), Num(-0.017), Num(-0.162), Num(-0.308), Num(-0.892)]),
        (TimeRow::Ds, [Num(0.002449), Num(0.023022), Num(0.299423), Num(0.726733), Num(2.683366)]),
    ],
};

/// TABLE 8.6 Velocity and position, ANN applied still in the hand.
pub const TABLE_8_6: TimeTable = TimeTable {
    number: "8.6",
    caption: "Velocity and position, ANN applied still in the hand.",
    rows: &[
        (TimeRow::Vx, [Num(0.0), Num(0.0), Num(0.0), Num(-0.004), Num(0.0)]),
        (TimeRow::Vy, [Num(0.0), Num(0.0), Num(0.0), Num(-0.005), Num(0.0)]),
        (TimeRow::Vz, [Num(0.0), Num(-0.001), Num(0.0), Num(-0.001), Num(0.0)]),
        (TimeRow::Dv, [Num(0.0), Num(0.001), Num(0.0), Num(0.006481), Num(0.0)]),
        (TimeRow::Sx, [Num(0.0), Num(-0.001), Num(-0.004), Num(-0.013), Num(-0.169)]),
        (TimeRow::Sy, [Num(0.0), Num(0.0), Num(-0.005), Num(-0.014), Num(-0.128)]),
        (TimeRow::Sz, [Num(-0.001), Num(-0.001), Num(-0.009), Num(-0.017), Num(-0.077)]),
        (TimeRow::Ds, [Num(0.001), Num(0.001414), Num(0.011045), Num(0.025573), Num(0.225553)]),
    ],
};

/// One row of TABLE 8.7 Positions of Step and Stop measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SquarePart {
    /// "square part", e.g. `"1. A => B"`.
    pub part: &'static str,
    /// "length sum", m.
    pub length_sum_m: f64,
    /// The corner at the start of the part.
    pub corner: char,
    /// Its "position vector", m, as (North, East, 0).
    pub position_ne_m: [f64; 3],
    /// Azimuth of the part, degrees.
    pub azimuth_deg: f64,
}

/// TABLE 8.7 Positions of Step and Stop measurement.
pub const TABLE_8_7: [SquarePart; 4] = [
    SquarePart {
        part: "1. A => B",
        length_sum_m: 4.0,
        corner: 'A',
        position_ne_m: [0.0, 0.0, 0.0],
        azimuth_deg: 30.0,
    },
    SquarePart {
        part: "2. B => C",
        length_sum_m: 8.0,
        corner: 'B',
        position_ne_m: [3.464, 2.000, 0.0],
        azimuth_deg: 120.0,
    },
    SquarePart {
        part: "3. C => D",
        length_sum_m: 12.0,
        corner: 'C',
        position_ne_m: [1.464, 5.464, 0.0],
        azimuth_deg: 210.0,
    },
    SquarePart {
        part: "4. D => A",
        length_sum_m: 16.0,
        corner: 'D',
        position_ne_m: [-2.000, 3.464, 0.0],
        azimuth_deg: 300.0,
    },
];

/// The rows of TABLE 8.8, in the thesis' order (axes: x North, y −East, z Up).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StepRow {
    /// Heading α, degrees: the negative azimuth of the unit's x axis.
    Heading,
    /// Tilt about the x axis φ (roll), degrees.
    TiltX,
    /// Tilt about the y axis θ (pitch), degrees.
    TiltY,
    /// Linear acceleration, x (North), m/s².
    Ax,
    /// Linear acceleration, y (−East), m/s².
    Ay,
    /// Linear acceleration, z (Up), m/s².
    Az,
    /// Velocity, x, m/s.
    Vx,
    /// Velocity, y, m/s.
    Vy,
    /// Velocity, z, m/s.
    Vz,
    /// Position, x, m.
    Px,
    /// Position, y, m.
    Py,
    /// Position, z, m.
    Pz,
    /// Horizontal distance from the start, m (8.3.1).
    P2d,
    /// 3D distance from the start, m (8.3.2).
    P3d,
    /// Length of the horizontal track, m (8.3.3).
    S2d,
    /// Mean step length |s₂D| / steps, m (8.3.4).
    StepLength,
}

impl StepRow {
    /// All rows, in the thesis' order.
    pub const ALL: [StepRow; 16] = [
        StepRow::Heading,
        StepRow::TiltX,
        StepRow::TiltY,
        StepRow::Ax,
        StepRow::Ay,
        StepRow::Az,
        StepRow::Vx,
        StepRow::Vy,
        StepRow::Vz,
        StepRow::Px,
        StepRow::Py,
        StepRow::Pz,
        StepRow::P2d,
        StepRow::P3d,
        StepRow::S2d,
        StepRow::StepLength,
    ];

    /// The initial block prints the attitude rows only.
    pub const INITIAL: [StepRow; 3] = [StepRow::Heading, StepRow::TiltX, StepRow::TiltY];

    /// The thesis' label (its subscripts dropped).
    pub fn label(self) -> &'static str {
        match self {
            StepRow::Heading => "heading α [°]",
            StepRow::TiltX => "tilt, x-axis φ [°]",
            StepRow::TiltY => "tilt, y-axis θ [°]",
            StepRow::Ax => "a_x [m/s²]",
            StepRow::Ay => "a_y [m/s²]",
            StepRow::Az => "a_z [m/s²]",
            StepRow::Vx => "v_x [m/s]",
            StepRow::Vy => "v_y [m/s]",
            StepRow::Vz => "v_z [m/s]",
            StepRow::Px => "p_x [m]",
            StepRow::Py => "p_y [m]",
            StepRow::Pz => "p_z [m]",
            StepRow::P2d => "|p_2D| [m]",
            StepRow::P3d => "|p_3D| [m]",
            StepRow::S2d => "|s_2D| [m]",
            StepRow::StepLength => "step length l_avg [m]",
        }
    }
}

/// One block of TABLE 8.8: values for UOG, SillyStatus, ANN applied, expected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepBlock {
    /// The thesis' block title.
    pub title: &'static str,
    /// Steps done (0 for the initial block).
    pub steps: u32,
    /// Rows with `[UOG, SillyStatus, ANN applied, expected]`.
    pub rows: &'static [(StepRow, [Value; 4])],
}

impl StepBlock {
    /// The row, if the block prints it.
    pub fn row(&self, r: StepRow) -> Option<&[Value; 4]> {
        self.rows.iter().find(|(k, _)| *k == r).map(|(_, v)| v)
    }
}

const Z: Value = Num(0.0);

/// TABLE 8.8 Estimated outputs of the system in particular modes.
pub const TABLE_8_8: [StepBlock; 4] = [
    StepBlock {
        title: "INITIAL",
        steps: 0,
        rows: &[
            (StepRow::Heading, [Num(-23.35), Num(-26.38), Num(-27.12), Num(-30.0)]),
            (StepRow::TiltX, [Num(-1.71), Num(-2.17), Num(-1.93), NA]),
            (StepRow::TiltY, [Num(-5.92), Num(-6.74), Num(-6.22), NA]),
        ],
    },
    StepBlock {
        title: "AFTER THREE STEPS (approx. 13 s)",
        steps: 3,
        rows: &[
            (StepRow::Heading, [Num(34.14), Num(38.85), Num(38.89), Num(30.0)]),
            (StepRow::TiltX, [Num(5.37), Num(6.40), Num(6.23), NA]),
            (StepRow::TiltY, [Num(6.59), Num(7.50), Num(8.34), NA]),
            (StepRow::Ax, [Num(0.54), Num(0.09), Num(-0.05), Z]),
            (StepRow::Ay, [Num(-0.42), Num(-0.25), Num(-0.18), Z]),
            (StepRow::Az, [Num(-0.40), Num(0.26), Num(0.26), Z]),
            (StepRow::Vx, [Num(1.42), Num(0.009), Num(-0.001), Z]),
            (StepRow::Vy, [Num(-2.37), Num(-0.014), Num(-0.002), Z]),
            (StepRow::Vz, [Num(-0.80), Num(0.002), Num(0.003), Z]),
            (StepRow::Px, [Num(8.16), Num(3.74), Num(1.95), Num(2.08)]),
            (StepRow::Py, [Num(-11.08), Num(-3.07), Num(-1.05), Num(-1.20)]),
            (StepRow::Pz, [Num(-4.48), Num(-0.84), Num(0.01), Z]),
            (StepRow::P2d, [Num(8.81), Num(4.84), Num(2.21), Num(2.40)]),
            (StepRow::P3d, [Num(9.89), Num(4.91), Num(2.21), Num(2.40)]),
            (StepRow::S2d, [Num(8.81), Num(4.84), Num(2.21), Num(2.40)]),
            (StepRow::StepLength, [Num(2.94), Num(1.61), Num(0.74), Num(0.80)]),
        ],
    },
    StepBlock {
        title: "AFTER 20 STEPS (approx. 60 s)",
        steps: 20,
        rows: &[
            (StepRow::Heading, [Num(18.05), Num(30.53), Num(30.58), Num(30.0)]),
            (StepRow::TiltX, [Num(5.23), Num(2.68), Num(2.89), NA]),
            (StepRow::TiltY, [Num(11.18), Num(8.97), Num(9.21), NA]),
            (StepRow::Ax, [Num(-0.339), Num(-0.022), Num(-0.042), Z]),
            (StepRow::Ay, [Num(-0.547), Num(-0.193), Num(-0.140), Z]),
            (StepRow::Az, [Num(-0.869), Num(-0.64), Num(0.025), Z]),
            (StepRow::Vx, [Num(-13.24), Num(14.01), Num(0.006), Z]),
            (StepRow::Vy, [Num(-3.67), Num(5.930), Num(-0.006), Z]),
            (StepRow::Vz, [Num(-3.62), Num(-5.933), Num(0.002), Z]),
            (StepRow::Px, [Num(-307.6), Num(6.95), Num(0.13), Z]),
            (StepRow::Py, [Num(-227.1), Num(6.33), Num(-0.015), Z]),
            (StepRow::Pz, [Num(-105.9), Num(-5.06), Num(0.18), Z]),
            (StepRow::P2d, [Num(382.4), Num(9.40), Num(0.13), Z]),
            (StepRow::P3d, [Num(396.7), Num(10.68), Num(0.18), Z]),
            (StepRow::S2d, [NA, Num(25.71), Num(16.10), Num(16.00)]),
            (StepRow::StepLength, [NA, Num(1.29), Num(0.81), Num(0.80)]),
        ],
    },
    StepBlock {
        title: "AFTER 40 STEPS (approx. 113 s)",
        steps: 40,
        rows: &[
            (StepRow::Heading, [Num(37.82), Num(32.24), Num(61.62), Num(60.0)]),
            (StepRow::TiltX, [Num(7.99), Num(8.49), Num(8.64), NA]),
            (StepRow::TiltY, [Num(12.41), Num(9.52), Num(9.73), NA]),
            (StepRow::Ax, [Num(0.029), Num(-0.098), Z, Z]),
            (StepRow::Ay, [Num(-0.087), Num(0.400), Z, Z]),
            (StepRow::Az, [Num(-0.176), Num(0.285), Z, Z]),
            (StepRow::Vx, [Num(-25.40), Num(1.99), Z, Z]),
            (StepRow::Vy, [Num(-11.41), Num(0.07), Z, Z]),
            (StepRow::Vz, [Num(-7.44), Num(-0.56), Z, Z]),
            (StepRow::Px, [NA, Num(19.55), Num(0.09), Z]),
            (StepRow::Py, [Num(-961.0), Num(8.84), Num(0.19), Z]),
            (StepRow::Pz, [Num(-442.0), Num(-11.45), Num(0.31), Z]),
            (StepRow::P2d, [NA, Num(21.46), Num(0.21), Z]),
            (StepRow::P3d, [NA, Num(24.32), Num(0.37), Z]),
            (StepRow::S2d, [NA, Num(57.05), Num(30.12), Num(32.0)]),
            (StepRow::StepLength, [NA, Num(1.43), Num(0.75), Num(0.80)]),
        ],
    },
];

/// Case IV in words (8.4), ANN applied: "The position after six steps was
/// 5.28 m in the North direction; 0.3 m in the West direction and 0.8 m in the
/// Down direction", as (North, West, Down), m.
pub const CASE_IV_AFTER_SIX_STEPS_NWD_M: [f64; 3] = [5.28, 0.3, 0.8];

/// Case IV: "The resulted final position was (2.6;-1.55;-2.0) m", in the
/// thesis' axes (x North; the other two as printed), after 50 s.
pub const CASE_IV_FINAL_M: [f64; 3] = [2.6, -1.55, -2.0];

/// Case IV: "expected final position was (1;0;0) m" (1 m North).
pub const CASE_IV_EXPECTED_FINAL_M: [f64; 3] = [1.0, 0.0, 0.0];

/// Case II in words (8.2): "After 2 minutes ... the error about 0.17 m in x-axis,
/// 0.13 m in y-axis and 0.08 m in z-axis. The absolute error in positioning with
/// ANN is then about 0.23 m."
pub const CASE_II_ANN_ERROR_120_S_M: f64 = 0.23;

/// Case III, Table 8.8: the ANN's horizontal distance from A after 40 steps, m.
pub const CASE_III_ANN_P2D_40_STEPS_M: f64 = 0.21;

#[cfg(test)]
mod tests {
    use super::*;

    /// Where the thesis prints Δv and Δs beside the components, they are the
    /// vector norms (except where `>999` hides a component): checks the transcription.
    #[test]
    fn deltas_are_the_norms_of_the_transcribed_components() {
        for t in [TABLE_8_1, TABLE_8_2, TABLE_8_4, TABLE_8_5, TABLE_8_6] {
            for (comps, norm) in [
                ([TimeRow::Vx, TimeRow::Vy, TimeRow::Vz], TimeRow::Dv),
                ([TimeRow::Sx, TimeRow::Sy, TimeRow::Sz], TimeRow::Ds),
            ] {
                for k in 0..5 {
                    let c: Option<Vec<f64>> =
                        comps.iter().map(|r| t.row(*r).and_then(|v| v[k].num())).collect();
                    let (Some(c), Some(n)) = (c, t.row(norm).and_then(|v| v[k].num())) else { continue };
                    let norm_c = c.iter().map(|x| x * x).sum::<f64>().sqrt();
                    // printed components are rounded to 3 decimals (Table 8.4's s at 10 s: 2e-3 off)
                    assert!(
                        (norm_c - n).abs() < 3e-3 + 1e-3 * n,
                        "Table {} {norm:?} at {k}: {norm_c} vs {n}",
                        t.number
                    );
                }
            }
        }
    }

    #[test]
    fn the_square_closes_and_its_corners_follow_the_azimuths() {
        for w in 0..4 {
            let a = TABLE_8_7[w];
            let b = TABLE_8_7[(w + 1) % 4];
            let az = a.azimuth_deg.to_radians();
            let want = [a.position_ne_m[0] + 4.0 * az.cos(), a.position_ne_m[1] + 4.0 * az.sin()];
            assert!(
                (want[0] - b.position_ne_m[0]).abs() < 1e-3 && (want[1] - b.position_ne_m[1]).abs() < 1e-3
            );
        }
        // Table 8.8's expected position after three steps: 2.4 m at 30°, as (N, −E)
        let exp = TABLE_8_8[1].row(StepRow::Px).unwrap()[3].num().unwrap();
        let exp_y = TABLE_8_8[1].row(StepRow::Py).unwrap()[3].num().unwrap();
        assert!((exp - 2.4 * 30f64.to_radians().cos()).abs() < 5e-3);
        assert!((exp_y + 2.4 * 30f64.to_radians().sin()).abs() < 5e-3);
    }
}
