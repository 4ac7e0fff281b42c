use super::*;

fn settings(cases: &[Case], modes: &[Mode], duration: Option<f64>) -> Settings {
    Settings { cases: cases.to_vec(), modes: modes.to_vec(), duration_s: duration, ..Settings::default() }
}

#[test]
fn cases_parse_from_numerals_digits_and_scenarios() {
    assert_eq!("III".parse::<Case>(), Ok(Case::III));
    assert_eq!("ii".parse::<Case>(), Ok(Case::II));
    assert_eq!("5".parse::<Case>(), Ok(Case::V));
    assert_eq!("step-and-stop".parse::<Case>(), Ok(Case::III));
    assert!("shaking".parse::<Case>().is_err());
    assert!(Case::I.thesis_time_table(Mode::Uog).is_some_and(|t| t.number == "8.1"));
    assert!(Case::II.thesis_time_table(Mode::AnnSillystatus).is_some_and(|t| t.number == "8.6"));
    assert!(Case::II.thesis_time_table(Mode::Eskf).is_none());
    assert!(Case::IV.thesis_time_table(Mode::Uog).is_none());
}

#[test]
fn the_replay_view_takes_time_from_millis() {
    let s = settings(&[Case::III], &[Mode::Uog], Some(3.0));
    let samples: Vec<SimSample> = simulate(Case::III, &s).unwrap().collect();
    let inputs = replay_inputs(&samples, &s.config.units);
    assert_eq!(inputs.len(), samples.len());
    assert_eq!(inputs[0].time_s, 0.0);
    for (i, x) in inputs.iter().zip(&samples) {
        let m0 = f64::from(samples[0].raw.millis.unwrap());
        assert!((i.time_s - (f64::from(x.raw.millis.unwrap()) - m0) / 1000.0).abs() < 1e-12);
        // millis is read 2.7 ms into the loop and floored, the sample is the
        // sensor's last 238 Hz output: the stamp is within a few ms of its true time
        assert!((i.time_s - x.truth.time_s).abs() < 8e-3, "{} vs {}", i.time_s, x.truth.time_s);
        // quantised to the LSB, the measurement is what the firmware sent
        assert!((i.acc_g - x.measured.acc_g).amax() <= 0.5 * 0.061e-3 + 1e-12);
    }
}

#[test]
fn step_and_stop_snapshots_follow_the_script() {
    let s = settings(&[Case::III], &[Mode::Zupt], None);
    let ex = run(&s).unwrap();
    let cr = ex.case(Case::III).unwrap();
    // 5 s still, each step 1.0 s walk + 1.2 s still: step 4 starts at 11.6 s
    assert!((cr.after_steps_s(3).unwrap() - 11.6).abs() < 1e-9);
    assert_eq!(cr.steps_by(11.6), 3);
    // after 40 steps: the end of the script, back at A facing 30°
    assert_eq!(cr.after_steps_s(40), Some(cr.scripted_end_s));
    assert_eq!(cr.after_steps_s(41), None);
    let k = cr.index_at(cr.scripted_end_s).unwrap();
    assert!(cr.truth[k].position.norm() < 0.02, "{}", cr.truth[k].position);
    // after 20 steps the walker has turned back towards B at A
    let k20 = cr.index_at(cr.after_steps_s(20).unwrap()).unwrap();
    assert!(cr.truth[k20].position.norm() < 0.02, "{}", cr.truth[k20].position);
    // 120 s: the recording is extended past the script
    assert!(cr.index_at(120.0).is_some() && cr.index_at(121.0).is_none());

    let sq = square_table(cr);
    assert_eq!(sq.rows.len(), 4);
    for (row, part) in sq.rows.iter().zip(thesis::TABLE_8_7) {
        let n = row.cells[1].num().unwrap();
        let e = row.cells[2].num().unwrap();
        let az = row.cells[3].num().unwrap();
        assert!(
            (n - part.position_ne_m[0]).abs() < 1e-3 && (e - part.position_ne_m[1]).abs() < 1e-3,
            "{row:?}"
        );
        assert!((az - part.azimuth_deg).abs() < 1e-6, "{row:?}");
        assert!((row.cells[4].num().unwrap() - 4.0).abs() < 1e-9, "{row:?}");
    }

    let t88 = step_table(cr);
    let blocks: Vec<&str> = thesis::TABLE_8_8.iter().map(|b| b.title).collect();
    for b in blocks {
        assert!(t88.rows.iter().any(|r| r.group.as_deref().is_some_and(|g| g.starts_with(b))), "{b}");
    }
    // the truth column reproduces the expected values of the thesis where they are geometric
    let g3 = t88.rows.iter().find(|r| r.label == StepRow::Px.label()).unwrap().group.clone();
    let truth_px = t88.cell(g3.as_deref(), StepRow::Px.label(), "truth").and_then(Cell::num).unwrap();
    let truth_py = t88.cell(g3.as_deref(), StepRow::Py.label(), "truth").and_then(Cell::num).unwrap();
    assert!((truth_px - 2.08).abs() < 0.02 && (truth_py + 1.20).abs() < 0.02, "{truth_px} {truth_py}");
    let h = t88.cell(g3.as_deref(), StepRow::Heading.label(), "truth").and_then(Cell::num).unwrap();
    assert!((h + 30.0).abs() < 5.0, "heading α = −azimuth: {h}");
}

/// The real properties of the thesis' chapter 8, on short recordings: the
/// gyro-only mode drifts by orders of magnitude more than the modes that reset
/// the velocity when still, and the filter does best.
#[test]
fn uog_drifts_and_zero_velocity_modes_hold_still() {
    let s =
        settings(&[Case::I, Case::II], &[Mode::Uog, Mode::Sillystatus, Mode::Zupt, Mode::Eskf], Some(30.0));
    let ex = run(&s).unwrap();
    for cr in &ex.cases {
        let k = cr.index_at(30.0).unwrap();
        let err = |m| position_error(&cr.mode(m).unwrap().outputs[k], &cr.truth[k]).1;
        let (uog, zupt, eskf) = (err(Mode::Uog), err(Mode::Zupt), err(Mode::Eskf));
        assert!(uog > 1.0, "case {}: UOG drifts metres in 30 s: {uog}", cr.case);
        assert!(zupt < 0.05 && eskf < 0.05, "case {}: zupt {zupt}, eskf {eskf}", cr.case);
        assert!(uog > 100.0 * eskf.max(1e-4), "case {}: {uog} vs {eskf}", cr.case);
    }
    let tables = ex.tables();
    // Tables 8.1, 8.2, 8.4, 8.5 regenerated with the thesis' columns; 30 s: 5, 10 and 30 s only
    for n in ["8.1", "8.2", "8.4", "8.5"] {
        let t = tables.iter().find(|t| t.thesis_number.as_deref() == Some(n)).unwrap();
        assert_eq!(t.columns, ["5", "thesis 5", "10", "thesis 10", "30", "thesis 30"]);
        assert!(t.to_csv().lines().count() > 8);
    }
    let t81 = tables.iter().find(|t| t.thesis_number.as_deref() == Some("8.1")).unwrap();
    assert_eq!(t81.cell(None, TimeRow::Sz.label(), "thesis 10"), Some(&Cell::Thesis(Value::Num(-1.208))));
    // targets: only case II's applies, and 30 s does not reach its 120 s
    assert!(ex.targets().is_empty());
}

#[test]
fn runs_are_deterministic_and_the_seed_matters() {
    let s = settings(&[Case::IV], &[Mode::Zupt], Some(12.0));
    let a = run(&s).unwrap();
    let b = run(&s).unwrap();
    let last = |e: &Experiments| e.cases[0].runs[0].outputs.last().unwrap().position_m;
    assert_eq!(last(&a), last(&b));
    let c = run(&Settings { seed: 2, ..s }).unwrap();
    assert_ne!(last(&a), last(&c));
}

#[test]
fn ann_modes_without_a_model_fail_with_the_mode_named() {
    let s = settings(&[Case::I], &[Mode::AnnSillystatus], Some(3.0));
    let e = run(&s).unwrap_err().to_string();
    assert!(e.contains("ann-sillystatus") && e.contains("model"), "{e}");
    let bad = Settings { duration_s: Some(-1.0), ..s };
    assert!(run(&bad).unwrap_err().to_string().contains("duration_s"));
}

/// Issue 7's step-and-stop target in the default configuration, over the five
/// seeds the docs quote (docs/experiments.md): back at A after 40 steps, the 2D
/// error is at most 0.10 m on average. With the white heading model of every
/// still sample (`heading_bias_sigma = 0`) the mean was 0.375 m.
#[test]
fn step_and_stop_closes_within_the_target_on_average() {
    let target = |seed: u64, cfg: &Config| {
        let s = Settings { seed, config: cfg.clone(), ..settings(&[Case::III], &[Mode::Eskf], None) };
        let ex = run(&s).unwrap();
        let t = ex.targets();
        assert_eq!(t.len(), 1, "{:?}", t.iter().map(|t| t.name).collect::<Vec<_>>());
        t[0].value_m
    };
    let cfg = Config::default();
    let errors: Vec<f64> = (1..=5).map(|seed| target(seed, &cfg)).collect();
    let mean = errors.iter().sum::<f64>() / 5.0;
    assert!(mean <= 0.10, "2D errors after 40 steps {errors:?}, mean {mean}");
    // the white heading model fails it (the heading follows each side's magnetometer bias)
    let mut white = Config::default();
    white.eskf.filter.heading_bias_sigma = 0.0;
    let white_mean = (1..=5).map(|seed| target(seed, &white)).sum::<f64>() / 5.0;
    assert!(white_mean > 0.2, "white model: mean {white_mean}");
}

/// Case VI, the staircase: with the default stance-height constraint the
/// height at the top of the 12 stairs is within 5 % of the climb (each stair
/// rises more than the gate, so no step is flattened), and the run without
/// the constraint is there to compare; a gate above a riser flattens the
/// climb, which the case shows.
#[test]
fn the_staircase_keeps_its_climb_with_the_stance_height_constraint() {
    let top = |cfg: &Config| {
        let s = Settings { config: cfg.clone(), ..settings(&[Case::VI], &[Mode::Eskf], None) };
        let ex = run(&s).unwrap();
        let cr = ex.case(Case::VI).unwrap();
        let k = cr.top_of_stairs_index().unwrap();
        let climb = cr.truth[k].position.z;
        assert!((climb - 2.04).abs() < 0.02, "climb {climb} m");
        let on = cr.mode(Mode::Eskf).unwrap().outputs[k].position_m.z - climb;
        let off = cr.vertical_off.as_ref().map(|r| r.outputs[k].position_m.z - climb);
        let target = ex.targets().into_iter().find(|t| t.name.starts_with("case VI")).unwrap();
        assert!((target.value_m - on.abs()).abs() < 1e-12);
        (on / climb, off.map(|o| o / climb))
    };
    let (on, off) = top(&Config::default());
    assert!(on.abs() <= 0.05, "height error at the top {:.2} % of the climb", 100.0 * on);
    assert!(off.is_some_and(|o| o.abs() <= 0.05), "without the constraint: {off:?}");
    let mut high = Config::default();
    high.eskf.filter.stance_height.gate_m = 0.2;
    let (flat, _) = top(&high);
    assert!(flat < -0.9, "a gate above the riser flattens the stairs: {flat}");
}

/// Case V: the configuration's mode runs again with the other mounts (the
/// default's `auto`: the foot's and the hand's); the table scores every run back at the start, in metres and in %
/// of the truth's path, beside what the thesis says, and the targets gain the
/// hand's closed loop.
#[test]
fn case_v_is_scored_as_a_closed_loop_with_the_hand_mount() {
    let s = settings(&[Case::V], &[Mode::Uog], None);
    let ex = run(&s).unwrap();
    let cr = ex.case(Case::V).unwrap();
    let mounts: Vec<Mount> = cr.mounts.iter().map(|(m, _)| *m).collect();
    assert_eq!(mounts, [Mount::Foot, Mount::Hand]);
    let hand = cr.hand_run(&s.config).unwrap();
    assert!(hand.outputs.iter().skip(2000).all(|o| o.carried == crate::mount::Carried::Hand));
    let score = cr.loop_score(hand).unwrap();
    let k = cr.index_at(cr.scripted_end_s).unwrap();
    assert_eq!(score.error_m, position_error(&hand.outputs[k], &cr.truth[k]));
    // out and back: 2 x 24 m and the arcs of the turns; 60 steps
    assert!((48.0..52.0).contains(&score.truth_path_2d_m), "{}", score.truth_path_2d_m);
    assert_eq!(cr.steps_by(cr.scripted_end_s), 60);
    assert!((50..=66).contains(&score.steps), "{} steps", score.steps);
    assert!((score.error_percent.0 - 100.0 * score.error_m.0 / score.truth_path_2d_m).abs() < 1e-12);
    // the strapdown alone (UOG) is a simple DR: far off
    let uog = cr.loop_score(cr.mode(Mode::Uog).unwrap()).unwrap();
    assert!(uog.error_m.0 > 10.0 * score.error_m.0, "{uog:?} vs {score:?}");

    let t = case_v_table(cr, &s.config);
    assert_eq!(
        t.columns,
        ["UOG", "eskf, mount auto", "eskf, mount foot", "eskf, mount hand", "truth", "thesis"]
    );
    assert_eq!(t.rows.len(), 11);
    let (half, half_path) = score.halfway_m.unwrap();
    let h = cr.index_at(cr.after_steps_s(30).unwrap()).unwrap();
    assert_eq!(half, position_error(&hand.outputs[h], &cr.truth[h]));
    assert!((23.0..27.0).contains(&half_path), "{half_path}");
    assert!(score.max_error_m.0 >= half.0.max(score.error_m.0) && score.max_error_m.1 >= score.max_error_m.0);
    assert_eq!(t.rows[0].cells[3].num(), Some(score.error_m.0));
    assert_eq!(t.rows[3].cells[3].num(), Some(score.error_percent.1));
    assert!(matches!(&t.rows[0].cells[5], Cell::Text(x) if x.contains("fails")));
    assert!(ex.tables().iter().any(|t| t.id == "case-V-hand"));
    let target = ex.targets().into_iter().find(|t| t.name.starts_with("case V")).unwrap();
    assert_eq!((target.value_m, target.target_m), (score.error_m.0, 0.03 * score.truth_path_2d_m));
}

/// A hand that steps and stops up the stairs stays `undecided` with the
/// default `mount = "auto"` (its steps, one at a time, confirm no walk), and
/// the filter navigates it between its stops; when it stands, the output
/// holds where it stopped, not where it last walked or swung, which was the
/// start of the recording (7.36 m off at the end before 2026-12-25).
#[test]
fn a_hand_that_steps_and_stops_holds_where_it_stopped() {
    let s = settings(&[Case::VI], &[Mode::Eskf], None);
    let ex = run(&s).unwrap();
    let cr = ex.case(Case::VI).unwrap();
    let out = &cr.mode(Mode::Eskf).unwrap().outputs;
    assert!(out.iter().all(|o| o.carried == crate::mount::Carried::Undecided));
    let k = out.len() - 1;
    assert!(cr.truth[k].position.xy().norm() > 5.0, "the walk ends away from its start");
    let (e2, e3) = position_error(&out[k], &cr.truth[k]);
    assert!(e2 < 0.2 && e3 < 0.2, "end error {e2} / {e3} m");
}
