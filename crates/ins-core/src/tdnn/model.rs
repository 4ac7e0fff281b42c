//! [`TdnnModel`]: a validated [`TdnnSpec`] with weights laid out for the kernel.

use super::kernel::{self, Kernel, LANES, ROWS, Weights};
use super::spec::{Channel, TdnnSpec, Transfer};
use super::{TdnnError, TdnnState};
use std::sync::Arc;

/// Feedback weights in the order the state reads them.
#[derive(Debug, Clone)]
pub(crate) struct FeedbackLayout {
    /// Delays, as in the spec.
    pub(crate) delays: Vec<usize>,
    /// Ring length: the longest delay.
    pub(crate) ring: usize,
    /// `FW`, `H × (F·K)` row-major.
    pub(crate) fw: Vec<f64>,
    /// `(xmin, gain)` per output and `ymin` of the feedback `mapminmax`, if any.
    pub(crate) map: Option<(Vec<(f64, f64)>, f64)>,
}

/// An immutable, validated network. Cheap to share between streams with
/// [`Arc`]; each stream runs its own [`TdnnState`] (see [`TdnnModel::state`]).
#[derive(Debug, Clone)]
pub struct TdnnModel {
    spec: TdnnSpec,
    pub(crate) kernel: Kernel,
    /// Channels before `removeconstantrows`.
    pub(crate) c: usize,
    /// Kept channels (the frame width).
    pub(crate) cp: usize,
    pub(crate) h: usize,
    /// `h` rounded up to the kernel's row group.
    pub(crate) hpad: usize,
    pub(crate) kp: usize,
    pub(crate) k: usize,
    /// Window length in frames: `max(input_delays) + 1`.
    pub(crate) taps: usize,
    /// Row stride of `w`: `taps·cp` rounded up to [`LANES`].
    pub(crate) stride: usize,
    /// Kept channel indices.
    pub(crate) keep: Vec<usize>,
    /// Per kept channel `(xmin, gain)` of the input `mapminmax`, with `ymin`.
    pub(crate) in_map: Option<(Vec<(f64, f64)>, f64)>,
    /// `hpad × stride` weights, window order (oldest tap first), zero padded,
    /// in the kernels' block layouts.
    pub(crate) w: Weights,
    /// Hidden biases, padded to `hpad` with zeros.
    pub(crate) b1: Vec<f32>,
    /// `LW`, `Kp × H` row-major.
    pub(crate) lw: Vec<f64>,
    pub(crate) b2: Vec<f64>,
    /// `(xmin, gain)` per net output and `ymin` of the output `mapminmax`, if any.
    pub(crate) out_map: Option<(Vec<(f64, f64)>, f64)>,
    pub(crate) fb: Option<FeedbackLayout>,
    score: usize,
}

fn map_layout(m: &Option<super::MapMinMax>) -> Option<(Vec<(f64, f64)>, f64)> {
    m.as_ref().map(|m| ((0..m.xmin.len()).map(|i| (m.xmin[i], m.gain(i))).collect(), m.ymin))
}

/// Samples per block of [`TdnnModel::predict_batch`] (bounds its scratch memory).
const BLOCK: usize = 512;

impl TdnnModel {
    /// Validate a spec (every error names the model-file array) and lay out the
    /// weights for the kernel.
    pub fn new(spec: TdnnSpec) -> Result<TdnnModel, TdnnError> {
        spec.validate()?;
        let c = spec.channels.len();
        let cp = spec.input_keep.len();
        let h = spec.hidden();
        let hpad = h.div_ceil(ROWS) * ROWS;
        let kp = spec.net_outputs();
        let k = spec.outputs();
        let taps = spec.input_delays.iter().copied().max().unwrap_or(0) + 1;
        let stride = (taps * cp).div_ceil(LANES) * LANES;
        let mut w = vec![0f32; hpad * stride];
        for r in 0..h {
            for (j, &d) in spec.input_delays.iter().enumerate() {
                let frame = taps - 1 - d;
                for ch in 0..cp {
                    w[r * stride + frame * cp + ch] = spec.iw[(r, j * cp + ch)] as f32;
                }
            }
        }
        let mut b1 = vec![0f32; hpad];
        for (d, s) in b1.iter_mut().zip(spec.b1.iter()) {
            *d = *s as f32;
        }
        let lw = (0..kp).flat_map(|r| (0..h).map(move |i| (r, i))).map(|(r, i)| spec.lw[(r, i)]).collect();
        let fb = spec.feedback.as_ref().map(|f| FeedbackLayout {
            delays: f.delays.clone(),
            ring: f.delays.iter().copied().max().unwrap_or(1),
            fw: (0..h)
                .flat_map(|r| (0..f.weights.ncols()).map(move |q| (r, q)))
                .map(|(r, q)| f.weights[(r, q)])
                .collect(),
            map: map_layout(&f.map),
        });
        Ok(TdnnModel {
            kernel: Kernel::detect(),
            c,
            cp,
            h,
            hpad,
            kp,
            k,
            taps,
            stride,
            keep: spec.input_keep.clone(),
            in_map: map_layout(&spec.input_map),
            w: Weights::new(&w, h, hpad, stride),
            b1,
            lw,
            b2: spec.b2.as_slice().to_vec(),
            out_map: map_layout(&spec.output_map),
            fb,
            score: spec.score_index(),
            spec,
        })
    }

    /// Force the portable kernel (tests compare the variants).
    #[cfg(test)]
    pub(crate) fn with_portable_kernel(mut self) -> Self {
        self.kernel = Kernel::Portable;
        self
    }

    /// The description this model was built from (what [`TdnnModel::save_npz`] writes).
    pub fn spec(&self) -> &TdnnSpec {
        &self.spec
    }

    /// Input channels, in the order [`TdnnState::push`] expects them.
    pub fn channels(&self) -> &[Channel] {
        &self.spec.channels
    }

    /// The model's sample rate, Hz.
    pub fn sample_rate_hz(&self) -> f64 {
        self.spec.sample_rate_hz
    }

    /// Number of outputs `K`.
    pub fn outputs(&self) -> usize {
        self.k
    }

    /// Number of hidden neurons `H`.
    pub fn hidden(&self) -> usize {
        self.h
    }

    /// Window length in model ticks: `max(input_delays) + 1` (41 for 0:40).
    pub fn taps(&self) -> usize {
        self.taps
    }

    /// Index of the output the detector uses as its score.
    pub fn score_index(&self) -> usize {
        self.score
    }

    /// Whether the output layer is a softmax classifier.
    pub fn is_classifier(&self) -> bool {
        self.spec.output_transfer == Transfer::Softmax
    }

    /// A fresh per-stream state.
    pub fn state(self: &Arc<Self>) -> TdnnState {
        TdnnState::new(Arc::clone(self))
    }

    /// Input preprocessing of kept channel `j`: `mapminmax` as MATLAB applies it.
    #[inline(always)]
    pub(crate) fn pre(&self, j: usize, x: f64) -> f64 {
        match &self.in_map {
            Some((m, ymin)) => (x - m[j].0) * m[j].1 + ymin,
            None => x,
        }
    }

    /// Output layer and postprocessing: `a` (hidden activations, `hpad`) → `y` (`K`).
    #[inline]
    pub(crate) fn output_layer(&self, a: &[f32], n2: &mut [f64], y: &mut [f64]) {
        let a = &a[..self.h];
        for (r, n) in n2.iter_mut().enumerate() {
            let row = &self.lw[r * self.h..(r + 1) * self.h];
            *n = self.b2[r] + row.iter().zip(a).map(|(w, x)| w * f64::from(*x)).sum::<f64>();
        }
        kernel::activate(self.kernel, self.spec.output_transfer, n2);
        if let Some((m, ymin)) = &self.out_map {
            for (r, n) in n2.iter_mut().enumerate() {
                *n = (*n - ymin) / m[r].1 + m[r].0;
            }
        }
        match &self.spec.output_constants {
            Some(cr) => {
                y.copy_from_slice(&cr.values);
                for (r, &row) in cr.keep.iter().enumerate() {
                    y[row] = n2[r];
                }
            }
            None => y.copy_from_slice(n2),
        }
    }

    /// Run a whole recording from a fresh state: `inputs` is `N × C` row-major
    /// (channel order of [`TdnnModel::channels`], model rate), `out` receives
    /// `N × K` row-major. Equals pushing the samples one by one into a new
    /// [`TdnnState`] (up to `f32` summation order); faster, since consecutive
    /// windows share their loads. Allocates scratch for one block of samples.
    pub fn predict_batch(&self, inputs: &[f64], out: &mut [f64]) -> Result<(), TdnnError> {
        if inputs.len() % self.c != 0 {
            return Err(TdnnError::Length {
                what: "inputs (N × channels)",
                expected: inputs.len().div_ceil(self.c) * self.c,
                found: inputs.len(),
            });
        }
        let n = inputs.len() / self.c;
        if out.len() != n * self.k {
            return Err(TdnnError::Length {
                what: "out (N × outputs)",
                expected: n * self.k,
                found: out.len(),
            });
        }
        if n == 0 {
            return Ok(());
        }
        if self.fb.is_some() {
            // NARX: every output depends on the previous ones; run the state.
            let mut st = TdnnState::new(Arc::new(self.clone()));
            for (x, y) in inputs.chunks_exact(self.c).zip(out.chunks_exact_mut(self.k)) {
                y.copy_from_slice(st.push(x));
            }
            return Ok(());
        }
        let (cp, hist) = (self.cp, self.taps - 1);
        // frames: `hist` history frames then up to BLOCK new ones, then kernel slack
        let mut p = vec![0f32; (hist + BLOCK) * cp + self.stride];
        let mut z = vec![0f32; BLOCK * self.hpad];
        let mut n2 = vec![0f64; self.kp];
        let first = &inputs[..self.c];
        for f in 0..hist {
            for (j, &ch) in self.keep.iter().enumerate() {
                p[f * cp + j] = self.pre(j, first[ch]) as f32;
            }
        }
        let mut t0 = 0;
        while t0 < n {
            let b = BLOCK.min(n - t0);
            for t in 0..b {
                let x = &inputs[(t0 + t) * self.c..(t0 + t + 1) * self.c];
                for (j, &ch) in self.keep.iter().enumerate() {
                    p[(hist + t) * cp + j] = self.pre(j, x[ch]) as f32;
                }
            }
            kernel::batch(self.kernel, &self.w, &p, cp, b, &mut z);
            kernel::hidden(self.kernel, self.spec.hidden_transfer, &mut z[..b * self.hpad], &self.b1);
            for t in 0..b {
                let y = &mut out[(t0 + t) * self.k..(t0 + t + 1) * self.k];
                self.output_layer(&z[t * self.hpad..(t + 1) * self.hpad], &mut n2, y);
            }
            // keep the last `hist` frames as the next block's history
            p.copy_within(b * cp..(b + hist) * cp, 0);
            t0 += b;
        }
        Ok(())
    }
}
