//! The Python module on a thrust-commanded vehicle at 50 Hz (issue 21, item 2: "the C ABI and
//! the Python module follow it"): a DNN0 of the PX4 x500 file at `control_rate_hz` 50, its z
//! net commanding thrust in N, driven through the module told the vehicle's rate and z
//! command (`tests/python/controller_thrust_check.py`): shadow mode's commands on a 50 Hz
//! thrust log bit for bit, frozen and online (the C ABI's too, `tests/thrust_50hz.rs`), and
//! `evaluate`'s controller's on closed-loop 50 Hz flights of the x500; a wrong rate, a
//! vertical-velocity model on the thrust vehicle and the thrust model declared on a
//! vertical-velocity one refused with a `ValueError` naming both.

use dnnctl_online::Settings;
use dnnctl_sim::sim::SimConfig;
use dnnctl_sim::vehicle::Vehicle;

use crate::controller_out::{flight_csv, module_site};
use crate::python::{python, python_script};
use crate::util::identify::vehicle_file_from;
use crate::util::shadow::{shadow, shadow_cmd};
use crate::util::thrust::{fly_logs, ingest_and_pretrain, x500};
use crate::util::{ok, tempdir};

#[test]
fn the_python_module_on_a_50_hz_thrust_vehicle_commands_what_shadow_mode_and_evaluate_did() {
    let tmp = tempdir();
    let dir = tmp.path();
    let vehicle = vehicle_file_from(&x500(), dir, "x500_50hz", &[("control_rate_hz", 50.0)]);
    let logs = fly_logs(dir, &vehicle);
    let (_, model) = ingest_and_pretrain(dir, &logs, 3000, &vehicle);
    let reports = dir.join("reports");
    ok(&mut shadow_cmd("shadow", &model, &logs[0], &reports));

    let mut config = SimConfig::default();
    Vehicle::read(&vehicle).unwrap().apply(&mut config);
    assert_eq!(config.control_rate_hz, 50.0);
    let flights = [false, true].map(|online| {
        let path = dir.join(format!("x500_online_{online}.csv"));
        flight_csv(&model, Settings::default(), online, &config, &path);
        path
    });
    let hover_n = config.vehicle.mass_kg * config.vehicle.gravity_m_s2;
    let out = ok(python()
        .env("PYTHONPATH", module_site())
        .arg(python_script("controller_thrust_check.py"))
        .arg(&model)
        .arg(reports.join("shadow/steps.csv"))
        .args(&flights)
        // A vertical-velocity model: the Bebop's of the other Python test.
        .arg(&shadow().model)
        .arg(hover_n.to_string()));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    eprintln!("python module, thrust at 50 Hz: {summary}");
    assert!(
        summary["closed_loop_steps"].as_u64().unwrap() >= 1200,
        "{summary}"
    );
}
