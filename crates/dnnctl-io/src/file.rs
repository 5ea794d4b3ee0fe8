//! One file written atomically: a temporary file beside the destination, synced, then
//! renamed over it.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

use crate::check::{check_existing_file, parent_of};
use crate::{stale, OutputError};

/// A file being written; nothing appears at the destination until [`AtomicFile::commit`].
/// Dropped without a commit, the temporary file is removed and the destination untouched.
pub struct AtomicFile {
    dest: PathBuf,
    tmp: NamedTempFile,
}

impl AtomicFile {
    /// Starts writing `dest` (its folder is created if missing). Refuses a destination that
    /// is not a regular writable file (see [`crate::check_output_file`], which also checks
    /// it against the inputs and should run before any work).
    pub fn create(dest: &Path) -> Result<Self, OutputError> {
        check_existing_file(dest)?;
        let dir = parent_of(dest);
        std::fs::create_dir_all(&dir)
            .map_err(|e| OutputError::io(&dir, "creating the folder", e))?;
        stale::clean(dest);
        let tmp = tempfile::Builder::new()
            .prefix(&stale::prefix(dest))
            .suffix(stale::SUFFIX)
            .tempfile_in(&dir)
            .map_err(|e| OutputError::io(dest, "creating a temporary file beside", e))?;
        Ok(AtomicFile {
            dest: dest.to_path_buf(),
            tmp,
        })
    }

    /// The destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// The path of the temporary file (e.g. to read back what was written).
    pub fn temp_path(&self) -> &Path {
        self.tmp.path()
    }

    /// The temporary file, for writers that want a `File`.
    pub fn as_file_mut(&mut self) -> &mut File {
        self.tmp.as_file_mut()
    }

    /// Syncs the file, makes it readable by all as a normally created file would be (a
    /// temporary file is created private), and renames it over the destination, checked
    /// once more to be a regular writable file (or nothing).
    pub fn commit(self) -> Result<(), OutputError> {
        let dest = self.dest;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            self.tmp
                .as_file()
                .set_permissions(std::fs::Permissions::from_mode(0o644))
                .map_err(|e| OutputError::io(&dest, "setting the permissions of", e))?;
        }
        self.tmp
            .as_file()
            .sync_all()
            .map_err(|e| OutputError::io(&dest, "syncing", e))?;
        check_existing_file(&dest)?;
        self.tmp
            .persist(&dest)
            .map_err(|e| OutputError::io(&dest, "renaming into place", e.error))?;
        sync_folder(&dest);
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.tmp.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.tmp.flush()
    }
}

impl io::Seek for AtomicFile {
    fn seek(&mut self, pos: io::SeekFrom) -> io::Result<u64> {
        self.tmp.seek(pos)
    }
}

/// Makes a rename in `dest`'s folder durable (not every platform can sync a folder).
pub(crate) fn sync_folder(dest: &Path) {
    if let Ok(d) = File::open(parent_of(dest)) {
        let _ = d.sync_all();
    }
}

/// Writes `bytes` to `dest` atomically.
pub fn write_file(dest: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let mut f = AtomicFile::create(dest)?;
    f.write_all(bytes)
        .map_err(|e| OutputError::io(dest, "writing", e))?;
    f.commit()
}

/// Commits `files` in order, for dnnctl's own writers of a pair (a dataset and its manifest
/// copy): under an exclusive lock on the first destination's folder, so that two runs
/// writing the same pair cannot interleave their renames and leave one run's first file
/// beside the other's second. (A reader between the renames can still see a new first file
/// with an old second one: the second must be checkable against the first.) Where a folder
/// cannot be locked, the files are committed without the lock.
pub fn commit_together(files: Vec<AtomicFile>) -> Result<(), OutputError> {
    let Some(first) = files.first() else {
        return Ok(());
    };
    let folder = parent_of(&first.dest);
    let _lock = File::open(&folder).ok().filter(|f| f.lock().is_ok());
    for f in files {
        f.commit()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_appears_until_commit_and_a_drop_leaves_nothing() {
        let t = tempfile::tempdir().unwrap();
        let dest = t.path().join("m.json");
        std::fs::write(&dest, "old").unwrap();
        let mut f = AtomicFile::create(&dest).unwrap();
        f.write_all(b"new").unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"old");
        drop(f);
        assert_eq!(std::fs::read(&dest).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(t.path()).unwrap().count(), 1);
        write_file(&dest, b"new").unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"new");
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn temporaries_of_dead_processes_are_removed_by_the_next_write() {
        let t = tempfile::tempdir().unwrap();
        let dest = t.path().join("d.parquet");
        // pids above the largest the kernel allows (2^22) never run; a live one (ours) is kept
        let dead = t.path().join(".d.parquet.dnnctl-4194305.abc123.tmp");
        let dead_dir = t.path().join(".d.parquet.dnnctl-4194306.xyz.tmp");
        let live = t
            .path()
            .join(format!(".d.parquet.dnnctl-{}.keep.tmp", std::process::id()));
        let other = t.path().join(".other.dnnctl-4194305.abc.tmp");
        std::fs::write(&dead, "x").unwrap();
        std::fs::create_dir(&dead_dir).unwrap();
        std::fs::write(dead_dir.join("report.md"), "x").unwrap();
        std::fs::write(&live, "x").unwrap();
        std::fs::write(&other, "x").unwrap();
        write_file(&dest, b"new").unwrap();
        assert!(!dead.exists() && !dead_dir.exists());
        assert!(live.exists() && other.exists());
    }
}
