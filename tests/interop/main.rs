//! The interop tests: dnnctl against third-party writers and readers run in Python (Foxglove's
//! MCAP libraries, rosbags, pyulog, polars, pandas, pyarrow 14, maturin), from the
//! environment `scripts/test.sh` sets up (`.venv`, `.venv-pyarrow14`, or `DNNCTL_PYTHON` and
//! `DNNCTL_PYTHON_PYARROW14`). Built only with the feature `interop`:
//!
//! ```sh
//! cargo test --release --features interop --test interop
//! ```
//!
//! The Python-free tests of the binary are in `tests/tests.rs`; both share `tests/util/`.

// Each binary uses its own part of the shared helpers.
#[allow(dead_code)]
#[path = "../util/mod.rs"]
mod util;

mod python_env;

/// The interop Python and the scripts in `tests/python/`.
mod python {
    use std::path::PathBuf;
    use std::process::Command;

    /// The Python interpreter of the test environment ([`crate::python_env`]).
    pub fn python() -> Command {
        crate::python_env::python_in(&crate::util::repo_root())
    }

    /// A script in `tests/python/`.
    pub fn python_script(name: &str) -> PathBuf {
        crate::util::repo_root().join("tests/python").join(name)
    }
}

mod controller_out;
mod csv_thrust;
mod faults_bags;
mod faults_data;
mod faults_outputs;
mod fly;
mod identify;
mod identify_layouts;
mod ingest;
mod ingest_bags;
mod ingest_exports;
mod ingest_layouts;
mod ingest_ulog;
mod logs;
mod old_readers;
mod python_thrust;
mod tracking;
mod tracking_bags;
mod ulog_thrust;
