//! Flying one controller on one trajectory, and what a report keeps of the flight: the
//! flights of `evaluate` and of the seed study are made here, the same way, so that their
//! numbers compare. Also the paper's test set as flown, and the PID "tuned to the limit".

use std::collections::BTreeMap;

use dnnctl_nn::model::ModelFile;
use dnnctl_report::Trace;
use dnnctl_sim::controller::Controller;
use dnnctl_sim::paper;
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sim::{simulate, Flight, SimConfig};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Trajectory};
use dnnctl_sim::tune;

use crate::error::{LabError, Result};
use crate::nets::NetControllers;
use crate::parallel::Runner;
use crate::preview_pid::{PreviewPid, Tuned};
use crate::progress::Stage;

/// The report name of the `PID tuned+FF` row (evaluate's and the seed study's).
pub const PID_TUNED_FF: &str = "PID tuned+FF";

/// The controllers of evaluate's report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// The paper's PID, with the given gains.
    Pid,
    /// DNN0, frozen.
    Dnn0,
    /// The online DNN, starting from DNN0.
    Dnn,
    /// The PID with its x/y gains tuned to the limit ([`tune_pid`]); a reference row.
    PidTuned,
    /// The PID with the reference's acceleration as feed-forward; a reference row.
    PidFf,
    /// The PID tuned plus feed-forward of the reference ahead, its gains, preview and window
    /// tuned on the training flights ([`crate::preview_pid`]); a reference row.
    PidTunedFf,
}

impl Column {
    /// Every controller, in column order.
    pub const ALL: [Column; 6] = [
        Column::Pid,
        Column::Dnn0,
        Column::Dnn,
        Column::PidTuned,
        Column::PidFf,
        Column::PidTunedFf,
    ];

    /// Its column name in the report (and in the paper's table, for the first three).
    pub fn name(self) -> &'static str {
        match self {
            Column::Pid => "PID",
            Column::Dnn0 => "DNN0",
            Column::Dnn => "DNN",
            Column::PidTuned => "PID tuned",
            Column::PidFf => "PID+FF",
            Column::PidTunedFf => PID_TUNED_FF,
        }
    }
}

/// A controller to fly, with what it is made from.
#[derive(Clone, Copy)]
pub enum Pilot<'n> {
    /// A PID with these gains.
    Pid(PidGains),
    /// A PID with these gains and the reference's acceleration as feed-forward.
    PidFf(PidGains),
    /// The tuned PID with feed-forward of the reference it flies, sampled ahead.
    PidPreview(Tuned),
    /// DNN0, frozen.
    Frozen(&'n NetControllers),
    /// The online DNN, starting from DNN0.
    Online(&'n NetControllers),
}

/// One flight, with the online learner's event counts and, when asked for, its weights at
/// the end (both only for [`Pilot::Online`]).
pub struct Flown {
    pub flight: Flight,
    pub events: BTreeMap<String, u64>,
    pub learned: Option<ModelFile>,
}

/// Flies `trajectory` with `pilot`; `keep_learned`: also return the online DNN's weights.
pub fn fly(
    config: &SimConfig,
    trajectory: &dyn Trajectory,
    pilot: Pilot<'_>,
    keep_learned: bool,
) -> Result<Flown> {
    let dt = 1.0 / config.control_rate_hz;
    let sim = |controller: &mut dyn Controller| -> Result<Flight> {
        Ok(simulate(config, trajectory, controller, &mut |_| {})?)
    };
    let plain = |flight| Flown {
        flight,
        events: BTreeMap::new(),
        learned: None,
    };
    Ok(match pilot {
        Pilot::Pid(gains) => plain(sim(&mut Pid::new(gains, &config.vehicle, dt))?),
        Pilot::PidFf(gains) => {
            plain(sim(&mut Pid::new(gains, &config.vehicle, dt)
                .with_feedforward(config.vehicle.gravity_m_s2))?)
        }
        Pilot::PidPreview(t) => plain(sim(&mut PreviewPid::new(
            config,
            t.pid,
            t.feedforward,
            trajectory,
        ))?),
        Pilot::Frozen(nets) => plain(sim(&mut nets.frozen())?),
        Pilot::Online(nets) => {
            let mut online = nets.online(trajectory);
            let flight = sim(&mut online)?;
            Flown {
                flight,
                events: online.events(),
                learned: keep_learned.then(|| online.learned_model()),
            }
        }
    })
}

/// The simulator's settings of repetition `rep` (0-based) of `base`: its noise seed is
/// `base`'s plus `rep`.
pub fn repetition(base: &SimConfig, rep: u32) -> SimConfig {
    SimConfig {
        seed: base.seed + rep as u64,
        ..*base
    }
}

/// Which flight a trace is: trajectory, controller, repetition (1-based) and noise seed.
#[derive(Clone, Copy)]
pub struct TraceLabel<'a> {
    pub trajectory: &'a str,
    pub controller: &'a str,
    pub repetition: u32,
    pub seed: u64,
}

/// What a report keeps of a flight: per control step the time, reference and true position.
pub fn trace_of(label: TraceLabel<'_>, flight: &Flight) -> Trace {
    Trace::new(
        label.trajectory.to_string(),
        label.controller,
        label.repetition,
        label.seed,
        flight.steps.iter().map(|s| s.t_s).collect(),
        flight
            .steps
            .iter()
            .map(|s| s.reference.position_m)
            .collect(),
        flight.steps.iter().map(|s| s.truth.position_m).collect(),
    )
}

/// The paper's test set (slow circle, fast circle, square) in the xy plane after a hover of
/// `hover_s`, by name.
pub fn paper_test_set(hover_s: f64) -> Result<Vec<(String, Box<dyn Trajectory>)>> {
    paper::test_set()
        .into_iter()
        .map(|(name, shape)| -> Result<(String, Box<dyn Trajectory>)> {
            Ok((
                name.to_string(),
                Box::new(BuiltIn::new(shape, Plane::Xy, paper::CENTRE_M, hover_s)?),
            ))
        })
        .collect()
}

/// The flights the reference rows are tuned on: the paper's training flights in the xy plane
/// (slow circle and eight, 60 s after the hover), with `base`'s vehicle and latency.
pub(crate) struct TrainingFlights {
    pub config: SimConfig,
    pub hover_s: f64,
    set: Vec<paper::TrainingFlight>,
}

impl TrainingFlights {
    pub fn trajectories(&self) -> Vec<&dyn Trajectory> {
        self.set
            .iter()
            .map(|f| &f.trajectory as &dyn Trajectory)
            .collect()
    }
}

pub(crate) fn training_flights(base: &SimConfig, hover_s: f64) -> Result<TrainingFlights> {
    let set = paper::training_set(hover_s)?
        .into_iter()
        .filter(|f| f.plane == Plane::Xy)
        .collect();
    Ok(TrainingFlights {
        config: SimConfig {
            duration_s: hover_s + 60.0,
            ..*base
        },
        hover_s,
        set,
    })
}

/// The PID "tuned to the limit" ([`dnnctl_sim::tune`]): its grid searched on the xy-plane
/// training flights ([`training_flights`]), in parallel.
pub fn tune_pid(
    base: &SimConfig,
    start: &PidGains,
    hover_s: f64,
    runner: Runner<'_>,
) -> Result<PidGains> {
    let training = training_flights(base, hover_s)?;
    let flights = training.trajectories();
    let grid = tune::grid();
    let scores = runner.map(Stage::TunePid, &grid, |&pair| {
        Ok(tune::score(
            &training.config,
            start,
            pair,
            &flights,
            hover_s,
        )?)
    })?;
    let best = tune::best(&grid, &scores).ok_or(LabError::NoTunedGains)?;
    Ok(tune::with_xy(start, best))
}
