//! A directory (a report) written as one unit: built in a hidden staging directory beside
//! the destination, then swapped into place.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use crate::check::parent_of;
use crate::file::sync_folder;
use crate::{stale, OutputError};

/// What makes an existing directory a report that a new one of the same kind may replace:
/// a `marker` file (e.g. `report.json`) whose JSON `"format"` starts with `format_prefix`.
#[derive(Debug, Clone, Copy)]
pub struct DirKind {
    /// Named in messages, e.g. "a dnnctl evaluate report".
    pub description: &'static str,
    pub marker: &'static str,
    pub format_prefix: &'static str,
}

impl DirKind {
    /// Whether the marker file in `dir` says it is a report of this kind. Its `"format"`
    /// value is found by a plain text search (this crate parses no JSON): the first
    /// `"format"` key's string value.
    fn marks(&self, dir: &Path) -> bool {
        let Ok(text) = fs::read_to_string(dir.join(self.marker)) else {
            return false;
        };
        let Some(at) = text.find("\"format\"") else {
            return false;
        };
        let rest = text[at + "\"format\"".len()..].trim_start();
        let Some(rest) = rest.strip_prefix(':') else {
            return false;
        };
        rest.trim_start()
            .strip_prefix('"')
            .is_some_and(|v| v.starts_with(self.format_prefix))
    }
}

/// Refuses a `dest` that does not end in a directory name, and an existing one that is not
/// an empty directory or a report of `kind`.
pub(crate) fn check_replaceable(dest: &Path, kind: &DirKind) -> Result<(), OutputError> {
    if dest.file_name().is_none() {
        return Err(OutputError::BadName {
            what: "report directory",
            name: dest.display().to_string(),
            reason: "does not end in a directory name",
        });
    }
    let meta = match fs::symlink_metadata(dest) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(OutputError::io(dest, "inspecting", e)),
    };
    if meta.file_type().is_symlink() {
        return Err(OutputError::Symlink {
            path: dest.to_path_buf(),
            target: fs::read_link(dest).unwrap_or_default(),
        });
    }
    if !meta.is_dir() {
        return Err(OutputError::NotADirectory {
            path: dest.to_path_buf(),
        });
    }
    let empty = fs::read_dir(dest)
        .map_err(|e| OutputError::io(dest, "reading the directory", e))?
        .next()
        .is_none();
    if empty || kind.marks(dest) {
        Ok(())
    } else {
        Err(OutputError::NotOurs {
            path: dest.to_path_buf(),
            expected: kind.description.to_string(),
        })
    }
}

/// A directory being built; nothing changes at the destination until [`StagedDir::commit`].
/// Dropped without a commit, the staging directory is removed.
pub struct StagedDir {
    dest: PathBuf,
    kind: DirKind,
    staging: Option<PathBuf>,
}

impl StagedDir {
    /// Starts building `dest` (a report of `kind`). Refuses an existing `dest` that is not
    /// an empty directory or a report of that kind (see [`crate::check_output_dir`], which
    /// also checks the inputs and should run before any work).
    pub fn create(dest: &Path, kind: DirKind) -> Result<Self, OutputError> {
        check_replaceable(dest, &kind)?;
        let parent = parent_of(dest);
        fs::create_dir_all(&parent)
            .map_err(|e| OutputError::io(&parent, "creating the folder", e))?;
        stale::clean(dest);
        let staging = tempfile::Builder::new()
            .prefix(&stale::prefix(dest))
            .suffix(stale::SUFFIX)
            .tempdir_in(&parent)
            .map_err(|e| OutputError::io(dest, "creating a staging directory beside", e))?
            .keep();
        Ok(StagedDir {
            dest: dest.to_path_buf(),
            kind,
            staging: Some(staging),
        })
    }

    /// The staging directory: write the report's files here (or with [`StagedDir::write`]).
    pub fn path(&self) -> &Path {
        self.staging
            .as_deref()
            .expect("staging exists until commit")
    }

    /// The destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Writes `bytes` as `relative` (a file name, or `folder/name`) inside the staging
    /// directory, synced.
    pub fn write(&self, relative: &str, bytes: &[u8]) -> Result<(), OutputError> {
        let path = self.path().join(relative);
        if let Some(dir) = path.parent() {
            fs::create_dir_all(dir).map_err(|e| OutputError::io(dir, "creating the folder", e))?;
        }
        let write = || -> io::Result<()> {
            let mut f = fs::File::create(&path)?;
            io::Write::write_all(&mut f, bytes)?;
            f.sync_all()
        };
        write().map_err(|e| OutputError::io(&self.dest.join(relative), "writing", e))
    }

    /// Swaps the staging directory into place. An existing destination (checked once more) is
    /// exchanged with it in one step where the system can ([`exchange`]), so that a kill at
    /// any instant leaves the old report or the new one, never none; elsewhere it is moved
    /// aside first and put back if the swap fails. Once the new one is in place the old one
    /// is removed (a kill before that leaves it under the staging name, which the next run's
    /// [`stale::clean`] removes).
    pub fn commit(mut self) -> Result<(), OutputError> {
        let staging = self.staging.take().expect("staging exists until commit");
        let dest = self.dest.clone();
        let result = (|| {
            check_replaceable(&dest, &self.kind)?;
            if fs::symlink_metadata(&dest).is_ok() && exchange(&staging, &dest) {
                // The new report is in place and the old one where the staging was.
                let _ = fs::remove_dir_all(&staging);
            } else if fs::symlink_metadata(&dest).is_ok() {
                let old = PathBuf::from(format!("{}old{}", staging.display(), stale::SUFFIX));
                fs::rename(&dest, &old).map_err(|e| OutputError::io(&dest, "moving aside", e))?;
                if let Err(e) = fs::rename(&staging, &dest) {
                    let _ = fs::rename(&old, &dest);
                    return Err(OutputError::io(&dest, "moving into place", e));
                }
                let _ = fs::remove_dir_all(&old);
            } else {
                fs::rename(&staging, &dest)
                    .map_err(|e| OutputError::io(&dest, "moving into place", e))?;
            }
            Ok(())
        })();
        if result.is_err() {
            let _ = fs::remove_dir_all(&staging);
        }
        sync_folder(&dest);
        result
    }
}

/// Exchanges two existing paths atomically (Linux `renameat2` with `RENAME_EXCHANGE`, since
/// 3.15): at every instant each name holds one of the two directories. `false` where the
/// system or the file system cannot; nothing has moved then.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> bool {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let (Ok(a), Ok(b)) = (
        CString::new(a.as_os_str().as_bytes()),
        CString::new(b.as_os_str().as_bytes()),
    ) else {
        return false;
    };
    // SAFETY: both are NUL-terminated paths that outlive the call, which only reads them.
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            a.as_ptr(),
            libc::AT_FDCWD,
            b.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    r == 0
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> bool {
    false
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if let Some(staging) = self.staging.take() {
            let _ = fs::remove_dir_all(staging);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KIND: DirKind = DirKind {
        description: "a test report",
        marker: "report.json",
        format_prefix: "test-report/",
    };
    const OTHER: DirKind = DirKind {
        description: "a shadow report",
        marker: "shadow.json",
        format_prefix: "test-shadow/",
    };

    fn listing(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    fn report(dest: &Path, tag: &str) -> StagedDir {
        let s = StagedDir::create(dest, KIND).unwrap();
        s.write(
            "report.json",
            format!("{{\"format\": \"test-report/1\", \"tag\": \"{tag}\"}}").as_bytes(),
        )
        .unwrap();
        s.write("flights/a.mcap", tag.as_bytes()).unwrap();
        s
    }

    #[test]
    fn a_report_replaces_its_kind_whole_and_leaves_no_staging() {
        let t = tempfile::tempdir().unwrap();
        let dest = t.path().join("paper");
        report(&dest, "one").commit().unwrap();
        fs::write(dest.join("stray.txt"), "from the old report").unwrap();
        report(&dest, "two").commit().unwrap();
        assert_eq!(listing(&dest), ["flights", "report.json"]);
        assert_eq!(fs::read(dest.join("flights/a.mcap")).unwrap(), b"two");
        assert_eq!(listing(t.path()), ["paper"]);
    }

    #[test]
    fn an_uncommitted_report_changes_nothing() {
        let t = tempfile::tempdir().unwrap();
        let dest = t.path().join("paper");
        report(&dest, "one").commit().unwrap();
        drop(report(&dest, "two"));
        assert_eq!(fs::read(dest.join("flights/a.mcap")).unwrap(), b"one");
        assert_eq!(listing(t.path()), ["paper"]);
    }

    #[test]
    fn folders_that_are_not_reports_of_the_kind_are_refused() {
        let t = tempfile::tempdir().unwrap();
        let mine = t.path().join("mine");
        fs::create_dir(&mine).unwrap();
        fs::write(mine.join("precious.txt"), "keep").unwrap();
        let e = StagedDir::create(&mine, KIND).err().unwrap();
        assert!(matches!(e, OutputError::NotOurs { .. }), "{e}");
        assert_eq!(fs::read(mine.join("precious.txt")).unwrap(), b"keep");
        let closed = t.path().join("closed");
        report(&closed, "one").commit().unwrap();
        let e = StagedDir::create(&closed, OTHER).err().unwrap();
        assert!(matches!(e, OutputError::NotOurs { .. }), "{e}");
        let file = t.path().join("file");
        fs::write(&file, "x").unwrap();
        assert!(matches!(
            StagedDir::create(&file, KIND).err().unwrap(),
            OutputError::NotADirectory { .. }
        ));
    }

    #[test]
    fn inputs_inside_the_directory_are_refused() {
        let t = tempfile::tempdir().unwrap();
        let dest = t.path().join("r");
        report(&dest, "one").commit().unwrap();
        let model = dest.join("model.json");
        fs::write(&model, "{}").unwrap();
        let e = crate::check_output_dir(&dest, &KIND, &[&model]).unwrap_err();
        assert!(matches!(e, OutputError::InputInside { .. }), "{e}");
        assert!(crate::check_output_dir(&dest, &KIND, &[Path::new("/nonexistent")]).is_ok());
    }
}
