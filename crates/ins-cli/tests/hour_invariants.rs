//! Invariants over an hour-long replay (issue 20): the x-io short walk
//! (41 s at 400 Hz, a closed loop that starts and ends still on the floor)
//! repeated with its time shifted to one hour, 1.45 M samples, through the
//! default engine. Every output finite, every attitude a unit quaternion,
//! the filter's covariance symmetric positive definite, the speed bounded
//! while still and throughout. Runs in the debug build in well under a
//! minute (ins-core is built with opt-level 2 there).

// Test helpers outside #[test] functions may unwrap too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ins_core::{Config, Engine, Output};
use ins_tests::shared_data;

/// Largest speed a walking foot reaches, m/s (a swing peaks at 4–6 m/s).
const MAX_SPEED_MPS: f64 = 12.0;

/// Largest speed while the engine says still, m/s (zero-velocity updates of
/// σ 0.01 m/s pin it).
const MAX_STILL_SPEED_MPS: f64 = 0.25;

fn check(o: &Output, worst: &mut [f64; 3]) {
    let finite = o.position_m.iter().chain(o.velocity_mps.iter()).all(|v| v.is_finite())
        && o.attitude.coords.iter().all(|v| v.is_finite());
    assert!(finite, "non-finite output at {} s: {o:?}", o.time_s);
    let norm_err = (o.attitude.coords.norm() - 1.0).abs();
    assert!(norm_err < 1e-9, "quaternion norm off by {norm_err} at {} s", o.time_s);
    let speed = o.velocity_mps.norm();
    assert!(speed < MAX_SPEED_MPS, "speed {speed} m/s at {} s", o.time_s);
    if o.still && !o.calibrating {
        assert!(speed < MAX_STILL_SPEED_MPS, "still at {speed} m/s at {} s", o.time_s);
        worst[1] = worst[1].max(speed);
    }
    worst[0] = worst[0].max(speed);
    worst[2] = worst[2].max(norm_err);
}

fn check_covariance(engine: &Engine, t: f64, worst_asym: &mut f64) {
    let Some(f) = engine.filter() else { return };
    let p = f.covariance();
    assert!(p.iter().all(|v| v.is_finite()), "non-finite covariance at {t} s");
    let asym = (p - p.transpose()).amax() / p.amax().max(1e-300);
    assert!(asym < 1e-12, "covariance not symmetric at {t} s: {asym}");
    *worst_asym = worst_asym.max(asym);
    assert!(p.cholesky().is_some(), "covariance not positive definite at {t} s");
}

#[test]
fn an_hour_of_walking_keeps_the_invariants() {
    let Some(data) = shared_data("an_hour_of_walking_keeps_the_invariants") else { return };
    let started = std::time::Instant::now();
    let rec = ins_serial::read_file(
        &data.join("xio_short_walk.csv"),
        ins_serial::Format::Auto,
        &ins_core::units::Units::default(),
    )
    .unwrap();
    let samples: Vec<ins_core::Sample> = rec.samples().copied().collect();
    let t0 = samples[0].time_s;
    let dt = samples[1].time_s - t0;
    let period = samples.last().unwrap().time_s - t0 + dt;
    let repeats = (3600.0 / period).ceil() as usize;
    let mut engine = Engine::new(Config::default()).unwrap();
    let mut worst = [0.0f64; 3];
    let mut worst_asym = 0.0f64;
    let mut outputs = 0usize;
    let mut last_t = f64::NEG_INFINITY;
    let mut last = None;
    for r in 0..repeats {
        for (k, s) in samples.iter().enumerate() {
            let s = ins_core::Sample { time_s: s.time_s + r as f64 * period, ..*s };
            if let Some(o) = engine.step(&s) {
                check(&o, &mut worst);
                assert!(o.time_s >= last_t, "time goes back at {} s", o.time_s);
                last_t = o.time_s;
                outputs += 1;
                last = Some(o);
            }
            if k % 400 == 0 {
                check_covariance(&engine, s.time_s, &mut worst_asym);
            }
        }
    }
    while let Some(o) = engine.finish() {
        check(&o, &mut worst);
        outputs += 1;
        last = Some(o);
    }
    let st = engine.stats();
    let end = last.unwrap();
    let drift = end.position_m.xy().norm();
    eprintln!(
        "{repeats} loops, {outputs} outputs, {:.0} s of data in {:.1} s: largest speed {:.2} m/s, \
         largest still speed {:.4} m/s, largest quaternion norm error {:.1e}, covariance asymmetry {:.1e}, \
         end {drift:.2} m from the start; {} duplicates, {} gaps, {} clock restarts, {} calibrations",
        end.time_s - t0,
        started.elapsed().as_secs_f64(),
        worst[0],
        worst[1],
        worst[2],
        worst_asym,
        st.duplicates,
        st.gaps,
        st.clock_restarts,
        st.calibrations
    );
    assert_eq!(outputs, repeats * samples.len(), "one output per sample");
    assert!(end.time_s - t0 >= 3600.0);
    assert_eq!((st.rejected_nonfinite, st.rejected_out_of_range, st.clock_restarts), (0, 0, 0));
    assert_eq!(st.calibrations, 1, "one start-up calibration for the hour");
    // every loop closes within a few cm; an hour of them (0.47 m) within metres
    assert!(drift < 5.0, "after an hour of loops {drift} m from the start");
}
