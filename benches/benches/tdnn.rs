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
use ins_core::tdnn::{Channel, MapMinMax, TdnnModel, TdnnSpec, Transfer};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;
use std::sync::Arc;

const BATCH: usize = 100_000;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn vec(&mut self, n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|_| self.next() * scale).collect()
    }
}

fn thesis_model() -> TdnnModel {
    let mut r = Rng(0x5eed_1234_abcd_0001);
    let (c, d, h) = (6, 41, 15);
    let spec = TdnnSpec {
        name: "bench_thesis_41x6_15_1".into(),
        channels: Channel::THESIS.to_vec(),
        sample_rate_hz: 86.0,
        input_delays: (0..d).collect(),
        input_keep: (0..c).collect(),
        input_map: Some(MapMinMax::new(
            vec![-250.0, -250.0, -250.0, -4.0, -4.0, -4.0],
            vec![250.0, 250.0, 250.0, 4.0, 4.0, 4.0],
        )),
        iw: DMatrix::from_row_slice(h, d * c, &r.vec(h * d * c, 0.2)),
        b1: DVector::from_vec(r.vec(h, 0.5)),
        hidden_transfer: Transfer::Tansig,
        lw: DMatrix::from_row_slice(1, h, &r.vec(h, 0.7)),
        b2: DVector::from_vec(r.vec(1, 0.1)),
        output_transfer: Transfer::Purelin,
        output_map: Some(MapMinMax::new(vec![-1.0], vec![1.0])),
        output_constants: None,
        feedback: None,
        score_output: None,
    };
    match TdnnModel::new(spec) {
        Ok(m) => m,
        Err(e) => panic!("bench model invalid: {e}"),
    }
}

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
    if let Ok(f) = std::fs::File::create(&path) {
        if let Err(e) = m.save_npz(std::io::BufWriter::new(f)) {
            eprintln!("could not write {}: {e}", path.display());
        }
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
