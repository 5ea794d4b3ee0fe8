//! The Crazyflie file's fast attitude loop identified (issue 21): three 60 s flights of
//! `data/vehicles/crazyflie2.toml` at 50 Hz (30 g, 6 mN s/m of drag, 40 ms of latency; its wn
//! 20 rad/s, zeta 0.8, behind a 20 ms rotor lag and a 200 deg/s body-rate limit), identified
//! on that base: the latency within a control step, wn, zeta, the mass and the drag within
//! 10 %. Without the rate limit in the attitude model wn came out 16.06 rad/s (20 % low,
//! docs/vehicles.md).

use crate::util::identify::{identify, vehicle_file_from};
use crate::util::thrust::{assert_identified, fly_logs};
use crate::util::*;

#[test]
fn the_crazyflies_attitude_loop_is_identified_within_10_percent_at_50_hz() {
    let dir = tempdir();
    let d = dir.path();
    let base = repo_root().join("data/vehicles/crazyflie2.toml");
    let truth = vehicle_file_from(
        &base,
        d,
        "truth",
        &[
            ("mass_kg", 0.030),
            ("drag_n_s_per_m", 0.006),
            ("latency_s", 0.04),
            ("control_rate_hz", 50.0),
        ],
    );
    let logs = fly_logs(d, &truth);
    let (_, report) = identify(d, &logs, &["--base", base.to_str().unwrap()]);
    let want = [
        ("attitude_natural_frequency_rad_s", 20.0),
        ("attitude_damping_ratio", 0.8),
        ("mass_kg", 0.030),
        ("drag_n_s_per_m", 0.006),
    ];
    assert_identified(
        &report,
        "on the Crazyflie at 50 Hz",
        (0.04, 1.0 / 50.0),
        &want,
    );
}
