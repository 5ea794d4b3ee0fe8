//! Everything that makes a controller of a model file, in one serde type: the mode (DNN0
//! frozen or learning online), the learner's settings ([`LearnerConfig`], flattened), the
//! fuzzy scales and what the nets see beyond the training range ([`BeyondRange`]). `dnnctl evaluate`'s learner flags, the C ABI's JSON
//! buffer and the Python module's keyword arguments all become a [`Settings`], so each
//! option is defined once, here and in [`crate::config`].
//!
//! JSON form (every key optional; a key this build does not know is refused, by name):
//! ```json
//! { "mode": "online", "alpha": 0.1, "learning_rate": 0.0003, "leak": 0.0003,
//!   "weight_bound": 10.0, "rule": { "rule": "gradient", "steps": 1 }, "normalize": false,
//!   "bounding": { "kind": "sigma" }, "bias": { "rate": 0.5, "bound": 0.8 },
//!   "scales": null, "beyond_range": "linear" }
//! ```
//! `weight_bound` may be `"inf"` or `null` (no bound; JSON has no infinity).
//!
//! `"learner"` (`"paper"`, the default, or `"ff"`) is `evaluate --learner`: which learner's
//! defaults the other keys start from. With `"ff"` they are [`LearnerConfig::beyond_paper`]'s
//! (the feed-forward and the adaptive bias on), and the fields of `feedforward` and `bias`
//! not given keep that learner's defaults, as `--ff-*` and `--bias-*` do;
//! `"feedforward": {"acceleration_rate", "velocity_rate", "preview_s", "leak",
//! "weight_bound", "drag_bound", "velocity_still_m_s", "velocity_small_m",
//! "acceleration_window_s"}` is `--ff-acceleration-rate`, `--ff-velocity-rate`,
//! `--ff-preview`, `--ff-leak`, `--ff-weight-bound`, `--ff-drag-bound`,
//! `--ff-velocity-still-m-s`, `--ff-velocity-small-m` and `--ff-acceleration-window-s`
//! (`null`: none), and is refused with the paper's learner, as the CLI
//! refuses those options.
//!
//! [`axis_setups`] reads a model file's per-axis control facts (sign, command limit, fuzzy
//! scales, training ranges) and [`Settings::apply`] puts the settings' scales and
//! [`BeyondRange`] on them.

use std::fmt;
use std::path::Path;

use dnnctl_nn::model::ModelFile;
use dnnctl_nn::net::Net;
use serde::{Deserialize, Serialize};

use crate::config::{LearnerConfig, LearnerConfigError};
use crate::learner::AxisSetup;
use crate::zcommand::ZCommand;

/// The axes of a model file, in the controller's order (x -> pitch, y -> roll, z -> vertical
/// velocity).
pub const AXES: [&str; 3] = ["x", "y", "z"];

/// Largest fuzzy scale accepted, m or m/s.
pub const MAX_SCALE: f64 = 100.0;

/// DNN0 frozen, or learning online from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Frozen,
    Online,
}

/// `"learner"` of the settings JSON, `evaluate --learner`: whose defaults the other keys
/// start from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Learner {
    /// The paper's Algorithm 2 ([`LearnerConfig::default`]).
    Paper,
    /// The learner beyond the paper ([`LearnerConfig::beyond_paper`]): it reads the
    /// reference ahead of each step.
    Ff,
}

impl Learner {
    /// The settings of this learner when no other key is given.
    pub fn defaults(self) -> Settings {
        Settings {
            learner: match self {
                Learner::Paper => LearnerConfig::default(),
                Learner::Ff => LearnerConfig::beyond_paper(),
            },
            ..Settings::default()
        }
    }
}

/// The keys whose objects, given, are merged field by field into the learner's defaults
/// (as `--ff-*` and `--bias-*` each replace one field).
const MERGED_KEYS: [&str; 2] = ["feedforward", "bias"];

/// How a controller is made from a model file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub mode: Mode,
    #[serde(flatten)]
    pub learner: LearnerConfig,
    /// Fuzzy scales `[E m, Ed m/s]` for every axis, each in (0, 100]; `None`: the model
    /// file's.
    pub scales: Option<[f64; 2]>,
    /// What the nets (DNN0's and the online one's) are given when an error or error rate
    /// leaves the training data's range (stored in the model).
    pub beyond_range: BeyondRange,
    /// The rate the caller steps the controller at, Hz (the C library's and the Python
    /// module's `control_rate_hz`), in (0, 1000]: a controller is not made when it is not the
    /// rate the model was trained at ([`dnnctl_nn::rate`]). `None`: not declared (the caller
    /// steps it at the model's rate, [`crate::NetController::control_rate`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control_rate_hz: Option<f64>,
    /// The z command of the caller's vehicle (`"vertical_velocity"` or `"thrust"`): a
    /// controller is not made when the model's z net commands the other
    /// ([`crate::zcommand`]). `None`: not declared.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub z_command: Option<ZCommand>,
}

/// What a net is given when its input leaves the training data's range. The fuzzy
/// correction sees the true error whichever is chosen.
///
/// Why not the paper's (`Extrapolate`): beyond the range a tanh net's output is whatever
/// its saturating units happen to do there, which differs from one pretraining seed to the
/// next (on the fast circle one DNN0 of ten flew 44 % worse than the PID it mimics), and the
/// online rule cannot always repair it in time. `Clamp` removes the arbitrary part but also
/// the command's growth with the error (DNN0 too weak: 1.1-2.4 m on the fast circle).
/// `Linear` keeps the slope the net learnt at the edge of the range, which for a net
/// mimicking a PID is the PID's gain: ten DNN0s of ten, and the online DNN on each, beat
/// the PID on all three test trajectories (`docs/experiments.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BeyondRange {
    /// The input as it is: the net extrapolates (the paper).
    Extrapolate,
    /// Clamped to the range: the net's output at the edge (`f(c)`).
    Clamp,
    /// Clamped, and the excess added with the net's slope at the edge
    /// (`f(c) + f'(c) (x - c)`); the online update moves `f(c)`. The default.
    Linear,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            mode: Mode::Online,
            learner: LearnerConfig::default(),
            scales: None,
            beyond_range: BeyondRange::Linear,
            control_rate_hz: None,
            z_command: None,
        }
    }
}

/// Why settings or a model could not make a controller.
#[derive(Debug)]
pub enum SettingsError {
    /// The settings text is not JSON of the settings' shape.
    Json(String),
    /// A key no setting has.
    UnknownKey { key: String, known: Vec<String> },
    /// A learner setting out of its range.
    Learner(LearnerConfigError),
    /// A fuzzy scale not in (0, 100].
    Scale(f64),
    /// The model file could not be read or is not a DNN0 model of this format version.
    Model(dnnctl_nn::error::NnError),
    /// The model has no net for an axis.
    MissingAxis {
        path: String,
        axis: &'static str,
        found: Vec<String>,
    },
    /// An axis's control facts are unusable.
    Control {
        path: String,
        axis: &'static str,
        message: String,
    },
    /// `control_rate_hz` not a rate in (0, 1000] Hz.
    RateRange(f64),
    /// `control_rate_hz` is not the rate the model was trained at.
    Rate(dnnctl_nn::rate::RateMismatch),
    /// `z_command` is not what the model's z net commands.
    ZCommand(crate::zcommand::ZCommandMismatch),
}

impl fmt::Display for SettingsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettingsError::Json(m) => write!(f, "settings: {m}"),
            SettingsError::UnknownKey { key, known } => write!(
                f,
                "settings: unknown key {key:?} (the keys are: {})",
                known.join(", ")
            ),
            SettingsError::Learner(e) => write!(
                f,
                "settings: {} {} is out of range (evaluate's --{}): it must be {}",
                json_key(e.setting()),
                e.value(),
                e.setting().replace('_', "-"),
                e.valid_range()
            ),
            SettingsError::Scale(v) => write!(
                f,
                "settings: scales {v} is out of range: each must be in (0, {MAX_SCALE}] (m, m/s)"
            ),
            SettingsError::Model(e) => write!(f, "{e}"),
            SettingsError::MissingAxis { path, axis, found } => write!(
                f,
                "{path}: the model has no net for axis {axis} (it has: {})",
                found.join(", ")
            ),
            SettingsError::Control {
                path,
                axis,
                message,
            } => write!(f, "{path}: axis {axis}: {message}"),
            SettingsError::RateRange(v) => write!(
                f,
                "settings: control_rate_hz {v} is out of range: expected a rate in (0, {}] Hz",
                dnnctl_nn::rate::MAX_CONTROL_RATE_HZ
            ),
            SettingsError::Rate(e) => write!(f, "settings: control_rate_hz: {e}"),
            SettingsError::ZCommand(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SettingsError {}

impl From<LearnerConfigError> for SettingsError {
    fn from(e: LearnerConfigError) -> Self {
        SettingsError::Learner(e)
    }
}

impl Settings {
    /// Settings from JSON text: missing keys take their defaults, unknown keys are refused,
    /// and the result is [`Settings::validate`]d.
    pub fn from_json(text: &str) -> Result<Settings, SettingsError> {
        // A key given twice would be read as its last value without a word.
        serde_json::from_str::<NoDuplicateKeys>(text)
            .map_err(|e| SettingsError::Json(e.to_string()))?;
        let mut value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| SettingsError::Json(e.to_string()))?;
        let Some(map) = value.as_object_mut() else {
            return Err(SettingsError::Json(
                "expected a JSON object of settings".into(),
            ));
        };
        let known = Settings::keys();
        if let Some(key) = map.keys().find(|k| !known.contains(k)) {
            return Err(SettingsError::UnknownKey {
                key: key.clone(),
                known,
            });
        }
        let learner = match map.remove("learner") {
            None => Learner::Paper,
            Some(v) => serde_json::from_value(v)
                .map_err(|e| SettingsError::Json(format!("learner: {e} (\"paper\" or \"ff\")")))?,
        };
        check_feedforward(learner, map.get("feedforward"))?;
        if let Some(v) = map.get("z_command") {
            serde_json::from_value::<Option<ZCommand>>(v.clone()).map_err(|e| {
                SettingsError::Json(format!(
                    "z_command: {e} (\"vertical_velocity\" or \"thrust\", the vehicle's)"
                ))
            })?;
        }
        // JSON has no infinity: serde_json writes it as null, and "inf" is accepted too.
        let unbounded = match map.get("weight_bound") {
            Some(serde_json::Value::Null) => true,
            Some(serde_json::Value::String(s)) => s == "inf",
            _ => false,
        };
        if unbounded {
            map.remove("weight_bound");
        }
        let merged = merge_into_defaults(learner.defaults(), map)?;
        let mut settings: Settings =
            serde_json::from_value(merged).map_err(|e| SettingsError::Json(e.to_string()))?;
        if unbounded {
            settings.learner.weight_bound = f64::INFINITY;
        }
        settings.validate()?;
        Ok(settings)
    }

    /// The preview of the feed-forward learner, s: how far ahead of each step the caller
    /// reads the reference ([`crate::controller::ReferenceAhead`]); `None` for a learner that
    /// reads no reference.
    pub fn preview_s(&self) -> Option<f64> {
        self.learner.feedforward.map(|ff| ff.preview_s)
    }

    /// The window the acceleration ahead is the mean over, s (see
    /// [`crate::FeedForwardConfig::acceleration_window_s`]): `None` without the feed-forward
    /// or when the acceleration is sampled.
    pub fn acceleration_window_s(&self) -> Option<f64> {
        self.learner
            .feedforward
            .and_then(|ff| ff.acceleration_window_s)
    }

    /// The JSON keys of the settings, in order.
    pub fn keys() -> Vec<String> {
        let mut keys = vec!["learner".to_string()];
        if let Ok(serde_json::Value::Object(map)) = serde_json::to_value(Settings::default()) {
            keys.extend(map.keys().cloned());
        }
        keys.push("control_rate_hz".to_string());
        keys.push("z_command".to_string());
        keys
    }

    /// Checks every setting ([`LearnerConfig::validate`] and the scales).
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.learner.validate()?;
        if let Some(scales) = self.scales {
            if let Some(&bad) = scales
                .iter()
                .find(|&&v| !(v.is_finite() && v > 0.0 && v <= MAX_SCALE))
            {
                return Err(SettingsError::Scale(bad));
            }
        }
        if let Some(hz) = self.control_rate_hz {
            if !(hz.is_finite() && hz > 0.0 && hz <= dnnctl_nn::rate::MAX_CONTROL_RATE_HZ) {
                return Err(SettingsError::RateRange(hz));
            }
        }
        Ok(())
    }

    /// Puts the scales and the handling beyond the training range on a model's axis setups.
    pub fn apply(&self, setups: &mut [AxisSetup; 3]) {
        for setup in setups.iter_mut() {
            if let Some([e, ed]) = self.scales {
                setup.error_scale_m = e;
                setup.error_rate_scale_m_s = ed;
            }
            setup.linear_beyond_range = self.beyond_range == BeyondRange::Linear;
            if self.beyond_range == BeyondRange::Extrapolate {
                setup.error_range_m = None;
                setup.error_rate_range_m_s = None;
            }
        }
    }
}

/// The feed-forward is the ff learner's, as the CLI's `--ff-*` options are: refused with the
/// paper's learner, and not removable from the ff learner (that is the paper's).
fn check_feedforward(
    learner: Learner,
    feedforward: Option<&serde_json::Value>,
) -> Result<(), SettingsError> {
    let given = feedforward.is_some_and(|v| !v.is_null());
    match learner {
        Learner::Paper if given => Err(SettingsError::Json(
            "`feedforward` is the ff learner's (evaluate's --ff-* options), and the learner is \
             the paper's: give \"learner\": \"ff\", or leave `feedforward` out"
                .into(),
        )),
        Learner::Ff if feedforward.is_some() && !given => Err(SettingsError::Json(
            "`feedforward`: null with \"learner\": \"ff\": the ff learner has its \
             feed-forward (give an object, or leave the key out); without one it is \
             \"learner\": \"paper\""
                .into(),
        )),
        _ => Ok(()),
    }
}

/// The learner's defaults as JSON with the given keys on top; an object given for one of
/// [`MERGED_KEYS`] replaces only the fields it names when the default has that object.
fn merge_into_defaults(
    defaults: Settings,
    given: &serde_json::Map<String, serde_json::Value>,
) -> Result<serde_json::Value, SettingsError> {
    let mut merged =
        serde_json::to_value(defaults).map_err(|e| SettingsError::Json(e.to_string()))?;
    let Some(out) = merged.as_object_mut() else {
        return Err(SettingsError::Json("the defaults are not an object".into()));
    };
    for (key, value) in given {
        match (out.get_mut(key), value) {
            (Some(serde_json::Value::Object(base)), serde_json::Value::Object(fields))
                if MERGED_KEYS.contains(&key.as_str()) =>
            {
                base.extend(fields.iter().map(|(k, v)| (k.clone(), v.clone())));
            }
            _ => {
                out.insert(key.clone(), value.clone());
            }
        }
    }
    Ok(merged)
}

/// A learner setting's name ([`LearnerConfigError::setting`], the CLI's option with `_`) as
/// the settings JSON spells it.
fn json_key(setting: &str) -> String {
    if let Some(field) = setting.strip_prefix("ff_") {
        let field = if field == "preview" {
            "preview_s"
        } else {
            field
        };
        return format!("feedforward.{field}");
    }
    if let Some(field) = setting.strip_prefix("bias_") {
        return format!("bias.{field}");
    }
    match setting {
        "dead_zone" => "bounding.radius".into(),
        "gradient_steps" => "rule.steps".into(),
        "window" => "rule.window".into(),
        other => other.into(),
    }
}

/// Any JSON value whose objects each name a key at most once (at any depth); deserializing
/// it is the check.
struct NoDuplicateKeys;

impl<'de> Deserialize<'de> for NoDuplicateKeys {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(NoDuplicateKeys)
    }
}

impl<'de> serde::de::Visitor<'de> for NoDuplicateKeys {
    type Value = NoDuplicateKeys;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Self, A::Error> {
        let mut seen = std::collections::BTreeSet::new();
        while let Some(key) = map.next_key::<String>()? {
            if !seen.insert(key.clone()) {
                return Err(serde::de::Error::custom(format!(
                    "the key {key:?} is given twice (which one is meant?)"
                )));
            }
            map.next_value::<NoDuplicateKeys>()?;
        }
        Ok(NoDuplicateKeys)
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self, A::Error> {
        while seq.next_element::<NoDuplicateKeys>()?.is_some() {}
        Ok(NoDuplicateKeys)
    }

    fn visit_bool<E>(self, _: bool) -> Result<Self, E> {
        Ok(NoDuplicateKeys)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Self, E> {
        Ok(NoDuplicateKeys)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Self, E> {
        Ok(NoDuplicateKeys)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Self, E> {
        Ok(NoDuplicateKeys)
    }
    fn visit_str<E>(self, _: &str) -> Result<Self, E> {
        Ok(NoDuplicateKeys)
    }
    fn visit_unit<E>(self) -> Result<Self, E> {
        Ok(NoDuplicateKeys)
    }
}

/// The nets of a model file in axis order with each axis's control facts (the training
/// ranges set, not linear; [`Settings::apply`] sets both from [`Settings::beyond_range`]).
/// `path` is only for messages.
pub fn axis_setups(
    file: &ModelFile,
    path: &Path,
) -> Result<([Net; 3], [AxisSetup; 3]), SettingsError> {
    let shown = path.display().to_string();
    let mut nets = Vec::with_capacity(3);
    let mut setups = Vec::with_capacity(3);
    for axis in AXES {
        let Some(m) = file.axis(axis) else {
            return Err(SettingsError::MissingAxis {
                path: shown,
                axis,
                found: file.axes.iter().map(|a| a.axis.clone()).collect(),
            });
        };
        let c = &m.control;
        let control = |message: String| SettingsError::Control {
            path: shown.clone(),
            axis,
            message,
        };
        for (name, v) in [
            ("command_limit", c.command_limit),
            ("fuzzy_e_scale", c.fuzzy_e_scale),
            ("fuzzy_edot_scale", c.fuzzy_edot_scale),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(control(format!(
                    "{name} must be a positive number, got {v}"
                )));
            }
        }
        if c.sign != 1.0 && c.sign != -1.0 {
            return Err(control(format!(
                "control sign must be 1 or -1, got {}",
                c.sign
            )));
        }
        nets.push(m.to_net(path).map_err(SettingsError::Model)?);
        setups.push(AxisSetup {
            control_sign: c.sign,
            command_limit: c.command_limit,
            error_scale_m: c.fuzzy_e_scale,
            error_rate_scale_m_s: c.fuzzy_edot_scale,
            error_range_m: Some(c.e_range),
            error_rate_range_m_s: Some(c.edot_range),
            linear_beyond_range: false,
        });
    }
    match (nets.try_into(), setups.try_into()) {
        (Ok(nets), Ok(setups)) => Ok((nets, setups)),
        _ => Err(SettingsError::Control {
            path: shown,
            axis: "x",
            message: "expected one net per axis".into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{BiasConfig, Bounding, FeedForwardConfig, UpdateRule};

    #[test]
    fn empty_json_is_the_defaults_and_every_key_round_trips() {
        assert_eq!(Settings::from_json("{}").unwrap(), Settings::default());
        let s = Settings {
            mode: Mode::Frozen,
            learner: LearnerConfig {
                alpha: 0.2,
                rule: UpdateRule::QuasiNewton { window: 5 },
                normalize: true,
                bounding: Bounding::DeadZone { radius: 0.5 },
                bias: Some(BiasConfig {
                    rate: 0.05,
                    bound: 0.8,
                    smoothing_steps: 300.0,
                    axes: crate::BiasAxes::Vertical,
                    tilt_rate: Some(0.02),
                    tilt_still_m_s: Some(0.1),
                }),
                ..LearnerConfig::default()
            },
            scales: Some([0.3, 0.7]),
            beyond_range: BeyondRange::Clamp,
            control_rate_hz: Some(50.0),
            z_command: Some(ZCommand::Thrust),
        };
        let text = serde_json::to_string(&s).unwrap();
        assert_eq!(Settings::from_json(&text).unwrap(), s);
    }

    /// `"learner": "ff"` is `--learner ff`: its defaults, and a field of `feedforward` or
    /// `bias` given replaces that field only, as one `--ff-*` or `--bias-*` option does.
    #[test]
    fn the_ff_learner_takes_its_defaults_and_merges_the_fields_given() {
        let ff = Settings::from_json(r#"{"learner": "ff"}"#).unwrap();
        assert_eq!(ff, Learner::Ff.defaults());
        assert_eq!(ff.learner, LearnerConfig::beyond_paper());
        assert_eq!(ff.preview_s(), Some(0.15));
        assert_eq!(Settings::default().preview_s(), None);
        let text = r#"{"learner": "ff", "mode": "frozen", "feedforward": {"preview_s": 0.2},
                       "bias": {"rate": 0.1}, "leak": 0.001}"#;
        let s = Settings::from_json(text).unwrap();
        let want_ff = FeedForwardConfig {
            preview_s: 0.2,
            ..FeedForwardConfig::default()
        };
        let want_bias = BiasConfig {
            rate: 0.1,
            ..BiasConfig::default()
        };
        assert_eq!(s.mode, Mode::Frozen);
        assert_eq!(s.learner.feedforward, Some(want_ff));
        assert_eq!(s.learner.bias, Some(want_bias));
        assert_eq!(s.learner.leak, 0.001);
        let no_bias = Settings::from_json(r#"{"learner": "ff", "bias": null}"#).unwrap();
        assert_eq!(no_bias.learner.bias, None);
    }

    #[test]
    fn bad_ff_settings_are_refused_by_name() {
        let cases = [
            (r#"{"learner": "fff"}"#, "learner: unknown variant `fff`"),
            (
                r#"{"feedforward": {"preview_s": 0.1}}"#,
                "`feedforward` is the ff learner's",
            ),
            (
                r#"{"learner": "paper", "feedforward": {}}"#,
                "give \"learner\": \"ff\"",
            ),
            (
                r#"{"learner": "ff", "feedforward": null}"#,
                "the ff learner has its feed-forward",
            ),
            (
                r#"{"learner": "ff", "feedforward": {"preview": 0.1}}"#,
                "unknown field `preview`",
            ),
            (
                r#"{"learner": "ff", "feedforward": {"preview_s": 3}}"#,
                "feedforward.preview_s 3 is out of range (evaluate's --ff-preview): it must be 0 to 2 s",
            ),
            (
                r#"{"learner": "ff", "feedforward": {"acceleration_rate": -1}}"#,
                "feedforward.acceleration_rate -1 is out of range",
            ),
            (
                r#"{"learner": "ff", "feedforward": {"weight_bound": 0}}"#,
                "feedforward.weight_bound 0 is out of range",
            ),
            (
                r#"{"learner": "ff", "feedforward": {"leak": 1.5}}"#,
                "feedforward.leak 1.5 is out of range",
            ),
            (
                r#"{"learner": "ff", "feedforward": {"velocity_rate": 11}}"#,
                "feedforward.velocity_rate 11 is out of range",
            ),
            (
                r#"{"learner": "ff", "bias": {"bound": 2}}"#,
                "bias.bound 2 is out of range",
            ),
            (
                r#"{"learner": "ff", "feedforward": {"leak": 0, "leak": 1}}"#,
                "given twice",
            ),
        ];
        for (text, needle) in cases {
            let e = Settings::from_json(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
    }

    #[test]
    fn infinite_bound_is_the_string_inf() {
        for text in [r#"{"weight_bound": "inf"}"#, r#"{"weight_bound": null}"#] {
            let s = Settings::from_json(text).unwrap();
            assert_eq!(s.learner.weight_bound, f64::INFINITY);
        }
    }

    #[test]
    fn bad_settings_are_refused_by_name() {
        let cases = [
            (r#"{"learning_rat": 1}"#, "unknown key \"learning_rat\""),
            (r#"{"leak": 2}"#, "leak 2 is out of range"),
            (r#"{"scales": [0, 1]}"#, "scales 0 is out of range"),
            (r#"{"mode": "fast"}"#, "unknown variant `fast`"),
            (
                r#"{"bias": {"rate": 2, "bound": 1}}"#,
                "bias.rate 2 is out of range (evaluate's --bias-rate)",
            ),
            (r#"{"bias": {"rate": 0.1}}"#, "missing field `bound`"),
            (
                r#"{"bias": {"rate": 0.1, "bound": 1, "smoothing_steps": 0.5}}"#,
                "bias.smoothing_steps 0.5 is out of range",
            ),
            (
                r#"{"bounding": {"kind": "dead_zone", "radius": -1}}"#,
                "bounding.radius -1 is out of range (evaluate's --dead-zone)",
            ),
            (
                r#"{"bounding": {"kind": "projection"}, "weight_bound": "inf"}"#,
                "weight_bound inf is out of range",
            ),
            ("[1]", "expected a JSON object"),
            ("{", "EOF"),
        ];
        for (text, needle) in cases {
            let e = Settings::from_json(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
    }
}
