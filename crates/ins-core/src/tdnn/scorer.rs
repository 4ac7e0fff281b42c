//! [`TdnnScorer`]: the network as the engine's [`ScoreModel`], at the model's rate.

use super::{Channel, TdnnModel, TdnnState};
use crate::motion::ScoreModel;
use crate::types::Sample;
use std::sync::Arc;

/// Relative rate difference below which [`TdnnScorer::for_rate`] feeds samples
/// straight through instead of resampling.
pub const SAME_RATE_TOLERANCE: f64 = 0.02;

/// A [`TdnnState`] fed from calibrated [`Sample`]s: extracts the model's
/// [`Channel`]s and runs the network at the model's own sample rate.
///
/// With resampling (the default), model ticks fall every `1/rate` seconds from the
/// first sample's time; each tick's inputs are linearly interpolated between the
/// two samples around it, and the score is held between ticks, so one model serves
/// 86 Hz, 200 Hz and 400 Hz recordings. After a gap longer than the delay line,
/// only the ticks that still reach the window are computed (bounded work per
/// sample). A sample whose time does not advance replaces the previous one; a
/// time that goes back restarts the tick grid at that sample. Samples with a
/// non-finite time are ignored.
///
/// The score is output [`TdnnModel::score_index`]; for a softmax classifier it is
/// `2p − 1` of that class, so it reads like the thesis' regression networks (−1
/// still, +1 moving) for the [`crate::motion::NetworkDetector`] boundary.
#[derive(Debug, Clone)]
pub struct TdnnScorer {
    state: TdnnState,
    channels: Vec<Channel>,
    resample: bool,
    dt: f64,
    started: bool,
    t0: f64,
    tick: u64,
    prev_t: f64,
    prev: Vec<f64>,
    cur: Vec<f64>,
    interp: Vec<f64>,
    score: f64,
    score_index: usize,
    classifier: bool,
}

impl TdnnScorer {
    /// Scorer resampling every input to the model's rate.
    pub fn new(model: Arc<TdnnModel>) -> TdnnScorer {
        Self::build(model, true)
    }

    /// Scorer feeding every input sample as one model tick (input already at
    /// the model's rate).
    pub fn without_resampling(model: Arc<TdnnModel>) -> TdnnScorer {
        Self::build(model, false)
    }

    /// Resample only when `input_rate_hz` differs from the model's rate by more
    /// than [`SAME_RATE_TOLERANCE`] (relative).
    pub fn for_rate(model: Arc<TdnnModel>, input_rate_hz: f64) -> TdnnScorer {
        let r = model.sample_rate_hz();
        let same = ((input_rate_hz - r) / r).abs() <= SAME_RATE_TOLERANCE;
        Self::build(model, !same)
    }

    fn build(model: Arc<TdnnModel>, resample: bool) -> TdnnScorer {
        let c = model.channels().len();
        TdnnScorer {
            channels: model.channels().to_vec(),
            resample,
            dt: 1.0 / model.sample_rate_hz(),
            started: false,
            t0: 0.0,
            tick: 0,
            prev_t: 0.0,
            prev: vec![0.0; c],
            cur: vec![0.0; c],
            interp: vec![0.0; c],
            score: 0.0,
            score_index: model.score_index(),
            classifier: model.is_classifier(),
            state: model.state(),
        }
    }

    /// Whether inputs are resampled.
    pub fn resamples(&self) -> bool {
        self.resample
    }

    /// The current (held) score.
    pub fn score(&self) -> f64 {
        self.score
    }

    /// The network state (last outputs, model).
    pub fn state(&self) -> &TdnnState {
        &self.state
    }

    /// Model ticks run so far since the last reset.
    pub fn ticks(&self) -> u64 {
        self.tick
    }

    fn run_tick(&mut self, use_interp: bool) {
        let x = if use_interp { &self.interp } else { &self.cur };
        let v = self.state.push(x)[self.score_index];
        self.score = if self.classifier { 2.0 * v - 1.0 } else { v };
    }

    /// Feed one sample; returns the score now in force.
    pub fn push_sample(&mut self, s: &Sample) -> f64 {
        for (v, ch) in self.cur.iter_mut().zip(&self.channels) {
            *v = ch.extract(s);
        }
        if !self.resample {
            self.run_tick(false);
            self.tick += 1;
            return self.score;
        }
        let t = s.time_s;
        if !t.is_finite() {
            return self.score;
        }
        if !self.started || t < self.prev_t {
            self.started = true;
            self.t0 = t;
            self.tick = 0;
        } else if t > self.prev_t {
            let span = t - self.prev_t;
            let first = self.t0 + self.tick as f64 * self.dt;
            if first <= t {
                // ticks in (prev_t, t]; skip those that would leave the window anyway
                let n = ((t - first) / self.dt).floor() as u64 + 1;
                let window = self.state.model().taps() as u64;
                if n > window {
                    self.tick += n - window;
                }
                loop {
                    let tau = self.t0 + self.tick as f64 * self.dt;
                    if tau > t {
                        break;
                    }
                    let a = ((tau - self.prev_t) / span).clamp(0.0, 1.0);
                    for ((o, p), c) in self.interp.iter_mut().zip(&self.prev).zip(&self.cur) {
                        *o = p + a * (c - p);
                    }
                    self.run_tick(true);
                    self.tick += 1;
                }
            }
            self.prev_t = t;
            self.prev.copy_from_slice(&self.cur);
            return self.score;
        }
        // first sample, restart, or same time as the previous one: a tick at `t`
        if self.tick == 0 {
            self.run_tick(false);
            self.tick = 1;
        }
        self.prev_t = t;
        self.prev.copy_from_slice(&self.cur);
        self.score
    }
}

impl ScoreModel for TdnnScorer {
    fn push(&mut self, sample: &Sample) -> f64 {
        self.push_sample(sample)
    }

    fn reset(&mut self) {
        self.state.reset();
        self.started = false;
        self.tick = 0;
    }
}
