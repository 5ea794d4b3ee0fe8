//! The paper's online learning with expert knowledge (Algorithm 2): DNN0 keeps learning in
//! flight from a fuzzy rule base that says, from the error and its rate, whether the command
//! should have been larger or smaller.
//!
//! - [`fuzzy`]: the Mamdani rule base and its closed form (the paper's eq. 9), shown equal;
//! - [`config`]: the learner's settings and their check before a flight;
//! - [`bias`]: an adaptive bias per axis, integral action kept by a bound instead of a
//!   leak, for persistent disturbances;
//! - [`feedforward`]: the learner beyond the paper, a feed-forward term from the reference's
//!   derivatives learnt with the same fuzzy correction as teacher;
//! - [`rules`]: the update rules, one type per family behind one trait (gradient, the
//!   paper's; quasi-Newton, a BFGS variant);
//! - [`learner`]: one axis's learner ([`learner::AxisLearner`]), with the leak, bound and
//!   guards that make it stable by construction, and the frozen DNN0 ([`learner::FrozenAxis`]).
//! - [`Controllers`]: the three axes together;
//! - [`settings`]: everything that makes a controller of a model file, one serde type for the
//!   CLI's flags, the C ABI's JSON and the Python module's keywords;
//! - [`controller`]: the controller a control loop calls every step ([`NetController`]), the
//!   one that `evaluate`, the C library and the Python module fly;
//! - [`zcommand`]: what the z net commands (a vertical velocity or a thrust), checked
//!   against the caller's vehicle when it says.
//!
//! It depends on the net crate only; it knows nothing of the simulator.

pub mod bias;
pub mod config;
pub mod controller;
pub mod feedforward;
pub mod fuzzy;
pub mod learner;
pub mod rules;
pub mod settings;
pub mod zcommand;

pub use bias::BiasAxes;
pub use config::{BiasConfig, Bounding, FeedForwardConfig, LearnerConfig};
pub use controller::NetController;
use learner::{AxisLearner, AxisSetup, Events, FrozenAxis, Inputs, StepInput};
pub use settings::{BeyondRange, Mode, Settings};

/// Three axes (x -> pitch, y -> roll, z -> vertical velocity), learning or frozen.
#[derive(Debug, Clone)]
pub enum Controllers {
    Frozen(Box<[FrozenAxis; 3]>),
    Online(Box<[AxisLearner; 3]>),
}

impl Controllers {
    pub fn frozen(nets: [dnnctl_nn::net::Net; 3], setups: &[AxisSetup; 3]) -> Controllers {
        let [a, b, c] = nets;
        Controllers::Frozen(Box::new([
            FrozenAxis::new(a, &setups[0]),
            FrozenAxis::new(b, &setups[1]),
            FrozenAxis::new(c, &setups[2]),
        ]))
    }

    pub fn online(
        nets: [dnnctl_nn::net::Net; 3],
        setups: &[AxisSetup; 3],
        config: LearnerConfig,
    ) -> Controllers {
        let [a, b, c] = nets;
        // The adaptive bias only on the axes it is configured for, with each axis's rate.
        let on = |axis: usize| LearnerConfig {
            bias: config.bias.and_then(|b| b.for_axis(axis)),
            ..config
        };
        Controllers::Online(Box::new([
            AxisLearner::new(a, setups[0], on(0)),
            AxisLearner::new(b, setups[1], on(1)),
            AxisLearner::new(c, setups[2], on(2)),
        ]))
    }

    /// One control step of the three axes. No allocation.
    pub fn step(&mut self, inputs: &[Inputs; 3]) -> [f64; 3] {
        match self {
            Controllers::Frozen(axes) => [
                axes[0].command(&inputs[0]),
                axes[1].command(&inputs[1]),
                axes[2].command(&inputs[2]),
            ],
            Controllers::Online(axes) => [
                axes[0].step(&inputs[0]),
                axes[1].step(&inputs[1]),
                axes[2].step(&inputs[2]),
            ],
        }
    }

    /// One control step of the three axes with the reference's derivatives (what the
    /// feed-forward learner reads; a frozen net reads only the errors). No allocation.
    pub fn step_with(&mut self, inputs: &[StepInput; 3]) -> [f64; 3] {
        match self {
            Controllers::Frozen(axes) => [
                axes[0].command(&inputs[0].errors),
                axes[1].command(&inputs[1].errors),
                axes[2].command(&inputs[2].errors),
            ],
            Controllers::Online(axes) => [
                axes[0].step_with(&inputs[0]),
                axes[1].step_with(&inputs[1]),
                axes[2].step_with(&inputs[2]),
            ],
        }
    }

    /// The guards' counts, summed over the axes.
    pub fn events(&self) -> Events {
        let sum = |acc: Events, e: &Events| Events {
            nan_fallback: acc.nan_fallback + e.nan_fallback,
            rollback: acc.rollback + e.rollback,
            saturated: acc.saturated + e.saturated,
        };
        match self {
            Controllers::Frozen(axes) => axes
                .iter()
                .fold(Events::default(), |acc, a| sum(acc, &a.events)),
            Controllers::Online(axes) => axes
                .iter()
                .fold(Events::default(), |acc, a| sum(acc, &a.events)),
        }
    }

    /// Each axis's current weights (DNN0's when frozen).
    pub fn params(&self) -> [&[f64]; 3] {
        match self {
            Controllers::Frozen(axes) => [axes[0].params(), axes[1].params(), axes[2].params()],
            Controllers::Online(axes) => [axes[0].params(), axes[1].params(), axes[2].params()],
        }
    }

    /// Each axis's terms learnt beside the net (`None` when frozen or without any).
    pub fn learned_terms(&self) -> [Option<dnnctl_nn::model::LearnedTerms>; 3] {
        match self {
            Controllers::Frozen(_) => [None; 3],
            Controllers::Online(axes) => [0, 1, 2].map(|i| axes[i].learned_terms()),
        }
    }

    /// Starts each learning axis's feed-forward and bias from saved terms (a frozen DNN0
    /// has neither).
    pub fn start_from(&mut self, terms: &[Option<dnnctl_nn::model::LearnedTerms>; 3]) {
        if let Controllers::Online(axes) = self {
            for (axis, t) in axes.iter_mut().zip(terms) {
                if let Some(t) = t {
                    axis.start_from(t);
                }
            }
        }
    }

    /// Largest weight drift from DNN0 over the axes (0 when frozen).
    pub fn drift(&self) -> f64 {
        match self {
            Controllers::Frozen(_) => 0.0,
            Controllers::Online(axes) => axes.iter().map(|a| a.drift()).fold(0.0, f64::max),
        }
    }
}
