//! Prints the PID's MAE on the paper's three test trajectories for given xy gains:
//! `cargo run --release -p dnnctl-sim --example calibrate -- KP KI KD [LATENCY_S [ATTITUDE_WN_RAD_S [MAX_TILT_DEG]]]`.

use dnnctl_sim::paper;
use dnnctl_sim::pid::{AxisGains, Pid, PidGains};
use dnnctl_sim::sim::{mean_position_error_m, simulate, SimConfig};
use dnnctl_sim::trajectory::{BuiltIn, Plane};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("a number"))
        .collect();
    let mut gains = PidGains::default();
    if args.len() >= 3 {
        let xy = AxisGains {
            kp: args[0],
            ki: args[1],
            kd: args[2],
            ..gains.axes[0]
        };
        gains.axes[0] = xy;
        gains.axes[1] = xy;
    }
    let mut config = SimConfig {
        duration_s: 125.0,
        ..SimConfig::default()
    };
    if args.len() >= 4 {
        config.latency_s = args[3];
    }
    if args.len() >= 5 {
        config.inner.attitude_natural_frequency_rad_s = args[4];
    }
    if args.len() >= 6 {
        config.vehicle.max_tilt_rad = args[5].to_radians();
    }
    let shapes = paper::test_set();
    for (name, shape) in shapes {
        let tr = BuiltIn::new(shape, Plane::Xy, [0.0, 0.0, 2.0], 5.0).unwrap();
        let mut maes = vec![];
        for seed in 1..=2 {
            let cfg = SimConfig { seed, ..config };
            let mut pid = Pid::new(gains, &cfg.vehicle, 0.01);
            let t0 = std::time::Instant::now();
            let f = simulate(&cfg, &tr, &mut pid, &mut |_| {}).unwrap();
            maes.push((
                mean_position_error_m(&f, 5.0).unwrap(),
                f.stop,
                t0.elapsed().as_secs_f64(),
            ));
        }
        println!("{name:12} {:?}", maes);
    }
}
