//! `ins-core`: the pure algorithms of the `ins` inertial navigation engine.
//!
//! Nothing in this crate performs I/O or allocates per sample; only
//! [`pipeline`] spawns threads, to orchestrate a live run around one engine.
//! Every algorithm is a value with a step method; [`engine::Engine::step`]
//! composes them into the processing chain of the thesis' *Tracker*
//! (Tejmlová 2017, chapters 4, 6, 7 and Table 7.1):
//!
//! ```text
//! RawSample --units--> Sample --alignment--> calibration --> motion detector
//!     --> look-ahead delay --> attitude (accelerometer when still, gyro when moving,
//!         magnetometer heading) --> ENU acceleration --> strapdown (ZUPT) --> Output
//! ```
//!
//! Module map (one concept per module):
//! - [`types`]: raw and physical samples, engine output.
//! - [`units`]: LSB to physical units, signed axis permutations ([`units::AxisMap`]).
//! - [`config`]: the one typed configuration, loadable from TOML.
//! - [`calibration`]: min/max offset and scale, start-up ("hard") and still ("soft") calibration.
//! - [`calibration_fit`]: estimating calibration from a recording (ellipsoid and sphere fits,
//!   still poses, coverage, live-calibration guidance).
//! - [`calibration_file`]: the `calibration.toml` that `ins-cli calibrate` writes, text in and out.
//! - [`wmm`]: the World Magnetic Model (embedded coefficients), the local field for calibration.
//! - [`attitude`]: quaternion attitude from the accelerometer, magnetometer heading, gyro integration.
//! - [`filters`]: scalar and vector linear Kalman filters, low-pass, moving average, thresholding.
//! - [`motion`]: motion-state detectors (SillyStatus) and the look-ahead delay.
//! - [`mount`]: foot or hand, and `auto`'s causal decision.
//! - [`pdr`]: pedestrian dead reckoning of the hand mount (steps, lengths, headings).
//! - [`tdnn`]: the time-delay neural network detector (model, per-stream state, trainer).
//! - [`strapdown`]: gravity removal, velocity and position integration, zero-velocity updates.
//! - [`timing`]: sample time from timestamps with gap and duplicate handling.
//! - [`kalman`]: the error-state Kalman filter of the `eskf` mode.
//! - [`smoother`]: the optional bounded-latency stride smoother on top of it.
//! - [`engine`]: the per-sample pipeline and the modes of Table 7.1.
//! - [`pipeline`]: reader, engine and sink threads over bounded lock-free rings (live runs).
//! - [`sim`]: a seeded simulator of the thesis device (trajectories of chapter 8, sensor errors, firmware view).
//! - [`experiments`]: the experiments of chapter 8 (cases I–V, Tables 8.1–8.8) on simulated recordings.
//! - [`batch`]: whole arrays (columns) through the engine, for analysis tools and bindings.
//! - [`eval`]: accuracy metrics (closed-loop error, ARMSE, detector F1), as `../shared/tools/ins_eval.py`.
//! - [`cv`]: cross-validation over whole recordings (seeded folds, a declared search space, selection without the held-out fold).

pub mod attitude;
pub mod batch;
pub mod calibration;
pub mod calibration_file;
pub mod calibration_fit;
pub mod config;
pub mod cv;
pub mod engine;
pub mod eval;
pub mod experiments;
pub mod filters;
pub mod kalman;
pub mod motion;
pub mod mount;
pub mod pdr;
pub mod pipeline;
pub mod sim;
pub mod smoother;
pub mod strapdown;
pub mod tdnn;
pub mod timing;
pub mod types;
pub mod units;
pub mod wmm;

pub use config::Config;
pub use engine::Engine;

pub use types::{Output, RawSample, Sample};

/// Standard gravity, m/s² (the thesis' list of abbreviations: 9.80665 m s⁻²).
pub const STANDARD_GRAVITY: f64 = 9.806_65;
