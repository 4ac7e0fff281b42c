//! The one typed configuration of the engine, loadable from TOML.
//!
//! `ins-cli config --default` prints [`Config::default`] as TOML; every field can
//! be overridden in a file given with `--config`. Unknown fields are rejected with
//! their name so that a typo never silently falls back to a default.
//!
//! ## Profiles: one default for the thesis device and foot-mounted sensors
//! The thesis' SillyStatus thresholds (0.01 g, 2 °/s, 4 samples) were chosen for a
//! hand-held unit at 86 Hz. A foot-mounted IMU never gets that quiet during a
//! stance: on `xio_long_walk.csv` they find no still sample for 45 s at a stretch,
//! while 0.05 g / 20 °/s find every stance. The detector therefore carries two
//! threshold sets, [`DetectorConfig::handheld`] and [`DetectorConfig::foot`], and
//! with `profile = "auto"` (the default) it starts on the hand-held set and
//! switches, once and for the rest of the run, to the foot set the first time the
//! motion shows foot dynamics: an angular rate above
//! [`DetectorConfig::auto_foot_gyro_dps`] or a specific force above
//! [`DetectorConfig::auto_foot_acc_g`]. A hand held unit rarely turns that fast
//! while walking; a foot swings past it at every step. The decision is causal and
//! works the same live and in replay. The first, gentle strides of many pyshoe
//! walks stay below 250 °/s for 1–3 s; a lower rate does not tell a foot from a
//! hand (the simulated hands of the thesis' cases turn at up to 168 °/s), so the
//! stances missed before the switch are recovered by replaying them once it
//! comes (`auto_replay_s`; docs/navigation.md, "When `auto` switches to the
//! foot limits").

use crate::units::{AxisMap, Units};
use serde::{Deserialize, Serialize};

mod calibration;
mod detector;
mod eskf;
mod retired;
mod section;
mod sensors;

pub use calibration::*;
pub use detector::*;
pub use eskf::*;
use retired::check_retired;
pub use retired::{FIXED_KEYS, RETIRED_KEYS};
pub use section::*;
pub use sensors::*;

/// Error loading a configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The TOML text did not parse or named an unknown field.
    #[error("configuration: {0}")]
    Toml(#[from] toml::de::Error),
    /// A value is out of its valid range.
    #[error("configuration field `{field}`: {reason}")]
    Invalid {
        /// Dotted path of the field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A key that was a setting once ([`RETIRED_KEYS`]): what became of it.
    #[error("configuration key `{key}` is no longer a setting: {what}")]
    Retired {
        /// The dotted key.
        key: String,
        /// What became of it.
        what: String,
    },
    /// A dotted key given to [`Config::set`] or [`Config::reset`] cannot be used.
    #[error("configuration key `{key}`: {reason}")]
    Key {
        /// The key as given.
        key: String,
        /// What is wrong with it or its value.
        reason: String,
    },
}

/// Processing mode: the rows of the thesis' Table 7.1, plus `zupt`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// "Use only gyro": attitude from the calibrated gyroscope only, no state consequence.
    Uog,
    /// SillyStatus: when still, attitude recalculated from the accelerometer only.
    Sillystatus,
    /// ANN: when still, acceleration set to (0,0,1) g and velocity to zero.
    Ann,
    /// ANN&SillyStatus: ANN still → zero velocity; attitude from the accelerometer
    /// only when both the ANN and SillyStatus say still.
    AnnSillystatus,
    /// SillyStatus detector with both consequences (attitude from the accelerometer
    /// and zero velocity when still): the thesis' ANN&SillyStatus consequences with
    /// the detector that needs no model.
    Zupt,
    /// Error-state Kalman filter (`crate::kalman`) with zero-velocity,
    /// zero-angular-rate and magnetometer-heading updates whenever the detector
    /// chosen in `[eskf] detector` says still.
    #[default]
    Eskf,
}

impl Mode {
    /// All modes, in Table 7.1 order.
    pub const ALL: [Mode; 6] =
        [Mode::Uog, Mode::Sillystatus, Mode::Ann, Mode::AnnSillystatus, Mode::Zupt, Mode::Eskf];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Uog => "uog",
            Mode::Sillystatus => "sillystatus",
            Mode::Ann => "ann",
            Mode::AnnSillystatus => "ann-sillystatus",
            Mode::Zupt => "zupt",
            Mode::Eskf => "eskf",
        }
    }

    /// Whether the mode itself needs a network model (for `eskf` it depends on
    /// the detector: see [`Config::needs_model`]).
    pub fn needs_model(self) -> bool {
        matches!(self, Mode::Ann | Mode::AnnSillystatus)
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Mode::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| {
            format!("unknown mode {s:?}; expected one of uog, sillystatus, ann, ann-sillystatus, zupt, eskf")
        })
    }
}

/// Navigation frame of the outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum NavFrame {
    /// East-North-Up (the thesis' choice).
    #[default]
    Enu,
    /// North-East-Down.
    Ned,
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Processing mode (Table 7.1).
    pub mode: Mode,
    /// Where the unit is carried: `auto` (decide from the dynamics), `foot`
    /// (strapdown with zero-velocity updates), `hand` (pedestrian dead
    /// reckoning); see [`crate::mount`] and docs/handheld.md.
    pub mount: crate::mount::Mount,
    /// Output navigation frame.
    pub frame: NavFrame,
    /// Raw-input unit constants.
    pub units: Units,
    /// Body-axis alignment.
    pub alignment: AlignmentConfig,
    /// Calibration.
    pub calibration: CalibrationConfig,
    /// Motion detector.
    pub detector: DetectorConfig,
    /// Network detector.
    pub ann: AnnConfig,
    /// Filters.
    pub filters: FilterConfig,
    /// Attitude.
    pub attitude: AttitudeConfig,
    /// Strapdown.
    pub strapdown: StrapdownConfig,
    /// Error-state Kalman filter of the `eskf` mode.
    pub eskf: EskfModeConfig,
    /// Pedestrian dead reckoning of the hand mount.
    pub pdr: crate::pdr::PdrConfig,
}

impl Config {
    /// Parse TOML text (fields not given keep their defaults, in nested
    /// tables too: `[detector.foot]` with only `still_limit` keeps the foot
    /// profile's limits) and validate.
    pub fn from_toml(text: &str) -> Result<Config, ConfigError> {
        check_retired("", &toml::from_str(text)?)?;
        let cfg: Config = match toml::from_str(text) {
            Ok(cfg) => cfg,
            // a nested table that leaves fields out (`[detector.handheld]`,
            // `[filters.gyro_lowpass]`, `[ann.kf]`): merge the file onto the
            // defaults, so that each field left out keeps the default of
            // its own place; other errors keep the parser's line and column
            Err(e) if e.message().starts_with("missing field") => {
                let user: toml::Table = toml::from_str(text)?;
                let mut root = toml::Value::try_from(Config::default())
                    .map_err(|e| ConfigError::Key { key: String::new(), reason: e.to_string() })?;
                merge_toml(&mut root, toml::Value::Table(user));
                root.try_into()?
            }
            Err(e) => return Err(e.into()),
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// Whether this configuration needs a network model.
    pub fn needs_model(&self) -> bool {
        self.mode.needs_model()
            || (self.mode == Mode::Eskf
                && matches!(
                    self.eskf.detector,
                    EskfDetector::Ann | EskfDetector::AnnSillystatus | EskfDetector::AnnFallback
                ))
    }

    /// Render as TOML.
    pub fn to_toml(&self) -> String {
        // Serialising plain data structs cannot fail.
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// The value at a dotted key (`"mode"`, `"detector.foot.acc_limit_g"`; `""`
    /// for the whole configuration) as TOML. `None` when the key names no field,
    /// or an optional field that is unset (TOML has no null).
    pub fn get(&self, key: &str) -> Option<toml::Value> {
        let mut v = toml::Value::try_from(self).ok()?;
        for part in key.split('.').filter(|p| !p.is_empty()) {
            v = v.as_table_mut()?.remove(part)?;
        }
        Some(v)
    }

    /// Set the field at a dotted key. A table merges into the section it names
    /// (fields it leaves out keep their values). The result is validated; on an
    /// error `self` is unchanged and the error names the key or field.
    ///
    /// ```
    /// let mut cfg = ins_core::Config::default();
    /// cfg.set("detector.profile", "foot".into()).unwrap();
    /// cfg.set("calibration", toml::toml! { startup_s = 3 }.into()).unwrap();
    /// assert_eq!(cfg.calibration.startup_s, 3.0);
    /// assert!(cfg.set("detector.acc_limt", 0.1.into()).unwrap_err().to_string().contains("acc_limt"));
    /// ```
    pub fn set(&mut self, key: &str, value: toml::Value) -> Result<(), ConfigError> {
        self.edit(key, Some(value))
    }

    /// Put the field (or section) at a dotted key back to its default; optional
    /// fields become unset.
    pub fn reset(&mut self, key: &str) -> Result<(), ConfigError> {
        self.edit(key, None)
    }

    fn edit(&mut self, key: &str, value: Option<toml::Value>) -> Result<(), ConfigError> {
        let merge = merge_toml;
        let err = |reason: String| ConfigError::Key { key: key.to_string(), reason };
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(err("empty key part".into()));
        }
        if let Some(v) = &value {
            let prefix = parts[..parts.len() - 1].join(".");
            let mut t = toml::Table::new();
            t.insert(parts[parts.len() - 1].to_string(), v.clone());
            check_retired(&prefix, &t)?;
        }
        let mut root = toml::Value::try_from(&*self).map_err(|e| err(e.to_string()))?;
        let (last, parents) = parts.split_last().ok_or_else(|| err("empty key".into()))?;
        let mut table = &mut root;
        for (i, p) in parents.iter().enumerate() {
            let t = table
                .as_table_mut()
                .ok_or_else(|| err(format!("`{}` is not a section", parts[..i].join("."))))?;
            table = t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        }
        let t =
            table.as_table_mut().ok_or_else(|| err(format!("`{}` is not a section", parents.join("."))))?;
        match value {
            Some(v) => match t.get_mut(*last) {
                Some(slot) => merge(slot, v),
                None => {
                    t.insert(last.to_string(), v);
                }
            },
            None => {
                t.remove(*last);
            }
        }
        let cfg: Config = root.try_into().map_err(|e: toml::de::Error| err(e.message().to_string()))?;
        cfg.validate()?;
        *self = cfg;
        Ok(())
    }

    /// Check every numeric key against its documented range
    /// (docs/configuration.md, "Valid ranges"); the error names the key. Each
    /// section checks its own fields ([`Section`]), and the whole checks the
    /// rules that span sections.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.units.validate(&Section::new("units"))?;
        self.alignment.validate(&Section::new("alignment"))?;
        self.calibration.validate(&Section::new("calibration"))?;
        self.detector.validate(&Section::new("detector"))?;
        self.ann.validate(&Section::new("ann"))?;
        self.filters.validate(&Section::new("filters"))?;
        self.attitude.validate(&Section::new("attitude"))?;
        self.strapdown.validate(&Section::new("strapdown"))?;
        self.eskf.validate(&Section::new("eskf"))?;
        self.pdr.validate(&Section::new("pdr"))?;
        Section::new("eskf").check(
            self.eskf.startup_s <= self.calibration.startup_timeout_s,
            "startup_s",
            "must be in [0, calibration.startup_timeout_s]",
        )
    }
}

/// Merge `value` into `into`: tables field by field (fields `value` leaves
/// out keep theirs), anything else replaced.
fn merge_toml(into: &mut toml::Value, value: toml::Value) {
    match (into, value) {
        (toml::Value::Table(t), toml::Value::Table(v)) => {
            for (k, x) in v {
                match t.get_mut(&k) {
                    Some(slot) => merge_toml(slot, x),
                    None => {
                        t.insert(k, x);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

#[cfg(test)]
mod tests;
