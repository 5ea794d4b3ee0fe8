//! The training dataset: one Parquet file (`axis`, `log`, `segment`, `t`, `e0..e2`,
//! `de0..de2`, `u`, one row per sample) and a manifest that says where every number came
//! from, embedded in the file's key-value metadata and copied beside it as JSON (same name,
//! `.json`, with the file's SHA-256). [`read_dataset`] is what `pretrain` and the
//! online learner use.
//!
//! Why a crate of its own: it is the only part of the log pipeline that needs polars; a caller
//! that only reads a bag, or only builds the samples, does not link it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use polars::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

mod error;
pub use error::DatasetError;

/// The axes, in order: x (pitch command), y (roll command), z (vertical-velocity command).
pub const AXES: [&str; 3] = ["x", "y", "z"];
/// The command each axis's `u` is, with its unit.
pub const AXIS_COMMANDS: [&str; 3] = [
    "pitch command (rad)",
    "roll command (rad)",
    "vertical-velocity command (m/s)",
];

/// Where one role came from, for the manifest and the summary.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct RoleSource {
    /// Topic, or CSV column names joined by commas.
    pub source: String,
    /// Message type (schema name) or "csv".
    pub schema: String,
    /// Field paths or columns used, in order.
    pub fields: Vec<String>,
    /// How this role was chosen: "flag", "mapping", "default", "auto (...)".
    pub chosen_by: String,
    pub messages: u64,
    /// Median rate, Hz.
    pub rate_hz: f64,
    /// First and last time, s.
    pub span_s: [f64; 2],
    /// Whether velocities came with the data (else they are differentiated).
    pub has_velocity: bool,
}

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
    /// Samples left out as gaps that split segments (NaN setpoints outside position
    /// control, samples flagged not valid, messages with a non-finite field or a time going
    /// back), and forward time jumps, by reason (absent when none).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub gaps: BTreeMap<String, u64>,
    /// Command steps per flight mode (ULog's `vehicle_status.nav_state`; absent when the log
    /// records none).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub flight_modes: BTreeMap<String, ModeSteps>,
    /// Which frames were read (a transform topic's child frame, an odometry twist's frame);
    /// absent when nothing was to choose.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub frames: Vec<String>,
}

/// The command steps logged in one flight mode and those kept in segments.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
pub struct ModeSteps {
    pub steps: u64,
    pub kept: u64,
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

/// The key of the Parquet file's key-value metadata that holds the manifest (without its
/// `dataset_sha256`, which a file cannot hold of itself, and without the `command_line`,
/// so that the file's bytes depend only on its inputs and settings).
pub const MANIFEST_KEY: &str = "dnnctl_manifest";

/// How the JSON copy of the manifest beside a dataset relates to the dataset.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ManifestCopy {
    /// It records this dataset's SHA-256.
    Matches,
    /// There is none (the manifest embedded in the dataset is used).
    Missing,
    /// It describes another dataset file (a run killed between the two renames, or another
    /// run writing the same path); the manifest embedded in the dataset is used.
    Stale { recorded_sha256: String },
}

/// A dataset as read back.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// x, y, z.
    pub axes: [AxisSamples; 3],
    pub log_names: Vec<String>,
    /// The manifest embedded in the Parquet file (with `dataset_sha256` filled in), or for a
    /// dataset written before manifests were embedded, the JSON copy that matches it.
    pub manifest: Manifest,
    /// SHA-256 of the Parquet file, hex.
    pub sha256: String,
    /// Whether the JSON copy beside the dataset is this dataset's.
    pub manifest_copy: ManifestCopy,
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

/// The SHA-256 (hex) and size of a file, read as a stream.
pub fn sha256_file(path: &Path) -> Result<(String, u64), DatasetError> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| DatasetError::io(path, "opening", e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut n = 0u64;
    loop {
        let k = f
            .read(&mut buf)
            .map_err(|e| DatasetError::io(path, "reading", e))?;
        if k == 0 {
            break;
        }
        h.update(&buf[..k]);
        n += k as u64;
    }
    Ok((h.finalize().iter().map(|b| format!("{b:02x}")).collect(), n))
}

fn pl_err(path: &Path, what: &str, e: PolarsError) -> DatasetError {
    DatasetError::Dataset {
        path: path.to_path_buf(),
        column: None,
        row: None,
        what: format!("{what}: {e}"),
    }
}

/// Writes the dataset and its manifest atomically. The Parquet file is one unit: it embeds
/// the manifest in its key-value metadata ([`MANIFEST_KEY`]), so a run killed at any moment
/// leaves the previous dataset with its manifest or the new one with its own. The JSON copy
/// beside it (which adds the Parquet file's SHA-256) is renamed into place second; readers
/// check it against the file ([`ManifestCopy`]).
pub fn write_dataset(
    path: &Path,
    axes: &[AxisSamples; 3],
    log_names: &[String],
    manifest: &mut Manifest,
) -> Result<(), DatasetError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| DatasetError::io(dir, "creating the directory", e))?;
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
    // The command line stays out of the file (it is in the JSON copy): the same inputs and
    // settings give the same bytes, and so the same SHA-256, whatever flags or output path
    // the run had.
    let embedded = serde_json::to_string(&Manifest {
        dataset_sha256: String::new(),
        command_line: Vec::new(),
        ..manifest.clone()
    })
    .map_err(|e| DatasetError::Dataset {
        path: path.to_path_buf(),
        column: None,
        row: None,
        what: format!("serializing the manifest: {e}"),
    })?;
    // The Arrow schema stored in the file, at polars' oldest compatibility level: strings as
    // large_string, not string_view, which pyarrow before 15 (pandas 2.1's) cannot read.
    // Polars keeps a given ARROW:schema instead of writing its own.
    let arrow_schema =
        polars_parquet::write::schema_to_metadata_key(&df.schema().to_arrow(CompatLevel::oldest()));
    let mut tmp = dnnctl_io::AtomicFile::create(path)?;
    ParquetWriter::new(tmp.as_file_mut())
        .with_key_value_metadata(Some(KeyValueMetadata::from_static(vec![
            (arrow_schema.key, arrow_schema.value.unwrap_or_default()),
            (MANIFEST_KEY.to_string(), embedded),
        ])))
        .finish(&mut df)
        .map_err(|e| pl_err(path, "writing Parquet", e))?;
    let bytes = std::fs::read(tmp.temp_path())
        .map_err(|e| DatasetError::io(tmp.temp_path(), "reading back", e))?;
    manifest.dataset_sha256 = sha256_hex(&bytes);
    let json = serde_json::to_vec_pretty(&manifest).map_err(|e| DatasetError::Dataset {
        path: manifest_path(path),
        column: None,
        row: None,
        what: format!("serializing the manifest: {e}"),
    })?;
    let mpath = manifest_path(path);
    let mut mtmp = dnnctl_io::AtomicFile::create(&mpath)?;
    std::io::Write::write_all(&mut mtmp, &json)
        .map_err(|e| DatasetError::io(&mpath, "writing", e))?;
    Ok(dnnctl_io::commit_together(vec![tmp, mtmp])?)
}

/// Checks, before any work, that a dataset can be written at `path` (and its manifest beside
/// it, [`manifest_path`]) without destroying anything: neither is one of `inputs` (files or
/// folders of logs), a directory, a device, a link or read-only, and the two differ.
pub fn check_output(path: &Path, inputs: &[&Path]) -> Result<(), DatasetError> {
    let mpath = manifest_path(path);
    if mpath == path {
        return Err(DatasetError::InvalidInput {
            path: path.to_path_buf(),
            what: "a dataset path must not end in .json: its manifest is written beside it \
                   with that extension (give e.g. dataset.parquet)"
                .into(),
        });
    }
    dnnctl_io::check_output_file(path, inputs)?;
    dnnctl_io::check_output_file(&mpath, inputs)?;
    Ok(())
}

/// Reads a dataset written by `dnnctl ingest` and its manifest. A missing column, a wrong
/// type, a null or a non-finite number is an error naming the column and the row; a manifest
/// whose `dataset_sha256` is not the file's is [`DatasetError::ManifestMismatch`].
pub fn read_dataset(path: &Path) -> Result<Dataset, DatasetError> {
    let bytes = std::fs::read(path).map_err(|e| DatasetError::io(path, "reading", e))?;
    let sha256 = sha256_hex(&bytes);
    // the bytes hashed are the bytes parsed, even if the file is replaced meanwhile
    let mut reader = ParquetReader::new(std::io::Cursor::new(bytes));
    let embedded = embedded_manifest(path, &mut reader)?;
    let mpath = manifest_path(path);
    let copy = match std::fs::read(&mpath) {
        Ok(text) => {
            Some(
                serde_json::from_slice::<Manifest>(&text).map_err(|e| DatasetError::Dataset {
                    path: mpath.clone(),
                    column: None,
                    row: None,
                    what: format!("invalid manifest: {e}"),
                }),
            )
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(DatasetError::io(&mpath, "reading the manifest", e)),
    };
    let (manifest, manifest_copy) = match (embedded, copy) {
        (Some(mut m), copy) => {
            m.dataset_sha256 = sha256.clone();
            let status = match copy {
                None => ManifestCopy::Missing,
                Some(Ok(c)) if c.dataset_sha256 == sha256 => ManifestCopy::Matches,
                Some(Ok(c)) => ManifestCopy::Stale {
                    recorded_sha256: c.dataset_sha256,
                },
                Some(Err(_)) => ManifestCopy::Stale {
                    recorded_sha256: String::new(),
                },
            };
            (m, status)
        }
        (None, None) => {
            return Err(DatasetError::io(
                &mpath,
                "reading the manifest (the dataset embeds none)",
                std::io::ErrorKind::NotFound.into(),
            ))
        }
        (None, Some(copy)) => {
            let m = copy?;
            if m.dataset_sha256 != sha256 {
                return Err(DatasetError::ManifestMismatch {
                    dataset: path.to_path_buf(),
                    manifest: mpath,
                    recorded_sha256: m.dataset_sha256,
                    actual_sha256: sha256,
                });
            }
            (m, ManifestCopy::Matches)
        }
    };
    let df = reader
        .finish()
        .map_err(|e| pl_err(path, "reading Parquet", e))?;
    let derr = |column: &str, row: Option<usize>, what: String| DatasetError::Dataset {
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
    let strings = |name: &str| -> Result<Vec<String>, DatasetError> {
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
    let floats = |name: &str| -> Result<Vec<f64>, DatasetError> {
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
        manifest_copy,
    })
}

/// The manifest in the Parquet file's key-value metadata, if it has one.
fn embedded_manifest(
    path: &Path,
    reader: &mut ParquetReader<std::io::Cursor<Vec<u8>>>,
) -> Result<Option<Manifest>, DatasetError> {
    let meta = reader
        .get_metadata()
        .map_err(|e| pl_err(path, "reading the Parquet footer", e))?;
    let Some(value) = meta
        .key_value_metadata
        .iter()
        .flatten()
        .find(|kv| kv.key == MANIFEST_KEY)
        .and_then(|kv| kv.value.clone())
    else {
        return Ok(None);
    };
    serde_json::from_str(&value)
        .map(Some)
        .map_err(|e| DatasetError::Dataset {
            path: path.to_path_buf(),
            column: None,
            row: None,
            what: format!("invalid manifest in the key-value metadata {MANIFEST_KEY:?}: {e}"),
        })
}
