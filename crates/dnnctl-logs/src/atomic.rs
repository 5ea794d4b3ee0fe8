//! Atomic output: write into a temporary file in the destination's directory, then rename it
//! over the destination. A failure at any point leaves the previous file untouched and no
//! partial file behind (the temporary file is removed when dropped unpersisted).

use std::io::Write;
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

use crate::LogError;

/// A temporary file in the directory of `dest`, to be [`persist`]ed over it.
pub fn temp_beside(dest: &Path) -> Result<NamedTempFile, LogError> {
    let dir = match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = dest
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(&dir)
        .map_err(|e| LogError::io(dest, "creating a temporary file beside", e))
}

/// Syncs `tmp` and renames it to `dest`, readable by all as a normally created file would be
/// (a temporary file is created private).
pub fn persist(tmp: NamedTempFile, dest: &Path) -> Result<(), LogError> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(|e| LogError::io(dest, "setting permissions of", e))?;
    }
    tmp.as_file()
        .sync_all()
        .map_err(|e| LogError::io(dest, "syncing", e))?;
    tmp.persist(dest)
        .map_err(|e| LogError::io(dest, "renaming into place", e.error))?;
    Ok(())
}

/// Writes `bytes` to `dest` atomically.
pub fn write_atomic(dest: &Path, bytes: &[u8]) -> Result<(), LogError> {
    let mut tmp = temp_beside(dest)?;
    tmp.write_all(bytes)
        .map_err(|e| LogError::io(dest, "writing", e))?;
    persist(tmp, dest)
}
