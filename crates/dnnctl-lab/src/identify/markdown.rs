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
    if let Some(pid) = &r.vehicle().pid {
        let _ = writeln!(s, "\n## The PID that flew the logs\n\n{}\n\n| axis | kp | ki | kd | R^2 | samples |\n|---|---|---|---|---|---|", pid.source);
        for f in &r.pid {
            let _ = writeln!(
                s,
                "| {} | {:.5} | {:.5} | {:.5} | {:.4} | {} |",
                f.axis, f.kp, f.ki, f.kd, f.quality.r2, f.quality.samples
            );
        }
    }
    attitude_and_loops(&mut s, r, files);
    if !r.not_identified.is_empty() {
        let _ = writeln!(s, "\n## Not identified (left at the base vehicle's)\n");
        for (what, why) in &r.not_identified {
            let _ = writeln!(s, "- `{what}`: {why}");
        }
    }
    if !validation.is_empty() {
        let _ = writeln!(
            s,
            "\n## The sim-to-real gap\n\nEach log's reference flown in the simulator with the identified vehicle and PID \
             (figure: {}). Mean |error| per axis, heading frame, m:\n\n| log | recorded x | y | z | simulated x | y | z | simulated flight |\n|---|---|---|---|---|---|---|---|",
            name(&files.validate_svg)
        );
        for v in validation {
            let [a, b, c] = v.recorded_mae_m;
            let [d, e, f] = v.simulated_mae_m;
            let _ = writeln!(
                s,
                "| {} | {a:.4} | {b:.4} | {c:.4} | {d:.4} | {e:.4} | {f:.4} | {} |",
                v.log, v.stop
            );
        }
    }
    s
}

/// The attitude loop and latency, the vertical loop and the drag, as far as identified.
fn attitude_and_loops(s: &mut String, r: &Report, files: &IdentifyFiles) {
    if let Some(a) = &r.attitude {
        let _ = writeln!(
            s,
            "\n## Attitude loop and latency\n\nLatency {:.4} s: scanned {:.4} s (the output error per scanned latency is in the JSON), \
             then refined together with both axes' loops by least output error on SO(3), {:.4} rad^2 after {} Gauss-Newton iterations. \
             The identified model, fed the delayed command alone, follows the measured pitch within {:.4} rad on average \
             (figure: {}). wn and zeta are the refined values; least squares alone gave the values in brackets, and the fit \
             qualities.\n\n| axis | wn (rad/s) | zeta | R^2 | residual | samples | condition | command std (rad) |\n|---|---|---|---|---|---|---|---|",
            a.latency_s,
            a.scan_latency_s,
            a.output_error_rad2,
            a.refine_iterations,
            a.trace_mae_rad,
            name(&files.fit_svg)
        );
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
        let _ = writeln!(s, "\n## Vertical loop\n\nMass factor {:.4}, gain {:.3} 1/s (drag seen vertically {:.3} N s/m); R^2 {:.4}, {} windows, condition {:.0}, command std {:.3} m/s.", v.mass_factor, v.gain_1_s, v.drag_n_s_per_m, q.r2, q.samples, q.condition, v.command_std_m_s);
    }
    if let Some(d) = &r.drag {
        let q = &d.quality;
        let _ = writeln!(s, "\n## Drag\n\n{:.4} N s/m, tilt gain {:.4}; R^2 {:.4}, {} windows, condition {:.0}, velocity std {:.3} m/s.", d.drag_n_s_per_m, d.tilt_gain, q.r2, q.samples, q.condition, d.velocity_std_m_s);
    }
}
