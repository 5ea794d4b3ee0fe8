//! `dnnctl ingest` on CSV exports through a mapping file, as third-party tools write them: a
//! Crazyflie-style log (ms ticks, degrees, a sign flip, on-ground rows filtered out, an empty
//! cell, a cut last row) and a folder of pyulog's `ulog2csv` (one CSV per topic, NED, joined
//! on their time columns). The numbers are checked against an independent pandas computation
//! (`tests/python/expected_csv.py`); dropouts and gaps are counted; `--strict` refuses them;
//! degrees mapped as radians give a warning. And vicon_bridge's pose type,
//! `geometry_msgs/TransformStamped`, read with its rotation.

use std::path::Path;

use serde_json::Value;

use crate::logs::assert_matches;
use crate::python::{python, python_script};
use crate::util::{
    crazyflie_mapping, dnnctl, fails, ingest_cmd, manifest, ok, stderr, tempdir, write_file,
};

const N: usize = 1000;

fn expected(kind: &str, log: &Path, ds: &Path) -> Value {
    let out = ok(python()
        .arg(python_script("expected_csv.py"))
        .arg(kind)
        .arg(log)
        .arg(ds)
        .args(["--n", &N.to_string()]));
    serde_json::from_slice(&out.stdout).expect("json from expected_csv.py")
}

#[test]
fn crazyflie_csv_through_a_mapping_matches_an_independent_computation() {
    let dir = tempdir();
    let d = dir.path();
    let log = d.join("cf.csv");
    ok(python()
        .arg(python_script("make_csv_exports.py"))
        .arg("crazyflie")
        .arg(&log));
    let map = write_file(d, "cf.toml", &crazyflie_mapping(true));
    let ds = d.join("cf.parquet");
    let out = ok(&mut ingest_cmd(
        &log,
        Some(&map),
        &ds,
        &["--samples-per-axis", &N.to_string()],
    ));
    let err = stderr(&out);
    assert!(err.contains("line 1002, column stateX"), "{err}");
    assert_matches(&expected("crazyflie", &log, &ds), N);
    let l = &manifest(&ds)["logs"][0];
    assert_eq!(
        l["gaps"]["rows left out by where = \"target_z > 0.2\""],
        200
    );
    assert_eq!(
        l["lost_messages"]["rows with an empty or NaN cell in column stateX"],
        1
    );
    assert_eq!(
        l["lost_messages"]["a last line without a line end (the file is cut)"],
        1
    );
    assert!(!l["warnings"].to_string().contains("unit = "), "{l}");
    // The same degrees mapped as radians: it reads, with a warning.
    let wrong = write_file(d, "wrong.toml", &crazyflie_mapping(false));
    let out = ok(&mut ingest_cmd(
        &log,
        Some(&wrong),
        &d.join("wrong.parquet"),
        &["--samples-per-axis", &N.to_string()],
    ));
    assert!(
        stderr(&out).contains("the pitch (x axis) command reaches")
            && stderr(&out).contains("give the column unit = \"deg\""),
        "{}",
        stderr(&out)
    );
    // --strict refuses the cut row, and in a file ending with a line end the empty cell,
    // naming the line (and column); nothing is written.
    let mut whole = std::fs::read(&log).unwrap();
    whole.push(b'\n');
    let ended = d.join("ended.csv");
    std::fs::write(&ended, whole).unwrap();
    let strict = d.join("strict.parquet");
    for (file, want) in [
        (&log, "line 3001: the last line has no line end"),
        (&ended, "line 1002, column stateX: expected a finite number"),
    ] {
        let out = fails(&mut ingest_cmd(
            file,
            Some(&map),
            &strict,
            &["--samples-per-axis", &N.to_string(), "--strict"],
        ));
        assert!(stderr(&out).contains(want), "{want}: {}", stderr(&out));
        assert!(!strict.exists());
    }
}

const ULOG2CSV_MAPPING: &str = r#"[csv]
time = "timestamp"
time_unit = "us"
frame = "ned"
position = ["vehicle_local_position_0:x", "vehicle_local_position_0:y", "vehicle_local_position_0:z"]
velocity = ["vehicle_local_position_0:vx", "vehicle_local_position_0:vy", "vehicle_local_position_0:vz"]
yaw = "vehicle_local_position_0:heading"
reference_position = ["trajectory_setpoint_0:position[0]", "trajectory_setpoint_0:position[1]", "trajectory_setpoint_0:position[2]"]
reference_velocity = ["trajectory_setpoint_0:velocity[0]", "trajectory_setpoint_0:velocity[1]", "trajectory_setpoint_0:velocity[2]"]
command = ["vehicle_attitude_setpoint_0:pitch_body", "vehicle_attitude_setpoint_0:roll_body", "vehicle_local_position_setpoint_0:vz"]
where = "vehicle_local_position_0:xy_valid == 1 and vehicle_local_position_0:z_valid == 1"

[csv.fields]
"vehicle_attitude_setpoint_0:pitch_body" = { sign = -1 }
"vehicle_local_position_setpoint_0:vz" = { sign = -1 }
"#;

#[test]
fn ulog2csv_folder_is_one_flight_joined_on_time() {
    let dir = tempdir();
    let d = dir.path();
    let ulg = d.join("flight.ulg");
    ok(python().arg(python_script("make_ulog.py")).arg(&ulg));
    let folder = d.join("csv");
    ok(python()
        .arg(python_script("make_csv_exports.py"))
        .arg("ulog2csv")
        .arg(&ulg)
        .arg(&folder));
    let map = write_file(d, "px4.toml", ULOG2CSV_MAPPING);
    let ds = d.join("px4.parquet");
    let out = ok(&mut ingest_cmd(
        &folder,
        Some(&map),
        &ds,
        &["--samples-per-axis", &N.to_string()],
    ));
    let err = stderr(&out);
    assert!(
        err.contains("csv: "),
        "one log, named after the folder: {err}"
    );
    assert_matches(&expected("ulog2csv", &folder, &ds), N);
    let m = manifest(&ds);
    assert_eq!(m["logs"].as_array().unwrap().len(), 1);
    let l = &m["logs"][0];
    assert_eq!(
        l["pose"]["source"],
        "flight_vehicle_local_position_0.csv:x,y,z,vx,vy,vz,heading"
    );
    // The NaN setpoints of the manual stretch (12 to 15 s) are counted, as is the 400 ms
    // logger dropout (a time jump in every topic's file).
    assert_eq!(
        l["lost_messages"]["rows with an empty or NaN cell in column position[0]"],
        150
    );
    assert!(l["gaps"]
        .to_string()
        .contains("time jumps in flight_vehicle_local_position_0.csv"));
    for (axis, sign) in [("x", 1), ("y", -1), ("z", 1)] {
        assert_eq!(m["axes"][axis]["control_sign"], sign, "axis {axis}");
    }
}

#[test]
fn evaluate_reads_a_log_with_the_same_source_options_as_ingest() {
    let dir = tempdir();
    let d = dir.path();
    let log = d.join("cf.csv");
    ok(python()
        .arg(python_script("make_csv_exports.py"))
        .arg("crazyflie")
        .arg(&log));
    let map = write_file(d, "cf.toml", &crazyflie_mapping(true));
    let ulg = d.join("flight.ulg");
    ok(python().arg(python_script("make_ulog.py")).arg(&ulg));
    let shadow = |name: &str, log: &Path, extra: &[&std::ffi::OsStr]| -> Value {
        ok(dnnctl()
            .args([
                "--quiet",
                "evaluate",
                "--open-loop",
                "--name",
                name,
                "--model",
            ])
            .arg(crate::util::model())
            .arg("--log")
            .arg(log)
            .arg("--reports")
            .arg(d.join("reports"))
            .args(extra));
        let p = d.join("reports").join(name).join("shadow.json");
        serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
    };
    let cf = shadow("cf", &log, &["--mapping".as_ref(), map.as_os_str()]);
    let px4 = shadow(
        "px4",
        &ulg,
        &[
            "--reference-topic".as_ref(),
            "vehicle_local_position_setpoint".as_ref(),
        ],
    );
    for s in [&cf, &px4] {
        assert!(s["axes"][0]["steps"].as_u64().unwrap() > 1000, "{s}");
    }
    // The source options read a log: without --log they are refused.
    let out = fails(
        dnnctl()
            .args(["evaluate", "--model"])
            .arg(crate::util::model())
            .arg("--mapping")
            .arg(&map)
            .arg("--reports")
            .arg(d.join("r2")),
    );
    assert!(stderr(&out).contains("give --log FILE"), "{}", stderr(&out));
}

#[test]
fn vicon_bridge_transform_stamped_is_read_with_its_rotation() {
    let dir = tempdir();
    let d = dir.path();
    let log = d.join("vicon.mcap");
    ok(python()
        .arg(python_script("make_logs.py"))
        .arg("transform")
        .arg(&log));
    let ds = d.join("vicon.parquet");
    let out = ok(&mut ingest_cmd(
        &log,
        None,
        &ds,
        &["--samples-per-axis", &N.to_string()],
    ));
    let err = stderr(&out);
    assert!(!err.contains("taken as 0"), "the rotation is read: {err}");
    let out = ok(python()
        .arg(python_script("expected_dataset.py"))
        .arg(&log)
        .arg(&ds)
        .args(["--pose", "/vicon/quad/quad", "--reference", "/setpoint"])
        .args([
            "--command",
            "/control/cmd",
            "--time",
            "header",
            "--n",
            &N.to_string(),
        ]));
    let rep: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_matches(&rep, N);
    let m = manifest(&ds);
    assert_eq!(
        m["logs"][0]["pose"]["schema"],
        "geometry_msgs/msg/TransformStamped"
    );
}
