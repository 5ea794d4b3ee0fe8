//! `evaluate`'s and `seeds`' learner flags: they become the online crate's [`Settings`],
//! checked, with which `dnnctl_lab::NetControllers` makes DNN0's frozen and learning
//! controllers.

use std::path::Path;

use anyhow::Result;
use dnnctl_lab::NetControllers;
use dnnctl_online::learner::{LearnerConfig, UpdateRule};
use dnnctl_online::{
    BeyondRange, BiasAxes, BiasConfig, Bounding, FeedForwardConfig, Mode, Settings,
};
use serde::{Serialize, Serializer};

/// `--update`: the online update rule.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Update {
    // Gradient steps (how many per control step: --gradient-steps). Plain comments, not doc
    // comments: those would turn `evaluate --help` into clap's long format.
    Gradient,
    // Quasi-Newton over a window of samples (--window).
    QuasiNewton,
}

/// `--beyond-range`: [`BeyondRange`] on the command line.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BeyondRangeArg {
    // Plain comments, not doc comments (see Update).
    Linear,
    Clamp,
    Extrapolate,
}

impl From<BeyondRangeArg> for BeyondRange {
    fn from(a: BeyondRangeArg) -> BeyondRange {
        match a {
            BeyondRangeArg::Linear => BeyondRange::Linear,
            BeyondRangeArg::Clamp => BeyondRange::Clamp,
            BeyondRangeArg::Extrapolate => BeyondRange::Extrapolate,
        }
    }
}

/// `--bounding`: how the leak and the bound keep the net's weights near DNN0's.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundingArg {
    // Plain comments, not doc comments (see Update). The leak on every weight's distance
    // from DNN0 (sigma-modification).
    Sigma,
    // The leak on the distance beyond --dead-zone only.
    DeadZone,
    // The leak scaled by the error (e-modification).
    EModification,
    // No rollback at --weight-bound: weights clipped to it (projection).
    Projection,
}

/// `--bias-axes`: [`BiasAxes`] on the command line.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BiasAxesArg {
    // Plain comments, not doc comments (see Update).
    All,
    Vertical,
}

impl From<BiasAxesArg> for BiasAxes {
    fn from(a: BiasAxesArg) -> BiasAxes {
        match a {
            BiasAxesArg::All => BiasAxes::All,
            BiasAxesArg::Vertical => BiasAxes::Vertical,
        }
    }
}

/// `--learner`: which online learner.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Learner {
    // The paper's Algorithm 2 (with this project's guards).
    Paper,
    // The paper's rule plus a feed-forward term from the reference ahead, learnt from the
    // same fuzzy correction (feedback-error learning; the --ff-* options).
    Ff,
}

/// `--scales`: the fuzzy scales `E,Ed`, or `model` for the model file's. Kept with the text
/// given, which the report's settings show.
#[derive(Debug, Clone, PartialEq)]
pub struct FuzzyScales {
    given: String,
    /// `None` for `model`.
    pub scales: Option<[f64; 2]>,
}

impl FuzzyScales {
    /// The value parser of `--scales`.
    pub fn parse(s: &str) -> Result<FuzzyScales, String> {
        if s == "model" {
            return Ok(FuzzyScales {
                given: s.to_string(),
                scales: None,
            });
        }
        let v: Vec<f64> = s
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .unwrap_or_default();
        let ok = |x: f64| x.is_finite() && x > 0.0 && x <= 100.0;
        match v[..] {
            [e, ed] if ok(e) && ok(ed) => Ok(FuzzyScales {
                given: s.to_string(),
                scales: Some([e, ed]),
            }),
            _ => Err(format!(
                "--scales takes two numbers E,Ed each in (0, 100] (m, m/s) or `model`, got {s:?}"
            )),
        }
    }
}

impl Serialize for FuzzyScales {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.given)
    }
}

/// Options of the online learner (`dnnctl evaluate`).
#[derive(clap::Args, Debug, Clone, Serialize)]
pub struct LearnerArgs {
    /// Online learner: paper (Algorithm 2) or ff (beyond the paper: also learns a
    /// feed-forward from the reference's acceleration ahead, the fuzzy correction its teacher).
    /// [default: paper]
    #[arg(long, value_enum)]
    #[serde(serialize_with = "serialize_learner")]
    pub learner: Option<Learner>,
    /// With --learner ff: LMS rate of the reference-acceleration feature's weight, 0 to 10
    /// [default: 0.2].
    #[arg(long)]
    #[serde(serialize_with = "serialize_ff_acceleration_rate")]
    pub ff_acceleration_rate: Option<f64>,
    /// With --learner ff: LMS rate of the reference-velocity feature's weight, 0 to 10
    /// [default: 0.002].
    #[arg(long)]
    #[serde(serialize_with = "serialize_ff_velocity_rate")]
    pub ff_velocity_rate: Option<f64>,
    /// With --learner ff: how far ahead the reference is read for the features, s (0 to 2)
    /// [default: 0.15].
    #[arg(long)]
    #[serde(serialize_with = "serialize_ff_preview")]
    pub ff_preview: Option<f64>,
    /// With --learner ff: leak of the feed-forward weights towards 0 per step, 0 to 1
    /// [default: 0].
    #[arg(long)]
    #[serde(serialize_with = "serialize_ff_leak")]
    pub ff_leak: Option<f64>,
    /// With --learner ff: largest feed-forward weight magnitude (rad per g), > 0 [default:
    /// 2].
    #[arg(long)]
    #[serde(serialize_with = "serialize_ff_weight_bound")]
    pub ff_weight_bound: Option<f64>,
    /// With --learner ff: the velocity weight held to the drag's side, from 0 to this tilt
    /// per m/s (rad s/m), > 0 [default: none, either side within --ff-weight-bound]
    #[arg(long)]
    #[serde(serialize_with = "serialize_ff_drag_bound")]
    pub ff_drag_bound: Option<f64>,
    /// With --learner ff: the velocity weight learns from each step's correction weighted by
    /// `1 / (1 + (edot / S)^2)`, `edot` the error's rate: S in m/s, in (0, 100] [default:
    /// none, no weighting]
    #[arg(long)]
    #[serde(serialize_with = "serialize_ff_velocity_still")]
    pub ff_velocity_still_m_s: Option<f64>,
    /// With --learner ff: the velocity weight learns from each step's correction weighted by
    /// `1 / (1 + (e / S)^2)`, `e` the error: S in m, in (0, 100] [default: 0.04]
    #[arg(long)]
    #[serde(serialize_with = "serialize_ff_velocity_small")]
    pub ff_velocity_small_m: Option<f64>,
    /// With --learner ff: the acceleration feature is the reference's mean acceleration over
    /// this window centred --ff-preview ahead, s, in (0, 2] (a square's corner is then a pulse
    /// the feed-forward learns) [default: 0.6]
    #[arg(long)]
    #[serde(serialize_with = "serialize_ff_acceleration_window")]
    pub ff_acceleration_window_s: Option<f64>,
    /// How the leak and the bound act on the net's weights: sigma (the leak on every weight's
    /// distance from DNN0), dead-zone (the leak on the distance beyond --dead-zone only),
    /// e-modification (the leak scaled by the error over its fuzzy scale, at most 1) or
    /// projection (weights clipped to --weight-bound instead of a rollback) [default: the
    /// learner's: paper sigma, ff see docs/experiments.md]
    #[arg(long, value_enum)]
    pub bounding: Option<BoundingArg>,
    /// With --bounding dead-zone: the distance of a weight from DNN0's that the leak leaves
    /// alone, 0 or more [default: 1]
    #[arg(long)]
    pub dead_zone: Option<f64>,
    /// Adaptive bias per axis: the fraction of the fuzzy correction added to an offset on
    /// the command every step, 0 to 1 (0: no bias) [default: the learner's: paper 0]
    #[arg(long)]
    pub bias_rate: Option<f64>,
    /// Largest adaptive bias, as a fraction of the axis's command limit, in (0, 1]
    /// [default: the learner's]
    #[arg(long)]
    pub bias_bound: Option<f64>,
    /// The adaptive bias integrates the running mean of the correction over this many
    /// control steps, 1 to 10000 (1: the correction itself) [default: the learner's]
    #[arg(long)]
    pub bias_smoothing_steps: Option<f64>,
    /// The axes with the adaptive bias: all, or vertical (z only) [default: the learner's]
    #[arg(long, value_enum)]
    pub bias_axes: Option<BiasAxesArg>,
    /// The adaptive bias's rate on the tilt axes (x, y), 0 to 1 [default: the learner's;
    /// none: --bias-rate]
    #[arg(long)]
    pub bias_tilt_rate: Option<f64>,
    /// On the tilt axes the bias learns from each step's correction weighted by
    /// `1 / (1 + (edot / S)^2)`, `edot` the error's rate: S in m/s, in (0, 100] [default: the
    /// learner's; none: no weighting]
    #[arg(long)]
    pub bias_tilt_still_m_s: Option<f64>,
    /// Fuzzy correction size, as a fraction of the axis's command limit (0 to 1).
    #[arg(long, default_value_t = LearnerConfig::default().alpha)]
    pub alpha: f64,
    /// Learning rate of the online update (scaled output units), 0 to 1 [default: the
    /// learner's, see `learning_rate_help`]
    #[arg(long, help = learning_rate_help())]
    pub learning_rate: Option<f64>,
    /// Leak towards DNN0's weights per step, 0 to 1 (0: none).
    #[arg(long, default_value_t = LearnerConfig::default().leak)]
    pub leak: f64,
    /// Largest distance of a weight from DNN0's before an update is rolled back (> 0; inf: no
    /// bound).
    #[arg(long, default_value_t = LearnerConfig::default().weight_bound)]
    pub weight_bound: f64,
    /// Update rule: gradient (steps per control step from --gradient-steps) or quasi-newton.
    #[arg(long, value_enum, default_value = "gradient")]
    pub update: Update,
    /// With --update gradient: gradient steps per control step, 1 to 100 (the authors' code:
    /// up to 10) [default: 1].
    #[arg(long)]
    #[serde(serialize_with = "serialize_steps")]
    pub gradient_steps: Option<u32>,
    /// With --update quasi-newton: samples in the quasi-Newton window, 1 to 1000 [default:
    /// 10].
    #[arg(long)]
    #[serde(serialize_with = "serialize_window")]
    pub window: Option<usize>,
    /// Fuzzy scales `E,Ed` (m, m/s): the error and error rate that count as "big" in the rule
    /// base, for every axis; `model` (the default) takes the model file's (`dnnctl pretrain
    /// --fuzzy-e-scale --fuzzy-edot-scale`, default 0.5 m and 1 m/s, chosen by measurement).
    #[arg(long, default_value = "model", value_parser = FuzzyScales::parse)]
    pub scales: FuzzyScales,
    /// What the nets (DNN0's and the online DNN's) see when an error or error rate leaves the
    /// training data's range (stored in the model): linear (the default, a departure from
    /// the paper measured in docs/experiments.md: clamped, the excess added with the net's
    /// slope at the edge), clamp (the net's output at the edge) or extrapolate (the paper).
    #[arg(long, value_enum, default_value = "linear")]
    pub beyond_range: BeyondRangeArg,
    /// Normalize the gradient step by the largest scaled input squared (no change inside the
    /// training range; smaller steps beyond it): true (the default, a departure from the paper
    /// measured in docs/experiments.md) or false (the paper's plain step).
    #[arg(long, default_value_t = LearnerConfig::default().normalize, action = clap::ArgAction::Set)]
    pub normalize: bool,
}

/// `--dead-zone` when not given.
const DEFAULT_DEAD_ZONE: f64 = 1.0;

/// `--gradient-steps` when not given.
const DEFAULT_GRADIENT_STEPS: u32 = 1;
/// `--window` when not given.
const DEFAULT_WINDOW: usize = 10;

/// The report's settings show the value in use, given or not.
fn serialize_steps<S: Serializer>(v: &Option<u32>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_u32(v.unwrap_or(DEFAULT_GRADIENT_STEPS))
}

fn serialize_window<S: Serializer>(v: &Option<usize>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_u64(v.unwrap_or(DEFAULT_WINDOW) as u64)
}

fn serialize_learner<S: Serializer>(v: &Option<Learner>, s: S) -> Result<S::Ok, S::Error> {
    v.unwrap_or(Learner::Paper).serialize(s)
}

/// The `serialize_with` of an `--ff-*` option: the value in use, given or the default.
macro_rules! serialize_ff {
    ($name:ident, $field:ident) => {
        fn $name<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
            s.serialize_f64(v.unwrap_or(FeedForwardConfig::default().$field))
        }
    };
}
serialize_ff!(serialize_ff_acceleration_rate, acceleration_rate);
serialize_ff!(serialize_ff_velocity_rate, velocity_rate);
serialize_ff!(serialize_ff_preview, preview_s);
serialize_ff!(serialize_ff_leak, leak);
serialize_ff!(serialize_ff_weight_bound, weight_bound);

/// The `serialize_with` of an optional `--ff-*` option: the value in use, given or the
/// default (null: none).
macro_rules! serialize_ff_option {
    ($name:ident, $field:ident) => {
        fn $name<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
            v.or(FeedForwardConfig::default().$field).serialize(s)
        }
    };
}
serialize_ff_option!(serialize_ff_drag_bound, drag_bound);
serialize_ff_option!(serialize_ff_velocity_still, velocity_still_m_s);
serialize_ff_option!(serialize_ff_velocity_small, velocity_small_m);
serialize_ff_option!(serialize_ff_acceleration_window, acceleration_window_s);

/// `--learning-rate`'s help, its two defaults read from the learners' own configurations.
fn learning_rate_help() -> String {
    format!(
        "Learning rate of the online update (scaled output units), 0 to 1 [default: {:e}; with \
         --learner ff {:e}]",
        LearnerConfig::default().learning_rate,
        LearnerConfig::beyond_paper().learning_rate
    )
}

impl LearnerArgs {
    /// The learner in use: `--learner`, or the paper's.
    pub fn learner(&self) -> Learner {
        self.learner.unwrap_or(Learner::Paper)
    }

    /// The `--ff-*` options given, by flag.
    fn ff_given(&self) -> Vec<String> {
        [
            ("--ff-acceleration-rate", self.ff_acceleration_rate),
            ("--ff-velocity-rate", self.ff_velocity_rate),
            ("--ff-preview", self.ff_preview),
            ("--ff-leak", self.ff_leak),
            ("--ff-weight-bound", self.ff_weight_bound),
            ("--ff-drag-bound", self.ff_drag_bound),
            ("--ff-velocity-still-m-s", self.ff_velocity_still_m_s),
            ("--ff-velocity-small-m", self.ff_velocity_small_m),
            ("--ff-acceleration-window-s", self.ff_acceleration_window_s),
        ]
        .into_iter()
        .filter_map(|(flag, v)| v.map(|v| format!("{flag} {v}")))
        .collect()
    }

    /// [`Self::config`], and a refusal of the options the chosen learner would ignore: an
    /// `--ff-*` option is the feed-forward learner's, and the paper's has none.
    pub fn config_for_one_learner(&self) -> Result<LearnerConfig> {
        let config = self.config()?;
        let given = self.ff_given();
        if self.learner() == Learner::Paper && !given.is_empty() {
            anyhow::bail!(
                "{} {} the feed-forward learner's, and the learner is the paper's (--learner \
                 paper{}): give --learner ff, or leave the --ff-* options out",
                given.join(", "),
                if given.len() == 1 { "is" } else { "are" },
                if self.learner.is_none() {
                    ", the default"
                } else {
                    ""
                }
            );
        }
        Ok(config)
    }

    /// The options as a report's settings show them: each value in use, given or the
    /// learner's default. `bias_*` are null when the learner has no adaptive bias, and
    /// `dead_zone` unless the bounding is dead-zone; the names are the flags' values.
    pub fn options_in_use(&self) -> Result<serde_json::Value> {
        let config = self.config()?;
        let mut options = serde_json::to_value(self)?;
        options["learning_rate"] = serde_json::json!(config.learning_rate);
        let bias = config.bias;
        options["bias_rate"] = serde_json::json!(bias.map(|b| b.rate));
        options["bias_bound"] = serde_json::json!(bias.map(|b| b.bound));
        options["bias_smoothing_steps"] = serde_json::json!(bias.map(|b| b.smoothing_steps));
        options["bias_axes"] = serde_json::json!(bias.map(|b| match b.axes {
            BiasAxes::All => "all",
            BiasAxes::Vertical => "vertical",
        }));
        options["bias_tilt_rate"] = serde_json::json!(bias.and_then(|b| b.tilt_rate));
        options["bias_tilt_still_m_s"] = serde_json::json!(bias.and_then(|b| b.tilt_still_m_s));
        let (bounding, dead_zone) = match config.bounding {
            Bounding::Sigma => ("sigma", None),
            Bounding::DeadZone { radius } => ("dead-zone", Some(radius)),
            Bounding::EModification => ("e-modification", None),
            Bounding::Projection => ("projection", None),
        };
        options["bounding"] = serde_json::json!(bounding);
        options["dead_zone"] = serde_json::json!(dead_zone);
        Ok(options)
    }

    /// DNN0 from `path`, ready to fly with these settings.
    pub fn load(&self, path: &Path) -> Result<NetControllers> {
        let settings = self.settings()?;
        Ok(NetControllers::load(path, settings)?)
    }

    /// Every setting of a controller ([`Settings`], mode online), checked.
    pub fn settings(&self) -> Result<Settings> {
        Ok(Settings {
            mode: Mode::Online,
            learner: self.config()?,
            scales: self.scales.scales,
            beyond_range: self.beyond_range.into(),
            control_rate_hz: None,
            z_command: None,
        })
    }

    /// The learner's settings, checked by [`LearnerConfig::validate`] (the error names the
    /// option: every setting is the option of the same name).
    pub fn config(&self) -> Result<LearnerConfig> {
        let d = FeedForwardConfig::default();
        let ff = FeedForwardConfig {
            acceleration_rate: self.ff_acceleration_rate.unwrap_or(d.acceleration_rate),
            velocity_rate: self.ff_velocity_rate.unwrap_or(d.velocity_rate),
            preview_s: self.ff_preview.unwrap_or(d.preview_s),
            leak: self.ff_leak.unwrap_or(d.leak),
            weight_bound: self.ff_weight_bound.unwrap_or(d.weight_bound),
            drag_bound: self.ff_drag_bound.or(d.drag_bound),
            velocity_still_m_s: self.ff_velocity_still_m_s.or(d.velocity_still_m_s),
            velocity_small_m: self.ff_velocity_small_m.or(d.velocity_small_m),
            acceleration_window_s: self.ff_acceleration_window_s.or(d.acceleration_window_s),
        };
        let defaults = match self.learner() {
            Learner::Paper => LearnerConfig::default(),
            Learner::Ff => LearnerConfig::beyond_paper(),
        };
        let config = LearnerConfig {
            alpha: self.alpha,
            learning_rate: self.learning_rate.unwrap_or(defaults.learning_rate),
            leak: self.leak,
            weight_bound: self.weight_bound,
            normalize: self.normalize,
            bounding: self.bounding(defaults.bounding)?,
            bias: self.bias(defaults.bias),
            feedforward: (self.learner() == Learner::Ff).then_some(ff),
            rule: match self.update {
                Update::QuasiNewton => UpdateRule::QuasiNewton {
                    window: self.window.unwrap_or(DEFAULT_WINDOW),
                },
                Update::Gradient => UpdateRule::Gradient {
                    steps: self.gradient_steps.unwrap_or(DEFAULT_GRADIENT_STEPS),
                },
            },
        };
        // The options not in use are checked too: a bad --window is a mistake with the
        // gradient rule as well, a bad --ff-* one with the paper's learner.
        let other = LearnerConfig {
            feedforward: Some(ff),
            rule: match config.rule {
                UpdateRule::Gradient { .. } => UpdateRule::QuasiNewton {
                    window: self.window.unwrap_or(DEFAULT_WINDOW),
                },
                UpdateRule::QuasiNewton { .. } => UpdateRule::Gradient {
                    steps: self.gradient_steps.unwrap_or(DEFAULT_GRADIENT_STEPS),
                },
            },
            ..config
        };
        for c in [&config, &other] {
            c.validate().map_err(|e| {
                let flag = e.setting().replace('_', "-");
                anyhow::anyhow!("--{flag} {}: must be {}", e.value(), e.valid_range())
            })?;
        }
        // Then: an option of the other rule would be ignored without a word.
        match (self.update, self.window, self.gradient_steps) {
            (Update::Gradient, Some(w), _) => anyhow::bail!(
                "--window {w} is the quasi-Newton rule's: give --update quasi-newton, or leave \
                 --window out (the gradient rule's option is --gradient-steps)"
            ),
            (Update::QuasiNewton, _, Some(n)) => anyhow::bail!(
                "--gradient-steps {n} is the gradient rule's: give --update gradient, or leave \
                 --gradient-steps out (the quasi-Newton rule's option is --window)"
            ),
            _ => {}
        }
        Ok(config)
    }

    /// `--bias-*`, each not given the learner's default (`default`, or
    /// [`BiasConfig::default`]'s bound and smoothing when the learner has no bias); `None`
    /// when the learner has none and no --bias-* is given.
    fn bias(&self, default: Option<BiasConfig>) -> Option<BiasConfig> {
        let d = default.unwrap_or(BiasConfig {
            rate: 0.0,
            ..BiasConfig::default()
        });
        let bias = BiasConfig {
            rate: self.bias_rate.unwrap_or(d.rate),
            bound: self.bias_bound.unwrap_or(d.bound),
            smoothing_steps: self.bias_smoothing_steps.unwrap_or(d.smoothing_steps),
            axes: self.bias_axes.map_or(d.axes, BiasAxes::from),
            tilt_rate: self.bias_tilt_rate.or(d.tilt_rate),
            tilt_still_m_s: self.bias_tilt_still_m_s.or(d.tilt_still_m_s),
        };
        // Any --bias-* given is checked, a NaN rate too.
        let given = self.bias_rate.is_some()
            || self.bias_bound.is_some()
            || self.bias_smoothing_steps.is_some()
            || self.bias_axes.is_some()
            || self.bias_tilt_rate.is_some()
            || self.bias_tilt_still_m_s.is_some();
        (default.is_some() || given).then_some(bias)
    }

    /// `--bounding` and `--dead-zone`, or the learner's default.
    fn bounding(&self, default: Bounding) -> Result<Bounding> {
        let radius = self.dead_zone.unwrap_or(DEFAULT_DEAD_ZONE);
        Ok(match self.bounding {
            None if self.dead_zone.is_some() => {
                anyhow::bail!("--dead-zone {radius} is for --bounding dead-zone; give it too")
            }
            None => default,
            Some(BoundingArg::DeadZone) => Bounding::DeadZone { radius },
            Some(_) if self.dead_zone.is_some() => {
                anyhow::bail!("--dead-zone {radius} is for --bounding dead-zone only")
            }
            Some(BoundingArg::Sigma) => Bounding::Sigma,
            Some(BoundingArg::EModification) => Bounding::EModification,
            Some(BoundingArg::Projection) => Bounding::Projection,
        })
    }
}

#[cfg(test)]
mod tests;
