//! What the MCAP logger costs per sample, on one thread, for each chunk
//! compression and `--viz-rate` (50 Hz, the default, or 0: every sample), in
//! CPU time of the measuring thread (wall time means little on a shared
//! machine). The profiling tool behind docs/mcap.md, "Cost":
//!
//! ```sh
//! cargo run --release -p ins-cli --example mcap_cost [RECORDING]
//! ONLY=lz4 perf record -g target/release/examples/mcap_cost   # one variant, for perf
//! ```
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
use ins_cli::sinks::SinkMeta;
use ins_cli::sinks::mcap::{Compression, McapLogger, McapOptions};
use std::io::Cursor;

/// CPU time of this thread, s (Linux).
fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    s.split_whitespace().next().unwrap().parse::<f64>().unwrap() * 1e-9
}

fn main() {
    let path = std::env::args().nth(1).unwrap_or("../shared/data/xio_long_walk.csv".into());
    let cfg = ins_core::Config::default();
    let rec =
        ins_serial::read_file(std::path::Path::new(&path), ins_serial::Format::Auto, &cfg.units).unwrap();
    let mut e = ins_core::Engine::new(cfg).unwrap();
    let t = cpu();
    let mut outs = Vec::new();
    for r in &rec.records {
        if let Some(o) = e.step(&r.sample) {
            outs.push(o);
        }
    }
    while let Some(o) = e.finish() {
        outs.push(o);
    }
    let n = rec.records.len() as f64;
    println!("{path}: {n} samples; engine {:.3} us/sample", (cpu() - t) / n * 1e6);
    // the default --viz-rate (50 Hz), and every sample (--viz-rate 0)
    let variants = [
        ("lz4", Compression::Lz4, 50.0),
        ("zstd1", Compression::Zstd(1), 50.0),
        ("none", Compression::None, 50.0),
        ("lz4-all", Compression::Lz4, 0.0),
        ("none-all", Compression::None, 0.0),
    ];
    for round in 0..2 {
        for (name, compression, viz_rate_hz) in variants {
            if std::env::var("ONLY").is_ok_and(|v| v != name) {
                continue;
            }
            let opts = McapOptions { compression, viz_rate_hz, ..Default::default() };
            let t = cpu();
            let mut l =
                McapLogger::new(Cursor::new(Vec::with_capacity(64 << 20)), &SinkMeta::default(), opts)
                    .unwrap();
            for (r, o) in rec.records.iter().zip(&outs) {
                l.write_input(r).unwrap();
                l.write(o).unwrap();
            }
            let (stats, w) = l.finish().unwrap();
            let dt = cpu() - t;
            if round == 1 {
                println!(
                    "{name:8} {:7.3} us/sample  {:6.2} MB  {} msgs  {:.0} payload B/sample",
                    dt / n * 1e6,
                    w.into_inner().len() as f64 / 1e6,
                    stats.total_messages,
                    stats.payload_bytes as f64 / n
                );
            }
        }
    }
}
