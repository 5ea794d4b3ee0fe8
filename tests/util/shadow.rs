//! The learned controller's shadow-mode run that the controller-out tests compare against: a
//! small DNN0, a 120 s PID flight and `evaluate --open-loop`'s `steps.csv`
//! (`tests/controller_out.rs` for the C example, `tests/interop/controller_out.rs` for the
//! Python module).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use super::{dnnctl, ok, small_dataset, tempdir};

pub struct Shadow {
    _dir: tempfile::TempDir,
    pub dir: PathBuf,
    pub model: PathBuf,
    pub log: PathBuf,
    pub steps: PathBuf,
}

/// `dnnctl --quiet evaluate --open-loop --name NAME --model MODEL --log LOG --reports
/// REPORTS`: shadow mode, its report in `REPORTS/NAME` (`steps.csv` among it).
pub fn shadow_cmd(name: &str, model: &Path, log: &Path, reports: &Path) -> Command {
    let mut cmd = dnnctl();
    cmd.args(["--quiet", "evaluate", "--open-loop", "--name", name])
        .arg("--model")
        .arg(model)
        .arg("--log")
        .arg(log)
        .arg("--reports")
        .arg(reports);
    cmd
}

/// A small DNN0, a 120 s PID flight and its shadow-mode replay, made once per test binary.
pub fn shadow() -> &'static Shadow {
    static SHADOW: OnceLock<Shadow> = OnceLock::new();
    SHADOW.get_or_init(|| {
        let tmp = tempdir();
        let dir = tmp.path().to_path_buf();
        let dataset = small_dataset(&dir);
        let model = dir.join("dnn0.json");
        ok(dnnctl()
            .args(["--quiet", "pretrain", "--max-iters", "40", "--dataset"])
            .arg(&dataset)
            .arg("-o")
            .arg(&model));
        let log = dir.join("circle.mcap");
        ok(dnnctl()
            .args(["--quiet", "fly", "--trajectory", "circle", "--speed", "1.5"])
            .args(["--duration", "120", "-o"])
            .arg(&log));
        ok(&mut shadow_cmd(
            "shadow",
            &model,
            &log,
            &dir.join("reports"),
        ));
        let steps = dir.join("reports/shadow/steps.csv");
        Shadow {
            _dir: tmp,
            dir,
            model,
            log,
            steps,
        }
    })
}
