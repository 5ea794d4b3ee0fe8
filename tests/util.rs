//! Shared helpers: a temporary directory per test, a runner for the binary that prints what it
//! ran when it fails, and the Python interpreter with the interop packages.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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

#[path = "interop_python.rs"]
mod interop_python;

/// The Python interpreter of the test environment ([`interop_python`]).
pub fn python() -> Command {
    interop_python::python_in(&repo_root())
}

/// A script in `tests/python/`.
pub fn python_script(name: &str) -> PathBuf {
    repo_root().join("tests/python").join(name)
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
