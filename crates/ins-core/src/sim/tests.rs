use super::*;
use crate::types::RawSample;

fn run(cfg: SimConfig) -> Vec<SimSample> {
    Simulator::new(cfg).unwrap().collect()
}

fn mean(v: impl Iterator<Item = Vector3<f64>>) -> Vector3<f64> {
    let (mut s, mut n) = (Vector3::zeros(), 0.0);
    for x in v {
        s += x;
        n += 1.0;
    }
    s / n
}

#[test]
fn names_round_trip() {
    for s in Scenario::ALL {
        assert_eq!(s.to_string().parse::<Scenario>(), Ok(s));
        assert!(s.default_duration_s() > 30.0, "{s}");
    }
    assert!("walk".parse::<Scenario>().is_err());
    let d = Scenario::StepAndStop.default_duration_s();
    assert!((110.0..125.0).contains(&d), "step-and-stop lasts {d} s (thesis: ≈ 113 s for 40 steps)");
}

#[test]
fn still_on_the_table_reads_one_g_and_the_site_field() {
    // ideal sensors: only quantisation (and the i16 view) remains
    let sim =
        Simulator::new(SimConfig::new(Scenario::Table).with_duration(10.0).with_errors(SensorErrors::IDEAL))
            .unwrap();
    let g = sim.gravity_g();
    assert!((g - 1.000_22).abs() < 5e-5, "local gravity {g} g");
    let u = Units::default();
    let s: Vec<_> = sim.collect();
    for x in &s {
        let p = u.to_sample(&x.raw, 0.0);
        assert!((p.acc_g.norm() - g).abs() < 2e-4, "{}", p.acc_g.norm());
        let m = p.mag_ut.unwrap().norm();
        assert!((m - sensors::FIELD_TOTAL_NT * 1e-3).abs() < 0.05, "{m} µT");
        assert!(p.gyr_dps.norm() < 0.0175 * 1.5, "earth rate is below one LSB: {}", p.gyr_dps);
    }

    // default errors: the mean is 1 g within the drawn bias, scale and drift
    for seed in [1, 2, 3] {
        let sim = Simulator::new(SimConfig::new(Scenario::Table).with_seed(seed)).unwrap();
        let [acc, _, mag] = sim.sensors().map(Clone::clone);
        let e = sim.config().errors;
        let s: Vec<_> = sim.collect();
        assert!(s.len() > 10_000);
        let truth = s[0].truth;
        let f = truth.attitude.inverse() * Vector3::z() * g;
        let drift = 4.0 * 3f64.sqrt() * e.acc.instability_sigma;
        let bound =
            ((acc.matrix - nalgebra::Matrix3::identity()) * f).norm() + acc.bias.norm() + drift + 1e-4;
        let m_acc = s.iter().map(|x| u.to_sample(&x.raw, 0.0).acc_g.norm()).sum::<f64>() / s.len() as f64;
        assert!((m_acc - g).abs() < bound, "seed {seed}: mean |acc| {m_acc} g, allowed ±{bound}");
        assert!((m_acc - 1.0).abs() < 0.01, "within the SillyStatus acc limit of the thesis: {m_acc}");

        let b = Simulator::ideal_mag(&truth);
        let bound_m = ((mag.matrix - nalgebra::Matrix3::identity()) * b).norm()
            + mag.bias.norm()
            + 4.0 * 3f64.sqrt() * e.mag.instability_sigma
            + 0.05;
        let m_mag = mean(s.iter().map(|x| u.to_sample(&x.raw, 0.0).mag_ut.unwrap())).norm();
        assert!((m_mag - 48.8977).abs() < bound_m, "seed {seed}: |B| {m_mag} µT, allowed ±{bound_m}");
    }
}

#[test]
fn noise_has_the_modelled_spread() {
    let s = run(SimConfig::new(Scenario::Table).with_duration(60.0));
    let e = SensorErrors::calibrated();
    let u = Units::default();
    let acc: Vec<_> = s.iter().map(|x| u.to_sample(&x.raw, 0.0).acc_g).collect();
    let gyr: Vec<_> = s.iter().map(|x| u.to_sample(&x.raw, 0.0).gyr_dps).collect();
    let sd = |v: &[Vector3<f64>], k: usize| {
        // first differences remove the slow bias: var(Δ) = 2σ²
        let d: Vec<f64> = v.windows(2).map(|w| w[1][k] - w[0][k]).collect();
        (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64 / 2.0).sqrt()
    };
    for k in 0..3 {
        let (sa, sg) = (sd(&acc, k), sd(&gyr, k));
        let (wa, wg) = (e.acc.white_sigma(), e.gyr.white_sigma());
        assert!((sa / wa - 1.0).abs() < 0.1, "acc axis {k}: {sa} vs {wa}");
        assert!((sg / wg - 1.0).abs() < 0.1, "gyr axis {k}: {sg} vs {wg}");
    }
}

#[test]
fn the_firmware_view_is_exact_quantisation_and_saturation() {
    let u = Units::default();
    for scenario in [Scenario::StepAndStop, Scenario::Shaking] {
        let s = run(SimConfig::new(scenario).with_duration(30.0));
        for x in &s {
            assert_eq!(x.raw, u.to_raw(&x.measured, x.raw.millis));
            // within half an LSB where not saturated
            let back = u.to_sample(&x.raw, 0.0);
            for k in 0..3 {
                if x.raw.acc[k] != i16::MAX && x.raw.acc[k] != i16::MIN {
                    assert!((back.acc_g[k] - x.measured.acc_g[k]).abs() <= 0.5 * u.acc_g_per_lsb + 1e-12);
                }
            }
        }
        if scenario == Scenario::Shaking {
            let saturated =
                s.iter().filter(|x| x.raw.acc.iter().any(|&a| a == i16::MAX || a == i16::MIN)).count();
            assert!(saturated > 10, "shaking saturates the ±2 g accelerometer: {saturated}");
            for x in s.iter().filter(|x| x.measured.acc_g.abs().max() > 2.0) {
                let k = x.measured.acc_g.iamax();
                let want = if x.measured.acc_g[k] > 0.0 { i16::MAX } else { i16::MIN };
                assert_eq!(x.raw.acc[k], want);
            }
        }
    }
}

#[test]
fn same_seed_same_stream_other_seed_other_noise() {
    let a = run(SimConfig::new(Scenario::Hand).with_duration(5.0).with_seed(9));
    let b = run(SimConfig::new(Scenario::Hand).with_duration(5.0).with_seed(9));
    let c = run(SimConfig::new(Scenario::Hand).with_duration(5.0).with_seed(10));
    assert_eq!(a, b);
    let raws = |v: &[SimSample]| v.iter().map(|x| x.raw).collect::<Vec<RawSample>>();
    assert_ne!(raws(&a)[..100], raws(&c)[..100.min(c.len())]);
    // noise differs sample by sample, not just by an offset
    let differing = a.iter().zip(&c).filter(|(x, y)| x.raw.acc != y.raw.acc).count();
    assert!(differing > a.len() * 9 / 10);
}

#[test]
fn timing_is_86_hz_with_integer_millis() {
    let s = run(SimConfig::new(Scenario::Table).with_duration(60.0));
    let first = s[0].raw.millis.unwrap();
    let last = s[s.len() - 1].raw.millis.unwrap();
    let rate = (s.len() - 1) as f64 / (f64::from(last - first) / 1000.0);
    assert!((rate - 86.0).abs() < 0.3, "rate {rate}");
    let mut seen = [0usize; 16];
    for w in s.windows(2) {
        let d = w[1].raw.millis.unwrap() - w[0].raw.millis.unwrap();
        assert!((10..=13).contains(&d), "millis step {d}");
        seen[d as usize] += 1;
        assert!(w[1].truth.time_s > w[0].truth.time_s);
    }
    assert!(seen[11] > 100 && seen[12] > 100, "11 and 12 ms steps: {seen:?}");
    // the LIS3MDL at 80 Hz is read at 86 Hz: some lines repeat the previous field
    let repeats = s.windows(2).filter(|w| w[1].raw.mag == w[0].raw.mag).count();
    assert!(repeats > s.len() / 20, "held magnetometer samples: {repeats}");
}

#[test]
fn step_and_stop_presses_the_button_for_every_step_and_turn() {
    let s = run(SimConfig::new(Scenario::StepAndStop));
    let presses =
        s.windows(2).filter(|w| w[1].raw.button == Some(true) && w[0].raw.button == Some(false)).count();
    assert_eq!(presses, 40 + 8, "40 steps and 8 corner turns");
    for x in &s {
        assert_eq!(x.raw.button, Some(!x.truth.still));
    }
    let end = s.last().unwrap().truth;
    // back at A up to the hand's sway (a few mm)
    assert!(end.position.norm() < 0.01, "back at A: {}", end.position);
    let path: f64 = s.windows(2).map(|w| (w[1].truth.position - w[0].truth.position).xy().norm()).sum();
    // 32 m of steps plus 8 quarter arcs of the 0.3 m lever, plus sway and tremor
    let scripted = 32.0 + 8.0 * 0.3 * std::f64::consts::FRAC_PI_2;
    assert!((scripted..scripted + 0.6).contains(&path), "2D path {path} m, scripted {scripted} m");
    // the accelerometer stays within ±2 g and the gyro far from 500 °/s
    let max_acc = s.iter().map(|x| x.measured.acc_g.amax()).fold(0.0, f64::max);
    let max_gyr = s.iter().map(|x| x.measured.gyr_dps.amax()).fold(0.0, f64::max);
    assert!(max_acc < 1.8 && max_gyr < 200.0, "{max_acc} g, {max_gyr} °/s");
}

#[test]
fn stairs_climb_twelve_risers_and_walk_on_the_landing() {
    let s = run(SimConfig::new(Scenario::Stairs));
    let climb = f64::from(STAIR_STEPS) * STAIR_RISE_M;
    let end = s.last().unwrap().truth;
    // 12 × 0.17 m up, up to the hand's sway (a few mm)
    assert!((end.position.z - climb).abs() < 0.01, "height at the end {} m", end.position.z);
    // every still phase of the climb stands on a stair: its height is a whole number of risers
    let mut stair_heights = Vec::new();
    for w in s.windows(2) {
        if w[0].truth.still && !w[1].truth.still {
            stair_heights.push(w[0].truth.position.z);
        }
    }
    // the start, the 12 stairs and the first 4 landing steps end in a still phase that the walker leaves
    assert_eq!(stair_heights.len(), 1 + STAIR_STEPS as usize + 4, "{stair_heights:?}");
    for (k, z) in stair_heights.iter().take(STAIR_STEPS as usize + 1).enumerate() {
        assert!((z - k as f64 * STAIR_RISE_M).abs() < 0.01, "stance {k} at {z} m");
    }
    // 12 treads and 5 level steps of 0.8 m, North-North-East (azimuth 30°)
    let horizontal = end.position.xy().norm();
    let scripted = f64::from(STAIR_STEPS) * STAIR_RUN_M + 5.0 * 0.8;
    assert!((horizontal - scripted).abs() < 0.02, "{horizontal} m vs {scripted} m");
}

#[test]
fn duration_overrides_and_the_unit_stays_still_after_the_script() {
    let s = run(SimConfig::new(Scenario::Shaking).with_duration(60.0));
    let t_end = s.last().unwrap().truth.time_s;
    assert!((59.9..=60.0).contains(&t_end), "{t_end}");
    assert!(s.iter().filter(|x| x.truth.time_s > 41.0).all(|x| x.truth.still));
    assert_eq!(run(SimConfig::new(Scenario::Table).with_duration(0.0)).len(), 1);
}

#[test]
fn invalid_settings_are_refused() {
    let mut c = SimConfig::new(Scenario::Table);
    c.rate_hz = 0.0;
    assert!(matches!(Simulator::new(c), Err(SimError::Invalid { field: "rate_hz", .. })));
    let c = SimConfig::new(Scenario::Table).with_duration(f64::NAN);
    assert!(Simulator::new(c).is_err());
    let mut c = SimConfig::new(Scenario::Table);
    c.errors.gyr.noise_density = -1.0;
    assert!(Simulator::new(c).is_err());
    let mut c = SimConfig::new(Scenario::Table);
    c.timing.jitter_ms = 5.0;
    assert!(Simulator::new(c).is_err());
}
