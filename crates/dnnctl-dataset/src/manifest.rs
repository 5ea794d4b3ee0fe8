//! The manifest of a dataset: where every number came from (the logs, their files and
//! checksums, the roles chosen, what was dropped and why, the per-axis ranges), and how
//! [`crate::read_dataset`] finds it: embedded in the Parquet file's key-value metadata
//! ([`MANIFEST_KEY`]), and copied beside it as JSON ([`manifest_path`]) with the file's
//! SHA-256, which says whether the copy is this dataset's ([`ManifestCopy`]).
//!
//! Why a module of its own: the manifest is the dataset's record of provenance, read and
//! written by the ingest, the learners and the reports; the Parquet columns are another
//! matter.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dnnctl_frames::zcommand::ZCommand;
use polars::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{pl_err, DatasetError, ProvenanceHash};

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

/// One file read, with its checksum: BLAKE3 or SHA-256, whichever ingest was asked for
/// (manifests written before BLAKE3 was the default have `sha256`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SourceFile {
    pub path: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blake3: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sha256: Option<String>,
    pub bytes: u64,
}

impl SourceFile {
    /// The record of a file whose `hash` is `digest` (hex).
    pub fn new(path: String, hash: ProvenanceHash, digest: String, bytes: u64) -> SourceFile {
        let (blake3, sha256) = match hash {
            ProvenanceHash::Blake3 => (Some(digest), None),
            ProvenanceHash::Sha256 => (None, Some(digest)),
        };
        SourceFile {
            path,
            blake3,
            sha256,
            bytes,
        }
    }

    /// The recorded digest (hex) and its hash; `None` when the record has neither.
    pub fn digest(&self) -> Option<(ProvenanceHash, &str)> {
        match (&self.blake3, &self.sha256) {
            (Some(d), _) => Some((ProvenanceHash::Blake3, d)),
            (None, Some(d)) => Some((ProvenanceHash::Sha256, d)),
            (None, None) => None,
        }
    }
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
    /// What the log's z command is: as the log or its mapping declares, else inferred
    /// (`dnnctl_ingest::plausible::z_command_of`). Absent in manifests written before it was
    /// recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z_command: Option<ZCommand>,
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
    /// The control direction (+1 or -1): the mapping's declared sign when it gives one,
    /// else the sign of the regression slope of `u` on `e`.
    pub control_sign: i8,
    /// The slope itself (u per m).
    pub regression_slope: f64,
    /// The sign the mapping declared (`[command] control_sign`), when it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub declared_sign: Option<i8>,
    /// Why the declared sign and the regression's disagree, when they do.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sign_warning: Option<String>,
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
    /// The control rate of the dataset's logs, Hz (the median of their command rates; ingest
    /// refuses logs of different rates). `pretrain` stores it in the model. Absent in
    /// manifests written before it was recorded (the logs' `command.rate_hz` still say).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control_rate_hz: Option<f64>,
    /// What the z command of the dataset's logs is (ingest refuses logs of different kinds).
    /// `pretrain` stores it in the model. Absent (unknown) in manifests written before it
    /// was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z_command: Option<ZCommand>,
}

impl Manifest {
    /// The dataset's control rate: the recorded one, else (an older manifest) the median of
    /// its logs' command rates; `None` when neither is known.
    pub fn control_rate_hz(&self) -> Option<f64> {
        if self.control_rate_hz.is_some() {
            return self.control_rate_hz;
        }
        let mut rates: Vec<f64> = self
            .logs
            .iter()
            .map(|l| l.command.rate_hz)
            .filter(|r| r.is_finite() && *r > 0.0)
            .collect();
        rates.sort_by(f64::total_cmp);
        rates.get(rates.len() / 2).copied()
    }
}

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

/// The manifest path beside a dataset path.
pub fn manifest_path(dataset: &Path) -> PathBuf {
    dataset.with_extension("json")
}

/// The manifest of a dataset whose SHA-256 is `sha256`: the one `embedded` in it (with
/// `dataset_sha256` filled in), else the JSON copy beside it when that records this dataset;
/// and how the copy relates to the dataset.
pub(crate) fn choose(
    path: &Path,
    sha256: &str,
    embedded: Option<Manifest>,
) -> Result<(Manifest, ManifestCopy), DatasetError> {
    let mpath = manifest_path(path);
    let copy = read_copy(&mpath)?;
    match (embedded, copy) {
        (Some(mut m), copy) => {
            m.dataset_sha256 = sha256.to_string();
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
            Ok((m, status))
        }
        (None, None) => Err(DatasetError::io(
            &mpath,
            "reading the manifest (the dataset embeds none)",
            std::io::ErrorKind::NotFound.into(),
        )),
        (None, Some(copy)) => {
            let m = copy?;
            if m.dataset_sha256 != sha256 {
                return Err(DatasetError::ManifestMismatch {
                    dataset: path.to_path_buf(),
                    manifest: mpath,
                    recorded_sha256: m.dataset_sha256,
                    actual_sha256: sha256.to_string(),
                });
            }
            Ok((m, ManifestCopy::Matches))
        }
    }
}

/// The JSON copy at `mpath`: `None` when there is none, `Some(Err)` when it does not parse
/// (an error only when the dataset embeds no manifest); failing to read it is an error.
fn read_copy(mpath: &Path) -> Result<Option<Result<Manifest, DatasetError>>, DatasetError> {
    match std::fs::read(mpath) {
        Ok(text) => Ok(Some(serde_json::from_slice::<Manifest>(&text).map_err(
            |e| DatasetError::Dataset {
                path: mpath.to_path_buf(),
                column: None,
                row: None,
                what: format!("invalid manifest: {e}"),
            },
        ))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(DatasetError::io(mpath, "reading the manifest", e)),
    }
}

/// The manifest in the Parquet file's key-value metadata, if it has one.
pub(crate) fn embedded(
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_record_of_either_hash_round_trips_and_an_older_sha256_one_reads() {
        for hash in [ProvenanceHash::Blake3, ProvenanceHash::Sha256] {
            let f = SourceFile::new("a.mcap".into(), hash, "ab".repeat(32), 7);
            let json = serde_json::to_value(&f).unwrap();
            assert_eq!(json[hash.name()], "ab".repeat(32), "{json}");
            assert_eq!(
                json.as_object().unwrap().len(),
                3,
                "one digest only: {json}"
            );
            assert_eq!(serde_json::from_value::<SourceFile>(json).unwrap(), f);
            assert_eq!(f.digest(), Some((hash, "ab".repeat(32).as_str())));
        }
        // As every manifest before BLAKE3 became the default wrote it.
        let old: SourceFile =
            serde_json::from_str(r#"{"path": "a.mcap", "sha256": "cd", "bytes": 7}"#).unwrap();
        assert_eq!(old.digest(), Some((ProvenanceHash::Sha256, "cd")));
        assert_eq!(old.blake3, None);
    }
}
