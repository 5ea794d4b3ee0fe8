//! `report.md`: the numbers of a `Report` as Markdown tables, with the figures embedded.
//!
//! Laid out like the paper's Table of MAE (rows trajectories, columns controllers) with our
//! mean ± std over repetitions, the paper's numbers beside it, then improvements, windows,
//! maximum error, compute time, events, figures, settings and seeds. Only formatting
//! happens here; every number comes from `Report` (and is in `report.json` unrounded).

use std::fmt::Write as _;

use crate::metrics::Stats;
use crate::plots::{trajectory_files, BOX_PLOT_FILE};
use crate::report::{Report, SCORED};

/// Table cell text: `|` escaped, newlines flattened.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace(['\n', '\r'], " ")
}

fn pm(s: &Stats) -> String {
    if s.n > 1 {
        format!("{:.3} ± {:.3}", s.mean, s.std)
    } else {
        format!("{:.3}", s.mean)
    }
}

fn pct(p: Option<f64>) -> String {
    p.map_or_else(|| "–".to_string(), |p| format!("{p:+.1}"))
}

fn row(out: &mut String, cells: &[String]) {
    out.push('|');
    for c in cells {
        out.push(' ');
        out.push_str(c);
        out.push_str(" |");
    }
    out.push('\n');
}

fn header(out: &mut String, cells: &[String]) {
    row(out, cells);
    row(out, &vec!["---".to_string(); cells.len()]);
}

/// "Findings": the table read out in words, every statement computed from the numbers:
/// for each controller and baseline on how many trajectories its mean MAE is lower, the
/// paper's improvement beside ours, the best controller per trajectory, the largest spread
/// across repetitions, then the caller's notes.
fn findings(o: &mut String, report: &Report) {
    let _ = writeln!(o, "## Findings\n");
    let n_traj = report.trajectories.len();
    let baselines = &report.spec.baselines;
    for (k, baseline) in baselines.iter().enumerate() {
        // A baseline already compared with this one (PID against DNN0) is not repeated.
        let earlier = &baselines[..k];
        for c in report
            .controllers
            .iter()
            .filter(|c| *c != baseline && !earlier.contains(c))
        {
            let mut better = Vec::new();
            let mut worse = Vec::new();
            for t in &report.trajectories {
                let (Some(g), Some(b)) = (report.group(t, c), report.group(t, baseline)) else {
                    continue;
                };
                let pct = report.improvement(t, c, baseline, SCORED);
                let paper = report
                    .paper_improvements
                    .iter()
                    .find(|i| &i.trajectory == t && &i.controller == c && &i.baseline == baseline)
                    .and_then(|i| i.improvement_pct);
                let text = match paper {
                    Some(p) => format!("{} {} (paper {p:+.1} %)", cell(t), pct_text(pct)),
                    None => format!("{} {}", cell(t), pct_text(pct)),
                };
                if g.mae_m.mean < b.mae_m.mean {
                    better.push(text);
                } else {
                    worse.push(text);
                }
            }
            if better.is_empty() && worse.is_empty() {
                continue;
            }
            let mut line = format!(
                "- **{}** has a lower MAE than **{}** on {} of {} trajectories",
                cell(c),
                cell(baseline),
                better.len(),
                n_traj
            );
            if !better.is_empty() {
                let _ = write!(line, ": {}", better.join(", "));
            }
            if !worse.is_empty() {
                let _ = write!(line, "; not on {}", worse.join(", "));
            }
            let _ = writeln!(o, "{line}.");
        }
    }
    let best: Vec<String> = report
        .trajectories
        .iter()
        .filter_map(|t| {
            report
                .controllers
                .iter()
                .filter_map(|c| report.group(t, c).map(|g| (c, g.mae_m.mean)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(c, m)| format!("{} on the {} ({m:.3} m)", cell(c), cell(t)))
        })
        .collect();
    if !best.is_empty() {
        let _ = writeln!(o, "- Lowest MAE: {}.", best.join(", "));
    }
    if let Some(g) = report
        .groups
        .iter()
        .filter(|g| g.mae_m.n > 1)
        .max_by(|a, b| a.mae_m.std.total_cmp(&b.mae_m.std))
    {
        let _ = writeln!(
            o,
            "- Largest spread across repetitions: ± {:.4} m ({} on the {}, {:.1} % of its mean).",
            g.mae_m.std,
            cell(&g.controller),
            cell(&g.trajectory),
            100.0 * g.mae_m.std / g.mae_m.mean
        );
    }
    // A flight that ended before its planned end is recorded by the caller as an event
    // `stopped: <why>`: its numbers cover only the part flown, which the tables above do not
    // show, so say it here, with how far it got.
    for t in &report.traces {
        for why in t.events.keys().filter_map(|k| k.strip_prefix("stopped: ")) {
            let _ = writeln!(
                o,
                "- **{}** on the {} (repetition {}, seed {}) stopped early: {}, {:.2} s into \
                 the scored flight; its numbers cover only the part flown.",
                cell(&t.controller),
                cell(&t.trajectory),
                t.repetition,
                t.seed,
                cell(why),
                t.scored_duration_s
            );
        }
    }
    for note in &report.spec.notes {
        let _ = writeln!(o, "- {}", cell(note));
    }
    o.push('\n');
}

fn pct_text(p: Option<f64>) -> String {
    p.map_or_else(|| "(–)".to_string(), |p| format!("{p:+.1} %"))
}

/// Renders `report.md`, section by section.
pub(crate) fn render(report: &Report) -> String {
    let mut o = String::new();
    title_and_introduction(&mut o, report);
    mae_table(&mut o, report);
    findings(&mut o, report);
    let pairs = scored_pairs(report);
    improvements(&mut o, report, &pairs);
    windows(&mut o, report, &pairs);
    maximum_error(&mut o, report);
    compute_time(&mut o, report);
    events(&mut o, report);
    figures(&mut o, report);
    settings(&mut o, report);
    flights_and_seeds(&mut o, report);
    o
}

/// The title and what the numbers mean.
fn title_and_introduction(o: &mut String, report: &Report) {
    let spec = &report.spec;
    let max_reps = report.groups.iter().map(|g| g.mae_m.n).max().unwrap_or(0);
    let _ = writeln!(o, "# {}\n", spec.title.trim());
    let _ = writeln!(
        o,
        "Report `{}`. The error of a control step is the Euclidean distance between the \
         reference and the true position, `||ref - actual||`, in metres; MAE is its mean \
         over the scored flight, which starts at t = {} s on the traces' clock. Cells give \
         mean ± standard deviation (n - 1) over up to {} repetitions per controller.\n",
        spec.name, spec.scoring_start_s, max_reps
    );
}

/// The paper's table: MAE per trajectory and controller, the lowest in bold, the paper's
/// numbers beside ours.
fn mae_table(o: &mut String, report: &Report) {
    let paper_ctrls: Vec<&String> = report
        .controllers
        .iter()
        .filter(|c| report.spec.paper.iter().any(|p| &p.controller == *c))
        .collect();
    let _ = writeln!(o, "## MAE [m]\n");
    let mut h = vec!["Trajectory".to_string()];
    h.extend(report.controllers.iter().map(|c| cell(c)));
    h.extend(paper_ctrls.iter().map(|c| format!("{} (paper)", cell(c))));
    header(o, &h);
    for traj in &report.trajectories {
        let best = report
            .controllers
            .iter()
            .filter_map(|c| report.group(traj, c).map(|g| g.mae_m.mean))
            .fold(f64::INFINITY, f64::min);
        let mut r = vec![cell(traj)];
        for c in &report.controllers {
            r.push(report.group(traj, c).map_or("–".to_string(), |g| {
                if g.mae_m.mean == best {
                    format!("**{}**", pm(&g.mae_m))
                } else {
                    pm(&g.mae_m)
                }
            }));
        }
        for c in &paper_ctrls {
            r.push(
                report
                    .paper_mae_m(traj, c)
                    .map_or("–".to_string(), |v| format!("{v:.3}")),
            );
        }
        row(o, &r);
    }
    let _ = writeln!(
        o,
        "\nLowest mean per trajectory in bold. Paper: Sarabakha & Kayacan, ICRA 2019, \
         Table \"Comparison of different controllers in terms of MAE\" (real flights).\n"
    );
}

/// Improvement of each controller over each baseline per trajectory, ours and the paper's.
fn improvements(o: &mut String, report: &Report, pairs: &[(String, String)]) {
    if !pairs.is_empty() {
        let _ = writeln!(o, "## Improvement [%]\n");
        let _ = writeln!(
            o,
            "`100 (baseline - controller) / baseline` on the mean MAE of the scored flight; \
             positive: the controller's error is smaller.\n"
        );
        let paper_pairs: Vec<&(String, String)> = pairs
            .iter()
            .filter(|(c, b)| {
                report
                    .paper_improvements
                    .iter()
                    .any(|i| &i.controller == c && &i.baseline == b)
            })
            .collect();
        let mut h = vec!["Trajectory".to_string()];
        h.extend(
            pairs
                .iter()
                .map(|(c, b)| format!("{} vs {}", cell(c), cell(b))),
        );
        h.extend(
            paper_pairs
                .iter()
                .map(|(c, b)| format!("{} vs {} (paper)", cell(c), cell(b))),
        );
        header(o, &h);
        for traj in &report.trajectories {
            let mut r = vec![cell(traj)];
            for (c, b) in pairs {
                r.push(pct(report.improvement(traj, c, b, SCORED)));
            }
            for (c, b) in &paper_pairs {
                r.push(pct(report
                    .paper_improvements
                    .iter()
                    .find(|i| &i.trajectory == traj && &i.controller == c && &i.baseline == b)
                    .and_then(|i| i.improvement_pct)));
            }
            row(o, &r);
        }
        o.push('\n');
    }
}

/// MAE per time window, then the improvement per window.
fn windows(o: &mut String, report: &Report, pairs: &[(String, String)]) {
    let spec = &report.spec;
    if !spec.windows.is_empty() {
        let _ = writeln!(o, "## MAE per time window [m]\n");
        let _ = writeln!(
            o,
            "Windows are in seconds after the scoring start, half-open `[start, end)`.\n"
        );
        let mut h = vec!["Trajectory".to_string(), "Controller".to_string()];
        h.extend(spec.windows.iter().map(|w| cell(&w.label)));
        header(o, &h);
        let mut any_partial = false;
        for g in &report.groups {
            let mut r = vec![cell(&g.trajectory), cell(&g.controller)];
            for w in &g.windows {
                let mark = if w.partial { "*" } else { "" };
                any_partial |= w.partial;
                r.push(
                    w.mae_m
                        .map_or("–".to_string(), |s| format!("{}{mark}", pm(&s))),
                );
            }
            row(o, &r);
        }
        if any_partial {
            let _ = writeln!(
                o,
                "\n\\* The flight ends before the window does: the number covers only part of it."
            );
        }
        o.push('\n');
        let win_pairs: Vec<&(String, String)> = pairs.iter().collect();
        if !win_pairs.is_empty() {
            let _ = writeln!(o, "Improvement per window [%]:\n");
            let mut h = vec!["Trajectory".to_string(), "Comparison".to_string()];
            h.extend(spec.windows.iter().map(|w| cell(&w.label)));
            header(o, &h);
            for traj in &report.trajectories {
                for (c, b) in &win_pairs {
                    if report.improvement(traj, c, b, SCORED).is_none()
                        && report.group(traj, c).is_none()
                    {
                        continue;
                    }
                    let mut r = vec![cell(traj), format!("{} vs {}", cell(c), cell(b))];
                    for w in &spec.windows {
                        r.push(pct(report.improvement(traj, c, b, &w.label)));
                    }
                    row(o, &r);
                }
            }
            o.push('\n');
        }
    }
}

/// Maximum error, RMSE and per-axis MAE per trajectory and controller.
fn maximum_error(o: &mut String, report: &Report) {
    let _ = writeln!(o, "## Maximum error, RMSE and per-axis MAE [m]\n");
    header(
        o,
        &[
            "Trajectory",
            "Controller",
            "max error",
            "worst max error",
            "RMSE",
            "MAE x",
            "MAE y",
            "MAE z",
        ]
        .map(String::from),
    );
    for g in &report.groups {
        row(
            o,
            &[
                cell(&g.trajectory),
                cell(&g.controller),
                pm(&g.max_error_m),
                format!("{:.3}", g.max_error_m.max),
                pm(&g.rmse_m),
                pm(&g.axis_mae_m[0]),
                pm(&g.axis_mae_m[1]),
                pm(&g.axis_mae_m[2]),
            ],
        );
    }
    o.push('\n');
}

/// Compute time per control step per controller (wall-clock: it differs between runs).
fn compute_time(o: &mut String, report: &Report) {
    let _ = writeln!(o, "## Compute time per control step [µs]\n");
    if report
        .controller_summaries
        .iter()
        .any(|c| c.compute.is_some())
    {
        header(
            o,
            &["Controller", "steps", "mean", "p99", "max"].map(String::from),
        );
        for c in &report.controller_summaries {
            let r = match &c.compute {
                Some(s) => vec![
                    cell(&c.controller),
                    s.steps.to_string(),
                    format!("{:.2}", s.mean_us),
                    format!("{:.2}", s.p99_us),
                    format!("{:.2}", s.max_us),
                ],
                None => vec![cell(&c.controller), "not measured".to_string()]
                    .into_iter()
                    .chain(std::iter::repeat_n("–".to_string(), 3))
                    .collect(),
            };
            row(o, &r);
        }
        let _ = writeln!(
            o,
            "\nPaper (ground station, 2.6 GHz): PID 8 µs, DNN0 16 µs, online DNN 5.4 ms per step.\n"
        );
    } else {
        let _ = writeln!(o, "No compute times were recorded.\n");
    }
}

/// The controllers' event counts, when any were recorded.
fn events(o: &mut String, report: &Report) {
    if report
        .controller_summaries
        .iter()
        .any(|c| !c.events.is_empty())
    {
        let _ = writeln!(o, "## Events (summed over all flights)\n");
        header(o, &["Controller", "Event", "Count"].map(String::from));
        for c in &report.controller_summaries {
            for (k, v) in &c.events {
                row(o, &[cell(&c.controller), cell(k), v.to_string()]);
            }
        }
        o.push('\n');
    }
}

/// The box plot and each trajectory's figures, embedded.
fn figures(o: &mut String, report: &Report) {
    let _ = writeln!(o, "## Figures\n");
    if report.plots.trajectories.is_empty() {
        let _ = writeln!(
            o,
            "(This report was read back from JSON; only the box plot is drawn.)\n"
        );
    }
    let _ = writeln!(
        o,
        "MAE of every repetition per trajectory and controller, with the paper's numbers \
         as crosses: [{BOX_PLOT_FILE}]({BOX_PLOT_FILE})\n"
    );
    let _ = writeln!(o, "![MAE across repetitions]({BOX_PLOT_FILE})\n");
    for tp in &report.plots.trajectories {
        let [f3d, fxyz, ferr] = trajectory_files(&tp.slug);
        let reps: Vec<String> = tp
            .flights
            .iter()
            .map(|f| format!("{} rep {}", cell(&f.controller), f.repetition))
            .collect();
        let _ = writeln!(o, "### {}\n", cell(&tp.trajectory));
        let _ = writeln!(
            o,
            "Flights shown: {}. Files: [3D path]({f3d}), [x, y, z against time]({fxyz}), \
             [error against time]({ferr}).\n",
            reps.join(", ")
        );
        let _ = writeln!(o, "![3D path]({f3d})\n");
        let _ = writeln!(o, "![Position against time]({fxyz})\n");
        let _ = writeln!(o, "![Error against time]({ferr})\n");
    }
}

/// The report's settings.
fn settings(o: &mut String, report: &Report) {
    let spec = &report.spec;
    let _ = writeln!(o, "## Settings\n");
    header(o, &["Setting", "Value"].map(String::from));
    row(
        o,
        &[
            "scoring start [s]".to_string(),
            spec.scoring_start_s.to_string(),
        ],
    );
    row(
        o,
        &["baselines".to_string(), cell(&spec.baselines.join(", "))],
    );
    for (k, v) in &spec.settings {
        let text = match v {
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        row(
            o,
            &[cell(k), format!("`{}`", cell(&text).replace('`', "'"))],
        );
    }
    o.push('\n');
}

/// Each trajectory and controller's repetitions, seeds and scored durations.
fn flights_and_seeds(o: &mut String, report: &Report) {
    let _ = writeln!(o, "## Flights and seeds\n");
    header(
        o,
        &[
            "Trajectory",
            "Controller",
            "repetitions",
            "seeds",
            "scored duration [s]",
        ]
        .map(String::from),
    );
    for g in &report.groups {
        let durations = report
            .traces
            .iter()
            .filter(|t| t.trajectory == g.trajectory && t.controller == g.controller)
            .map(|t| t.scored_duration_s);
        let (lo, hi) = durations.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), d| {
            (a.min(d), b.max(d))
        });
        let dur = if (hi - lo).abs() < 1e-9 {
            format!("{lo:.1}")
        } else {
            format!("{lo:.1}-{hi:.1}")
        };
        let join = |v: Vec<String>| v.join(", ");
        row(
            o,
            &[
                cell(&g.trajectory),
                cell(&g.controller),
                join(g.repetitions.iter().map(u32::to_string).collect()),
                join(g.seeds.iter().map(u64::to_string).collect()),
                dur,
            ],
        );
    }
    let _ = writeln!(o, "\nEvery number above, unrounded, is in `report.json`.");
}

/// The (controller, baseline) pairs with an improvement on the scored flight, in the order
/// of the report's improvements.
fn scored_pairs(report: &Report) -> Vec<(String, String)> {
    let mut v = Vec::new();
    for i in report.improvements.iter().filter(|i| i.window == SCORED) {
        let p = (i.controller.clone(), i.baseline.clone());
        if !v.contains(&p) {
            v.push(p);
        }
    }
    v
}
