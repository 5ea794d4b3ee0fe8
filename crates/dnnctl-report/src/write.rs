//! Writing a report directory atomically.
//!
//! All files are rendered in memory first; then they are written into a hidden staging
//! directory beside the target, each synced, and the staging directory is renamed into
//! place. A failure at any point removes the staging directory and leaves the previous
//! report (or nothing) where it was: a reader never sees a half-written report. An
//! existing target is only replaced when it is empty or holds a `report.json` of this
//! crate, so a mistyped path cannot wipe an unrelated folder.

use std::fs;
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::ReportError;
#[cfg(test)]
use crate::report::REPORT_FORMAT;

/// One file of a report, rendered.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReportFile {
    /// File name inside the report directory.
    pub name: String,
    /// The file's bytes.
    pub bytes: Vec<u8>,
}

/// The part of `REPORT_FORMAT` before the version.
const FORMAT_FAMILY: &str = "dnnctl-report/";

static COUNTER: AtomicU64 = AtomicU64::new(0);

fn io_err<'a>(action: &'static str, path: &'a Path) -> impl FnOnce(io::Error) -> ReportError + 'a {
    move |source| ReportError::Io {
        action,
        path: path.to_path_buf(),
        source,
    }
}

/// A sibling of `dir` named `.<name>.<what>-<pid>-<n>`.
fn sibling(dir: &Path, what: &str) -> PathBuf {
    let name = dir
        .file_name()
        .map_or_else(|| "report".into(), |n| n.to_string_lossy().into_owned());
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let file = format!(".{name}.{what}-{}-{n}", std::process::id());
    dir.parent().unwrap_or(Path::new(".")).join(file)
}

/// Whether an existing `dir` may be replaced: empty, or has our `report.json`.
fn replaceable(dir: &Path) -> Result<bool, ReportError> {
    if !dir.is_dir() {
        return Ok(false);
    }
    let mut entries = fs::read_dir(dir).map_err(io_err("read directory", dir))?;
    if entries.next().is_none() {
        return Ok(true);
    }
    let json = dir.join("report.json");
    let Ok(text) = fs::read_to_string(&json) else {
        return Ok(false);
    };
    let format = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| v.get("format").and_then(|f| f.as_str()).map(str::to_owned));
    // any version of this crate's format: a newer report may replace an older one
    Ok(format.is_some_and(|f| f.starts_with(FORMAT_FAMILY)))
}

fn write_synced(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    let mut f = fs::File::create(path).map_err(io_err("create", path))?;
    f.write_all(bytes).map_err(io_err("write", path))?;
    f.sync_all().map_err(io_err("sync", path))
}

/// Writes `files` as the directory `dir`, atomically. `before_file(i)` runs before the
/// `i`-th file is written; tests use it to inject a failure.
pub(crate) fn write_dir_with(
    dir: &Path,
    files: &[ReportFile],
    before_file: &dyn Fn(usize) -> io::Result<()>,
) -> Result<(), ReportError> {
    if dir.file_name().is_none() {
        return Err(ReportError::InvalidSpec {
            reason: format!("{} is not a usable report directory path", dir.display()),
        });
    }
    let exists = fs::symlink_metadata(dir).is_ok();
    if exists && !replaceable(dir)? {
        return Err(ReportError::NotAReportDir {
            path: dir.to_path_buf(),
        });
    }
    let parent = dir.parent().unwrap_or(Path::new("."));
    if !parent.as_os_str().is_empty() {
        fs::create_dir_all(parent).map_err(io_err("create directory", parent))?;
    }
    let staging = sibling(dir, "tmp");
    fs::create_dir(&staging).map_err(io_err("create directory", &staging))?;
    let fill = || -> Result<(), ReportError> {
        for (i, f) in files.iter().enumerate() {
            let path = staging.join(&f.name);
            before_file(i).map_err(io_err("write", &path))?;
            write_synced(&path, &f.bytes)?;
        }
        Ok(())
    };
    if let Err(e) = fill() {
        let _ = fs::remove_dir_all(&staging);
        return Err(e);
    }
    if exists {
        let old = sibling(dir, "old");
        if let Err(e) = fs::rename(dir, &old) {
            let _ = fs::remove_dir_all(&staging);
            return Err(io_err("move aside", dir)(e));
        }
        if let Err(e) = fs::rename(&staging, dir) {
            // put the previous report back; the new one is discarded
            let _ = fs::rename(&old, dir);
            let _ = fs::remove_dir_all(&staging);
            return Err(io_err("move into place", dir)(e));
        }
        // the new report is in place; a left-over hidden copy of the old one is harmless
        let _ = fs::remove_dir_all(&old);
    } else if let Err(e) = fs::rename(&staging, dir) {
        let _ = fs::remove_dir_all(&staging);
        return Err(io_err("move into place", dir)(e));
    }
    // make the rename durable; not every platform can sync a directory
    if let Ok(d) = fs::File::open(if parent.as_os_str().is_empty() {
        Path::new(".")
    } else {
        parent
    }) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files(tag: &str) -> Vec<ReportFile> {
        ["report.json", "report.md", "a.svg", "b.svg"]
            .iter()
            .map(|n| ReportFile {
                name: n.to_string(),
                bytes: if *n == "report.json" {
                    format!("{{\"format\": \"{REPORT_FORMAT}\", \"tag\": \"{tag}\"}}").into_bytes()
                } else {
                    format!("{tag} {n}").into_bytes()
                },
            })
            .collect()
    }

    fn listing(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn failure_midway_leaves_nothing_when_new() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("reports").join("r1");
        let fail = |i: usize| {
            if i == 2 {
                Err(io::Error::other("disk full (injected)"))
            } else {
                Ok(())
            }
        };
        let err = write_dir_with(&dir, &files("new"), &fail).unwrap_err();
        assert!(err.to_string().contains("disk full"), "{err}");
        assert!(!dir.exists());
        assert!(
            listing(&tmp.path().join("reports")).is_empty(),
            "staging left behind"
        );
    }

    #[test]
    fn failure_midway_keeps_previous_report() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("r1");
        write_dir_with(&dir, &files("old"), &|_| Ok(())).unwrap();
        let fail = |i: usize| {
            if i == 3 {
                Err(io::Error::other("injected"))
            } else {
                Ok(())
            }
        };
        assert!(write_dir_with(&dir, &files("new"), &fail).is_err());
        assert_eq!(fs::read_to_string(dir.join("a.svg")).unwrap(), "old a.svg");
        assert_eq!(listing(tmp.path()), vec!["r1".to_string()]);
        // and a successful write replaces it whole
        write_dir_with(&dir, &files("new"), &|_| Ok(())).unwrap();
        assert_eq!(fs::read_to_string(dir.join("b.svg")).unwrap(), "new b.svg");
        assert_eq!(listing(tmp.path()), vec!["r1".to_string()]);
    }

    #[test]
    fn refuses_to_replace_a_foreign_directory() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("precious");
        fs::create_dir(&dir).unwrap();
        fs::write(dir.join("thesis.tex"), "years of work").unwrap();
        let err = write_dir_with(&dir, &files("new"), &|_| Ok(())).unwrap_err();
        assert!(matches!(err, ReportError::NotAReportDir { .. }), "{err}");
        assert_eq!(listing(&dir), vec!["thesis.tex".to_string()]);
        let file = tmp.path().join("a-file");
        fs::write(&file, "x").unwrap();
        assert!(matches!(
            write_dir_with(&file, &files("new"), &|_| Ok(())),
            Err(ReportError::NotAReportDir { .. })
        ));
    }
}
