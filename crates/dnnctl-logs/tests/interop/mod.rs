//! The interop Python for the crate's own tests: found by the workspace's one finder
//! (`tests/interop/python_env.rs` at the repository root), run here on a script or `-c` code.

use std::path::{Path, PathBuf};

#[path = "../../../../tests/interop/python_env.rs"]
mod interop_python;

pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs the interop Python with `args`, returns stdout; panics with stderr on failure.
pub fn run_python(args: &[&std::ffi::OsStr]) -> String {
    let out = interop_python::python_in(&repo_root())
        .args(args)
        .output()
        .expect("start python");
    assert!(
        out.status.success(),
        "python {:?} failed:\n{}",
        args,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf8")
}
