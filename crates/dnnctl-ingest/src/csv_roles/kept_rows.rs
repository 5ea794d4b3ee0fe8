//! One role's rows of its CSV file: the columns it reads resolved once, then per row the
//! checks that leave a row out (time outliers, the mapping's `where`, empty or NaN cells,
//! a quaternion that is not a rotation, a time that repeats or goes back), each loss counted
//! per reason, and the kept rows' times and transformed values. Split from [`super`] (the
//! mapping's plan and the series built from these rows) as its own stage.

use std::collections::BTreeMap;
use std::path::Path;

use super::{attitude, Plan, RolePlan};
use crate::mapping::{Condition, CsvMapping, FieldTransform};
use crate::rows::{self, Tally};
use crate::IngestError;
use dnnctl_logs::csv_in::Table;

pub(super) struct Rows {
    pub(super) t_s: Vec<f64>,
    pub(super) vals: Vec<Vec<f64>>,
    /// The last kept time before each run of rows left out: the segment ends there
    /// ([`LogSeries::breaks_s`]), so no step's `e_k-1, e_k-2` reach across a lost row.
    pub(super) breaks_s: Vec<f64>,
}

impl Rows {
    /// A row is left out: the kept rows before it and after it are in different segments.
    fn break_here(&mut self) {
        rows::leave_out(&self.t_s, &mut self.breaks_s);
    }
}

/// What every role reading `file` checks in each row, so that one file's roles share their
/// rows (one row, one step): a row with an empty or NaN cell in any column a role reads
/// from it, or whose quaternion (of any role) is not a rotation, is left out of every role.
pub(super) struct Checks {
    finite: Vec<String>,
    /// Each quaternion's four columns.
    quats: Vec<Vec<String>>,
}

pub(super) fn used_in(plan: &Plan, file: usize) -> Checks {
    let mut out = Checks {
        finite: Vec::new(),
        quats: Vec::new(),
    };
    for r in [&plan.pose, &plan.reference, &plan.command] {
        if r.file == file {
            out.finite
                .extend(r.cols.iter().filter(|c| !c.is_empty()).cloned());
            out.quats
                .extend(r.quats.iter().map(|&k| r.cols[k..k + 4].to_vec()));
        }
        out.finite
            .extend(r.joined.iter().filter(|j| j.1 == file).map(|j| j.2.clone()));
    }
    out
}

#[allow(clippy::too_many_arguments)]
pub(super) fn rows(
    tables: &BTreeMap<usize, Table>,
    checked: &Checks,
    role: &RolePlan,
    map: &CsvMapping,
    filter: &[(usize, Condition, String)],
    (strict, gap_periods): (bool, f64),
    lost: &mut Tally,
    gaps: &mut Tally,
) -> Result<Rows, IngestError> {
    let t = &tables[&role.file];
    let path = &t.path;
    let csv_err =
        |line, column: &str, what| IngestError::csv(path.clone(), line, Some(column.into()), what);
    let Columns {
        tcol,
        scale,
        idx,
        tfs,
        check,
        conds,
    } = columns(t, checked, role, map, filter)?;
    let mut out = Rows {
        t_s: Vec::new(),
        vals: Vec::new(),
        breaks_s: Vec::new(),
    };
    let mut last_line = t.header_line;
    let spikes = time_spikes(t, tcol, scale, map, (strict, gap_periods))?;
    'row: for (i, (lno, cells)) in t.rows.iter().enumerate() {
        let lno = *lno;
        if spikes[i] {
            let why = format!(
                "rows whose time (column {}) is far ahead of both neighbours' (time outliers)",
                map.time
            );
            lost.add(why, role.file, lno, || {
                format!("{}: line {lno}, column {}", path.display(), map.time)
            });
            out.break_here();
            continue;
        }
        for (ci, c, ctf) in &conds {
            if !c.holds(ctf.apply(cells[*ci])) {
                let why = format!(
                    "rows left out by where = \"{}\"",
                    map.filter.as_deref().unwrap_or_default()
                );
                gaps.add(why, role.file, lno, String::new);
                out.break_here();
                continue 'row;
            }
        }
        for &c in &check {
            if !cells[c].is_finite() {
                let col = &t.header[c];
                if strict {
                    return Err(IngestError::NonFinite {
                        path: path.clone(),
                        place: format!("line {lno}, column {col}"),
                    });
                }
                let why = format!("rows with an empty or NaN cell in column {col}");
                lost.add(why, role.file, lno, || {
                    format!("{}: line {lno}, column {col}", path.display())
                });
                out.break_here();
                continue 'row;
            }
        }
        if let Some((col, what)) = not_a_rotation(t, &checked.quats, cells) {
            if strict {
                return Err(csv_err(lno, col, what));
            }
            let why = format!("rows whose quaternion (from column {col}) is not a rotation");
            lost.add(why, role.file, lno, || {
                format!("{}: line {lno}, column {col}: {what}", path.display())
            });
            out.break_here();
            continue;
        }
        let time = cells[tcol] * scale;
        if let rows::Order::Repeats { previous_s: prev } | rows::Order::Back { previous_s: prev } =
            rows::order(&out.t_s, time)
        {
            if strict {
                return Err(out_of_order(path, &map.time, (lno, last_line), prev, time));
            }
            let why = "rows whose time repeats or goes back".to_string();
            lost.add(why, role.file, lno, || {
                format!("{}: line {lno}, column {}", path.display(), map.time)
            });
            out.break_here();
            continue;
        }
        last_line = lno;
        out.t_s.push(time);
        out.vals.push(
            idx.iter()
                .zip(&tfs)
                .map(|(&c, f)| f.apply(cells[c]))
                .collect(),
        );
    }
    Ok(out)
}

/// What [`rows`] reads of one role's file, resolved once before its rows: the time column
/// and its scale to seconds, the role's columns with their transforms, the columns every
/// row must have finite, and the row filter's conditions on this file.
struct Columns<'m> {
    tcol: usize,
    scale: f64,
    idx: Vec<usize>,
    tfs: Vec<FieldTransform>,
    check: Vec<usize>,
    conds: Vec<(usize, &'m Condition, FieldTransform)>,
}

fn columns<'m>(
    t: &Table,
    checked: &Checks,
    role: &RolePlan,
    map: &CsvMapping,
    filter: &'m [(usize, Condition, String)],
) -> Result<Columns<'m>, IngestError> {
    let path = &t.path;
    let csv_err =
        |line, column: &str, what| IngestError::csv(path.clone(), line, Some(column.into()), what);
    let tcol = t.column(&map.time).ok_or_else(|| {
        csv_err(
            t.header_line,
            &map.time,
            format!(
                "no such column in the header (the time column; the header has: {})",
                t.header.join(", ")
            ),
        )
    })?;
    let scale = map.time_scale().map_err(|e| csv_err(0, &map.time, e))?;
    let used: Vec<usize> = (0..role.cols.len())
        .filter(|k| !role.cols[*k].is_empty())
        .collect();
    let idx: Vec<usize> = used
        .iter()
        .map(|&k| t.column(&role.cols[k]).expect("located"))
        .collect();
    // A transform is found under the mapping's spelling, else the bare column name.
    let tf = |key: &str, col: &str| {
        map.fields
            .get(key)
            .or_else(|| map.fields.get(col))
            .copied()
            .unwrap_or_default()
    };
    let tfs: Vec<_> = used
        .iter()
        .map(|&k| tf(&role.keys[k], &role.cols[k]))
        .collect();
    let check: Vec<usize> = std::iter::once(tcol)
        .chain(checked.finite.iter().filter_map(|c| t.column(c)))
        .collect();
    let conds: Vec<(usize, &Condition, _)> = filter
        .iter()
        .filter(|(f, _, _)| *f == role.file)
        .map(|(_, c, key)| (t.column(&c.column).expect("located"), c, tf(key, &c.column)))
        .collect();
    Ok(Columns {
        tcol,
        scale,
        idx,
        tfs,
        check,
        conds,
    })
}

/// The error under `strict` for a row whose time repeats the previous kept row's (at line
/// `last_line`) or goes back.
fn out_of_order(
    path: &Path,
    time_column: &str,
    (lno, last_line): (u64, u64),
    prev: f64,
    time: f64,
) -> IngestError {
    if time == prev {
        IngestError::csv(
            path.to_path_buf(),
            lno,
            Some(time_column.into()),
            format!(
                "the time {} s repeats that of line {last_line} (expected increasing times: \
                 one row per control step)",
                dnnctl_io::seconds(time)
            ),
        )
    } else {
        IngestError::TimeBackwards {
            path: path.to_path_buf(),
            place: format!("line {lno}, column {time_column}"),
            previous_s: prev,
            found_s: time,
        }
    }
}

/// The first of `quats` (column groups) that is not a rotation in this row (its norm far
/// from 1): its first column and why.
fn not_a_rotation<'a>(
    t: &Table,
    quats: &'a [Vec<String>],
    cells: &[f64],
) -> Option<(&'a String, String)> {
    quats.iter().find_map(|cols| {
        let q: Vec<f64> = cols
            .iter()
            .map(|c| cells[t.column(c).expect("located")])
            .collect();
        (!attitude::is_rotation(&q)).then(|| {
            let what = format!(
                "the quaternion ({}) = ({}) has norm {:.3e} (expected a rotation: norm 1 \
                 within {})",
                cols.join(", "),
                q.iter()
                    .map(|x| x.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                attitude::norm(&q),
                attitude::UNIT_NORM_TOLERANCE
            );
            (&cols[0], what)
        })
    })
}

/// Which rows' times are outliers ([`rows::time_outliers`]); an error naming the first under
/// `strict`, or when there are too many to be glitches.
fn time_spikes(
    t: &Table,
    tcol: usize,
    scale: f64,
    map: &CsvMapping,
    (strict, gap_periods): (bool, f64),
) -> Result<Vec<bool>, IngestError> {
    let path = &t.path;
    let all_times: Vec<f64> = t.rows.iter().map(|(_, c)| c[tcol] * scale).collect();
    let spikes = rows::time_outliers(&all_times, gap_periods);
    let outliers = spikes.iter().filter(|s| **s).count() as u64;
    if let Some(i) = spikes.iter().position(|s| *s) {
        if strict || rows::too_many_time_outliers(outliers, spikes.len()) {
            return Err(rows::outlier_error(
                path,
                format!("line {}, column {}", t.rows[i].0, map.time),
                all_times[i],
                if strict { 1 } else { outliers },
                spikes.len(),
            ));
        }
    }
    Ok(spikes)
}
