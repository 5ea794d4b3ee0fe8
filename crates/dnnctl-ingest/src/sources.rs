//! The logs among `ingest`'s inputs: which files and folders are logs, of which kind
//! ([`find_sources`], [`csv_sets`]), and reading one into its role series ([`read_source`]),
//! the call `ingest`, `evaluate --log` and `identify` share. One file given twice is refused;
//! a folder's sub-folders that are not rosbag2 logs are not read, and [`skipped_folders`]
//! lists them for the warning.

use std::path::{Path, PathBuf};

use crate::mapping::{CsvMapping, Mapping};
use crate::series::LogSeries;
use crate::{csv_log, extract, ulog, IngestError};

/// What kind of log a source is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceKind {
    Mcap,
    /// A rosbag2 folder (`metadata.yaml` and MCAP or sqlite3 splits): one log.
    Rosbag2,
    Csv,
    /// A PX4 ULog file (`.ulg`, or any name starting with the ULog magic bytes).
    Ulog,
    /// A ROS 1 `.bag`.
    Bag1,
    /// A lone rosbag2 sqlite3 file (`.db3`).
    Db3,
}

impl SourceKind {
    /// The name in the manifest.
    pub fn name(self) -> &'static str {
        match self {
            SourceKind::Mcap => "mcap",
            SourceKind::Rosbag2 => "rosbag2",
            SourceKind::Csv => "csv",
            SourceKind::Bag1 => "ros1 bag",
            SourceKind::Db3 => "sqlite3",
            SourceKind::Ulog => "ulog",
        }
    }
}

/// One log to read.
#[derive(Debug, Clone)]
pub struct Source {
    pub name: String,
    pub kind: SourceKind,
    /// The files read (for a rosbag2 folder, its splits in `metadata.yaml`'s order).
    pub files: Vec<PathBuf>,
    /// Files checksummed but not read as logs (a rosbag2 `metadata.yaml`).
    pub extra: Vec<PathBuf>,
    /// Every message's bytes are zstd-compressed (rosbag2 `compression_mode: message`).
    pub messages_compressed: bool,
}

fn kind_of_file(p: &Path) -> Result<Option<SourceKind>, IngestError> {
    let ext = p
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    Ok(match ext.as_str() {
        "bag" => Some(SourceKind::Bag1),
        "db3" => Some(SourceKind::Db3),
        "csv" => Some(SourceKind::Csv),
        "mcap" => Some(SourceKind::Mcap),
        "ulg" => Some(SourceKind::Ulog),
        _ => None,
    })
}

fn rosbag2(dir: &Path) -> Result<Source, IngestError> {
    let (files, messages_compressed) = dnnctl_logs::rosbag2::splits(dir)?;
    Ok(Source {
        name: dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| dir.display().to_string()),
        kind: SourceKind::Rosbag2,
        files,
        extra: vec![dir.join("metadata.yaml")],
        messages_compressed,
    })
}

/// The kind of a file with no known extension, from its first bytes (MCAP unless ULog).
fn sniff(p: &Path) -> SourceKind {
    use std::io::Read;
    let mut head = [0u8; 7];
    let ulog = std::fs::File::open(p)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok()
        && head == crate::ulog::MAGIC;
    if ulog {
        SourceKind::Ulog
    } else {
        SourceKind::Mcap
    }
}

/// Refuses a log that is not a regular file (a FIFO would block the read forever).
fn regular(p: &Path) -> Result<(), IngestError> {
    dnnctl_io::check_inputs(&[p]).map_err(|e| {
        let text = e.to_string();
        let what = text
            .strip_prefix(&format!("{}: ", p.display()))
            .unwrap_or(&text);
        IngestError::invalid(p, what.to_string())
    })
}

/// Expands the inputs: files as they are (any name: the content decides), directories into
/// their `.mcap` and `.csv` files and rosbag2 sub-folders (a directory with `metadata.yaml` is
/// itself one rosbag2 log).
pub fn find_sources(inputs: &[PathBuf]) -> Result<Vec<Source>, IngestError> {
    let mut out = Vec::new();
    for input in inputs {
        let meta = std::fs::metadata(input).map_err(|e| IngestError::io(input, "opening", e))?;
        if meta.is_dir() {
            if input.join("metadata.yaml").exists() {
                out.push(rosbag2(input)?);
                continue;
            }
            let mut entries: Vec<PathBuf> = std::fs::read_dir(input)
                .map_err(|e| IngestError::io(input, "listing", e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .collect();
            entries.sort();
            let before = out.len();
            for p in entries {
                if p.is_dir() {
                    if p.join("metadata.yaml").exists() {
                        out.push(rosbag2(&p)?);
                    }
                } else if let Some(kind) = kind_of_file(&p)? {
                    regular(&p)?;
                    out.push(Source {
                        name: p.display().to_string(),
                        kind,
                        files: vec![p],
                        extra: vec![],
                        messages_compressed: false,
                    });
                }
            }
            if out.len() == before {
                return Err(IngestError::invalid(
                    input.clone(),
                    "no logs in this directory (expected .mcap, .bag, .db3, .ulg or .csv \
                     files, or rosbag2 folders with metadata.yaml)"
                        .into(),
                ));
            }
        } else {
            regular(input)?;
            let kind = kind_of_file(input)?.unwrap_or_else(|| sniff(input));
            out.push(Source {
                name: input.display().to_string(),
                kind,
                files: vec![input.clone()],
                extra: vec![],
                messages_compressed: false,
            });
        }
    }
    refuse_repeated_files(&out)?;
    // Log names: the file or folder name, the full path where two would clash.
    let short = |s: &Source| {
        let p = if s.kind == SourceKind::Rosbag2 {
            s.files[0]
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_default()
        } else {
            s.files[0].clone()
        };
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| p.display().to_string())
    };
    let shorts: Vec<String> = out.iter().map(short).collect();
    for (i, s) in out.iter_mut().enumerate() {
        if shorts.iter().filter(|n| **n == shorts[i]).count() == 1 {
            s.name = shorts[i].clone();
        }
    }
    Ok(out)
}

/// One file given twice (`a.mcap ./a.mcap ../d/a.mcap`, or a folder and a file in it) would
/// put one log in the dataset twice: refused, naming both spellings and the file they are.
/// (The same bytes under two names are another file each; `ingest` warns of those by their
/// checksums.)
fn refuse_repeated_files(sources: &[Source]) -> Result<(), IngestError> {
    let mut seen: std::collections::BTreeMap<PathBuf, &Path> = Default::default();
    for f in sources.iter().flat_map(|s| &s.files) {
        let canonical = std::fs::canonicalize(f).map_err(|e| IngestError::io(f, "opening", e))?;
        if let Some(first) = seen.insert(canonical.clone(), f) {
            return Err(IngestError::invalid(
                f.clone(),
                format!(
                    "is the same file as {} ({}): given twice, its log would be in the dataset \
                     twice; expected each log once",
                    first.display(),
                    canonical.display()
                ),
            ));
        }
    }
    Ok(())
}

/// Sub-folders of the input folders that are not logs (no `metadata.yaml`): `ingest` does not
/// look inside them (only a folder's own files and its rosbag2 sub-folders are read), and says
/// so rather than skip them silently.
pub fn skipped_folders(inputs: &[PathBuf]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for input in inputs.iter().filter(|i| i.is_dir()) {
        if input.join("metadata.yaml").exists() {
            continue;
        }
        let Ok(entries) = std::fs::read_dir(input) else {
            continue;
        };
        let mut dirs: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir() && !p.join("metadata.yaml").exists())
            .collect();
        dirs.sort();
        out.extend(dirs);
    }
    out
}

/// With a mapping whose CSV columns name their file (`FILE:column`), the CSV files of one
/// directory are one flight (one file per topic, as `ulog2csv` writes them), not one log each.
pub fn csv_sets(sources: Vec<Source>, mapping: &Mapping) -> Vec<Source> {
    let qualified = mapping.csv.as_ref().is_some_and(|c| {
        c.position
            .iter()
            .chain(&c.reference_position)
            .chain(&c.command)
            .any(|col| col.contains(':'))
    });
    if !qualified {
        return sources;
    }
    let mut out: Vec<Source> = Vec::new();
    for s in sources {
        let dir = s.files[0].parent().map(Path::to_path_buf);
        let same = out.last_mut().filter(|o| {
            o.kind == SourceKind::Csv
                && s.kind == SourceKind::Csv
                && o.files[0].parent() == dir.as_deref()
        });
        match same {
            Some(o) => o.files.extend(s.files),
            None => {
                let mut s = s;
                if s.kind == SourceKind::Csv {
                    if let Some(d) = dir.as_deref().and_then(Path::file_name) {
                        s.name = d.to_string_lossy().into_owned();
                    }
                }
                out.push(s);
            }
        }
    }
    out
}

/// Total bytes of the sources, for a progress bar.
pub fn total_bytes(sources: &[Source]) -> u64 {
    sources
        .iter()
        .flat_map(|s| s.files.iter())
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum()
}

/// Reads one source into its role series.
pub fn read_source(
    s: &Source,
    mapping: &Mapping,
    strict: bool,
    progress: &mut dyn FnMut(u64),
) -> Result<LogSeries, IngestError> {
    match s.kind {
        SourceKind::Csv => {
            let mut loaded = Vec::new();
            for f in &s.files {
                let bytes = std::fs::read(f).map_err(|e| IngestError::io(f, "reading", e))?;
                loaded.push((f.clone(), bytes));
            }
            let map = mapping.csv.clone().unwrap_or_else(CsvMapping::fly);
            let series = csv_log::read_csv_files(&s.name, &loaded, &map, &mapping.options, strict)?;
            progress(loaded.iter().map(|l| l.1.len() as u64).sum());
            Ok(series)
        }
        SourceKind::Ulog => {
            let f = &s.files[0];
            let bytes = std::fs::read(f).map_err(|e| IngestError::io(f, "reading", e))?;
            let series = ulog::read_ulog_log(&s.name, f, &bytes, mapping, strict)?;
            progress(bytes.len() as u64);
            Ok(series)
        }
        _ => extract::read_log(
            &s.name,
            &s.files,
            s.messages_compressed,
            mapping,
            strict,
            progress,
        )
        .map(|r| r.0),
    }
}
