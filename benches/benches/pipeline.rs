//! Throughput of the per-sample engine.
//!
//! - `engine_step`: [`Engine::step`] of the thesis pipeline without the network
//!   (mode `zupt`: calibration, SillyStatus, attitude, strapdown) over 100 000
//!   samples of the real foot-mounted walk.
//! - `eskf_step`: the same with the default mode, the error-state Kalman filter.
//! - `pipeline_step`: the whole default chain from an Arduino text line: parse,
//!   unit conversion, calibration, the TDNN (the committed 41-tap, 15-hidden,
//!   6-channel MATLAB-layout fixture model), the filter and the integration.
//! - `pipeline_step_hand`: the same chain with `mount = "hand"` (the filter
//!   and the pedestrian dead reckoning, which gives the position) over
//!   100 000 samples of a simulated hand-held walk (`simulate fluent`).
//!
//! - `stages/*`: the parts of `pipeline_step` alone, over the same samples:
//!   `parse` (Arduino line → raw integers), `units` (raw → physical units),
//!   `tdnn` (the network detector at its model rate, resampling included),
//!   `window_detector` (the default configuration's adaptive SHOE detector,
//!   SillyStatus' fallback, on every sample),
//!   `eskf_predict` (propagation of the nominal state and the covariance),
//!   `eskf_predict_update` (the same plus a heading update, a zero-velocity
//!   and a zero-angular-rate update and the injection, every sample: the
//!   still-sample cost).
//!
//! All report elements (samples) per second.

// Benchmarks are not library code: criterion's macros generate undocumented
// functions, and a broken default configuration should abort the bench.
#![allow(missing_docs, clippy::expect_used)]

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use ins_core::units::Units;
use ins_core::{Config, Engine};
use std::hint::black_box;

const N: usize = 100_000;

fn bench(c: &mut Criterion) {
    let samples = ins_benches::walk_samples(N);
    let lines = ins_benches::arduino_lines(&samples);
    let mut g = c.benchmark_group("engine");
    g.throughput(Throughput::Elements(N as u64));
    g.sample_size(20);
    let zupt = Config { mode: ins_core::config::Mode::Zupt, ..Config::default() };
    g.bench_function("engine_step", |b| {
        b.iter_batched_ref(
            || Engine::new(zupt.clone()).expect("zupt config"),
            |e| {
                for s in &samples {
                    black_box(e.step(black_box(s)));
                }
            },
            BatchSize::LargeInput,
        )
    });
    g.bench_function("eskf_step", |b| {
        b.iter_batched_ref(
            || Engine::new(Config::default()).expect("default config"),
            |e| {
                for s in &samples {
                    black_box(e.step(black_box(s)));
                }
            },
            BatchSize::LargeInput,
        )
    });
    let units = Units::default();
    let model = std::sync::Arc::new(ins_benches::matlab_fixture_model());
    g.bench_function("pipeline_step", |b| {
        b.iter_batched_ref(
            || ins_core::tdnn::engine_with_model(Config::default(), model.clone()).expect("default config"),
            |e| {
                for (k, line) in lines.iter().enumerate() {
                    if let Ok(raw) = ins_serial::arduino::parse_line(black_box(line)) {
                        let t = raw.millis.map_or(k as f64 / 400.0, |m| f64::from(m) / 1000.0);
                        black_box(e.step(&units.to_sample(&raw, t)));
                    }
                }
            },
            BatchSize::LargeInput,
        )
    });
    let hand_lines = ins_benches::arduino_lines(&ins_benches::hand_walk_samples(N));
    let hand = Config { mount: ins_core::mount::Mount::Hand, ..Config::default() };
    g.bench_function("pipeline_step_hand", |b| {
        b.iter_batched_ref(
            || ins_core::tdnn::engine_with_model(hand.clone(), model.clone()).expect("hand config"),
            |e| {
                for (k, line) in hand_lines.iter().enumerate() {
                    if let Ok(raw) = ins_serial::arduino::parse_line(black_box(line)) {
                        let t = raw.millis.map_or(k as f64 / 86.0, |m| f64::from(m) / 1000.0);
                        black_box(e.step(&units.to_sample(&raw, t)));
                    }
                }
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();

    let mut g = c.benchmark_group("stages");
    g.throughput(Throughput::Elements(N as u64));
    g.sample_size(20);
    g.bench_function("parse", |b| {
        b.iter(|| {
            for line in &lines {
                let _ = black_box(ins_serial::arduino::parse_line(black_box(line)));
            }
        })
    });
    let raws: Vec<_> = lines.iter().filter_map(|l| ins_serial::arduino::parse_line(l).ok()).collect();
    g.bench_function("units", |b| {
        b.iter(|| {
            for (k, raw) in raws.iter().enumerate() {
                black_box(units.to_sample(black_box(raw), k as f64 / 400.0));
            }
        })
    });
    g.bench_function("tdnn", |b| {
        b.iter_batched_ref(
            || ins_core::tdnn::TdnnScorer::new(model.clone()),
            |sc| {
                for s in &samples {
                    black_box(sc.push_sample(black_box(s)));
                }
            },
            BatchSize::LargeInput,
        )
    });
    let detector = Config::default().detector;
    g.bench_function("window_detector", |b| {
        b.iter_batched_ref(
            || {
                ins_core::motion::WindowDetector::with_adaptive(
                    detector.kind,
                    &detector.classical,
                    &detector.adaptive,
                    9.80665,
                )
            },
            |d| {
                for s in &samples {
                    black_box(ins_core::motion::MotionDetector::push(d, black_box(s)));
                }
            },
            BatchSize::LargeInput,
        )
    });
    let gravity = 9.80665;
    let imu: Vec<_> = samples.iter().map(|s| (s.acc_g * gravity, s.gyr_dps.map(f64::to_radians))).collect();
    let new_filter =
        || ins_core::kalman::Eskf::new(Default::default(), nalgebra::UnitQuaternion::identity(), gravity);
    g.bench_function("eskf_predict", |b| {
        b.iter_batched_ref(
            new_filter,
            |f| {
                for (acc, gyr) in &imu {
                    black_box(f.predict(acc, gyr, 1.0 / 400.0));
                }
            },
            BatchSize::LargeInput,
        )
    });
    g.bench_function("eskf_predict_update", |b| {
        b.iter_batched_ref(
            new_filter,
            |f| {
                for (acc, gyr) in &imu {
                    black_box(f.predict(acc, gyr, 1.0 / 400.0));
                    f.heading(0.1);
                    f.zupt();
                    f.zaru(gyr);
                    f.inject();
                }
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
