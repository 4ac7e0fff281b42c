//! Whole arrays through the engine: column input, column output.
//!
//! Analysis tools (the Python bindings, notebooks, plots) hold recordings as
//! columns: a time vector and `(N, 3)` row-major matrices. [`Columns`] borrows
//! such arrays without copying and checks them once ([`InputError`] names the
//! array and the row); [`process`] runs them through an [`Engine`] and collects
//! every [`Output`] into a [`Trajectory`], one row per input sample, in the
//! order of [`run_all`](crate::engine::run_all) — the same outputs as
//! stepping the engine sample by sample.
//!
//! Flat `&[f64]` slices hold `(N, 3)` matrices row by row: `gyr[3 * i + 1]` is
//! the y rate of sample `i`. A magnetometer row that is entirely NaN means the
//! sample has no magnetometer reading (as [`SampleColumns`] writes it); any
//! other non-finite value is an error.

use crate::engine::Engine;
use crate::types::{Output, Sample};
use nalgebra::Vector3;

/// A batch input that cannot be used. The message names the array.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// The array does not have the expected shape.
    #[error("{name}: expected shape {expected}, got {got:?}")]
    Shape {
        /// The array (`"gyroscope"`, ...).
        name: &'static str,
        /// The expected shape, e.g. `(1000, 3)`.
        expected: String,
        /// The shape given.
        got: Vec<usize>,
    },
    /// A value is NaN or infinite.
    #[error("{name}: row {row} holds a non-finite value ({value})")]
    NonFinite {
        /// The array.
        name: &'static str,
        /// 0-based row.
        row: usize,
        /// The offending value.
        value: f64,
    },
}

/// Check that an array has shape `(rows,)` when `cols` is `None`, or
/// `(rows, cols)` otherwise; `rows = None` accepts any number of rows.
pub fn check_shape(
    name: &'static str,
    shape: &[usize],
    rows: Option<usize>,
    cols: Option<usize>,
) -> Result<(), InputError> {
    let rows_ok = rows.is_none_or(|r| shape.first() == Some(&r));
    let ok = rows_ok
        && match cols {
            None => shape.len() == 1,
            Some(c) => shape.len() == 2 && shape[1] == c,
        };
    if ok {
        return Ok(());
    }
    let r = rows.map_or_else(|| "N".to_string(), |r| r.to_string());
    let expected = match cols {
        None => format!("({r},)"),
        Some(c) => format!("({r}, {c})"),
    };
    Err(InputError::Shape { name, expected, got: shape.to_vec() })
}

/// Borrowed, checked input columns of `N` samples.
#[derive(Debug, Clone, Copy)]
pub struct Columns<'a> {
    time: &'a [f64],
    gyr: &'a [f64],
    acc: &'a [f64],
    mag: Option<&'a [f64]>,
    button: Option<&'a [bool]>,
}

fn vector(v: &[f64], i: usize) -> Vector3<f64> {
    Vector3::new(v[3 * i], v[3 * i + 1], v[3 * i + 2])
}

fn check_len<T>(name: &'static str, v: &[T], n: usize, cols: usize) -> Result<(), InputError> {
    if v.len() == n * cols {
        return Ok(());
    }
    let got = if cols == 1 { vec![v.len()] } else { vec![v.len() / cols, v.len() % cols] };
    let expected = if cols == 1 { format!("({n},)") } else { format!("({n}, {cols})") };
    Err(InputError::Shape { name, expected, got })
}

/// Check that every value of a row-major `(N, cols)` array is finite; the error
/// names the array and the row of the first NaN or infinity.
///
/// ```
/// use ins_core::batch::check_finite;
/// assert!(check_finite("X", &[1.0, 2.0, 3.0, 4.0], 2).is_ok());
/// let e = check_finite("X", &[1.0, 2.0, f64::NAN, 4.0], 2).unwrap_err();
/// assert_eq!(e.to_string(), "X: row 1 holds a non-finite value (NaN)");
/// ```
pub fn check_finite(name: &'static str, v: &[f64], cols: usize) -> Result<(), InputError> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(k) => Err(InputError::NonFinite { name, row: k / cols, value: v[k] }),
    }
}

impl<'a> Columns<'a> {
    /// Check and borrow: `time` has `N` values, `gyr_dps`, `acc_g` and `mag_ut`
    /// `3 N` (row-major `(N, 3)`), `button` `N`. Every value must be finite,
    /// except magnetometer rows that are entirely NaN (no reading).
    pub fn new(
        time: &'a [f64],
        gyr_dps: &'a [f64],
        acc_g: &'a [f64],
        mag_ut: Option<&'a [f64]>,
        button: Option<&'a [bool]>,
    ) -> Result<Columns<'a>, InputError> {
        let n = time.len();
        check_len("gyroscope", gyr_dps, n, 3)?;
        check_len("accelerometer", acc_g, n, 3)?;
        if let Some(m) = mag_ut {
            check_len("magnetometer", m, n, 3)?;
        }
        if let Some(b) = button {
            check_len("button", b, n, 1)?;
        }
        check_finite("time", time, 1)?;
        check_finite("gyroscope", gyr_dps, 3)?;
        check_finite("accelerometer", acc_g, 3)?;
        if let Some(m) = mag_ut {
            for (row, r) in m.chunks_exact(3).enumerate() {
                let all_nan = r.iter().all(|x| x.is_nan());
                if let Some(&value) = r.iter().find(|x| !x.is_finite()).filter(|_| !all_nan) {
                    return Err(InputError::NonFinite { name: "magnetometer", row, value });
                }
            }
        }
        Ok(Columns { time, gyr: gyr_dps, acc: acc_g, mag: mag_ut, button })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// True when there is no sample.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Sample `i` (panics when `i >= len()`).
    pub fn sample(&self, i: usize) -> Sample {
        Sample {
            time_s: self.time[i],
            gyr_dps: vector(self.gyr, i),
            acc_g: vector(self.acc, i),
            mag_ut: self.mag.map(|m| vector(m, i)).filter(|m| !m.x.is_nan()),
            button: self.button.map(|b| b[i]),
        }
    }

    /// The samples in order.
    pub fn samples(&self) -> impl ExactSizeIterator<Item = Sample> + '_ {
        (0..self.len()).map(|i| self.sample(i))
    }
}

/// Owned input columns, e.g. of a recording read from a file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SampleColumns {
    /// Time, s (`N`).
    pub time: Vec<f64>,
    /// Angular rate, deg/s (`3 N`, row-major).
    pub gyr_dps: Vec<f64>,
    /// Specific force, g (`3 N`).
    pub acc_g: Vec<f64>,
    /// Magnetic field, µT (`3 N`), when any sample has one; rows of samples
    /// without a reading are NaN.
    pub mag_ut: Option<Vec<f64>>,
    /// Button state (`N`), when any sample has one; `false` where a sample has none.
    pub button: Option<Vec<bool>>,
}

impl SampleColumns {
    /// Collect samples into columns.
    pub fn from_samples<'a>(samples: impl ExactSizeIterator<Item = &'a Sample> + Clone) -> SampleColumns {
        let n = samples.len();
        let any_mag = samples.clone().any(|s| s.mag_ut.is_some());
        let any_button = samples.clone().any(|s| s.button.is_some());
        let mut c = SampleColumns {
            time: Vec::with_capacity(n),
            gyr_dps: Vec::with_capacity(3 * n),
            acc_g: Vec::with_capacity(3 * n),
            mag_ut: any_mag.then(|| Vec::with_capacity(3 * n)),
            button: any_button.then(|| Vec::with_capacity(n)),
        };
        for s in samples {
            c.time.push(s.time_s);
            c.gyr_dps.extend_from_slice(s.gyr_dps.as_slice());
            c.acc_g.extend_from_slice(s.acc_g.as_slice());
            if let Some(m) = c.mag_ut.as_mut() {
                m.extend_from_slice(s.mag_ut.unwrap_or(Vector3::repeat(f64::NAN)).as_slice());
            }
            if let Some(b) = c.button.as_mut() {
                b.push(s.button.unwrap_or(false));
            }
        }
        c
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// True when there is no sample.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
}

/// Every output of a run as columns, one row per output. Matrices are flat and
/// row-major like the input; optional values are NaN where absent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// Input sample index of each output (`N`).
    pub index: Vec<u64>,
    /// Time, s (`N`).
    pub time: Vec<f64>,
    /// Position, navigation frame (ENU), m (`3 N`).
    pub position: Vec<f64>,
    /// Velocity, navigation frame, m/s (`3 N`).
    pub velocity: Vec<f64>,
    /// Attitude quaternion `w x y z`, body to navigation frame (`4 N`).
    pub quaternion: Vec<f64>,
    /// Roll, pitch, yaw, degrees ([`Output::euler_deg`]) (`3 N`).
    pub euler_deg: Vec<f64>,
    /// Linear acceleration, navigation frame, before the KF, m/s² (`3 N`).
    pub acc_nav: Vec<f64>,
    /// Linear acceleration integrated (after KF and zero-velocity update), m/s² (`3 N`).
    pub acc_nav_used: Vec<f64>,
    /// Calibrated angular rate, deg/s, body frame (`3 N`).
    pub gyr_dps: Vec<f64>,
    /// Calibrated specific force, g, body frame (`3 N`).
    pub acc_g: Vec<f64>,
    /// Calibrated (filtered) magnetic field, µT, body frame; NaN without one (`3 N`).
    pub mag_ut: Vec<f64>,
    /// Final motion state (true = still) (`N`).
    pub still: Vec<bool>,
    /// SillyStatus decision (`N`).
    pub silly_still: Vec<bool>,
    /// Start-up calibration still collecting (`N`).
    pub calibrating: Vec<bool>,
    /// Heading came from the magnetometer (`N`).
    pub mag_heading_used: Vec<bool>,
    /// Raw network output; NaN without a network (`N`).
    pub nn_raw: Vec<f64>,
    /// Network output after the scalar LKF; NaN without a network (`N`).
    pub nn_filtered: Vec<f64>,
    /// Length of the step taken into the position at this output (hand
    /// mount), m; 0 without a step (`N`).
    pub step_len_m: Vec<f64>,
    /// Its walking direction, azimuth in degrees clockwise from north; NaN
    /// without a step (`N`).
    pub step_heading_deg: Vec<f64>,
    /// The position came from the steps (hand mount) (`N`).
    pub hand: Vec<bool>,
}

impl Trajectory {
    /// Empty, with room for `n` outputs.
    pub fn with_capacity(n: usize) -> Trajectory {
        let v = |k: usize| Vec::with_capacity(k * n);
        Trajectory {
            index: Vec::with_capacity(n),
            time: v(1),
            position: v(3),
            velocity: v(3),
            quaternion: v(4),
            euler_deg: v(3),
            acc_nav: v(3),
            acc_nav_used: v(3),
            gyr_dps: v(3),
            acc_g: v(3),
            mag_ut: v(3),
            still: Vec::with_capacity(n),
            silly_still: Vec::with_capacity(n),
            calibrating: Vec::with_capacity(n),
            mag_heading_used: Vec::with_capacity(n),
            nn_raw: v(1),
            nn_filtered: v(1),
            step_len_m: v(1),
            step_heading_deg: v(1),
            hand: Vec::with_capacity(n),
        }
    }

    /// Append one output.
    pub fn push(&mut self, o: &Output) {
        self.index.push(o.index);
        self.time.push(o.time_s);
        self.position.extend_from_slice(o.position_m.as_slice());
        self.velocity.extend_from_slice(o.velocity_mps.as_slice());
        let q = o.attitude.quaternion();
        self.quaternion.extend_from_slice(&[q.w, q.i, q.j, q.k]);
        self.euler_deg.extend_from_slice(o.euler_deg().as_slice());
        self.acc_nav.extend_from_slice(o.acc_nav_mps2.as_slice());
        self.acc_nav_used.extend_from_slice(o.acc_nav_filtered_mps2.as_slice());
        self.gyr_dps.extend_from_slice(o.gyr_dps.as_slice());
        self.acc_g.extend_from_slice(o.acc_g.as_slice());
        self.mag_ut.extend_from_slice(o.mag_ut.unwrap_or(Vector3::repeat(f64::NAN)).as_slice());
        self.still.push(o.still);
        self.silly_still.push(o.silly_still);
        self.calibrating.push(o.calibrating);
        self.mag_heading_used.push(o.mag_heading_used);
        self.nn_raw.push(o.nn_raw.unwrap_or(f64::NAN));
        self.nn_filtered.push(o.nn_filtered.unwrap_or(f64::NAN));
        self.step_len_m.push(o.step.map_or(0.0, |s| s.length_m));
        self.step_heading_deg
            .push(o.step.map_or(f64::NAN, |s| crate::attitude::azimuth_from_yaw(s.heading_rad).to_degrees()));
        self.hand.push(o.carried == crate::mount::Carried::Hand);
    }

    /// Number of outputs.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// True when there is no output.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
}

/// Step `engine` through every sample of `input`, collecting the outputs; with
/// `finish`, drain the look-ahead delay at the end too (the stream ends: a
/// whole recording then gets one output per sample, as
/// [`run_all`](crate::engine::run_all)). Without `finish` the last
/// [`Engine::delay`] outputs come with the next call.
pub fn process(engine: &mut Engine, input: &Columns<'_>, finish: bool) -> Trajectory {
    let mut out = Trajectory::with_capacity(input.len() + engine.delay());
    for s in input.samples() {
        if let Some(o) = engine.step(&s) {
            out.push(&o);
        }
    }
    if finish {
        while let Some(o) = engine.finish() {
            out.push(&o);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Config;
    use crate::engine::run_all;

    fn walk(n: usize) -> Vec<Sample> {
        (0..n)
            .map(|i| {
                let t = i as f64 / 100.0;
                let moving = i > 300 && (i / 50) % 2 == 0;
                let w = if moving { 40.0 * (t * 7.0).sin() } else { 0.1 };
                Sample {
                    time_s: t,
                    gyr_dps: Vector3::new(w, 0.5 * w, 0.2),
                    acc_g: Vector3::new(0.01 * w.sin(), 0.0, 1.0 + if moving { 0.2 } else { 0.0 }),
                    mag_ut: Some(Vector3::new(20.0, 5.0, -40.0)),
                    button: None,
                }
            })
            .collect()
    }

    #[test]
    fn process_matches_run_all() {
        let samples = walk(1500);
        let cols = SampleColumns::from_samples(samples.iter());
        let input =
            Columns::new(&cols.time, &cols.gyr_dps, &cols.acc_g, cols.mag_ut.as_deref(), None).unwrap();
        let mut a = Engine::new(Config::default()).unwrap();
        let traj = process(&mut a, &input, true);
        let mut b = Engine::new(Config::default()).unwrap();
        let outs = run_all(&mut b, &samples);
        assert_eq!(traj.len(), samples.len());
        let mut expected = Trajectory::with_capacity(outs.len());
        outs.iter().for_each(|o| expected.push(o));
        // NaN-free columns compare exactly; the NaN network columns by count
        assert_eq!(traj.position, expected.position);
        assert_eq!(traj.quaternion, expected.quaternion);
        assert_eq!(traj.still, expected.still);
        assert_eq!(traj.index, (0..1500).collect::<Vec<u64>>());
        assert!(traj.nn_raw.iter().all(|x| x.is_nan()));
    }

    #[test]
    fn process_in_chunks_equals_one_call() {
        let samples = walk(900);
        let cols = SampleColumns::from_samples(samples.iter());
        let whole = Columns::new(&cols.time, &cols.gyr_dps, &cols.acc_g, None, None).unwrap();
        let one = process(&mut Engine::new(Config::default()).unwrap(), &whole, true);
        let mut e = Engine::new(Config::default()).unwrap();
        let (t1, t2) = cols.time.split_at(400);
        let (g1, g2) = cols.gyr_dps.split_at(1200);
        let (a1, a2) = cols.acc_g.split_at(1200);
        let mut first = process(&mut e, &Columns::new(t1, g1, a1, None, None).unwrap(), false);
        assert_eq!(first.len(), 400 - e.delay());
        let second = process(&mut e, &Columns::new(t2, g2, a2, None, None).unwrap(), true);
        first.position.extend_from_slice(&second.position);
        assert_eq!(first.position, one.position);
    }

    #[test]
    fn columns_roundtrip_and_missing_magnetometer_rows() {
        let mut samples = walk(5);
        samples[2].mag_ut = None;
        samples[3].button = Some(true);
        let cols = SampleColumns::from_samples(samples.iter());
        assert!(cols.mag_ut.as_ref().unwrap()[6..9].iter().all(|x| x.is_nan()));
        assert_eq!(cols.button.as_deref(), Some(&[false, false, false, true, false][..]));
        let input = Columns::new(
            &cols.time,
            &cols.gyr_dps,
            &cols.acc_g,
            cols.mag_ut.as_deref(),
            cols.button.as_deref(),
        )
        .unwrap();
        assert_eq!(input.sample(2).mag_ut, None);
        assert_eq!(input.sample(1), Sample { button: Some(false), ..samples[1] });
        assert_eq!(input.sample(3).button, Some(true));
    }

    #[test]
    fn bad_inputs_name_the_array_and_row() {
        let t = [0.0, 0.01];
        let ok = [0.0; 6];
        let err = Columns::new(&t, &ok[..5], &ok, None, None).unwrap_err();
        assert!(err.to_string().starts_with("gyroscope: expected shape (2, 3)"), "{err}");
        let mut bad = ok;
        bad[4] = f64::NEG_INFINITY;
        let err = Columns::new(&t, &ok, &bad, None, None).unwrap_err();
        assert_eq!(err, InputError::NonFinite { name: "accelerometer", row: 1, value: bad[4] });
        let err = Columns::new(&[0.0, f64::NAN], &ok, &ok, None, None).unwrap_err();
        assert!(err.to_string().contains("time: row 1"), "{err}");
        let mut mag = [f64::NAN; 6];
        assert!(Columns::new(&t, &ok, &ok, Some(&mag), None).is_ok());
        mag[0] = 1.0;
        let err = Columns::new(&t, &ok, &ok, Some(&mag), None).unwrap_err();
        assert!(err.to_string().contains("magnetometer: row 0"), "{err}");
        let err = Columns::new(&t, &ok, &ok, None, Some(&[true])).unwrap_err();
        assert!(err.to_string().contains("button"), "{err}");
    }

    #[test]
    fn shapes_are_checked() {
        assert!(check_shape("time", &[5], None, None).is_ok());
        assert!(check_shape("gyroscope", &[5, 3], Some(5), Some(3)).is_ok());
        let e = check_shape("gyroscope", &[5, 4], Some(5), Some(3)).unwrap_err();
        assert_eq!(e.to_string(), "gyroscope: expected shape (5, 3), got [5, 4]");
        let e = check_shape("time", &[5, 1], None, None).unwrap_err();
        assert_eq!(e.to_string(), "time: expected shape (N,), got [5, 1]");
        assert!(check_shape("accelerometer", &[4, 3], Some(5), Some(3)).is_err());
    }
}
