//! Reading a CSV flight: `dnnctl fly`'s columns by default, or any export through a column
//! mapping (units, scale, offset, sign, NED, a body-frame velocity, a row filter), from one
//! file or from several files of one flight (one per topic, as pyulog's `ulog2csv` writes
//! them), each role from the file that holds its columns, joined on their time columns by the
//! resampling. Records are split by the `csv` crate and the cells parsed in
//! [`dnnctl_logs::csv_in`] rather than through polars' reader, so that every defect has its
//! line, column and byte offset.
//!
//! Cells: numbers (`nan` and `inf` too), `True`/`False` (1/0, as `ulog2csv` writes bools),
//! vectors (`"[0.33, -0.07, 2.17]"`, their elements mapped as `p[0]`, `R[0][2]`), or empty
//! (missing). The attitude may be a quaternion (scalar first or last), Euler columns or a
//! yaw; the x, y commands an attitude quaternion setpoint (see [`crate::csv_roles::attitude`]);
//! the z command what `[csv] z_command` declares (a vertical velocity, a thrust in N, or a
//! normalised throttle read in N with its hover values as a ULog's, [`crate::ulog::throttle`]).
//! Errors (the file cannot be read as a table): a row with too few or too many fields, a cell
//! that is not a number, text that is not UTF-8, no header or no rows. Dropouts (the row is
//! left out, counted per reason, an error under `strict`): a last line without a line end (a
//! cut file: its last number may be cut short), an empty or NaN cell, a time that repeats or
//! goes back. Gaps (counted, never errors): rows the `where` filter leaves out, and time jumps
//! of more than `gap_periods` median periods. Every row left out and every gap splits the
//! segment, as a NaN or late message does in a bag, so no sample's history reaches across it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dnnctl_logs::csv_in::{parse_table, Table};

use crate::csv_roles;
use crate::mapping::{CsvMapping, Options};
use crate::series::LogSeries;
use crate::IngestError;

#[allow(unused_imports)]
pub use csv_roles::CUT_LAST_LINE;

fn csv_err(path: &Path, line: u64, column: Option<&str>, what: String) -> IngestError {
    IngestError::csv(path, line, column.map(str::to_string), what)
}

/// Reads a CSV log from `bytes` (one file).
pub fn read_csv_log(
    name: &str,
    path: &Path,
    bytes: &[u8],
    map: &CsvMapping,
    strict: bool,
) -> Result<LogSeries, IngestError> {
    read_csv_files(
        name,
        &[(path.to_path_buf(), bytes.to_vec())],
        map,
        &Options::default(),
        strict,
    )
}

/// Reads one flight from one or more CSV files (`(path, bytes)`): columns may be qualified
/// as `FILE:column`, FILE matching the file name without `.csv` or its end after a `_`.
pub fn read_csv_files(
    name: &str,
    files: &[(PathBuf, Vec<u8>)],
    map: &CsvMapping,
    options: &Options,
    strict: bool,
) -> Result<LogSeries, IngestError> {
    let delim = map.delimiter.unwrap_or(',');
    let mut tables: BTreeMap<usize, Table> = BTreeMap::new();
    let stems: Vec<String> = files
        .iter()
        .map(|(p, _)| {
            p.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        })
        .collect();
    // Which file a (possibly qualified) column is in.
    let mut locate = |col: &str| -> Result<(usize, String), IngestError> {
        let (file, column) = match col.split_once(':') {
            Some((f, c)) => (Some(f), c),
            None => (None, col),
        };
        let candidates: Vec<usize> = match file {
            Some(f) => (0..files.len())
                .filter(|&i| stems[i] == f || stems[i].ends_with(&format!("_{f}")))
                .collect(),
            None => (0..files.len()).collect(),
        };
        if candidates.is_empty() {
            return Err(IngestError::Mapping {
                path: files[0]
                    .0
                    .parent()
                    .map(Path::to_path_buf)
                    .unwrap_or_default(),
                what: format!(
                    "column `{col}`: no file `{}.csv` (or `*_{}.csv`) among the CSV files ({})",
                    file.unwrap_or_default(),
                    file.unwrap_or_default(),
                    stems.join(", ")
                ),
            });
        }
        let mut found = Vec::new();
        for &i in &candidates {
            if let std::collections::btree_map::Entry::Vacant(e) = tables.entry(i) {
                e.insert(parse_table(&files[i].0, &files[i].1, delim)?);
            }
            if tables[&i].column(column).is_some() {
                found.push(i);
            }
        }
        match found.as_slice() {
            [i] => Ok((*i, column.to_string())),
            [] => {
                if let Some((t, why)) = candidates
                    .iter()
                    .find_map(|i| Some((&tables[i], tables[i].why_not_a_column(column)?)))
                {
                    return Err(csv_err(&t.path, t.header_line, Some(column), why));
                }
                let t = &tables[&candidates[0]];
                Err(csv_err(
                    &t.path,
                    t.header_line,
                    Some(column),
                    format!(
                        "no such column in the header (expected by the {}; the header has: {})",
                        if *map == CsvMapping::fly() {
                            "default dnnctl fly columns"
                        } else {
                            "column mapping"
                        },
                        t.header.join(", ")
                    ),
                ))
            }
            many => Err(IngestError::Mapping {
                path: files[many[0]].0.clone(),
                what: format!(
                    "column `{col}` is in {} files ({}); qualify it as FILE:{column}",
                    many.len(),
                    many.iter()
                        .map(|i| stems[*i].as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            }),
        }
    };
    let where_ = if files.len() == 1 {
        files[0].0.clone()
    } else {
        files[0]
            .0
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    };
    let plan = csv_roles::plan(map, &where_, &mut locate)?;
    csv_roles::build(name, &tables, &plan, map, options, strict)
}
