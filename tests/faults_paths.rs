//! Issue 20's path faults, end to end (items 1 to 5): a FIFO given as an input is refused
//! before it is opened (it hung forever); every path a command reads is checked against
//! every path it writes, including the files inside report directories it replaces (the
//! vehicle file was overwritten or deleted); a file a command writes beside its output but
//! the user did not name is replaced only when it is dnnctl's own or with `--force`; every
//! output path and name is refused before any work instead of after it; and a model file whose
//! numbers are outside what `pretrain` writes is refused at load, naming the file, field and
//! range (evaluate panicked). Every run has a watchdog.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use crate::util::*;

/// The watchdog of a refused command (a hang detector, not a timing: a refusal takes
/// milliseconds, a loaded machine must not fail the test; nothing written is checked on the
/// files).
const REFUSED_WITHIN: Duration = Duration::from_secs(300);

/// Runs `cmd` with the watchdog and checks it was refused: exit 2, no panic, quickly, with
/// every `expected` text in its message. Returns the message. (Also `faults_flags`'.)
pub fn refused_within(cmd: &mut Command, expected: &[&str]) -> String {
    let (out, _) = run_within(cmd, REFUSED_WITHIN);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{cmd:?}: {}\n{err}", out.status);
    for e in expected {
        assert!(err.contains(e), "{cmd:?}: expected {e:?} in:\n{err}");
    }
    assert!(!err.contains("panicked"), "{cmd:?}: {err}");
    err
}

/// A small DNN0, made once per run.
fn small_model() -> PathBuf {
    crate::faults_params::model()
}

/// `dnnctl --quiet COMMAND --duration 1 --repetitions 1` of `model` (`evaluate`'s
/// `--model`, `seeds`' `--models`) into `reports/name`: a short run, refused before it flies
/// in every test here.
fn short_run(command: &str, model: &Path, reports: &Path, name: &str) -> Command {
    let mut c = dnnctl();
    let model_flag = if command == "seeds" {
        "--models"
    } else {
        "--model"
    };
    c.args([
        "--quiet",
        command,
        "--duration",
        "1",
        "--repetitions",
        "1",
        model_flag,
    ])
    .arg(model)
    .arg("--reports")
    .arg(reports)
    .args(["--name", name]);
    c
}

/// A FIFO at `path` (nothing ever writes to it: opening it for reading blocks forever).
fn fifo(path: &Path) {
    let status = Command::new("mkfifo").arg(path).status().expect("mkfifo");
    assert!(status.success());
}

/// The built-in vehicle file with a `[pid]` table, written to `path`.
fn vehicle_with_pid(path: &Path) -> Vec<u8> {
    let mut text = fs::read_to_string(repo_root().join("data/vehicles/bebop2.toml")).unwrap();
    text.push_str(
        "\n[pid]\nsource = \"test\"\n\
         x = { kp = 0.3, ki = 0.05, kd = 0.4, integral_limit = 1.0 }\n\
         y = { kp = 0.3, ki = 0.05, kd = 0.4, integral_limit = 1.0 }\n\
         z = { kp = 1.0, ki = 0.1, kd = 0.1, integral_limit = 1.0 }\n",
    );
    fs::write(path, &text).unwrap();
    text.into_bytes()
}

#[cfg(unix)]
#[test]
fn fifos_given_as_inputs_are_refused_before_they_are_opened() {
    let t = tempdir();
    let d = t.path();
    for name in ["x.mcap", "x.csv", "x.ulg", "x.bag"] {
        let f = d.join(name);
        fifo(&f);
        refused_within(
            dnnctl()
                .args(["--quiet", "ingest"])
                .arg(&f)
                .arg("-o")
                .arg(d.join("ds.parquet")),
            &[name, "FIFO", "not a regular file"],
        );
    }
    // a FIFO among the logs of a folder
    let logs = d.join("logs");
    fs::create_dir(&logs).unwrap();
    fly_to(&logs.join("a.mcap"), &[]);
    fifo(&logs.join("b.mcap"));
    refused_within(
        dnnctl()
            .args(["--quiet", "ingest"])
            .arg(&logs)
            .arg("-o")
            .arg(d.join("ds.parquet")),
        &["b.mcap", "FIFO"],
    );
    // every other file option
    let pipe = d.join("p.toml");
    fifo(&pipe);
    let out = d.join("f.mcap");
    for args in [
        vec!["fly", "--vehicle"],
        vec!["fly", "--pid-from"],
        vec!["fly", "--reference"],
    ] {
        refused_within(
            dnnctl().args(&args).arg(&pipe).arg("-o").arg(&out),
            &["p.toml", "FIFO"],
        );
    }
    refused_within(
        dnnctl()
            .args(["evaluate", "--reports"])
            .arg(d)
            .arg("--model")
            .arg(&pipe),
        &["p.toml", "FIFO"],
    );
    refused_within(
        dnnctl()
            .args(["ingest", "--mapping"])
            .arg(&pipe)
            .arg(logs.join("a.mcap"))
            .arg("-o")
            .arg(d.join("ds.parquet")),
        &["p.toml", "FIFO"],
    );
    refused_within(
        dnnctl()
            .args(["pretrain", "--dataset"])
            .arg(&pipe)
            .arg("-o")
            .arg(d.join("m.json")),
        &["p.toml", "FIFO"],
    );
    assert!(!out.exists() && !d.join("ds.parquet").exists() && !d.join("m.json").exists());
}

#[test]
fn a_vehicle_file_is_never_an_output() {
    let t = tempdir();
    let v = t.path().join("v.toml");
    let original = vehicle_with_pid(&v);
    for option in ["--vehicle", "--pid-from"] {
        refused_within(
            dnnctl()
                .args(["--quiet", "fly", "--duration", "5", option])
                .arg(&v)
                .arg("-o")
                .arg(&v),
            &["v.toml", "same file as the input"],
        );
        assert_eq!(fs::read(&v).unwrap(), original, "fly {option}");
    }
    let dataset = t.path().join("ds.parquet");
    fs::write(&dataset, "not read").unwrap();
    refused_within(
        dnnctl()
            .args(["--quiet", "pretrain", "--vehicle"])
            .arg(&v)
            .arg("--dataset")
            .arg(&dataset)
            .arg("-o")
            .arg(&v),
        &["v.toml", "same file as the input"],
    );
    assert_eq!(fs::read(&v).unwrap(), original);
}

/// `R/n`, an earlier report of `kind` (its marker file and format), holding `veh.toml`.
fn report_holding_a_vehicle(reports: &Path, marker: &str, format: &str) -> (PathBuf, Vec<u8>) {
    let dir = reports.join("n");
    fs::create_dir_all(&dir).unwrap();
    fs::write(dir.join(marker), format!("{{\"format\": \"{format}\"}}\n")).unwrap();
    let v = dir.join("veh.toml");
    let bytes = vehicle_with_pid(&v);
    (v, bytes)
}

#[test]
fn a_report_directory_holding_an_input_is_never_replaced() {
    let model = small_model();
    let t = tempdir();
    let reports = t.path().join("R");
    let (v, original) = report_holding_a_vehicle(&reports, "report.json", "dnnctl-report/1");
    for option in ["--vehicle", "--pid-from"] {
        refused_within(
            short_run("evaluate", &model, &reports, "n")
                .arg(option)
                .arg(&v),
            &["veh.toml", "is inside it"],
        );
        assert_eq!(fs::read(&v).unwrap(), original, "evaluate {option}");
        refused_within(
            short_run("seeds", &model, &reports, "n")
                .arg(option)
                .arg(&v),
            &["veh.toml", "is inside it"],
        );
        assert_eq!(fs::read(&v).unwrap(), original, "seeds {option}");
    }
    // a vehicle inside the --save-online directory the run replaces
    let online = t.path().join("online");
    fs::create_dir(&online).unwrap();
    fs::write(
        online.join("index.json"),
        "{\"format\": \"dnnctl-online-weights/1\"}\n",
    )
    .unwrap();
    let inside = online.join("veh.toml");
    let original = vehicle_with_pid(&inside);
    refused_within(
        short_run("evaluate", &model, &reports, "other")
            .arg("--vehicle")
            .arg(&inside)
            .arg("--save-online")
            .arg(&online),
        &["veh.toml", "is inside it"],
    );
    assert_eq!(fs::read(&inside).unwrap(), original);
}

#[test]
fn files_beside_the_output_are_replaced_only_when_dnnctl_wrote_them_or_with_force() {
    let t = tempdir();
    let d = t.path();
    let log = d.join("a.mcap");
    fly_to(&log, &[]);
    // ingest: the manifest beside the dataset
    let dataset = d.join("ds.parquet");
    let mine = d.join("ds.json");
    fs::write(&mine, "{\"my\": \"notes\"}\n").unwrap();
    let ingest = |extra: &[&str]| {
        let mut c = dnnctl();
        c.args(["--quiet", "ingest", "--samples-per-axis", "500"])
            .arg(&log)
            .arg("-o")
            .arg(&dataset)
            .args(extra);
        c
    };
    refused_within(
        &mut ingest(&[]),
        &["ds.json", "not a dnnctl dataset manifest", "--force"],
    );
    assert_eq!(fs::read_to_string(&mine).unwrap(), "{\"my\": \"notes\"}\n");
    assert!(!dataset.exists());
    ok(&mut ingest(&["--force"]));
    assert!(fs::read_to_string(&mine)
        .unwrap()
        .contains("dnnctl_version"));
    // now it is dnnctl's own: replaced without --force
    ok(&mut ingest(&[]));

    // fly: the log of a flight that does not finish
    let flight = d.join("f.mcap");
    let failed = d.join("f.failed.mcap");
    fs::write(&failed, "my own file").unwrap();
    refused_within(
        dnnctl()
            .args(["--quiet", "fly", "--duration", "5", "-o"])
            .arg(&flight),
        &["f.failed.mcap", "not a flight log of dnnctl fly", "--force"],
    );
    assert_eq!(fs::read_to_string(&failed).unwrap(), "my own file");
    assert!(!flight.exists());
    fs::copy(&log, &failed).unwrap();
    fly_to(&flight, &[]);

    // identify: its report files beside the vehicle file
    let vehicle = d.join("v.toml");
    for sibling in [
        "v.identify.md",
        "v.identify.json",
        "v.identify.svg",
        "v.validate.svg",
    ] {
        let path = d.join(sibling);
        fs::write(&path, "mine").unwrap();
        refused_within(
            dnnctl()
                .args(["--quiet", "identify"])
                .arg(&log)
                .arg("-o")
                .arg(&vehicle),
            &[sibling, "not a report file of dnnctl identify", "--force"],
        );
        assert_eq!(fs::read_to_string(&path).unwrap(), "mine");
        fs::remove_file(&path).unwrap();
    }
    assert!(!vehicle.exists());
}

#[test]
fn bad_output_paths_and_names_are_refused_before_any_work() {
    let t = tempdir();
    let d = t.path();
    let log = d.join("a.mcap");
    fly_to(&log, &[]);
    let slash = format!("{}/newdir/", d.display());
    refused_within(
        dnnctl().args(["--quiet", "fly", "--duration", "30", "-o", &slash]),
        &["newdir/", "does not end in a file name"],
    );
    refused_within(
        dnnctl()
            .args(["--quiet", "ingest"])
            .arg(&log)
            .args(["-o", &slash]),
        &["does not end in a file name"],
    );
    refused_within(
        dnnctl()
            .args(["--quiet", "pretrain", "--dataset"])
            .arg(&log)
            .args(["-o", &slash]),
        &["does not end in a file name"],
    );
    let long_file = d.join(format!("{}.mcap", "f".repeat(240)));
    refused_within(
        dnnctl()
            .args(["--quiet", "fly", "--duration", "30", "-o"])
            .arg(&long_file),
        &["longer than 200 bytes"],
    );
    assert!(!d.join("newdir").exists());

    let model = small_model();
    let reports = d.join("R");
    let long = "n".repeat(300);
    refused_within(
        &mut short_run("evaluate", &model, &reports, &long),
        &["--name", "longer than 200 bytes"],
    );
    assert!(!reports.exists(), "an empty directory was left");
    // the --save-online directory inside the report, or the report itself
    for online in [reports.join("n"), reports.join("n/online")] {
        refused_within(
            short_run("evaluate", &model, &reports, "n")
                .arg("--save-online")
                .arg(&online),
            &["is inside", "give two separate places"],
        );
    }
    assert!(!reports.exists());
    for duration in ["1e-320", "0.001"] {
        refused_within(
            dnnctl()
                .args([
                    "--quiet",
                    "evaluate",
                    "--repetitions",
                    "1",
                    "--duration",
                    duration,
                ])
                .arg("--model")
                .arg(&model)
                .arg("--reports")
                .arg(&reports),
            &["--duration", "at least one control period"],
        );
        refused_within(
            dnnctl()
                .args(["--quiet", "fly", "--duration", duration, "-o"])
                .arg(d.join("short.mcap")),
            &["--duration", "at least one control period"],
        );
    }
    assert!(!reports.exists());
}

/// A change to a model file's JSON.
type Edit = dyn Fn(&mut serde_json::Value);

/// The small model with `edit` applied, written to `dir/name`.
fn edited_model(dir: &Path, name: &str, edit: impl Fn(&mut serde_json::Value)) -> PathBuf {
    let mut v: serde_json::Value =
        serde_json::from_slice(&fs::read(small_model()).unwrap()).unwrap();
    edit(&mut v);
    write_file(dir, name, &v.to_string())
}

#[test]
fn implausible_model_files_are_refused_at_load_naming_file_field_and_range() {
    let t = tempdir();
    let d = t.path();
    let cases: Vec<(&str, Box<Edit>, Vec<&str>)> = vec![
        (
            "e_range.json",
            Box::new(|v| v["axes"][0]["control"]["e_range"] = serde_json::json!([1.0, -1.0])),
            vec!["axis x", "control.e_range is [1, -1]", "min < max"],
        ),
        (
            "limit.json",
            Box::new(|v| v["axes"][2]["control"]["command_limit"] = serde_json::json!(1e300)),
            vec!["axis z", "control.command_limit is 1e300", "(0, 100] m/s"],
        ),
        (
            "scaling.json",
            Box::new(|v| v["axes"][1]["output_scaling"]["maximum"] = serde_json::json!([1e308])),
            vec!["axis y", "output_scaling.maximum[0]", "1e308"],
        ),
        (
            "fourth.json",
            Box::new(|v| {
                let z = v["axes"][2].clone();
                v["axes"].as_array_mut().unwrap().push(z);
            }),
            vec!["axes[3].axis", "each axis at most once"],
        ),
    ];
    for (name, edit, needles) in cases {
        let model = edited_model(d, name, edit);
        for extra in [&[][..], &["--open-loop"][..]] {
            let mut cmd = dnnctl();
            cmd.args(["--quiet", "evaluate"])
                .arg("--model")
                .arg(&model)
                .arg("--reports")
                .arg(d.join("R"))
                .args(extra);
            if !extra.is_empty() {
                let log = d.join("log.mcap");
                if !log.exists() {
                    fly_to(&log, &[]);
                }
                cmd.arg("--log").arg(&log);
            }
            let mut all = vec![name];
            all.extend(&needles);
            let err = refused_within(&mut cmd, &all);
            assert!(!err.contains("min > max"), "{err}");
        }
    }
    assert!(!d.join("R").exists());
}

#[test]
fn implausible_vehicle_files_are_refused_naming_file_key_and_range() {
    let t = tempdir();
    let text = fs::read_to_string(repo_root().join("data/vehicles/bebop2.toml")).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("mass_kg"))
        .expect("a mass_kg line")
        .to_string();
    let bad = text.replace(&line, "mass_kg = { value = 1e300, source = \"typo\" }");
    let v = write_file(t.path(), "heavy.toml", &bad);
    refused_within(
        dnnctl()
            .args(["--quiet", "fly", "--vehicle"])
            .arg(&v)
            .arg("-o")
            .arg(t.path().join("f.mcap")),
        &["heavy.toml", "mass_kg", "1e300", "(0, 1000] kg"],
    );
}
