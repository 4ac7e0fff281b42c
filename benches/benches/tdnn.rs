//! TDNN forward-pass latency (the thesis' detector: 6 channels, delays 0:40 =
//! 41 taps, 15 tansig hidden, 1 purelin output: 3 690 multiply-adds per sample).
//!
//! - `tdnn_step`: one new sample into a warm [`TdnnState`], returns the output.
//! - `tdnn_batch`: [`TdnnModel::predict_batch`] over 100 000 samples
//!   (`Throughput::Elements`, so criterion reports samples per second).
//!
//! The model is also written to `<target>/tdnn_bench_model.npz` for
//! `benches/peer_tdnn.py`, which runs the same network in numpy and onnxruntime.

#![allow(missing_docs)] // criterion_group! generates an undocumented `pub fn`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ins_benches::{Rng, thesis_tdnn_model as thesis_model};
use ins_core::tdnn::TdnnModel;
use std::hint::black_box;
use std::sync::Arc;

const BATCH: usize = 100_000;

/// IMU-like inputs, `n × 6`.
fn inputs(n: usize) -> Vec<f64> {
    let mut r = Rng(42);
    (0..n)
        .flat_map(|i| {
            let t = i as f64 / 86.0;
            let walk = (2.0 * t).sin();
            [
                60.0 * walk + r.next(),
                30.0 * (3.1 * t).cos() + r.next(),
                10.0 * walk + r.next(),
                0.3 * walk + 0.01 * r.next(),
                0.2 * (4.0 * t).sin() + 0.01 * r.next(),
                1.0 + 0.25 * walk + 0.01 * r.next(),
            ]
        })
        .collect()
}

fn write_model_for_peer(m: &TdnnModel) {
    // <target>/release/deps/tdnn-HASH → <target>
    let Some(target) =
        std::env::current_exe().ok().and_then(|p| p.ancestors().nth(3).map(|p| p.to_path_buf()))
    else {
        return;
    };
    let path = target.join("tdnn_bench_model.npz");
    if let Ok(f) = std::fs::File::create(&path)
        && let Err(e) = m.save_npz(std::io::BufWriter::new(f))
    {
        eprintln!("could not write {}: {e}", path.display());
    }
}

fn bench(c: &mut Criterion) {
    let model = Arc::new(thesis_model());
    write_model_for_peer(&model);
    let x = inputs(4096);

    let mut st = model.state();
    for s in x.chunks_exact(6).take(64) {
        st.push(s);
    }
    let mut i = 0usize;
    c.bench_function("tdnn_step", |b| {
        b.iter(|| {
            let s = &x[i * 6..i * 6 + 6];
            i = (i + 1) & 4095;
            black_box(st.push(black_box(s))[0])
        })
    });

    let xb = inputs(BATCH);
    let mut out = vec![0.0; BATCH];
    let mut g = c.benchmark_group("tdnn_batch");
    g.throughput(Throughput::Elements(BATCH as u64));
    g.sample_size(20);
    g.bench_function(criterion::BenchmarkId::from_parameter(BATCH), |b| {
        b.iter(|| {
            if let Err(e) = model.predict_batch(black_box(&xb), &mut out) {
                panic!("{e}");
            }
            black_box(out[BATCH - 1])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
