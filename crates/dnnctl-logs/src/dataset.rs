//! The training dataset: one Parquet file (`axis`, `log`, `segment`, `t`, `e0..e2`,
//! `de0..de2`, `u`, one row per sample) and a JSON manifest beside it (same name, `.json`)
//! that says where every number came from. [`read_dataset`] is what `pretrain` and the
//! online learner use.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use polars::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::atomic;
use crate::series::RoleSource;
use crate::LogError;

/// The axes, in order: x (pitch command), y (roll command), z (vertical-velocity command).
pub const AXES: [&str; 3] = ["x", "y", "z"];
/// The command each axis's `u` is, with its unit.
pub const AXIS_COMMANDS: [&str; 3] = [
    "pitch command (rad)",
    "roll command (rad)",
    "vertical-velocity command (m/s)",
];

/// One file read, with its checksum.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SourceFile {
    pub path: String,
    pub sha256: String,
    pub bytes: u64,
}

/// What was taken from one log and what was left out.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct LogReport {
    pub name: String,
    /// "mcap", "rosbag2" or "csv".
    pub kind: String,
    pub files: Vec<SourceFile>,
    pub pose: RoleSource,
    pub reference: RoleSource,
    pub command: RoleSource,
    pub time_source: String,
    pub control_steps: u64,
    pub segments: u64,
    /// Samples this log offers per axis (before the selection of N).
    pub samples_available: u64,
    /// Control steps dropped, by reason.
    pub dropped: BTreeMap<String, u64>,
    pub warnings: Vec<String>,
    /// Messages (MCAP) or rows (CSV) of the log that could not be read, by reason (absent
    /// when none).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub lost_messages: BTreeMap<String, u64>,
}

/// Robust ranges of one quantity: for fuzzy scales and command limits.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Default)]
pub struct Range {
    pub min: f64,
    pub max: f64,
    /// 95th percentile of |value|.
    pub p95_abs: f64,
    pub max_abs: f64,
}

impl Range {
    pub fn of(v: &[f64]) -> Range {
        if v.is_empty() {
            return Range::default();
        }
        let mut a: Vec<f64> = v.iter().map(|x| x.abs()).collect();
        a.sort_by(f64::total_cmp);
        // Nearest-rank percentile.
        let rank = ((0.95 * a.len() as f64).ceil() as usize).clamp(1, a.len());
        Range {
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            p95_abs: a[rank - 1],
            max_abs: a[a.len() - 1],
        }
    }
}

/// Per-axis facts the learners need.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct AxisReport {
    /// What `u` is on this axis.
    pub command: String,
    pub samples: u64,
    pub available: u64,
    /// Sign of the regression slope of `u` on `e` (+1 or -1): the control direction.
    pub control_sign: i8,
    /// The slope itself (u per m).
    pub regression_slope: f64,
    pub e: Range,
    pub edot: Range,
    pub u: Range,
}

/// The manifest beside a dataset.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    pub dnnctl_version: String,
    pub command_line: Vec<String>,
    /// SHA-256 of the Parquet file this manifest describes.
    pub dataset_sha256: String,
    pub samples_per_axis: u64,
    pub columns: Vec<String>,
    pub logs: Vec<LogReport>,
    /// Keyed by axis name (x, y, z).
    pub axes: BTreeMap<String, AxisReport>,
    pub gap_periods: f64,
    pub derivative_half_window_periods: f64,
    pub segments: u64,
}

/// The samples of one axis.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AxisSamples {
    /// Index into the manifest's `logs`.
    pub log: Vec<u32>,
    pub segment: Vec<u32>,
    pub t_s: Vec<f64>,
    /// `[e0, e1, e2, de0, de1, de2]`.
    pub inputs: Vec<[f64; 6]>,
    pub targets: Vec<f64>,
}

/// The column names of the Parquet file, in order.
pub const COLUMNS: [&str; 11] = [
    "axis", "log", "segment", "t", "e0", "e1", "e2", "de0", "de1", "de2", "u",
];

/// A dataset as read back.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// x, y, z.
    pub axes: [AxisSamples; 3],
    pub log_names: Vec<String>,
    pub manifest: Manifest,
    /// SHA-256 of the Parquet file, hex.
    pub sha256: String,
}

impl Dataset {
    pub fn axis(&self, name: char) -> Option<&AxisSamples> {
        AXES.iter()
            .position(|a| a.starts_with(name))
            .map(|i| &self.axes[i])
    }
}

/// The manifest path beside a dataset path.
pub fn manifest_path(dataset: &Path) -> PathBuf {
    dataset.with_extension("json")
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

fn pl_err(path: &Path, what: &str, e: PolarsError) -> LogError {
    LogError::Dataset {
        path: path.to_path_buf(),
        column: None,
        row: None,
        what: format!("{what}: {e}"),
    }
}

/// Writes the dataset and its manifest atomically (each file is renamed into place only once
/// complete; the Parquet file first, then the manifest that names its SHA-256).
pub fn write_dataset(
    path: &Path,
    axes: &[AxisSamples; 3],
    log_names: &[String],
    manifest: &mut Manifest,
) -> Result<(), LogError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| LogError::io(dir, "creating the directory", e))?;
    }
    let n: usize = axes.iter().map(|a| a.targets.len()).sum();
    let mut axis = Vec::with_capacity(n);
    let mut log = Vec::with_capacity(n);
    let mut seg = Vec::with_capacity(n);
    let mut t = Vec::with_capacity(n);
    let mut cols: [Vec<f64>; 7] = Default::default();
    for (k, a) in axes.iter().enumerate() {
        for i in 0..a.targets.len() {
            axis.push(AXES[k]);
            log.push(log_names[a.log[i] as usize].as_str());
            seg.push(a.segment[i]);
            t.push(a.t_s[i]);
            for (j, c) in cols.iter_mut().take(6).enumerate() {
                c.push(a.inputs[i][j]);
            }
            cols[6].push(a.targets[i]);
        }
    }
    let mut columns = vec![
        Column::new("axis".into(), axis),
        Column::new("log".into(), log),
        Column::new("segment".into(), seg),
        Column::new("t".into(), t),
    ];
    for (j, c) in cols.into_iter().enumerate() {
        columns.push(Column::new(COLUMNS[4 + j].into(), c));
    }
    let mut df = DataFrame::new(n, columns).map_err(|e| pl_err(path, "building the table", e))?;
    let mut tmp = atomic::temp_beside(path)?;
    ParquetWriter::new(tmp.as_file_mut())
        .finish(&mut df)
        .map_err(|e| pl_err(path, "writing Parquet", e))?;
    let bytes =
        std::fs::read(tmp.path()).map_err(|e| LogError::io(tmp.path(), "reading back", e))?;
    manifest.dataset_sha256 = sha256_hex(&bytes);
    let json = serde_json::to_vec_pretty(&manifest).map_err(|e| LogError::Dataset {
        path: manifest_path(path),
        column: None,
        row: None,
        what: format!("serializing the manifest: {e}"),
    })?;
    let mpath = manifest_path(path);
    let mut mtmp = atomic::temp_beside(&mpath)?;
    std::io::Write::write_all(&mut mtmp, &json).map_err(|e| LogError::io(&mpath, "writing", e))?;
    atomic::persist(tmp, path)?;
    atomic::persist(mtmp, &mpath)
}

/// Reads a dataset written by `dnnctl ingest` and its manifest. A missing column, a wrong
/// type, a null or a non-finite number is an error naming the column and the row.
pub fn read_dataset(path: &Path) -> Result<Dataset, LogError> {
    let bytes = std::fs::read(path).map_err(|e| LogError::io(path, "reading", e))?;
    let sha256 = sha256_hex(&bytes);
    let mpath = manifest_path(path);
    let mtext =
        std::fs::read(&mpath).map_err(|e| LogError::io(&mpath, "reading the manifest", e))?;
    let manifest: Manifest = serde_json::from_slice(&mtext).map_err(|e| LogError::Dataset {
        path: mpath.clone(),
        column: None,
        row: None,
        what: format!("invalid manifest: {e}"),
    })?;
    let file = File::open(path).map_err(|e| LogError::io(path, "opening", e))?;
    let df = ParquetReader::new(file)
        .finish()
        .map_err(|e| pl_err(path, "reading Parquet", e))?;
    let derr = |column: &str, row: Option<usize>, what: String| LogError::Dataset {
        path: path.to_path_buf(),
        column: Some(column.to_string()),
        row,
        what,
    };
    let get = |name: &str| {
        df.column(name).map_err(|_| {
            derr(
                name,
                None,
                format!(
                    "missing column (the file has: {})",
                    df.get_column_names()
                        .iter()
                        .map(|c| c.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })
    };
    let strings = |name: &str| -> Result<Vec<String>, LogError> {
        let c = get(name)?;
        let ca = c
            .str()
            .map_err(|_| derr(name, None, format!("expected strings, found {}", c.dtype())))?;
        ca.iter()
            .enumerate()
            .map(|(i, v)| {
                v.map(str::to_string)
                    .ok_or_else(|| derr(name, Some(i), "missing value (null)".into()))
            })
            .collect()
    };
    let floats = |name: &str| -> Result<Vec<f64>, LogError> {
        let c = get(name)?;
        let ca = c
            .f64()
            .map_err(|_| derr(name, None, format!("expected float64, found {}", c.dtype())))?;
        ca.iter()
            .enumerate()
            .map(|(i, v)| match v {
                Some(x) if x.is_finite() => Ok(x),
                Some(x) => Err(derr(
                    name,
                    Some(i),
                    format!("expected a finite number, found {x}"),
                )),
                None => Err(derr(name, Some(i), "missing value (null)".into())),
            })
            .collect()
    };
    let axis = strings("axis")?;
    let log = strings("log")?;
    let seg: Vec<u32> = {
        let c = get("segment")?;
        let ca = c.u32().map_err(|_| {
            derr(
                "segment",
                None,
                format!("expected uint32, found {}", c.dtype()),
            )
        })?;
        ca.iter()
            .enumerate()
            .map(|(i, v)| v.ok_or_else(|| derr("segment", Some(i), "missing value (null)".into())))
            .collect::<Result<_, _>>()?
    };
    let t = floats("t")?;
    let mut cols = Vec::new();
    for name in &COLUMNS[4..] {
        cols.push(floats(name)?);
    }
    let mut log_names: Vec<String> = manifest.logs.iter().map(|l| l.name.clone()).collect();
    let mut out: [AxisSamples; 3] = Default::default();
    for i in 0..axis.len() {
        let k = AXES.iter().position(|a| *a == axis[i]).ok_or_else(|| {
            derr(
                "axis",
                Some(i),
                format!("expected x, y or z, found `{}`", axis[i]),
            )
        })?;
        let li = match log_names.iter().position(|n| *n == log[i]) {
            Some(p) => p,
            None => {
                log_names.push(log[i].clone());
                log_names.len() - 1
            }
        };
        let a = &mut out[k];
        a.log.push(li as u32);
        a.segment.push(seg[i]);
        a.t_s.push(t[i]);
        a.inputs.push([
            cols[0][i], cols[1][i], cols[2][i], cols[3][i], cols[4][i], cols[5][i],
        ]);
        a.targets.push(cols[6][i]);
    }
    Ok(Dataset {
        axes: out,
        log_names,
        manifest,
        sha256,
    })
}
