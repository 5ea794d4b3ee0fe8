//! Reading a user's reference trajectory from a CSV file: columns `t_s, x_m, y_m, z_m` and
//! optionally `vx_m_s, vy_m_s, vz_m_s` (header names required; `t`, `x`, `y`, `z`, `vx`, ...
//! are accepted too). Errors name the file, the row (1-based, counting the header as row 1)
//! and the column.

use std::path::Path;

use anyhow::{bail, Context, Result};
use dnnctl_sim::trajectory::Table;

fn find(headers: &csv::StringRecord, names: &[&str]) -> Option<usize> {
    headers
        .iter()
        .position(|h| names.iter().any(|n| h.trim().eq_ignore_ascii_case(n)))
}

pub fn read_reference_csv(path: &Path) -> Result<Table> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot open reference file {}", path.display()))?;
    let headers = reader
        .headers()
        .with_context(|| format!("{}: cannot read the header row", path.display()))?
        .clone();
    let column = |names: &[&str]| find(&headers, names);
    let required = [
        ("t_s", &["t_s", "t", "time", "time_s"][..]),
        ("x_m", &["x_m", "x"][..]),
        ("y_m", &["y_m", "y"][..]),
        ("z_m", &["z_m", "z"][..]),
    ];
    let mut idx = [0usize; 4];
    for (k, (name, aliases)) in required.iter().enumerate() {
        idx[k] = match column(aliases) {
            Some(i) => i,
            None => bail!(
                "{}: missing column {name} (expected a header with t_s, x_m, y_m, z_m and optionally vx_m_s, vy_m_s, vz_m_s; found: {})",
                path.display(),
                headers.iter().collect::<Vec<_>>().join(", ")
            ),
        };
    }
    let vel = [
        column(&["vx_m_s", "vx"]),
        column(&["vy_m_s", "vy"]),
        column(&["vz_m_s", "vz"]),
    ];
    let has_velocity = match vel {
        [Some(_), Some(_), Some(_)] => true,
        [None, None, None] => false,
        _ => bail!(
            "{}: give all three velocity columns (vx_m_s, vy_m_s, vz_m_s) or none",
            path.display()
        ),
    };
    let (mut t, mut p, mut v) = (Vec::new(), Vec::new(), Vec::new());
    for (k, record) in reader.records().enumerate() {
        let row = k + 2;
        let record = record
            .with_context(|| format!("{}: row {row}: not a valid CSV row", path.display()))?;
        let get = |i: usize, name: &str| -> Result<f64> {
            let cell = record.get(i).with_context(|| {
                format!(
                    "{}: row {row}: the row is too short, column {name} is missing",
                    path.display()
                )
            })?;
            let value: f64 = cell.parse().with_context(|| {
                format!(
                    "{}: row {row}, column {name}: {cell:?} is not a number",
                    path.display()
                )
            })?;
            if !value.is_finite() {
                bail!(
                    "{}: row {row}, column {name}: {cell} is not a finite number",
                    path.display()
                );
            }
            Ok(value)
        };
        t.push(get(idx[0], "t_s")?);
        p.push([
            get(idx[1], "x_m")?,
            get(idx[2], "y_m")?,
            get(idx[3], "z_m")?,
        ]);
        if has_velocity {
            v.push([
                get(vel[0].unwrap_or(0), "vx_m_s")?,
                get(vel[1].unwrap_or(0), "vy_m_s")?,
                get(vel[2].unwrap_or(0), "vz_m_s")?,
            ]);
        }
    }
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "reference".into());
    Table::new(name, t, p, has_velocity.then_some(v)).map_err(|e| match e {
        dnnctl_sim::trajectory::TrajectoryError::BadRow { row, reason } => {
            anyhow::anyhow!("{}: row {}: {reason}", path.display(), row + 2)
        }
        other => anyhow::anyhow!("{}: {other}", path.display()),
    })
}
