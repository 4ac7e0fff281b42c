//! Per-sample cost of `pipeline_step` and of its stages (the criterion bench
//! `benches/pipeline.rs`) for machines shared with other jobs: each stage runs
//! PASSES times over the same 100 000 samples, every pass timed in windows of
//! 1 000 samples, and the figure is the sum over windows of each window's
//! fastest pass, divided by the samples: a whole pass at the speed of an
//! undisturbed one, with the stream's real mix of still and moving samples.
//!
//!     cargo run --profile bench -p ins-benches --example pipeline_min [PASSES] [STAGE…]
//!
//! Stages: `pipeline`, `pipeline_hand` (`pipeline_step_hand`),
//! `pipeline_hand_as_foot` (its lines on the default foot mount), `eskf`, `zupt`, `parse`, `units`, `tdnn`,
//! `eskf_predict`, `eskf_predict_update` (default: all).
#![allow(clippy::expect_used, clippy::print_stdout)]

use ins_core::units::Units;
use ins_core::{Config, Engine};
use std::hint::black_box;
use std::time::Instant;

const N: usize = 100_000;
const WINDOW: usize = 1_000;

/// Sum over windows of the fastest pass, ns per sample. `run(k)` processes item `k`
/// of a pass; `fresh()` starts a pass.
fn measure<S>(passes: usize, mut fresh: impl FnMut() -> S, mut run: impl FnMut(&mut S, usize)) -> f64 {
    let mut best = vec![f64::MAX; N / WINDOW];
    for _ in 0..passes {
        let mut st = fresh();
        for (w, b) in best.iter_mut().enumerate() {
            let t0 = Instant::now();
            for k in w * WINDOW..(w + 1) * WINDOW {
                run(&mut st, k);
            }
            *b = b.min(t0.elapsed().as_secs_f64());
        }
    }
    best.iter().sum::<f64>() / N as f64 * 1e9
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let passes: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(10);
    let want = |name: &str| args.len() < 2 || args[1..].iter().any(|a| a == name);
    let samples = ins_benches::walk_samples(N);
    let lines = ins_benches::arduino_lines(&samples);
    let units = Units::default();
    let model = std::sync::Arc::new(ins_benches::matlab_fixture_model());
    let report = |name: &str, ns: f64| println!("{name:<22} {ns:8.1} ns/sample  {:6.2} M/s", 1e3 / ns);
    if want("pipeline") {
        let ns = measure(
            passes,
            || ins_core::tdnn::engine_with_model(Config::default(), model.clone()).expect("default config"),
            |e, k| {
                if let Ok(raw) = ins_serial::arduino::parse_line(black_box(&lines[k])) {
                    let t = raw.millis.map_or(k as f64 / 400.0, |m| f64::from(m) / 1000.0);
                    black_box(e.step(&units.to_sample(&raw, t)));
                }
            },
        );
        report("pipeline", ns);
    }
    // the hand-held path (`pipeline_step_hand`), and the same lines on the
    // default foot mount: what the mount and the dead reckoning's position cost
    if want("pipeline_hand") || want("pipeline_hand_as_foot") {
        let hand_lines = ins_benches::arduino_lines(&ins_benches::hand_walk_samples(N));
        let hand = Config { mount: ins_core::mount::Mount::Hand, ..Config::default() };
        for (name, cfg) in [("pipeline_hand", hand), ("pipeline_hand_as_foot", Config::default())] {
            if !want(name) {
                continue;
            }
            let ns = measure(
                passes,
                || ins_core::tdnn::engine_with_model(cfg.clone(), model.clone()).expect("config"),
                |e, k| {
                    if let Ok(raw) = ins_serial::arduino::parse_line(black_box(&hand_lines[k])) {
                        let t = raw.millis.map_or(k as f64 / 86.0, |m| f64::from(m) / 1000.0);
                        black_box(e.step(&units.to_sample(&raw, t)));
                    }
                },
            );
            report(name, ns);
        }
    }
    if want("eskf") {
        let ns = measure(
            passes,
            || Engine::new(Config::default()).expect("default config"),
            |e, k| {
                black_box(e.step(black_box(&samples[k])));
            },
        );
        report("eskf", ns);
    }
    if want("zupt") {
        let zupt = Config { mode: ins_core::config::Mode::Zupt, ..Config::default() };
        let ns = measure(
            passes,
            || Engine::new(zupt.clone()).expect("zupt config"),
            |e, k| {
                black_box(e.step(black_box(&samples[k])));
            },
        );
        report("zupt", ns);
    }
    if want("parse") {
        let ns = measure(
            passes,
            || (),
            |_, k| {
                let _ = black_box(ins_serial::arduino::parse_line(black_box(&lines[k])));
            },
        );
        report("parse", ns);
    }
    let raws: Vec<_> = lines.iter().filter_map(|l| ins_serial::arduino::parse_line(l).ok()).collect();
    if want("units") {
        let ns = measure(
            passes,
            || (),
            |_, k| {
                black_box(units.to_sample(black_box(&raws[k % raws.len()]), k as f64 / 400.0));
            },
        );
        report("units", ns);
    }
    if want("tdnn") {
        let ns = measure(
            passes,
            || ins_core::tdnn::TdnnScorer::new(model.clone()),
            |sc, k| {
                black_box(sc.push_sample(black_box(&samples[k])));
            },
        );
        report("tdnn", ns);
    }
    let gravity = 9.80665;
    let imu: Vec<_> = samples.iter().map(|s| (s.acc_g * gravity, s.gyr_dps.map(f64::to_radians))).collect();
    let new_filter =
        || ins_core::kalman::Eskf::new(Default::default(), nalgebra::UnitQuaternion::identity(), gravity);
    if want("eskf_predict") {
        let ns = measure(passes, new_filter, |f, k| {
            black_box(f.predict(&imu[k].0, &imu[k].1, 1.0 / 400.0));
        });
        report("eskf_predict", ns);
    }
    if want("eskf_predict_update") {
        let ns = measure(passes, new_filter, |f, k| {
            black_box(f.predict(&imu[k].0, &imu[k].1, 1.0 / 400.0));
            f.heading(0.1);
            f.zupt();
            f.zaru(&imu[k].1);
            f.inject();
        });
        report("eskf_predict_update", ns);
    }
}
