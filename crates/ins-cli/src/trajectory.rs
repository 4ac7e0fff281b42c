//! The trajectory CSV of `ins-cli replay --out` and the run summary.
//!
//! Header (ENU, the default frame), one row per input sample:
//! `time_s,pos_e_m,pos_n_m,pos_u_m,vel_e_mps,vel_n_mps,vel_u_mps,q_w,q_x,q_y,q_z,still,step_len_m,step_heading_deg`.
//! `q` rotates body-frame vectors into the navigation frame; `still` is 0/1;
//! `step_len_m` is the length of the step taken into the position at that row
//! (hand mount; 0 on every other row) and `step_heading_deg` its walking
//! direction as an azimuth, degrees clockwise from north (0 without a step).
//! With `frame = "ned"` the columns are `pos_n_m,pos_e_m,pos_d_m`, … and `q`
//! rotates into NED.

use ins_core::Output;
use ins_core::config::NavFrame;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::Serialize;
use std::io::Write;

/// The exact ENU header.
pub const ENU_HEADER: &str = "time_s,pos_e_m,pos_n_m,pos_u_m,vel_e_mps,vel_n_mps,vel_u_mps,q_w,q_x,q_y,q_z,still,step_len_m,step_heading_deg";
/// The NED header.
pub const NED_HEADER: &str = "time_s,pos_n_m,pos_e_m,pos_d_m,vel_n_mps,vel_e_mps,vel_d_mps,q_w,q_x,q_y,q_z,still,step_len_m,step_heading_deg";

/// ENU → NED (thesis 2.3.1), a proper rotation's worth of axis swap plus flip.
fn enu_to_ned() -> UnitQuaternion<f64> {
    let m = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// Writes trajectory rows.
pub struct TrajectoryWriter<W: Write> {
    out: W,
    frame: NavFrame,
    ned: UnitQuaternion<f64>,
}

impl<W: Write> TrajectoryWriter<W> {
    /// Start a file: writes the header.
    pub fn new(mut out: W, frame: NavFrame) -> std::io::Result<Self> {
        let header = match frame {
            NavFrame::Enu => ENU_HEADER,
            NavFrame::Ned => NED_HEADER,
        };
        writeln!(out, "{header}")?;
        Ok(TrajectoryWriter { out, frame, ned: enu_to_ned() })
    }

    /// Write one output row.
    pub fn write(&mut self, o: &Output) -> std::io::Result<()> {
        let (p, v, q) = match self.frame {
            NavFrame::Enu => (o.position_m, o.velocity_mps, o.attitude),
            NavFrame::Ned => {
                let swap = |x: Vector3<f64>| Vector3::new(x.y, x.x, -x.z);
                (swap(o.position_m), swap(o.velocity_mps), self.ned * o.attitude)
            }
        };
        let (len, az) = match o.step {
            Some(s) => (s.length_m, ins_core::attitude::azimuth_from_yaw(s.heading_rad).to_degrees()),
            None => (0.0, 0.0),
        };
        writeln!(
            self.out,
            "{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.8},{:.8},{:.8},{:.8},{},{:.4},{:.3}",
            o.time_s,
            p.x,
            p.y,
            p.z,
            v.x,
            v.y,
            v.z,
            q.w,
            q.i,
            q.j,
            q.k,
            u8::from(o.still),
            len,
            az
        )
    }

    /// The writer rows go to.
    pub fn get_ref(&self) -> &W {
        &self.out
    }

    /// Flush what was written so far.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }

    /// Flush and return the writer.
    pub fn finish(mut self) -> std::io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Accumulates the run summary while outputs stream by.
#[derive(Debug, Default, Clone)]
pub struct SummaryBuilder {
    first: Option<Vector3<f64>>,
    last: Option<Output>,
    path_2d_m: f64,
    still: u64,
    n: u64,
    first_t: Option<f64>,
}

impl SummaryBuilder {
    /// Add one output.
    pub fn push(&mut self, o: &Output) {
        if let Some(prev) = &self.last {
            let d = o.position_m - prev.position_m;
            self.path_2d_m += d.x.hypot(d.y);
        }
        self.first.get_or_insert(o.position_m);
        self.first_t.get_or_insert(o.time_s);
        self.n += 1;
        self.still += u64::from(o.still);
        self.last = Some(*o);
    }

    /// Final position (navigation frame), if any output.
    pub fn final_position(&self) -> Option<Vector3<f64>> {
        self.last.map(|o| o.position_m)
    }

    /// 2D path length so far, m.
    pub fn path_2d_m(&self) -> f64 {
        self.path_2d_m
    }

    /// Build the navigation part of the summary.
    pub fn navigation(&self) -> NavigationSummary {
        let p = self.final_position().unwrap_or_else(Vector3::zeros);
        let start = self.first.unwrap_or_else(Vector3::zeros);
        let d = p - start;
        NavigationSummary {
            outputs: self.n,
            duration_s: match (self.first_t, self.last) {
                (Some(a), Some(o)) => o.time_s - a,
                _ => 0.0,
            },
            final_position_m: [p.x, p.y, p.z],
            final_error_2d_m: d.x.hypot(d.y),
            final_error_3d_m: d.norm(),
            path_length_2d_m: self.path_2d_m,
            loop_error_percent_of_path: if self.path_2d_m > 0.0 {
                100.0 * d.x.hypot(d.y) / self.path_2d_m
            } else {
                0.0
            },
            still_fraction: if self.n > 0 { self.still as f64 / self.n as f64 } else { 0.0 },
        }
    }
}

/// Navigation figures of a run.
#[derive(Debug, Clone, Serialize)]
pub struct NavigationSummary {
    /// Output rows.
    pub outputs: u64,
    /// Time span of the outputs, s.
    pub duration_s: f64,
    /// Final position in the navigation frame (ENU), m.
    pub final_position_m: [f64; 3],
    /// Horizontal distance between the first and the last position, m
    /// (the closed-loop error when the recording ends where it started).
    pub final_error_2d_m: f64,
    /// 3D distance between the first and the last position, m.
    pub final_error_3d_m: f64,
    /// Horizontal path length, m.
    pub path_length_2d_m: f64,
    /// Closed-loop error as a percentage of the path length.
    pub loop_error_percent_of_path: f64,
    /// Share of outputs marked still.
    pub still_fraction: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn out(t: f64, p: [f64; 3], still: bool) -> Output {
        Output {
            index: 0,
            time_s: t,
            position_m: Vector3::from(p),
            velocity_mps: Vector3::new(1.0, 2.0, 3.0),
            attitude: UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3),
            still,
            silly_still: still,
            ..Output::default()
        }
    }

    #[test]
    fn header_is_exact_and_rows_parse() {
        let mut w = TrajectoryWriter::new(Vec::new(), NavFrame::Enu).unwrap();
        w.write(&out(0.5, [1.0, 2.0, 3.0], true)).unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next().unwrap(), ENU_HEADER);
        let row: Vec<f64> = lines.next().unwrap().split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(row.len(), 14);
        assert_eq!(&row[..4], &[0.5, 1.0, 2.0, 3.0]);
        assert_eq!(row[11], 1.0);
        // no step at this row
        assert_eq!(&row[12..], &[0.0, 0.0]);
    }

    #[test]
    fn ned_rows_swap_axes_and_rotate_attitude() {
        let o = out(0.0, [1.0, 2.0, 3.0], false);
        let mut w = TrajectoryWriter::new(Vec::new(), NavFrame::Ned).unwrap();
        w.write(&o).unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let row: Vec<f64> = text.lines().nth(1).unwrap().split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(&row[1..4], &[2.0, 1.0, -3.0]);
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(row[7], row[8], row[9], row[10]));
        // a body vector mapped to ENU then swapped equals the NED quaternion's mapping
        let b = Vector3::new(0.3, -0.2, 0.9);
        let enu = o.attitude * b;
        let ned = q * b;
        assert!((ned - Vector3::new(enu.y, enu.x, -enu.z)).norm() < 1e-6);
    }

    #[test]
    fn summary_path_and_loop_error() {
        let mut s = SummaryBuilder::default();
        for (k, p) in [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 4.0, 0.0], [0.0, 0.3, 0.0]].iter().enumerate()
        {
            s.push(&out(k as f64, *p, k % 2 == 0));
        }
        let n = s.navigation();
        assert!((n.path_length_2d_m - (3.0 + 4.0 + (9.0f64 + 3.7 * 3.7).sqrt())).abs() < 1e-12);
        assert!((n.final_error_2d_m - 0.3).abs() < 1e-12);
        assert_eq!(n.still_fraction, 0.5);
        assert_eq!(n.duration_s, 3.0);
    }
}
