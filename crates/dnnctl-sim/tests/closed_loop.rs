//! The PID in closed loop: hover under noise, the paper's PID row, determinism, disturbances,
//! and every way a run stops.

use dnnctl_sim::controller::{Controller, Observation};
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sim::{mean_position_error_m, simulate, Flight, SimConfig, StopReason};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape, Trajectory};
use dnnctl_sim::wind::Disturbances;

fn fly(config: &SimConfig, tr: &dyn Trajectory) -> Flight {
    let mut pid = Pid::new(
        PidGains::default(),
        &config.vehicle,
        1.0 / config.control_rate_hz,
    );
    simulate(config, tr, &mut pid, &mut |_| {}).unwrap()
}

fn shape(s: Shape) -> BuiltIn {
    BuiltIn::new(s, Plane::Xy, [0.0, 0.0, 2.0], 5.0).unwrap()
}

#[test]
fn pid_holds_hover_under_noise() {
    let config = SimConfig {
        duration_s: 30.0,
        ..SimConfig::default()
    };
    let f = fly(&config, &shape(Shape::Hover));
    assert_eq!(f.stop, StopReason::Finished);
    let worst = f
        .steps
        .iter()
        .map(|s| {
            dnnctl_sim::math::norm(dnnctl_sim::math::sub(
                s.reference.position_m,
                s.truth.position_m,
            ))
        })
        .fold(0.0, f64::max);
    assert!(worst < 0.01, "hover error up to {worst} m");
    // The noise is really there: the estimate differs from the truth.
    let noisy = f
        .steps
        .iter()
        .filter(|s| s.estimate.position_m != s.truth.position_m)
        .count();
    assert!(noisy > f.steps.len() / 2);
}

/// The paper's PID row (Table: slow circle, fast circle, square) is 0.241, 0.632, 0.284 m;
/// the default vehicle and gains must come within 25 % of each, over 5 noise seeds.
#[test]
fn pid_mae_is_within_25_percent_of_the_paper() {
    let cases = [
        (
            Shape::Circle {
                radius_m: 1.0,
                speed_m_s: 1.0,
            },
            0.241,
        ),
        (
            Shape::Circle {
                radius_m: 1.0,
                speed_m_s: 2.0,
            },
            0.632,
        ),
        (
            Shape::Square {
                side_m: 2.0,
                speed_m_s: 1.0,
            },
            0.284,
        ),
    ];
    for (s, paper) in cases {
        let tr = shape(s);
        let mae: f64 = (1..=5)
            .map(|seed| {
                let f = fly(
                    &SimConfig {
                        duration_s: 125.0,
                        seed,
                        ..SimConfig::default()
                    },
                    &tr,
                );
                assert_eq!(f.stop, StopReason::Finished);
                mean_position_error_m(&f, 5.0).unwrap()
            })
            .sum::<f64>()
            / 5.0;
        let rel = (mae - paper).abs() / paper;
        assert!(
            rel <= 0.25,
            "{}: MAE {mae:.3} m vs the paper's {paper} m ({:.0} % off)",
            tr.name(),
            rel * 100.0
        );
    }
}

#[test]
fn same_seed_same_flight_other_seed_other_noise() {
    let config = SimConfig {
        duration_s: 20.0,
        ..SimConfig::default()
    };
    let tr = shape(Shape::Circle {
        radius_m: 1.0,
        speed_m_s: 1.0,
    });
    let (a, b) = (fly(&config, &tr), fly(&config, &tr));
    assert_eq!(a.steps, b.steps);
    assert_eq!(a.mocap, b.mocap);
    let c = fly(&SimConfig { seed: 2, ..config }, &tr);
    assert_ne!(a.mocap, c.mocap);
}

#[test]
fn rates_and_latency_are_as_configured() {
    let config = SimConfig {
        duration_s: 10.0,
        latency_s: 0.05,
        ..SimConfig::default()
    };
    let f = fly(
        &config,
        &shape(Shape::Circle {
            radius_m: 1.0,
            speed_m_s: 1.0,
        }),
    );
    assert_eq!(f.steps.len(), 1000);
    assert!((f.steps[1].t_s - 0.01).abs() < 1e-12);
    // 240 Hz motion capture from t = 0 to t = 10 s inclusive.
    assert_eq!(f.mocap.len(), 2401);
    assert!((f.mocap[240].t_s - 1.0).abs() < 1e-12);
}

/// A controller that commands a fixed pitch from t = 1 s on, to see the latency in the response.
struct StepPitch;
impl Controller for StepPitch {
    fn command(&mut self, obs: &Observation) -> [f64; 3] {
        [if obs.t_s >= 1.0 { 0.1 } else { 0.0 }, 0.0, 0.0]
    }
}

#[test]
fn latency_delays_the_response() {
    let tr = shape(Shape::Hover);
    let first_move = |latency_s: f64| {
        let config = SimConfig {
            duration_s: 2.0,
            latency_s,
            sensing: dnnctl_sim::sensors::SensingConfig {
                position_noise_std_m: 0.0,
                attitude_noise_std_rad: 0.0,
                ..Default::default()
            },
            ..SimConfig::default()
        };
        let f = simulate(&config, &tr, &mut StepPitch, &mut |_| {}).unwrap();
        f.steps
            .iter()
            .find(|s| s.truth.euler_rad[1] > 1e-4)
            .map(|s| s.t_s)
            .unwrap()
    };
    let (fast, slow) = (first_move(0.0), first_move(0.2));
    assert!((slow - fast - 0.2).abs() < 0.011, "{fast} {slow}");
}

#[test]
fn pid_survives_mass_mismatch_and_wind() {
    let config = SimConfig {
        duration_s: 60.0,
        disturbances: Disturbances {
            drag_n_s_per_m: 0.2,
            wind_mean_m_s: [1.0, 0.0, 0.0],
            gust_std_m_s: 0.15,
            mass_factor: 1.3,
            ..Disturbances::default()
        },
        ..SimConfig::default()
    };
    let f = fly(
        &config,
        &shape(Shape::Circle {
            radius_m: 1.0,
            speed_m_s: 1.0,
        }),
    );
    assert_eq!(f.stop, StopReason::Finished);
    assert!(mean_position_error_m(&f, 20.0).unwrap() < 0.6);
}

#[test]
fn a_heavy_payload_crashes_the_vehicle() {
    let config = SimConfig {
        duration_s: 30.0,
        disturbances: Disturbances {
            payload: Some((6.0, 2.0)),
            ..Disturbances::default()
        },
        ..SimConfig::default()
    };
    let f = fly(&config, &shape(Shape::Hover));
    assert!(
        matches!(f.stop, StopReason::Crashed { t_s, .. } if t_s > 6.0),
        "{:?}",
        f.stop
    );
}

/// A payload dropped mid-flight: the flight is the one that keeps it until the drop, and
/// after it the lighter vehicle climbs above the reference (the controller, told nothing,
/// still holds the loaded vehicle's thrust), where the one that keeps it does not.
#[test]
fn a_dropped_payload_leaves_the_vehicle_lighter() {
    let kept = SimConfig {
        duration_s: 20.0,
        disturbances: Disturbances {
            payload: Some((6.0, 0.15)),
            ..Disturbances::default()
        },
        ..SimConfig::default()
    };
    let mut dropped = kept;
    dropped.disturbances.payload_drop_s = Some(12.0);
    let hover = shape(Shape::Hover);
    let (a, b) = (fly(&kept, &hover), fly(&dropped, &hover));
    assert_eq!(a.stop, StopReason::Finished);
    assert_eq!(b.stop, StopReason::Finished);
    let before = |f: &Flight| -> Vec<[f64; 3]> {
        f.steps
            .iter()
            .filter(|s| s.t_s < 12.0)
            .map(|s| s.truth.position_m)
            .collect()
    };
    assert_eq!(before(&a), before(&b));
    let highest_above_m = |f: &Flight| {
        f.steps
            .iter()
            .filter(|s| (12.0..15.0).contains(&s.t_s))
            .map(|s| s.truth.position_m[2] - s.reference.position_m[2])
            .fold(f64::NEG_INFINITY, f64::max)
    };
    assert!(
        highest_above_m(&b) > highest_above_m(&a) + 0.01,
        "{} vs {}",
        highest_above_m(&b),
        highest_above_m(&a)
    );
}

#[test]
fn a_far_reference_leaves_the_flight_box() {
    let config = SimConfig {
        duration_s: 60.0,
        flight_box_m: [5.0, 5.0, 10.0],
        ..SimConfig::default()
    };
    let f = fly(
        &config,
        &shape(Shape::Circle {
            radius_m: 8.0,
            speed_m_s: 1.0,
        }),
    );
    assert!(
        matches!(f.stop, StopReason::LeftFlightBox { .. }),
        "{:?}",
        f.stop
    );
}

struct Nan;
impl Controller for Nan {
    fn command(&mut self, _: &Observation) -> [f64; 3] {
        [f64::NAN, f64::INFINITY, f64::NAN]
    }
}

#[test]
fn non_finite_commands_are_clamped_not_propagated() {
    let config = SimConfig {
        duration_s: 5.0,
        ..SimConfig::default()
    };
    let f = simulate(&config, &shape(Shape::Hover), &mut Nan, &mut |_| {}).unwrap();
    assert_eq!(f.stop, StopReason::Finished);
    assert!(f.steps.iter().all(|s| s.command.pitch_rad == 0.0));
}

#[test]
fn invalid_settings_are_refused_with_the_setting_named() {
    let e = simulate(
        &SimConfig {
            control_rate_hz: 300.0,
            ..SimConfig::default()
        },
        &shape(Shape::Hover),
        &mut Nan,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("must divide the physics rate"),
        "{e}"
    );
    let e = SimConfig {
        latency_s: -1.0,
        ..SimConfig::default()
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("latency"), "{e}");
}
