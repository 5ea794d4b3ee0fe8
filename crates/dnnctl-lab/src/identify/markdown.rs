//! The Markdown report of `dnnctl identify`: every value of the vehicle file with how it was
//! decided, the fits with their quality, what could not be identified and why, and the
//! validation flights.

use std::fmt::Write as _;

use dnnctl_ident::Report;

use super::{IdentifyFiles, Validation};

fn name(p: &std::path::Path) -> String {
    p.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

pub(super) fn markdown(r: &Report, validation: &[Validation], files: &IdentifyFiles) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Vehicle identification: {}\n", name(&files.vehicle));
    let _ = writeln!(
        s,
        "From {} log(s) ({}): {} control steps in {} segments at {:.2} Hz, pose at {:.2} Hz.\n",
        r.logs.len(),
        r.logs.join(", "),
        r.control_steps,
        r.segments,
        r.control_rate_hz,
        r.pose_rate_hz
    );
    if r.no_commands {
        let _ = writeln!(
            s,
            "The logs have no commands (tracking logs: pose and reference only): the control \
             steps are the reference's; what is fitted from the commands (the latency, the \
             loops, the limits, the PID) stays at the base vehicle's ({}).\n",
            dnnctl_ident::NO_COMMANDS
        );
    }
    if let Some([x, y, z]) = r.logged_tracking_mae_m {
        let _ = writeln!(
            s,
            "The logged flight's tracking: mean |reference - pose| per axis (heading frame) \
             x {x:.4} m, y {y:.4} m, z {z:.4} m.\n"
        );
    }
    let _ = writeln!(
        s,
        "## Values\n\n| key | value | how | source |\n|---|---|---|---|"
    );
    for d in &r.values {
        let v: Vec<String> = d.value.iter().map(|v| format!("{v:.6}")).collect();
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {} |",
            d.key,
            v.join(", "),
            d.status,
            d.source.replace('|', "/")
        );
    }
    pid_table(&mut s, r);
    attitude_and_loops(&mut s, r, files);
    if !r.not_identified.is_empty() {
        let _ = writeln!(s, "\n## Not identified (left at the base vehicle's)\n");
        for (what, why) in &r.not_identified {
            let _ = writeln!(s, "- `{what}`: {why}");
        }
    }
    open_loop(&mut s, validation);
    if !validation.is_empty() {
        let _ = writeln!(
            s,
            "\n## The sim-to-real gap\n\nEach log's reference flown in the simulator with the identified vehicle and PID \
             (figure: {}). Mean |error| per axis, heading frame, m:\n\n| log | recorded x | y | z | simulated x | y | z | simulated flight |\n|---|---|---|---|---|---|---|---|",
            name(&files.validate_svg)
        );
        for v in validation {
            let [a, b, c] = v.recorded_mae_m;
            let simulated = v.simulated_mae_m.map_or_else(
                || "not validated | not validated | not validated".to_string(),
                |[d, e, f]| format!("{d:.4} | {e:.4} | {f:.4}"),
            );
            let _ = writeln!(
                s,
                "| {} | {a:.4} | {b:.4} | {c:.4} | {simulated} | {} |",
                v.log, v.stop
            );
        }
    }
    s
}

/// The open-loop prediction of each log, per vehicle and horizon.
fn open_loop(s: &mut String, validation: &[Validation]) {
    if validation.iter().all(|v| v.open_loop.is_empty()) {
        return;
    }
    let _ = writeln!(
        s,
        "\n## Open-loop prediction\n\nThe recorded commands flown through the identified vehicle and through the base, \
         with no outer controller, from the log's own state (position, attitude, and velocity and rates by central \
         differences over {:.2} s) at start times a second apart; the predicted position against the logged one. \
         |error| per axis (x, y in the heading frame of the start, z up), m, median (p90) over the windows; a window \
         that crashed or left the flight box is counted, not a number.\n\n\
         | log | vehicle | after | windows | failed | x | y | z |\n|---|---|---|---|---|---|---|---|",
        2.0 * super::open_loop::DIFF_HALF_S
    );
    for v in validation {
        for o in &v.open_loop {
            if let Some(why) = &o.not_predicted {
                let _ = writeln!(
                    s,
                    "| {} | {} | | 0 | | not predicted: {why} | | |",
                    v.log, o.vehicle
                );
                continue;
            }
            for h in &o.horizons {
                let cell = |axis: usize| match (h.median_m, h.p90_m) {
                    (Some(m), Some(p)) => format!("{:.4} ({:.4})", m[axis], p[axis]),
                    _ => "not validated".to_string(),
                };
                let _ = writeln!(
                    s,
                    "| {} | {} | {} s | {} | {} | {} | {} | {} |",
                    v.log,
                    o.vehicle,
                    h.horizon_s,
                    h.predicted + h.failed,
                    h.failed,
                    cell(0),
                    cell(1),
                    cell(2)
                );
            }
            if let Some(first) = &o.first_failure {
                let _ = writeln!(
                    s,
                    "| {} | {} | first failed window | | | {first} | | |",
                    v.log, o.vehicle
                );
            }
        }
    }
}

/// The fitted PID per axis, each with whether it is written into the vehicle file.
fn pid_table(s: &mut String, r: &Report) {
    if r.pid.is_empty() {
        return;
    }
    let source = r.vehicle().pid.as_ref().map_or(
        "No axis passed its gates: the vehicle file has no [pid] table.",
        |p| p.source.as_str(),
    );
    let _ = writeln!(s, "\n## The PID that flew the logs\n\n{source}\n\n| axis | kp | ki | kd | R^2 | samples | written |\n|---|---|---|---|---|---|---|");
    for f in &r.pid {
        let written = f.rejected.as_ref().map_or("identified".to_string(), |why| {
            format!("no, the base's: {why}")
        });
        let _ = writeln!(
            s,
            "| {} | {:.5} | {:.5} | {:.5} | {:.4} | {} | {} |",
            f.axis, f.kp, f.ki, f.kd, f.quality.r2, f.quality.samples, written
        );
    }
}

/// Whether the fit's `keys` are written as identified, or stay at the base's and why.
fn verdict(r: &Report, keys: &[&str]) -> String {
    let mut out = Vec::new();
    for k in keys {
        let identified = r
            .values
            .iter()
            .any(|d| d.key == *k && d.status == dnnctl_ident::Status::Identified);
        if identified {
            out.push(format!("`{k}` written as identified."));
        } else {
            let why = r
                .not_identified
                .iter()
                .find(|(key, _)| key == k)
                .map_or("not identified", |(_, w)| w.as_str());
            out.push(format!(
                "`{k}` not written (the base's value stands): {why}."
            ));
        }
    }
    out.join(" ")
}

/// The attitude loop and latency, the vertical loop and the drag, as far as fitted, each
/// with whether its values are written.
fn attitude_and_loops(s: &mut String, r: &Report, files: &IdentifyFiles) {
    if let Some(a) = &r.attitude {
        let _ = writeln!(
            s,
            "\n## Attitude loop and latency\n\nLatency {:.4} s: scanned {:.4} s (the output error per scanned latency is in the JSON), \
             then refined together with both axes' loops by least output error on SO(3), {:.4} rad^2 after {} Gauss-Newton iterations. \
             The identified model, fed the delayed command alone, follows the measured pitch within {:.4} rad on average \
             (figure: {}). wn and zeta are the refined values; least squares alone gave the values in brackets, and the fit \
             qualities.",
            a.latency_s,
            a.scan_latency_s,
            a.output_error_rad2,
            a.refine_iterations,
            a.trace_mae_rad,
            name(&files.fit_svg)
        );
        let _ = writeln!(
            s,
            "\n{}\n",
            verdict(
                r,
                &[
                    "latency_s",
                    "attitude_natural_frequency_rad_s",
                    "attitude_damping_ratio"
                ]
            )
        );
        let _ = writeln!(s, "| axis | wn (rad/s) | zeta | R^2 | residual | samples | condition | command std (rad) |\n|---|---|---|---|---|---|---|---|");
        for x in &a.axes {
            let q = &x.quality;
            let _ = writeln!(
                s,
                "| {} | {:.3} ({:.3}) | {:.3} ({:.3}) | {:.4} | {:.3e} | {} | {:.0} | {:.4} |",
                x.axis,
                x.natural_frequency_rad_s,
                x.least_squares[0],
                x.damping_ratio,
                x.least_squares[1],
                q.r2,
                q.residual_std,
                q.samples,
                q.condition,
                x.command_std_rad
            );
        }
    }
    if let Some(v) = &r.vertical {
        let q = &v.quality;
        let _ = writeln!(s, "\n## Vertical loop\n\nMass factor {:.4}, gain {:.3} 1/s (drag seen vertically {:.3} N s/m); R^2 {:.4}, {} windows, condition {:.0}, command std {:.3} m/s. {}", v.mass_factor, v.gain_1_s, v.drag_n_s_per_m, q.r2, q.samples, q.condition, v.command_std_m_s, verdict(r, &["mass_factor", "vertical_velocity_gain_1_s"]));
    }
    if let Some(v) = &r.thrust {
        let q = &v.quality;
        let _ = writeln!(s, "\n## Vertical thrust balance\n\nMass {:.4} kg ({:.4} of the base's; drag seen vertically {:.3} N s/m); R^2 {:.4}, {} windows, condition {:.0}, thrust command {:.4} N, std {:.4} N. {}", v.mass_kg, v.mass_factor, v.drag_n_s_per_m, q.r2, q.samples, q.condition, v.command_mean_n, v.command_std_n, verdict(r, &["mass_kg"]));
    }
    if let Some(d) = &r.drag {
        let q = &d.quality;
        let _ = writeln!(s, "\n## Drag\n\n{:.4} N s/m, tilt gain {:.4}; R^2 {:.4}, {} windows, condition {:.0}, velocity std {:.3} m/s. {}", d.drag_n_s_per_m, d.tilt_gain, q.r2, q.samples, q.condition, d.velocity_std_m_s, verdict(r, &["drag_n_s_per_m"]));
    }
}
