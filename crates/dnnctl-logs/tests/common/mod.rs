//! Synthetic flights for the crate's own tests (the interop Python is in `../interop/`).

use dnnctl_logs::flight::{CommandSample, ControlStep, OdomSample, PoseSample};

fn yaw_quat(yaw: f64) -> [f64; 4] {
    [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()]
}

/// A synthetic flight: a circle with yaw, poses at 240 Hz, control steps at 100 Hz.
pub fn synthetic_flight(seconds: f64) -> (Vec<PoseSample>, Vec<ControlStep>) {
    let mut poses = Vec::new();
    let n_pose = (seconds * 240.0) as usize;
    for i in 0..n_pose {
        let t = i as f64 / 240.0;
        poses.push(PoseSample {
            t_s: t,
            position_m: [t.cos(), t.sin(), 1.0 + 0.1 * t.sin()],
            orientation_xyzw: yaw_quat(0.3 * t),
        });
    }
    let mut steps = Vec::new();
    let n = (seconds * 100.0) as usize;
    for k in 0..n {
        let t = k as f64 / 100.0;
        let odom = |phase: f64, yaw: f64| OdomSample {
            t_s: t,
            position_m: [
                (t - phase).cos(),
                (t - phase).sin(),
                1.0 + 0.1 * (t - phase).sin(),
            ],
            orientation_xyzw: yaw_quat(yaw),
            velocity_world_m_s: [
                -(t - phase).sin(),
                (t - phase).cos(),
                0.1 * (t - phase).cos(),
            ],
            angular_velocity_body_rad_s: [0.01, -0.02, 0.3],
        };
        steps.push(ControlStep {
            estimate: odom(0.1, 0.3 * t),
            reference: odom(0.0, 0.0),
            command: CommandSample {
                t_s: t,
                pitch_rad: 0.1 * t.sin(),
                roll_rad: -0.1 * t.cos(),
                vertical_velocity_m_s: 0.02 * (3.0 * t).sin(),
                yaw_rate_rad_s: 0.3,
            },
            truth: odom(0.09, 0.3 * t + 0.001),
        });
    }
    (poses, steps)
}

/// Writes poses and steps interleaved in time order.
pub fn write_flight(
    w: &mut dnnctl_logs::Ros2McapWriter,
    poses: &[PoseSample],
    steps: &[ControlStep],
) {
    let mut i = 0;
    for s in steps {
        while i < poses.len() && poses[i].t_s <= s.command.t_s {
            w.pose(&poses[i]).unwrap();
            i += 1;
        }
        w.control_step(s).unwrap();
    }
    for p in &poses[i..] {
        w.pose(p).unwrap();
    }
}
