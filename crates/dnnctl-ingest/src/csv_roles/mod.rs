//! From CSV tables to the three role series, through a [`CsvMapping`]: which file holds each
//! role's columns, the per-column transforms, the frame conversions, the row filter, and the
//! dropouts and gaps counted per reason (the definitions are in [`dnnctl_logs::csv_in`]).

use std::collections::BTreeMap;
use std::path::Path;

use crate::mapping::{parse_filter, Condition, CsvMapping, Options};
pub mod attitude;
mod kept_rows;
mod series;
mod z_command;
use kept_rows::{rows, used_in, Rows};
use series::{pose_series, reference_series, role_source, v3};

use crate::rows::{self, Tally};
use crate::series::{CommandSeries, LogSeries, ZCommandKind};
use crate::IngestError;
use dnnctl_frames::clock::median_period;
use dnnctl_logs::csv_in::Table;

/// Why a CSV log whose mapping names no command columns has no commands.
pub const NO_COMMAND_COLUMNS: &str = "the mapping names no command columns (csv.command, or \
     csv.command_quaternion with csv.command_z): a tracking log, pose and reference only";

/// The loss reason of a last line without a line end.
pub const CUT_LAST_LINE: &str = "a last line without a line end (the file is cut)";

/// The columns of one role, all in one file (the command's may be joined from others).
pub struct RolePlan {
    file: usize,
    /// Column names (unqualified) in the role's order.
    cols: Vec<String>,
    /// The same as the mapping spells them (perhaps `FILE:column`): the keys of `csv.fields`.
    keys: Vec<String>,
    /// The command's columns in other files: (position in the role, file, column).
    joined: Vec<(usize, usize, String)>,
    /// The positions in the role where a quaternion's four columns start: a row whose
    /// quaternion is not a rotation ([`attitude::is_rotation`]) is left out.
    quats: Vec<usize>,
}

pub struct Plan {
    pose: RolePlan,
    reference: RolePlan,
    command: RolePlan,
    /// (file, condition on an unqualified column, the column as the mapping spells it).
    filter: Vec<(usize, Condition, String)>,
}

type Locate<'a> = dyn FnMut(&str) -> Result<(usize, String), IngestError> + 'a;

fn role_plan(
    path: &Path,
    role: &str,
    cols: &[&String],
    locate: &mut Locate,
) -> Result<RolePlan, IngestError> {
    let mut file = None;
    let mut names = Vec::new();
    let mut joined = Vec::new();
    let mut keys = Vec::new();
    for (k, c) in cols.iter().enumerate() {
        let (f, name) = locate(c)?;
        keys.push(c.to_string());
        if role == "command" && file.is_some_and(|x| x != f) {
            joined.push((k, f, name));
            names.push(String::new());
            continue;
        }
        if file.is_some_and(|x| x != f) {
            return Err(IngestError::Mapping {
                path: path.to_path_buf(),
                what: format!(
                    "the {role} columns are in more than one file (`{c}` is not in the file of \
                     `{}`); expected each role's columns in one file",
                    cols[0]
                ),
            });
        }
        file = Some(f);
        names.push(name);
    }
    Ok(RolePlan {
        file: file.unwrap_or(0),
        cols: names,
        keys,
        joined,
        quats: Vec::new(),
    })
}

/// The command's plan: a quaternion setpoint's four columns must be in one file (the
/// command's first), since a row's quaternion is checked and converted whole.
fn command_plan(
    path: &Path,
    map: &CsvMapping,
    locate: &mut Locate,
) -> Result<RolePlan, IngestError> {
    let mut plan = role_plan(path, "command", &map.command_columns(), locate)?;
    if map.command_quaternion.is_some() {
        if let Some((_, _, col)) = plan.joined.iter().find(|j| j.0 < 4) {
            return Err(IngestError::Mapping {
                path: path.to_path_buf(),
                what: format!(
                    "csv.command_quaternion: `{col}` is not in the file of `{}` (expected the \
                     quaternion's four columns in one file)",
                    plan.keys[0]
                ),
            });
        }
        plan.quats.push(0);
    }
    Ok(plan)
}

/// Finds every mapped column (parsing the files it needs).
pub fn plan(map: &CsvMapping, path: &Path, locate: &mut Locate) -> Result<Plan, IngestError> {
    let mut pcols: Vec<&String> = map.position.iter().collect();
    pcols.extend(map.velocity.iter().flatten());
    pcols.extend(map.quaternion.iter().flatten());
    pcols.extend(map.euler.iter().flatten());
    pcols.extend(map.yaw.iter());
    let mut rcols: Vec<&String> = map.reference_position.iter().collect();
    rcols.extend(map.reference_velocity.iter().flatten());
    // A missing column is reported in this order: positions and velocities, the reference,
    // the command, then the orientation.
    let first = map
        .position
        .iter()
        .chain(map.velocity.iter().flatten())
        .chain(rcols.iter().copied())
        .chain(map.command_columns());
    for c in first {
        locate(c)?;
    }
    let mut filter = Vec::new();
    if let Some(f) = &map.filter {
        for c in parse_filter(f).map_err(|what| IngestError::Mapping {
            path: path.to_path_buf(),
            what: format!("csv.where: {what}"),
        })? {
            let (file, column) = locate(&c.column)?;
            let key = c.column.clone();
            filter.push((file, Condition { column, ..c }, key));
        }
    }
    let mut pose = role_plan(path, "pose", &pcols, locate)?;
    if map.quaternion.is_some() {
        pose.quats.push(if map.velocity.is_some() { 6 } else { 3 });
    }
    Ok(Plan {
        pose,
        reference: role_plan(path, "reference", &rcols, locate)?,
        command: command_plan(path, map, locate)?,
        filter,
    })
}

/// The command columns from other files: at each command time, the latest row at or before
/// it when that is at most `gap_periods` of its median periods old; else the step is a gap.
#[allow(clippy::too_many_arguments)]
fn join_command(
    tables: &BTreeMap<usize, Table>,
    whole: &Plan,
    map: &CsvMapping,
    options: &Options,
    strict: bool,
    lost: &mut Tally,
    gaps: &mut Tally,
    c: &mut Rows,
) -> Result<(), IngestError> {
    let plan = &whole.command;
    let filter = &whole.filter;
    // Positions in c.vals: the primary file's columns first, in role order.
    let mut order: Vec<usize> = (0..plan.cols.len())
        .filter(|k| !plan.cols[*k].is_empty())
        .collect();
    for (k, file, col) in &plan.joined {
        let one = RolePlan {
            file: *file,
            cols: vec![col.clone()],
            keys: vec![plan.keys[*k].clone()],
            joined: Vec::new(),
            quats: Vec::new(),
        };
        let o = rows(
            tables,
            &used_in(whole, *file),
            &one,
            map,
            filter,
            (strict, options.gap_periods),
            lost,
            gaps,
        )?;
        let per = median_period(&o.t_s).unwrap_or(f64::INFINITY);
        let name = tables[file]
            .path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let mut j = 0;
        let mut keep = Vec::with_capacity(c.t_s.len());
        let mut last_kept_s = None;
        for (i, &t) in c.t_s.iter().enumerate() {
            while j < o.t_s.len() && o.t_s[j] <= t {
                j += 1;
            }
            let fresh =
                (j > 0 && t - o.t_s[j - 1] <= options.gap_periods * per).then(|| o.vals[j - 1][0]);
            match fresh {
                Some(v) => {
                    c.vals[i].push(v);
                    keep.push(true);
                    last_kept_s = Some(t);
                }
                None => {
                    let why =
                        format!("command steps without a recent row of {name} (column {col})");
                    *gaps.counts.entry(why).or_insert(0) += 1;
                    keep.push(false);
                    rows::leave_out(last_kept_s.as_slice(), &mut c.breaks_s);
                }
            }
        }
        let mut it = keep.iter();
        c.t_s.retain(|_| *it.next().unwrap_or(&false));
        let mut it = keep.iter();
        c.vals.retain(|_| *it.next().unwrap_or(&false));
        order.push(*k);
    }
    // Back into role order.
    for v in &mut c.vals {
        let mut out = vec![0.0; order.len()];
        for (pos, &k) in order.iter().enumerate() {
            out[k] = v[pos];
        }
        *v = out;
    }
    Ok(())
}

/// Builds the role series.
pub fn build(
    name: &str,
    tables: &BTreeMap<usize, Table>,
    plan: &Plan,
    map: &CsvMapping,
    options: &Options,
    strict: bool,
) -> Result<LogSeries, IngestError> {
    let mut warnings = Vec::new();
    let mut lost = Tally::default();
    let mut gaps = Tally::default();
    cut_last_lines(tables, plan, strict, &mut warnings, &mut lost)?;
    let f = &plan.filter;
    let mut read = |r: &RolePlan| {
        let used = used_in(plan, r.file);
        let how = (strict, options.gap_periods);
        rows(tables, &used, r, map, f, how, &mut lost, &mut gaps)
    };
    let p = read(&plan.pose)?;
    let r = read(&plan.reference)?;
    let mut c = Rows {
        t_s: Vec::new(),
        vals: Vec::new(),
        breaks_s: Vec::new(),
    };
    if map.has_commands() {
        c = read(&plan.command)?;
        join_command(
            tables, plan, map, options, strict, &mut lost, &mut gaps, &mut c,
        )?;
    }
    let breaks_s: Vec<f64> = [&p, &r, &c]
        .iter()
        .flat_map(|rows| rows.breaks_s.iter().copied())
        .collect();
    let pose = pose_series(&p, map);
    let reference = reference_series(&r, map);
    let mut command = CommandSeries {
        t_s: c.t_s.clone(),
        u: c.vals.iter().map(|v| command_of(map, v)).collect(),
    };
    let mut read_roles = vec![
        ("pose", &pose.t_s, plan.pose.file),
        ("reference", &reference.t_s, plan.reference.file),
    ];
    if map.has_commands() {
        read_roles.push(("command", &command.t_s, plan.command.file));
    }
    for &(role, s, file) in &read_roles {
        refuse_empty_and_count_jumps(&tables[&file], role, s, options, &mut gaps)?;
    }
    // The control steps' clock: the commands', or a tracking log's reference.
    let (_, steps_t_s, steps_file) = read_roles[read_roles.len() - 1];
    check_time_unit(&tables[&steps_file], map, steps_t_s)?;
    if map.quaternion.is_none() && map.yaw.is_none() && map.euler.is_none() {
        warnings.push(
            "the pose has no orientation columns (csv.quaternion, csv.euler or csv.yaw): yaw is \
             unavailable \
             and taken as 0, so the errors are in the world frame, not the heading frame"
                .into(),
        );
    }
    for (why, n) in &lost.counts {
        let at = lost.first.get(why).filter(|p| !p.is_empty());
        if let Some(at) = at {
            warnings.push(format!("{at}: {why}: {n} row(s) left out (the first here)"));
        }
    }
    let role = |rp: &RolePlan, s: &[f64], has_velocity: bool| {
        role_source(tables, map, rp, s, has_velocity)
    };
    let mut roles = [
        role(&plan.pose, &pose.t_s, map.velocity.is_some()),
        role(
            &plan.reference,
            &reference.t_s,
            map.reference_velocity.is_some(),
        ),
        role(&plan.command, &command.t_s, false),
    ];
    let (z_command, assumed_hover) = if map.has_commands() {
        let mut z_field = roles[2].fields.last().cloned().unwrap_or_default();
        let cmd_path = &tables[&plan.command.file].path;
        let read = z_command::read_z(
            map,
            cmd_path,
            &pose,
            &mut command,
            &mut z_field,
            &mut warnings,
        )?;
        if let Some(f) = roles[2].fields.last_mut() {
            *f = z_field;
        }
        read
    } else {
        (ZCommandKind::Undeclared, None)
    };
    let no_commands = (!map.has_commands()).then(|| NO_COMMAND_COLUMNS.to_string());
    if no_commands.is_some() {
        roles[2].source = crate::extract::NO_COMMAND_SOURCE.into();
    }
    Ok(LogSeries {
        name: name.to_string(),
        pose,
        reference,
        command,
        roles,
        time_source: format!("column {} ({})", map.time, map.time_unit),
        warnings,
        lost: lost.counts,
        gaps: gaps.counts,
        step_modes: Vec::new(),
        frames: Vec::new(),
        breaks_s,
        z_command,
        assumed_hover,
        no_commands,
    })
}

/// A command row's x, y, z commands: the columns as they are, or a quaternion setpoint's
/// pitch and roll and the z column.
fn command_of(map: &CsvMapping, v: &[f64]) -> [f64; 3] {
    if map.command_quaternion.is_some() {
        let [pitch, roll] = attitude::commanded_tilt(map, &v[..4]);
        [pitch, roll, v[4]]
    } else {
        v3(v)
    }
}

/// A used file whose last line has no line end (a cut file): its row left out and counted,
/// with a warning (an error under `--strict`).
fn cut_last_lines(
    tables: &BTreeMap<usize, Table>,
    plan: &Plan,
    strict: bool,
    warnings: &mut Vec<String>,
    lost: &mut Tally,
) -> Result<(), IngestError> {
    for (i, t) in tables {
        let used = [&plan.pose, &plan.reference, &plan.command]
            .iter()
            .any(|r| r.file == *i);
        let Some(lno) = t.cut_line.filter(|_| used) else {
            continue;
        };
        let what = format!(
            "the last line has no line end: the file is cut, so the row may be too (expected \
             every line to end with a line end){}",
            if strict { "" } else { "; the row is not used" }
        );
        if strict {
            return Err(IngestError::csv(t.path.clone(), lno, None, what));
        }
        warnings.push(format!("{}: line {lno}: {what}", t.path.display()));
        lost.add(CUT_LAST_LINE.into(), *i, lno, String::new);
    }
    Ok(())
}

/// A role with no usable row is an error; forward time jumps of more than `gap_periods`
/// median periods are counted.
/// The plausible control periods, s: a median period between control steps outside them is
/// a time column read in the wrong unit (`time_unit = "s"` on milliseconds gives 0.1 Hz).
pub const PLAUSIBLE_PERIOD_S: [f64; 2] = [1e-3, 1.0];

/// An error when the command's median period is outside [`PLAUSIBLE_PERIOD_S`], naming the
/// time column and the unit that would put it inside (the one nearest 10 ms).
fn check_time_unit(t: &Table, map: &CsvMapping, command_t_s: &[f64]) -> Result<(), IngestError> {
    let Some(period) = median_period(command_t_s) else {
        return Ok(());
    };
    let [lo, hi] = PLAUSIBLE_PERIOD_S;
    if (lo..=hi).contains(&period) {
        return Ok(());
    }
    let raw = period / map.time_scale().unwrap_or(1.0);
    let likely = [("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)]
        .into_iter()
        .filter(|(_, f)| (lo..=hi).contains(&(raw * f)))
        .min_by(|a, b| {
            let d = |f: f64| (raw * f / 0.01).ln().abs();
            d(a.1).total_cmp(&d(b.1))
        });
    let hint = match likely {
        Some((u, f)) => format!(
            "; is the column in {u}? (time_unit = \"{u}\" gives a period of {:.3} ms)",
            raw * f * 1e3
        ),
        None => "; no time_unit puts it there".to_string(),
    };
    Err(IngestError::csv(
        t.path.clone(),
        0,
        Some(map.time.clone()),
        format!(
            "with time_unit = \"{}\" the median period between control steps is {period:.4e} s \
             ({:.4e} Hz), outside the plausible {} ms to {} s{hint}",
            map.time_unit,
            1.0 / period,
            lo * 1e3,
            hi
        ),
    ))
}

fn refuse_empty_and_count_jumps(
    t: &Table,
    role: &str,
    s: &[f64],
    options: &Options,
    gaps: &mut Tally,
) -> Result<(), IngestError> {
    if s.is_empty() {
        return Err(IngestError::csv(
            t.path.clone(),
            0,
            None,
            format!(
                "no usable row for the {role} (every row is left out: by the where filter, \
                 an empty or NaN cell, or a time that does not increase)"
            ),
        ));
    }
    if let Some(per) = median_period(s) {
        let jumps = s
            .windows(2)
            .filter(|w| w[1] - w[0] > options.gap_periods * per)
            .count() as u64;
        if jumps > 0 {
            let why = format!(
                "time jumps in {} (more than {} median periods)",
                t.path.file_name().unwrap_or_default().to_string_lossy(),
                options.gap_periods
            );
            *gaps.counts.entry(why).or_insert(0) += jumps;
        }
    }
    Ok(())
}
