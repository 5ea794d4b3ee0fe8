//! A thrust-commanded vehicle at 50 Hz end to end (issue 21, "what it must show"): the PX4
//! x500 base file with a heavier true mass, some drag, 40 ms of latency and a 50 Hz control
//! rate flies three short flights (the PID's z loop commanding thrust in newtons), which
//! ingest, pretrain and evaluate take at 50 Hz; `identify --base data/vehicles/px4_x500.toml`
//! (a 100 Hz base) recovers the vehicle, its rate and latency, and the PID it writes flies
//! the true vehicle as the true PID does. Shadow mode on a 50 Hz thrust log gives the
//! thrust-commanding nets' commands, and the C ABI, told it steps at 50 Hz, the same bits.
//! Ingest's vertical-velocity warning stays off these thrust logs.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

use crate::util::identify::vehicle_file_from;
use crate::util::shadow::shadow_cmd;
use crate::util::thrust::{assert_identified, fly_logs, ingest_and_pretrain, x500 as base};
use crate::util::*;

/// The true vehicle's values that differ from the x500 base file.
const MASS_KG: f64 = 2.3;
const DRAG_N_S_PER_M: f64 = 0.2;
const LATENCY_S: f64 = 0.04;
const RATE_HZ: f64 = 50.0;

/// The flights, the dataset and DNN0 of the true vehicle, made once per test binary.
struct Fixture {
    _dir: tempfile::TempDir,
    dir: PathBuf,
    truth: PathBuf,
    logs: Vec<PathBuf>,
    model: PathBuf,
}

/// The three flights of [`fly_logs`] on the true vehicle (at its 50 Hz), ingested at 3000
/// samples per axis and pretrained on the defaults.
fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let tmp = tempdir();
        let dir = tmp.path().to_path_buf();
        let truth = vehicle_file_from(
            &base(),
            &dir,
            "truth",
            &[
                ("mass_kg", MASS_KG),
                ("drag_n_s_per_m", DRAG_N_S_PER_M),
                ("latency_s", LATENCY_S),
                ("control_rate_hz", RATE_HZ),
            ],
        );
        let logs = fly_logs(&dir, &truth);
        let (dataset, model) = ingest_and_pretrain(&dir, &logs, 3000, &truth);
        assert_eq!(manifest(&dataset)["control_rate_hz"], RATE_HZ);
        Fixture {
            _dir: tmp,
            dir,
            truth,
            logs,
            model,
        }
    })
}

fn json_file(path: &Path) -> Value {
    serde_json::from_slice(&fs::read(path).unwrap()).unwrap()
}

/// The mean MAE of each (controller, trajectory) of an `evaluate --json` run at 50 Hz.
fn maes(out: &std::process::Output) -> Vec<(String, String, f64)> {
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["spec"]["settings"]["control_rate_hz"], RATE_HZ, "{v:#}");
    evaluate_maes(out)
}

/// The test set's three trajectories as `fly` options.
const TEST_SET: [(&str, &[&str]); 3] = [
    ("slow circle", &["--trajectory", "circle", "--speed", "1"]),
    ("fast circle", &["--trajectory", "circle", "--speed", "2"]),
    (
        "square",
        &["--trajectory", "square", "--side", "2", "--speed", "1"],
    ),
];

/// The MAE after the hover of a 30 s `fly` on `vehicle`, with the PID of `pid_from`'s
/// `[pid]` table (or the default PID for the vehicle), one per trajectory of the test set.
fn pid_maes(dir: &Path, vehicle: &Path, pid_from: Option<&Path>) -> Vec<f64> {
    TEST_SET
        .iter()
        .map(|(name, args)| {
            let mut cmd = dnnctl();
            cmd.args([
                "--quiet",
                "fly",
                "--json",
                "--duration",
                "30",
                "--seed",
                "7",
            ])
            .args(*args)
            .arg("--vehicle")
            .arg(vehicle)
            .arg("-o")
            .arg(dir.join("pid.csv"));
            if let Some(p) = pid_from {
                cmd.arg("--pid-from").arg(p);
            }
            let v: Value = serde_json::from_slice(&ok(&mut cmd).stdout).unwrap();
            let mae = v[0]["mae_m"].as_f64().unwrap();
            eprintln!("{name} on {}: PID MAE {mae:.4} m", vehicle.display());
            mae
        })
        .collect()
}

#[test]
fn a_50_hz_thrust_vehicle_ingests_pretrains_evaluates_and_is_identified() {
    let f = fixture();
    let m = json_file(&f.model);
    assert_eq!(m["control_rate_hz"], RATE_HZ);
    assert!(
        m.to_string().contains("34.19432"),
        "the z limit is max_thrust_n"
    );

    let out = ok(dnnctl()
        .args(["--quiet", "evaluate", "--json", "--duration", "30"])
        .args(["--repetitions", "1", "--name", "x500-50hz", "--model"])
        .arg(&f.model)
        .arg("--reports")
        .arg(f.dir.join("reports"))
        .arg("--vehicle")
        .arg(&f.truth));
    let rows = maes(&out);
    for c in ["PID", "DNN0", "DNN"] {
        let mine: Vec<_> = rows.iter().filter(|r| r.0 == c).collect();
        assert_eq!(mine.len(), 3, "{c}: {rows:?}");
        for (_, t, mae) in mine {
            eprintln!("evaluate at 50 Hz on the thrust x500: {c} {t}: MAE {mae:.4} m");
            assert!(mae.is_finite() && *mae < 1.0, "{c} on {t}: MAE {mae}");
        }
    }

    let identified = f.dir.join("identified.toml");
    let out = ok(dnnctl()
        .args(["--quiet", "identify", "--json"])
        .args(&f.logs)
        .arg("-o")
        .arg(&identified)
        .arg("--base")
        .arg(base()));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let truth = [
        ("mass_kg", MASS_KG),
        ("attitude_natural_frequency_rad_s", 8.0),
        ("attitude_damping_ratio", 0.8),
        ("drag_n_s_per_m", DRAG_N_S_PER_M),
    ];
    assert_identified(&report, "at 50 Hz", (LATENCY_S, 1.0 / RATE_HZ), &truth);
    let written = fs::read_to_string(&identified).unwrap();
    assert!(
        written.contains("control_rate_hz = { value = 50.0"),
        "{written}"
    );
    assert!(written.contains("[pid]"), "{written}");

    // The PID identify wrote, flown on the true vehicle and on the identified one, against
    // the PID that flew the logs on the true vehicle: within 10 % per trajectory.
    let want = pid_maes(&f.dir, &f.truth, None);
    let on_truth = pid_maes(&f.dir, &f.truth, Some(&identified));
    let on_identified = pid_maes(&f.dir, &identified, Some(&identified));
    for (k, a) in want.iter().enumerate() {
        for (b, what) in [(on_truth[k], "true"), (on_identified[k], "identified")] {
            assert!(
                (b - a).abs() <= 0.1 * a,
                "{}: the identified PID on the {what} vehicle {b}, the true PID {a}",
                TEST_SET[k].0
            );
        }
    }
}

/// `steps.csv`'s rows as numbers.
fn steps(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// The C ABI's commands for shadow mode's rows (the history restarted where the segment
/// changes), in the given mode, stepping at `rate_hz`; `perturb` adds to one row's x error.
fn abi_commands(
    model: &Path,
    rows: &[Vec<f64>],
    mode: &str,
    perturb: (usize, f64),
) -> Vec<[u64; 3]> {
    use dnnctl_ffi::{dnnctl_free, dnnctl_new, dnnctl_restart, dnnctl_step_errors, DnnctlStatus};
    let path = std::ffi::CString::new(model.to_str().unwrap()).unwrap();
    let settings = std::ffi::CString::new(format!(
        r#"{{"mode": "{mode}", "control_rate_hz": {RATE_HZ}}}"#
    ))
    .unwrap();
    let mut out = Vec::with_capacity(rows.len());
    unsafe {
        let mut h = std::ptr::null_mut();
        assert_eq!(
            dnnctl_new(path.as_ptr(), settings.as_ptr(), &mut h),
            DnnctlStatus::Ok
        );
        for (k, r) in rows.iter().enumerate() {
            if k > 0 && r[0] != rows[k - 1][0] {
                assert_eq!(dnnctl_restart(h), DnnctlStatus::Ok);
            }
            let mut e = [r[2], r[3], r[4]];
            if k == perturb.0 {
                e[0] += perturb.1;
            }
            let edot = [r[5], r[6], r[7]];
            let mut step = std::mem::zeroed();
            let s = dnnctl_step_errors(h, e.as_ptr(), edot.as_ptr(), std::ptr::null(), &mut step);
            assert_eq!(s, DnnctlStatus::Ok, "row {k}");
            out.push(step.command.map(f64::to_bits));
        }
        dnnctl_free(h);
    }
    out
}

/// Shadow mode's commands of `first_column` and the two after it, as bits.
fn column_bits(header: &[String], rows: &[Vec<f64>], first_column: &str) -> Vec<[u64; 3]> {
    let c = header.iter().position(|h| h == first_column).unwrap();
    rows.iter()
        .map(|r| [r[c], r[c + 1], r[c + 2]].map(f64::to_bits))
        .collect()
}

#[test]
fn shadow_mode_and_the_c_abi_command_the_same_thrust_bit_for_bit_at_50_hz() {
    let f = fixture();
    let reports = f.dir.join("shadow-reports");
    ok(&mut shadow_cmd("shadow", &f.model, &f.logs[0], &reports));
    let (header, rows) = steps(&reports.join("shadow/steps.csv"));
    // 60 s at 50 Hz: 3000 rows (at 100 Hz it would be 6000).
    assert!((2800..=3100).contains(&rows.len()), "{} steps", rows.len());
    // The z command, logged and the nets', is the thrust about the hover's 22.6 N (measured:
    // 23.07, 23.69 and 23.84 N; a vertical-velocity net would command about 0).
    let hover_n = MASS_KG * 9.80665;
    for col in ["u_log_z", "u_dnn0_z", "u_online_z"] {
        let c = header.iter().position(|h| h == col).unwrap();
        let mean = rows.iter().map(|r| r[c]).sum::<f64>() / rows.len() as f64;
        assert!(
            (mean - hover_n).abs() < 0.1 * hover_n,
            "{col}: mean {mean} N"
        );
    }
    for (mode, column) in [("frozen", "u_dnn0_x"), ("online", "u_online_x")] {
        let want = column_bits(&header, &rows, column);
        let got = abi_commands(&f.model, &rows, mode, (usize::MAX, 0.0));
        let first = got.iter().zip(&want).position(|(a, b)| a != b);
        assert_eq!(first, None, "{mode}: the first differing step");
        // The comparison can fail: one error changed by 1 mm at step 1000 changes that
        // step's command.
        let got = abi_commands(&f.model, &rows, mode, (1000, 1e-3));
        let first = got.iter().zip(&want).position(|(a, b)| a != b);
        assert_eq!(first, Some(1000), "{mode}: a perturbed step");
    }
    // Told it steps at 100 Hz, the ABI refuses the 50 Hz model, naming both rates.
    let path = std::ffi::CString::new(f.model.to_str().unwrap()).unwrap();
    let settings = std::ffi::CString::new(r#"{"control_rate_hz": 100}"#).unwrap();
    unsafe {
        let mut h = std::ptr::null_mut();
        let s = dnnctl_ffi::dnnctl_new(path.as_ptr(), settings.as_ptr(), &mut h);
        assert_eq!(s, dnnctl_ffi::DnnctlStatus::Settings);
        let mut buf = vec![0u8; 1024];
        let n = dnnctl_ffi::dnnctl_last_error(buf.as_mut_ptr().cast(), buf.len());
        let msg = String::from_utf8_lossy(&buf[..n.min(1023)]).into_owned();
        assert!(msg.contains("50 Hz") && msg.contains("100 Hz"), "{msg}");
    }
}

/// `ingest`'s warnings (the manifest's) about the vertical-velocity limit, for `log`.
fn vertical_velocity_warnings(dir: &Path, log: &Path) -> Vec<String> {
    let dataset = dir.join(format!(
        "{}.parquet",
        log.file_stem().unwrap().to_string_lossy()
    ));
    ok(&mut ingest_cmd(
        log,
        None,
        &dataset,
        &["--samples-per-axis", "500"],
    ));
    manifest(&dataset)["logs"][0]["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap().to_string())
        .filter(|w| w.contains("vertical-velocity command"))
        .collect()
}

/// A copy of the CSV `log` with the column `name` times `factor` (also `tests/ingest_tilt.rs`).
pub(crate) fn scaled_column(log: &Path, name: &str, factor: f64, out: &Path) {
    let text = fs::read_to_string(log).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let c = header.split(',').position(|h| h == name).unwrap();
    let mut scaled = format!("{header}\n");
    for line in lines {
        let mut cells: Vec<String> = line.split(',').map(String::from).collect();
        cells[c] = (cells[c].parse::<f64>().unwrap() * factor).to_string();
        scaled.push_str(&cells.join(","));
        scaled.push('\n');
    }
    fs::write(out, scaled).unwrap();
}

/// The vertical-velocity warning follows the z command: absent on the thrust logs (about
/// 22.6 N at every step), present on a vertical-velocity log in cm/s read as m/s.
#[test]
fn ingest_warns_of_the_vertical_velocity_limit_only_on_a_vertical_velocity_command() {
    let f = fixture();
    for log in &f.logs {
        let w = vertical_velocity_warnings(&f.dir, log);
        assert!(w.is_empty(), "{}: {w:?}", log.display());
    }
    let dir = tempdir();
    let d = dir.path();
    let log = d.join("bebop.csv");
    ok(dnnctl()
        .args(["--quiet", "fly", "--trajectory", "circle", "--plane", "xz"])
        .args(["--duration", "20", "-o"])
        .arg(&log));
    assert!(vertical_velocity_warnings(d, &log).is_empty());
    let cm = d.join("bebop_cm_s.csv");
    scaled_column(&log, "cmd_vz_m_s", 100.0, &cm);
    let w = vertical_velocity_warnings(d, &cm);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("beyond dnnctl's limit of 1 m/s"), "{w:?}");
}
