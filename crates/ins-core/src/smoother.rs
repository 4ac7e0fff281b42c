//! Bounded-latency stride smoother for the error-state Kalman filter.
//!
//! When a moving period ends in a still period, the samples since the last
//! smoothed sample (the *anchor*) are corrected backwards with the
//! Rauch–Tung–Striebel smoother, in its modified Bryson–Frazier form (Bierman
//! 1973), which needs no covariance inverse:
//!
//! ```text
//! λ̂_n = 0                                   (the newest sample keeps its filtered state)
//! δx_k = P_k|k λ̂_k,  x_k|n = x̂_k ⊕ δx_k     (the smoothed state)
//! λ̃_k = λ̂_k + Σ_updates e_j (y_j/s_j − k_jᵀ λ)   (the updates of sample k, newest first)
//! λ̂_{k−1} = F_kᵀ λ̃_k                        (F_k: the propagation into sample k)
//! ```
//!
//! This is exactly the RTS recursion `x_k|n = x_k|k + C_k (x_{k+1}|n − x_{k+1|k})`
//! with `C_k = P_k|k F_kᵀ P_{k+1|k}⁻¹` (tested against it), written for the
//! filter's sequential scalar updates and its error-state reset: every sample's
//! error is relative to that sample's own nominal state.
//!
//! The smoothed trajectory is a second stream of [`Output`]s: one per causal
//! output, in the same order, with position, velocity and attitude smoothed
//! (everything else as the causal one). Samples outside strides (still periods,
//! calibration, modes without the filter) pass through unchanged. The causal
//! output is never touched: the smoother only reads what the filter records.
//!
//! Latency and memory are bounded: a stride is emitted `still_samples` samples
//! into the still period that ends it, and at most `max_samples` samples are
//! held. When the buffer is full, the part up to the newest held still sample
//! that closes a stride is smoothed and emitted (that sample anchors the rest,
//! which stays held); only a moving period with no still sample in the whole
//! buffer is emitted unsmoothed up to the newest sample, which becomes the
//! next anchor. So a long `still_samples` (smoothing over several strides, up
//! to a real stop) keeps its latency bounded by `max_samples`.

use crate::kalman::{PackedCov, ScalarUpdate, StepLog, Transition};
use crate::types::Output;
use nalgebra::{SVector, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::ops::Range;

/// Settings of the smoother (`[eskf.smoother]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SmootherConfig {
    /// Emit a second, smoothed trajectory (`ins-cli replay --smoothed-out`,
    /// `ins-cli eval --smoothed`). Off by default; the causal output is the
    /// same either way.
    pub enabled: bool,
    /// Consecutive still samples (zero-velocity updates) that close a span
    /// before it is smoothed: more gives the backward pass more information,
    /// at that much more latency. A shorter still run (a stance) does not
    /// close the span, so e.g. 200 (1 s at 200 Hz) smooths all the strides up
    /// to a real stop together.
    #[serde(skip)]
    pub still_samples: u32,
    /// Most samples held (memory and latency bound): a full buffer is smoothed
    /// up to its newest still sample that follows motion; only a buffer with
    /// no such sample is emitted unsmoothed.
    #[serde(skip)]
    pub max_samples: u32,
}

impl Default for SmootherConfig {
    fn default() -> Self {
        SmootherConfig { enabled: false, still_samples: 1, max_samples: 4096 }
    }
}

/// Most samples the smoother may hold (`max_samples`): each holds a state
/// and its covariance, about 1.5 kB.
pub const MAX_SMOOTHER_SAMPLES: u32 = 1 << 20;

impl SmootherConfig {
    /// Range checks ([`crate::config::Section`]).
    pub fn validate(&self, s: &crate::config::Section) -> Result<(), crate::config::ConfigError> {
        s.count(self.still_samples, 1, MAX_SMOOTHER_SAMPLES, "still_samples")?;
        s.check(self.max_samples > self.still_samples, "max_samples", "must exceed still_samples")?;
        s.count(self.max_samples, 2, MAX_SMOOTHER_SAMPLES, "max_samples")
    }
}

/// Counters of the smoother.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SmootherStats {
    /// Strides smoothed.
    pub strides: u64,
    /// Samples that got a smoothed state.
    pub smoothed_samples: u64,
    /// Times the buffer filled up in a moving period (emitted unsmoothed).
    pub overflows: u64,
}

#[derive(Debug, Clone)]
struct Entry {
    out: Output,
    cov: PackedCov,
    transition: Transition,
    updates: Range<usize>,
}

/// The smoother: fed every output of the engine, emits the smoothed stream.
#[derive(Debug, Clone)]
pub struct Smoother {
    cfg: SmootherConfig,
    entries: Vec<Entry>,
    updates: Vec<ScalarUpdate>,
    moved: bool,
    still_run: u32,
    ready: VecDeque<Output>,
    stats: SmootherStats,
}

impl Smoother {
    /// An empty smoother.
    pub fn new(cfg: SmootherConfig) -> Self {
        Smoother {
            cfg,
            entries: Vec::new(),
            updates: Vec::new(),
            moved: false,
            still_run: 0,
            ready: VecDeque::new(),
            stats: SmootherStats::default(),
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> SmootherStats {
        self.stats
    }

    /// Samples held, waiting for the end of their stride.
    pub fn held(&self) -> usize {
        self.entries.len().saturating_sub(1)
    }

    /// The next smoothed output, oldest first.
    pub fn pop(&mut self) -> Option<Output> {
        self.ready.pop_front()
    }

    /// An output the filter did not produce (calibration, another mode): what
    /// is held is emitted as it is, then `out`, and the next filtered sample
    /// becomes the anchor.
    pub fn pass(&mut self, out: &Output) {
        self.break_chain();
        self.ready.push_back(*out);
    }

    /// The nominal state jumped outside the filter's model (a reset, a new
    /// start-up calibration): emit what is held unsmoothed; the next filtered
    /// sample becomes the anchor.
    pub fn break_chain(&mut self) {
        self.emit_held(1);
        self.entries.clear();
        self.updates.clear();
    }

    /// The end of the stream: a stride that has reached a still period is
    /// smoothed, anything else is emitted as it is.
    pub fn finish(&mut self) {
        if self.moved && self.still_run > 0 {
            self.smooth();
        }
        self.break_chain();
    }

    /// A filtered sample: its output, the covariance after its updates and the
    /// filter's record of the step (propagation into it, its updates).
    pub fn push(&mut self, out: &Output, cov: &PackedCov, log: &StepLog) {
        let start = self.updates.len();
        self.updates.extend_from_slice(&log.updates);
        self.entries.push(Entry {
            out: *out,
            cov: *cov,
            transition: log.transition,
            updates: start..self.updates.len(),
        });
        if self.entries.len() == 1 {
            // the anchor: nothing before it to smooth
            self.ready.push_back(*out);
            self.moved = false;
            self.still_run = 0;
            return;
        }
        if out.still {
            self.still_run += 1;
        } else {
            self.still_run = 0;
            self.moved = true;
        }
        if !self.moved {
            // still since the anchor: nothing to correct, this sample is the new anchor
            self.emit_held(1);
            self.re_anchor();
        } else if self.still_run >= self.cfg.still_samples {
            self.smooth();
        } else if self.entries.len() > self.cfg.max_samples as usize {
            self.stats.overflows += 1;
            match self.last_closed_stride() {
                // a still sample after motion is held: smooth up to it, keep the rest
                Some(j) => self.smooth_through(j),
                None => {
                    self.emit_held(1);
                    self.re_anchor();
                }
            }
        }
    }

    /// The newest held still sample that follows a moving one (a zero-velocity
    /// update that closes a stride), if any: where a full buffer can still be
    /// smoothed up to.
    fn last_closed_stride(&self) -> Option<usize> {
        let held = self.entries.get(1..)?;
        let j = held.iter().rposition(|e| e.out.still)? + 1;
        self.entries[1..j].iter().any(|e| !e.out.still).then_some(j)
    }

    /// Move the newest entry to the front as the anchor and drop the rest.
    fn re_anchor(&mut self) {
        if let Some(last) = self.entries.pop() {
            self.entries.clear();
            self.updates.clear();
            self.entries.push(Entry { updates: 0..0, ..last });
        }
        self.moved = false;
        self.still_run = 0;
    }

    /// Emit the outputs of entries `from..` as they are.
    fn emit_held(&mut self, from: usize) {
        if let Some(rest) = self.entries.get(from..) {
            self.ready.extend(rest.iter().map(|e| e.out));
        }
    }

    /// The backward pass over the held entries, emit them, re-anchor on the newest.
    fn smooth(&mut self) {
        self.smooth_through(self.entries.len() - 1);
    }

    /// The backward pass over entries `1..=j` (`λ = 0` at `j`, which keeps its
    /// filtered state), emit them; entry `j` becomes the anchor of the entries
    /// after it, which stay held.
    fn smooth_through(&mut self, j: usize) {
        let mut lam = SVector::<f64, 15>::zeros();
        for e in self.entries[1..=j].iter_mut().rev() {
            let d = e.cov.to_dense() * lam;
            apply(&mut e.out, &d);
            for u in self.updates[e.updates.clone()].iter().rev() {
                let kl: f64 = u.gain.iter().zip(lam.iter()).map(|(k, l)| k * l).sum();
                let d = u.innovation_over_var - kl;
                match u.row {
                    None => lam[u.state] += d,
                    Some(h) => {
                        for (i, hi) in h.iter().enumerate() {
                            lam[u.state + i] += hi * d;
                        }
                    }
                }
            }
            lam = e.transition.transpose_mul(&lam);
        }
        self.stats.strides += 1;
        self.stats.smoothed_samples += j as u64;
        self.ready.extend(self.entries[1..=j].iter().map(|e| e.out));
        if j + 1 == self.entries.len() {
            self.re_anchor();
            return;
        }
        // keep entries j.. with j as the anchor; their updates move to the front
        let cut = self.entries[j + 1].updates.start;
        self.updates.drain(..cut);
        self.entries.drain(..j);
        self.entries[0].updates = 0..0;
        for e in &mut self.entries[1..] {
            e.updates = e.updates.start - cut..e.updates.end - cut;
        }
        let mut still_run = 0;
        let mut moved = false;
        for e in &self.entries[1..] {
            if e.out.still {
                still_run += 1;
            } else {
                still_run = 0;
                moved = true;
            }
        }
        self.still_run = still_run;
        self.moved = moved;
    }
}

/// `x ⊕ δx` on the output's nominal state (`q ← Exp(δθ) ⊗ q`, as the filter injects).
fn apply(out: &mut Output, d: &SVector<f64, 15>) {
    use crate::kalman::idx;
    out.position_m += d.fixed_rows::<3>(idx::P);
    out.velocity_mps += d.fixed_rows::<3>(idx::V);
    let th: Vector3<f64> = d.fixed_rows::<3>(idx::TH).into_owned();
    out.attitude = UnitQuaternion::from_scaled_axis(th) * out.attitude;
}

#[cfg(test)]
mod tests;
