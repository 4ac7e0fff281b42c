//! Shared inputs for the criterion benchmarks.
//!
//! Benchmarks prefer the real foot-mounted recording
//! `../shared/data/xio_long_walk.csv` and fall back to a deterministic synthetic
//! walk (alternating still and swing phases at 400 Hz) when it is absent.

use ins_core::Sample;
use ins_core::tdnn::{Channel, MapMinMax, TdnnModel, TdnnSpec, Transfer};
use ins_core::units::Units;
use nalgebra::Vector3;
use nalgebra::{DMatrix, DVector};
use std::path::PathBuf;

/// Location of the shared data folder beside the repository.
pub fn shared_data() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data"))
}

/// `n` samples of a deterministic synthetic walk at 400 Hz: 0.6 s stance, 0.5 s swing.
pub fn synthetic_walk(n: usize) -> Vec<Sample> {
    let rate = 400.0;
    (0..n)
        .map(|k| {
            let t = k as f64 / rate;
            let phase = t % 1.1;
            let (gyr, acc) = if phase < 0.6 {
                (Vector3::new(0.1, -0.05, 0.02), Vector3::new(0.0, 0.0, 1.0))
            } else {
                let s = ((phase - 0.6) / 0.5 * std::f64::consts::PI).sin();
                (Vector3::new(20.0 * s, 300.0 * s, 5.0 * s), Vector3::new(1.5 * s, 0.1 * s, 1.0 + 0.8 * s))
            };
            Sample { time_s: t, gyr_dps: gyr, acc_g: acc, mag_ut: None, button: None }
        })
        .collect()
}

/// Samples of `xio_long_walk.csv` repeated (with continuing time) up to `n`, or
/// the synthetic walk when the file is not there.
pub fn walk_samples(n: usize) -> Vec<Sample> {
    let path = shared_data().join("xio_long_walk.csv");
    let Ok(rec) = ins_serial::read_file(&path, ins_serial::Format::Csv, &Units::default()) else {
        eprintln!("bench input: {} not found, using a synthetic walk", path.display());
        return synthetic_walk(n);
    };
    let base: Vec<Sample> = rec.samples().copied().collect();
    let span = base.last().map_or(0.0, |s| s.time_s) + 0.0025;
    (0..n)
        .map(|k| {
            let rep = k / base.len();
            let mut s = base[k % base.len()];
            s.time_s += rep as f64 * span;
            s
        })
        .collect()
}

/// `n` samples of a simulated hand-held walk (`ins-cli simulate fluent`,
/// seed 1, 86 Hz: 10 s still, 30 steps out, a turn, 30 steps back, a turn,
/// still), as `replay` sees them, repeated with continuing time up to `n`.
#[allow(clippy::expect_used)]
pub fn hand_walk_samples(n: usize) -> Vec<Sample> {
    let sim = ins_core::sim::Simulator::new(ins_core::sim::SimConfig::new(ins_core::sim::Scenario::Fluent))
        .expect("the fluent scenario's defaults are valid");
    let raw: Vec<_> = sim.collect();
    let base = ins_core::experiments::replay_inputs(&raw, &Units::default());
    let span = base.last().map_or(0.0, |s| s.time_s) + 1.0 / 86.0;
    (0..n)
        .map(|k| {
            let mut s = base[k % base.len()];
            s.time_s += (k / base.len()) as f64 * span;
            s
        })
        .collect()
}

/// The same samples as Arduino lines (thesis firmware format, with millis).
pub fn arduino_lines(samples: &[Sample]) -> Vec<String> {
    let units = Units::default();
    samples
        .iter()
        .map(|s| {
            let mut s2 = *s;
            s2.mag_ut.get_or_insert(Vector3::new(20.0, 5.0, -44.0));
            let r = units.to_raw(&s2, Some((s.time_s * 1000.0) as u32));
            format!(
                "{} {} {} {} {} {} {} {} {} {} 0 ",
                r.mag[0],
                r.mag[1],
                r.mag[2],
                r.gyr[0],
                r.gyr[1],
                r.gyr[2],
                r.acc[0],
                r.acc[1],
                r.acc[2],
                r.millis.unwrap_or(0)
            )
        })
        .collect()
}

/// A small deterministic generator (xorshift) for bench weights and inputs.
pub struct Rng(pub u64);
impl Rng {
    /// Uniform in [-1, 1).
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    /// `n` values uniform in [-scale, scale).
    pub fn vec(&mut self, n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|_| self.next() * scale).collect()
    }
}

/// The speed-bench network of the issue: the thesis' 6 raw channels, delays
/// 0:40, 15 tansig hidden neurons, one purelin output, seeded random weights
/// (`benches/tdnn.rs`, `examples/tdnn_min.rs`, `peer_tdnn.py`).
#[allow(clippy::panic)]
pub fn thesis_tdnn_model() -> TdnnModel {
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

/// The committed 41-tap, 15-hidden, 6-channel MATLAB-layout fixture model
/// (`crates/ins-core/tests/fixtures/tdnn/matlab.npz`) that `pipeline_step` runs.
#[allow(clippy::expect_used)]
pub fn matlab_fixture_model() -> TdnnModel {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../crates/ins-core/tests/fixtures/tdnn/matlab.npz");
    TdnnModel::from_npz(std::io::BufReader::new(std::fs::File::open(file).expect("fixture")))
        .expect("fixture model")
}
