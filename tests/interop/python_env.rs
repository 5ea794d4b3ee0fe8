//! The Python interpreter of the interop tests, found in one place for the workspace's tests
//! (`tests/interop/main.rs`) and the crates' own (`crates/dnnctl-logs/tests/interop/mod.rs`),
//! which include this file: the environment that `scripts/test.sh` sets up (`.venv/`, packages from
//! `tests/python/requirements.txt`), or `DNNCTL_PYTHON`. Interop tests fail, not skip, when it
//! is missing.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The interpreter, for the repository at `repo_root`.
pub fn python_in(repo_root: &Path) -> Command {
    let exe = std::env::var_os("DNNCTL_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root.join(".venv/bin/python"));
    assert!(
        exe.exists(),
        "Python for interop tests not found at {} (run the tests with scripts/test.sh, which sets it up)",
        exe.display()
    );
    Command::new(exe)
}
