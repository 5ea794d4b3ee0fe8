//! A CSV of a thrust-commanded vehicle, its z command declared with `[csv] z_command` (issue
//! 21 item 1): the PX4 x500's flights (a heavier true mass, some drag, 40 ms of latency),
//! written by pandas in the documented throttle layout (`tests/python/make_thrust_csv.py`:
//! the thrust in N and the normalised throttle side by side). Read as a throttle with the
//! hover values, the z commands are the thrust in N within float precision (within 2 % with
//! the hover throttle estimated from the log); `identify --base data/vehicles/px4_x500.toml`
//! on the throttle logs recovers the vehicle. Out-of-range or contradictory keys, a unit on
//! a throttle column and a percentage read as a throttle are refused before any output.

use std::path::{Path, PathBuf};

use dnnctl_ingest::series::{LogSeries, ZCommandKind};

use crate::ingest_layouts::documented_mapping;
use crate::python::{python, python_script};
use crate::util::identify::{identify, value, vehicle_file_from};
use crate::util::thrust::{assert_identified, fly_logs_as, x500};
use crate::util::{ingest_cmd, ok, refused, tempdir, write_file};

/// The true vehicle's values that differ from the x500 base file.
const MASS_KG: f64 = 2.3;
const DRAG_N_S_PER_M: f64 = 0.2;
const LATENCY_S: f64 = 0.04;
/// Its hover thrust, N, and the throttle the logs give it at (PX4's MPC_THR_HOVER).
const HOVER_N: f64 = MASS_KG * 9.80665;
const HOVER_THROTTLE: f64 = 0.42;

/// The documented throttle mapping with its hover lines replaced by `hover` (and its z
/// column and kind by `z` when given: the thrust in N).
fn mapping(hover: &str, z: Option<(&str, &str)>) -> String {
    let mut text: String = documented_mapping("px4_throttle")
        .lines()
        .filter(|l| !l.starts_with("hover_"))
        .map(|l| format!("{l}\n"))
        .collect();
    if let Some((column, kind)) = z {
        text = text
            .replace("\"throttle\"]", &format!("\"{column}\"]"))
            .replace(
                "z_command = \"throttle\"",
                &format!("z_command = \"{kind}\""),
            );
    }
    text + hover
}

fn read(log: &Path, text: &str) -> LogSeries {
    let m = dnnctl_ingest::Mapping::from_toml(Path::new("m.toml"), text).unwrap();
    let bytes = std::fs::read(log).unwrap();
    dnnctl_ingest::read_csv_log("l", log, &bytes, m.csv.as_ref().unwrap(), true).unwrap()
}

/// The true vehicle's three flights (as `tests/thrust_50hz.rs` flies them, at 100 Hz),
/// rewritten by pandas; the logs and the true vehicle file.
fn flights(dir: &Path) -> (Vec<PathBuf>, PathBuf) {
    let values = [
        ("mass_kg", MASS_KG),
        ("drag_n_s_per_m", DRAG_N_S_PER_M),
        ("latency_s", LATENCY_S),
    ];
    let truth = vehicle_file_from(&x500(), dir, "truth", &values);
    let fly = dir.join("fly");
    std::fs::create_dir_all(&fly).unwrap();
    let mut logs = Vec::new();
    for csv in fly_logs_as(&fly, &truth, "csv") {
        let out = dir.join(csv.file_name().unwrap());
        ok(python()
            .arg(python_script("make_thrust_csv.py"))
            .args([csv.as_os_str(), out.as_os_str()])
            .args([HOVER_THROTTLE.to_string(), HOVER_N.to_string()]));
        logs.push(out);
    }
    (logs, truth)
}

/// The hover throttle of a field named "throttle / H * N N".
fn hover_of(field: &str) -> f64 {
    let h = field.split(" / ").nth(1).and_then(|r| r.split(' ').next());
    h.and_then(|h| h.parse().ok())
        .unwrap_or_else(|| panic!("no hover in {field}"))
}

fn same_z(a: &LogSeries, b: &LogSeries, scale: f64, rel: f64) {
    assert_eq!(a.command.u.len(), b.command.u.len());
    for (i, (u, w)) in a.command.u.iter().zip(&b.command.u).enumerate() {
        let want = w[2] * scale;
        assert!(
            (u[2] - want).abs() <= rel * want.abs(),
            "step {i}: {} vs {want}",
            u[2]
        );
    }
}

/// The throttle and the thrust in N give the same z commands; the kind and the manifest's
/// field say what was read.
fn the_throttle_reads_as_the_thrust(log: &Path) {
    let thrust = read(log, &mapping("", Some(("thrust_n", "thrust"))));
    assert_eq!(thrust.z_command, ZCommandKind::Thrust);
    assert_eq!(thrust.roles[2].fields[2], "thrust_n (N)");
    let given = format!("hover_throttle = {HOVER_THROTTLE}\nhover_thrust_n = {HOVER_N}\n");
    let throttle = read(log, &mapping(&given, None));
    assert_eq!(throttle.z_command, ZCommandKind::Thrust);
    assert_eq!(
        throttle.roles[2].fields[2],
        format!("throttle / {HOVER_THROTTLE} * {HOVER_N} N")
    );
    same_z(&throttle, &thrust, 1.0, 1e-9);
    let estimated = read(
        log,
        &mapping(&format!("hover_thrust_n = {HOVER_N}\n"), None),
    );
    let h = hover_of(&estimated.roles[2].fields[2]);
    eprintln!("csv throttle: hover throttle estimated {h}, true {HOVER_THROTTLE}");
    assert!((h - HOVER_THROTTLE).abs() <= 0.02 * HOVER_THROTTLE, "{h}");
    let warned = estimated.warnings.join("\n");
    assert!(
        warned.contains("estimated as the median over") && warned.contains("csv.hover_throttle"),
        "{warned}"
    );
    same_z(&estimated, &thrust, HOVER_THROTTLE / h, 1e-9);
    let normalised = read(log, &mapping("", None));
    same_z(&normalised, &thrust, HOVER_THROTTLE / HOVER_N, 1e-9);
}

#[test]
fn a_csv_throttle_reads_in_newtons_and_identify_recovers_the_thrust_vehicle() {
    let dir = tempdir();
    let d = dir.path();
    let (logs, _truth) = flights(d);
    the_throttle_reads_as_the_thrust(&logs[0]);
    let given = format!("hover_throttle = {HOVER_THROTTLE}\nhover_thrust_n = {HOVER_N}\n");
    let map = write_file(d, "throttle.toml", &mapping(&given, None));
    let map = map.to_str().unwrap();
    let base = x500();
    let extra = ["--mapping", map, "--base", base.to_str().unwrap()];
    let (_, report) = identify(d, &logs, &extra);
    let truth = [
        ("attitude_natural_frequency_rad_s", 8.0),
        ("attitude_damping_ratio", 0.8),
        ("drag_n_s_per_m", DRAG_N_S_PER_M),
    ];
    // Latency within one control step (100 Hz).
    assert_identified(&report, "on the throttle CSVs", (LATENCY_S, 0.01), &truth);
    // The throttle read in N through the mapping's hover thrust can only give back the mass
    // that hover assumes (MASS_KG here): the mass stays the base's, with the reason.
    assert_mass_left_at_base(&report, 2.0);
}

#[test]
fn bad_z_command_keys_and_a_percentage_throttle_are_refused_before_any_output() {
    let dir = tempdir();
    let d = dir.path();
    let fly = d.join("fly.csv");
    let x = x500();
    crate::util::fly_to(&fly, &["--hover", "2", "--vehicle", x.to_str().unwrap()]);
    let log = d.join("throttle.csv");
    ok(python()
        .arg(python_script("make_thrust_csv.py"))
        .args([fly.as_os_str(), log.as_os_str()])
        .args([HOVER_THROTTLE.to_string(), HOVER_N.to_string()]));
    let thrust = Some(("thrust_n", "thrust"));
    let cases: [(String, &[&str]); 6] = [
        (
            mapping("hover_throttle = 1.5\n", None),
            &["csv.hover_throttle = 1.5", "(0, 1]"],
        ),
        (
            mapping("hover_thrust_n = -2\n", None),
            &["csv.hover_thrust_n = -2", "in N"],
        ),
        (
            mapping("hover_thrust_n = 22.5\n", thrust),
            &[
                "csv.hover_thrust_n goes with csv.z_command = \"throttle\"",
                "\"thrust\"",
            ],
        ),
        (
            mapping("", Some(("throttle", "newtons"))),
            &["z_command", "newtons"],
        ),
        (
            mapping("[csv.fields]\nthrottle = { unit = \"m/s\" }\n", None),
            &["csv.fields.\"throttle\".unit", "a normalised throttle"],
        ),
        (
            mapping("[csv.fields]\nthrottle = { scale = 100 }\n", None),
            &["throttle.csv", "throttle", "at t = ", "scale = 0.01"],
        ),
    ];
    for (k, (text, needles)) in cases.iter().enumerate() {
        let map = write_file(d, &format!("bad{k}.toml"), text);
        let ds = d.join(format!("bad{k}.parquet"));
        refused(
            &ingest_cmd(&log, Some(&map), &ds, &[]).output().unwrap(),
            needles,
        );
        assert!(!ds.exists(), "case {k}: {text}");
    }
}

/// A normalised thrust read in N through an assumed hover thrust gives back only the mass
/// that hover assumes: `identify` leaves the mass at the base's (`base_kg`), with the reason.
pub(crate) fn assert_mass_left_at_base(report: &serde_json::Value, base_kg: f64) {
    let (mass, status) = value(report, "mass_kg");
    assert_eq!((mass, status.as_str()), (base_kg, "base"), "{report:#}");
    let text = report["not_identified"].to_string();
    assert!(
        text.contains("scaled to N by an assumed hover thrust"),
        "{text}"
    );
}
