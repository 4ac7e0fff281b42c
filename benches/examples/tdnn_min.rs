//! TDNN latency as the fastest of many short windows, for machines shared with
//! other jobs, where criterion's medians mostly measure time-sharing (see
//! docs/model-format.md, "Measured speed"). Same model as `benches/tdnn.rs`.
//!
//!     cargo run --profile bench -p ins-benches --example tdnn_min [REPS] [s|b]
//!
//! `tdnn_step`: the fastest of REPS windows of 100 pushes; `tdnn_batch`: the
//! fastest of REPS/20 batches of 2 000 samples. `s` runs only the first, `b`
//! only the second.
use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

fn main() {
    let m = Arc::new(ins_benches::thesis_tdnn_model());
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
