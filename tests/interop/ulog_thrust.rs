//! A PX4 ULog of a thrust-commanded vehicle (the x500's flight, rewritten by pyulog's writer
//! with `thrust_body[2]` normalised as PX4 logs it: `tests/python/fly_to_px4.py --thrust`)
//! read with `[ulog] z_command = "thrust"`: in N with the hover thrust and the hover throttle
//! of the mapping, in N with the hover throttle estimated from the log (the estimate and its
//! source in the warning), and normalised without the hover thrust.

use std::path::{Path, PathBuf};

use dnnctl_ingest::series::LogSeries;

use crate::csv_thrust::assert_mass_left_at_base;
use crate::python::{python, python_script};
use crate::util::identify::{identify, value};
use crate::util::{fly_to, ok, repo_root, tempdir};

/// The x500's hover: 2.0 kg at standard gravity, N; and the throttle the ULog logs it at.
const HOVER_N: f64 = 2.0 * 9.80665;
const HOVER_THROTTLE: f64 = 0.42;

fn read(log: &Path, ulog_section: &str) -> LogSeries {
    let text = format!("[ulog]\nz_command = \"thrust\"\n{ulog_section}");
    let m = dnnctl_ingest::Mapping::from_toml(Path::new("m.toml"), &text).unwrap();
    let bytes = std::fs::read(log).unwrap();
    dnnctl_ingest::ulog::read_ulog_log("l", log, &bytes, &m, true).unwrap()
}

/// The fly CSV's commanded thrust per row, N.
fn flown_thrust(csv: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == "cmd_vz_m_s").unwrap();
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

/// Each command step's z against `want` per row, within `rel`.
fn same_z(series: &LogSeries, want: &[f64], rel: f64) {
    assert_eq!(series.command.u.len(), want.len());
    for (i, (u, w)) in series.command.u.iter().zip(want).enumerate() {
        assert!(
            (u[2] - w).abs() <= rel * w.abs(),
            "step {i}: {} vs {w}",
            u[2]
        );
    }
}

fn x500() -> String {
    let p = repo_root().join("data/vehicles/px4_x500.toml");
    p.to_string_lossy().into_owned()
}

/// The x500's 30 s eight as `fly`'s CSV and as a ULog of normalised thrust.
fn x500_flight(d: &Path) -> (PathBuf, PathBuf) {
    let csv = d.join("eight.csv");
    fly_to(
        &csv,
        &[
            "--trajectory",
            "eight",
            "--hover",
            "2",
            "--vehicle",
            &x500(),
        ],
    );
    let log = d.join("eight.ulg");
    ok(python()
        .arg(python_script("fly_to_px4.py"))
        .args([
            "ulog",
            csv.to_str().unwrap(),
            log.to_str().unwrap(),
            "--thrust",
        ])
        .args([HOVER_THROTTLE.to_string(), HOVER_N.to_string()]));
    (csv, log)
}

#[test]
fn a_ulog_normalised_thrust_is_read_in_newtons_with_its_hover_value() {
    let dir = tempdir();
    let (csv, log) = x500_flight(dir.path());
    let thrust = flown_thrust(&csv);
    // thrust_body is float32: the round trip within its precision.
    let given = read(
        &log,
        &format!("hover_throttle = {HOVER_THROTTLE}\nhover_thrust_n = {HOVER_N}\n"),
    );
    same_z(&given, &thrust, 1e-6);
    let warned = given.warnings.join("\n");
    assert!(
        warned.contains("the collective thrust in N") && warned.contains("(ulog.hover_throttle)"),
        "{warned}"
    );
    assert!(
        given.roles[2].fields[2].ends_with(" N"),
        "{:?}",
        given.roles[2]
    );
    // The hover throttle estimated from the near-hover steps: within 2 %, and said so.
    let estimated = read(&log, &format!("hover_thrust_n = {HOVER_N}\n"));
    let warned = estimated.warnings.join("\n");
    // The field: "-vehicle_attitude_setpoint.thrust_body[2] / H * 19.6133 N".
    let field = &estimated.roles[2].fields[2];
    let h: f64 = field
        .split(" / ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (h - HOVER_THROTTLE).abs() <= 0.02 * HOVER_THROTTLE,
        "{field}: {warned}"
    );
    assert!(warned.contains("estimated as the median over"), "{warned}");
    let scaled: Vec<f64> = thrust.iter().map(|t| t * HOVER_THROTTLE / h).collect();
    same_z(&estimated, &scaled, 1e-4);
    // Without the hover thrust the command stays normalised, and says so.
    let normalised = read(&log, "");
    let want: Vec<f64> = thrust
        .iter()
        .map(|t| t * HOVER_THROTTLE / HOVER_N)
        .collect();
    same_z(&normalised, &want, 1e-6);
    let warned = normalised.warnings.join("\n");
    assert!(
        warned.contains("normalised (0 to 1)") && warned.contains("set ulog.hover_thrust_n"),
        "{warned}"
    );
}

/// `identify --base x500.toml` on the ULog: the thrust read in N with the base's hover
/// thrust; the latency and the attitude loop found, the mass left at the base's (the scaled
/// thrust can only give the mass it assumes), with that reason.
#[test]
fn identify_reads_a_ulog_thrust_with_the_base_hover_and_leaves_the_mass_at_the_base() {
    let dir = tempdir();
    let d = dir.path();
    let (_, log) = x500_flight(d);
    let map = d.join("thrust.toml");
    std::fs::write(&map, "[ulog]\nz_command = \"thrust\"\n").unwrap();
    let m = map.to_string_lossy().into_owned();
    let (_, report) = identify(d, &[log], &["--mapping", &m, "--base", &x500()]);
    assert_mass_left_at_base(&report, 2.0);
    let (l, status) = value(&report, "latency_s");
    assert_eq!(status, "identified", "{report:#}");
    assert!((l - 0.02).abs() <= 0.01 + 1e-9, "latency {l}");
    let (wn, status) = value(&report, "attitude_natural_frequency_rad_s");
    assert_eq!(status, "identified", "{report:#}");
    assert!((wn - 8.0).abs() <= 0.8, "wn {wn}");
}
