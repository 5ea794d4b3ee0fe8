//! Tests of vehicle files (`--vehicle`) and `dnnctl identify`: recovery of simulated vehicles
//! from their own `fly` logs (MCAP and CSV), the closed loop on the identified vehicle,
//! `--validate`, and bad input. (From third-party logs: `tests/interop/identify.rs`.)

use std::fs;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::util::identify::{identify, value, vehicle_file, TRUTH};
use crate::util::*;

/// Two of the training-set trajectories (the eight in xy as MCAP, the circle in xz as CSV),
/// 60 s each: enough excitation for every fit, seconds to fly and identify.
fn fly_logs(dir: &Path, vehicle: &Path) -> [PathBuf; 2] {
    let eight = dir.join("eight.mcap");
    let circle = dir.join("circle.csv");
    for (out, shape, plane, seed) in [(&eight, "eight", "xy", "1"), (&circle, "circle", "xz", "2")]
    {
        ok(dnnctl()
            .args([
                "--quiet",
                "fly",
                "--trajectory",
                shape,
                "--plane",
                plane,
                "--duration",
                "60",
                "--hover",
                "2",
            ])
            .args(["--seed", seed, "--vehicle"])
            .arg(vehicle)
            .arg("-o")
            .arg(out));
    }
    [eight, circle]
}

/// Seven vehicles across the ranges (latency 0.02-0.12 s, natural frequency 4-15
/// rad/s, damping 0.5-1.0, drag 0-0.4 N s/m, mass factor 0.8-1.3), each identified from its
/// own logs: latency within one control step, the others within 10 % (drag within 0.02 N s/m
/// when it is zero).
#[test]
fn identify_recovers_seven_simulated_vehicles() {
    let cases: [[f64; 5]; 7] = [
        // latency_s, wn, zeta, drag, mass factor
        [0.02, 8.0, 0.7, 0.1, 0.8],
        [0.1, 4.0, 1.0, 0.2, 1.1],
        [0.08, 12.0, 0.9, 0.4, 1.2],
        [0.12, 15.0, 1.0, 0.3, 1.3],
        [0.035, 6.0, 0.5, 0.0, 0.9],
        // The slow, lightly damped corner, where the latency once came out 2.4-2.7 steps late.
        [0.02, 4.0, 0.5, 0.1, 1.0],
        [0.05, 4.0, 0.6, 0.2, 1.1],
    ];
    for (i, [lat, wn, zeta, drag, mf]) in cases.into_iter().enumerate() {
        let dir = tempdir();
        let truth = vehicle_file(
            dir.path(),
            &format!("true{i}"),
            &[
                ("latency_s", lat),
                ("attitude_natural_frequency_rad_s", wn),
                ("attitude_damping_ratio", zeta),
                ("drag_n_s_per_m", drag),
                ("mass_factor", mf),
            ],
        );
        let logs = fly_logs(dir.path(), &truth);
        let (out, report) = identify(dir.path(), &logs, &[]);
        let got = |k: &str| {
            let (v, status) = value(&report, k);
            assert_eq!(status, "identified", "{k} in case {i}: {report:#}");
            v
        };
        let case = format!(
            "case {i} (latency {lat}, wn {wn}, zeta {zeta}, drag {drag}, mass factor {mf})"
        );
        let l = got("latency_s");
        assert!((l - lat).abs() <= 0.01 + 1e-9, "{case}: latency {l}");
        for (k, want) in [
            ("attitude_natural_frequency_rad_s", wn),
            ("attitude_damping_ratio", zeta),
            ("mass_factor", mf),
        ] {
            let v = got(k);
            assert!((v - want).abs() <= 0.1 * want, "{case}: {k} {v}");
        }
        // No drag: the fit gives a value about zero, of either sign; a negative drag is
        // refused (the base's 0 stands).
        let (d, status) = value(&report, "drag_n_s_per_m");
        if drag > 0.0 {
            assert_eq!(status, "identified", "{case}: {report:#}");
        }
        assert!(
            (d - drag).abs() <= (0.1 * drag).max(0.02),
            "{case}: drag {d}"
        );
        // The vehicle file reads back and flies.
        let text = fs::read_to_string(&out).unwrap();
        assert!(!text.to_lowercase().contains("nan"), "{text}");
        assert!(text.contains("[pid]"), "{text}");
        for f in [
            "identified.identify.md",
            "identified.identify.json",
            "identified.identify.svg",
        ] {
            assert!(dir.path().join(f).is_file(), "{f}");
        }
    }
}

/// The PID row of `evaluate` on the paper's test set: on the identified vehicle with the
/// identified PID against the true vehicle with the PID that really flew, within 10 % per
/// trajectory. `--validate` reports the simulated error beside the recorded one.
#[test]
fn the_closed_loop_on_the_identified_vehicle_matches_the_true_one() {
    let dir = tempdir();
    let truth = vehicle_file(dir.path(), "true", &TRUTH);
    let logs = fly_logs(dir.path(), &truth);
    let (identified, report) = identify(dir.path(), &logs, &["--validate"]);
    let rows = report["validation"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{report:#}");
    for r in rows {
        for axis in 0..3 {
            let rec = r["recorded_mae_m"][axis].as_f64().unwrap();
            let sim = r["simulated_mae_m"][axis].as_f64().unwrap();
            assert!(
                (sim - rec).abs() <= 0.25 * rec + 0.003,
                "axis {axis}: {r:#}"
            );
        }
    }
    assert!(dir.path().join("identified.validate.svg").is_file());
    let pid_mae = |vehicle: &Path, name: &str, pid_from: bool| -> Vec<(String, f64)> {
        let mut cmd = dnnctl();
        cmd.args([
            "--quiet",
            "evaluate",
            "--json",
            "--duration",
            "30",
            "--repetitions",
            "1",
            "--name",
            name,
        ])
        .arg("--model")
        .arg(crate::util::model())
        .arg("--reports")
        .arg(dir.path().join("reports"))
        .arg("--vehicle")
        .arg(vehicle);
        crate::util::cached(&mut cmd);
        if pid_from {
            cmd.arg("--pid-from").arg(vehicle);
        }
        let out = ok(&mut cmd);
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        v["groups"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|g| g["controller"] == "PID")
            .map(|g| {
                (
                    g["trajectory"].as_str().unwrap().to_string(),
                    g["mae_m"]["mean"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let want = pid_mae(&truth, "true", false);
    let got = pid_mae(&identified, "identified", true);
    assert_eq!(want.len(), 3);
    for ((t, a), (_, b)) in want.iter().zip(&got) {
        assert!(
            (b - a).abs() <= 0.1 * a,
            "{t}: PID MAE {b} on the identified vehicle, {a} on the true one"
        );
    }
}

#[test]
fn bad_vehicle_files_name_the_key_and_the_file() {
    let dir = tempdir();
    let builtin = fs::read_to_string(repo_root().join("data/vehicles/bebop2.toml")).unwrap();
    let cases = [
        (
            "negative",
            builtin.replace("mass_kg = { value = 0.5", "mass_kg = { value = -0.5"),
            "mass_kg",
        ),
        (
            "unknown",
            format!("{builtin}\nrotor_count = {{ value = 4, source = \"x\" }}\n"),
            "rotor_count",
        ),
        (
            "missing",
            builtin
                .lines()
                .filter(|l| !l.starts_with("latency_s"))
                .collect::<Vec<_>>()
                .join("\n"),
            "latency_s",
        ),
        (
            "nan",
            builtin.replace(
                "drag_n_s_per_m = { value = 0.0",
                "drag_n_s_per_m = { value = nan",
            ),
            "drag_n_s_per_m",
        ),
    ];
    for (name, text, key) in cases {
        let p = dir.path().join(format!("{name}.toml"));
        fs::write(&p, text).unwrap();
        let out = fails(
            dnnctl()
                .args(["--quiet", "fly", "--duration", "1", "--vehicle"])
                .arg(&p)
                .arg("-o")
                .arg(dir.path().join("x.mcap")),
        );
        let e = stderr(&out);
        assert!(
            e.contains(key) && e.contains(&format!("{name}.toml")),
            "{name}: {e}"
        );
        assert!(!e.contains("panicked"), "{e}");
    }
    assert!(!dir.path().join("x.mcap").exists());
    let out = fails(
        dnnctl()
            .args(["--quiet", "fly", "--duration", "1", "--pid-from"])
            .arg(repo_root().join("data/vehicles/bebop2.toml"))
            .arg("-o")
            .arg(dir.path().join("x.mcap")),
    );
    assert!(stderr(&out).contains("no [pid] table"), "{}", stderr(&out));
}

/// A log without attitude: what needs it is left at the base's, and the report says why; a
/// constant command: nothing to identify, a clear error, no file.
#[test]
fn identify_says_what_it_cannot_identify_and_why() {
    let dir = tempdir();
    let log = dir.path().join("f.csv");
    ok(dnnctl()
        .args([
            "--quiet",
            "fly",
            "--trajectory",
            "eight",
            "--duration",
            "30",
            "--hover",
            "2",
            "-o",
        ])
        .arg(&log));
    let mapping = dir.path().join("no_attitude.toml");
    fs::write(
        &mapping,
        "[csv]\ntime = \"t_s\"\nposition = [\"x_m\", \"y_m\", \"z_m\"]\nvelocity = [\"vx_m_s\", \"vy_m_s\", \"vz_m_s\"]\n\
         reference_position = [\"ref_x_m\", \"ref_y_m\", \"ref_z_m\"]\ncommand = [\"cmd_pitch_rad\", \"cmd_roll_rad\", \"cmd_vz_m_s\"]\n",
    )
    .unwrap();
    let out = ok(dnnctl()
        .args(["identify", "--json"])
        .arg(&log)
        .arg("--mapping")
        .arg(&mapping)
        .arg("-o")
        .arg(dir.path().join("v.toml")));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(value(&report, "latency_s").1, "base");
    assert!(
        stderr(&out).contains("latency_s: the logs have no attitude measurement"),
        "{}",
        stderr(&out)
    );
    let text = fs::read_to_string(dir.path().join("v.toml")).unwrap();
    assert!(
        text.contains("not identified: the logs have no attitude measurement"),
        "{text}"
    );

    // The same log with every command constant.
    let csv = fs::read_to_string(&log).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    let cols: Vec<&str> = header.split(',').collect();
    let cmd: Vec<usize> = ["cmd_pitch_rad", "cmd_roll_rad", "cmd_vz_m_s"]
        .iter()
        .map(|c| cols.iter().position(|h| h == c).unwrap())
        .collect();
    let mut constant = format!("{header}\n");
    for l in lines {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        for &c in &cmd {
            f[c] = "0.01".into();
        }
        constant.push_str(&f.join(","));
        constant.push('\n');
    }
    let flat = dir.path().join("constant.csv");
    fs::write(&flat, constant).unwrap();
    let out = fails(
        dnnctl()
            .args(["--quiet", "identify"])
            .arg(&flat)
            .arg("-o")
            .arg(dir.path().join("c.toml")),
    );
    let e = stderr(&out);
    assert!(
        e.contains("nothing could be identified") && e.contains("no excitation"),
        "{e}"
    );
    assert!(!dir.path().join("c.toml").exists());

    // A log with fewer commands than the fits need.
    let short: String = csv.lines().take(50).map(|l| format!("{l}\n")).collect();
    let few = dir.path().join("short.csv");
    fs::write(&few, short).unwrap();
    let out = fails(
        dnnctl()
            .args(["--quiet", "identify"])
            .arg(&few)
            .arg("-o")
            .arg(dir.path().join("s.toml")),
    );
    assert!(stderr(&out).contains("49 commands"), "{}", stderr(&out));
}
