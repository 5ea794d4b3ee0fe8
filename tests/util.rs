//! Shared helpers: a temporary directory per test, a runner for the binary that prints what it
//! ran when it fails, and the Python interpreter with the interop packages.

#![allow(dead_code)]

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

/// The Python interpreter of the test environment that `scripts/test.sh` sets up
/// (`.venv/`, packages from `tests/python/requirements.txt`). `DNNCTL_PYTHON` overrides it.
/// Interop tests fail, not skip, when it is missing: run the tests through `scripts/test.sh`.
pub fn python() -> Command {
    let exe = std::env::var_os("DNNCTL_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".venv/bin/python"));
    assert!(
        exe.exists(),
        "Python for interop tests not found at {} (run the tests with scripts/test.sh, which sets it up)",
        exe.display()
    );
    Command::new(exe)
}

/// A script in `tests/python/`.
pub fn python_script(name: &str) -> PathBuf {
    repo_root().join("tests/python").join(name)
}

pub fn exists(p: &Path) -> bool {
    p.exists()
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
