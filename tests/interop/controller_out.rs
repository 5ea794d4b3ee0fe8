//! The learned controller as a Python module (crates/dnnctl-py, built with maturin) commands
//! what the CLI's shadow mode did, bit for bit (`tests/python/controller_check.py`), as the C
//! example does in `tests/controller_out.rs`.

use std::fs;
use std::path::PathBuf;

use crate::python::python;
use crate::util::shadow::shadow;
use crate::util::{ok, repo_root};

#[test]
fn the_python_module_commands_what_shadow_mode_did_bit_for_bit() {
    let f = shadow();
    let root = repo_root();
    let wheels = f.dir.join("wheels");
    let site = f.dir.join("site");
    // Its own target directory: this test runs inside `cargo test`, which holds the
    // workspace's.
    ok(python()
        .args(["-m", "maturin", "build", "--release", "--quiet", "-m"])
        .arg(root.join("crates/dnnctl-py/Cargo.toml"))
        .arg("--target-dir")
        .arg(root.join("target/maturin"))
        .arg("-o")
        .arg(&wheels)
        .arg("--interpreter")
        .arg(python_exe()));
    let wheel = fs::read_dir(&wheels)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "whl"))
        .expect("a wheel");
    ok(python()
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--disable-pip-version-check",
            "--target",
        ])
        .arg(&site)
        .arg(&wheel));
    let out = ok(python()
        .env("PYTHONPATH", &site)
        .arg(root.join("tests/python/controller_check.py"))
        .arg(&f.model)
        .arg(&f.steps)
        .arg(&f.dir));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(summary["steps"].as_u64().unwrap() >= 12_000, "{summary}");
    eprintln!("python module: {summary}");
}

fn python_exe() -> PathBuf {
    std::env::var_os("DNNCTL_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".venv/bin/python"))
}
