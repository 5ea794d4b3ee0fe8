//! Reading a user's reference trajectory from a CSV file: columns `t_s, x_m, y_m, z_m` and
//! optionally `vx_m_s, vy_m_s, vz_m_s` (header names required; `t`, `x`, `y`, `z`, `vx`, ...
//! are accepted too). Errors name the file, the row (1-based, counting the header as row 1)
//! and the column. Here, beside the tables it makes, so that `dnnctl fly --reference`,
//! `evaluate --reference` and the C library's `dnnctl_trajectory_from_file` (dnnctl_node's
//! `~reference_file`) read one format with one reader.

use std::num::ParseFloatError;
use std::path::{Path, PathBuf};

use crate::trajectory::{Table, TrajectoryError};

/// Why a reference file cannot be flown.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    #[error("cannot open reference file {}", .path.display())]
    Open {
        path: PathBuf,
        #[source]
        source: csv::Error,
    },
    #[error("{}: cannot read the header row", .path.display())]
    Header {
        path: PathBuf,
        #[source]
        source: csv::Error,
    },
    #[error(
        "{}: missing column {name} (expected a header with t_s, x_m, y_m, z_m and optionally vx_m_s, vy_m_s, vz_m_s; found: {found})",
        .path.display()
    )]
    MissingColumn {
        path: PathBuf,
        name: &'static str,
        found: String,
    },
    #[error(
        "{}: give all three velocity columns (vx_m_s, vy_m_s, vz_m_s) or none",
        .path.display()
    )]
    SomeVelocities { path: PathBuf },
    #[error("{}: row {row}: not a valid CSV row", .path.display())]
    BadRow {
        path: PathBuf,
        row: usize,
        #[source]
        source: csv::Error,
    },
    #[error("{}: row {row}: the row is too short, column {name} is missing", .path.display())]
    ShortRow {
        path: PathBuf,
        row: usize,
        name: &'static str,
    },
    #[error("{}: row {row}, column {name}: {cell:?} is not a number", .path.display())]
    NotANumber {
        path: PathBuf,
        row: usize,
        name: &'static str,
        cell: String,
        #[source]
        source: ParseFloatError,
    },
    #[error("{}: row {row}, column {name}: {cell} is not a finite number", .path.display())]
    NotFinite {
        path: PathBuf,
        row: usize,
        name: &'static str,
        cell: String,
    },
    /// The table's own check of a row (`row` counts the header as row 1).
    #[error("{}: row {row}: {reason}", .path.display())]
    TableRow {
        path: PathBuf,
        row: usize,
        reason: String,
    },
    /// Any other problem of the table (a message, not a cause: as printed before).
    #[error("{}: {reason}", .path.display())]
    Table {
        path: PathBuf,
        reason: TrajectoryError,
    },
}

fn find(headers: &csv::StringRecord, names: &[&str]) -> Option<usize> {
    headers
        .iter()
        .position(|h| names.iter().any(|n| h.trim().eq_ignore_ascii_case(n)))
}

/// The required columns, each with the header names accepted for it.
const REQUIRED: [(&str, &[&str]); 4] = [
    ("t_s", &["t_s", "t", "time", "time_s"]),
    ("x_m", &["x_m", "x"]),
    ("y_m", &["y_m", "y"]),
    ("z_m", &["z_m", "z"]),
];

/// Where the columns are: `t, x, y, z` and, when given, `vx, vy, vz`.
struct Columns {
    required: [usize; 4],
    velocity: Option<[usize; 3]>,
}

fn columns(headers: &csv::StringRecord, path: &Path) -> Result<Columns, ReferenceError> {
    let mut required = [0usize; 4];
    for (k, (name, aliases)) in REQUIRED.iter().enumerate() {
        required[k] = find(headers, aliases).ok_or_else(|| ReferenceError::MissingColumn {
            path: path.to_path_buf(),
            name,
            found: headers.iter().collect::<Vec<_>>().join(", "),
        })?;
    }
    let velocity = match [
        find(headers, &["vx_m_s", "vx"]),
        find(headers, &["vy_m_s", "vy"]),
        find(headers, &["vz_m_s", "vz"]),
    ] {
        [Some(x), Some(y), Some(z)] => Some([x, y, z]),
        [None, None, None] => None,
        _ => {
            return Err(ReferenceError::SomeVelocities {
                path: path.to_path_buf(),
            })
        }
    };
    Ok(Columns { required, velocity })
}

/// The number in column `i` (named `name`) of `record`, row `row`.
fn cell(
    record: &csv::StringRecord,
    (i, name): (usize, &'static str),
    row: usize,
    path: &Path,
) -> Result<f64, ReferenceError> {
    let cell = record.get(i).ok_or_else(|| ReferenceError::ShortRow {
        path: path.to_path_buf(),
        row,
        name,
    })?;
    let value: f64 = cell.parse().map_err(|source| ReferenceError::NotANumber {
        path: path.to_path_buf(),
        row,
        name,
        cell: cell.to_string(),
        source,
    })?;
    if !value.is_finite() {
        return Err(ReferenceError::NotFinite {
            path: path.to_path_buf(),
            row,
            name,
            cell: cell.to_string(),
        });
    }
    Ok(value)
}

/// Reads the reference table of the CSV file at `path`.
pub fn read_reference_csv(path: &Path) -> Result<Table, ReferenceError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|source| ReferenceError::Open {
            path: path.to_path_buf(),
            source,
        })?;
    let headers = reader
        .headers()
        .map_err(|source| ReferenceError::Header {
            path: path.to_path_buf(),
            source,
        })?
        .clone();
    let Columns { required, velocity } = columns(&headers, path)?;
    let (mut t, mut p, mut v) = (Vec::new(), Vec::new(), Vec::new());
    for (k, record) in reader.records().enumerate() {
        let row = k + 2;
        let record = record.map_err(|source| ReferenceError::BadRow {
            path: path.to_path_buf(),
            row,
            source,
        })?;
        let get = |i: usize, name| cell(&record, (i, name), row, path);
        t.push(get(required[0], "t_s")?);
        p.push([
            get(required[1], "x_m")?,
            get(required[2], "y_m")?,
            get(required[3], "z_m")?,
        ]);
        if let Some([vx, vy, vz]) = velocity {
            v.push([get(vx, "vx_m_s")?, get(vy, "vy_m_s")?, get(vz, "vz_m_s")?]);
        }
    }
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "reference".into());
    Table::new(name, t, p, velocity.is_some().then_some(v)).map_err(|e| match e {
        TrajectoryError::BadRow { row, reason } => ReferenceError::TableRow {
            path: path.to_path_buf(),
            row: row + 2,
            reason,
        },
        reason => ReferenceError::Table {
            path: path.to_path_buf(),
            reason,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::Trajectory;

    fn write(text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ref.csv");
        std::fs::write(&path, text).unwrap();
        (dir, path)
    }

    #[test]
    fn reads_positions_and_names_the_table_by_stem() {
        let (_dir, path) = write("t,x,y,z\n0,0,0,1\n1,1,0,1\n2,2,0,1\n");
        let table = read_reference_csv(&path).unwrap();
        assert_eq!(table.name(), "ref");
        assert_eq!(table.sample(1.0).position_m, [1.0, 0.0, 1.0]);
    }

    #[test]
    fn errors_name_the_row_and_the_column() {
        let (_dir, path) = write("t_s,x_m,y_m\n0,0,0\n");
        let e = read_reference_csv(&path).unwrap_err().to_string();
        assert!(e.contains("missing column z_m"), "{e}");
        assert!(e.contains("found: t_s, x_m, y_m"), "{e}");

        let (_dir, path) = write("t_s,x_m,y_m,z_m\n0,0,0,1\n1,abc,0,1\n");
        let e = read_reference_csv(&path).unwrap_err();
        assert!(e
            .to_string()
            .ends_with("row 3, column x_m: \"abc\" is not a number"));
        assert!(std::error::Error::source(&e).is_some());

        let (_dir, path) = write("t_s,x_m,y_m,z_m,vx_m_s\n0,0,0,1,0\n");
        let e = read_reference_csv(&path).unwrap_err().to_string();
        assert!(e.ends_with("give all three velocity columns (vx_m_s, vy_m_s, vz_m_s) or none"));
    }
}
