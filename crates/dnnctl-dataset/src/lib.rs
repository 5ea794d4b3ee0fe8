//! The training dataset: one Parquet file (`axis`, `log`, `segment`, `t`, `e0..e2`,
//! `de0..de2`, `u`, one row per sample) and a manifest that says where every number came
//! from, embedded in the file's key-value metadata and copied beside it as JSON (same name,
//! `.json`, with the file's SHA-256). [`read_dataset`] is what `pretrain` and the
//! online learner use.
//!
//! Why a crate of its own: it is the only part of the log pipeline that needs polars; a caller
//! that only reads a bag, or only builds the samples, does not link it.

use std::path::Path;

use polars::prelude::*;
mod error;
mod hash;
mod manifest;
pub use error::DatasetError;
pub use hash::{
    blake3_hex, file_digest_until, sha256_file, sha256_file_until, sha256_hex, ProvenanceHash,
};
pub use manifest::{
    manifest_path, AxisReport, LogReport, Manifest, ManifestCopy, ModeSteps, Range, RoleSource,
    SourceFile, MANIFEST_KEY,
};

/// The axes, in order: x (pitch command), y (roll command), z (vertical-velocity command).
pub const AXES: [&str; 3] = ["x", "y", "z"];
/// The command each axis's `u` is, with its unit.
pub const AXIS_COMMANDS: [&str; 3] = [
    "pitch command (rad)",
    "roll command (rad)",
    "vertical-velocity command (m/s)",
];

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

pub(crate) fn pl_err(path: &Path, what: &str, e: PolarsError) -> DatasetError {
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

/// What every manifest `dnnctl ingest` writes holds (its `dnnctl_version` key).
pub const MANIFEST_MARK: &[u8] = b"\"dnnctl_version\"";

/// Checks, before any work, that a dataset can be written at `path` (and its manifest beside
/// it, [`manifest_path`]) without destroying anything: neither is one of `inputs` (files or
/// folders of logs), a directory, a device, a link or read-only, and the two differ. The
/// manifest is not named by the user, so an existing file there is replaced only when it is
/// a dnnctl manifest (it records `dnnctl_version`) or with `force`.
pub fn check_output(path: &Path, inputs: &[&Path], force: bool) -> Result<(), DatasetError> {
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
    dnnctl_io::check_sibling(
        &mpath,
        inputs,
        &[MANIFEST_MARK],
        "a dnnctl dataset manifest (written beside the dataset by `dnnctl ingest`)",
        force,
    )?;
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
    let embedded = manifest::embedded(path, &mut reader)?;
    let (manifest, manifest_copy) = manifest::choose(path, &sha256, embedded)?;
    let df = reader
        .finish()
        .map_err(|e| pl_err(path, "reading Parquet", e))?;
    let columns = Columns::read(&Table { path, df: &df })?;
    let (axes, log_names) = columns.samples(path, &manifest)?;
    Ok(Dataset {
        axes,
        log_names,
        manifest,
        sha256,
        manifest_copy,
    })
}

/// A Parquet table as read, and its path for errors.
struct Table<'a> {
    path: &'a Path,
    df: &'a DataFrame,
}

impl Table<'_> {
    fn column(&self, name: &str) -> Result<&Column, DatasetError> {
        self.df.column(name).map_err(|_| {
            column_error(
                self.path,
                name,
                None,
                format!(
                    "missing column (the file has: {})",
                    self.df
                        .get_column_names()
                        .iter()
                        .map(|c| c.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })
    }

    /// A column of strings without nulls.
    fn strings(&self, name: &str) -> Result<Vec<String>, DatasetError> {
        let derr = |row, what| column_error(self.path, name, row, what);
        let c = self.column(name)?;
        let ca = c
            .str()
            .map_err(|_| derr(None, format!("expected strings, found {}", c.dtype())))?;
        ca.iter()
            .enumerate()
            .map(|(i, v)| {
                v.map(str::to_string)
                    .ok_or_else(|| derr(Some(i), "missing value (null)".into()))
            })
            .collect()
    }

    /// A column of finite float64 numbers.
    fn floats(&self, name: &str) -> Result<Vec<f64>, DatasetError> {
        let derr = |row, what| column_error(self.path, name, row, what);
        let c = self.column(name)?;
        let ca = c
            .f64()
            .map_err(|_| derr(None, format!("expected float64, found {}", c.dtype())))?;
        ca.iter()
            .enumerate()
            .map(|(i, v)| match v {
                Some(x) if x.is_finite() => Ok(x),
                Some(x) => Err(derr(
                    Some(i),
                    format!("expected a finite number, found {x}"),
                )),
                None => Err(derr(Some(i), "missing value (null)".into())),
            })
            .collect()
    }

    /// A column of uint32 without nulls.
    fn u32s(&self, name: &str) -> Result<Vec<u32>, DatasetError> {
        let derr = |row, what| column_error(self.path, name, row, what);
        let c = self.column(name)?;
        let ca = c
            .u32()
            .map_err(|_| derr(None, format!("expected uint32, found {}", c.dtype())))?;
        ca.iter()
            .enumerate()
            .map(|(i, v)| v.ok_or_else(|| derr(Some(i), "missing value (null)".into())))
            .collect()
    }
}

fn column_error(path: &Path, column: &str, row: Option<usize>, what: String) -> DatasetError {
    DatasetError::Dataset {
        path: path.to_path_buf(),
        column: Some(column.to_string()),
        row,
        what,
    }
}

/// The dataset's columns ([`COLUMNS`]), checked.
struct Columns {
    axis: Vec<String>,
    log: Vec<String>,
    segment: Vec<u32>,
    t: Vec<f64>,
    /// `e0, e1, e2, de0, de1, de2, u`.
    values: Vec<Vec<f64>>,
}

impl Columns {
    /// Reads the columns in order; the first that is missing, of the wrong type, or holds a
    /// null or a non-finite number is the error.
    fn read(table: &Table) -> Result<Columns, DatasetError> {
        let axis = table.strings("axis")?;
        let log = table.strings("log")?;
        let segment = table.u32s("segment")?;
        let t = table.floats("t")?;
        let mut values = Vec::new();
        for name in &COLUMNS[4..] {
            values.push(table.floats(name)?);
        }
        Ok(Columns {
            axis,
            log,
            segment,
            t,
            values,
        })
    }

    /// The rows as samples of their axis; the log names are the manifest's, then any the rows
    /// name that it does not.
    // Row `i` addresses the same row of every column (axis, log, segment, t, the inputs, u).
    #[allow(clippy::needless_range_loop)]
    fn samples(
        &self,
        path: &Path,
        manifest: &Manifest,
    ) -> Result<([AxisSamples; 3], Vec<String>), DatasetError> {
        let cols = &self.values;
        let mut log_names: Vec<String> = manifest.logs.iter().map(|l| l.name.clone()).collect();
        let mut out: [AxisSamples; 3] = Default::default();
        for i in 0..self.axis.len() {
            let k = AXES
                .iter()
                .position(|a| *a == self.axis[i])
                .ok_or_else(|| {
                    column_error(
                        path,
                        "axis",
                        Some(i),
                        format!("expected x, y or z, found `{}`", self.axis[i]),
                    )
                })?;
            let li = match log_names.iter().position(|n| *n == self.log[i]) {
                Some(p) => p,
                None => {
                    log_names.push(self.log[i].clone());
                    log_names.len() - 1
                }
            };
            let a = &mut out[k];
            a.log.push(li as u32);
            a.segment.push(self.segment[i]);
            a.t_s.push(self.t[i]);
            a.inputs.push([
                cols[0][i], cols[1][i], cols[2][i], cols[3][i], cols[4][i], cols[5][i],
            ]);
            a.targets.push(cols[6][i]);
        }
        Ok((out, log_names))
    }
}
