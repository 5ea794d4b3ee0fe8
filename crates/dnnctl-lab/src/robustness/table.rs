//! The robustness table: per scenario, trajectory and controller, over its flights (every
//! DNN0 seed and repetition for the per-model rows, every repetition for the reference
//! rows), the mean and the worst of each minute's error and of each return time, as
//! `robustness.json` and `robustness.md`.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use dnnctl_report::Stats;
use serde::Serialize;

use super::metrics::{BEFORE_S, RETURN_FACTOR, WINDOW_S};
use super::{Outcome, RobustnessConfig, ScenarioJob};
use crate::seeds::{DNN, DNN0, DNN_FF, PID, PID_FF, PID_TUNED, PID_TUNED_FF};
use crate::Scenario;

/// The `format` of `robustness.json`.
const FORMAT: &str = "dnnctl-robustness/1";

/// The table's controllers, in column order.
pub const CONTROLLERS: [&str; 7] = [PID, DNN0, DNN, DNN_FF, PID_TUNED, PID_FF, PID_TUNED_FF];

/// One controller in one scenario on one trajectory, over its flights.
#[derive(Debug, Serialize)]
pub struct Cell {
    pub controller: String,
    pub flights: usize,
    /// Flights that did not finish (left the box, crashed, diverged): not in the numbers.
    pub unfinished: usize,
    /// Per minute after the hover: the mean and the worst flight's error, m.
    pub minute_mae_mean_m: Vec<Option<f64>>,
    pub minute_mae_worst_m: Vec<Option<f64>>,
    /// Per minute: the standard deviation (n - 1) of the flights' errors, m (`None` with
    /// fewer than two flights): for the per-model rows, the spread across DNN0 seeds.
    pub minute_mae_std_m: Vec<Option<f64>>,
    /// Per change of the vehicle: the mean and the longest return time, s, over the flights
    /// that returned, and how many did not.
    pub return_mean_s: Vec<Option<f64>>,
    pub return_worst_s: Vec<Option<f64>>,
    pub not_returned: Vec<usize>,
}

#[derive(Debug, Serialize)]
pub struct Row {
    pub scenario: String,
    pub description: String,
    pub trajectory: String,
    pub cells: Vec<Cell>,
}

#[derive(Debug, Serialize)]
pub struct Table {
    pub format: &'static str,
    pub models: Vec<String>,
    pub trajectories: Vec<String>,
    pub rows: Vec<Row>,
    /// The payload step on the fast circle: per controller the error per second after the
    /// hover, m, mean over its flights (the figure).
    pub payload_error_per_second_m: BTreeMap<String, Vec<f64>>,
    /// Flights that did not finish, in words.
    pub unfinished: Vec<String>,
}

/// The mean and the largest of `v` (`None` when empty).
fn mean_and_worst(v: &[f64]) -> (Option<f64>, Option<f64>) {
    if v.is_empty() {
        return (None, None);
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (Some(mean), v.iter().copied().reduce(f64::max))
}

/// The sample standard deviation (n - 1) of `v` ([`Stats`], the reports' own), `None` with fewer than two
/// values.
fn sample_std(v: &[f64]) -> Option<f64> {
    Stats::of(v).filter(|s| s.n > 1).map(|s| s.std)
}

/// The cell of `controller` over `outcomes` in `scenario` (its minutes and changes, also
/// when no flight finished).
fn cell(controller: &str, outcomes: &[&Outcome], scenario: Scenario) -> Cell {
    let done: Vec<_> = outcomes.iter().filter_map(|o| o.as_ref().ok()).collect();
    let minutes = (scenario.scored_s() / 60.0).floor() as usize;
    let changes = scenario.changes_s().len();
    let per_minute: Vec<Vec<f64>> = (0..minutes)
        .map(|k| {
            done.iter()
                .filter_map(|m| m.minute_mae_m.get(k))
                .copied()
                .collect()
        })
        .collect();
    let (minute_mae_mean_m, minute_mae_worst_m) =
        per_minute.iter().map(|v| mean_and_worst(v)).unzip();
    let minute_mae_std_m = per_minute.iter().map(|v| sample_std(v)).collect();
    let mut not_returned = Vec::new();
    let (return_mean_s, return_worst_s) = (0..changes)
        .map(|k| {
            let times: Vec<Option<f64>> = done
                .iter()
                .map(|m| m.return_s.get(k).copied().flatten())
                .collect();
            not_returned.push(times.iter().filter(|t| t.is_none()).count());
            mean_and_worst(&times.into_iter().flatten().collect::<Vec<_>>())
        })
        .unzip();
    Cell {
        controller: controller.to_string(),
        flights: outcomes.len(),
        unfinished: outcomes.len() - done.len(),
        minute_mae_mean_m,
        minute_mae_worst_m,
        minute_mae_std_m,
        return_mean_s,
        return_worst_s,
        not_returned,
    }
}

/// Per controller, the mean per-second error of the flights that kept it.
fn payload_series(jobs: &[ScenarioJob<'_>], outcomes: &[Outcome]) -> BTreeMap<String, Vec<f64>> {
    let mut sums: BTreeMap<String, (Vec<f64>, usize)> = BTreeMap::new();
    for ((_, (_, _, _, c)), o) in jobs.iter().zip(outcomes) {
        let Ok(m) = o else { continue };
        if m.per_second_m.is_empty() {
            continue;
        }
        let (sum, n) = sums
            .entry(c.to_string())
            .or_insert_with(|| (vec![0.0; m.per_second_m.len()], 0));
        for (s, v) in sum.iter_mut().zip(&m.per_second_m) {
            *s += v;
        }
        *n += 1;
    }
    sums.into_iter()
        .map(|(c, (sum, n))| (c, sum.into_iter().map(|s| s / n as f64).collect()))
        .collect()
}

pub(super) fn tabulate(
    config: &RobustnessConfig,
    jobs: &[ScenarioJob<'_>],
    outcomes: &[Outcome],
    trajectories: &[String],
    models: &[String],
) -> Table {
    let mut groups: BTreeMap<(usize, usize, &str), Vec<&Outcome>> = BTreeMap::new();
    let mut unfinished = Vec::new();
    for (&(s, (t, rep, model, c)), o) in jobs.iter().zip(outcomes) {
        groups.entry((s, t, c)).or_default().push(o);
        if let Err(stop) = o {
            let who = model.map_or(String::new(), |m| format!(" ({})", models[m]));
            unfinished.push(format!(
                "{}: {c}{who} on {} (repetition {}): {stop}",
                config.scenarios[s].name(),
                trajectories[t],
                rep + 1
            ));
        }
    }
    let mut rows = Vec::new();
    for (s, scenario) in config.scenarios.iter().enumerate() {
        for (t, trajectory) in trajectories.iter().enumerate() {
            let cells = CONTROLLERS
                .iter()
                .map(|c| {
                    let outcomes = groups.get(&(s, t, *c)).map_or(&[][..], |v| &v[..]);
                    cell(c, outcomes, *scenario)
                })
                .collect();
            rows.push(Row {
                scenario: scenario.name(),
                description: scenario.describe(),
                trajectory: trajectory.clone(),
                cells,
            });
        }
    }
    Table {
        format: FORMAT,
        models: models.to_vec(),
        trajectories: trajectories.to_vec(),
        rows,
        payload_error_per_second_m: payload_series(jobs, outcomes),
        unfinished,
    }
}

fn num(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.prec$}"))
}

/// "m1 / m2 [/ m3]" of means, with the worst second minute for the per-model rows.
fn minutes_cell(c: &Cell) -> String {
    let means: Vec<String> = c.minute_mae_mean_m.iter().map(|v| num(*v, 3)).collect();
    let mut s = means.join(" / ");
    if [DNN0, DNN, DNN_FF].contains(&c.controller.as_str()) {
        let _ = write!(
            s,
            " ({})",
            num(c.minute_mae_worst_m.get(1).copied().flatten(), 3)
        );
    }
    if c.unfinished > 0 {
        let _ = write!(s, " ({} of {} not finished)", c.unfinished, c.flights);
    }
    s
}

/// The second minute of each learner against `PID tuned+FF`'s, and whether the difference
/// is larger than the learner's spread across its flights (DNN0 seeds x repetitions):
/// "-0.361 m (-82 %; 36x the spread)", or the reason there is no number.
fn against_tuned_ff(row: &Row, learner: &str) -> String {
    let find = |c: &str| row.cells.iter().find(|x| x.controller == c);
    let second = |c: Option<&Cell>| c.and_then(|c| c.minute_mae_mean_m.get(1).copied().flatten());
    let (Some(l), Some(r)) = (second(find(learner)), second(find(PID_TUNED_FF))) else {
        return "-".into();
    };
    let diff = l - r;
    let mut s = format!("{diff:+.3} m ({:+.0} %", 100.0 * diff / r);
    match find(learner).and_then(|c| c.minute_mae_std_m.get(1).copied().flatten()) {
        Some(sd) if sd > 0.0 => {
            let ratio = diff.abs() / sd;
            let verdict = if ratio > 1.0 { "beyond" } else { "within" };
            let _ = write!(s, "; {ratio:.1}x the spread, {verdict} it)");
        }
        _ => s.push_str("; no spread: one flight)"),
    }
    s
}

/// "pick-up / drop" return times: mean (longest), and how many never returned.
fn return_cell(c: &Cell) -> String {
    (0..c.return_mean_s.len())
        .map(|k| {
            let mut s = format!(
                "{} ({})",
                num(c.return_mean_s[k], 1),
                num(c.return_worst_s[k], 1)
            );
            if c.not_returned[k] > 0 {
                let _ = write!(s, " [{} never]", c.not_returned[k]);
            }
            s
        })
        .collect::<Vec<_>>()
        .join(" / ")
}

/// The header of a table whose rows start with the columns `first`.
fn header(md: &mut String, first: &[&str]) {
    let _ = writeln!(
        md,
        "| {} | {} |",
        first.join(" | "),
        CONTROLLERS.join(" | ")
    );
    let _ = writeln!(md, "|{}", "---|".repeat(first.len() + CONTROLLERS.len()));
}

pub(super) fn markdown(table: &Table, config: &RobustnessConfig) -> String {
    let study = &config.study;
    let mut md = String::new();
    let _ = writeln!(md, "# Robustness: {}\n", study.name);
    let _ = writeln!(
        md,
        "Every controller in every disturbance scenario, on the paper's test set: {} DNN0s \
         ({}), {} repetition(s) each. Mean position error in m per minute after the hover \
         (`first / second`, and `/ third` for the payload step), mean over the flights; for \
         DNN0 and the learners (mean over every DNN0 seed) the worst flight's second minute in \
         brackets. The reference rows are tuned once, on the vehicle without any scenario: no \
         controller is told of a disturbance. Written by `dnnctl seeds --scenarios`.\n",
        table.models.len(),
        table.models.join(", "),
        study.repetitions
    );
    header(&mut md, &["scenario", "trajectory"]);
    for r in &table.rows {
        let cells: Vec<String> = r.cells.iter().map(minutes_cell).collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            r.scenario,
            r.trajectory,
            cells.join(" | ")
        );
    }
    let _ = writeln!(md, "\nScenarios:\n");
    for s in &config.scenarios {
        let _ = writeln!(md, "- `{}`: {}", s.name(), s.describe());
    }
    let payload: Vec<&Row> = table
        .rows
        .iter()
        .filter(|r| r.scenario == Scenario::PayloadStep.name())
        .collect();
    if !payload.is_empty() {
        let _ = writeln!(
            md,
            "\n## Payload step: time to return\n\nSeconds after the pick-up / after the drop \
             until the error, averaged over a {WINDOW_S} s window, is back within \
             {RETURN_FACTOR}x of its mean over the {BEFORE_S} s before the change: mean over \
             the flights (the longest in brackets; `never`: flights not back before the next \
             change or the end). The figure is `payload-step.svg`.\n"
        );
        header(&mut md, &["trajectory"]);
        for r in payload {
            let cells: Vec<String> = r.cells.iter().map(return_cell).collect();
            let _ = writeln!(md, "| {} | {} |", r.trajectory, cells.join(" | "));
        }
    }
    let _ = writeln!(
        md,
        "\n## The learners against {PID_TUNED_FF}\n\nSecond minute (the loaded one for the \
         payload step): the learner's mean minus {PID_TUNED_FF}'s, in m and in % of it \
         (negative: the learner is better), and the difference over the learner's standard \
         deviation (n - 1) across its flights (DNN0 seeds x repetitions): beyond the spread \
         when larger than one.\n"
    );
    let _ = writeln!(
        md,
        "| scenario | trajectory | {DNN} | {DNN_FF} |\n|---|---|---|---|"
    );
    for r in &table.rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            r.scenario,
            r.trajectory,
            against_tuned_ff(r, DNN),
            against_tuned_ff(r, DNN_FF)
        );
    }
    md.push('\n');
    if table.unfinished.is_empty() {
        let _ = writeln!(md, "Every flight finished (none left the flight box).");
    } else {
        for u in &table.unfinished {
            let _ = writeln!(md, "- Not finished: {u}");
        }
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(controller: &str, second_m: f64, std_m: Option<f64>) -> Cell {
        Cell {
            controller: controller.into(),
            flights: 5,
            unfinished: 0,
            minute_mae_mean_m: vec![Some(1.0), Some(second_m)],
            minute_mae_worst_m: vec![Some(1.0), Some(second_m)],
            minute_mae_std_m: vec![None, std_m],
            return_mean_s: vec![],
            return_worst_s: vec![],
            not_returned: vec![],
        }
    }

    fn row(cells: Vec<Cell>) -> Row {
        Row {
            scenario: "mass-1.3".into(),
            description: String::new(),
            trajectory: "square".into(),
            cells,
        }
    }

    #[test]
    fn the_sample_std_uses_n_minus_one_and_needs_two_values() {
        assert_eq!(sample_std(&[1.0]), None);
        assert!((sample_std(&[1.0, 3.0]).unwrap() - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn a_learner_is_compared_with_the_tuned_row_and_its_own_spread() {
        let r = row(vec![
            cell(DNN_FF, 0.1, Some(0.01)),
            cell(DNN, 0.39, Some(0.05)),
            cell(PID_TUNED_FF, 0.4, None),
        ]);
        assert_eq!(
            against_tuned_ff(&r, DNN_FF),
            "-0.300 m (-75 %; 30.0x the spread, beyond it)"
        );
        assert_eq!(
            against_tuned_ff(&r, DNN),
            "-0.010 m (-3 %; 0.2x the spread, within it)"
        );
        let one = row(vec![cell(DNN, 0.5, None), cell(PID_TUNED_FF, 0.4, None)]);
        assert_eq!(
            against_tuned_ff(&one, DNN),
            "+0.100 m (+25 %; no spread: one flight)"
        );
        assert_eq!(against_tuned_ff(&one, DNN_FF), "-");
    }
}
