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
    let logs = vec![
        log_of(
            &c,
            Shape::Eight {
                size_m: 1.0,
                speed_m_s: 1.0,
            },
            Plane::Xy,
            1,
        ),
        log_of(
            &c,
            Shape::Circle {
                radius_m: 1.0,
                speed_m_s: 1.0,
            },
            Plane::Xz,
            2,
        ),
    ];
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
