//! Training a TDNN from labelled recordings: pure computation over in-memory arrays.
//!
//! MATLAB trains the thesis' networks with `trainlm` (Levenberg–Marquardt, Table
//! 5.1). LM builds an `N × P` Jacobian (P ≈ 3 700 parameters, N ≈ 40 000 samples:
//! 150 million entries) and solves a `P × P` system every iteration, which is why
//! the thesis' trainings took hours. This trainer uses mini-batch **Adam** on the
//! same mean squared error instead: memory `O(batch × P)`, a few seconds per
//! epoch, and the same stopping rules as MATLAB's `train` (maximum epochs,
//! performance `goal`, `max_fail` consecutive validation failures with the best
//! validation weights restored, `min_grad`). Data division follows MATLAB:
//! `dividerand` (random 70/15/15), `divideblock` (contiguous blocks), or whole
//! recordings held out. Preprocessing is MATLAB's `timedelaynet` default:
//! `removeconstantrows` then `mapminmax` on inputs and targets, configured on all
//! data; samples are the time steps with a full delay line (`preparets`).
//! Weights start from a Nguyen–Widrow style initialisation (MATLAB `initnw`).
//!
//! One addition to MATLAB's `mse`: [`TrainConfig::moving_weight`] weighs the
//! samples whose target is "moving" (above [`TrainConfig::boundary`]) in the
//! error, so that calling a moving sample still, the thesis' unacceptable error
//! (chapter 5), costs more than the opposite. With the default weight 1 the
//! error is MATLAB's plain MSE. Early stopping follows the same weighted error;
//! the reported MSEs stay plain.

use super::spec::{Channel, ConstantRows, MapMinMax, TdnnSpec, Transfer};
use super::{TdnnError, TdnnModel};
use nalgebra::{DMatrix, DVector};

/// One labelled recording at the model's rate.
#[derive(Debug, Clone, Copy)]
pub struct Recording<'a> {
    /// `N × C` raw channel values, row-major, channel order of [`TrainConfig::channels`].
    pub inputs: &'a [f64],
    /// `N × K` targets, row-major (thesis: −1 still, +1 moving).
    pub targets: &'a [f64],
}

/// How samples are split into training, validation and test sets.
#[derive(Debug, Clone, PartialEq)]
pub enum Division {
    /// MATLAB `dividerand`: a random permutation split by the ratios.
    Random,
    /// MATLAB `divideblock`: contiguous blocks in time order (train, validation, test).
    Block,
    /// Whole recordings: these indices validate, these test, the rest train.
    Recordings {
        /// Validation recordings.
        validation: Vec<usize>,
        /// Test recordings.
        test: Vec<usize>,
    },
}

/// Training settings (defaults: the thesis' network and MATLAB's defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct TrainConfig {
    /// Input channels (default: the thesis' six).
    pub channels: Vec<Channel>,
    /// Sample rate of the recordings, Hz (stored in the model).
    pub sample_rate_hz: f64,
    /// Input delays (default 0:40).
    pub input_delays: Vec<usize>,
    /// Hidden neurons (default 15).
    pub hidden: usize,
    /// Hidden transfer function (default tansig).
    pub hidden_transfer: Transfer,
    /// Output transfer function (default purelin; the thesis' "TS" nets: tansig).
    pub output_transfer: Transfer,
    /// Data division (default random).
    pub division: Division,
    /// Train/validation/test ratios (default 0.70/0.15/0.15) for random and block.
    pub ratios: [f64; 3],
    /// Maximum epochs (MATLAB `epochs`, 1000).
    pub epochs: usize,
    /// Stop when the training MSE reaches this (MATLAB `goal`, 0).
    pub goal: f64,
    /// Consecutive validation failures that stop training (MATLAB `max_fail`, 6).
    pub max_fail: usize,
    /// Stop when the gradient norm falls below this (MATLAB `min_grad`, 1e-7).
    pub min_grad: f64,
    /// Adam step size (default 1e-3).
    pub learning_rate: f64,
    /// Samples per Adam step (default 128).
    pub batch_size: usize,
    /// Random seed (initial weights, division, batch order).
    pub seed: u64,
    /// Decision boundary for the confusion matrices: an output (and a target)
    /// above it counts as "moving" (default 0, between the −1 and +1 targets).
    pub boundary: f64,
    /// Weight in the error of the samples whose score target is "moving" (above
    /// `boundary`), relative to the still ones (default 1: MATLAB's plain MSE;
    /// above 1 penalises false "still").
    pub moving_weight: f64,
    /// Model name stored in the file.
    pub name: String,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            channels: Channel::THESIS.to_vec(),
            sample_rate_hz: 86.0,
            input_delays: (0..=40).collect(),
            hidden: 15,
            hidden_transfer: Transfer::Tansig,
            output_transfer: Transfer::Purelin,
            division: Division::Random,
            ratios: [0.70, 0.15, 0.15],
            epochs: 1000,
            goal: 0.0,
            max_fail: 6,
            min_grad: 1e-7,
            learning_rate: 1e-3,
            batch_size: 128,
            seed: 1,
            boundary: 0.0,
            moving_weight: 1.0,
            name: "TDNN".into(),
        }
    }
}

/// Progress after one epoch (for a progress bar).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Epochs done.
    pub epoch: usize,
    /// Maximum epochs.
    pub epochs: usize,
    /// Training MSE (target units).
    pub train_mse: f64,
    /// Validation MSE (NaN without a validation set).
    pub validation_mse: f64,
    /// Consecutive validation failures so far.
    pub validation_fails: usize,
}

/// Why training stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// Maximum epochs reached.
    Epochs,
    /// Training MSE reached the goal.
    Goal,
    /// `max_fail` consecutive validation failures.
    ValidationFails,
    /// Gradient below `min_grad`.
    MinGrad,
    /// The progress callback asked to stop.
    Cancelled,
}

impl StopReason {
    /// Snake-case name for reports: `epochs`, `goal`, `validation_fails`,
    /// `min_grad`, `cancelled`.
    pub fn name(self) -> &'static str {
        match self {
            StopReason::Epochs => "epochs",
            StopReason::Goal => "goal",
            StopReason::ValidationFails => "validation_fails",
            StopReason::MinGrad => "min_grad",
            StopReason::Cancelled => "cancelled",
        }
    }
}

/// Results of one split.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SplitReport {
    /// Samples in the split.
    pub samples: usize,
    /// Mean squared error over all outputs, target units (NaN when empty).
    pub mse: f64,
    /// Confusion matrix of the score output at the boundary:
    /// `[[still→still, still→moving], [moving→still, moving→moving]]`
    /// (rows: target, columns: output).
    pub confusion: [[u64; 2]; 2],
}

/// What training did.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    /// Epochs run.
    pub epochs: usize,
    /// Epoch whose weights were kept (best validation MSE).
    pub best_epoch: usize,
    /// Why it stopped.
    pub stop: StopReason,
    /// Training split.
    pub train: SplitReport,
    /// Validation split.
    pub validation: SplitReport,
    /// Test split.
    pub test: SplitReport,
}

/// SplitMix64: small, seedable, good enough for shuffles and initial weights.
struct Rng(u64);
impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in −1..1.
    fn sym(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = (self.next_u64() % (i as u64 + 1)) as usize;
            v.swap(i, j);
        }
    }
}

/// Derivative of a transfer function from its output `a`. `hardlims` has no
/// gradient (a network with it does not train); for `softmax` only the diagonal
/// of its Jacobian is used (MSE training of a classifier: an approximation).
fn derivative(f: Transfer, a: f64) -> f64 {
    match f {
        Transfer::Tansig => 1.0 - a * a,
        Transfer::Logsig | Transfer::Softmax => a * (1.0 - a),
        Transfer::Purelin => 1.0,
        Transfer::Hardlims => 0.0,
    }
}

struct Net {
    iw: DMatrix<f64>,
    b1: DVector<f64>,
    lw: DMatrix<f64>,
    b2: DVector<f64>,
}

struct Data {
    /// Processed inputs per recording, `N × Cp` row-major.
    u: Vec<Vec<f64>>,
    /// Processed targets per recording, `N × Kp`.
    t: Vec<Vec<f64>>,
    /// Error weight of every sample per recording ([`TrainConfig::moving_weight`]).
    w: Vec<Vec<f64>>,
    cp: usize,
    kp: usize,
    delays: Vec<usize>,
}

impl Data {
    /// Window of sample `(r, t)` into `row` (MATLAB column order).
    fn window(&self, (r, t): (usize, usize), row: &mut [f64]) {
        for (j, &d) in self.delays.iter().enumerate() {
            let s = (t - d) * self.cp;
            row[j * self.cp..(j + 1) * self.cp].copy_from_slice(&self.u[r][s..s + self.cp]);
        }
    }
}

fn invalid(array: &'static str, reason: String) -> TdnnError {
    TdnnError::Invalid { array, reason }
}

/// Train a network. `progress` runs after every epoch; returning `false` stops
/// training (the best weights so far are kept).
pub fn train(
    recordings: &[Recording<'_>],
    cfg: &TrainConfig,
    mut progress: impl FnMut(&Progress) -> bool,
) -> Result<(TdnnModel, TrainReport), TdnnError> {
    let c = cfg.channels.len();
    if recordings.is_empty() || c == 0 {
        return Err(invalid("inputs", "no recordings or no channels".into()));
    }
    let maxd = cfg.input_delays.iter().copied().max().unwrap_or(0);
    let mut k = 0;
    for (i, r) in recordings.iter().enumerate() {
        let n = r.inputs.len() / c;
        if r.inputs.len() != n * c || n == 0 || r.targets.len() % n != 0 {
            return Err(invalid(
                "inputs",
                format!("recording {i}: inputs and targets do not form N × C and N × K"),
            ));
        }
        let kr = r.targets.len() / n;
        if k != 0 && kr != k {
            return Err(invalid("targets", format!("recording {i} has {kr} outputs, others {k}")));
        }
        k = kr;
        if let Some(j) = r.inputs.iter().chain(r.targets).position(|v| !v.is_finite()) {
            return Err(invalid("inputs", format!("recording {i}: non-finite value at {j}")));
        }
    }
    // MATLAB configures the process settings on all data
    let column = |inputs: bool, w: usize, j: usize| -> Vec<f64> {
        recordings
            .iter()
            .flat_map(|r| (if inputs { r.inputs } else { r.targets }).chunks_exact(w).map(move |s| s[j]))
            .collect()
    };
    let in_rows: Vec<Vec<f64>> = (0..c).map(|j| column(true, c, j)).collect();
    let out_rows: Vec<Vec<f64>> = (0..k).map(|j| column(false, k, j)).collect();
    let constant = |v: &[f64]| v.iter().all(|x| *x == v[0]);
    let keep: Vec<usize> = (0..c).filter(|&j| !constant(&in_rows[j])).collect();
    let okeep: Vec<usize> = (0..k).filter(|&j| !constant(&out_rows[j])).collect();
    if keep.is_empty() || okeep.is_empty() {
        return Err(invalid("inputs", "every input channel or every target is constant".into()));
    }
    if !(cfg.moving_weight.is_finite() && cfg.moving_weight > 0.0) {
        return Err(invalid("moving_weight", format!("must be positive, found {}", cfg.moving_weight)));
    }
    let in_map = MapMinMax::fit(keep.iter().map(|&j| in_rows[j].as_slice()));
    let out_map = MapMinMax::fit(okeep.iter().map(|&j| out_rows[j].as_slice()));
    let (cp, kp) = (keep.len(), okeep.len());
    let data = Data {
        u: recordings
            .iter()
            .map(|r| {
                r.inputs
                    .chunks_exact(c)
                    .flat_map(|s| keep.iter().enumerate().map(|(i, &j)| in_map.apply(i, s[j])))
                    .collect()
            })
            .collect(),
        t: recordings
            .iter()
            .map(|r| {
                r.targets
                    .chunks_exact(k)
                    .flat_map(|s| okeep.iter().enumerate().map(|(i, &j)| out_map.apply(i, s[j])))
                    .collect()
            })
            .collect(),
        // the score output is the last one (the model's default `score_output`)
        w: recordings
            .iter()
            .map(|r| {
                r.targets
                    .chunks_exact(k)
                    .map(|s| if s[k - 1] > cfg.boundary { cfg.moving_weight } else { 1.0 })
                    .collect()
            })
            .collect(),
        cp,
        kp,
        delays: cfg.input_delays.clone(),
    };
    // samples with a full delay line, divided
    let mut rng = Rng(cfg.seed ^ 0x7D_4E_11);
    let samples: Vec<(usize, usize)> = recordings
        .iter()
        .enumerate()
        .flat_map(|(r, rec)| (maxd..rec.inputs.len() / c).map(move |t| (r, t)))
        .collect();
    if samples.is_empty() {
        return Err(invalid(
            "inputs",
            format!("no recording is longer than the delay line ({} samples)", maxd + 1),
        ));
    }
    let [tr, va, _] = cfg.ratios;
    let (train_s, val_s, test_s): (Vec<_>, Vec<_>, Vec<_>) = match &cfg.division {
        Division::Recordings { validation, test } => {
            let pick =
                |f: &dyn Fn(usize) -> bool| samples.iter().copied().filter(|s| f(s.0)).collect::<Vec<_>>();
            (
                pick(&|r| !validation.contains(&r) && !test.contains(&r)),
                pick(&|r| validation.contains(&r)),
                pick(&|r| test.contains(&r)),
            )
        }
        d => {
            let mut s = samples.clone();
            if *d == Division::Random {
                rng.shuffle(&mut s);
            }
            let n = s.len();
            let a = ((n as f64) * tr).round() as usize;
            let b = (a + ((n as f64) * va).round() as usize).min(n);
            (s[..a].to_vec(), s[a..b].to_vec(), s[b..].to_vec())
        }
    };
    if train_s.is_empty() {
        return Err(invalid("inputs", "the training split is empty".into()));
    }
    let h = cfg.hidden;
    let cols = cfg.input_delays.len() * cp;
    let mut net = init(&mut rng, h, cols, kp);
    let cfg_f = (cfg.hidden_transfer, cfg.output_transfer);

    let n_params = h * cols + h + kp * h + kp;
    let (mut m1, mut m2) = (vec![0.0; n_params], vec![0.0; n_params]);
    let (b1c, b2c, eps) = (0.9f64, 0.999f64, 1e-8);
    let mut step = 0i32;
    let mut order = train_s.clone();
    let mut best = (f64::INFINITY, 0usize, net_params(&net));
    let mut fails = 0;
    let mut stop = StopReason::Epochs;
    let mut epoch = 0;
    let bs = cfg.batch_size.max(1);
    while epoch < cfg.epochs {
        epoch += 1;
        rng.shuffle(&mut order);
        let mut gnorm2 = 0.0;
        for batch in order.chunks(bs) {
            let g = gradient(&net, &data, batch, cfg_f);
            gnorm2 = g.iter().map(|v| v * v).sum::<f64>();
            step += 1;
            let mut p = net_params(&net);
            let lr = cfg.learning_rate * (1.0 - b2c.powi(step)).sqrt() / (1.0 - b1c.powi(step));
            for i in 0..n_params {
                m1[i] = b1c * m1[i] + (1.0 - b1c) * g[i];
                m2[i] = b2c * m2[i] + (1.0 - b2c) * g[i] * g[i];
                p[i] -= lr * m1[i] / (m2[i].sqrt() + eps);
            }
            set_params(&mut net, &p);
        }
        let (train_mse, train_w) = mse(&net, &data, &train_s, cfg_f, &out_map);
        let (val_mse, val_w) =
            if val_s.is_empty() { (f64::NAN, f64::NAN) } else { mse(&net, &data, &val_s, cfg_f, &out_map) };
        let score = if val_s.is_empty() { train_w } else { val_w };
        if score < best.0 {
            best = (score, epoch, net_params(&net));
            fails = 0;
        } else {
            fails += 1;
        }
        let go_on = progress(&Progress {
            epoch,
            epochs: cfg.epochs,
            train_mse,
            validation_mse: val_mse,
            validation_fails: fails,
        });
        if !go_on {
            stop = StopReason::Cancelled;
            break;
        }
        if train_mse <= cfg.goal {
            stop = StopReason::Goal;
            break;
        }
        if !val_s.is_empty() && fails >= cfg.max_fail {
            stop = StopReason::ValidationFails;
            break;
        }
        if gnorm2.sqrt() < cfg.min_grad {
            stop = StopReason::MinGrad;
            break;
        }
    }
    set_params(&mut net, &best.2);
    let spec = TdnnSpec {
        name: cfg.name.clone(),
        channels: cfg.channels.clone(),
        sample_rate_hz: cfg.sample_rate_hz,
        input_delays: cfg.input_delays.clone(),
        input_keep: keep,
        input_map: Some(in_map),
        iw: net.iw.clone(),
        b1: net.b1.clone(),
        hidden_transfer: cfg.hidden_transfer,
        lw: net.lw.clone(),
        b2: net.b2.clone(),
        output_transfer: cfg.output_transfer,
        output_constants: (kp < k)
            .then(|| ConstantRows { keep: okeep.clone(), values: (0..k).map(|j| out_rows[j][0]).collect() }),
        output_map: Some(out_map.clone()),
        feedback: None,
        score_output: None,
    };
    let model = TdnnModel::new(spec)?;
    let split = |s: &[(usize, usize)]| split_report(&model, recordings, k, s, cfg.boundary);
    let report = TrainReport {
        epochs: epoch,
        best_epoch: best.1,
        stop,
        train: split(&train_s),
        validation: split(&val_s),
        test: split(&test_s),
    };
    Ok((model, report))
}

fn init(rng: &mut Rng, h: usize, cols: usize, kp: usize) -> Net {
    // Nguyen–Widrow: random directions, row norm 0.7·H^(1/n), biases spread over ±norm
    let beta = 0.7 * (h as f64).powf(1.0 / cols as f64);
    let mut iw = DMatrix::from_fn(h, cols, |_, _| rng.sym());
    for mut row in iw.row_iter_mut() {
        let n = row.norm().max(1e-12);
        row *= beta / n;
    }
    let b1 = DVector::from_fn(h, |_, _| rng.sym() * beta);
    let lw = DMatrix::from_fn(kp, h, |_, _| rng.sym() * 0.5);
    let b2 = DVector::from_fn(kp, |_, _| rng.sym() * 0.1);
    Net { iw, b1, lw, b2 }
}

fn net_params(n: &Net) -> Vec<f64> {
    n.iw.iter().chain(n.b1.iter()).chain(n.lw.iter()).chain(n.b2.iter()).copied().collect()
}

fn set_params(n: &mut Net, p: &[f64]) {
    let mut it = p.iter().copied();
    for v in n.iw.iter_mut().chain(n.b1.iter_mut()).chain(n.lw.iter_mut()).chain(n.b2.iter_mut()) {
        *v = it.next().unwrap_or(0.0);
    }
}

/// Forward a batch: windows `P` (B × cols), hidden `A1` (B × H), outputs `Y` (B × Kp).
fn forward(
    net: &Net,
    data: &Data,
    batch: &[(usize, usize)],
    (f1, f2): (Transfer, Transfer),
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let cols = net.iw.ncols();
    let mut p = DMatrix::zeros(batch.len(), cols);
    let mut row = vec![0.0; cols];
    for (i, &s) in batch.iter().enumerate() {
        data.window(s, &mut row);
        for (j, v) in row.iter().enumerate() {
            p[(i, j)] = *v;
        }
    }
    let mut a1 = &p * net.iw.transpose();
    for mut r in a1.row_iter_mut() {
        r += net.b1.transpose();
        let mut v: Vec<f64> = r.iter().copied().collect();
        f1.apply(&mut v);
        r.copy_from_slice(&v);
    }
    let mut y = &a1 * net.lw.transpose();
    for mut r in y.row_iter_mut() {
        r += net.b2.transpose();
        let mut v: Vec<f64> = r.iter().copied().collect();
        f2.apply(&mut v);
        r.copy_from_slice(&v);
    }
    (p, a1, y)
}

fn targets(data: &Data, batch: &[(usize, usize)]) -> DMatrix<f64> {
    DMatrix::from_fn(batch.len(), data.kp, |i, j| {
        let (r, t) = batch[i];
        data.t[r][t * data.kp + j]
    })
}

fn weight(data: &Data, (r, t): (usize, usize)) -> f64 {
    data.w[r][t]
}

/// Gradient of the weighted MSE (normalised target space; the plain MSE with
/// unit weights), parameter order of [`net_params`].
fn gradient(net: &Net, data: &Data, batch: &[(usize, usize)], f: (Transfer, Transfer)) -> Vec<f64> {
    let (p, a1, y) = forward(net, data, batch, f);
    let t = targets(data, batch);
    let w: Vec<f64> = batch.iter().map(|&s| weight(data, s)).collect();
    let scale = 2.0 / (w.iter().sum::<f64>() * data.kp as f64);
    let d2 = DMatrix::from_fn(y.nrows(), y.ncols(), |i, j| {
        scale * w[i] * (y[(i, j)] - t[(i, j)]) * derivative(f.1, y[(i, j)])
    });
    let glw = d2.transpose() * &a1;
    let gb2 = d2.row_sum().transpose();
    let da1 = &d2 * &net.lw;
    let d1 = DMatrix::from_fn(a1.nrows(), a1.ncols(), |i, j| da1[(i, j)] * derivative(f.0, a1[(i, j)]));
    let giw = d1.transpose() * &p;
    let gb1 = d1.row_sum().transpose();
    giw.iter().chain(gb1.iter()).chain(glw.iter()).chain(gb2.iter()).copied().collect()
}

/// Plain and weighted MSE in target units over a split.
fn mse(
    net: &Net,
    data: &Data,
    split: &[(usize, usize)],
    f: (Transfer, Transfer),
    out_map: &MapMinMax,
) -> (f64, f64) {
    let (mut sum, mut wsum, mut wtot) = (0.0, 0.0, 0.0);
    for chunk in split.chunks(1024) {
        let (_, _, y) = forward(net, data, chunk, f);
        let t = targets(data, chunk);
        for i in 0..y.nrows() {
            let w = weight(data, chunk[i]);
            wtot += w;
            for j in 0..y.ncols() {
                let e = out_map.reverse(j, y[(i, j)]) - out_map.reverse(j, t[(i, j)]);
                sum += e * e;
                wsum += w * e * e;
            }
        }
    }
    let kp = data.kp as f64;
    (sum / (split.len() as f64 * kp), wsum / (wtot * kp))
}

/// MSE and confusion matrix of the finished model over a split (all outputs).
fn split_report(
    model: &TdnnModel,
    recs: &[Recording<'_>],
    k: usize,
    split: &[(usize, usize)],
    boundary: f64,
) -> SplitReport {
    let mut rep = SplitReport { samples: split.len(), mse: f64::NAN, confusion: [[0; 2]; 2] };
    if split.is_empty() {
        return rep;
    }
    let outs: Vec<Vec<f64>> = recs
        .iter()
        .map(|r| {
            let mut y = vec![0.0; r.targets.len()];
            // inputs were validated as N × C
            if model.predict_batch(r.inputs, &mut y).is_err() {
                y.iter_mut().for_each(|v| *v = f64::NAN);
            }
            y
        })
        .collect();
    let si = model.score_index();
    let mut sum = 0.0;
    for &(r, t) in split {
        let y = &outs[r][t * k..(t + 1) * k];
        let tg = &recs[r].targets[t * k..(t + 1) * k];
        sum += y.iter().zip(tg).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
        let (yt, yo) = (usize::from(tg[si] > boundary), usize::from(y[si] > boundary));
        rep.confusion[yt][yo] += 1;
    }
    rep.mse = sum / (split.len() * k) as f64;
    rep
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Still = small noise around 1 g, moving = a 2 Hz swing; target −1 / +1.
    fn synthetic(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut r = Rng(seed);
        let (mut x, mut t) = (vec![], vec![]);
        for i in 0..n {
            let moving = (i / 60) % 2 == 1;
            let s = (i as f64 * 0.3).sin();
            let a = if moving { 40.0 * s } else { 0.0 };
            x.extend([
                a + r.sym(),
                0.5 * a + r.sym(),
                r.sym(),
                0.01 * r.sym(),
                0.01 * r.sym(),
                1.0 + 0.3 * s * f64::from(u8::from(moving)) + 0.01 * r.sym(),
            ]);
            t.push(if moving { 1.0 } else { -1.0 });
        }
        (x, t)
    }

    fn small_cfg() -> TrainConfig {
        TrainConfig {
            input_delays: (0..=5).collect(),
            hidden: 4,
            epochs: 30,
            batch_size: 32,
            learning_rate: 1e-2,
            ..Default::default()
        }
    }

    #[test]
    fn learns_still_versus_moving_and_reports() {
        let (x, t) = synthetic(1200, 3);
        let rec = [Recording { inputs: &x, targets: &t }];
        let mut seen = 0;
        let (model, rep) = train(&rec, &small_cfg(), |p| {
            seen = p.epoch;
            true
        })
        .unwrap();
        assert_eq!(seen, rep.epochs);
        assert!(rep.best_epoch >= 1 && rep.best_epoch <= rep.epochs);
        let total = rep.train.samples + rep.validation.samples + rep.test.samples;
        assert_eq!(total, 1200 - 5);
        assert!((rep.train.samples as f64 / total as f64 - 0.7).abs() < 0.01);
        assert!(rep.test.mse < 0.2, "test mse {}", rep.test.mse);
        let c = rep.test.confusion;
        let acc = (c[0][0] + c[1][1]) as f64 / rep.test.samples as f64;
        assert!(acc > 0.9, "test accuracy {acc}: {c:?}");
        // the model is a normal model: it saves and loads
        let mut buf = std::io::Cursor::new(Vec::new());
        model.save_npz(&mut buf).unwrap();
        TdnnModel::from_npz(std::io::Cursor::new(buf.into_inner())).unwrap();
    }

    #[test]
    fn seeded_and_cancellable_with_block_and_recording_division() {
        let (x, t) = synthetic(500, 4);
        let rec = [Recording { inputs: &x, targets: &t }];
        let cfg = TrainConfig { epochs: 3, division: Division::Block, ..small_cfg() };
        let (a, ra) = train(&rec, &cfg, |_| true).unwrap();
        let (b, _) = train(&rec, &cfg, |_| true).unwrap();
        assert_eq!(a.spec(), b.spec(), "same seed, same model");
        assert_eq!(ra.epochs, 3);
        assert_eq!(ra.stop, StopReason::Epochs);
        let (_, rc) = train(&rec, &cfg, |p| p.epoch < 2).unwrap();
        assert_eq!((rc.epochs, rc.stop), (2, StopReason::Cancelled));
        assert_eq!((ra.stop.name(), rc.stop.name()), ("epochs", "cancelled"));
        let (x2, t2) = synthetic(300, 5);
        let recs = [Recording { inputs: &x, targets: &t }, Recording { inputs: &x2, targets: &t2 }];
        let cfg = TrainConfig {
            epochs: 2,
            division: Division::Recordings { validation: vec![1], test: vec![] },
            ..small_cfg()
        };
        let (_, r) = train(&recs, &cfg, |_| true).unwrap();
        assert_eq!((r.train.samples, r.validation.samples, r.test.samples), (495, 295, 0));
    }

    #[test]
    fn early_stopping_on_validation_failures() {
        let (x, t) = synthetic(600, 6);
        let rec = [Recording { inputs: &x, targets: &t }];
        // a huge step size makes validation worse at once
        let cfg = TrainConfig { epochs: 200, max_fail: 2, learning_rate: 5.0, ..small_cfg() };
        let (_, r) = train(&rec, &cfg, |_| true).unwrap();
        assert_eq!(r.stop, StopReason::ValidationFails);
        assert!(r.epochs < 200);
        assert_eq!(r.epochs - r.best_epoch, 2);
    }

    /// Weighing the moving samples moves the errors to the still side: fewer
    /// moving samples called still, more still samples called moving.
    #[test]
    fn moving_weight_penalises_false_still() {
        // labels that the inputs cannot fully explain: every 7th sample flipped
        let (x, mut t) = synthetic(1200, 7);
        for (i, v) in t.iter_mut().enumerate() {
            if i % 7 == 3 {
                *v = -*v;
            }
        }
        let rec = [Recording { inputs: &x, targets: &t }];
        let confusion = |w: f64| {
            let cfg = TrainConfig { moving_weight: w, division: Division::Block, ..small_cfg() };
            let (_, r) = train(&rec, &cfg, |_| true).unwrap();
            let c = r.train.confusion;
            (c[1][0] as f64 / (c[1][0] + c[1][1]) as f64, c[0][1] as f64 / (c[0][0] + c[0][1]) as f64)
        };
        let (false_still_1, false_moving_1) = confusion(1.0);
        let (false_still_9, false_moving_9) = confusion(9.0);
        assert!(false_still_9 < false_still_1, "false still {false_still_9} vs {false_still_1}");
        assert!(false_moving_9 > false_moving_1, "false moving {false_moving_9} vs {false_moving_1}");
        let bad = TrainConfig { moving_weight: 0.0, ..small_cfg() };
        assert!(train(&rec, &bad, |_| true).unwrap_err().to_string().contains("moving_weight"));
    }

    #[test]
    fn rejects_bad_input() {
        let rec = [Recording { inputs: &[0.0; 13], targets: &[0.0; 2] }];
        assert!(train(&rec, &TrainConfig::default(), |_| true).is_err());
        assert!(train(&[], &TrainConfig::default(), |_| true).is_err());
    }
}

/// Training inputs at the model's rate: the channels of `samples` (calibrated,
/// as [`crate::engine::Engine::last_detector_input`] gives them) on the tick grid
/// of [`super::TdnnScorer`] (ticks every `1/rate_hz` s from the first sample,
/// channel values linearly interpolated between the samples around each tick),
/// and the still labels (`true` = still) at the same ticks as targets: −1 still,
/// +1 moving (the thesis' convention, 5.2), taken from the nearer sample.
///
/// Returns `(inputs N×C row-major, targets N×1)`. Samples must have increasing
/// times; a sample whose time does not advance is skipped, as the scorer does.
pub fn resample_for_training(
    samples: &[crate::types::Sample],
    still: &[bool],
    channels: &[Channel],
    rate_hz: f64,
) -> (Vec<f64>, Vec<f64>) {
    let c = channels.len();
    let mut inputs = Vec::new();
    let mut targets = Vec::new();
    if samples.is_empty() || samples.len() != still.len() || rate_hz.is_nan() || rate_hz <= 0.0 {
        return (inputs, targets);
    }
    let dt = 1.0 / rate_hz;
    let t0 = samples[0].time_s;
    let mut tick = 0u64;
    let mut prev: Option<(f64, Vec<f64>, bool)> = None;
    for (s, &st) in samples.iter().zip(still) {
        let cur: Vec<f64> = channels.iter().map(|ch| ch.extract(s)).collect();
        let t = s.time_s;
        match &prev {
            None => {
                inputs.extend_from_slice(&cur);
                targets.push(if st { -1.0 } else { 1.0 });
                tick = 1;
            }
            Some((pt, pv, pst)) if t > *pt => loop {
                let tau = t0 + tick as f64 * dt;
                if tau > t {
                    break;
                }
                let a = ((tau - pt) / (t - pt)).clamp(0.0, 1.0);
                inputs.extend((0..c).map(|j| pv[j] + a * (cur[j] - pv[j])));
                let label = if a < 0.5 { *pst } else { st };
                targets.push(if label { -1.0 } else { 1.0 });
                tick += 1;
            },
            Some(_) => continue,
        }
        prev = Some((t, cur, st));
    }
    (inputs, targets)
}

/// Training data for one labelled recording exactly as `ins-cli train` prepares
/// it: the samples run through an engine for `cfg` in the `zupt` mode, so that
/// the network learns from the calibrated inputs it sees in operation
/// ([`crate::engine::Engine::last_detector_input`]), then
/// [`resample_for_training`] to `rate_hz` with `still` (`true` = still) as labels.
pub fn engine_training_data(
    cfg: &crate::config::Config,
    samples: &[crate::types::Sample],
    still: &[bool],
    channels: &[Channel],
    rate_hz: f64,
) -> Result<(Vec<f64>, Vec<f64>), crate::engine::EngineError> {
    let mut engine =
        crate::engine::Engine::new(crate::config::Config { mode: crate::config::Mode::Zupt, ..cfg.clone() })?;
    let det: Vec<crate::types::Sample> = samples
        .iter()
        .map(|s| {
            engine.step(s);
            *engine.last_detector_input()
        })
        .collect();
    Ok(resample_for_training(&det, still, channels, rate_hz))
}

#[cfg(test)]
mod resample_tests {
    use super::*;
    use crate::types::Sample;
    use nalgebra::Vector3;

    #[test]
    fn resampling_halves_a_200_hz_stream_to_100_hz() {
        let samples: Vec<Sample> = (0..10)
            .map(|k| Sample {
                time_s: k as f64 * 0.005,
                gyr_dps: Vector3::new(k as f64, 0.0, 0.0),
                acc_g: Vector3::z(),
                ..Default::default()
            })
            .collect();
        let still: Vec<bool> = (0..10).map(|k| k < 5).collect();
        let (x, y) = resample_for_training(&samples, &still, &[Channel::GyrX], 100.0);
        assert_eq!(x, vec![0.0, 2.0, 4.0, 6.0, 8.0]);
        assert_eq!(y, vec![-1.0, -1.0, -1.0, 1.0, 1.0]);
    }

    #[test]
    fn engine_training_data_is_calibrated() {
        // still, with a gyro bias of 1 deg/s: the start-up calibration removes it
        let samples: Vec<Sample> = (0..1000)
            .map(|k| Sample {
                time_s: k as f64 / 100.0,
                gyr_dps: Vector3::new(1.0, 0.0, 0.0),
                acc_g: Vector3::z(),
                ..Default::default()
            })
            .collect();
        let still = vec![true; samples.len()];
        let cfg = crate::config::Config::default();
        let (x, y) = engine_training_data(&cfg, &samples, &still, &[Channel::GyrX], 100.0).unwrap();
        assert_eq!((x.len(), y.len()), (1000, 1000));
        assert!(x[900..].iter().all(|g| g.abs() < 1e-9), "bias removed: {}", x[999]);
        assert!(y.iter().all(|t| *t == -1.0));
        let ann = crate::config::Config { mode: crate::config::Mode::Ann, ..cfg };
        assert!(
            engine_training_data(&ann, &samples, &still, &[Channel::GyrX], 100.0).is_ok(),
            "runs as zupt"
        );
    }
}
