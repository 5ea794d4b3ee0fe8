//! A rosbag2 folder as one log, from its `metadata.yaml`: the storage (`mcap` or `sqlite3`),
//! the splits in `relative_file_paths` order, and the compression (`compression_format:
//! zstd` with `compression_mode: file`, each split a `.zstd` file, or `message`, each
//! message's bytes compressed). Only those keys are read, line by line, so the file is not
//! parsed as general YAML.

use std::path::{Path, PathBuf};

use crate::LogError;

/// What `metadata.yaml` says.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Metadata {
    pub storage: String,
    pub files: Vec<String>,
    /// `""`, `"file"` or `"message"` (lower case).
    pub compression_mode: String,
    pub compression_format: String,
}

fn value(line: &str) -> String {
    line.split_once(':')
        .map(|(_, v)| v.trim().trim_matches(|c| c == '\'' || c == '"').to_string())
        .unwrap_or_default()
}

/// Parses the keys dnnctl needs; an unsupported value is an error naming the key.
pub fn parse_metadata(path: &Path, text: &str) -> Result<Metadata, LogError> {
    let mut m = Metadata::default();
    let mut in_files = false;
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if in_files {
            if let Some(f) = line.strip_prefix("- ") {
                m.files
                    .push(f.trim().trim_matches(|c| c == '\'' || c == '"').to_string());
                continue;
            }
            in_files = false;
        }
        let bad = |key: &str, v: &str, expected: &str| LogError::Metadata {
            path: path.to_path_buf(),
            what: format!(
                "line {}: {key} `{v}` is not supported (expected {expected})",
                n + 1
            ),
        };
        if line.starts_with("storage_identifier:") {
            m.storage = value(line);
        } else if line.starts_with("compression_mode:") {
            m.compression_mode = value(line).to_lowercase();
            if !["", "none", "file", "message"].contains(&m.compression_mode.as_str()) {
                return Err(bad(
                    "compression_mode",
                    &m.compression_mode,
                    "file or message",
                ));
            }
            if m.compression_mode == "none" {
                m.compression_mode.clear();
            }
        } else if line.starts_with("compression_format:") {
            m.compression_format = value(line).to_lowercase();
            if !["", "zstd"].contains(&m.compression_format.as_str()) {
                return Err(bad("compression_format", &m.compression_format, "zstd"));
            }
        } else if line.starts_with("relative_file_paths:") {
            in_files = true;
            let v = value(line);
            // The flow form `[a.db3, b.db3]`.
            if let Some(list) = v.strip_prefix('[').and_then(|v| v.strip_suffix(']')) {
                m.files.extend(
                    list.split(',')
                        .map(|f| f.trim().trim_matches(|c| c == '\'' || c == '"').to_string())
                        .filter(|f| !f.is_empty()),
                );
                in_files = false;
            }
        }
    }
    if !["", "mcap", "sqlite3"].contains(&m.storage.as_str()) {
        return Err(LogError::Metadata {
            path: path.to_path_buf(),
            what: format!(
                "storage_identifier `{}` is not one dnnctl reads (expected mcap or sqlite3)",
                m.storage
            ),
        });
    }
    if !m.compression_mode.is_empty() && m.compression_format.is_empty() {
        m.compression_format = "zstd".into();
    }
    Ok(m)
}

/// The splits of a rosbag2 folder (in `metadata.yaml`'s order, else the storage files in
/// name order) and whether each message is zstd-compressed.
pub fn splits(dir: &Path) -> Result<(Vec<PathBuf>, bool), LogError> {
    let meta_path = dir.join("metadata.yaml");
    let text =
        std::fs::read_to_string(&meta_path).map_err(|e| LogError::io(&meta_path, "reading", e))?;
    let meta = parse_metadata(&meta_path, &text)?;
    let mut files = Vec::new();
    for f in &meta.files {
        let p = dir.join(f);
        if !p.is_file() {
            return Err(LogError::InvalidInput {
                path: meta_path.clone(),
                what: format!(
                    "relative_file_paths lists {f}, which is not in the folder (expected every \
                     split of the bag beside metadata.yaml)"
                ),
            });
        }
        files.push(p);
    }
    if files.is_empty() {
        for e in std::fs::read_dir(dir).map_err(|e| LogError::io(dir, "listing", e))? {
            let p = e.map_err(|e| LogError::io(dir, "listing", e))?.path();
            let name = p.file_name().map(|n| n.to_string_lossy().into_owned());
            let name = name.unwrap_or_default();
            if [".mcap", ".db3", ".mcap.zstd", ".db3.zstd"]
                .iter()
                .any(|x| name.ends_with(x))
            {
                files.push(p);
            }
        }
        files.sort();
    }
    if files.is_empty() {
        return Err(LogError::InvalidInput {
            path: dir.to_path_buf(),
            what: "a rosbag2 folder (metadata.yaml) without splits (expected .mcap or .db3 \
                   files, or their .zstd, listed in relative_file_paths)"
                .into(),
        });
    }
    Ok((files, meta.compression_mode == "message"))
}
