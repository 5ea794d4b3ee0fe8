//! Thrust-commanded vehicles (`z_command = "thrust"`): the base vehicle files beside the
//! built-in one read, hover on the hover thrust, fly the paper's slow circle with the PID's z
//! loop commanding thrust, clamp the thrust to the vehicle's limits, and a vertical-velocity
//! vehicle still takes m/s.

use std::path::{Path, PathBuf};

use dnnctl_sim::controller::{Controller, Observation};
use dnnctl_sim::params::ZCommand;
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sim::{mean_position_error_m, simulate, Flight, SimConfig, StopReason};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape, Trajectory};
use dnnctl_sim::vehicle::Vehicle;

fn base(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../data/vehicles/{name}.toml"))
}

fn config_of(name: &str, duration_s: f64) -> SimConfig {
    let mut c = SimConfig {
        duration_s,
        ..SimConfig::default()
    };
    Vehicle::read(&base(name)).unwrap().apply(&mut c);
    c
}

fn fly(config: &SimConfig, tr: &dyn Trajectory, c: &mut dyn Controller) -> Flight {
    simulate(config, tr, c, &mut |_| {}).unwrap()
}

fn pid(config: &SimConfig) -> Pid {
    Pid::new(
        PidGains::for_vehicle(&config.vehicle),
        &config.vehicle,
        1.0 / config.control_rate_hz,
    )
}

fn shape(s: Shape) -> BuiltIn {
    BuiltIn::new(s, Plane::Xy, [0.0, 0.0, 2.0], 5.0).unwrap()
}

#[test]
fn the_base_files_are_thrust_commanded_and_can_lift_themselves() {
    for (name, mass_kg) in [("crazyflie2", 0.027), ("px4_x500", 2.0)] {
        let v = Vehicle::read(&base(name)).unwrap();
        assert_eq!(v.z_command(), ZCommand::Thrust, "{name}");
        assert_eq!(v.get("mass_kg"), mass_kg, "{name}");
        let ratio = v.get("max_thrust_n") / (v.get("mass_kg") * v.get("gravity_m_s2"));
        assert!(
            (1.5..2.5).contains(&ratio),
            "{name}: thrust-to-weight {ratio}"
        );
        // Written and read back the same, z_command included.
        let back = Vehicle::parse(&v.to_toml(&[]), Path::new("back.toml")).unwrap();
        assert_eq!(back, v, "{name}");
    }
}

/// A controller that always commands the same z (and level attitude).
struct Constant(f64);

impl Controller for Constant {
    fn command(&mut self, _: &Observation) -> [f64; 3] {
        [0.0, 0.0, self.0]
    }
}

fn climb_m(f: &Flight) -> f64 {
    let last = f.steps.last().unwrap();
    last.truth.position_m[2] - f.steps[0].truth.position_m[2]
}

#[test]
fn the_hover_thrust_holds_and_more_or_less_climbs_or_sinks() {
    let c = config_of("px4_x500", 2.0);
    let hover = c.vehicle.hover_thrust_n();
    let tr = shape(Shape::Hover);
    let held = fly(&c, &tr, &mut Constant(hover));
    assert!(climb_m(&held).abs() < 1e-3, "{}", climb_m(&held));
    // 10 % over the weight for 2 s (minus the latency and the rotor lag): about
    // 0.1 g t^2 / 2 = 1.9 m up; as much under, as much down.
    let up = climb_m(&fly(&c, &tr, &mut Constant(1.1 * hover)));
    let down = climb_m(&fly(&c, &tr, &mut Constant(0.9 * hover)));
    eprintln!("up {up:.4} m, down {down:.4} m");
    assert!(
        (1.5..2.0).contains(&up) && (-2.0..-1.5).contains(&down),
        "{up} {down}"
    );
    // Above the vehicle's maximum: clamped to it (1.74 g: 0.74 g t^2 / 2, not 5 g).
    let f = fly(&c, &tr, &mut Constant(10.0 * hover));
    assert!(f
        .steps
        .iter()
        .all(|s| s.command.vertical_velocity_m_s == c.vehicle.max_thrust_n));
    assert!((12.0..15.0).contains(&climb_m(&f)), "{}", climb_m(&f));
}

#[test]
fn the_pid_flies_the_slow_circle_on_thrust() {
    let circle = shape(Shape::Circle {
        radius_m: 1.0,
        speed_m_s: 1.0,
    });
    for name in ["crazyflie2", "px4_x500"] {
        let c = config_of(name, 60.0);
        let f = fly(&c, &circle, &mut pid(&c));
        assert_eq!(f.stop, StopReason::Finished, "{name}");
        let mae = mean_position_error_m(&f, 5.0).unwrap();
        eprintln!("{name}: MAE {mae:.4} m");
        // The built-in vehicle's PID flies it at 0.275 m.
        assert!(mae.is_finite() && mae < 0.4, "{name}: MAE {mae}");
        let hover = c.vehicle.hover_thrust_n();
        let thrusts: Vec<f64> = f
            .steps
            .iter()
            .map(|s| s.command.vertical_velocity_m_s)
            .collect();
        let mean = thrusts.iter().sum::<f64>() / thrusts.len() as f64;
        // The z command is a thrust about the hover thrust (more for the tilt), not m/s.
        assert!(
            (mean / hover - 1.03).abs() < 0.05,
            "{name}: {mean} N, hover {hover} N"
        );
    }
}

#[test]
fn a_vertical_velocity_vehicle_still_takes_m_s() {
    let c = SimConfig {
        duration_s: 2.0,
        ..SimConfig::default()
    };
    assert_eq!(c.vehicle.z_command, ZCommand::VerticalVelocity);
    assert_eq!(PidGains::for_vehicle(&c.vehicle), PidGains::default());
    // 0.5 m/s for 2 s (after the latency and the loop's lag): about 0.8 m up.
    let up = climb_m(&fly(&c, &shape(Shape::Hover), &mut Constant(0.5)));
    assert!((0.6..1.0).contains(&up), "{up}");
}
