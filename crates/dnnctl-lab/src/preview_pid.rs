//! The reference row `PID tuned+FF`: the strongest fixed controller with the information the
//! learner beyond the paper (`--learner ff`) has. That learner reads the reference
//! `preview_s` ahead of each step and learns weights on `[a(t + preview) / g, v(t + preview)]`
//! per heading-frame axis, its acceleration by default the mean over a window
//! (`dnnctl_online::feedforward::DEFAULT_ACCELERATION_WINDOW_S`); this row is the PID tuned to
//! the limit ([`crate::tune_pid`]) plus a fixed feed-forward of the same two features, its
//! gains, preview and acceleration (sampled, or the mean over the learner's window) chosen by
//! a small grid search on the paper's training flights in the xy plane (the flights
//! `tune_pid` uses), never on the flights it is evaluated on.
//!
//! The simulator knows nothing of the reference ahead: [`PreviewPid`] is a controller that
//! holds the trajectory it flies, samples it at `t + preview_s` and hands the feed-forward to
//! the generic [`Pid::command_with_feedforward`].

use dnnctl_frames::rotation::world_to_heading;
use dnnctl_online::controller::ReferenceAhead;
use dnnctl_online::feedforward::DEFAULT_ACCELERATION_WINDOW_S;
use dnnctl_sim::controller::{Controller, Observation};
use dnnctl_sim::pid::{feedforward_cmd, Pid, PidGains};
use dnnctl_sim::sim::{mean_position_error_m, simulate, SimConfig, StopReason};
use dnnctl_sim::trajectory::Trajectory;
use serde::{Deserialize, Serialize};

use crate::error::{LabError, Result};
use crate::flying::{training_flights, TrainingFlights};
use crate::parallel::Runner;
use crate::progress::Stage;

/// The feed-forward of the `PID tuned+FF` row: tilt `acceleration_gain * atan(a / g) +
/// velocity_gain * v` (rad, v in m/s) on x and y and the reference vertical velocity on z,
/// all `preview_s` ahead.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FeedForwardGains {
    /// Scale of the acceleration term, rad per rad of `atan(a / g)` (1: the hover tilt).
    pub acceleration_gain: f64,
    /// Tilt per m/s of reference velocity, rad s/m (pays the drag in advance).
    pub velocity_gain: f64,
    /// How far ahead the reference is sampled, s.
    pub preview_s: f64,
    /// The acceleration `a`: sampled at the preview (`None`), or the mean over a window of
    /// this many seconds centred on it, as the learner beyond the paper reads it (`(v(t + p +
    /// w/2) - v(t + p - w/2)) / w`: the square's corners are a pulse there, zero when
    /// sampled).
    pub acceleration_window_s: Option<f64>,
}

/// The tuned reference rows of one evaluation (one vehicle): the PID's gains and the
/// feed-forward of `PID tuned+FF` on top of them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tuned {
    pub pid: PidGains,
    pub feedforward: FeedForwardGains,
}

/// The searched feed-forward settings: 5 acceleration gains x 5 velocity gains x 10 previews
/// (the learner's 0.15 s among them) x 2 accelerations (sampled, and the mean over the
/// learner's default window: with only the sampled one this row had less of the reference
/// than the learner, and flew the square at 0.245 m against 0.063 with the window, DNN0 seed
/// 0, `docs/experiments.md`). Around the physical inverse (gain 1, the tilt that gives
/// the acceleration in hover). The previews reach 0.6 s: a first grid that stopped at 0.3 s
/// chose 0.3 s on the default vehicle, its edge (the attitude loop lags more than the
/// command latency alone). The velocity gains reach below 0: the grid that started at 0
/// chose 0, its edge, on the default vehicle (a negative gain leads the tilt less on a
/// curve, where the velocity term points along the path).
pub fn grid() -> Vec<FeedForwardGains> {
    let mut grid = Vec::new();
    for acceleration_window_s in [None, Some(DEFAULT_ACCELERATION_WINDOW_S)] {
        for acceleration_gain in [0.6, 0.7, 0.8, 0.9, 1.0] {
            for velocity_gain in [-0.05, -0.02, 0.0, 0.02, 0.05] {
                for preview_s in [0.0, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6] {
                    grid.push(FeedForwardGains {
                        acceleration_gain,
                        velocity_gain,
                        preview_s,
                        acceleration_window_s,
                    });
                }
            }
        }
    }
    grid
}

/// The PID with feed-forward of the reference it flies, sampled ahead.
pub struct PreviewPid<'t> {
    pid: Pid,
    trajectory: &'t dyn Trajectory,
    feedforward: FeedForwardGains,
    gravity_m_s2: f64,
}

impl<'t> PreviewPid<'t> {
    /// `gains` with `feedforward`, flying `trajectory` under `config`.
    pub fn new(
        config: &SimConfig,
        gains: PidGains,
        feedforward: FeedForwardGains,
        trajectory: &'t dyn Trajectory,
    ) -> PreviewPid<'t> {
        PreviewPid {
            pid: Pid::new(gains, &config.vehicle, 1.0 / config.control_rate_hz),
            trajectory,
            feedforward,
            gravity_m_s2: config.vehicle.gravity_m_s2,
        }
    }
}

impl Controller for PreviewPid<'_> {
    fn command(&mut self, obs: &Observation) -> [f64; 3] {
        let ff = &self.feedforward;
        let ahead = ReferenceAhead::at(obs.t_s + ff.preview_s, ff.acceleration_window_s, |t_s| {
            let sample = self.trajectory.sample(t_s);
            (sample.velocity_m_s, sample.acceleration_m_s2)
        });
        let yaw_rad = obs.estimate.euler_rad[2];
        let cmd = feedforward_cmd(
            world_to_heading(ahead.acceleration_m_s2, yaw_rad),
            world_to_heading(ahead.velocity_m_s, yaw_rad),
            self.gravity_m_s2,
            ff.acceleration_gain,
            ff.velocity_gain,
        );
        self.pid.command_with_feedforward(obs, cmd)
    }
}

/// The mean MAE after the hover of `feedforward` on `gains` over the training flights, or
/// `None` when one does not finish.
fn score(
    training: &TrainingFlights,
    gains: PidGains,
    feedforward: FeedForwardGains,
) -> Result<Option<f64>> {
    let mut total = 0.0;
    let flights = training.trajectories();
    for tr in &flights {
        let mut pid = PreviewPid::new(&training.config, gains, feedforward, *tr);
        let f = simulate(&training.config, *tr, &mut pid, &mut |_| {})?;
        match (f.stop, mean_position_error_m(&f, training.hover_s)) {
            (StopReason::Finished, Some(m)) => total += m,
            _ => return Ok(None),
        }
    }
    Ok(Some(total / flights.len() as f64))
}

/// The feed-forward of [`grid`] with the lowest mean MAE on the training flights (the first of
/// equals) on top of the tuned `gains`, in parallel. Only `base`'s vehicle, disturbances and
/// timing enter, not the flights the row is evaluated on.
pub fn tune_feedforward(
    base: &SimConfig,
    gains: PidGains,
    hover_s: f64,
    runner: Runner<'_>,
) -> Result<FeedForwardGains> {
    let training = training_flights(base, hover_s)?;
    let grid = grid();
    let scores = runner.map(Stage::TuneFeedForward, &grid, |&ff| {
        score(&training, gains, ff)
    })?;
    dnnctl_sim::tune::best(&grid, &scores).ok_or(LabError::NoTunedGains)
}

/// Both tuned rows of `base`'s vehicle: the PID grid, then the feed-forward on its gains.
pub fn tune(base: &SimConfig, start: &PidGains, hover_s: f64, runner: Runner<'_>) -> Result<Tuned> {
    let pid = crate::tune_pid(base, start, hover_s, runner)?;
    let feedforward = tune_feedforward(base, pid, hover_s, runner)?;
    Ok(Tuned { pid, feedforward })
}

#[cfg(test)]
mod tests {
    use super::*;
    use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape};

    fn circle() -> BuiltIn {
        let shape = Shape::Circle {
            radius_m: 1.0,
            speed_m_s: 1.5,
        };
        BuiltIn::new(shape, Plane::Xy, dnnctl_sim::paper::CENTRE_M, 2.0).unwrap()
    }

    /// With no preview, gain 1 and no velocity term it is the current-step `PID+FF` exactly;
    /// with the preview it flies a different (and, on a circle, better) flight.
    #[test]
    fn without_preview_it_is_the_current_step_feed_forward() {
        let config = SimConfig {
            duration_s: 12.0,
            ..SimConfig::default()
        };
        let tr = circle();
        let gains = PidGains::default();
        let fly = |c: &mut dyn Controller| simulate(&config, &tr, c, &mut |_| {}).unwrap();
        let mut current = Pid::new(gains, &config.vehicle, 1.0 / config.control_rate_hz)
            .with_feedforward(config.vehicle.gravity_m_s2);
        let now = FeedForwardGains {
            acceleration_gain: 1.0,
            velocity_gain: 0.0,
            preview_s: 0.0,
            acceleration_window_s: None,
        };
        let a = fly(&mut current);
        let b = fly(&mut PreviewPid::new(&config, gains, now, &tr));
        assert_eq!(a.steps, b.steps);
        let ahead = FeedForwardGains {
            preview_s: 0.2,
            ..now
        };
        let c = fly(&mut PreviewPid::new(&config, gains, ahead, &tr));
        let mae = |f| mean_position_error_m(f, 2.0).unwrap();
        assert!(mae(&c) < mae(&a), "{} vs {}", mae(&c), mae(&a));
    }

    /// On the square the sampled acceleration is zero but at the corners; the mean over the
    /// learner's window sees each corner coming and rounds it: a lower error on the same gains.
    #[test]
    fn the_windowed_acceleration_pays_on_the_squares_corners() {
        let config = SimConfig {
            duration_s: 20.0,
            ..SimConfig::default()
        };
        let shape = Shape::Square {
            side_m: 2.0,
            speed_m_s: 1.0,
        };
        let tr = BuiltIn::new(shape, Plane::Xy, dnnctl_sim::paper::CENTRE_M, 2.0).unwrap();
        let gains = PidGains::default();
        let sampled = FeedForwardGains {
            acceleration_gain: 0.8,
            velocity_gain: 0.0,
            preview_s: 0.25,
            acceleration_window_s: None,
        };
        let windowed = FeedForwardGains {
            acceleration_window_s: Some(DEFAULT_ACCELERATION_WINDOW_S),
            ..sampled
        };
        let mae = |ff| {
            let mut pid = PreviewPid::new(&config, gains, ff, &tr);
            let f = simulate(&config, &tr, &mut pid, &mut |_| {}).unwrap();
            mean_position_error_m(&f, 2.0).unwrap()
        };
        let (s, w) = (mae(sampled), mae(windowed));
        assert!(w < 0.8 * s, "windowed {w} m against sampled {s} m");
    }
}
