//! [`TdnnState`]: one stream's delay line.

use super::TdnnModel;
use super::kernel;
use std::sync::Arc;

/// Per-stream state of a [`TdnnModel`]: the tapped delay line (a ring of
/// preprocessed frames written twice, so the window is always one contiguous
/// slice) and, for NARX models, the output feedback ring. All buffers are
/// allocated here; [`TdnnState::push`] allocates nothing.
#[derive(Debug, Clone)]
pub struct TdnnState {
    model: Arc<TdnnModel>,
    /// `taps·cp` frames twice over, plus kernel slack: `taps·cp + stride` floats.
    ring: Vec<f32>,
    slot: usize,
    primed: bool,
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
        TdnnState {
            ring: vec![0.0; m.taps * m.cp + m.stride],
            slot: 0,
            primed: false,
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
        self.slot = 0;
        self.fb_ring.iter_mut().for_each(|v| *v = 0.0);
        self.fb_pos = 0;
    }

    /// The last outputs (`K` values; zeros before the first push).
    pub fn last(&self) -> &[f64] {
        &self.y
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
        let (cp, taps) = (m.cp, m.taps);
        let base = self.slot * cp;
        for (j, &ch) in m.keep.iter().enumerate() {
            let v = m.pre(j, x[ch]) as f32;
            self.ring[base + j] = v;
            self.ring[base + taps * cp + j] = v;
        }
        if !self.primed {
            let (frame, rest) = self.ring.split_at_mut(cp);
            for f in rest[..(2 * taps - 1) * cp].chunks_exact_mut(cp) {
                f.copy_from_slice(frame);
            }
            self.primed = true;
        }
        let start = (self.slot + 1) * cp;
        kernel::step(m.kernel, &m.w, &self.ring[start..start + m.stride], &mut self.z);
        self.slot = if self.slot + 1 == taps { 0 } else { self.slot + 1 };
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
