//! Where the simulated cases' errors come from, over seeds: case II (3D error
//! after 120 s in the hand) and case III (2D error back at A after 40 steps)
//! with each of the simulator's error sources removed in turn, and case III
//! with the script's own still periods as the detector. Removing a source
//! keeps every other random draw: a zeroed σ still draws its normals, and a
//! removed bias instability keeps a negligible σ so its stream advances.
//! For the default errors it also prints per seed what was drawn: the gyro's
//! z scale error (and the heading error 8 uncorrected quarter turns would
//! get from it), the hard iron's heading error, the detector's still recall
//! and the filter's yaw error at the end of each side.
//!
//! `cargo run --release -q -p ins-core --example sim_error_sources [SEEDS]`
//! (SEEDS e.g. `1,2,8`; docs/experiments.md, "The simulated cases over seeds").

use ins_core::attitude::wrap_pi;
use ins_core::config::{Config, Mode};
use ins_core::engine::{Engine, run_all, run_all_with_still};
use ins_core::experiments::{Case, Settings, replay_inputs, simulate};
use ins_core::sim::sensors::field_enu_ut;
use ins_core::sim::{SegmentKind, SensorErrors, SensorSpec, SimSample};
use ins_core::types::Output;

/// The horizontal field at the site, µT.
static FIELD_H_UT: std::sync::LazyLock<f64> = std::sync::LazyLock::new(|| field_enu_ut().xy().norm());

/// Negligible instability: its Gauss–Markov stream still draws.
const TINY: f64 = 1e-30;

fn heading(q: &nalgebra::UnitQuaternion<f64>) -> f64 {
    let (_, _, yaw) = q.euler_angles();
    yaw
}

struct Run {
    /// Case III: the gyro's z scale error, the hard iron's horizontal part
    /// over the horizontal field, still recall of case II and III, and the
    /// filter's yaw error at the end of each side (the last sample before each
    /// turn and at the end), degrees.
    drawn: String,
    ii: f64,
    iii: f64,
}

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn run(seed: u64, errors: SensorErrors, tremor: f64, truth_still: bool) -> Res<Run> {
    let settings = Settings {
        seed,
        cases: vec![Case::II, Case::III],
        modes: vec![Mode::Eskf],
        errors,
        tremor_scale: tremor,
        ..Settings::default()
    };
    let config = Config::default();
    let mut out = Run { drawn: String::new(), ii: f64::NAN, iii: f64::NAN };
    for case in [Case::II, Case::III] {
        let sim = simulate(case, &settings)?;
        let [_, gyr, mag] = sim.sensors();
        let (gyr_scale_z, iron) = (gyr.matrix[(2, 2)] - 1.0, mag.bias.xy().norm() / *FIELD_H_UT);
        let turns: Vec<f64> = sim
            .trajectory()
            .segments()
            .iter()
            .filter(|s| matches!(s.kind, SegmentKind::Turn { .. }))
            .map(|s| s.t0)
            .collect();
        let end_s = sim.trajectory().scripted_end_s();
        let samples: Vec<SimSample> = sim.collect();
        let inputs = replay_inputs(&samples, &config.units);
        let mut engine = Engine::new(config.clone())?;
        let outputs: Vec<Output> = if truth_still {
            run_all_with_still(&mut engine, inputs.iter().zip(samples.iter().map(|s| Some(s.truth.still))))
        } else {
            run_all(&mut engine, &inputs)
        };
        let recall = {
            let still: Vec<&Output> =
                outputs.iter().zip(&samples).filter(|(_, s)| s.truth.still).map(|(o, _)| o).collect();
            still.iter().filter(|o| o.still).count() as f64 / still.len().max(1) as f64
        };
        let at = |t: f64| samples.partition_point(|s| s.truth.time_s <= t + 1e-9).saturating_sub(1);
        match case {
            Case::II => {
                let k = at(120.0);
                out.ii = (outputs[k].position_m - samples[k].truth.position).norm();
                out.drawn += &format!("recall II {recall:.2}");
            }
            _ => {
                let k = at(end_s);
                let e = outputs[k].position_m - samples[k].truth.position;
                out.iii = e.xy().norm();
                let yaw_deg = |t: f64| {
                    let j = at(t - 0.05);
                    wrap_pi(heading(&outputs[j].attitude) - heading(&samples[j].truth.attitude)).to_degrees()
                };
                let sides: Vec<String> = turns
                    .iter()
                    .chain(std::iter::once(&end_s))
                    .map(|&t| format!("{:+.1}", yaw_deg(t)))
                    .collect();
                out.drawn += &format!(
                    " III {recall:.2}; gyro z scale {:+.4} (8 turns: {:+.1}°), hard iron {:.1}°; yaw error per side [{}]°",
                    gyr_scale_z,
                    (gyr_scale_z * 4.0 * std::f64::consts::TAU).to_degrees(),
                    iron.to_degrees(),
                    sides.join(" ")
                );
            }
        }
    }
    Ok(out)
}

fn main() -> Res<()> {
    let seeds: Vec<u64> = match std::env::args().nth(1) {
        Some(s) => s.split(',').map(|x| x.parse()).collect::<Result<_, _>>()?,
        None => (1..=10).collect(),
    };
    let c = SensorErrors::calibrated();
    let quiet = |s: SensorSpec| SensorSpec {
        bias_sigma: 0.0,
        instability_sigma: TINY,
        scale_sigma: 0.0,
        misalignment_sigma: 0.0,
        ..s
    };
    let variants: Vec<(&str, SensorErrors, f64, bool)> = vec![
        ("all errors (the default)", c, 1.0, false),
        ("all errors, script's stills as the detector", c, 1.0, true),
        ("mag: no iron, scale, misalignment, drift", SensorErrors { mag: quiet(c.mag), ..c }, 1.0, false),
        (
            "mag: no hard iron (turn-on bias)",
            SensorErrors { mag: SensorSpec { bias_sigma: 0.0, ..c.mag }, ..c },
            1.0,
            false,
        ),
        (
            "mag: no soft iron (scale, misalignment)",
            SensorErrors { mag: SensorSpec { scale_sigma: 0.0, misalignment_sigma: 0.0, ..c.mag }, ..c },
            1.0,
            false,
        ),
        (
            "gyro: no turn-on bias",
            SensorErrors { gyr: SensorSpec { bias_sigma: 0.0, ..c.gyr }, ..c },
            1.0,
            false,
        ),
        (
            "gyro: no bias instability",
            SensorErrors { gyr: SensorSpec { instability_sigma: TINY, ..c.gyr }, ..c },
            1.0,
            false,
        ),
        (
            "gyro: no scale, misalignment",
            SensorErrors { gyr: SensorSpec { scale_sigma: 0.0, misalignment_sigma: 0.0, ..c.gyr }, ..c },
            1.0,
            false,
        ),
        (
            "gyro: no white noise",
            SensorErrors { gyr: SensorSpec { noise_density: 0.0, ..c.gyr }, ..c },
            1.0,
            false,
        ),
        ("acc: no bias, drift, scale, misalignment", SensorErrors { acc: quiet(c.acc), ..c }, 1.0, false),
        ("no tremor", c, 0.0, false),
        (
            "no errors but white noise",
            SensorErrors { acc: quiet(c.acc), gyr: quiet(c.gyr), mag: quiet(c.mag), ..c },
            1.0,
            false,
        ),
    ];
    let list = |v: &[f64]| v.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join(" ");
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!("seeds {seeds:?}; per seed: case II 3D after 120 s | case III 2D back at A m");
    for (name, errors, tremor, truth_still) in variants {
        let runs: Vec<Run> =
            seeds.iter().map(|&s| run(s, errors, tremor, truth_still)).collect::<Res<_>>()?;
        let ii: Vec<f64> = runs.iter().map(|r| r.ii).collect();
        let iii: Vec<f64> = runs.iter().map(|r| r.iii).collect();
        println!("{name}");
        if name.starts_with("all errors (") {
            for (s, r) in seeds.iter().zip(&runs) {
                println!("  seed {s}: {}", r.drawn);
            }
        }
        println!(
            "  II  mean {:.3} max {:.3}: {}",
            mean(&ii),
            ii.iter().cloned().fold(0.0, f64::max),
            list(&ii)
        );
        println!(
            "  III mean {:.3}, over 0.10: {}: {}",
            mean(&iii),
            iii.iter().filter(|x| **x > 0.10).count(),
            list(&iii)
        );
    }
    Ok(())
}
