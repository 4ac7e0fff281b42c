//! Throughput of the per-sample engine.
//!
//! - `engine_step`: [`Engine::step`] of the thesis pipeline without the network
//!   (mode `zupt`: calibration, SillyStatus, attitude, strapdown) over 100 000
//!   samples of the real foot-mounted walk.
//! - `eskf_step`: the same with the default mode, the error-state Kalman filter.
//! - `pipeline_step`: the whole default chain from an Arduino text line: parse,
//!   unit conversion, calibration, the TDNN (the committed 41-tap, 15-hidden,
//!   6-channel MATLAB-layout fixture model), the filter and the integration.
//!
//! Both report elements (samples) per second.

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
    let model_file =
        concat!(env!("CARGO_MANIFEST_DIR"), "/../crates/ins-core/tests/fixtures/tdnn/matlab.npz");
    let model = std::sync::Arc::new(
        ins_core::tdnn::TdnnModel::from_npz(std::io::BufReader::new(
            std::fs::File::open(model_file).expect("fixture"),
        ))
        .expect("fixture model"),
    );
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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
