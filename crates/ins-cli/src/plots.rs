//! Report figures with `plotters` (PNG), after the thesis' figures 8.x and
//! E.x: 2D and 3D trajectory, position, velocity, distance from the start,
//! Euler angles, ENU acceleration before and after the KF, and the motion
//! state with the network output.
//!
//! Text is drawn with the DejaVu Sans font committed under
//! `assets/fonts/` (Bitstream Vera license beside it) through plotters'
//! `ab_glyph` backend, so no system font and no fontconfig is needed.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";
/// Figure size, pixels.
pub const SIZE: (u32, u32) = (1200, 760);

const E_COLOR: RGBColor = RGBColor(40, 90, 220);
const N_COLOR: RGBColor = RGBColor(30, 160, 60);
const U_COLOR: RGBColor = RGBColor(220, 50, 40);

/// Error drawing a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The font could not be registered.
    #[error("cannot load the report font")]
    Font,
    /// Drawing or encoding failed.
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The figure.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

fn register_font() -> Result<(), PlotError> {
    static ONCE: Once = Once::new();
    let mut ok = true;
    ONCE.call_once(|| {
        ok = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok()
            && plotters::style::register_font(FAMILY, FontStyle::Bold, FONT).is_ok();
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// Everything the figures show, one entry per output sample.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Sensor time, s.
    pub time_s: Vec<f64>,
    /// ENU position, m.
    pub position_m: Vec<[f64; 3]>,
    /// ENU velocity, m/s.
    pub velocity_mps: Vec<[f64; 3]>,
    /// Roll, pitch, yaw, deg.
    pub euler_deg: Vec<[f64; 3]>,
    /// Final state (still).
    pub still: Vec<bool>,
    /// SillyStatus decision, when known.
    pub silly_still: Option<Vec<bool>>,
    /// Raw network output (NaN where none).
    pub nn_raw: Option<Vec<f64>>,
    /// Network output after the KF.
    pub nn_filtered: Option<Vec<f64>>,
    /// ENU acceleration before the KF, m/s².
    pub acc_enu: Option<Vec<[f64; 3]>>,
    /// ENU acceleration after the KF, m/s².
    pub acc_enu_kf: Option<Vec<[f64; 3]>>,
    /// Samples of the run when the series hold fewer (an MCAP file whose
    /// output channels were logged at `--viz-rate`).
    pub samples: Option<u64>,
    /// The step events of the dead reckoning: the time of the output that
    /// took each, and the event (empty where the input has none).
    pub steps: Vec<(f64, ins_core::pdr::StepEvent)>,
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-3);
    (lo - pad, hi + pad)
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw { path: path.to_path_buf(), message: e.to_string() }
}

/// At most ~20000 points per line: figures of hour-long runs stay quick.
fn stride(n: usize) -> usize {
    n.div_ceil(20_000).max(1)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

fn with_png(path: &Path, f: impl FnOnce(&Area) -> Result<(), String>) -> Result<(), PlotError> {
    register_font()?;
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    f(&root).map_err(|e| draw_err(path, e))?;
    root.present().map_err(|e| draw_err(path, e))
}

/// Lines against time: `lines` = (label, colour, values).
fn time_plot(
    path: &Path,
    title: &str,
    y_label: &str,
    t: &[f64],
    lines: &[(&str, RGBColor, Vec<f64>)],
) -> Result<(), PlotError> {
    with_png(path, |root| {
        let (t0, t1) = range(t.iter().copied());
        let (y0, y1) = range(lines.iter().flat_map(|l| l.2.iter().copied()));
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FAMILY, 28))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc(y_label)
            .label_style((FAMILY, 16))
            .axis_desc_style((FAMILY, 18))
            .draw()
            .map_err(|e| e.to_string())?;
        let s = stride(t.len());
        for (label, color, v) in lines {
            let color = *color;
            let pts = t.iter().zip(v).step_by(s).filter(|(_, y)| y.is_finite()).map(|(x, y)| (*x, *y));
            chart
                // width 1: wider lines get miter spikes at the 0→1→0 steps of a state
                .draw_series(LineSeries::new(pts, color.stroke_width(1)))
                .map_err(|e| e.to_string())?
                .label(*label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3)));
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, 18))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| e.to_string())
    })
}

fn split3(v: &[[f64; 3]]) -> [Vec<f64>; 3] {
    [v.iter().map(|x| x[0]).collect(), v.iter().map(|x| x[1]).collect(), v.iter().map(|x| x[2]).collect()]
}

fn enu_lines(v: &[[f64; 3]], names: [&'static str; 3]) -> Vec<(&'static str, RGBColor, Vec<f64>)> {
    let [e, n, u] = split3(v);
    vec![(names[0], E_COLOR, e), (names[1], N_COLOR, n), (names[2], U_COLOR, u)]
}

fn trajectory_2d(path: &Path, s: &Series) -> Result<(), PlotError> {
    with_png(path, |root| {
        let (e0, e1) = range(s.position_m.iter().map(|p| p[0]));
        let (n0, n1) = range(s.position_m.iter().map(|p| p[1]));
        // equal scale on both axes
        let half = ((e1 - e0).max(n1 - n0)) / 2.0;
        let (ce, cn) = ((e0 + e1) / 2.0, (n0 + n1) / 2.0);
        let aspect = f64::from(SIZE.0 - 100) / f64::from(SIZE.1 - 100);
        let mut chart = ChartBuilder::on(root)
            .caption("Trajectory in ENU coordinates, 2D [m]", (FAMILY, 28))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d((ce - half * aspect)..(ce + half * aspect), (cn - half)..(cn + half))
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("East [m]")
            .y_desc("North [m]")
            .label_style((FAMILY, 16))
            .axis_desc_style((FAMILY, 18))
            .draw()
            .map_err(|e| e.to_string())?;
        let st = stride(s.position_m.len());
        chart
            .draw_series(LineSeries::new(
                s.position_m.iter().step_by(st).map(|p| (p[0], p[1])),
                E_COLOR.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label("trajectory")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], E_COLOR.stroke_width(3)));
        if let (Some(a), Some(b)) = (s.position_m.first(), s.position_m.last()) {
            chart
                .draw_series([Circle::new((a[0], a[1]), 8, N_COLOR.filled())])
                .map_err(|e| e.to_string())?
                .label("start")
                .legend(|(x, y)| Circle::new((x + 12, y), 6, N_COLOR.filled()));
            chart
                .draw_series([TriangleMarker::new((b[0], b[1]), 10, U_COLOR.filled())])
                .map_err(|e| e.to_string())?
                .label("end")
                .legend(|(x, y)| TriangleMarker::new((x + 12, y), 7, U_COLOR.filled()));
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, 18))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())
    })
}

/// Axis ranges of equal length around each axis' data, so that a metre is as
/// long on every axis: the vertical is not stretched to fill the box.
pub fn equal_ranges(ranges: [(f64, f64); 3]) -> [(f64, f64); 3] {
    let half = ranges.iter().map(|(lo, hi)| (hi - lo) / 2.0).fold(0.0, f64::max);
    ranges.map(|(lo, hi)| {
        let mid = (lo + hi) / 2.0;
        (mid - half, mid + half)
    })
}

/// Yaw without its ±180° jumps: each step is taken the short way round, so a
/// turn through south reads as a continuous line.
pub fn unwrap_deg(v: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    let mut offset = 0.0;
    let mut prev: Option<f64> = None;
    for x in v {
        if let (Some(p), true) = (prev, x.is_finite()) {
            let d = x - p;
            offset -= 360.0 * (d / 360.0).round();
        }
        if x.is_finite() {
            prev = Some(x);
        }
        out.push(x + offset);
    }
    out
}

fn trajectory_3d(path: &Path, s: &Series) -> Result<(), PlotError> {
    with_png(path, |root| {
        let [(e0, e1), (n0, n1), (u0, u1)] = equal_ranges([
            range(s.position_m.iter().map(|p| p[0])),
            range(s.position_m.iter().map(|p| p[1])),
            range(s.position_m.iter().map(|p| p[2])),
        ]);
        let mut chart = ChartBuilder::on(root)
            .caption("Trajectory in ENU coordinates, 3D [m]", (FAMILY, 28))
            .margin(20)
            .build_cartesian_3d(e0..e1, u0..u1, n0..n1)
            .map_err(|e| e.to_string())?;
        chart.with_projection(|mut p| {
            p.pitch = 0.45;
            p.yaw = 0.6;
            p.scale = 0.85;
            p.into_matrix()
        });
        chart
            .configure_axes()
            .label_style((FAMILY, 14))
            .light_grid_style(BLACK.mix(0.1))
            .max_light_lines(3)
            .draw()
            .map_err(|e| e.to_string())?;
        // axis titles at the far end of each axis (plotters' 3D axes have none)
        let title = (FAMILY, 18).into_font().color(&BLACK);
        chart
            .draw_series([
                Text::new("East [m]", (e1, u0, n0), title.clone()),
                Text::new("Up [m]", (e0, u1, n0), title.clone()),
                Text::new("North [m]", (e0, u0, n1), title),
            ])
            .map_err(|e| e.to_string())?;
        let st = stride(s.position_m.len());
        chart
            .draw_series(LineSeries::new(
                s.position_m.iter().step_by(st).map(|p| (p[0], p[2], p[1])),
                E_COLOR.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label("trajectory (x: East, y: Up, z: North)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], E_COLOR.stroke_width(3)));
        chart
            .configure_series_labels()
            .label_font((FAMILY, 18))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())
    })
}

/// Write every figure the data allows into `dir`; returns (file name, title).
pub fn write_figures(dir: &Path, s: &Series) -> Result<Vec<(String, String)>, PlotError> {
    let mut out = Vec::new();
    let mut add = |name: &str, title: &str| {
        out.push((name.to_string(), title.to_string()));
        dir.join(name)
    };
    let t = &s.time_s;
    trajectory_2d(&add("trajectory_2d.png", "Trajectory in ENU coordinates, 2D (Figure 8.12)"), s)?;
    trajectory_3d(&add("trajectory_3d.png", "Trajectory in ENU coordinates, 3D (Figures 8.13, 8.16)"), s)?;
    time_plot(
        &add("position.png", "Position in ENU coordinates (Figures 8.8–8.10, E.16)"),
        "ENU position [m] in time [s]",
        "position [m]",
        t,
        &enu_lines(&s.position_m, ["East", "North", "Up"]),
    )?;
    time_plot(
        &add("velocity.png", "Velocity in ENU coordinates (Figures 8.5–8.7, E.15)"),
        "ENU velocity [m/s] in time [s]",
        "velocity [m/s]",
        t,
        &enu_lines(&s.velocity_mps, ["East", "North", "Up"]),
    )?;
    let start = s.position_m.first().copied().unwrap_or_default();
    let dist = |k: usize| s.position_m.iter().map(|p| p[k] - start[k]).collect::<Vec<_>>();
    let d3: Vec<f64> = s
        .position_m
        .iter()
        .map(|p| ((p[0] - start[0]).powi(2) + (p[1] - start[1]).powi(2) + (p[2] - start[2]).powi(2)).sqrt())
        .collect();
    time_plot(
        &add("distance.png", "Distances from the start position (Figure 8.11)"),
        "Distance from the start position [m] in time [s]",
        "distance [m]",
        t,
        &[
            ("East", E_COLOR, dist(0)),
            ("North", N_COLOR, dist(1)),
            ("Up", U_COLOR, dist(2)),
            ("3D distance", BLACK, d3),
        ],
    )?;
    time_plot(
        &add("euler.png", "Euler angles (Figure E.14)"),
        "Euler angles [deg] in time [s]",
        "angle [deg]",
        t,
        &{
            let mut lines = enu_lines(&s.euler_deg, ["roll", "pitch", "yaw (unwrapped)"]);
            lines[2].2 = unwrap_deg(lines[2].2.iter().copied());
            lines
        },
    )?;
    if let Some(a) = &s.acc_enu {
        time_plot(
            &add("acc_enu.png", "ENU (linear) acceleration (Figures 8.17, E.8)"),
            "ENU (linear) acceleration [m/s²] in time [s]",
            "acceleration [m/s²]",
            t,
            &enu_lines(a, ["East", "North", "Up"]),
        )?;
    }
    if let Some(a) = &s.acc_enu_kf {
        time_plot(
            &add("acc_enu_kf.png", "ENU (linear) acceleration after the KF (Figure E.9)"),
            "ENU (linear) acceleration after KF [m/s²] in time [s]",
            "acceleration [m/s²]",
            t,
            &enu_lines(a, ["East", "North", "Up"]),
        )?;
    }
    let b = |v: &[bool]| v.iter().map(|x| f64::from(u8::from(*x))).collect::<Vec<_>>();
    let mut lines = vec![("final state (still = 1)", BLACK, b(&s.still))];
    if let Some(v) = &s.silly_still {
        // drawn at 0.9 so that the final state stays visible where they agree
        lines.push(("SillyStatus (still = 0.9)", U_COLOR, b(v).into_iter().map(|x| 0.9 * x).collect()));
    }
    // the network's lines (and the title's words) only where a network ran
    let finite = |v: &Option<Vec<f64>>| v.as_ref().filter(|v| v.iter().any(|x| x.is_finite())).cloned();
    let (nn_raw, nn_filtered) = (finite(&s.nn_raw), finite(&s.nn_filtered));
    let network = nn_raw.is_some() || nn_filtered.is_some();
    if let Some(v) = nn_raw {
        lines.push(("network output", N_COLOR, v));
    }
    if let Some(v) = nn_filtered {
        lines.push(("network output after KF", E_COLOR, v));
    }
    let (file_title, title) = if network {
        ("State and network output (Figures 8.4, 8.19, E.17)", "State and neural network output in time [s]")
    } else {
        ("Motion state (Figure 8.4)", "Motion state in time [s]")
    };
    time_plot(&add("state.png", file_title), title, "state / output [-]", t, &lines)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_is_unwrapped_through_south() {
        let y = unwrap_deg([170.0, 179.0, -179.0, -170.0, 180.0, 10.0, f64::NAN, -10.0]);
        let want = [170.0, 179.0, 181.0, 190.0, 180.0, 10.0, f64::NAN, -10.0];
        for (a, b) in y.iter().zip(want) {
            assert!(a.is_nan() && b.is_nan() || (a - b).abs() < 1e-9, "{y:?}");
        }
        // a slow spin keeps growing
        let spin: Vec<f64> =
            (0..1000).map(|k| ((k as f64 * 1.3 + 180.0).rem_euclid(360.0)) - 180.0).collect();
        let u = unwrap_deg(spin);
        assert!((u[999] - u[0] - 999.0 * 1.3).abs() < 1e-6);
    }

    #[test]
    fn the_3d_axes_have_one_scale() {
        let r = equal_ranges([(0.0, 20.0), (-5.0, 5.0), (-0.1, 0.1)]);
        for (lo, hi) in r {
            assert!((hi - lo - 20.0).abs() < 1e-12, "{r:?}");
        }
        assert_eq!(r[1], (-10.0, 10.0));
        assert_eq!(r[2], (-10.0, 10.0));
    }
}
