//! The model description: MATLAB's `timedelaynet` fields, in `f64`, and their validation.

use super::TdnnError;
use crate::types::Sample;
use nalgebra::{DMatrix, DVector};
use std::fmt;
use std::str::FromStr;

/// A layer transfer function (MATLAB `net.layers{i}.transferFcn`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Transfer {
    /// `tansig(n) = 2/(1+e^(−2n)) − 1` (= tanh).
    Tansig,
    /// `logsig(n) = 1/(1+e^(−n))`.
    Logsig,
    /// `purelin(n) = n`.
    Purelin,
    /// `hardlims(n) = 1` if `n ≥ 0`, else −1.
    Hardlims,
    /// `softmax(n)ᵢ = e^(nᵢ)/Σⱼ e^(nⱼ)`, output layer of a classifier (K ≥ 2) only.
    Softmax,
}

impl Transfer {
    /// MATLAB's name.
    pub fn name(self) -> &'static str {
        match self {
            Transfer::Tansig => "tansig",
            Transfer::Logsig => "logsig",
            Transfer::Purelin => "purelin",
            Transfer::Hardlims => "hardlims",
            Transfer::Softmax => "softmax",
        }
    }

    /// Parse MATLAB's name.
    pub fn from_name(name: &str) -> Option<Transfer> {
        Some(match name {
            "tansig" => Transfer::Tansig,
            "logsig" => Transfer::Logsig,
            "purelin" => Transfer::Purelin,
            "hardlims" => Transfer::Hardlims,
            "softmax" => Transfer::Softmax,
            _ => return None,
        })
    }

    /// Scalar reference implementation (`f64`, libm); softmax is not elementwise
    /// and maps to itself here (see [`Transfer::apply`]).
    pub fn eval(self, n: f64) -> f64 {
        match self {
            Transfer::Tansig => n.tanh(),
            Transfer::Logsig => 1.0 / (1.0 + (-n).exp()),
            Transfer::Purelin | Transfer::Softmax => n,
            Transfer::Hardlims => {
                if n >= 0.0 {
                    1.0
                } else {
                    -1.0
                }
            }
        }
    }

    /// Apply to a whole layer in place (softmax normalises over the layer).
    pub fn apply(self, n: &mut [f64]) {
        if self == Transfer::Softmax {
            let max = n.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mut sum = 0.0;
            for v in n.iter_mut() {
                *v = (*v - max).exp();
                sum += *v;
            }
            for v in n.iter_mut() {
                *v /= sum;
            }
        } else {
            for v in n.iter_mut() {
                *v = self.eval(*v);
            }
        }
    }
}

impl fmt::Display for Transfer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A network input channel, computed from a calibrated body-frame [`Sample`].
///
/// The thesis' networks take the raw body axes (5.1: "a vector of raw data from the
/// accelerometer and a vector of raw data from the gyroscope, both in all three
/// axes"); the derived channels do not depend on how the unit is held (5.1 also
/// tried "gravitational vector length" and "rotation vector length").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Angular rate about body x, deg/s.
    GyrX,
    /// Angular rate about body y, deg/s.
    GyrY,
    /// Angular rate about body z, deg/s.
    GyrZ,
    /// Specific force along body x, g.
    AccX,
    /// Specific force along body y, g.
    AccY,
    /// Specific force along body z, g.
    AccZ,
    /// |ω|, deg/s.
    GyrNorm,
    /// |a|, g.
    AccNorm,
    /// |a| − 1 g: SillyStatus' δ_acc (6.3.1) with its sign.
    AccDev,
    /// max(|ωx|, |ωy|, |ωz|), deg/s: SillyStatus' δ_gyr (6.3.2).
    GyrAbsMax,
    /// Magnetic field along body x, µT (0 without magnetometer).
    MagX,
    /// Magnetic field along body y, µT (0 without magnetometer).
    MagY,
    /// Magnetic field along body z, µT (0 without magnetometer).
    MagZ,
    /// |B|, µT (0 without magnetometer).
    MagNorm,
}

impl Channel {
    /// Every channel, in the order of their names in [`Channel::name`].
    pub const ALL: [Channel; 14] = [
        Channel::GyrX,
        Channel::GyrY,
        Channel::GyrZ,
        Channel::AccX,
        Channel::AccY,
        Channel::AccZ,
        Channel::GyrNorm,
        Channel::AccNorm,
        Channel::AccDev,
        Channel::GyrAbsMax,
        Channel::MagX,
        Channel::MagY,
        Channel::MagZ,
        Channel::MagNorm,
    ];

    /// The thesis' inputs: `gyr_x, gyr_y, gyr_z, acc_x, acc_y, acc_z`.
    pub const THESIS: [Channel; 6] =
        [Channel::GyrX, Channel::GyrY, Channel::GyrZ, Channel::AccX, Channel::AccY, Channel::AccZ];

    /// Name in the model file.
    pub fn name(self) -> &'static str {
        match self {
            Channel::GyrX => "gyr_x",
            Channel::GyrY => "gyr_y",
            Channel::GyrZ => "gyr_z",
            Channel::AccX => "acc_x",
            Channel::AccY => "acc_y",
            Channel::AccZ => "acc_z",
            Channel::GyrNorm => "gyr_norm",
            Channel::AccNorm => "acc_norm",
            Channel::AccDev => "acc_dev",
            Channel::GyrAbsMax => "gyr_absmax",
            Channel::MagX => "mag_x",
            Channel::MagY => "mag_y",
            Channel::MagZ => "mag_z",
            Channel::MagNorm => "mag_norm",
        }
    }

    /// Comma-separated list of all names (for error messages).
    pub fn known_names() -> String {
        Channel::ALL.iter().map(|c| c.name()).collect::<Vec<_>>().join(", ")
    }

    /// The channel's value for one sample.
    #[inline]
    pub fn extract(self, s: &Sample) -> f64 {
        let g = &s.gyr_dps;
        let a = &s.acc_g;
        let m = |i: usize| s.mag_ut.map_or(0.0, |m| m[i]);
        match self {
            Channel::GyrX => g.x,
            Channel::GyrY => g.y,
            Channel::GyrZ => g.z,
            Channel::AccX => a.x,
            Channel::AccY => a.y,
            Channel::AccZ => a.z,
            Channel::GyrNorm => g.norm(),
            Channel::AccNorm => a.norm(),
            Channel::AccDev => a.norm() - 1.0,
            Channel::GyrAbsMax => g.amax(),
            Channel::MagX => m(0),
            Channel::MagY => m(1),
            Channel::MagZ => m(2),
            Channel::MagNorm => s.mag_ut.map_or(0.0, |m| m.norm()),
        }
    }
}

impl FromStr for Channel {
    type Err = TdnnError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Channel::ALL
            .iter()
            .copied()
            .find(|c| c.name() == s)
            .ok_or_else(|| TdnnError::UnknownChannel { name: s.to_string(), known: Channel::known_names() })
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// MATLAB `mapminmax` settings: `y = (ymax−ymin)(x−xmin)/(xmax−xmin) + ymin` per row.
///
/// As MATLAB does (`mapminmax.m`: `gain(~isfinite(gain)) = 1`), a row with
/// `xmax == xmin` gets gain 1: `y = x − xmin + ymin`.
#[derive(Debug, Clone, PartialEq)]
pub struct MapMinMax {
    /// Per-row minimum of the training data (`settings.xmin`).
    pub xmin: Vec<f64>,
    /// Per-row maximum (`settings.xmax`).
    pub xmax: Vec<f64>,
    /// Target minimum (`settings.ymin`, default −1).
    pub ymin: f64,
    /// Target maximum (`settings.ymax`, default 1).
    pub ymax: f64,
}

impl MapMinMax {
    /// Settings with MATLAB's default range −1..1.
    pub fn new(xmin: Vec<f64>, xmax: Vec<f64>) -> Self {
        MapMinMax { xmin, xmax, ymin: -1.0, ymax: 1.0 }
    }

    /// Settings computed from data rows (`rows[i]` is one row's samples), as
    /// MATLAB's `mapminmax('create', x)` (NaN ignored; an all-NaN row maps 0..0).
    pub fn fit<'a>(rows: impl IntoIterator<Item = &'a [f64]>) -> Self {
        let (mut xmin, mut xmax) = (vec![], vec![]);
        for r in rows {
            let lo = r.iter().copied().filter(|v| !v.is_nan()).fold(f64::INFINITY, f64::min);
            let hi = r.iter().copied().filter(|v| !v.is_nan()).fold(f64::NEG_INFINITY, f64::max);
            xmin.push(if lo.is_finite() { lo } else { 0.0 });
            xmax.push(if hi.is_finite() { hi } else { 0.0 });
        }
        MapMinMax::new(xmin, xmax)
    }

    /// Row `i`'s gain, `(ymax−ymin)/(xmax−xmin)`, 1 where that is not finite.
    pub fn gain(&self, i: usize) -> f64 {
        let g = (self.ymax - self.ymin) / (self.xmax[i] - self.xmin[i]);
        if g.is_finite() { g } else { 1.0 }
    }

    /// Forward map of row `i`.
    #[inline]
    pub fn apply(&self, i: usize, x: f64) -> f64 {
        (x - self.xmin[i]) * self.gain(i) + self.ymin
    }

    /// Reverse map of row `i` (MATLAB `mapminmax('reverse', y, settings)`).
    #[inline]
    pub fn reverse(&self, i: usize, y: f64) -> f64 {
        (y - self.ymin) / self.gain(i) + self.xmin[i]
    }

    fn validate(&self, prefix: Prefix, rows: usize) -> Result<(), TdnnError> {
        check_len(prefix.xmin, self.xmin.len(), rows)?;
        check_len(prefix.xmax, self.xmax.len(), rows)?;
        check_finite(prefix.xmin, &self.xmin)?;
        check_finite(prefix.xmax, &self.xmax)?;
        check_finite(prefix.ymin, &[self.ymin])?;
        check_finite(prefix.ymax, &[self.ymax])?;
        if self.ymin >= self.ymax {
            return Err(TdnnError::Invalid {
                array: prefix.ymin,
                reason: format!("ymin {} must be below ymax {}", self.ymin, self.ymax),
            });
        }
        if let Some(i) = (0..rows).find(|&i| self.xmin[i] > self.xmax[i]) {
            return Err(TdnnError::Invalid {
                array: prefix.xmin,
                reason: format!("row {i}: xmin {} above xmax {}", self.xmin[i], self.xmax[i]),
            });
        }
        Ok(())
    }
}

/// MATLAB `removeconstantrows` settings for outputs: which of the `K` target rows
/// the network computes, and the constant values of the others.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantRows {
    /// 0-based indices of the kept rows (MATLAB `settings.keep − 1`), increasing.
    pub keep: Vec<usize>,
    /// One value per row (`K` of them); those of removed rows are what the
    /// reverse map inserts (MATLAB `settings.value`), those of kept rows are unused.
    pub values: Vec<f64>,
}

/// NARX output feedback (thesis 5.4, MATLAB `narxnet`): past outputs enter the
/// hidden layer as a second delayed input.
#[derive(Debug, Clone, PartialEq)]
pub struct Feedback {
    /// Feedback delays (≥ 1, increasing; MATLAB `feedbackDelays`, default 1:2).
    pub delays: Vec<usize>,
    /// MATLAB `IW{1,2}`: `H × (F·K)`, column block `j` holds all `K` outputs at
    /// delay `delays[j]`.
    pub weights: DMatrix<f64>,
    /// `mapminmax` applied to the fed-back outputs (MATLAB `inputs{2}` settings);
    /// `None` feeds the outputs back unscaled.
    pub map: Option<MapMinMax>,
}

/// Everything a model file holds, MATLAB's layout, `f64`. Build one in code (the
/// trainer does), or read it with [`super::TdnnModel::from_npz`]; validate it into a
/// runnable model with [`super::TdnnModel::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct TdnnSpec {
    /// Free-form model name (MATLAB `net.name`, e.g. `TDNN_dividerand_3_TS`).
    pub name: String,
    /// Input channels before `removeconstantrows` (`C` of them).
    pub channels: Vec<Channel>,
    /// The rate the network was trained at, Hz (thesis: 86 Hz).
    pub sample_rate_hz: f64,
    /// Input delays in model ticks, increasing (MATLAB `inputDelays`, thesis 0:40).
    pub input_delays: Vec<usize>,
    /// `removeconstantrows` on inputs: 0-based kept channel indices, increasing
    /// (`Cp` of them; all channels when nothing was constant).
    pub input_keep: Vec<usize>,
    /// `mapminmax` on the kept input channels (`Cp` rows), if the net has it.
    pub input_map: Option<MapMinMax>,
    /// MATLAB `IW{1,1}`: `H × (D·Cp)`, column block `j` holds all kept channels at
    /// delay `input_delays[j]` (the tapped delay line stacks `[u(t−d₁); u(t−d₂); …]`).
    pub iw: DMatrix<f64>,
    /// MATLAB `b{1}`, `H`.
    pub b1: DVector<f64>,
    /// Hidden layer transfer function (thesis: tansig).
    pub hidden_transfer: Transfer,
    /// MATLAB `LW{2,1}`: `Kp × H`.
    pub lw: DMatrix<f64>,
    /// MATLAB `b{2}`, `Kp`.
    pub b2: DVector<f64>,
    /// Output layer transfer function (thesis: purelin or tansig).
    pub output_transfer: Transfer,
    /// `mapminmax` of the network outputs (`Kp` rows), reversed on the way out.
    pub output_map: Option<MapMinMax>,
    /// `removeconstantrows` of the outputs, reversed on the way out; `None` when
    /// no target row was constant (`K = Kp`).
    pub output_constants: Option<ConstantRows>,
    /// NARX output feedback, if any.
    pub feedback: Option<Feedback>,
    /// Which output is the detector's score (default: the last, i.e. 0 for one
    /// output and the "moving" class of a still/moving softmax classifier).
    pub score_output: Option<usize>,
}

#[derive(Clone, Copy)]
struct Prefix {
    xmin: &'static str,
    xmax: &'static str,
    ymin: &'static str,
    ymax: &'static str,
}

const IN_MAP: Prefix = Prefix { xmin: "in_xmin", xmax: "in_xmax", ymin: "in_ymin", ymax: "in_ymax" };
const OUT_MAP: Prefix = Prefix { xmin: "out_xmin", xmax: "out_xmax", ymin: "out_ymin", ymax: "out_ymax" };
const FB_MAP: Prefix = Prefix { xmin: "fb_xmin", xmax: "fb_xmax", ymin: "fb_ymin", ymax: "fb_ymax" };

/// Longest delay accepted (a guard against absurd files: 4096 ticks is 48 s at 86 Hz).
pub const MAX_DELAY: usize = 4096;

fn check_len(array: &'static str, found: usize, expected: usize) -> Result<(), TdnnError> {
    if found == expected {
        Ok(())
    } else {
        Err(TdnnError::Shape { array, expected: format!("({expected},)"), found: format!("({found},)") })
    }
}

fn check_finite(array: &'static str, v: &[f64]) -> Result<(), TdnnError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(TdnnError::NonFinite { array, index, value: v[index] }),
        None => Ok(()),
    }
}

/// Finite check of a matrix, index reported row-major as numpy would.
fn check_finite_matrix(array: &'static str, m: &DMatrix<f64>) -> Result<(), TdnnError> {
    for r in 0..m.nrows() {
        for c in 0..m.ncols() {
            let v = m[(r, c)];
            if !v.is_finite() {
                return Err(TdnnError::NonFinite { array, index: r * m.ncols() + c, value: v });
            }
        }
    }
    Ok(())
}

fn check_shape(array: &'static str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<(), TdnnError> {
    if m.nrows() == rows && m.ncols() == cols {
        Ok(())
    } else {
        Err(TdnnError::Shape {
            array,
            expected: format!("({rows}, {cols})"),
            found: format!("({}, {})", m.nrows(), m.ncols()),
        })
    }
}

fn check_increasing(array: &'static str, v: &[usize], min: usize, max: usize) -> Result<(), TdnnError> {
    if v.is_empty() {
        return Err(TdnnError::Invalid { array, reason: "must not be empty".into() });
    }
    if let Some(w) = v.windows(2).find(|w| w[0] >= w[1]) {
        return Err(TdnnError::Invalid {
            array,
            reason: format!("must be strictly increasing, found {} then {}", w[0], w[1]),
        });
    }
    if let Some(&x) = v.iter().find(|&&x| x < min || x > max) {
        return Err(TdnnError::Invalid { array, reason: format!("value {x} outside {min}..={max}") });
    }
    Ok(())
}

impl TdnnSpec {
    /// Number of hidden neurons `H`.
    pub fn hidden(&self) -> usize {
        self.b1.len()
    }

    /// Number of outputs the network computes (`Kp`, after `removeconstantrows`).
    pub fn net_outputs(&self) -> usize {
        self.b2.len()
    }

    /// Number of outputs returned (`K`).
    pub fn outputs(&self) -> usize {
        self.output_constants.as_ref().map_or(self.net_outputs(), |c| c.values.len())
    }

    /// The score output index (see [`TdnnSpec::score_output`]).
    pub fn score_index(&self) -> usize {
        self.score_output.unwrap_or(self.outputs().saturating_sub(1))
    }

    /// Check every shape, value and name; the errors name the model-file array.
    pub fn validate(&self) -> Result<(), TdnnError> {
        let c = self.channels.len();
        if c == 0 {
            return Err(TdnnError::Invalid { array: "channels", reason: "no input channels".into() });
        }
        for (i, ch) in self.channels.iter().enumerate() {
            if self.channels[..i].contains(ch) {
                return Err(TdnnError::Invalid { array: "channels", reason: format!("`{ch}` listed twice") });
            }
        }
        if !(self.sample_rate_hz.is_finite() && self.sample_rate_hz > 0.0) {
            return Err(TdnnError::Invalid {
                array: "sample_rate_hz",
                reason: format!("must be a positive rate, found {}", self.sample_rate_hz),
            });
        }
        check_increasing("input_delays", &self.input_delays, 0, MAX_DELAY)?;
        check_increasing("in_keep", &self.input_keep, 0, c - 1)?;
        let cp = self.input_keep.len();
        if let Some(m) = &self.input_map {
            m.validate(IN_MAP, cp)?;
        }
        let h = self.b1.len();
        if h == 0 {
            return Err(TdnnError::Invalid { array: "b1", reason: "no hidden neurons".into() });
        }
        check_shape("IW", &self.iw, h, self.input_delays.len() * cp)?;
        check_finite_matrix("IW", &self.iw)?;
        check_finite("b1", self.b1.as_slice())?;
        let kp = self.b2.len();
        if kp == 0 {
            return Err(TdnnError::Invalid { array: "b2", reason: "no outputs".into() });
        }
        check_shape("LW", &self.lw, kp, h)?;
        check_finite_matrix("LW", &self.lw)?;
        check_finite("b2", self.b2.as_slice())?;
        if self.hidden_transfer == Transfer::Softmax {
            return Err(TdnnError::Invalid {
                array: "transfer1",
                reason: "softmax is supported in the output layer only".into(),
            });
        }
        if self.output_transfer == Transfer::Softmax && kp < 2 {
            return Err(TdnnError::Invalid {
                array: "transfer2",
                reason: "softmax needs at least 2 outputs (one per class)".into(),
            });
        }
        if let Some(m) = &self.output_map {
            m.validate(OUT_MAP, kp)?;
        }
        if let Some(cr) = &self.output_constants {
            let k = cr.values.len();
            if cr.keep.len() != kp {
                return Err(TdnnError::Shape {
                    array: "out_keep",
                    expected: format!("({kp},)"),
                    found: format!("({},)", cr.keep.len()),
                });
            }
            if k < kp {
                return Err(TdnnError::Invalid {
                    array: "out_const",
                    reason: format!("{k} output rows cannot hold {kp} kept rows"),
                });
            }
            check_increasing("out_keep", &cr.keep, 0, k - 1)?;
            check_finite("out_const", &cr.values)?;
        }
        let k = self.outputs();
        if let Some(fb) = &self.feedback {
            check_increasing("feedback_delays", &fb.delays, 1, MAX_DELAY)?;
            check_shape("FW", &fb.weights, h, fb.delays.len() * k)?;
            check_finite_matrix("FW", &fb.weights)?;
            if let Some(m) = &fb.map {
                m.validate(FB_MAP, k)?;
            }
        }
        if self.score_index() >= k {
            return Err(TdnnError::Invalid {
                array: "score_output",
                reason: format!("index {} but the model has {k} outputs", self.score_index()),
            });
        }
        Ok(())
    }

    /// Plain `f64` reference forward pass over a whole recording, written as
    /// directly from MATLAB's definitions as possible (the optimised path is
    /// tested against it). `inputs` is `N × C` row-major; returns `N × K` row-major.
    /// Same warm-up as [`super::TdnnState`]: history before the first sample is the
    /// first sample repeated; feedback history starts at zero (processed domain).
    pub fn reference_forward(&self, inputs: &[f64]) -> Vec<f64> {
        let c = self.channels.len();
        let n = inputs.len() / c.max(1);
        let k = self.outputs();
        let kp = self.net_outputs();
        let h = self.hidden();
        let cp = self.input_keep.len();
        // processed inputs u[t][j]
        let u: Vec<Vec<f64>> = (0..n)
            .map(|t| {
                self.input_keep
                    .iter()
                    .enumerate()
                    .map(|(j, &ch)| {
                        let x = inputs[t * c + ch];
                        self.input_map.as_ref().map_or(x, |m| m.apply(j, x))
                    })
                    .collect()
            })
            .collect();
        let mut out = vec![0.0; n * k];
        let mut fb_hist: Vec<Vec<f64>> = vec![]; // processed fed-back outputs per tick
        for t in 0..n {
            let mut a1 = vec![0.0; h];
            for (i, a) in a1.iter_mut().enumerate() {
                let mut z = self.b1[i];
                for (j, &d) in self.input_delays.iter().enumerate() {
                    let ut = &u[t.saturating_sub(d)];
                    for (ch, u) in ut.iter().enumerate() {
                        z += self.iw[(i, j * cp + ch)] * u;
                    }
                }
                if let Some(fb) = &self.feedback {
                    for (j, &d) in fb.delays.iter().enumerate() {
                        if t >= d {
                            for (q, v) in fb_hist[t - d].iter().enumerate() {
                                z += fb.weights[(i, j * k + q)] * v;
                            }
                        }
                    }
                }
                *a = z;
            }
            self.hidden_transfer.apply(&mut a1);
            let mut n2: Vec<f64> =
                (0..kp).map(|r| self.b2[r] + (0..h).map(|i| self.lw[(r, i)] * a1[i]).sum::<f64>()).collect();
            self.output_transfer.apply(&mut n2);
            let y = &mut out[t * k..(t + 1) * k];
            let yk: Vec<f64> =
                (0..kp).map(|r| self.output_map.as_ref().map_or(n2[r], |m| m.reverse(r, n2[r]))).collect();
            match &self.output_constants {
                Some(cr) => {
                    y.copy_from_slice(&cr.values);
                    for (r, &row) in cr.keep.iter().enumerate() {
                        y[row] = yk[r];
                    }
                }
                None => y.copy_from_slice(&yk),
            }
            if let Some(fb) = &self.feedback {
                fb_hist.push((0..k).map(|q| fb.map.as_ref().map_or(y[q], |m| m.apply(q, y[q]))).collect());
            }
        }
        out
    }
}
