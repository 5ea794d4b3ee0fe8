//! Identifies a vehicle from its own flight logs, by linear least squares (faer, QR with
//! the conditioning checked): the command latency and the attitude loop ([`attitude`]), the
//! vertical-velocity loop with the mass factor and the linear drag ([`translate`]), the sensor
//! noise, the rates and the command limits seen, and the PID that flew the logs ([`pid_fit`]).
//!
//! Every value comes with its fit quality, and is written as identified only when it passes
//! the [`gates`] (the fit explains the data, the data excites it, the value is inside its
//! scan and physically plausible); a value the data cannot determine (no attitude, no
//! excitation, a degenerate or implausible fit) is left at the base vehicle's and marked so,
//! with the reason: never invented. [`identify`] returns the [`Report`]; [`Report::vehicle`] is the
//! base vehicle with the identified values and their sources.
//!
//! A tracking log (pose and reference, no commands) is identified for what those give: the
//! control rate (the reference's), the drag (when it has the attitude), the noise and the
//! logged flight's tracking error; the latency, the loops, the limits and the PID stay at the
//! base's with the reason [`NO_COMMANDS`] ([`tracking`]).
//!
//! The input is plain data ([`FlightLog`]): the CLI reads logs through the same source API
//! as `dnnctl ingest`, so every container it reads works here.

pub mod align;
pub mod attitude;
mod decisions;
mod error;
mod fits;
pub mod gates;
pub mod lsq;
pub mod pid_fit;
mod tracking;
pub mod translate;

use dnnctl_sim::params::ZCommand;
use dnnctl_sim::vehicle::Vehicle;
use serde::Serialize;

use decisions::Decisions;

pub use decisions::{Decided, Status};
pub use dnnctl_frames::steps::ControlSegment;
pub use error::IdentError;

/// Fewest control steps a log must have.
pub const MIN_STEPS: usize = 200;

/// The physics rate of the simulator, Hz: an identified control rate is rounded to one that
/// divides it.
pub const PHYSICS_RATE_HZ: f64 = 1000.0;

/// One log, as read.
#[derive(Debug, Clone, Default)]
pub struct FlightLog {
    pub name: String,
    /// Times of the measured pose, s.
    pub pose_t_s: Vec<f64>,
    pub position_m: Vec<[f64; 3]>,
    /// `[roll, pitch, yaw]`, rad, when the log has the orientation.
    pub attitude_rad: Option<Vec<[f64; 3]>>,
    /// Times of the commands, s.
    pub command_t_s: Vec<f64>,
    /// `[pitch rad, roll rad, vertical velocity m/s]`.
    pub command: Vec<[f64; 3]>,
    /// The controller's errors and commands (as `ingest` resamples them), for the PID fit;
    /// in a tracking log the errors at the reference's times, without commands.
    pub pid_segments: Vec<ControlSegment>,
    /// Why the thrust command cannot give the mass, when it cannot: a normalised thrust
    /// scaled to N by an assumed hover thrust (the thrust balance then returns that mass).
    pub thrust_assumed: Option<String>,
    /// A tracking log: pose and reference, no commands (`command_t_s` empty). Its control
    /// steps are the reference's times ([`FlightLog::reference_t_s`]); what needs commands
    /// stays at the base vehicle's with the reason [`NO_COMMANDS`].
    pub no_commands: bool,
    /// Times of the reference, s (a tracking log's control steps).
    pub reference_t_s: Vec<f64>,
    /// The reference position at [`FlightLog::reference_t_s`], m (empty when not known: the
    /// vertical fit then has no instruments, [`translate::vertical`]).
    pub reference_position_m: Vec<[f64; 3]>,
}

/// The reason a value needing commands is left at the base's in a tracking log.
pub const NO_COMMANDS: &str = "log has no commands";

/// Everything `identify` found.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub logs: Vec<String>,
    pub control_steps: usize,
    pub segments: usize,
    pub control_rate_hz: f64,
    pub pose_rate_hz: f64,
    pub attitude: Option<attitude::AttitudeFit>,
    pub vertical: Option<translate::VerticalFit>,
    /// A thrust-commanded vehicle's vertical balance (its mass), in place of `vertical`.
    pub thrust: Option<translate::ThrustFit>,
    pub drag: Option<translate::DragFit>,
    pub pid: Vec<pid_fit::PidAxisFit>,
    pub position_noise_std_m: Option<f64>,
    /// Largest |command| seen: pitch rad, roll rad, vertical m/s.
    pub largest_command: [f64; 3],
    /// The logs are tracking logs (no commands): only what pose and reference give is
    /// identified.
    pub no_commands: bool,
    /// The logged flight's own tracking: mean |reference - pose| per axis x, y, z (heading
    /// frame) over the control steps, m; `None` without a resampled step.
    pub logged_tracking_mae_m: Option<[f64; 3]>,
    /// What could not be identified, and why.
    pub not_identified: Vec<(String, String)>,
    /// Every key of the vehicle file as decided.
    pub values: Vec<Decided>,
    #[serde(skip)]
    vehicle: Vehicle,
}

impl Report {
    /// The identified vehicle (the base's values where the data said nothing).
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }
}

/// Identifies the vehicle that flew `logs`, starting from `base`: the rates, the command
/// limits, the latency and attitude loop, the vertical loop and mass factor, the drag, the
/// noise and the PID, each fit taking the values the earlier ones decided; every key left
/// undecided is the base's, with the reason.
pub fn identify(logs: &[FlightLog], base: &Vehicle) -> Result<Report, IdentError> {
    if logs.is_empty() {
        return Err(IdentError::NoLogs);
    }
    check_lift(base)?;
    let no_commands = tracking::all_without_commands(logs)?;
    let period = if no_commands {
        tracking::reference_period_s(logs)?
    } else {
        fits::command_period_s(logs)?
    };
    let pose_rate = fits::pose_rate_hz(logs);
    let min_len = attitude_min_len(period);
    let segments: Vec<align::Segment> = logs
        .iter()
        .flat_map(|l| align::segments(l, period, min_len))
        .collect();
    let control_steps = segments.iter().map(|s| s.t_s.len()).sum();
    let mut d = Decisions::new(base);
    fits::decide_rates(&mut d, period, pose_rate, no_commands);
    let largest = fits::largest_command(logs);
    let (att, vertical, thrust) = if no_commands {
        tracking::note_command_keys(&mut d);
        (None, None, None)
    } else {
        fits::decide_limits(&mut d, largest);
        let att = fits::attitude(&mut d, logs, &segments, period);
        let known = fits::known(&d, period);
        match base.z_command() {
            ZCommand::VerticalVelocity => (att, fits::vertical(&mut d, &segments, &known), None),
            ZCommand::Thrust => {
                let assumed = logs.iter().find_map(|l| l.thrust_assumed.as_deref());
                (att, None, fits::thrust(&mut d, &segments, &known, assumed))
            }
        }
    };
    // The drag with the mass as decided (a thrust-commanded vehicle's identified one); it
    // needs the attitude, not the commands (the tilt and velocity explain the acceleration).
    let known = fits::known(&d, period);
    let drag = if att.is_some() || (no_commands && tracking::has_attitude(logs, &mut d)) {
        fits::drag(&mut d, &segments, &known)
    } else {
        None
    };
    let noise = fits::noise(&mut d, logs);
    let pid = if no_commands {
        Vec::new()
    } else {
        fits::pid(&mut d, logs, period)
    };
    d.finish();
    // The noise, the rates and the limits alone are no identification of the vehicle (a
    // tracking log is accepted for what it gives: its rate and its tracking error).
    let fitted = d
        .values
        .iter()
        .any(|v| v.status == Status::Identified && v.key != "position_noise_std_m");
    if !no_commands && !fitted && pid.iter().all(|f| f.rejected.is_some()) {
        return Err(IdentError::NothingIdentified {
            reasons: d.not_identified,
        });
    }
    Ok(Report {
        logs: logs.iter().map(|l| l.name.clone()).collect(),
        control_steps,
        segments: segments.len(),
        control_rate_hz: 1.0 / period,
        pose_rate_hz: pose_rate,
        attitude: att,
        vertical,
        thrust,
        drag,
        pid,
        position_noise_std_m: noise,
        largest_command: largest,
        no_commands,
        logged_tracking_mae_m: tracking::logged_mae_m(logs),
        not_identified: d.not_identified,
        values: d.values,
        vehicle: d.vehicle,
    })
}

/// A base whose maximum thrust cannot hold its own weight is refused: the values the logs
/// cannot give (the mass, the thrust limit) come from it, and a vehicle that cannot hover
/// cannot have flown them.
fn check_lift(base: &Vehicle) -> Result<(), IdentError> {
    let (mass_kg, g) = (base.get("mass_kg"), base.get("gravity_m_s2"));
    let max_thrust_n = base.get("max_thrust_n");
    if max_thrust_n < mass_kg * g {
        return Err(IdentError::BaseCannotLift {
            base: base.name.clone(),
            max_thrust_n,
            mass_kg,
            weight_n: mass_kg * g,
        });
    }
    Ok(())
}

/// Shortest segment used: the latency scan's history plus a second of data.
fn attitude_min_len(period_s: f64) -> usize {
    ((attitude::MAX_LATENCY_S + 1.0) / period_s).ceil() as usize
}
