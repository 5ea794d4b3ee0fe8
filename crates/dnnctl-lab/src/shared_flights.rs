//! Flights shared by the studies of one run. `dnnctl reproduce` evaluates the same DNN0 with
//! both learners, on the nominal and the heavier vehicle, for 65 s and 300 s, and flies the
//! seed studies beside them: the PID, PID tuned, PID+FF, PID tuned+FF and DNN0 (frozen)
//! flights of one vehicle, trajectory, duration and noise seed are the same flight in every
//! one of them (`beyond` re-flew `paper`'s four PID rows, `seeds-heldout` every reference row
//! of `seeds`). A [`SharedFlights`] given to the [`crate::Runner`] keeps what a report
//! needs of each such flight (its trace, MAE after the hover, how it ended) under a key that
//! holds everything the flight depends on, and hands it back instead of flying it again.
//!
//! The key ([`flight_key`]) is the simulator's settings (vehicle, disturbances, timing, noise
//! seed), the trajectory (only the paper's test set, by name and hover, is shared), the
//! scoring start and the controller: the PID's gains, the tuned feed-forward, or DNN0's
//! weights and learner settings. The learning controller is never shared (its flights are
//! not repeated within a run). Only the compute-time rows of a report differ from a run
//! without sharing: a shared flight's controller times are those of its first flight.
//!
//! A run's steps share in scopes ([`ScopedShares`]): the steps of one scope (in `reproduce`,
//! those on the same simulator settings) share one [`SharedFlights`], and it is dropped after
//! the scope's last step, so a run holds the flights of the scopes still to come, not every
//! flight until its end (a 65 s flight's trace is about 0.4 MB, a 305 s one about 2 MB).

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use dnnctl_report::Trace;
use dnnctl_sim::sim::{mean_position_error_m, SimConfig, StopReason};

use crate::error::Result;
use crate::flying::{fly, trace_of, Pilot, TraceLabel};
use dnnctl_sim::trajectory::Trajectory;

/// What the reports keep of a flight.
#[derive(Clone)]
pub struct SharedFlight {
    /// The trace, with its controller times.
    pub trace: Trace,
    /// The mean position error after the scoring start, m.
    pub mae_m: Option<f64>,
    pub stop: StopReason,
}

impl SharedFlight {
    /// The same flight with its trace labelled as `label` (its compute times kept).
    fn labelled(&self, label: TraceLabel<'_>) -> SharedFlight {
        SharedFlight {
            trace: Trace {
                trajectory: label.trajectory.to_string(),
                controller: label.controller.to_string(),
                repetition: label.repetition,
                seed: label.seed,
                ..self.trace.clone()
            },
            ..*self
        }
    }
}

/// The flights of one run, by key; safe to share between the threads of a stage.
#[derive(Default)]
pub struct SharedFlights {
    flights: Mutex<HashMap<String, Arc<SharedFlight>>>,
    reused: AtomicU64,
}

impl SharedFlights {
    pub fn new() -> SharedFlights {
        SharedFlights::default()
    }

    /// How many different flights were flown through it.
    pub fn flown(&self) -> usize {
        self.lock().len()
    }

    /// How many flights were handed back instead of flown.
    pub fn reused(&self) -> u64 {
        self.reused.load(Ordering::Relaxed)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<SharedFlight>>> {
        // A thread that panicked while holding the lock left the map as it was.
        self.flights.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The flight of `key`: kept, or flown by `fly_it` and kept.
    fn get_or_fly(
        &self,
        key: String,
        fly_it: impl FnOnce() -> Result<SharedFlight>,
    ) -> Result<Arc<SharedFlight>> {
        if let Some(found) = self.lock().get(&key) {
            self.reused.fetch_add(1, Ordering::Relaxed);
            return Ok(found.clone());
        }
        // Not locked while flying: the jobs of one stage are different flights.
        let flown = Arc::new(fly_it()?);
        self.lock().insert(key, flown.clone());
        Ok(flown)
    }
}

/// The shares of a run's steps, one [`SharedFlights`] per scope: the steps of a scope share
/// their flights, and a scope's flights are dropped after its last step.
pub struct ScopedShares {
    /// Each step's scope; none for a step that flies nothing shared.
    scopes: Vec<Option<String>>,
    open: HashMap<String, Arc<SharedFlights>>,
    /// The counts of the scopes already dropped.
    flown: usize,
    reused: u64,
}

impl ScopedShares {
    /// The shares of steps with these scopes, in the order they run.
    pub fn new(scopes: Vec<Option<String>>) -> ScopedShares {
        ScopedShares {
            scopes,
            open: HashMap::new(),
            flown: 0,
            reused: 0,
        }
    }

    /// The share of step `step` (opened at its scope's first step); none for a step without
    /// a scope.
    pub fn for_step(&mut self, step: usize) -> Option<Arc<SharedFlights>> {
        let scope = self.scopes.get(step)?.as_ref()?;
        Some(self.open.entry(scope.clone()).or_default().clone())
    }

    /// After step `step`: drops the share of its scope when no later step has that scope.
    pub fn after_step(&mut self, step: usize) {
        let Some(Some(scope)) = self.scopes.get(step) else {
            return;
        };
        if self.scopes[step + 1..].contains(&Some(scope.clone())) {
            return;
        }
        if let Some(done) = self.open.remove(scope) {
            self.flown += done.flown();
            self.reused += done.reused();
        }
    }

    /// How many different flights were flown through the shares.
    pub fn flown(&self) -> usize {
        self.flown + self.open.values().map(|s| s.flown()).sum::<usize>()
    }

    /// How many flights were handed back instead of flown.
    pub fn reused(&self) -> u64 {
        self.reused + self.open.values().map(|s| s.reused()).sum::<u64>()
    }
}

/// The key of a flight of `pilot` on the paper's test-set trajectory `trajectory` (after a
/// hover of `hover_s`, scored from then), with the simulator's settings `config`; none for
/// a controller that is not shared.
pub fn flight_key(
    config: &SimConfig,
    trajectory: &str,
    hover_s: f64,
    pilot: &Pilot<'_>,
) -> Option<String> {
    let controller = match pilot {
        Pilot::Pid(gains) => serde_json::json!({ "pid": gains }),
        Pilot::PidFf(gains) => serde_json::json!({ "pid_ff": gains }),
        Pilot::PidPreview(tuned) => serde_json::json!({ "pid_tuned_ff": tuned }),
        Pilot::Frozen(nets) => serde_json::json!({ "dnn0": nets.identity() }),
        Pilot::Online(_) => return None,
    };
    Some(
        serde_json::json!({
            "sim": config,
            "paper_test_set": trajectory,
            "hover_s": hover_s,
            "controller": controller,
        })
        .to_string(),
    )
}

/// A flight of the paper's test set for a report, its trace labelled `label`: from `shared`
/// when it holds it (or kept there after flying, when the controller is shared), else flown.
pub fn fly_for_report(
    shared: Option<&SharedFlights>,
    config: &SimConfig,
    trajectory: (&str, &dyn Trajectory),
    hover_s: f64,
    pilot: Pilot<'_>,
    label: TraceLabel<'_>,
) -> Result<SharedFlight> {
    let fly_it = || -> Result<SharedFlight> {
        let flight = fly(config, trajectory.1, pilot, false)?.flight;
        let mut trace = trace_of(label, &flight);
        trace.compute_us = Some(flight.controller_time_us.clone());
        Ok(SharedFlight {
            trace,
            mae_m: mean_position_error_m(&flight, hover_s),
            stop: flight.stop,
        })
    };
    let key = shared.and_then(|s| Some((s, flight_key(config, trajectory.0, hover_s, &pilot)?)));
    match key {
        Some((s, key)) => Ok(s.get_or_fly(key, fly_it)?.labelled(label)),
        None => fly_it(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dnnctl_sim::pid::PidGains;

    fn label(seed: u64) -> TraceLabel<'static> {
        TraceLabel {
            trajectory: "slow circle",
            controller: "PID",
            repetition: 1,
            seed,
        }
    }

    /// The same flight is flown once and handed back to the bit; another seed, or a learning
    /// controller, is not shared.
    #[test]
    fn the_same_flight_is_flown_once_and_another_seed_is_flown() {
        let hover_s = 1.0;
        let set = crate::flying::paper_test_set(hover_s).unwrap();
        let (name, trajectory) = &set[0];
        let config = SimConfig {
            duration_s: 3.0,
            ..SimConfig::default()
        };
        let shared = SharedFlights::new();
        let pilot = Pilot::Pid(PidGains::default());
        let t = (name.as_str(), trajectory.as_ref());
        let fresh = fly_for_report(None, &config, t, hover_s, pilot, label(config.seed)).unwrap();
        let first = fly_for_report(Some(&shared), &config, t, hover_s, pilot, label(1)).unwrap();
        let again = fly_for_report(Some(&shared), &config, t, hover_s, pilot, label(1)).unwrap();
        let mut l = label(1);
        l.controller = "PID again";
        let relabelled = fly_for_report(Some(&shared), &config, t, hover_s, pilot, l).unwrap();
        assert_eq!(relabelled.trace.controller, "PID again");
        assert_eq!((shared.flown(), shared.reused()), (1, 2));
        assert_eq!(again.trace.seed, 1);
        for f in [&first, &again] {
            assert_eq!(f.trace.actual_m, fresh.trace.actual_m);
            assert_eq!(f.trace.t_s, fresh.trace.t_s);
            assert_eq!(f.mae_m, fresh.mae_m);
        }
        let other = SimConfig {
            seed: config.seed + 1,
            ..config
        };
        let o = fly_for_report(Some(&shared), &other, t, hover_s, pilot, label(2)).unwrap();
        assert_eq!((shared.flown(), shared.reused()), (2, 2));
        assert_ne!(o.trace.actual_m, fresh.trace.actual_m);
    }

    /// Steps of one scope get one share, kept until the scope's last step and then dropped
    /// (its flights freed), its counts kept; a step without a scope gets none.
    #[test]
    fn a_scopes_flights_are_dropped_after_its_last_step() {
        let scope = |s: &str| Some(s.to_string());
        let mut shares = ScopedShares::new(vec![scope("a"), None, scope("b"), scope("a")]);
        let a = shares.for_step(0).unwrap();
        a.get_or_fly("k".into(), || Ok(flight())).unwrap();
        let a_weak = Arc::downgrade(&a);
        drop(a);
        shares.after_step(0);
        assert!(shares.for_step(1).is_none());
        shares.after_step(1);
        let b = Arc::downgrade(&shares.for_step(2).unwrap());
        shares.after_step(2);
        assert!(b.upgrade().is_none(), "b's last step was step 2");
        let again = shares.for_step(3).unwrap();
        assert!(Arc::ptr_eq(&again, &a_weak.upgrade().unwrap()));
        again.get_or_fly("k".into(), || panic!("kept")).unwrap();
        drop(again);
        shares.after_step(3);
        assert!(a_weak.upgrade().is_none(), "a's last step was step 3");
        assert_eq!((shares.flown(), shares.reused()), (1, 1));
    }

    fn flight() -> SharedFlight {
        SharedFlight {
            trace: Trace::new(
                "slow circle",
                "PID",
                1,
                1,
                vec![0.0],
                vec![[0.0; 3]],
                vec![[0.0; 3]],
            ),
            mae_m: None,
            stop: StopReason::Finished,
        }
    }
}
