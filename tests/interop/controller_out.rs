//! The learned controller as a Python module (crates/dnnctl-py, built with maturin) commands
//! what the CLI's shadow mode did, bit for bit (`tests/python/controller_check.py`), as the C
//! example does in `tests/controller_out.rs`; and with the learner beyond the paper, its
//! `step_ahead` commands what `evaluate --learner ff`'s controller did on closed-loop
//! flights (`tests/python/controller_ff_check.py`).

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use dnnctl_lab::NetControllers;
use dnnctl_online::controller::ReferenceAhead;
use dnnctl_online::Settings;
use dnnctl_sim::controller::{Controller, Observation};
use dnnctl_sim::paper::CENTRE_M;
use dnnctl_sim::sim::{simulate, SimConfig};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape, Trajectory};

use crate::python::python;
use crate::util::shadow::shadow;
use crate::util::{ok, repo_root};

/// The Python module built by maturin and installed in a scratch folder, once per test
/// binary (also `tests/interop/python_thrust.rs`): the folder to put on `PYTHONPATH`.
pub(crate) fn module_site() -> &'static Path {
    static SITE: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &SITE.get_or_init(build_module).1
}

fn build_module() -> (tempfile::TempDir, PathBuf) {
    let tmp = crate::util::tempdir();
    let root = repo_root();
    let wheels = tmp.path().join("wheels");
    let site = tmp.path().join("site");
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
    (tmp, site)
}

#[test]
fn the_python_module_commands_what_shadow_mode_and_evaluate_ff_did_bit_for_bit() {
    let f = shadow();
    let root = repo_root();
    let site = module_site();
    let out = ok(python()
        .env("PYTHONPATH", site)
        .arg(root.join("tests/python/controller_check.py"))
        .arg(&f.model)
        .arg(&f.steps)
        .arg(&f.dir));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(summary["steps"].as_u64().unwrap() >= 12_000, "{summary}");
    eprintln!("python module: {summary}");
    // The learner beyond the paper, on closed-loop flights of `evaluate --learner ff`.
    let flights = [false, true].map(|online| {
        let path = f.dir.join(format!("ff_online_{online}.csv"));
        let settings = Settings::from_json(r#"{"learner": "ff"}"#).unwrap();
        flight_csv(&f.model, settings, online, &SimConfig::default(), &path);
        path
    });
    let out = ok(python()
        .env("PYTHONPATH", site)
        .arg(root.join("tests/python/controller_ff_check.py"))
        .arg(&f.model)
        .args(&flights)
        .arg(&f.dir));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(summary["ff_steps"].as_u64().unwrap() > 2_000, "{summary}");
    eprintln!("python module, ff: {summary}");
}

/// `evaluate --learner ff`'s controller (`dnnctl_lab::NetControllers`, frozen or online) on
/// the slow circle, recording what a node hands `step_ahead` and what it commanded.
struct Recorder<'t> {
    inner: dnnctl_lab::nets::NetController<'t>,
    trajectory: &'t BuiltIn,
    settings: Settings,
    rows: Vec<String>,
}

impl Controller for Recorder<'_> {
    fn command(&mut self, obs: &Observation) -> [f64; 3] {
        let u = self.inner.command(obs);
        let ahead = ReferenceAhead::read(&self.settings, obs.t_s, |t_s| {
            let sample = self.trajectory.sample(t_s);
            (sample.velocity_m_s, sample.acceleration_m_s2)
        });
        let e = &obs.estimate;
        let r = &obs.reference;
        let mut row: Vec<f64> = [e.position_m, e.velocity_m_s].concat();
        row.push(e.euler_rad[2]);
        for v in [r.position_m, r.velocity_m_s, ahead.velocity_m_s] {
            row.extend(v);
        }
        row.extend(ahead.acceleration_m_s2);
        row.extend(u);
        // Shortest round-trip decimals: numpy reads back the same bits.
        let text: Vec<String> = row.iter().map(|x| x.to_string()).collect();
        self.rows.push(text.join(","));
        u
    }
}

/// Writes a 12 s flight (after a 2 s hover) on the slow circle of `evaluate`'s controller
/// with `settings` (frozen or online) in `base`'s simulator to `out`, one row a step (also
/// `tests/interop/python_thrust.rs`).
pub(crate) fn flight_csv(
    model: &Path,
    settings: Settings,
    online: bool,
    base: &SimConfig,
    out: &Path,
) {
    let nets = NetControllers::load(model, settings).unwrap();
    let shape = Shape::Circle {
        radius_m: 1.0,
        speed_m_s: 1.0,
    };
    let trajectory = BuiltIn::new(shape, Plane::Xy, CENTRE_M, 2.0).unwrap();
    let config = SimConfig {
        duration_s: 14.0,
        seed: 1,
        ..*base
    };
    let inner = if online {
        nets.online(&trajectory)
    } else {
        nets.frozen()
    };
    let mut rec = Recorder {
        inner,
        trajectory: &trajectory,
        settings,
        rows: vec!["p,v,yaw,rp,rv,av,aa,u".into()],
    };
    simulate(&config, &trajectory, &mut rec, &mut |_| {}).unwrap();
    fs::write(out, rec.rows.join("\n") + "\n").unwrap();
}

fn python_exe() -> PathBuf {
    std::env::var_os("DNNCTL_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".venv/bin/python"))
}
