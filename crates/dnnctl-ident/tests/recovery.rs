//! Recovery on simulated vehicles, in process: fly the simulator with a vehicle that differs
//! from the built-in one, identify it from the flight, compare. (The CLI test does the same
//! through `dnnctl fly` logs.)

use dnnctl_ident::{identify, ControlSegment, FlightLog};
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sim::{simulate, SimConfig};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape};
use dnnctl_sim::vehicle::Vehicle;

fn log_of(config: &SimConfig, shape: Shape, plane: Plane, seed: u64) -> FlightLog {
    let traj = BuiltIn::new(shape, plane, [0.0, 0.0, 2.0], 2.0).unwrap();
    let config = SimConfig { seed, ..*config };
    let mut pid = Pid::new(
        PidGains::default(),
        &config.vehicle,
        1.0 / config.control_rate_hz,
    );
    let f = simulate(&config, &traj, &mut pid, &mut |_| {}).unwrap();
    let steps = &f.steps;
    FlightLog {
        name: format!("{seed}"),
        pose_t_s: steps.iter().map(|s| s.t_s).collect(),
        position_m: steps.iter().map(|s| s.estimate.position_m).collect(),
        attitude_rad: Some(steps.iter().map(|s| s.estimate.euler_rad).collect()),
        command_t_s: steps.iter().map(|s| s.t_s).collect(),
        command: steps
            .iter()
            .map(|s| {
                [
                    s.command.pitch_rad,
                    s.command.roll_rad,
                    s.command.vertical_velocity_m_s,
                ]
            })
            .collect(),
        pid_segments: vec![ControlSegment {
            t_s: steps.iter().map(|s| s.t_s).collect(),
            e_m: steps.iter().map(|s| s.error_m).collect(),
            edot_m_s: steps.iter().map(|s| s.error_rate_m_s).collect(),
            u: steps
                .iter()
                .map(|s| {
                    [
                        s.command.pitch_rad,
                        s.command.roll_rad,
                        s.command.vertical_velocity_m_s,
                    ]
                })
                .collect(),
        }],
        thrust_assumed: None,
        no_commands: false,
        reference_t_s: steps.iter().map(|s| s.t_s).collect(),
        reference_position_m: steps.iter().map(|s| s.reference.position_m).collect(),
    }
}

/// The same flight as a tracking log: pose (with the attitude) and reference, no commands.
fn tracking_of(log: FlightLog) -> FlightLog {
    let mut segments = log.pid_segments;
    for s in &mut segments {
        s.u.clear();
    }
    FlightLog {
        command_t_s: Vec::new(),
        command: Vec::new(),
        pid_segments: segments,
        no_commands: true,
        ..log
    }
}

fn eight_and_circle(c: &SimConfig) -> Vec<FlightLog> {
    let eight = Shape::Eight {
        size_m: 1.0,
        speed_m_s: 1.0,
    };
    let circle = Shape::Circle {
        radius_m: 1.0,
        speed_m_s: 1.0,
    };
    vec![
        log_of(c, eight, Plane::Xy, 1),
        log_of(c, circle, Plane::Xz, 2),
    ]
}

/// A tracking log of a vehicle away from the base: the latency, the loops, the limits and
/// the PID stay at the base's with the reason "log has no commands"; the control rate, the
/// drag (from the tilt and the velocity, no command in its fit) within 10 % and the logged
/// tracking error are had from pose and reference.
#[test]
fn a_tracking_log_gives_the_rate_the_drag_and_its_tracking_and_nothing_from_commands() {
    let drag = 0.4;
    let mut c = SimConfig {
        duration_s: 60.0,
        ..SimConfig::default()
    };
    c.latency_s = 0.08;
    c.inner.attitude_natural_frequency_rad_s = 12.0;
    c.disturbances.drag_n_s_per_m = drag;
    let logs: Vec<FlightLog> = eight_and_circle(&c).into_iter().map(tracking_of).collect();
    let base = Vehicle::builtin();
    let r = identify(&logs, &base).unwrap();
    assert!(r.no_commands);
    let v = r.vehicle();
    for k in [
        "latency_s",
        "attitude_natural_frequency_rad_s",
        "attitude_damping_ratio",
        "vertical_velocity_gain_1_s",
        "mass_factor",
        "max_tilt_rad",
        "max_vertical_speed_m_s",
    ] {
        assert_eq!(v.get(k), base.get(k), "{k}");
        let d = r.values.iter().find(|d| d.key == k).unwrap();
        assert_eq!(d.status, dnnctl_ident::Status::Base, "{k}");
        assert!(
            d.source.contains("log has no commands"),
            "{k}: {}",
            d.source
        );
    }
    for axis in ["pid.x", "pid.y", "pid.z"] {
        let why = &r.not_identified.iter().find(|(k, _)| k == axis).unwrap().1;
        assert!(why.contains("log has no commands"), "{axis}: {why}");
    }
    assert!(r.pid.is_empty() && v.pid.is_none());
    assert_eq!(v.get("control_rate_hz"), 100.0);
    let d = v.get("drag_n_s_per_m");
    assert!(
        (d - drag).abs() <= 0.1 * drag,
        "{:?}",
        v.values["drag_n_s_per_m"]
    );
    // The logged tracking error: the simulator's own mean |error| per axis.
    let mae = r.logged_tracking_mae_m.expect("the logged tracking error");
    let errors: Vec<[f64; 3]> = logs
        .iter()
        .flat_map(|l| l.pid_segments.iter().flat_map(|s| s.e_m.iter().copied()))
        .collect();
    for i in 0..3 {
        let want = errors.iter().map(|e| e[i].abs()).sum::<f64>() / errors.len() as f64;
        assert!((mae[i] - want).abs() < 1e-12 && want > 0.0, "{mae:?}");
    }
}

/// One vehicle away from the built-in one (the CLI test, `tests/identify.rs`, flies seven
/// through `dnnctl fly` logs): latency within one control step, the rest within 10 %.
#[test]
fn recovers_a_simulated_vehicle() {
    let (lat, wn, zeta, drag, mf) = (0.08, 12.0, 0.9, 0.4, 1.2);
    let mut c = SimConfig {
        duration_s: 60.0,
        ..SimConfig::default()
    };
    c.latency_s = lat;
    c.inner.attitude_natural_frequency_rad_s = wn;
    c.inner.attitude_damping_ratio = zeta;
    c.disturbances.drag_n_s_per_m = drag;
    c.disturbances.mass_factor = mf;
    let logs = eight_and_circle(&c);
    let r = identify(&logs, &Vehicle::builtin()).unwrap();
    let v = r.vehicle();
    assert!(
        (v.get("latency_s") - lat).abs() <= 0.01,
        "{:?}",
        v.values["latency_s"]
    );
    for (k, want) in [
        ("attitude_natural_frequency_rad_s", wn),
        ("attitude_damping_ratio", zeta),
        ("drag_n_s_per_m", drag),
        ("mass_factor", mf),
    ] {
        assert!(
            (v.get(k) - want).abs() <= 0.1 * want,
            "{k}: {:?}",
            v.values[k]
        );
    }
    let pid = v.pid.as_ref().expect("the PID is identified").gains;
    assert!(
        (pid.axes[0].kp - 0.12).abs() < 1e-3 && (pid.axes[0].kd - 0.38).abs() < 1e-3,
        "{pid:?}"
    );
}
