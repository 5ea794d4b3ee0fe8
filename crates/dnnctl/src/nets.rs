//! Glue between `evaluate`'s learner flags, DNN0's model file and the simulator's controller
//! trait: the flags become the online crate's [`Settings`], and the controller flown is its
//! [`dnnctl_online::NetController`] (the one the C library and the Python module fly).

use std::path::Path;

use anyhow::{Context, Result};
use dnnctl_online::learner::{LearnerConfig, UpdateRule};
use dnnctl_online::{Controllers, Mode, Settings};
use dnnctl_sim::controller::{Controller, Observation};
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
    /// Fuzzy correction size, as a fraction of the axis's command limit (0 to 1).
    #[arg(long, default_value_t = LearnerConfig::default().alpha)]
    pub alpha: f64,
    /// Learning rate of the online update (scaled output units), 0 to 1.
    #[arg(long, default_value_t = LearnerConfig::default().learning_rate)]
    pub learning_rate: f64,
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
    /// Gradient steps per control step, 1 to 100 (the authors' code: up to 10).
    #[arg(long, default_value_t = 1)]
    pub gradient_steps: u32,
    /// Samples in the quasi-Newton window, 1 to 1000.
    #[arg(long, default_value_t = 10)]
    pub window: usize,
    /// Fuzzy scales `E,Ed` (m, m/s): the error and error rate that count as "big" in the rule
    /// base, for every axis; `model` (the default) takes the model file's (`dnnctl pretrain
    /// --fuzzy-e-scale --fuzzy-edot-scale`, default 0.5 m and 1 m/s, chosen by measurement).
    #[arg(long, default_value = "model", value_parser = FuzzyScales::parse)]
    pub scales: FuzzyScales,
    /// Clamp the nets' inputs (DNN0's and the online DNN's) to the ranges of error and error
    /// rate in the training data (stored in the model), so that a net never extrapolates.
    #[arg(long)]
    pub clamp_inputs: bool,
    /// Normalize the gradient step by the largest scaled input squared (no change inside the
    /// training range; smaller steps beyond it).
    #[arg(long)]
    pub normalize: bool,
}

impl LearnerArgs {
    /// Every setting of a controller ([`Settings`], mode online), checked.
    pub fn settings(&self) -> Result<Settings> {
        Ok(Settings {
            mode: Mode::Online,
            learner: self.config()?,
            scales: self.scales.scales,
            clamp_inputs: self.clamp_inputs,
        })
    }

    /// The learner's settings, checked by [`LearnerConfig::validate`] (the error names the
    /// option: every setting is the option of the same name).
    pub fn config(&self) -> Result<LearnerConfig> {
        let config = LearnerConfig {
            alpha: self.alpha,
            learning_rate: self.learning_rate,
            leak: self.leak,
            weight_bound: self.weight_bound,
            normalize: self.normalize,
            rule: match self.update {
                Update::QuasiNewton => UpdateRule::QuasiNewton {
                    window: self.window,
                },
                Update::Gradient => UpdateRule::Gradient {
                    steps: self.gradient_steps,
                },
            },
        };
        // The option not in use is checked too: a bad --window is a mistake with the
        // gradient rule as well.
        let other = LearnerConfig {
            rule: match config.rule {
                UpdateRule::Gradient { .. } => UpdateRule::QuasiNewton {
                    window: self.window,
                },
                UpdateRule::QuasiNewton { .. } => UpdateRule::Gradient {
                    steps: self.gradient_steps,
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
        Ok(config)
    }
}

/// DNN0 as loaded, ready to make frozen and online controllers.
pub struct NetControllers {
    frozen: dnnctl_online::NetController,
    online: dnnctl_online::NetController,
    description: serde_json::Value,
}

impl NetControllers {
    pub fn load(path: &Path, args: &LearnerArgs) -> Result<NetControllers> {
        let settings = args.settings()?;
        let model = crate::model::load_model(path)
            .with_context(|| format!("loading DNN0 from {}", path.display()))?;
        let make = |mode| {
            dnnctl_online::NetController::new(
                model.file.clone(),
                path,
                Settings { mode, ..settings },
            )
            .with_context(|| format!("loading DNN0 from {}", path.display()))
        };
        Ok(NetControllers {
            frozen: make(Mode::Frozen)?,
            online: make(Mode::Online)?,
            description: model.description,
        })
    }

    /// The controller (with its error history), frozen (DNN0) or learning, as made.
    pub fn controller(&self, online: bool) -> dnnctl_online::NetController {
        if online {
            self.online.clone()
        } else {
            self.frozen.clone()
        }
    }

    /// The three axes, frozen (DNN0) or learning.
    pub fn controllers(&self, online: bool) -> Controllers {
        self.controller(online).axes().clone()
    }

    pub fn frozen(&self) -> NetController {
        NetController::new(self.controller(false))
    }

    pub fn online(&self) -> NetController {
        NetController::new(self.controller(true))
    }

    pub fn command_limits(&self) -> [f64; 3] {
        self.online.setups().map(|s| s.command_limit)
    }

    pub fn describe(&self) -> serde_json::Value {
        serde_json::json!({ "model": self.description, "axes": self.online.setups() })
    }
}

/// A net controller for the simulator: the observation's errors in, commands out.
pub struct NetController {
    inner: dnnctl_online::NetController,
}

impl NetController {
    fn new(inner: dnnctl_online::NetController) -> NetController {
        NetController { inner }
    }

    /// The learner's event counts (nan fallback, rollback, saturated) and its final drift.
    pub fn events(&self) -> std::collections::BTreeMap<String, u64> {
        let e = self.inner.events();
        let mut m = std::collections::BTreeMap::new();
        m.insert("nan_fallback".into(), e.nan_fallback);
        m.insert("rollback".into(), e.rollback);
        m.insert("saturated".into(), e.saturated);
        m
    }

    /// The model file of the weights now (DNN0's when frozen).
    pub fn learned_model(&self) -> dnnctl_nn::model::ModelFile {
        self.inner.learned_model()
    }
}

impl Controller for NetController {
    fn command(&mut self, obs: &Observation) -> [f64; 3] {
        self.inner
            .step_errors(&obs.error_m, &obs.error_rate_m_s)
            .commands
    }
}
