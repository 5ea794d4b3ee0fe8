//! Tracking logs: pose and reference, no commands (a motion-capture export, a crazyflie-suite
//! log without the controller's outputs). What such a log can give honestly is identified:
//! the control rate (the reference's, the rate the setpoints were logged at), the drag when
//! the pose has the attitude (the tilt and the velocity explain the horizontal acceleration,
//! with no command in the fit), the position noise, and the logged flight's own tracking
//! error. Everything fitted from the commands (the latency and the attitude loop, the
//! vertical loop and mass, the command limits, the PID) stays at the base vehicle's with the
//! reason [`NO_COMMANDS`]: nothing is invented for them.

use dnnctl_sim::params::ZCommand;

use crate::decisions::Decisions;
use crate::fits::ATTITUDE_KEYS;
use crate::{FlightLog, IdentError, NO_COMMANDS};

/// Whether every log is a tracking log; an error when some are and some are not.
pub(crate) fn all_without_commands(logs: &[FlightLog]) -> Result<bool, IdentError> {
    let with = logs.iter().find(|l| !l.no_commands);
    let without = logs.iter().find(|l| l.no_commands);
    match (with, without) {
        (Some(w), Some(wo)) => Err(IdentError::MixedCommands {
            with: w.name.clone(),
            without: wo.name.clone(),
        }),
        (_, without) => Ok(without.is_some()),
    }
}

/// The control period of tracking logs: the median of each log's median reference period,
/// s. Every log must have [`crate::MIN_STEPS`] reference samples and a period.
pub(crate) fn reference_period_s(logs: &[FlightLog]) -> Result<f64, IdentError> {
    crate::fits::median_log_period_s(
        logs,
        |l| &l.reference_t_s,
        |l, samples| IdentError::ShortReference {
            log: l.name.clone(),
            samples,
        },
    )
}

/// Notes every key fitted from the commands as not identified, with why it needs them.
pub(crate) fn note_command_keys(d: &mut Decisions<'_>) {
    let why = |what: &str| format!("{NO_COMMANDS}: {what}");
    d.note_all(
        &ATTITUDE_KEYS,
        &why("the latency and the attitude loop are fitted from the attitude's response to the commands"),
    );
    let limit = why("the limit is the largest command seen");
    d.note("max_tilt_rad", limit.clone());
    match d.base.z_command() {
        ZCommand::VerticalVelocity => {
            let w = why(
                "the vertical loop is fitted from the response to the vertical-velocity command",
            );
            d.note_all(&["vertical_velocity_gain_1_s", "mass_factor"], &w);
            d.note("max_vertical_speed_m_s", limit);
        }
        ZCommand::Thrust => {
            d.note(
                "mass_kg",
                why("the mass is fitted from the balance of the thrust command"),
            );
            d.note("max_thrust_n", limit);
        }
    }
    for axis in ["x", "y", "z"] {
        d.note(
            format!("pid.{axis}"),
            why("the PID is fitted as the law from the errors to the commands"),
        );
    }
}

/// Whether the tracking logs have the attitude (the drag needs it); noted for the drag when
/// they have not.
pub(crate) fn has_attitude(logs: &[FlightLog], d: &mut Decisions<'_>) -> bool {
    let has = logs.iter().any(|l| l.attitude_rad.is_some());
    if !has {
        d.note(
            "drag_n_s_per_m",
            "the logs have no attitude measurement (no orientation in the pose)",
        );
    }
    has
}

/// The logged flight's mean |error| per axis over every resampled step, m (heading frame);
/// `None` without a step.
pub(crate) fn logged_mae_m(logs: &[FlightLog]) -> Option<[f64; 3]> {
    let errors: Vec<&[f64; 3]> = logs
        .iter()
        .flat_map(|l| &l.pid_segments)
        .flat_map(|s| &s.e_m)
        .collect();
    if errors.is_empty() {
        return None;
    }
    let n = errors.len() as f64;
    let mut m = [0.0; 3];
    for e in errors {
        for i in 0..3 {
            m[i] += e[i].abs() / n;
        }
    }
    Some(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ControlSegment;

    fn tracking(name: &str, n: usize) -> FlightLog {
        FlightLog {
            name: name.into(),
            no_commands: true,
            reference_t_s: (0..n).map(|k| k as f64 * 0.01).collect(),
            ..Default::default()
        }
    }

    #[test]
    fn logs_with_and_without_commands_together_are_refused() {
        let with = FlightLog {
            name: "a".into(),
            ..Default::default()
        };
        let e = all_without_commands(&[with, tracking("b", 300)]).unwrap_err();
        assert!(e.to_string().contains("b has no commands"), "{e}");
        assert_eq!(all_without_commands(&[tracking("b", 300)]), Ok(true));
    }

    #[test]
    fn a_tracking_log_is_timed_by_its_reference_and_needs_enough_of_it() {
        let p = reference_period_s(&[tracking("b", 300)]).unwrap();
        assert!((p - 0.01).abs() < 1e-12, "{p}");
        let e = reference_period_s(&[tracking("b", 50)]).unwrap_err();
        assert!(e.to_string().contains("50 reference samples"), "{e}");
    }

    #[test]
    fn the_logged_tracking_error_is_the_mean_absolute_error_per_axis() {
        let mut log = tracking("b", 0);
        log.pid_segments = vec![ControlSegment {
            e_m: vec![[0.1, -0.2, 0.0], [-0.3, 0.2, 0.4]],
            ..Default::default()
        }];
        let m = logged_mae_m(&[log]).unwrap();
        for (a, b) in m.iter().zip([0.2, 0.2, 0.2]) {
            assert!((a - b).abs() < 1e-12, "{m:?}");
        }
        assert_eq!(logged_mae_m(&[tracking("b", 0)]), None);
    }
}
