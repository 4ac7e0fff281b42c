//! TDNN latency as the fastest of many short windows, for machines shared with
//! other jobs, where criterion's medians mostly measure time-sharing (see
//! docs/model-format.md, "Measured speed"). Same model as `benches/tdnn.rs`.
//!
//!     cargo run --profile bench -p ins-benches --example tdnn_min [REPS] [s|b]
//!
//! `tdnn_step`: the fastest of REPS windows of 100 pushes; `tdnn_batch`: the
//! fastest of REPS/20 batches of 2 000 samples. `s` runs only the first, `b`
//! only the second.
use ins_core::tdnn::{Channel, MapMinMax, TdnnModel, TdnnSpec, Transfer};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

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

fn main() {
    let mut r = Rng(0x5eed_1234_abcd_0001);
    let (c, d, h) = (6, 41, 15);
    let spec = TdnnSpec {
        name: "x".into(),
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
    let m = match TdnnModel::new(spec) {
        Ok(m) => Arc::new(m),
        Err(e) => panic!("bench model invalid: {e}"),
    };
    let x: Vec<f64> = (0..4096 * 6).map(|i| ((i * 37 % 101) as f64 - 50.0) / 10.0).collect();
    let mut st = m.state();
    for s in x.chunks_exact(6).take(64) {
        st.push(s);
    }
    let reps: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20000);
    let bonly = std::env::args().nth(2).as_deref() == Some("b");
    let mut best = f64::MAX;
    let mut i = 0usize;
    for _ in 0..(if bonly { 0 } else { reps }) {
        let t0 = Instant::now();
        for _ in 0..100 {
            let s = &x[i * 6..i * 6 + 6];
            i = (i + 1) & 4095;
            black_box(st.push(black_box(s))[0]);
        }
        best = best.min(t0.elapsed().as_secs_f64() / 100.0);
    }
    if !bonly {
        println!("tdnn_step  min {:.1} ns", best * 1e9);
    }
    if std::env::args().nth(2).as_deref() == Some("s") {
        return;
    }
    let n = 2000;
    let xb: Vec<f64> = (0..n * 6).map(|i| ((i * 37 % 101) as f64 - 50.0) / 10.0).collect();
    let mut out = vec![0.0; n];
    let mut best = f64::MAX;
    for _ in 0..reps / 20 {
        let t0 = Instant::now();
        if let Err(e) = m.predict_batch(black_box(&xb), &mut out) {
            panic!("{e}");
        }
        best = best.min(t0.elapsed().as_secs_f64() / n as f64);
        black_box(out[n - 1]);
    }
    println!("tdnn_batch min {:.1} ns/sample", best * 1e9);
}
