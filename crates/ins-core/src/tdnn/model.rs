//! [`TdnnModel`]: a validated [`TdnnSpec`] with weights laid out for the kernel.

use super::fft::{self, FftConv};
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

/// The input layer as a 2-parallel fast FIR algorithm (FFA; Parhi, *VLSI Digital
/// Signal Processing Systems*, ch. 9): the delay line is one FIR filter `h` per
/// (hidden row, channel) pair. Split into even taps `H0[j] = h[2j]` and odd
/// taps `H1[j] = h[2j+1]`, and the input into even and odd samples
/// `X0[k] = u[2k]`, `X1[k] = u[2k+1]`, the outputs are
///
/// ```text
/// y[2k]   = (H0·X0)[k] + (H1·X1)[k−1]
/// y[2k+1] = ((H0+H1)·(X0+X1))[k] − (H0·X0)[k] − (H1·X1)[k]
/// ```
///
/// three half-length filters per two samples instead of four: an even sample
/// runs `H0` (⌈taps/2⌉ frames), an odd one `H1` and `H0+H1`, and each reuses the
/// products the other computed. Every output is still exact (same sums,
/// re-associated; `f32` rounding differs by ~1e-7 relative), and causal: the
/// output of sample `t` needs no sample after `t`.
#[derive(Debug, Clone)]
pub(crate) struct Ffa {
    /// Frames of `H0` and `H0+H1`: ⌈taps/2⌉.
    pub(crate) taps0: usize,
    /// Frames of `H1`: ⌊taps/2⌋.
    pub(crate) taps1: usize,
    /// `H0`, over the even-sample stream.
    pub(crate) w0: Weights,
    /// `H1`, over the odd-sample stream.
    pub(crate) w1: Weights,
    /// `H0+H1`, over the stream of pair sums `X0+X1`.
    pub(crate) w01: Weights,
}

/// Lay out `dense` (`h × taps × cp`, per delay `d`, `f64`) for a window of
/// `frames` frames, oldest first, where frame `f` carries the sum of the
/// weights of the delays `delays(f)` (out-of-range delays skipped).
fn layout(
    dense: &[f64],
    (h, hpad, taps, cp): (usize, usize, usize, usize),
    frames: usize,
    delays: impl Fn(usize) -> [usize; 2],
) -> Weights {
    let stride = (frames * cp).div_ceil(LANES) * LANES;
    let mut w = vec![0f32; hpad * stride];
    for r in 0..h {
        for f in 0..frames {
            let mut ds = delays(f);
            if ds[1] == ds[0] {
                ds[1] = usize::MAX;
            }
            for ch in 0..cp {
                let v: f64 = ds.iter().filter(|&&d| d < taps).map(|&d| dense[(r * taps + d) * cp + ch]).sum();
                w[r * stride + f * cp + ch] = v as f32;
            }
        }
    }
    Weights::new(&w, h, hpad, stride)
}

/// Whether the FFA is worth it: its mean chunk count per sample, plus the
/// cost of combining the partial sums (about two chunks' worth), against the
/// direct window's.
fn ffa_pays(direct: &Weights, f: &Ffa) -> bool {
    let chunks = |w: &Weights| w.stride / LANES;
    // mean + 2 < 0.9·direct, with mean = (c0 + c1 + c01) / 2
    f.taps1 >= 2 && 10 * (chunks(&f.w0) + chunks(&f.w1) + chunks(&f.w01)) + 40 < 18 * chunks(direct)
}

/// Whether the FFT batch path is worth it: its vector operations per sample
/// (three radix-2 FFTs of ~8 operations per butterfly per `2L` samples for the
/// thesis shape, plus 4 FMAs per bin, channel and hidden group) against the
/// direct window's FMAs (chunks × rows), with a margin for the FFT's memory
/// traffic. Short windows (a few taps) keep the direct kernel.
fn fft_pays(direct: &Weights, taps: usize, cp: usize) -> bool {
    if taps < 8 {
        return false;
    }
    let n = (4 * (taps - 1)).max(64).next_power_of_two();
    let (ci, hv) = (cp.div_ceil(LANES), direct.hpad / LANES);
    let log2n = n.trailing_zeros() as usize;
    let per_round = (ci + hv) * 8 * (n / 2) * log2n + n * cp * hv * 4;
    let fft = per_round as f64 / (2 * (n + 1 - taps)) as f64;
    let direct = (direct.stride / LANES * direct.h) as f64;
    2.0 * fft < direct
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
    /// Input `mapminmax` per kept channel as `u = (x − off)·gain + ymin`
    /// (`off` 0, `gain` 1, `ymin` 0 without one).
    pub(crate) in_off: Vec<f64>,
    pub(crate) in_gain: Vec<f64>,
    pub(crate) in_ymin: f64,
    /// `hpad × stride` weights, window order (oldest tap first), zero padded,
    /// in the kernels' block layouts.
    pub(crate) w: Weights,
    /// The same weights as a 2-parallel fast FIR (see [`Ffa`]).
    pub(crate) ffa: Ffa,
    /// Whether [`TdnnState`] and [`TdnnModel::predict_batch`] run [`Ffa`]
    /// (chosen by [`ffa_pays`]; tests force both ways).
    pub(crate) use_ffa: bool,
    /// The input layer's filter spectra for [`TdnnModel::predict_batch`]'s
    /// FFT overlap-save path (see [`super::fft`]); `None` where it does not pay
    /// ([`fft_pays`]; tests force both ways).
    pub(crate) fft: Option<Arc<FftConv>>,
    /// Hidden biases, padded to `hpad` with zeros.
    pub(crate) b1: Vec<f32>,
    /// `LW`, `Kp × hpad` row-major, padded columns zero.
    pub(crate) lw: Vec<f64>,
    pub(crate) b2: Vec<f64>,
    /// `(xmin, gain)` per net output and `ymin` of the output `mapminmax`, if
    /// any and the output layer is not linear (a linear one has it folded into
    /// `lw` and `b2`).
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
        // dense `h × taps × cp` weights per delay (zero for delays not in the list)
        let mut dense = vec![0f64; h * taps * cp];
        for r in 0..h {
            for (j, &d) in spec.input_delays.iter().enumerate() {
                for ch in 0..cp {
                    dense[(r * taps + d) * cp + ch] = spec.iw[(r, j * cp + ch)];
                }
            }
        }
        let dims = (h, hpad, taps, cp);
        let w = layout(&dense, dims, taps, |f| [taps - 1 - f; 2]);
        let (taps0, taps1) = (taps.div_ceil(2), taps / 2);
        let ffa = Ffa {
            taps0,
            taps1,
            w0: layout(&dense, dims, taps0, |f| [2 * (taps0 - 1 - f); 2]),
            w1: layout(&dense, dims, taps1, |f| [2 * (taps1 - 1 - f) + 1; 2]),
            w01: layout(&dense, dims, taps0, |f| [2 * (taps0 - 1 - f), 2 * (taps0 - 1 - f) + 1]),
        };
        let use_ffa = ffa_pays(&w, &ffa);
        let fft = fft_pays(&w, taps, cp).then(|| Arc::new(FftConv::new(&dense, dims)));
        let stride = w.stride;
        let (in_off, in_gain, in_ymin) = match &spec.input_map {
            Some(m) => ((0..cp).map(|i| m.xmin[i]).collect(), (0..cp).map(|i| m.gain(i)).collect(), m.ymin),
            None => (vec![0.0; cp], vec![1.0; cp], 0.0),
        };
        let mut b1 = vec![0f32; hpad];
        for (d, s) in b1.iter_mut().zip(spec.b1.iter()) {
            *d = *s as f32;
        }
        let mut lw = vec![0f64; kp * hpad];
        for r in 0..kp {
            for i in 0..h {
                lw[r * hpad + i] = spec.lw[(r, i)];
            }
        }
        let fb = spec.feedback.as_ref().map(|f| FeedbackLayout {
            delays: f.delays.clone(),
            ring: f.delays.iter().copied().max().unwrap_or(1),
            fw: (0..h)
                .flat_map(|r| (0..f.weights.ncols()).map(move |q| (r, q)))
                .map(|(r, q)| f.weights[(r, q)])
                .collect(),
            map: map_layout(&f.map),
        });
        let mut b2 = spec.b2.as_slice().to_vec();
        let mut out_map = map_layout(&spec.output_map);
        // A linear output layer absorbs the output `mapminmax` reverse,
        // `y = (b2 + LW·a − ymin)/gain + xmin`, into its weights and biases:
        // one division less on the path every output waits on (results differ
        // from the two-step form by rounding, ~1e-16 relative).
        if spec.output_transfer == Transfer::Purelin
            && let Some((m, ymin)) = out_map.take()
        {
            for (r, (xmin, gain)) in m.iter().enumerate() {
                lw[r * hpad..(r + 1) * hpad].iter_mut().for_each(|w| *w /= gain);
                b2[r] = (b2[r] - ymin) / gain + xmin;
            }
        }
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
            in_off,
            in_gain,
            in_ymin,
            w,
            ffa,
            use_ffa,
            fft,
            b1,
            lw,
            b2,
            out_map,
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

    /// Force the direct window (`false`) or the fast FIR split (`true`).
    #[cfg(test)]
    pub(crate) fn with_ffa(mut self, on: bool) -> Self {
        self.use_ffa = on && self.ffa.taps1 >= 1;
        self
    }

    /// Force the FFT batch path on (`true`, any window length) or off.
    #[cfg(test)]
    pub(crate) fn with_fft(mut self, on: bool) -> Self {
        self.fft = match on {
            true => {
                let spec = &self.spec;
                let mut dense = vec![0f64; self.h * self.taps * self.cp];
                for r in 0..self.h {
                    for (j, &d) in spec.input_delays.iter().enumerate() {
                        for ch in 0..self.cp {
                            dense[(r * self.taps + d) * self.cp + ch] = spec.iw[(r, j * self.cp + ch)];
                        }
                    }
                }
                Some(Arc::new(FftConv::new(&dense, (self.h, self.hpad, self.taps, self.cp))))
            }
            false => None,
        };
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

    /// Preprocess one raw sample (`C` values) into a frame (`Cp` floats).
    #[inline(always)]
    pub(crate) fn frame(&self, x: &[f64], frame: &mut [f32]) {
        let params = self.keep.iter().zip(&self.in_off).zip(&self.in_gain);
        for (v, ((&ch, off), gain)) in frame.iter_mut().zip(params) {
            *v = ((x[ch] - off) * gain + self.in_ymin) as f32;
        }
    }

    /// Output layer and postprocessing: `a` (hidden activations, `hpad`) → `y` (`K`).
    #[inline]
    pub(crate) fn output_layer(&self, a: &[f32], n2: &mut [f64], y: &mut [f64]) {
        kernel::output_sums(self.kernel, &self.lw, &self.b2, &a[..self.hpad], n2);
        if self.spec.output_transfer != Transfer::Purelin {
            kernel::activate(self.kernel, self.spec.output_transfer, n2);
        }
        self.postprocess(n2, y);
    }

    /// Output `mapminmax` reverse and constant rows: `n2` (`Kp`) → `y` (`K`).
    #[inline(always)]
    fn postprocess(&self, n2: &mut [f64], y: &mut [f64]) {
        if let Some((m, ymin)) = &self.out_map {
            for (n, (xmin, gain)) in n2.iter_mut().zip(m) {
                *n = (*n - ymin) / gain + xmin;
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
    /// [`TdnnState`] (up to `f32` rounding); faster: for windows of 8 taps or
    /// more the input layer runs as FFT block convolutions (see `docs/model-format.md`),
    /// otherwise consecutive windows share their loads. Allocates scratch for
    /// one round of samples.
    pub fn predict_batch(&self, inputs: &[f64], out: &mut [f64]) -> Result<(), TdnnError> {
        if !inputs.len().is_multiple_of(self.c) {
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
        let mut first = vec![0f32; self.cp];
        self.frame(&inputs[..self.c], &mut first);
        if let Some(f) = &self.fft {
            self.batch_fft(f, &first, inputs, out);
            return Ok(());
        }
        let mut z = vec![0f32; BLOCK * self.hpad];
        let mut n2 = Vec::new();
        if self.use_ffa {
            let mut fb = FfaBatch::new(self, &first);
            let mut t0 = 0;
            while t0 < n {
                let b = BLOCK.min(n - t0);
                fb.block(self, &inputs[t0 * self.c..(t0 + b) * self.c], &mut z);
                self.finish_block(&mut z[..b * self.hpad], &mut out[t0 * self.k..(t0 + b) * self.k], &mut n2);
                t0 += b;
            }
            return Ok(());
        }
        let (cp, hist) = (self.cp, self.taps - 1);
        // frames: `hist` history frames then up to BLOCK new ones, then kernel slack
        let mut p = vec![0f32; (hist + BLOCK) * cp + self.stride];
        for f in p[..hist * cp].chunks_exact_mut(cp) {
            f.copy_from_slice(&first);
        }
        let mut t0 = 0;
        while t0 < n {
            let b = BLOCK.min(n - t0);
            for (t, x) in inputs[t0 * self.c..(t0 + b) * self.c].chunks_exact(self.c).enumerate() {
                self.frame(x, &mut p[(hist + t) * cp..(hist + t + 1) * cp]);
            }
            kernel::batch(self.kernel, &self.w, &p, cp, b, &mut z);
            self.finish_block(&mut z[..b * self.hpad], &mut out[t0 * self.k..(t0 + b) * self.k], &mut n2);
            // keep the last `hist` frames as the next block's history
            p.copy_within(b * cp..(b + hist) * cp, 0);
            t0 += b;
        }
        Ok(())
    }

    /// [`TdnnModel::predict_batch`] by FFT overlap-save (see [`super::fft`]):
    /// rounds of `2L` samples, each run by the direct kernel instead when one of
    /// its preprocessed inputs is not within [`fft::INPUT_LIMIT`].
    fn batch_fft(&self, f: &FftConv, first: &[f32], inputs: &[f64], out: &mut [f64]) {
        let (cp, hist, hpad) = (self.cp, self.taps - 1, self.hpad);
        let (n, round) = (inputs.len() / self.c, f.round_len());
        let mut p = vec![0f32; (hist + round) * cp + self.stride];
        for fr in p[..hist * cp].chunks_exact_mut(cp) {
            fr.copy_from_slice(first);
        }
        let mut z = vec![0f32; round * hpad];
        let mut n2 = Vec::new();
        let mut s = f.scratch();
        let flat = (self.keep.iter().copied().eq(0..self.c)).then(|| {
            let rep = |v: &[f64]| v.iter().cycle().take(4 * cp).copied().collect::<Vec<_>>();
            (rep(&self.in_off), rep(&self.in_gain))
        });
        let mut t0 = 0;
        while t0 < n {
            let b = round.min(n - t0);
            let (x, fr) = (&inputs[t0 * self.c..(t0 + b) * self.c], &mut p[hist * cp..(hist + b) * cp]);
            match &flat {
                // every channel kept: inputs and frames share the flat index, so
                // runs of 4 samples are one vectorisable loop
                Some((off, gain)) => {
                    let run = off.len();
                    for (xs, fs) in x.chunks(run).zip(fr.chunks_mut(run)) {
                        for (((f, x), o), g) in fs.iter_mut().zip(xs).zip(off).zip(gain) {
                            *f = ((x - o) * g + self.in_ymin) as f32;
                        }
                    }
                }
                None => {
                    for (x, f) in x.chunks_exact(self.c).zip(fr.chunks_exact_mut(cp)) {
                        self.frame(x, f);
                    }
                }
            }
            // false for NaN too; a fold, not `all`, so that it vectorises
            let tame = fr.iter().fold(true, |t, v| t & (v.abs() <= fft::INPUT_LIMIT));
            p[(hist + b) * cp..(hist + round) * cp].iter_mut().for_each(|v| *v = 0.0);
            if tame {
                kernel::fft_round(self.kernel, f, &p, &mut z, &mut s);
            } else {
                kernel::batch(self.kernel, &self.w, &p, cp, b, &mut z);
            }
            self.finish_block(&mut z[..b * hpad], &mut out[t0 * self.k..(t0 + b) * self.k], &mut n2);
            if b == round {
                p.copy_within(b * cp..(b + hist) * cp, 0);
            }
            t0 += b;
        }
    }

    /// Hidden activations and output layer of a block of hidden sums; `n2`
    /// is scratch (resized to the block's `T × Kp`).
    fn finish_block(&self, z: &mut [f32], out: &mut [f64], n2: &mut Vec<f64>) {
        kernel::hidden(self.kernel, self.spec.hidden_transfer, z, &self.b1);
        let (nt, kp) = (z.len() / self.hpad, self.kp);
        n2.resize(nt * kp, 0.0);
        kernel::output_sums_block(self.kernel, &self.lw, &self.b2, z, n2);
        match self.spec.output_transfer {
            Transfer::Softmax => n2.chunks_exact_mut(kp).for_each(|n| Transfer::Softmax.apply(n)),
            f => kernel::activate(self.kernel, f, n2),
        }
        if self.out_map.is_none() && self.spec.output_constants.is_none() {
            out.copy_from_slice(&n2[..nt * kp]);
            return;
        }
        for (n, y) in n2.chunks_exact_mut(kp).zip(out.chunks_exact_mut(self.k)) {
            self.postprocess(n, y);
        }
    }
}

/// Scratch of [`TdnnModel::predict_batch`] with [`Ffa`]: the three decimated
/// frame streams (history, then one block's new frames, then kernel slack) and
/// the sub-filter sums of one block.
struct FfaBatch {
    /// Even samples `X0`, odd samples `X1`, pair sums `X0+X1`.
    p0: Vec<f32>,
    p1: Vec<f32>,
    ps: Vec<f32>,
    /// `(H0·X0)[k]`, `(H1·X1)[k]`, `((H0+H1)·(X0+X1))[k]` for the block's pairs.
    a: Vec<f32>,
    b: Vec<f32>,
    m: Vec<f32>,
    /// `(H1·X1)[k−1]` for the block's first pair.
    carry: Vec<f32>,
}

impl FfaBatch {
    /// History: the first frame repeated (as the state primes its delay line).
    fn new(m: &TdnnModel, first: &[f32]) -> FfaBatch {
        let f = &m.ffa;
        let (cp, half) = (m.cp, BLOCK / 2);
        let stream = |frames: usize, stride: usize, scale: f32| {
            let mut p = vec![0f32; (frames - 1 + half) * cp + stride];
            for fr in p[..(frames - 1) * cp].chunks_exact_mut(cp) {
                fr.iter_mut().zip(first).for_each(|(d, s)| *d = scale * s);
            }
            p
        };
        // (H1·X1)[−1]: a window of `taps1` first frames
        let mut hist1 = vec![0f32; f.taps1 * cp + f.w1.stride];
        for fr in hist1[..f.taps1 * cp].chunks_exact_mut(cp) {
            fr.copy_from_slice(first);
        }
        let mut carry = vec![0f32; m.hpad];
        kernel::step(m.kernel, &f.w1, &hist1, &mut carry);
        FfaBatch {
            p0: stream(f.taps0, f.w0.stride, 1.0),
            p1: stream(f.taps1, f.w1.stride, 1.0),
            ps: stream(f.taps0, f.w01.stride, 2.0),
            a: vec![0f32; half * m.hpad],
            b: vec![0f32; half * m.hpad],
            m: vec![0f32; half * m.hpad],
            carry,
        }
    }

    /// Hidden sums of one block of at most [`BLOCK`] samples (an even count
    /// unless it is the last block) into `z`.
    fn block(&mut self, m: &TdnnModel, inputs: &[f64], z: &mut [f32]) {
        let f = &m.ffa;
        let (cp, hpad, k) = (m.cp, m.hpad, m.kernel);
        let (h0, h1) = (f.taps0 - 1, f.taps1 - 1);
        let n = inputs.len() / m.c;
        let (ne, no) = (n.div_ceil(2), n / 2);
        for (i, x) in inputs.chunks_exact(m.c).enumerate() {
            let kk = i / 2;
            if i % 2 == 0 {
                m.frame(x, &mut self.p0[(h0 + kk) * cp..(h0 + kk + 1) * cp]);
            } else {
                m.frame(x, &mut self.p1[(h1 + kk) * cp..(h1 + kk + 1) * cp]);
                let (e, o) = (&self.p0[(h0 + kk) * cp..], &self.p1[(h1 + kk) * cp..]);
                for ((s, e), o) in self.ps[(h0 + kk) * cp..(h0 + kk + 1) * cp].iter_mut().zip(e).zip(o) {
                    *s = e + o;
                }
            }
        }
        kernel::batch(k, &f.w0, &self.p0, cp, ne, &mut self.a);
        kernel::batch(k, &f.w1, &self.p1, cp, no, &mut self.b);
        kernel::batch(k, &f.w01, &self.ps, cp, no, &mut self.m);
        for kk in 0..ne {
            let a = &self.a[kk * hpad..(kk + 1) * hpad];
            let prev = if kk == 0 { &self.carry[..] } else { &self.b[(kk - 1) * hpad..kk * hpad] };
            for ((zv, a), p) in z[2 * kk * hpad..(2 * kk + 1) * hpad].iter_mut().zip(a).zip(prev) {
                *zv = a + p;
            }
            if kk < no {
                let (b, mm) = (&self.b[kk * hpad..(kk + 1) * hpad], &self.m[kk * hpad..(kk + 1) * hpad]);
                let zo = &mut z[(2 * kk + 1) * hpad..(2 * kk + 2) * hpad];
                for (((zv, a), b), mm) in zo.iter_mut().zip(a).zip(b).zip(mm) {
                    *zv = mm - a - b;
                }
            }
        }
        if no > 0 {
            self.carry.copy_from_slice(&self.b[(no - 1) * hpad..no * hpad]);
        }
        // keep the last frames of each stream as the next block's history
        self.p0.copy_within(ne * cp..(ne + h0) * cp, 0);
        self.p1.copy_within(no * cp..(no + h1) * cp, 0);
        self.ps.copy_within(no * cp..(no + h0) * cp, 0);
    }
}
