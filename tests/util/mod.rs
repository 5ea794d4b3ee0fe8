//! Helpers of both test binaries (`tests/tests.rs` and `tests/interop/main.rs`): a temporary
//! directory per test, a runner for the binary that prints what it ran when it fails, the
//! README's commands, small datasets and logs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub mod identify;
pub mod shadow;
pub mod thrust;

/// The built `dnnctl` binary.
pub fn dnnctl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dnnctl"))
}

/// Runs a command, returns its output; panics with everything it printed when `expect_ok`
/// does not match its exit status.
pub fn run(cmd: &mut Command, expect_ok: bool) -> Output {
    let out = cmd.output().expect("failed to start command");
    if out.status.success() != expect_ok {
        panic!(
            "{:?} exited with {} (expected {}):\n--- stdout\n{}\n--- stderr\n{}",
            cmd,
            out.status,
            if expect_ok { "success" } else { "failure" },
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    out
}

pub fn ok(cmd: &mut Command) -> Output {
    run(cmd, true)
}

pub fn fails(cmd: &mut Command) -> Output {
    run(cmd, false)
}

pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A fresh temporary directory, removed when dropped.
pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("tempdir")
}

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The fenced ```` ```sh ```` blocks of a Markdown text, in order, each with the title of the
/// `## ` section it is in.
pub fn sh_blocks(markdown: &str) -> Vec<(String, String)> {
    let mut blocks = Vec::new();
    let mut section = String::new();
    let mut current: Option<String> = None;
    for line in markdown.lines() {
        match current.as_mut() {
            Some(block) => {
                if line.trim_start().starts_with("```") {
                    blocks.push((section.clone(), current.take().unwrap_or_default()));
                } else {
                    block.push_str(line);
                    block.push('\n');
                }
            }
            None => {
                if let Some(title) = line.strip_prefix("## ") {
                    section = title.trim().to_string();
                } else if line.trim_start() == "```sh" {
                    current = Some(String::new());
                }
            }
        }
    }
    assert!(current.is_none(), "an unclosed ```sh block");
    blocks
}

/// The words of one command line of a README block: a trailing `# comment` removed, split at
/// whitespace. Panics on shell syntax beyond words and `VAR=value` (quotes, pipes,
/// redirections, `;`, `&&`, `$(...)`, globs), which the README test does not emulate: a
/// README command that needs a shell feature must not pass this test by accident.
pub fn shell_words(line: &str) -> Vec<String> {
    let code = match line.find(" #") {
        Some(i) => &line[..i],
        None if line.trim_start().starts_with('#') => "",
        None => line,
    };
    for bad in [
        '\'', '"', '|', '>', '<', ';', '&', '`', '*', '?', '(', ')', '\\',
    ] {
        assert!(
            !code.contains(bad),
            "README command uses `{bad}`, which the README test does not run: {line}"
        );
    }
    code.split_whitespace().map(str::to_string).collect()
}

/// Runs a command with a watchdog: kills it and panics (with what it printed) when it has
/// not exited within `limit`, so that a hang fails the test instead of stalling the run.
/// Returns its output and how long it took.
pub fn run_within(cmd: &mut Command, limit: std::time::Duration) -> (Output, std::time::Duration) {
    use std::io::Read;
    use std::process::Stdio;
    let started = std::time::Instant::now();
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("failed to start command");
    let reader = |mut pipe: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            let _ = pipe.read_to_end(&mut buf);
            buf
        })
    };
    let out = reader(Box::new(child.stdout.take().expect("stdout")));
    let err = reader(Box::new(child.stderr.take().expect("stderr")));
    let status = loop {
        if let Some(status) = child.try_wait().expect("waiting for the command") {
            break status;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            let stderr = err.join().unwrap_or_default();
            panic!(
                "{cmd:?} did not finish within {limit:?} (killed); stderr:\n{}",
                String::from_utf8_lossy(&stderr)
            );
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let output = Output {
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    };
    (output, started.elapsed())
}

/// Flies two short PID flights and ingests them into `dir/data/dataset.parquet` (3000
/// samples per axis): a dataset in a few seconds.
pub fn small_dataset(dir: &Path) -> PathBuf {
    let flights = dir.join("flights");
    std::fs::create_dir_all(&flights).unwrap();
    for (traj, plane) in [("circle", "xy"), ("eight", "xz")] {
        ok(dnnctl()
            .args([
                "fly",
                "--quiet",
                "--trajectory",
                traj,
                "--plane",
                plane,
                "--duration",
                "25",
                "-o",
            ])
            .arg(flights.join(format!("{traj}_{plane}.mcap"))));
    }
    let dataset = dir.join("data/dataset.parquet");
    ok(dnnctl()
        .args(["ingest", "--quiet", "--samples-per-axis", "3000", "-o"])
        .arg(&dataset)
        .arg(&flights));
    dataset
}

/// The top-level records of an MCAP: (byte offset, opcode, content length).
pub fn mcap_records(b: &[u8]) -> Vec<(usize, u8, usize)> {
    dnnctl_logs::mcap_in::top_level_records(b)
}

/// The output of `dnnctl ingest FILE -o OUT ARGS`.
pub fn ingest(file: &Path, out: &Path, args: &[&str]) -> Output {
    dnnctl()
        .args(["--quiet", "ingest"])
        .arg(file)
        .arg("-o")
        .arg(out)
        .args(args)
        .output()
        .expect("failed to start dnnctl")
}

/// The manifest (`.json`) beside a dataset.
pub fn manifest(ds: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(ds.with_extension("json")).unwrap()).unwrap()
}

/// `dnnctl fly` for 30 s with seed 7 into `path` (`.mcap` or `.csv`), with `extra` arguments.
pub fn fly_to(path: &Path, extra: &[&str]) {
    fly_seeded(path, 7, extra)
}

/// [`fly_to`] with another seed.
pub fn fly_seeded(path: &Path, seed: u64, extra: &[&str]) {
    let mut cmd = dnnctl();
    cmd.args([
        "--quiet",
        "fly",
        "--duration",
        "30",
        "--seed",
        &seed.to_string(),
        "-o",
    ])
    .arg(path)
    .args(extra);
    ok(&mut cmd);
}

/// A JSON number; panics naming the value when it is not one.
pub fn number(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Asserts a refusal: non-zero exit, no panic, the message contains every `needles`.
pub fn refused(out: &Output, needles: &[&str]) {
    assert!(!out.status.success());
    assert_eq!(out.status.code(), Some(2), "{}", stderr(out));
    let err = stderr(out);
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "expected {n:?} in:\n{err}");
    }
}

/// A 5-iteration `pretrain --dataset DATASET -o OUTPUT`.
pub fn pretrain_cmd(dataset: &Path, output: &Path) -> Command {
    let mut c = dnnctl();
    c.args(["--quiet", "pretrain", "--max-iters", "5", "--dataset"])
        .arg(dataset)
        .arg("-o")
        .arg(output);
    c
}

/// `dnnctl ingest LOG [--mapping MAP] -o OUT ARGS`, the summary on stderr.
pub fn ingest_cmd(log: &Path, map: Option<&Path>, out: &Path, args: &[&str]) -> Command {
    let mut c = dnnctl();
    c.arg("ingest").arg(log).arg("-o").arg(out).args(args);
    if let Some(m) = map {
        c.arg("--mapping").arg(m);
    }
    c
}

/// Writes `text` to `dir/name`; returns the path.
pub fn write_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The mapping of a Crazyflie-style CSV export (`tests/python/make_csv_exports.py`); `deg`
/// false maps the command's degrees as radians (wrongly).
pub fn crazyflie_mapping(deg: bool) -> String {
    let unit = if deg { "unit = \"deg\", " } else { "" };
    format!(
        r#"[csv]
time = "timeTick"
time_unit = "ms"
position = ["stateX", "stateY", "stateZ"]
velocity = ["stateVX", "stateVY", "stateVZ"]
yaw = "stateYaw"
reference_position = ["target_x", "target_y", "target_z"]
reference_velocity = ["target_vx", "target_vy", "target_vz"]
command = ["ctrl_pitch", "ctrl_roll", "ctrl_vz"]
where = "target_z > 0.2"

[csv.fields]
stateYaw = {{ unit = "deg" }}
ctrl_pitch = {{ {unit}sign = -1 }}
ctrl_roll = {{ {unit}sign = 1 }}
"#
    )
}

/// A DNN0 trained on the real training set (fewer samples and iterations than the defaults,
/// to keep the suite fast). Made once per test run.
pub fn model() -> PathBuf {
    static MODEL: std::sync::OnceLock<(tempfile::TempDir, PathBuf)> = std::sync::OnceLock::new();
    MODEL
        .get_or_init(|| {
            let dir = tempdir();
            let logs = dir.path().join("logs");
            let dataset = dir.path().join("dataset.parquet");
            let model = dir.path().join("dnn0.json");
            ok(dnnctl()
                .args(["--quiet", "fly", "--training-set", "-o"])
                .arg(&logs));
            ok(dnnctl()
                .args(["--quiet", "ingest"])
                .arg(&logs)
                .arg("-o")
                .arg(&dataset)
                .args(["--samples-per-axis", "30000"]));
            ok(dnnctl()
                .args(["--quiet", "pretrain", "--dataset"])
                .arg(&dataset)
                .arg("-o")
                .arg(&model)
                .args(["--max-iters", "150", "--seed", "3"]));
            (dir, model)
        })
        .1
        .clone()
}

/// The test binary's `--tune-cache` directory, one per run of the binary, shared by its
/// threads: the tuned reference rows' grids (about 600 training flights, most of a short
/// evaluation's time) are searched once per key in the binary, not in every closed-loop
/// evaluation. The cache locks its directory around a search, so evaluations in parallel
/// threads that miss the same key search it once. Like [`model`]'s, the directory is not
/// removed at the end (statics are not dropped); it holds a few small JSON files.
pub fn tune_cache() -> &'static Path {
    static CACHE: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    CACHE.get_or_init(tempdir).path()
}

/// `cmd` with `--tune-cache` [`tune_cache`]: for the closed-loop evaluations and seed studies
/// that do not test the search or the cache themselves.
pub fn cached(cmd: &mut Command) -> &mut Command {
    cmd.arg("--tune-cache").arg(tune_cache())
}

/// The mean MAE of each (controller, trajectory) of an `evaluate --json` run (NaN where a
/// row has none).
pub fn evaluate_maes(out: &Output) -> Vec<(String, String, f64)> {
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| {
            (
                g["controller"].as_str().unwrap().to_string(),
                g["trajectory"].as_str().unwrap().to_string(),
                g["mae_m"]["mean"].as_f64().unwrap_or(f64::NAN),
            )
        })
        .collect()
}
