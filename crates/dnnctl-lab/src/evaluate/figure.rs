//! The figure `dnn0-vs-pid.svg` beside evaluate's report: DNN0's commands computed open loop
//! from a PID flight's errors, against the PID's.

use dnnctl_nn::inputs::InputHistory;
use dnnctl_sim::sim::Flight;
use serde_json::json;

use crate::error::Result;
use crate::nets::NetControllers;

/// The figure `dnn0-vs-pid.svg`: on a PID flight that DNN0 never saw (an evaluation seed; the
/// fast circle when flown), DNN0's command computed open loop from the same errors against the
/// PID's, for the x axis (pitch), over 10 s after the hover; and its NSE against the PID's
/// command over the whole flight, per axis, in `dnn0-vs-pid.json`.
pub(super) fn dnn0_vs_pid(
    nets: &NetControllers,
    trajectory: &str,
    flight: &Flight,
    staged: &dnnctl_io::StagedDir,
) -> Result<()> {
    let mut dnn0 = nets.controllers(false);
    let mut history = InputHistory::new();
    let (mut t, mut pid_u, mut net_u) = (Vec::new(), Vec::new(), Vec::new());
    for s in &flight.steps {
        let inputs = history.push(&s.error_m, &s.error_rate_m_s);
        t.push(s.t_s);
        pid_u.push([
            s.command.pitch_rad,
            s.command.roll_rad,
            s.command.vertical_velocity_m_s,
        ]);
        net_u.push(dnn0.step(&inputs));
    }
    let nse: Vec<f64> = (0..3)
        .map(|a| {
            let pid: Vec<f64> = pid_u.iter().map(|u: &[f64; 3]| u[a]).collect();
            let net: Vec<f64> = net_u.iter().map(|u: &[f64; 3]| u[a]).collect();
            dnnctl_report::nse(&pid, &net)
        })
        .collect();
    let window: Vec<usize> = (0..t.len())
        .filter(|&k| t[k] >= 20.0 && t[k] < 30.0)
        .collect();
    let pick = |v: &[[f64; 3]]| window.iter().map(|&k| v[k][0]).collect::<Vec<f64>>();
    let times: Vec<f64> = window.iter().map(|&k| t[k]).collect();
    let series = [
        dnnctl_report::Series {
            name: "PID (flown)".into(),
            t_s: times.clone(),
            values: pick(&pid_u),
        },
        dnnctl_report::Series {
            name: "DNN0 (same errors)".into(),
            t_s: times,
            values: pick(&net_u),
        },
    ];
    let title = format!("{trajectory}: pitch command, DNN0 against the PID on a held-out flight");
    let svg = dnnctl_report::time_series_svg(
        "dnn0-vs-pid.svg",
        &title,
        "pitch command theta* [rad]",
        &series,
    )?;
    let json = serde_json::to_string_pretty(
        &json!({ "trajectory": trajectory, "seed": "first repetition", "nse_dnn0_vs_pid": { "x": nse[0], "y": nse[1], "z": nse[2] } }),
    )? + "\n";
    for (name, bytes) in [
        ("dnn0-vs-pid.svg", svg.into_bytes()),
        ("dnn0-vs-pid.json", json.into_bytes()),
    ] {
        staged.write(name, &bytes)?;
    }
    Ok(())
}
