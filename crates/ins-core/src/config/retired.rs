//! Keys that were settings once: removed ones and fixed values, and the
//! check that names them.

use super::*;

/// Keys that were settings once, and what became of each: a file (or a
/// [`Config::set`]) that still names one gets [`ConfigError::Retired`]
/// saying so, instead of an unknown-field error. The rules behind the
/// removed ones were opt-in experiments that were never adopted; their
/// measured figures are in docs/notes/.
pub const RETIRED_KEYS: &[(&str, &str)] = &[
    (
        "detector.or_sillystatus",
        "removed with its rule (opt-in, never adopted; docs/notes/2026-12-25-rules.md)",
    ),
    (
        "detector.fallback_extend_stance",
        "removed with its rule (opt-in, never adopted: x-io 0.028 / 0.115 -> 0.041 / 0.184 m; docs/notes/2026-12-25-rules.md)",
    ),
    ("detector.stance_min_ratio", STANCE_MIN),
    ("detector.stance_min_cap_dps", STANCE_MIN),
    ("detector.stance_min_swing_dps", STANCE_MIN),
    ("detector.stance_min_samples", STANCE_MIN),
    ("detector.stance_min_acc_g", STANCE_MIN),
    (
        "eskf.filter.zupt_roll_lever_m",
        "removed with the rolling-stance ZUPT (opt-in, never adopted; docs/notes/2026-12-25-rules.md)",
    ),
    (
        "eskf.filter.heading_bias_turn_deg",
        "removed with the turn rule of the heading error (opt-in, never adopted; docs/notes/2026-12-25-rules.md)",
    ),
    (
        "calibration.startup_tilt",
        "removed: the start-up tilt is the window's mean specific force (the `end` tilt was opt-in, never adopted; docs/notes/2026-12-25-rules.md)",
    ),
    (
        "detector.auto_replay_min_still_s",
        "removed with its rule: any SillyStatus still after the switch ends the pre-walk replay's wait (the rule gained 0.0003 m on one pyshoe trial; docs/notes/2026-12-25-rules.md)",
    ),
];

/// Keys that became fixed values on 2026-12-25 (issue 18: the default's
/// thresholds that a user has no reason to set; each is documented with its
/// value and the figure that set it in docs/configuration.md, "Fixed
/// values"): the fields stay in the structs (with `#[serde(skip)]`), so the
/// engine and its Rust tests read them as before, but a file cannot set them.
pub const FIXED_KEYS: &[(&str, &str)] = &[
    ("calibration.startup_gyro_limit_dps", "10.0"),
    ("calibration.startup_timeout_s", "10.0"),
    ("calibration.soft_min_still_s", "1.0"),
    ("calibration.soft_max_bias_change_dps", "1.0"),
    ("detector.fallback_min_still_s", "0.02"),
    ("detector.run_impact_g", "7.0"),
    ("detector.run_hold_s", "2.0"),
    ("detector.run_stance_statistic", "1e6"),
    ("detector.run_swing_statistic", "3e7"),
    ("detector.run_still_gyro_dps", "50.0"),
    ("detector.run_contact_s", "0.3"),
    ("detector.run_replay_acc_g", "0.3"),
    ("detector.run_impact_swing_dps", "250.0"),
    ("detector.run_impact_swing_s", "0.4"),
    ("detector.auto_replay_s", "10.0"),
    ("detector.auto_replay_lever_m", "0.3"),
    ("detector.auto_replay_run_s", "1.25"),
    ("detector.auto_replay_on_run", "true"),
    ("detector.auto_replay_run_window", "true"),
    ("detector.classical.shoe_sigma_a", "0.01"),
    ("detector.classical.shoe_sigma_w", "0.1 deg/s in rad/s"),
    ("detector.classical.ared_gamma", "0.1"),
    ("detector.classical.amvd_gamma", "0.05"),
    ("detector.classical.mbgtd_gamma", "0.5"),
    ("detector.adaptive.sigma_a", "0.0025"),
    ("detector.adaptive.rise_decades_per_s", "2.0"),
    ("detector.adaptive.hold_s", "0.5"),
    ("filters.acc_kf.kf.p0", "1.0"),
    ("filters.acc_kf.kf.q", "0.5"),
    ("filters.acc_kf.kf.r", "2.0"),
    ("filters.mag_kf.kf.p0", "1.0"),
    ("filters.mag_kf.kf.q", "0.5"),
    ("filters.mag_kf.kf.r", "2.0"),
    ("attitude.singular_limit_deg", "10.0"),
    ("strapdown.gap_periods", "5.0"),
    ("strapdown.recalibrate_after_gap_s", "1.0"),
    ("strapdown.max_speed_foot_mps", "10.0"),
    ("eskf.gyro_lowpass", "sillystatus"),
    ("eskf.slow_gait_speed_mps", "1.0"),
    ("eskf.slow_gait_window_s", "5.0"),
    ("eskf.slow_gait_min_still_s", "0.03"),
    ("eskf.slow_gait_sillystatus_only", "true"),
    ("eskf.still_tilt_max_deg", "35.0"),
    ("eskf.still_tilt_first_s", "0.05"),
    ("eskf.filter.zaru_max_dps", "1.0"),
    ("eskf.filter.zaru_yaw_quiet_s", "1.5"),
    ("eskf.filter.zaru_yaw_quiet_dps", "30.0"),
    ("eskf.filter.heading_bias_sigma", "0.05"),
    ("eskf.filter.heading_bias_tau_s", "60.0"),
    ("eskf.filter.init_tilt_sigma", "0.02"),
    ("eskf.filter.init_heading_sigma", "0.001"),
    ("eskf.filter.force_attitude", "updated"),
    ("eskf.filter.stance_height.sigma_m", "0.01"),
    ("eskf.smoother.still_samples", "1"),
    ("eskf.smoother.max_samples", "4096"),
    ("detector.lookahead_rule", "erode"),
    ("filters.gyro_lowpass.alpha_moving", "0.0"),
    ("detector.auto_foot_gyro_dps", "250.0"),
    ("detector.auto_foot_acc_g", "2.5"),
    ("detector.auto_hand_steps", "20"),
    ("detector.auto_hand_after_s", "5.0"),
    ("pdr.lowpass_hz", "3.0"),
    ("pdr.mean_tau_s", "1.0"),
    ("pdr.peak_min_g", "0.07"),
    ("pdr.min_interval_s", "0.3"),
    ("pdr.max_interval_s", "1.0"),
    ("pdr.confirm_steps", "4"),
    ("pdr.max_speed_mps", "2.5"),
    ("pdr.vertical_tau_s", "0.5"),
    ("pdr.bias_tau_s", "10.0"),
    ("pdr.bias_gate_dps", "10.0"),
];

const STANCE_MIN: &str =
    "removed with the stance-minimum rule (opt-in, never adopted; docs/notes/2026-12-25-rules.md)";

/// The first retired or fixed key ([`RETIRED_KEYS`], [`FIXED_KEYS`]) that
/// `table` (the section at dotted path `prefix`) names.
pub(super) fn check_retired(prefix: &str, table: &toml::Table) -> Result<(), ConfigError> {
    let retired = |key: &str, what: String| Err(ConfigError::Retired { key: key.to_string(), what });
    if let Some((key, what)) = RETIRED_KEYS.iter().find(|(k, _)| names(prefix, table, k)) {
        return retired(key, what.to_string());
    }
    if let Some((key, value)) = FIXED_KEYS.iter().find(|(k, _)| names(prefix, table, k)) {
        return retired(key, format!("it is fixed at {value} (docs/configuration.md, \"Fixed values\")"));
    }
    Ok(())
}

/// Whether `table`, the section at dotted path `prefix`, sets the dotted `key`.
fn names(prefix: &str, table: &toml::Table, key: &str) -> bool {
    let rest = if prefix.is_empty() {
        Some(key)
    } else {
        key.strip_prefix(prefix).and_then(|r| r.strip_prefix('.'))
    };
    let Some(rest) = rest else { return false };
    let (path, leaf) = rest.rsplit_once('.').unwrap_or(("", rest));
    let mut t = table;
    for part in path.split('.').filter(|p| !p.is_empty()) {
        match t.get(part) {
            Some(toml::Value::Table(sub)) => t = sub,
            _ => return false,
        }
    }
    t.contains_key(leaf)
}
