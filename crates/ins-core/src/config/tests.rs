//! Tests of the configuration.

use super::*;

#[test]
fn default_roundtrips_through_toml() {
    let cfg = Config::default();
    let text = cfg.to_toml();
    let back = Config::from_toml(&text).unwrap();
    assert_eq!(cfg, back);
    assert!(text.contains("acc_limit_g = 0.01"));
}

#[test]
fn partial_file_keeps_defaults() {
    let cfg = Config::from_toml("mode = \"uog\"\n[detector]\nprofile = \"foot\"\n").unwrap();
    assert_eq!(cfg.mode, Mode::Uog);
    assert_eq!(cfg.detector.profile, Profile::Foot);
    assert_eq!(cfg.detector.handheld.gyro_limit_dps, 2.0);
}

#[test]
fn unknown_field_is_named() {
    let err = Config::from_toml("[detector]\nacc_limt = 0.1\n").unwrap_err().to_string();
    assert!(err.contains("acc_limt"), "{err}");
}

#[test]
fn invalid_values_are_named() {
    let err = Config::from_toml("[calibration]\nfield_gate = 2.0\n").unwrap_err().to_string();
    assert!(err.contains("calibration.field_gate"), "{err}");
    let err = Config::from_toml("[alignment]\nbody = \"PXPYNZ\"\n").unwrap_err().to_string();
    assert!(err.contains("alignment.body"), "{err}");
    let err = Config::from_toml("[calibration]\nacc_min = [-1.0, -1.0, -1.0]\n").unwrap_err().to_string();
    assert!(err.contains("acc_min"), "{err}");
    let err = Config::from_toml("[calibration]\nmag_offset = [1.0, 2.0, 3.0]\n").unwrap_err().to_string();
    assert!(err.contains("mag_offset/mag_matrix"), "{err}");
    let singular = "[calibration]\nacc_offset = [0.0, 0.0, 0.0]\nacc_matrix = [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]\n";
    assert!(Config::from_toml(singular).unwrap_err().to_string().contains("invertible"));
    let ok = "[calibration]\nmag_offset = [1.0, 2.0, 3.0]\nmag_matrix = [[1.0, 0.1, 0.0], [0.1, 1.0, 0.0], [0.0, 0.0, 1.0]]\n";
    assert!(Config::from_toml(ok).unwrap().calibration.mag_matrix.is_some());
    let err = Config::from_toml("[alignment]\nbody = \"PXPX\"\n").unwrap_err().to_string();
    assert!(err.contains("PXPX"), "{err}");
    let err = Config::from_toml("[detector]\nfallback_min_still_s = -0.01\n").unwrap_err().to_string();
    assert!(err.contains("detector.fallback_min_still_s"), "{err}");
    let err = Config::from_toml("[detector]\nrun_swing_statistic = 1e5\n").unwrap_err().to_string();
    assert!(err.contains("detector.run_swing_statistic"), "{err}");
    for key in [
        "run_impact_g",
        "run_hold_s",
        "run_stance_statistic",
        "run_still_gyro_dps",
        "run_contact_s",
        "run_replay_acc_g",
        "run_impact_swing_dps",
        "run_impact_swing_s",
    ] {
        let err = Config::from_toml(&format!("[detector]\n{key} = -1.0\n")).unwrap_err().to_string();
        assert!(err.contains(&format!("detector.{key}")), "{err}");
    }
}

#[test]
fn get_set_reset_by_dotted_key() {
    let mut cfg = Config::default();
    assert_eq!(cfg.get("mode"), Some(toml::Value::from("eskf")));
    assert_eq!(cfg.get("detector.foot.still_limit"), Some(toml::Value::from(4)));
    assert_eq!(cfg.get("calibration.acc_min"), None);
    assert_eq!(cfg.get("bogus"), None);
    assert!(cfg.get("").is_some_and(|v| v.is_table()));
    cfg.set("mode", "uog".into()).unwrap();
    cfg.set("calibration.acc_min", toml::Value::try_from([-1.0, -1.0, -1.0]).unwrap()).unwrap_err();
    assert_eq!(cfg.calibration.acc_min, None, "an invalid set leaves the configuration unchanged");
    let mut t = toml::Table::new();
    t.insert("acc_min".into(), toml::Value::try_from([-1.0, -1.0, -1.0]).unwrap());
    t.insert("acc_max".into(), toml::Value::try_from([1.0, 1.0, 1.0]).unwrap());
    cfg.set("calibration", t.into()).unwrap();
    assert_eq!(cfg.calibration.acc_max, Some([1.0; 3]));
    assert_eq!(cfg.calibration.startup_s, 2.0, "a table merges");
    cfg.set("detector.foot.acc_limit_g", 1.into()).unwrap();
    assert_eq!(cfg.detector.foot.acc_limit_g, 1.0);
    let e = cfg.set("detector.lookahead", "x".into()).unwrap_err().to_string();
    assert!(e.starts_with("configuration key `detector.lookahead`"), "{e}");
    let e = cfg.set("detector.foot.bogus", 1.into()).unwrap_err().to_string();
    assert!(e.contains("bogus"), "{e}");
    let e = cfg.set("mode.x", 1.into()).unwrap_err().to_string();
    assert!(e.contains("`mode` is not a section"), "{e}");
    let e = cfg.set("detector.lookahead", 5000.into()).unwrap_err().to_string();
    assert!(e.contains("detector.lookahead"), "{e}");
    cfg.reset("calibration.acc_min").unwrap_err();
    cfg.reset("calibration").unwrap();
    assert_eq!(cfg.calibration, CalibrationConfig::default());
    cfg.reset("mode").unwrap();
    assert_eq!(cfg.mode, Mode::Eskf);
    assert!(cfg.set("", 1.into()).is_err());
}

#[test]
fn retired_keys_say_what_became_of_them() {
    let err = Config::from_toml("[detector]\nstance_min_ratio = 1.25\n").unwrap_err().to_string();
    assert!(err.contains("`detector.stance_min_ratio` is no longer a setting"), "{err}");
    let err = Config::from_toml("[eskf.filter]\nzupt_roll_lever_m = 0.1\n").unwrap_err().to_string();
    assert!(err.contains("eskf.filter.zupt_roll_lever_m"), "{err}");
    let err = Config::from_toml("[eskf]\nfilter = { heading_bias_turn_deg = 1.0 }\n").unwrap_err();
    assert!(matches!(err, ConfigError::Retired { .. }), "{err}");
    let mut cfg = Config::default();
    let err = cfg.set("calibration.startup_tilt", "end".into()).unwrap_err().to_string();
    assert!(err.contains("`calibration.startup_tilt` is no longer a setting"), "{err}");
    let mut t = toml::Table::new();
    t.insert("or_sillystatus".into(), true.into());
    let err = cfg.set("detector", t.into()).unwrap_err().to_string();
    assert!(err.contains("detector.or_sillystatus"), "{err}");
    // a key of the same name elsewhere is not retired
    assert!(cfg.set("detector.lookahead", 4.into()).is_ok());
    assert!(Config::from_toml("[detector]\nlookahead = 4\n").is_ok());
    let err = Config::from_toml("[detector]\nrun_impact_g = 0.0\n").unwrap_err().to_string();
    assert!(err.contains("`detector.run_impact_g` is no longer a setting: it is fixed at 7.0"), "{err}");
    let err = Config::from_toml("[filters.mag_kf.kf]\nq = 1.0\n").unwrap_err().to_string();
    assert!(err.contains("filters.mag_kf.kf.q"), "{err}");
    // every retired or fixed key really is gone
    for (key, _) in RETIRED_KEYS.iter().chain(FIXED_KEYS) {
        assert!(Config::default().get(key).is_none(), "{key} is still a key");
    }
}

#[test]
fn mode_names_roundtrip() {
    for m in Mode::ALL {
        assert_eq!(m.name().parse::<Mode>().unwrap(), m);
    }
    assert!("bogus".parse::<Mode>().is_err());
}

#[test]
fn smoother_settings_are_checked_and_off_by_default() {
    let c = Config::default();
    assert!(!c.eskf.smoother.enabled);
    let ok = Config::from_toml("[eskf.smoother]\nenabled = true\n").unwrap();
    assert!(ok.eskf.smoother.enabled);
    // the fixed values are still checked where Rust code sets them
    let mut bad = Config::default();
    bad.eskf.smoother.still_samples = 0;
    assert!(bad.validate().unwrap_err().to_string().contains("eskf.smoother.still_samples"));
    bad.eskf.smoother.still_samples = 1;
    bad.eskf.smoother.max_samples = 1;
    assert!(bad.validate().unwrap_err().to_string().contains("eskf.smoother.max_samples"));
}

#[test]
fn fixed_values_keep_their_range_checks() {
    let mut c = Config::default();
    c.eskf.filter.heading_bias_tau_s = 0.0;
    assert!(c.validate().unwrap_err().to_string().contains("eskf.filter.heading_bias_tau_s"));
    let mut c = Config::default();
    c.eskf.filter.heading_bias_sigma = -0.1;
    assert!(c.validate().unwrap_err().to_string().contains("eskf.filter.heading_bias_sigma"));
    let mut c = Config::default();
    c.eskf.filter.heading_sigma = 0.0;
    c.eskf.filter.heading_bias_sigma = 0.0;
    assert!(c.validate().unwrap_err().to_string().contains("eskf.filter.heading_sigma"));
    let mut c = Config::default();
    c.eskf.slow_gait_window_s = -1.0;
    assert!(c.validate().unwrap_err().to_string().contains("eskf.slow_gait_window_s"));
    let err = Config::from_toml("[eskf.filter]\nheading_sigma = nan\n").unwrap_err().to_string();
    assert!(err.contains("eskf.filter.heading_sigma"), "{err}");
}

#[test]
fn every_section_checks_its_ranges() {
    for (toml, field) in [
        ("[detector.classical]\nwindow = 1000000000\n", "detector.classical.window"),
        ("[detector.classical]\nwindow = 0\n", "detector.classical.window"),
        ("[detector.handheld]\nstill_limit = 4000000000\n", "detector.handheld.still_limit"),
        ("[detector.foot]\nacc_limit_g = 0.0\n", "detector.foot.acc_limit_g"),
        ("[detector.adaptive]\nfactor = 0.0\n", "detector.adaptive.factor"),
        ("[eskf.filter]\nacc_noise = nan\n", "eskf.filter.acc_noise"),
        ("[eskf.filter]\nacc_noise = 0.0\n", "eskf.filter.acc_noise"),
        ("[eskf.filter]\ngyr_noise = -1.0\n", "eskf.filter.gyr_noise"),
        ("[eskf.filter]\nzupt_sigma = inf\n", "eskf.filter.zupt_sigma"),
        ("[eskf.filter]\nzupt_sigma = 0.0\n", "eskf.filter.zupt_sigma"),
        ("[eskf.filter]\nzaru_sigma = -0.1\n", "eskf.filter.zaru_sigma"),
        ("[eskf.filter]\nacc_bias_walk = nan\n", "eskf.filter.acc_bias_walk"),
        ("[eskf.filter]\ninit_gyr_bias_sigma = inf\n", "eskf.filter.init_gyr_bias_sigma"),
        ("[eskf]\nstartup_s = nan\n", "eskf.startup_s"),
        ("[ann.kf]\np0 = 1.0\nq = 0.0\nr = 2.0\n", "ann.kf.q"),
        ("[filters.gyro_lowpass]\nalpha_still = 1.0\n", "filters.gyro_lowpass.alpha_still"),
        ("[units]\ndefault_rate_hz = 1e12\n", "units.default_rate_hz"),
        ("[units]\nacc_g_per_lsb = 0.0\n", "units.acc_g_per_lsb"),
        ("[strapdown]\ngravity_mps2 = 1e308\n", "strapdown.gravity_mps2"),
        ("[calibration]\nstartup_s = 1e9\n", "calibration.startup_s"),
        ("[calibration]\nlocal_field_ut = 1e308\n", "calibration.local_field_ut"),
        (
            "[calibration]\nacc_offset = [1e308, 0.0, 0.0]\nacc_matrix = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n",
            "calibration.acc_offset",
        ),
        (
            "[calibration]\nmag_offset = [0.0, 0.0, 0.0]\nmag_matrix = [[1e308, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n",
            "calibration.mag_matrix",
        ),
        ("[calibration]\nacc_min = [-1e308, -1.0, -1.0]\nacc_max = [1.0, 1.0, 1.0]\n", "calibration.acc_min"),
    ] {
        let err = Config::from_toml(toml).expect_err(toml).to_string();
        assert!(err.contains(&format!("`{field}`")), "{toml}: {err}");
    }
}

#[test]
fn partial_nested_tables_keep_the_defaults_of_their_place() {
    let cfg = Config::from_toml("[detector.handheld]\nstill_limit = 8\n").unwrap();
    let d = DetectorConfig::default();
    assert_eq!(cfg.detector.handheld, SillyThresholds { still_limit: 8, ..d.handheld });
    let cfg = Config::from_toml("[detector.foot]\ngyro_limit_dps = 30.0\n").unwrap();
    assert_eq!(cfg.detector.foot, SillyThresholds { gyro_limit_dps: 30.0, ..d.foot });
    assert_eq!(cfg.detector.handheld, d.handheld);
    let cfg = Config::from_toml("[filters.gyro_lowpass]\nalpha_still = 0.5\n[ann.kf]\nr = 3.0\n").unwrap();
    assert_eq!(cfg.filters.gyro_lowpass.alpha_still, 0.5);
    assert_eq!(cfg.filters.gyro_lowpass.alpha_moving, 0.0);
    assert_eq!(cfg.ann.kf, KalmanConstants { r: 3.0, ..AnnConfig::default().kf });
    let cfg = Config::from_toml("[filters.acc_kf]\nenabled = true\n").unwrap();
    assert!(cfg.filters.acc_kf.enabled);
    assert_eq!(cfg.filters.acc_kf.kf, FilterConfig::default().acc_kf.kf);
    // unknown fields are still named, in partial tables too
    let err = Config::from_toml("[detector.handheld]\nstill_limt = 8\n").unwrap_err().to_string();
    assert!(err.contains("still_limt"), "{err}");
    let err = Config::from_toml("[detector.handheld]\nstill_limit = 0\n").unwrap_err().to_string();
    assert!(err.contains("detector.handheld.still_limit"), "{err}");
}
