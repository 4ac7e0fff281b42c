//! [`TdnnState`]: one stream's delay line.

use super::TdnnModel;
use super::kernel;
use std::sync::Arc;

/// A delay line of `frames` frames of `cp` floats, written twice (slot `s` and
/// `s + frames`) so the newest `frames` frames are always one contiguous
/// window, oldest first; `stride − frames·cp` floats of slack let the kernel
/// read whole chunks.
#[derive(Debug, Clone)]
struct Ring {
    buf: Vec<f32>,
    frames: usize,
    cp: usize,
    stride: usize,
    slot: usize,
}

impl Ring {
    fn new(frames: usize, cp: usize, stride: usize) -> Ring {
        Ring { buf: vec![0.0; frames * cp + stride], frames, cp, stride, slot: 0 }
    }

    /// Every frame (both copies) set to `frame`.
    fn fill(&mut self, frame: &[f32]) {
        for f in self.buf[..2 * self.frames * self.cp].chunks_exact_mut(self.cp) {
            f.copy_from_slice(frame);
        }
        self.slot = 0;
    }

    /// Append the newest frame; returns the window ending with it.
    #[inline(always)]
    fn push(&mut self, frame: &[f32]) -> &[f32] {
        let (cp, base) = (self.cp, self.slot * self.cp);
        let second = base + self.frames * cp;
        // two stores per value (a `copy_from_slice` pair calls memmove for 6 floats)
        let (lo, hi) = self.buf.split_at_mut(second);
        for ((a, b), v) in lo[base..base + cp].iter_mut().zip(&mut hi[..cp]).zip(frame) {
            *a = *v;
            *b = *v;
        }
        self.slot = if self.slot + 1 == self.frames { 0 } else { self.slot + 1 };
        let start = base + cp;
        &self.buf[start..start + self.stride]
    }

    /// The window of a filled ring before any push.
    fn primed_window(&self) -> &[f32] {
        &self.buf[self.cp..self.cp + self.stride]
    }
}

/// The fast-FIR streams of [`super::model::Ffa`]: even samples, odd samples,
/// pair sums, and the partial sums the two phases hand each other.
#[derive(Debug, Clone)]
struct FfaState {
    r0: Ring,
    r1: Ring,
    rs: Ring,
    /// The next sample is odd (second of its pair).
    odd: bool,
    /// Frame of the pair's even sample (swapped with the state's frame buffer).
    even: Vec<f32>,
    /// `(H0·X0)[k]` of the current pair.
    a: Vec<f32>,
    /// `(H1·X1)[k−1]`, and scratch for `(H1·X1)[k]`.
    b_prev: Vec<f32>,
    b: Vec<f32>,
    pair: Vec<f32>,
}

/// Per-stream state of a [`TdnnModel`]: the tapped delay line (a ring of
/// preprocessed frames written twice, so the window is always one contiguous
/// slice; three half-length rings when the model runs the fast FIR split) and,
/// for NARX models, the output feedback ring. All buffers are allocated here;
/// [`TdnnState::push`] allocates nothing.
#[derive(Debug, Clone)]
pub struct TdnnState {
    model: Arc<TdnnModel>,
    /// The direct delay line (`taps` frames), unused with the fast FIR split.
    ring: Ring,
    ffa: FfaState,
    primed: bool,
    /// This sample's preprocessed frame (`cp`).
    frame: Vec<f32>,
    /// Hidden sums, then activations (`hpad`).
    z: Vec<f32>,
    n2: Vec<f64>,
    y: Vec<f64>,
    /// Processed fed-back outputs, `ring × K`, zero initially.
    fb_ring: Vec<f64>,
    fb_pos: usize,
}

impl TdnnState {
    /// Fresh state (empty delay line).
    pub fn new(model: Arc<TdnnModel>) -> TdnnState {
        let m = &*model;
        let fb_len = m.fb.as_ref().map_or(0, |f| f.ring * m.k);
        let (ring, ffa) = if m.use_ffa {
            let f = &m.ffa;
            let st = FfaState {
                r0: Ring::new(f.taps0, m.cp, f.w0.stride),
                r1: Ring::new(f.taps1, m.cp, f.w1.stride),
                rs: Ring::new(f.taps0, m.cp, f.w01.stride),
                odd: false,
                even: vec![0.0; m.cp],
                a: vec![0.0; m.hpad],
                b_prev: vec![0.0; m.hpad],
                b: vec![0.0; m.hpad],
                pair: vec![0.0; m.cp],
            };
            (Ring::new(0, m.cp, 0), st)
        } else {
            let empty = FfaState {
                r0: Ring::new(0, m.cp, 0),
                r1: Ring::new(0, m.cp, 0),
                rs: Ring::new(0, m.cp, 0),
                odd: false,
                even: Vec::new(),
                a: Vec::new(),
                b_prev: Vec::new(),
                b: Vec::new(),
                pair: Vec::new(),
            };
            (Ring::new(m.taps, m.cp, m.stride), empty)
        };
        TdnnState {
            ring,
            ffa,
            primed: false,
            frame: vec![0.0; m.cp],
            z: vec![0.0; m.hpad],
            n2: vec![0.0; m.kp],
            y: vec![0.0; m.k],
            fb_ring: vec![0.0; fb_len],
            fb_pos: 0,
            model,
        }
    }

    /// The model.
    pub fn model(&self) -> &Arc<TdnnModel> {
        &self.model
    }

    /// Forget the history: the next sample fills the whole delay line (as the
    /// first sample of a stream does), feedback restarts at zero.
    pub fn reset(&mut self) {
        self.primed = false;
        self.fb_ring.iter_mut().for_each(|v| *v = 0.0);
        self.fb_pos = 0;
    }

    /// The last outputs (`K` values; zeros before the first push).
    pub fn last(&self) -> &[f64] {
        &self.y
    }

    /// Fill the delay line with this sample's frame as the missing history.
    fn prime(&mut self) {
        let m = &*self.model;
        if m.use_ffa {
            let f = &mut self.ffa;
            f.r0.fill(&self.frame);
            f.r1.fill(&self.frame);
            f.pair.iter_mut().zip(&self.frame).for_each(|(p, v)| *p = 2.0 * v);
            f.rs.fill(&f.pair);
            // (H1·X1)[−1]: the odd history is the first frame too
            kernel::step(m.kernel, &m.ffa.w1, f.r1.primed_window(), &mut f.b_prev);
            f.odd = false;
        } else {
            self.ring.fill(&self.frame);
        }
        self.primed = true;
    }

    /// Hidden sums of this sample with the fast FIR split (see
    /// [`super::model::Ffa`]): `H0` on an even sample, `H1` and `H0+H1` on an
    /// odd one.
    #[inline(always)]
    fn ffa_sums(&mut self) {
        let m = &*self.model;
        let (f, w) = (&mut self.ffa, &m.ffa);
        if !f.odd {
            kernel::step(m.kernel, &w.w0, f.r0.push(&self.frame), &mut f.a);
            for ((z, a), b) in self.z.iter_mut().zip(&f.a).zip(&f.b_prev) {
                *z = a + b;
            }
            std::mem::swap(&mut f.even, &mut self.frame);
        } else {
            kernel::step(m.kernel, &w.w1, f.r1.push(&self.frame), &mut f.b);
            for ((p, e), v) in f.pair.iter_mut().zip(&f.even).zip(&self.frame) {
                *p = e + v;
            }
            kernel::step(m.kernel, &w.w01, f.rs.push(&f.pair), &mut self.z);
            for ((z, a), b) in self.z.iter_mut().zip(&f.a).zip(&f.b) {
                *z = *z - a - b;
            }
            std::mem::swap(&mut f.b, &mut f.b_prev);
        }
        f.odd = !f.odd;
    }

    /// Feed one sample at the model's rate, one raw value per model channel in
    /// the order of [`TdnnModel::channels`]; returns the `K` outputs. A non-finite
    /// input makes the outputs NaN until it has left the delay line.
    ///
    /// # Panics
    /// If `x` has fewer values than the model has channels.
    #[inline]
    pub fn push(&mut self, x: &[f64]) -> &[f64] {
        let m = &*self.model;
        assert!(x.len() >= m.c, "TdnnState::push: {} values for {} channels", x.len(), m.c);
        m.frame(x, &mut self.frame);
        if !self.primed {
            self.prime();
        }
        if self.model.use_ffa {
            self.ffa_sums();
        } else {
            let m = &*self.model;
            kernel::step(m.kernel, &m.w, self.ring.push(&self.frame), &mut self.z);
        }
        let m = &*self.model;
        if let Some(fb) = &m.fb {
            let (k, ring) = (m.k, fb.ring);
            let cols = fb.delays.len() * k;
            for (r, z) in self.z[..m.h].iter_mut().enumerate() {
                let row = &fb.fw[r * cols..(r + 1) * cols];
                let mut acc = 0.0;
                for (j, &d) in fb.delays.iter().enumerate() {
                    let frame = (self.fb_pos + ring - d) % ring;
                    for q in 0..k {
                        acc += row[j * k + q] * self.fb_ring[frame * k + q];
                    }
                }
                *z = (f64::from(*z) + acc) as f32;
            }
        }
        kernel::hidden(m.kernel, m.spec().hidden_transfer, &mut self.z, &m.b1);
        m.output_layer(&self.z, &mut self.n2, &mut self.y);
        if let Some(fb) = &m.fb {
            let k = m.k;
            let dst = &mut self.fb_ring[self.fb_pos * k..(self.fb_pos + 1) * k];
            for (q, (d, y)) in dst.iter_mut().zip(&self.y).enumerate() {
                *d = match &fb.map {
                    Some((mm, ymin)) => (y - mm[q].0) * mm[q].1 + ymin,
                    None => *y,
                };
            }
            self.fb_pos = (self.fb_pos + 1) % fb.ring;
        }
        &self.y
    }

    /// [`TdnnState::push`], returning only the score output (see
    /// [`TdnnModel::score_index`]).
    #[inline]
    pub fn push_score(&mut self, x: &[f64]) -> f64 {
        let i = self.model.score_index();
        self.push(x)[i]
    }
}
