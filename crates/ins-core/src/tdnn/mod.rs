//! The time-delay neural network (TDNN) motion-state detector of the thesis
//! (chapter 5, 6.3, 6.4.1): MATLAB's `timedelaynet` as a hand-rolled forward pass.
//!
//! - [`TdnnSpec`]: everything a model file holds, in MATLAB's layout and `f64`
//!   (`IW{1,1}`, `b{1}`, `LW{2,1}`, `b{2}`, delays, `removeconstantrows` and
//!   `mapminmax` settings, transfer functions, channel names, sample rate,
//!   optional NARX output feedback). Read with [`TdnnModel::from_npz`], written
//!   with [`TdnnModel::save_npz`]; the format is documented in `docs/model-format.md`.
//! - [`TdnnModel`]: the validated, immutable model (share it with `Arc`), with
//!   weights re-laid out for the fast `f32` kernel; [`TdnnModel::predict_batch`]
//!   runs a whole recording.
//! - [`TdnnState`]: one stream's delay line; [`TdnnState::push`] takes one sample
//!   at the model's rate and returns the network output without allocating.
//! - [`TdnnScorer`]: the [`crate::motion::ScoreModel`] the engine's
//!   [`crate::motion::NetworkDetector`] runs: it extracts the model's channels
//!   from a calibrated [`crate::Sample`] and resamples to the model's rate.
//!
//! The forward pass for one model tick `t` (MATLAB's `net(x)` after `preparets`):
//!
//! ```text
//! u(t)  = mapminmax(removeconstantrows(x(t)))                  kept channels, Cp
//! p(t)  = [u(t-d₁); u(t-d₂); …; u(t-d_D)]                      tapped delay line, D·Cp
//! a1    = f1(IW·p(t) + FW·[φ(y(t-e₁)); …] + b1)                hidden layer, H
//! n2    = f2(LW·a1 + b2)                                        output layer, Kp
//! y(t)  = removeconstantrows⁻¹(mapminmax⁻¹(n2))                 outputs, K
//! ```
//!
//! Before the delay line has seen `max(delays)` samples, the missing history is
//! the first sample repeated (after a [`TdnnState::reset`] as well); from sample
//! `max(delays)` on, outputs equal MATLAB's exactly (up to `f32` rounding, below
//! 1e-5 on the fixtures).

mod fft;
mod kernel;
mod model;
mod npz;
mod scorer;
mod spec;
mod state;
pub mod train;

#[cfg(test)]
mod tests;

pub use model::TdnnModel;
pub use scorer::{SAME_RATE_TOLERANCE, TdnnScorer};

pub use spec::{Channel, ConstantRows, Feedback, MapMinMax, TdnnSpec, Transfer};
pub use state::TdnnState;

/// Everything that can go wrong loading, validating, writing or running a model.
///
/// Variants that concern one array carry its name in the model file (`IW`, `b1`, …),
/// also when the model was built in code.
#[derive(Debug, thiserror::Error)]
pub enum TdnnError {
    /// The file is not a readable zip archive (an `.npz` is one).
    #[error("not a readable .npz archive: {0}")]
    Archive(String),
    /// An array could not be read (corrupt `.npy` member, unsupported header).
    #[error("{array}: cannot read: {reason}")]
    Read {
        /// Array name.
        array: String,
        /// What the reader said.
        reason: String,
    },
    /// A required array is absent.
    #[error("{0}: required array missing from the model file")]
    Missing(&'static str),
    /// The file holds an array this format does not define (often a typo).
    #[error("{name}: unknown array (known: {known})")]
    UnknownArray {
        /// Array name found in the file.
        name: String,
        /// The names the format defines.
        known: String,
    },
    /// Wrong shape.
    #[error("{array}: expected shape {expected}, found {found}")]
    Shape {
        /// Array name.
        array: &'static str,
        /// Expected shape, e.g. `(15, 246)`.
        expected: String,
        /// Shape found, same notation.
        found: String,
    },
    /// Wrong element type.
    #[error("{array}: expected dtype {expected}, found {found}")]
    Dtype {
        /// Array name.
        array: &'static str,
        /// Expected kind, e.g. `float (f4 or f8)`.
        expected: &'static str,
        /// numpy type string found, e.g. `<i8`.
        found: String,
    },
    /// NaN or infinity among weights or settings.
    #[error("{array}: non-finite value {value} at flat index {index}")]
    NonFinite {
        /// Array name.
        array: &'static str,
        /// Row-major flat index of the first bad element.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A transfer function name MATLAB's `timedelaynet` port does not know.
    #[error(
        "{array}: unknown transfer function `{name}` (known: tansig, logsig, purelin, hardlims, softmax)"
    )]
    UnknownTransfer {
        /// Array name (`transfer1` or `transfer2`).
        array: &'static str,
        /// The name found.
        name: String,
    },
    /// An input channel name that [`Channel`] does not define.
    #[error("channels: unknown channel `{name}` (known: {known})")]
    UnknownChannel {
        /// The name found.
        name: String,
        /// The names defined.
        known: String,
    },
    /// Any other inconsistency, with the array it concerns.
    #[error("{array}: {reason}")]
    Invalid {
        /// Array name.
        array: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// An array larger than any sensible model (guards allocation on hostile files).
    #[error("{array}: {len} elements exceeds the limit of {limit}")]
    TooLarge {
        /// Array name.
        array: String,
        /// Elements declared.
        len: u64,
        /// The limit.
        limit: u64,
    },
    /// Writing the model failed.
    #[error("writing the model file: {0}")]
    Write(String),
    /// A batch call got buffers of the wrong length.
    #[error("{what}: expected {expected} values, got {found}")]
    Length {
        /// Which buffer.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Length given.
        found: usize,
    },
}

/// Format a shape the way numpy prints it: `(15, 246)`, `(15,)`, `()`.
pub(crate) fn shape_str(shape: &[u64]) -> String {
    match shape {
        [] => "()".to_string(),
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// The thesis' network decision for a model: the model's scorer (resampling to
/// the model's rate) wrapped with the "KF for NN" and the "NN status boundary"
/// of `ann` (6.4.1, 7.2.3). The one constructor the CLI and the bindings share.
pub fn network_detector(
    model: std::sync::Arc<TdnnModel>,
    ann: &crate::config::AnnConfig,
) -> crate::motion::NetworkDetector {
    crate::motion::NetworkDetector::new(Box::new(TdnnScorer::new(model)), ann.kf, ann.boundary)
}

/// An engine for `cfg` with `model` as its network detector.
pub fn engine_with_model(
    cfg: crate::config::Config,
    model: std::sync::Arc<TdnnModel>,
) -> Result<crate::engine::Engine, crate::engine::EngineError> {
    let detector = network_detector(model, &cfg.ann);
    crate::engine::Engine::with_network(cfg, detector)
}

/// An engine for `cfg`, with `model` as its network detector when there is
/// one: what the CLI and the bindings build once they have read the model.
pub fn engine_for(
    cfg: crate::config::Config,
    model: Option<std::sync::Arc<TdnnModel>>,
) -> Result<crate::engine::Engine, crate::engine::EngineError> {
    match model {
        Some(m) => engine_with_model(cfg, m),
        None => crate::engine::Engine::new(cfg),
    }
}
