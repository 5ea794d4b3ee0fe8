//! A CSV flight in PX4's conventions (NED world, FRD body: positions `(y, x, -z)`, the
//! attitude quaternion of the FRD body in NED, pitch setpoints nose-up positive, vertical
//! speed down positive) is the same flight as `dnnctl fly`'s ENU/FLU CSV: `identify` finds the
//! same vehicle and PID from either (the attitude loop and latency need the measured roll
//! and pitch, which an NED CSV once lost).

use std::fs;
use std::path::{Path, PathBuf};

use dnnctl_frames::rotation::{euler_of, quaternion_from_euler};
use serde_json::Value;

use crate::util::identify::{identify, value, FITTED};
use crate::util::{fly_to, tempdir, write_file};

const NED_MAPPING: &str = r#"[csv]
time = "t"
frame = "ned"
position = ["x", "y", "z"]
velocity = ["vx", "vy", "vz"]
quaternion = ["qw", "qx", "qy", "qz"]
quaternion_scalar = "first"
reference_position = ["rx", "ry", "rz"]
reference_velocity = ["rvx", "rvy", "rvz"]
command = ["pitch_sp", "roll_sp", "vz_sp"]

[csv.fields]
pitch_sp = { sign = -1 }
vz_sp = { sign = -1 }
"#;

/// `fly`'s ENU/FLU CSV at `enu` rewritten in NED/FRD as `dir/ned.csv`.
fn to_ned(enu: &Path, dir: &Path) -> PathBuf {
    let text = fs::read_to_string(enu).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let mut out =
        String::from("t,x,y,z,vx,vy,vz,qw,qx,qy,qz,rx,ry,rz,rvx,rvy,rvz,pitch_sp,roll_sp,vz_sp\n");
    for line in lines {
        let c: Vec<f64> = line
            .split(',')
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        let v = |names: [&str; 3]| names.map(|n| c[col(n)]);
        let ned = |[x, y, z]: [f64; 3]| [y, x, -z];
        let q = [c[col("qx")], c[col("qy")], c[col("qz")], c[col("qw")]];
        // ENU/FLU ZYX (roll, pitch, yaw) is NED/FRD ZYX (roll, -pitch, pi/2 - yaw).
        let [roll, pitch, yaw] = euler_of(&q);
        let [x, y, z, w] = quaternion_from_euler(roll, -pitch, std::f64::consts::FRAC_PI_2 - yaw);
        let mut row = vec![c[col("t_s")]];
        row.extend(ned(v(["x_m", "y_m", "z_m"])));
        row.extend(ned(v(["vx_m_s", "vy_m_s", "vz_m_s"])));
        row.extend([w, x, y, z]);
        row.extend(ned(v(["ref_x_m", "ref_y_m", "ref_z_m"])));
        row.extend(ned(v(["ref_vx_m_s", "ref_vy_m_s", "ref_vz_m_s"])));
        row.extend([
            -c[col("cmd_pitch_rad")],
            c[col("cmd_roll_rad")],
            -c[col("cmd_vz_m_s")],
        ]);
        let cells: Vec<String> = row.iter().map(|x| x.to_string()).collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    write_file(dir, "ned.csv", &out)
}

#[test]
fn an_ned_frd_csv_identifies_the_vehicle_its_enu_twin_does() {
    let dir = tempdir();
    let d = dir.path();
    let enu = d.join("enu.csv");
    fly_to(&enu, &["--trajectory", "eight", "--hover", "2"]);
    let ned = to_ned(&enu, d);
    let map = write_file(d, "ned.toml", NED_MAPPING);
    let (da, db) = (d.join("a"), d.join("b"));
    fs::create_dir_all(&da).unwrap();
    fs::create_dir_all(&db).unwrap();
    let (_, from_enu) = identify(&da, &[enu], &[]);
    let m = map.to_string_lossy().into_owned();
    let (_, from_ned) = identify(&db, &[ned], &["--mapping", &m]);
    for key in FITTED {
        let (a, sa) = value(&from_enu, key);
        let (b, sb) = value(&from_ned, key);
        assert_eq!(sa, sb, "{key}: {from_ned:#}");
        assert!(
            (a - b).abs() <= 1e-6 * a.abs().max(1.0),
            "{key}: {a} vs {b}"
        );
    }
    assert_eq!(
        value(&from_ned, "latency_s").1,
        "identified",
        "{from_ned:#}"
    );
    let gains = |r: &Value| -> Vec<f64> {
        r["pid"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|f| ["kp", "ki", "kd"].map(|k| f[k].as_f64().unwrap()))
            .collect()
    };
    let (ga, gb) = (gains(&from_enu), gains(&from_ned));
    assert_eq!(ga.len(), gb.len());
    for (a, b) in ga.iter().zip(&gb) {
        assert!(
            (a - b).abs() <= 1e-6 * a.abs().max(1e-3),
            "{ga:?} vs {gb:?}"
        );
    }
}
