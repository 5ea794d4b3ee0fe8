//! DNN0 ready to fly: the model file loaded and checked by the online crate (three nets in
//! axis order, usable control facts), the frozen and the learning controller made from it
//! with the learner's [`Settings`], and the adapter that flies either in the simulator (the
//! controller flown is [`dnnctl_online::NetController`], the one the C library and the Python
//! module fly).

use std::collections::BTreeMap;
use std::path::Path;

use dnnctl_nn::model::ModelFile;
use dnnctl_online::controller::ReferenceAhead;
use dnnctl_online::{Controllers, Mode, Settings};
use dnnctl_sim::controller::{Controller, Observation};
use dnnctl_sim::trajectory::Trajectory;

use crate::error::{LabError, Result};

/// The model file and what a report shows of it.
struct LoadedModel {
    file: ModelFile,
    description: serde_json::Value,
}

fn load_model(path: &Path) -> Result<LoadedModel> {
    let file = ModelFile::load(path)?;
    dnnctl_online::settings::axis_setups(&file, path)?;
    let description = serde_json::json!({
        "path": path.display().to_string(),
        "format_version": file.format_version,
        "dataset_sha256": file.dataset_sha256,
        "seed": file.seed,
        "hidden": file.axes.iter().map(|a| a.hidden.clone()).collect::<Vec<_>>(),
        "validation_nse": file.axes.iter().map(|a| serde_json::to_value(&a.training).unwrap_or_default()).collect::<Vec<_>>(),
    });
    Ok(LoadedModel { file, description })
}

/// DNN0 as loaded, ready to make frozen and online controllers.
pub struct NetControllers {
    /// The control rate the model was trained at.
    rate: dnnctl_nn::rate::RateOf,
    /// What the z net commands (stated or inferred; `None` without an axis z).
    z_command: Option<dnnctl_nn::zcommand::ZCommandOf>,
    frozen: dnnctl_online::NetController,
    online: dnnctl_online::NetController,
    description: serde_json::Value,
    /// The SHA-256 of the weights and the learner's settings: what a flight depends on.
    identity: String,
}

impl NetControllers {
    /// DNN0 from `path`, with the online learner's `settings` (their mode is set per
    /// controller).
    pub fn load(path: &Path, settings: Settings) -> Result<NetControllers> {
        let loading = |source: LabError| LabError::LoadModel {
            path: path.to_path_buf(),
            source: Box::new(source),
        };
        let model = load_model(path).map_err(loading)?;
        let make = |mode| {
            dnnctl_online::NetController::new(
                model.file.clone(),
                path,
                Settings { mode, ..settings },
            )
            .map_err(|e| loading(e.into()))
        };
        let identity = serde_json::json!({ "model": model.file, "settings": settings });
        Ok(NetControllers {
            rate: model.file.control_rate(),
            z_command: dnnctl_nn::zcommand::of_model(&model.file),
            frozen: make(Mode::Frozen)?,
            online: make(Mode::Online)?,
            description: model.description,
            identity: dnnctl_dataset::sha256_hex(identity.to_string().as_bytes()),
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

    pub fn frozen(&self) -> NetController<'static> {
        NetController::new(self.controller(false), None)
    }

    /// The online DNN flying `trajectory`: the feed-forward learner reads its reference
    /// ahead of each step (a planned trajectory is known in advance).
    pub fn online<'t>(&self, trajectory: &'t dyn Trajectory) -> NetController<'t> {
        let inner = self.controller(true);
        let preview = inner.settings().preview_s().map(|_| trajectory);
        NetController::new(inner, preview)
    }

    /// The control rate the model was trained at (stated, or the paper's when not).
    pub fn control_rate(&self) -> dnnctl_nn::rate::RateOf {
        self.rate
    }

    /// What the z net commands, and how that is known ([`dnnctl_nn::zcommand::of_model`]).
    pub fn z_command(&self) -> Option<dnnctl_nn::zcommand::ZCommandOf> {
        self.z_command
    }

    pub fn command_limits(&self) -> [f64; 3] {
        self.online.setups().map(|s| s.command_limit)
    }

    /// The SHA-256 of DNN0's weights and the learner's settings: two loads with the same
    /// identity fly the same (the file's path does not enter).
    pub fn identity(&self) -> &str {
        &self.identity
    }

    pub fn describe(&self) -> serde_json::Value {
        serde_json::json!({ "model": self.description, "axes": self.online.setups() })
    }
}

/// A net controller for the simulator: the observation's errors in, commands out; with the
/// feed-forward learner also the trajectory it flies, read ahead as its settings say.
pub struct NetController<'t> {
    inner: dnnctl_online::NetController,
    preview: Option<&'t dyn Trajectory>,
}

impl<'t> NetController<'t> {
    fn new(
        inner: dnnctl_online::NetController,
        preview: Option<&'t dyn Trajectory>,
    ) -> NetController<'t> {
        NetController { inner, preview }
    }

    /// The learner's event counts (nan fallback, rollback, saturated).
    pub fn events(&self) -> BTreeMap<String, u64> {
        let e = self.inner.events();
        let mut m = BTreeMap::new();
        m.insert("nan_fallback".into(), e.nan_fallback);
        m.insert("rollback".into(), e.rollback);
        m.insert("saturated".into(), e.saturated);
        m
    }

    /// The model file of the weights now (DNN0's when frozen).
    pub fn learned_model(&self) -> ModelFile {
        self.inner.learned_model()
    }

    /// Largest distance of any weight from DNN0's, over the axes (0 when frozen).
    pub fn drift(&self) -> f64 {
        self.inner.drift()
    }

    /// Each axis's terms learnt beside the net now, the adaptive bias and the feed-forward
    /// weights (`None`: the axis has neither).
    pub fn learned_terms(&mut self) -> [Option<dnnctl_nn::model::LearnedTerms>; 3] {
        self.inner.axes().learned_terms()
    }

    /// The guards' counts, as the learner keeps them.
    pub fn guard_counts(&self) -> dnnctl_online::learner::Events {
        self.inner.events()
    }

    /// The learner's settings (bounds included).
    pub fn settings(&self) -> &Settings {
        self.inner.settings()
    }
}

impl Controller for NetController<'_> {
    fn command(&mut self, obs: &Observation) -> [f64; 3] {
        let Some(trajectory) = self.preview else {
            return self
                .inner
                .step_errors(&obs.error_m, &obs.error_rate_m_s)
                .commands;
        };
        let ahead = ReferenceAhead::read(self.inner.settings(), obs.t_s, |t_s| {
            let sample = trajectory.sample(t_s);
            (sample.velocity_m_s, sample.acceleration_m_s2)
        });
        let heading = ahead.in_heading(obs.estimate.euler_rad[2]);
        self.inner
            .step_errors_ahead(&obs.error_m, &obs.error_rate_m_s, &heading)
            .commands
    }
}
