//! Synthetic demo: five controllers (PID, DNN0, DNN and two reference rows) on the paper's three test trajectories, 5 repetitions
//! each, written as a full report.
//!
//! The "flights" are made up, not simulated: the true position is the reference passed
//! through a first-order lag (the controller's tracking lag) plus slowly varying noise, and
//! the online controller's lag shrinks over the flight as if it learned. It exercises every
//! part of the report without the simulator.
//!
//! Run: `cargo run --release -p dnnctl-report --example demo -- [OUT_DIR]`
//! (default: `<temp dir>/dnnctl-report-demo`).

use std::collections::BTreeMap;
use std::path::PathBuf;

use dnnctl_report::{paper_reference, Report, ReportSpec, Trace};

/// A small deterministic generator (SplitMix64), so the demo needs no dependency.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// The paper's three controllers and two reference rows (issue 5).
const CONTROLLERS: [&str; 5] = [
    "PID",
    "DNN0",
    "DNN",
    "PID (tuned to the limit)",
    "PID + feed-forward",
];

const HOVER_S: f64 = 5.0;
const FLIGHT_S: f64 = 120.0;
const DT_S: f64 = 0.01;

/// Reference position at time `t_s`: hover at the start point, then the trajectory.
fn reference_m(trajectory: &str, t_s: f64) -> [f64; 3] {
    let t = (t_s - HOVER_S).max(0.0);
    match trajectory {
        "square" => {
            // side 2 m at 1 m/s, corners at (+-1, +-1)
            let s = (t % 8.0) / 2.0;
            let (side, f) = (s.floor() as u32, s.fract());
            let (x, y) = match side {
                0 => (1.0, -1.0 + 2.0 * f),
                1 => (1.0 - 2.0 * f, 1.0),
                2 => (-1.0, 1.0 - 2.0 * f),
                _ => (-1.0 + 2.0 * f, -1.0),
            };
            [x, y, 1.0]
        }
        name => {
            let v_m_s = if name == "fast circle" { 2.0 } else { 1.0 };
            let w = v_m_s / 1.0;
            [(w * t).cos(), (w * t).sin(), 1.0]
        }
    }
}

fn flight(trajectory: &str, controller: &str, repetition: u32, seed: u64) -> Trace {
    let mut rng = Rng(seed);
    let n = ((HOVER_S + FLIGHT_S) / DT_S) as usize;
    let (lag0_s, lag1_s, noise_m, cost_us) = match controller {
        "PID" => (0.22, 0.22, 0.02, 0.9),
        "DNN0" => (0.26, 0.26, 0.025, 1.6),
        "PID (tuned to the limit)" => (0.17, 0.17, 0.02, 0.9),
        "PID + feed-forward" => (0.06, 0.06, 0.02, 1.0),
        _ => (0.22, 0.07, 0.02, 1.9),
    };
    let speed: f64 = if trajectory == "fast circle" {
        2.0
    } else {
        1.0
    };
    let mut t_s = Vec::with_capacity(n);
    // each repetition's vehicle is a little different (battery, wind)
    let rep_factor = 1.0 + 0.08 * rng.uniform();
    let mut reference = Vec::with_capacity(n);
    let mut actual = Vec::with_capacity(n);
    let mut compute_us = Vec::with_capacity(n);
    let mut pos = reference_m(trajectory, 0.0);
    let mut drift = [0.0; 3];
    let mut clamped = 0u64;
    for k in 0..n {
        let t = k as f64 * DT_S;
        let r = reference_m(trajectory, t);
        let learned = ((t - HOVER_S) / 60.0).clamp(0.0, 1.0);
        let lag_s = lag0_s + (lag1_s - lag0_s) * learned;
        let a = DT_S / (lag_s * rep_factor * speed.sqrt());
        for i in 0..3 {
            // slowly varying disturbance (first-order noise, time constant 2 s)
            drift[i] += (-drift[i] * DT_S / 2.0) + noise_m * 0.1 * rng.uniform();
            pos[i] += a * (r[i] - pos[i]);
        }
        t_s.push(t);
        reference.push(r);
        actual.push([
            pos[0] + drift[0],
            pos[1] + drift[1],
            pos[2] + 0.3 * drift[2],
        ]);
        let jitter = 1.0 + 0.2 * rng.uniform();
        let spike = if rng.next_u64().is_multiple_of(5000) {
            20.0
        } else {
            1.0
        };
        compute_us.push(cost_us * jitter * spike);
        if controller == "DNN" && rng.next_u64().is_multiple_of(4000) {
            clamped += 1;
        }
    }
    let mut trace = Trace::new(
        trajectory, controller, repetition, seed, t_s, reference, actual,
    );
    trace.compute_us = Some(compute_us);
    if controller == "DNN" {
        trace.events = BTreeMap::from([
            ("command_clamped".to_string(), clamped),
            ("nan_guard".to_string(), 0),
        ]);
    }
    trace
}

fn main() {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("dnnctl-report-demo"));
    let mut spec = ReportSpec::new("demo", "Synthetic demo: PID, DNN0 and online DNN");
    spec.paper = paper_reference(&dnnctl_sim::paper::MAE_M, &dnnctl_sim::paper::CONTROLLERS);
    spec.scoring_start_s = HOVER_S;
    spec.settings
        .insert("source".into(), "synthetic (examples/demo.rs)".into());
    spec.settings.insert("control_rate_hz".into(), 100.into());
    spec.settings
        .insert("flight_s".into(), serde_json::json!(FLIGHT_S));
    let mut traces = Vec::new();
    for (ti, trajectory) in ["slow circle", "fast circle", "square"].iter().enumerate() {
        for (ci, controller) in CONTROLLERS.iter().enumerate() {
            for rep in 0..5u32 {
                let seed = 1000 + 100 * ti as u64 + 10 * ci as u64 + rep as u64;
                traces.push(flight(trajectory, controller, rep, seed));
            }
        }
    }
    let report = match Report::compute(&spec, &traces) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    if let Err(e) = report.write(&out) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
    for g in &report.groups {
        println!(
            "{:12} {:5} MAE {:.3} ± {:.3} m",
            g.trajectory, g.controller, g.mae_m.mean, g.mae_m.std
        );
    }
    println!("wrote {}", out.display());
}
