//! How a long stage tells its caller how far it is, without knowing how that is shown: the
//! command line draws a bar (indicatif), the C library or Python shows nothing. A stage asks
//! its [`Progress`] for a [`Bar`] of so many units (flights, gain pairs, bytes), moves it,
//! and finishes it.

/// A long stage of an experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The PID grid search ([`crate::tune_pid`]); units: gain pairs.
    TunePid,
    /// The feed-forward grid of `PID tuned+FF` ([`crate::preview_pid`]); units: settings.
    TuneFeedForward,
    /// Evaluate's flights; units: flights.
    EvaluateFlights,
    /// The seed study's flights; units: flights.
    SeedFlights,
    /// Identify reading its logs; units: bytes.
    ReadLogs,
}

/// Where the stages of a run report their progress.
pub trait Progress: Sync {
    /// A bar for `stage`, `len` units long.
    fn start(&self, stage: Stage, len: u64) -> Box<dyn Bar + '_>;
}

/// One stage's progress.
pub trait Bar: Sync {
    /// `done` units are done.
    fn set_position(&self, done: u64);
    /// `n` more units are done.
    fn inc(&self, n: u64);
    /// The stage is over.
    fn finish(&self);
}

/// Progress that nobody sees.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {
    fn start(&self, _stage: Stage, _len: u64) -> Box<dyn Bar + '_> {
        Box::new(Silent)
    }
}

impl Bar for Silent {
    fn set_position(&self, _done: u64) {}
    fn inc(&self, _n: u64) {}
    fn finish(&self) {}
}
