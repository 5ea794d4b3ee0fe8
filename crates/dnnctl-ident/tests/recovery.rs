//! Recovery on simulated vehicles, in process: fly the simulator with a vehicle that differs
//! from the built-in one, identify it from the flight, compare. (The CLI test does the same
//! through `dnnctl fly` logs.)

use dnnctl_ident::{identify, FlightLog, PidSegment};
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
        pid_segments: vec![PidSegment {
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
    }
}

#[test]
fn recovers_simulated_vehicles() {
    let cases: [(f64, f64, f64, f64, f64); 5] = [
        // latency_s, wn, zeta, drag, mass factor
        (0.02, 4.0, 0.5, 0.1, 0.8),
        (0.05, 8.0, 0.7, 0.2, 1.0),
        (0.08, 12.0, 0.9, 0.4, 1.2),
        (0.12, 15.0, 1.0, 0.3, 1.3),
        (0.035, 6.0, 0.6, 0.0, 0.9),
    ];
    let secs: f64 = std::env::var("SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(40.0);
    for (lat, wn, zeta, drag, mf) in cases {
        let mut c = SimConfig {
            duration_s: secs,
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
        let t0 = std::time::Instant::now();
        let r = identify(&logs, &Vehicle::builtin()).unwrap();
        let v = r.vehicle();
        println!(
            "true lat {lat} wn {wn} zeta {zeta} drag {drag} mf {mf} | got lat {:.4} wn {:.3} zeta {:.3} tau {:.4} drag {:.3} mf {:.3} kv {:.3} noise {:?} ({:?})",
            v.get("latency_s"),
            v.get("attitude_natural_frequency_rad_s"),
            v.get("attitude_damping_ratio"),
            v.get("motor_time_constant_s"),
            v.get("drag_n_s_per_m"),
            v.get("mass_factor"),
            v.get("vertical_velocity_gain_1_s"),
            r.position_noise_std_m,
            t0.elapsed()
        );
        println!("  pid {:?}", v.pid.as_ref().map(|p| p.gains));
        println!("  not {:?}", r.not_identified);
    }
}
