//! The output-path fault matrix: every way an output path can point at something the user
//! has (an input, a device, a link, a read-only file, a folder that is not a report, a place
//! outside the reports folder) is refused before any work, with a message naming the path
//! and a non-zero exit, and leaves what was there byte for byte; a failed flight never
//! replaces the previous log; a run killed at any moment leaves the previous output or the
//! complete new one, never half of one, and its temporaries are gone after the next run.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use crate::util::*;

/// A short flight log, its dataset and a small DNN0, made once per test run.
struct Fixture {
    _dir: tempfile::TempDir,
    log: PathBuf,
    dataset: PathBuf,
    model: PathBuf,
}

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let dir = tempdir();
        let log = dir.path().join("logs/good.mcap");
        ok(dnnctl()
            .args([
                "--quiet",
                "fly",
                "--trajectory",
                "eight",
                "--duration",
                "30",
                "-o",
            ])
            .arg(&log));
        let dataset = dir.path().join("ds.parquet");
        ok(dnnctl()
            .args(["--quiet", "ingest", "--samples-per-axis", "2000", "-o"])
            .arg(&dataset)
            .arg(&log));
        let model = dir.path().join("m.json");
        ok(dnnctl()
            .args([
                "--quiet",
                "pretrain",
                "--max-iters",
                "20",
                "--random-search-iters",
                "2",
            ])
            .arg("--dataset")
            .arg(&dataset)
            .arg("-o")
            .arg(&model));
        Fixture {
            _dir: dir,
            log,
            dataset,
            model,
        }
    })
}

/// Every file under `dir` with its bytes, sorted, to compare a tree before and after.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                stack.push(e.path());
            } else if t.is_file() {
                out.push((e.path(), fs::read(e.path()).unwrap()));
            } else {
                out.push((e.path(), b"(special)".to_vec()));
            }
        }
    }
    out.sort();
    out
}

/// `evaluate --open-loop` of the fixture's log through `model`, into `<reports>/<name>`.
fn shadow_cmd(reports: &Path, name: &str, model: &Path) -> Command {
    let mut c = dnnctl();
    c.args(["--quiet", "evaluate", "--open-loop", "--model"])
        .arg(model)
        .arg("--log")
        .arg(&fixture().log)
        .arg("--reports")
        .arg(reports)
        .args(["--name", name]);
    c
}

/// `ingest INPUT -o OUTPUT` of 500 samples per axis.
fn ingest_cmd(input: &Path, output: &Path) -> Command {
    let mut c = dnnctl();
    c.args(["--quiet", "ingest", "--samples-per-axis", "500"])
        .arg(input)
        .arg("-o")
        .arg(output);
    c
}

/// A short closed-loop `evaluate` of the fixture's model into `<reports>/<name>`.
fn closed_loop_cmd(reports: &Path, name: &str) -> Command {
    let mut c = dnnctl();
    c.args([
        "--quiet",
        "evaluate",
        "--duration",
        "20",
        "--repetitions",
        "1",
    ])
    .arg("--model")
    .arg(&fixture().model)
    .arg("--reports")
    .arg(reports)
    .args(["--name", name]);
    c
}

fn shadow(reports: &Path, name: &str) -> Output {
    fails(&mut shadow_cmd(reports, name, &fixture().model))
}

#[test]
fn report_names_are_one_plain_name_and_foreign_folders_are_never_replaced() {
    let top = tempdir();
    let reports = top.path().join("R");
    fs::create_dir_all(reports.join("X")).unwrap();
    fs::write(reports.join("X/precious.txt"), "keep").unwrap();
    fs::write(top.path().join("beside.txt"), "keep too").unwrap();
    let before = snapshot(top.path());

    // a folder that is no report, in both modes
    refused(
        &shadow(&reports, "X"),
        &["R/X", "is not a dnnctl shadow-mode report"],
    );
    for (name, needle) in [
        ("..", "--name \"..\""),
        (".", "--name \".\""),
        ("", "--name \"\""),
        ("../x", "path separator"),
        ("/abs", "path separator"),
        (".hidden", "starts with a dot"),
    ] {
        refused(&shadow(&reports, name), &[needle]);
        let out = fails(&mut closed_loop_cmd(&reports, name));
        refused(&out, &[needle]);
    }
    let out = fails(&mut closed_loop_cmd(&reports, "X"));
    refused(&out, &["is not a dnnctl evaluate report"]);
    // refused before flying anything: nothing written anywhere
    assert_eq!(snapshot(top.path()), before);
}

#[test]
fn shadow_and_closed_loop_reports_never_replace_each_other_or_their_inputs() {
    let f = fixture();
    let top = tempdir();
    let reports = top.path().join("reports");
    ok(&mut shadow_cmd(&reports, "s", &f.model));
    assert!(reports.join("s/shadow.json").exists());
    // a shadow report is replaced by a shadow report, and leaves no staging behind
    ok(&mut shadow_cmd(&reports, "s", &f.model));
    let names: Vec<String> = fs::read_dir(&reports)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["s"]);
    let before = snapshot(top.path());
    let out = fails(&mut closed_loop_cmd(&reports, "s"));
    refused(&out, &["is not a dnnctl evaluate report"]);
    // a model kept inside the report it would replace
    let model_inside = reports.join("s/m.json");
    fs::copy(&f.model, &model_inside).unwrap();
    let before_inside = snapshot(top.path());
    let out = fails(&mut shadow_cmd(&reports, "s", &model_inside));
    refused(&out, &["m.json", "is inside it"]);
    assert_eq!(snapshot(top.path()), before_inside);
    fs::remove_file(&model_inside).unwrap();
    assert_eq!(snapshot(top.path()), before);
}

#[test]
fn an_output_equal_to_an_input_is_refused_and_the_input_kept() {
    let f = fixture();
    let dir = tempdir();
    let log = dir.path().join("same.mcap");
    fs::copy(&f.log, &log).unwrap();
    let csv = dir.path().join("same.csv");
    ok(dnnctl()
        .args(["--quiet", "fly", "--duration", "10", "-o"])
        .arg(&csv));
    let ds = dir.path().join("d/ds.parquet");
    fs::create_dir_all(ds.parent().unwrap()).unwrap();
    fs::copy(&f.dataset, &ds).unwrap();
    fs::copy(f.dataset.with_extension("json"), ds.with_extension("json")).unwrap();
    let before = snapshot(dir.path());
    let ingest = |input: &Path, output: &Path| fails(&mut ingest_cmd(input, output));
    refused(&ingest(&csv, &csv), &["same.csv", "same file as the input"]);
    refused(
        &ingest(&log, &log),
        &["same.mcap", "same file as the input"],
    );
    // the same file under another name
    let alias = dir.path().join("d/../same.mcap");
    refused(&ingest(&log, &alias), &["same file as the input"]);
    // a file inside an input folder
    refused(&ingest(dir.path(), &log), &["same file as the input"]);
    // the manifest would overwrite the dataset
    refused(
        &ingest(&log, &dir.path().join("x.json")),
        &["must not end in .json"],
    );
    for out in [ds.clone(), ds.with_extension("json")] {
        let o = fails(&mut pretrain_cmd(&ds, &out));
        refused(&o, &["same file as the input"]);
    }
    assert_eq!(snapshot(dir.path()), before);
}

#[cfg(unix)]
#[test]
fn devices_links_folders_and_read_only_files_are_never_replaced() {
    use std::os::unix::fs::PermissionsExt;
    let f = fixture();
    let dir = tempdir();
    let target = dir.path().join("target.parquet");
    fs::write(&target, "keep").unwrap();
    let link = dir.path().join("link.parquet");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let read_only = dir.path().join("ro.parquet");
    fs::write(&read_only, "keep").unwrap();
    fs::set_permissions(&read_only, fs::Permissions::from_mode(0o444)).unwrap();
    let fifo = dir.path().join("fifo.parquet");
    ok(std::process::Command::new("mkfifo").arg(&fifo));
    let folder = dir.path().join("folder.parquet");
    fs::create_dir(&folder).unwrap();
    let mut cases: Vec<(PathBuf, &str)> = vec![
        (link.clone(), "symbolic link"),
        (read_only.clone(), "read-only"),
        (fifo.clone(), "FIFO"),
        (folder.clone(), "is a directory"),
    ];
    // a character device, where this user may make one (root, as in CI)
    let device = dir.path().join("null.parquet");
    let made = std::process::Command::new("mknod")
        .args(["-m", "666"])
        .arg(&device)
        .args(["c", "1", "3"])
        .output()
        .is_ok_and(|o| o.status.success());
    if made {
        cases.push((device.clone(), "character device"));
    }
    let before = snapshot(dir.path());
    for (out, needle) in &cases {
        let o = fails(&mut ingest_cmd(&f.log, out));
        refused(&o, &[needle]);
        let o = fails(
            dnnctl()
                .args([
                    "--quiet",
                    "fly",
                    "--duration",
                    "5",
                    "--format",
                    "mcap",
                    "-o",
                ])
                .arg(out),
        );
        refused(&o, &[needle]);
        let o = fails(&mut pretrain_cmd(&f.dataset, out));
        refused(&o, &[needle]);
    }
    assert_eq!(snapshot(dir.path()), before);
    if made {
        let meta = fs::symlink_metadata(&device).unwrap();
        use std::os::unix::fs::FileTypeExt;
        assert!(meta.file_type().is_char_device());
    }
    // a folder that cannot be written (meaningful where permissions bind: not for root)
    let locked = dir.path().join("locked");
    fs::create_dir(&locked).unwrap();
    fs::set_permissions(&locked, fs::Permissions::from_mode(0o555)).unwrap();
    if fs::write(locked.join("probe"), "x").is_err() {
        let o = fails(&mut ingest_cmd(&f.log, &locked.join("ds.parquet")));
        refused(&o, &["locked", "writing in the folder"]);
    }
    fs::set_permissions(&locked, fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn a_failed_flight_leaves_the_previous_log_and_writes_its_own_beside_it() {
    let dir = tempdir();
    let out = dir.path().join("c.mcap");
    fs::write(&out, "S").unwrap();
    // 30 m/s, the most --wind takes, blows the vehicle out of the flight box.
    let o = fails(
        dnnctl()
            .args([
                "--quiet",
                "fly",
                "--duration",
                "10",
                "--wind",
                "30,0,0",
                "-o",
            ])
            .arg(&out),
    );
    refused(&o, &["did not finish", "c.failed.mcap"]);
    assert_eq!(fs::read(&out).unwrap(), b"S");
    assert!(dir.path().join("c.failed.mcap").metadata().unwrap().len() > 0);
}

#[test]
fn a_manifest_copy_of_another_dataset_is_noticed_and_the_embedded_one_used() {
    let f = fixture();
    let dir = tempdir();
    let ds = dir.path().join("ds.parquet");
    ok(dnnctl()
        .args(["--quiet", "ingest", "--samples-per-axis", "1000", "-o"])
        .arg(&ds)
        .arg(&f.log));
    let model_with = |name: &str| {
        let model = dir.path().join(name);
        let out = ok(dnnctl()
            .args(["pretrain", "--quiet", "--max-iters", "5", "--dataset"])
            .arg(&ds)
            .arg("-o")
            .arg(&model));
        (fs::read(model).unwrap(), stderr(&out))
    };
    let (good, quiet) = model_with("good.json");
    assert!(!quiet.contains("warning"), "{quiet}");
    // the manifest of the fixture's dataset (2,000 samples per axis) beside this one
    fs::copy(f.dataset.with_extension("json"), ds.with_extension("json")).unwrap();
    let (stale, warned) = model_with("stale.json");
    assert!(
        warned.contains("ds.json") && warned.contains("not the dataset's"),
        "{warned}"
    );
    // the same model: the ranges and settings come from the manifest in the dataset
    assert_eq!(stale, good);
    fs::remove_file(ds.with_extension("json")).unwrap();
    assert_eq!(model_with("missing.json").0, good);
}

/// The SHA-256 the manifest beside `ds` records, and the dataset's own.
fn pair_hashes(ds: &Path) -> (String, String) {
    use sha2::Digest;
    let m: serde_json::Value =
        serde_json::from_slice(&fs::read(ds.with_extension("json")).unwrap()).unwrap();
    let recorded = m["dataset_sha256"].as_str().unwrap().to_string();
    let actual = sha2::Sha256::digest(fs::read(ds).unwrap())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    (recorded, actual)
}

fn hidden_temporaries(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn a_run_killed_at_any_moment_leaves_the_previous_output_or_the_whole_new_one() {
    let f = fixture();
    let dir = tempdir();
    let logs = dir.path().join("logs");
    ok(dnnctl()
        .args(["--quiet", "fly", "--training-set", "-o"])
        .arg(&logs));
    let out = dir.path().join("out");
    fs::create_dir(&out).unwrap();
    let ds = out.join("ds.parquet");
    let ingest = |n: &str| {
        let mut c = dnnctl();
        c.args(["--quiet", "ingest", "--samples-per-axis", n, "-o"])
            .arg(&ds)
            .arg(&logs);
        c
    };
    // the complete new output, and the previous one it replaces
    ok(&mut ingest("20000"));
    let new = (
        fs::read(&ds).unwrap(),
        fs::read(ds.with_extension("json")).unwrap(),
    );
    ok(&mut ingest("10000"));
    let old = (
        fs::read(&ds).unwrap(),
        fs::read(ds.with_extension("json")).unwrap(),
    );
    assert_ne!(old.0, new.0);
    let started = Instant::now();
    // how long a whole run takes: the kills are spread over it
    let t = Instant::now();
    ok(&mut ingest("20000"));
    let took = t.elapsed();
    ok(&mut ingest("10000"));
    let (mut saw_old, mut saw_new) = (0, 0);
    for i in 0..16u32 {
        let delay = took.mul_f64(f64::from(i) / 14.0);
        let mut child = ingest("20000").spawn().unwrap();
        std::thread::sleep(delay);
        let _ = child.kill();
        let _ = child.wait();
        let now = fs::read(&ds).unwrap();
        let (recorded, actual) = pair_hashes(&ds);
        if recorded != actual {
            // killed between the two renames: the new dataset, whole, beside the previous
            // run's copy of the manifest, which pretrain notices (tested above)
            assert_eq!(
                now, new.0,
                "kill after {delay:?}: a stale copy beside the previous dataset"
            );
        }
        if now == old.0 {
            saw_old += 1;
        } else {
            assert_eq!(now, new.0, "kill after {delay:?}: a partial dataset");
            saw_new += 1;
            ok(&mut ingest("10000"));
        }
    }
    assert!(
        saw_old > 0,
        "no kill landed before the rename ({saw_new} after)"
    );
    // the temporaries of the killed runs are removed by the next run
    ok(&mut ingest("10000"));
    assert_eq!(hidden_temporaries(&out), Vec::<String>::new());
    // a killed pretrain leaves the previous model
    let model = out.join("m.json");
    fs::copy(&f.model, &model).unwrap();
    let previous = fs::read(&model).unwrap();
    for delay_ms in [50, 200, 400] {
        let mut child = dnnctl()
            .args(["--quiet", "pretrain", "--max-iters", "300", "--dataset"])
            .arg(&ds)
            .arg("-o")
            .arg(&model)
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = child.kill();
        let status = child.wait().unwrap();
        if !status.success() {
            assert_eq!(fs::read(&model).unwrap(), previous);
        }
    }
    assert!(started.elapsed() < Duration::from_secs(600));
}

#[test]
fn a_killed_report_leaves_the_previous_report_whole_and_no_staging_after_the_next_run() {
    let f = fixture();
    let dir = tempdir();
    let reports = dir.path().join("reports");
    let shadow = || shadow_cmd(&reports, "s", &f.model);
    let t = Instant::now();
    ok(&mut shadow());
    let took = t.elapsed();
    let report = snapshot(&reports.join("s"));
    for i in 0..10u32 {
        let mut child = shadow().spawn().unwrap();
        std::thread::sleep(took.mul_f64(f64::from(i) / 9.0));
        let _ = child.kill();
        let _ = child.wait();
        // the same inputs give the same report: the previous one or the new one, whole
        assert_eq!(snapshot(&reports.join("s")), report, "kill {i}");
    }
    ok(&mut shadow());
    let names: Vec<String> = fs::read_dir(&reports)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["s"],
        "staging directories of killed runs are removed"
    );
}
