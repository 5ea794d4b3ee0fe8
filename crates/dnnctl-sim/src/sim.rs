//! The one simulation loop: rigid body at the physics rate (RK4, 1 kHz), inner loop and rotor
//! lag at the physics rate, motion capture at 240 Hz, the high-level controller at 100 Hz,
//! its command delayed by the link latency and held (zero-order hold), and a named reason for
//! every way a run can stop.

use std::collections::VecDeque;
use std::fmt;
use std::time::Instant;

use dnnctl_frames::rotation::{world_to_heading, wrap_rad};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::controller::{Controller, Observation};
use crate::dynamics::{rk4_step_with, Inputs, RigidBody, State};
use crate::inner::{HighLevelCommand, InnerLoop, InnerLoopGains};
use crate::math::{add, norm, sub, EulerTrig, Vec3};
use crate::params::VehicleParams;
use crate::sensors::{Estimate, Mocap, MocapSample, SensingConfig};
use crate::trajectory::{ReferenceSample, Trajectory};
use crate::wind::{Disturbances, Wind};

/// Everything that defines a simulated flight except the trajectory and the controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    pub vehicle: VehicleParams,
    pub inner: InnerLoopGains,
    pub sensing: SensingConfig,
    pub disturbances: Disturbances,
    /// Rigid-body integration rate, Hz (default 1000).
    pub physics_rate_hz: f64,
    /// High-level control rate, Hz (paper: 100 Hz). Must divide the physics rate.
    pub control_rate_hz: f64,
    /// Delay between computing a command and the vehicle applying it, s (the Wi-Fi link).
    pub latency_s: f64,
    /// Yaw hold: yaw-rate command = gain * (reference yaw - measured yaw), 1/s.
    pub yaw_gain_1_s: f64,
    pub duration_s: f64,
    pub seed: u64,
    /// Half-size of the flight box around the origin in x and y, and its height, m.
    pub flight_box_m: [f64; 3],
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            vehicle: VehicleParams::default(),
            inner: InnerLoopGains::default(),
            sensing: SensingConfig::default(),
            disturbances: Disturbances::default(),
            physics_rate_hz: 1000.0,
            control_rate_hz: 100.0,
            latency_s: 0.05,
            yaw_gain_1_s: 1.0,
            duration_s: 120.0,
            seed: 1,
            flight_box_m: [20.0, 20.0, 20.0],
        }
    }
}

/// Longest flight the simulator flies, s. A flight is held in memory (every control step
/// and motion-capture sample: about 85 kB per simulated second at the default rates, so
/// 150 MB at this limit; before it, `fly --duration 1e9` asked for 13 TB and aborted), and
/// 30 minutes is longer than a Bebop 2's battery lasts (about 25 min).
pub const MAX_DURATION_S: f64 = 1800.0;
/// Highest physics rate, Hz (the default 1 kHz is already well above the vehicle's modes).
pub const MAX_PHYSICS_RATE_HZ: f64 = 10_000.0;
/// Highest control and motion-capture rates, Hz: with [`MAX_DURATION_S`] they bound the
/// samples a flight holds.
pub const MAX_SAMPLE_RATE_HZ: f64 = 1000.0;

pub use crate::config_check::ConfigError;

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum StopReason {
    /// The planned duration was flown.
    Finished,
    /// Hit the ground too hard or too tilted, at `t_s`.
    Crashed { t_s: f64, speed_m_s: f64 },
    /// The state stopped being finite (NaN or infinite), at `t_s`.
    Diverged { t_s: f64 },
    /// Left the flight box, at `t_s`, at `position_m`.
    LeftFlightBox { t_s: f64, position_m: Vec3 },
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopReason::Finished => write!(f, "finished"),
            StopReason::Crashed { t_s, speed_m_s } => write!(
                f,
                "crashed at t = {t_s:.2} s (ground contact at {speed_m_s:.2} m/s)"
            ),
            StopReason::Diverged { t_s } => {
                write!(f, "diverged at t = {t_s:.2} s (state not finite)")
            }
            StopReason::LeftFlightBox { t_s, position_m } => {
                write!(
                    f,
                    "left the flight box at t = {t_s:.2} s at [{:.2}, {:.2}, {:.2}] m",
                    position_m[0], position_m[1], position_m[2]
                )
            }
        }
    }
}

/// One control step as it happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    pub t_s: f64,
    pub estimate: Estimate,
    pub reference: ReferenceSample,
    /// Heading-frame error and error rate the controller saw.
    pub error_m: Vec3,
    pub error_rate_m_s: Vec3,
    /// The command sent (after clamping), applied `latency_s` later.
    pub command: HighLevelCommand,
    /// The true state at the control step.
    pub truth: State,
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct Flight {
    pub stop: StopReason,
    pub mocap: Vec<MocapSample>,
    pub steps: Vec<StepRecord>,
    /// Wall-clock time spent in the controller at each control step, microseconds (not
    /// reproducible: the only numbers here that depend on the machine).
    pub controller_time_us: Vec<f64>,
}

/// Flies `trajectory` with `controller`. `progress` is called once per simulated second with
/// the simulated time.
pub fn simulate(
    config: &SimConfig,
    trajectory: &dyn Trajectory,
    controller: &mut dyn Controller,
    progress: &mut dyn FnMut(f64),
) -> Result<Flight, ConfigError> {
    simulate_streamed(config, trajectory, controller, progress, &mut |_| {})
}

/// Control steps between two calls of [`simulate_streamed`]'s `flown` (one simulated
/// second at the default rate).
pub const STREAMED_STEPS: usize = 100;

/// [`simulate`], handing the flight so far to `flown` every [`STREAMED_STEPS`] control
/// steps, for a caller that writes the flight while it is flown (`dnnctl fly`'s log); what
/// `flown` does cannot change the flight.
pub fn simulate_streamed(
    config: &SimConfig,
    trajectory: &dyn Trajectory,
    controller: &mut dyn Controller,
    progress: &mut dyn FnMut(f64),
    flown: &mut dyn FnMut(&Flight),
) -> Result<Flight, ConfigError> {
    let mut run = Stepper::new(config, trajectory)?;
    while let Some(obs) = run.observe(trajectory) {
        let clock = Instant::now();
        let u = controller.command(&obs);
        let elapsed_us = clock.elapsed().as_secs_f64() * 1e6;
        run.send(&obs, u, elapsed_us);
        run.advance(progress);
        if run.flight().steps.len().is_multiple_of(STREAMED_STEPS) {
            flown(run.flight());
        }
    }
    Ok(run.finish())
}

/// A flight flown one control step at a time by a caller that owns the controller (a node
/// on a ROS graph, the C library): [`Stepper::observe`] gives the control step's
/// observation, [`Stepper::send`] the command for it, [`Stepper::advance`] flies to the next
/// control step. [`simulate`] is this loop with a [`Controller`], so both fly the same
/// numbers. The motion-capture samples appear in [`Stepper::flight`] as they are taken.
pub struct Stepper {
    run: Run,
    /// The next physics step.
    n: usize,
    stopped: bool,
}

impl Stepper {
    /// Hovering at the trajectory's start with the first motion-capture sample taken.
    pub fn new(config: &SimConfig, trajectory: &dyn Trajectory) -> Result<Stepper, ConfigError> {
        config.validate()?;
        Ok(Stepper {
            run: Run::new(*config, trajectory),
            n: 0,
            stopped: false,
        })
    }

    /// The observation of the current control step; `None` once the flight has ended
    /// (flown its duration, or stopped: [`Flight::stop`]).
    pub fn observe(&self, trajectory: &dyn Trajectory) -> Option<Observation> {
        (!self.stopped && self.n < self.run.total_steps)
            .then(|| self.run.observe(self.n as f64 * self.run.dt, trajectory))
    }

    /// Sends `command` (`[pitch rad, roll rad, vertical velocity m/s]`) for the control step
    /// `obs` came from; it applies `latency_s` later. `controller_time_us` is recorded.
    pub fn send(&mut self, obs: &Observation, command: [f64; 3], controller_time_us: f64) {
        self.run.send(self.n, obs, command, controller_time_us);
    }

    /// Flies the physics steps up to the next control step (or the end of the flight).
    /// `progress` is called once per simulated second with the simulated time.
    pub fn advance(&mut self, progress: &mut dyn FnMut(f64)) {
        let run = &mut self.run;
        while self.n < run.total_steps {
            let n = self.n;
            let t = n as f64 * run.dt;
            let previous = run.physics_step(n, t);
            let t_next = (n + 1) as f64 * run.dt;
            self.n += 1;
            if let Some(stop) = run.stop_reason(t_next) {
                run.flight.stop = stop;
                self.stopped = true;
                return;
            }
            run.sample_mocap(&previous, t, t_next);
            if (n + 1).is_multiple_of(run.config.physics_rate_hz as usize) {
                progress(t_next);
            }
            if self.n.is_multiple_of(run.per_control) {
                return;
            }
        }
    }

    /// The flight so far.
    pub fn flight(&self) -> &Flight {
        &self.run.flight
    }

    /// The flight as flown.
    pub fn finish(self) -> Flight {
        self.run.flight
    }
}

/// A flight in progress: the vehicle, its sensors and loops, the commands on their way, and
/// what has been recorded.
struct Run {
    config: SimConfig,
    /// Physics step, s.
    dt: f64,
    /// Physics steps per control step, of the latency, and of the flight.
    per_control: usize,
    latency_steps: usize,
    total_steps: usize,
    body: RigidBody,
    state: State,
    inner: InnerLoop,
    mocap: Mocap,
    mocap_period_s: f64,
    wind: Wind,
    rng: ChaCha8Rng,
    /// Index of the next motion-capture sample (at `next_mocap * mocap_period_s`).
    next_mocap: u64,
    /// Commands sent, with the physics step they take effect at.
    pending: VecDeque<(usize, HighLevelCommand)>,
    applied: HighLevelCommand,
    /// The vehicle's own mass (with the mass factor), kg: the payload comes and goes on it.
    unloaded_mass_kg: f64,
    flight: Flight,
}

impl Run {
    /// Hovering at the trajectory's start, facing its yaw, with the first motion-capture
    /// sample (t = 0) taken.
    fn new(config: SimConfig, trajectory: &dyn Trajectory) -> Run {
        let dt = 1.0 / config.physics_rate_hz;
        let per_control = config.steps_per_control();
        let total_steps = (config.duration_s / dt).round() as usize;
        let vehicle = config.vehicle;
        let body = RigidBody {
            mass_kg: vehicle.mass_kg * config.disturbances.mass_factor,
            inertia_kg_m2: vehicle.inertia_kg_m2,
            gravity_m_s2: vehicle.gravity_m_s2,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let start = trajectory.sample(0.0);
        let state = State {
            euler_rad: [0.0, 0.0, start.yaw_rad],
            ..State::hovering_at(start.position_m)
        };
        let mut mocap = Mocap::new(config.sensing, &state);
        let mut flight = Flight {
            stop: StopReason::Finished,
            mocap: Vec::with_capacity(
                (config.duration_s * config.sensing.mocap_rate_hz) as usize + 2,
            ),
            steps: Vec::with_capacity(total_steps / per_control + 1),
            controller_time_us: Vec::with_capacity(total_steps / per_control + 1),
        };
        flight.mocap.push(mocap.measure(0.0, &state, &mut rng));
        Run {
            config,
            dt,
            per_control,
            latency_steps: (config.latency_s / dt).round() as usize,
            total_steps,
            body,
            inner: InnerLoop::new(vehicle, config.inner, &state),
            mocap_period_s: mocap.period_s(),
            mocap,
            state,
            wind: Wind::new(config.disturbances),
            rng,
            next_mocap: 1,
            pending: VecDeque::new(),
            applied: HighLevelCommand::hover(&vehicle),
            unloaded_mass_kg: vehicle.mass_kg * config.disturbances.mass_factor,
            flight,
        }
    }

    /// The observation at the control step at time `t`: the heading-frame errors of the
    /// estimate against the reference.
    fn observe(&self, t: f64, trajectory: &dyn Trajectory) -> Observation {
        let reference = trajectory.sample(t);
        let estimate = self.mocap.estimate();
        let yaw = estimate.euler_rad[2];
        let error_m = world_to_heading(sub(reference.position_m, estimate.position_m), yaw);
        let error_rate_m_s =
            world_to_heading(sub(reference.velocity_m_s, estimate.velocity_m_s), yaw);
        Observation {
            t_s: t,
            error_m,
            error_rate_m_s,
            reference,
            estimate,
        }
    }

    /// The command `u` of the control step at physics step `n`: clamped, sent to apply
    /// `latency_s` later, recorded.
    fn send(&mut self, n: usize, obs: &Observation, u: [f64; 3], controller_time_us: f64) {
        let config = self.config;
        let yaw = obs.estimate.euler_rad[2];
        self.flight.controller_time_us.push(controller_time_us);
        let command = HighLevelCommand {
            pitch_rad: u[0],
            roll_rad: u[1],
            vertical_velocity_m_s: u[2],
            yaw_rate_rad_s: config.yaw_gain_1_s * wrap_rad(obs.reference.yaw_rad - yaw),
        }
        .clamped(&config.vehicle);
        self.pending.push_back((n + self.latency_steps, command));
        self.flight.steps.push(StepRecord {
            t_s: obs.t_s,
            estimate: obs.estimate,
            reference: obs.reference,
            error_m: obs.error_m,
            error_rate_m_s: obs.error_rate_m_s,
            command,
            truth: self.state,
        });
    }

    /// Physics step `n` (from time `t`): the commands now due, the payload, the inner loop,
    /// the wind and one RK4 step. Returns the state before the step.
    fn physics_step(&mut self, n: usize, t: f64) -> State {
        while self.pending.front().is_some_and(|(due, _)| *due <= n) {
            self.applied = self
                .pending
                .pop_front()
                .map(|(_, c)| c)
                .unwrap_or(self.applied);
        }
        self.body.mass_kg = self.unloaded_mass_kg + self.config.disturbances.payload_kg_at(t);
        // The state's sines and cosines once, for the inner loop and RK4's first stage.
        let trig = EulerTrig::of(&self.state.euler_rad);
        let act = self
            .inner
            .update_with(&self.applied, &self.state, &trig, self.dt);
        self.wind.advance(self.dt, &mut self.rng);
        let inputs = Inputs {
            thrust_n: act.thrust_n,
            torque_n_m: act.torque_n_m,
            external_force_n: self.wind.drag_force_n(self.state.velocity_m_s),
        };
        let previous = self.state;
        self.state = rk4_step_with(&self.body, &self.state, &trig, &inputs, self.dt);
        previous
    }

    /// Why the flight stops at `t_next`, if it does: the state not finite, a crash, or the
    /// flight box left. A vehicle resting on the ground is held at z = 0.
    fn stop_reason(&mut self, t_next: f64) -> Option<StopReason> {
        let state = &mut self.state;
        if !state.is_finite() {
            return Some(StopReason::Diverged { t_s: t_next });
        }
        if state.position_m[2] < 0.0 {
            let speed = norm(state.velocity_m_s);
            let tilt = state.euler_rad[0].abs().max(state.euler_rad[1].abs());
            if speed > 1.0 || tilt > 1.0 {
                return Some(StopReason::Crashed {
                    t_s: t_next,
                    speed_m_s: speed,
                });
            }
            // Resting on the ground: it cannot go below z = 0.
            state.position_m[2] = 0.0;
            state.velocity_m_s = [0.0; 3];
        }
        let b = self.config.flight_box_m;
        let p = state.position_m;
        if p[0].abs() > b[0] || p[1].abs() > b[1] || p[2] > b[2] {
            return Some(StopReason::LeftFlightBox {
                t_s: t_next,
                position_m: p,
            });
        }
        None
    }

    /// Motion-capture samples in (t, t_next], from the state interpolated in time between
    /// `previous` (at `t`) and the current one.
    fn sample_mocap(&mut self, previous: &State, t: f64, t_next: f64) {
        loop {
            let tm = self.next_mocap as f64 * self.mocap_period_s;
            if tm > t_next + 1e-12 {
                break;
            }
            let f = ((tm - t) / self.dt).clamp(0.0, 1.0);
            let lerp = |a: Vec3, b: Vec3| add(a, crate::math::scale(sub(b, a), f));
            let now = &self.state;
            let at = State {
                position_m: lerp(previous.position_m, now.position_m),
                euler_rad: lerp(previous.euler_rad, now.euler_rad),
                velocity_m_s: lerp(previous.velocity_m_s, now.velocity_m_s),
                body_rates_rad_s: lerp(previous.body_rates_rad_s, now.body_rates_rad_s),
            };
            self.flight
                .mocap
                .push(self.mocap.measure(tm, &at, &mut self.rng));
            self.next_mocap += 1;
        }
    }
}

/// Mean Euclidean tracking error of the true position against the reference over the control
/// steps at or after `from_s`, m; `None` when no step is that late.
pub fn mean_position_error_m(flight: &Flight, from_s: f64) -> Option<f64> {
    let errors: Vec<f64> = flight
        .steps
        .iter()
        .filter(|s| s.t_s >= from_s)
        .map(|s| norm(sub(s.reference.position_m, s.truth.position_m)))
        .collect();
    (!errors.is_empty()).then(|| errors.iter().sum::<f64>() / errors.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pid::PidGains;

    #[test]
    fn the_defaults_and_the_edges_are_valid() {
        assert_eq!(SimConfig::default().validate(), Ok(()));
        let edge = SimConfig {
            duration_s: MAX_DURATION_S,
            physics_rate_hz: MAX_PHYSICS_RATE_HZ,
            control_rate_hz: MAX_SAMPLE_RATE_HZ,
            latency_s: 2.0,
            ..SimConfig::default()
        };
        assert_eq!(edge.validate(), Ok(()));
        assert_eq!(PidGains::default().validate(), Ok(()));
    }

    #[test]
    fn each_bad_setting_is_named_with_its_range() {
        let d = SimConfig::default;
        let mut wind = d();
        wind.disturbances.wind_mean_m_s = [1e300, 0.0, 0.0];
        let mut mocap = d();
        mocap.sensing.mocap_rate_hz = 1e6;
        let mut noise = d();
        noise.sensing.position_noise_std_m = f64::NAN;
        let mut mass = d();
        mass.disturbances.mass_factor = 5.0;
        let mut payload = d();
        payload.disturbances.payload = Some((1.0, 1e9));
        let mut drop_first = d();
        drop_first.disturbances.payload = Some((10.0, 0.1));
        drop_first.disturbances.payload_drop_s = Some(5.0);
        let mut drop_alone = d();
        drop_alone.disturbances.payload_drop_s = Some(5.0);
        let mut tilt = d();
        tilt.vehicle.max_tilt_rad = 1000f64.to_radians();
        let cases = [
            (
                SimConfig {
                    duration_s: 1e9,
                    ..d()
                },
                "duration_s",
                "(0, 1800] s",
            ),
            (
                SimConfig {
                    duration_s: f64::NAN,
                    ..d()
                },
                "duration_s",
                "(0, 1800] s",
            ),
            (
                SimConfig {
                    duration_s: 0.0,
                    ..d()
                },
                "duration_s",
                "(0, 1800] s",
            ),
            (
                SimConfig {
                    duration_s: 1e-320,
                    ..d()
                },
                "duration_s",
                "at least one control period, 0.01 s",
            ),
            (
                SimConfig {
                    latency_s: -1.0,
                    ..d()
                },
                "latency_s",
                "[0, 2] s",
            ),
            (
                SimConfig {
                    physics_rate_hz: 1e12,
                    ..d()
                },
                "physics_rate_hz",
                "(0, 10000] Hz",
            ),
            (
                SimConfig {
                    control_rate_hz: 300.0,
                    ..d()
                },
                "control_rate_hz",
                "divide the physics",
            ),
            (wind, "disturbances.wind_mean_m_s", "[-30, 30] m/s"),
            (mocap, "sensing.mocap_rate_hz", "(0, 1000] Hz"),
            (noise, "sensing.position_noise_std_m", "[0, 1] m"),
            (mass, "disturbances.mass_factor", "(0, 1.9]"),
            (payload, "disturbances.payload", "[0, 10] kg"),
            (
                drop_first,
                "disturbances.payload_drop_s",
                "after the payload's pick-up",
            ),
            (
                drop_alone,
                "disturbances.payload_drop_s",
                "picked up before",
            ),
            (tilt, "vehicle.max_tilt_rad", "(0, 60 degrees]"),
        ];
        for (c, setting, range) in cases {
            let e = c.validate().unwrap_err();
            assert_eq!(e.setting, setting, "{e}");
            assert!(e.requirement.contains(range), "{e}");
            assert!(e.to_string().contains(setting), "{e}");
        }
        let mut gains = PidGains::default();
        gains.axes[2].kd = f64::INFINITY;
        let e = gains.validate().unwrap_err();
        assert_eq!(e.setting, "pid_gains.z");
        assert!(e.requirement.contains("[0, 1000]"), "{e}");
    }

    /// A flight too long to hold is refused by `simulate` itself, before it allocates.
    #[test]
    fn simulate_refuses_a_flight_too_long_to_hold() {
        let config = SimConfig {
            duration_s: 1e9,
            ..SimConfig::default()
        };
        let hover = crate::trajectory::BuiltIn::new(
            crate::trajectory::Shape::Hover,
            crate::trajectory::Plane::Xy,
            [0.0, 0.0, 2.0],
            0.0,
        )
        .unwrap();
        let mut pid = crate::pid::Pid::new(PidGains::default(), &config.vehicle, 0.01);
        let e = simulate(&config, &hover, &mut pid, &mut |_| {}).unwrap_err();
        assert_eq!(e.setting, "duration_s");
    }
}
