//! Temporaries of runs that were killed: named `.<name>.dnnctl-<pid>.<random>.tmp` beside
//! their destination, removed by the next write to it once process `<pid>` no longer runs.

use std::fs;
use std::path::{Path, PathBuf};

use crate::check::parent_of;

/// The prefix of a temporary file or staging directory of this process for `dest`.
pub(crate) fn prefix(dest: &Path) -> String {
    format!(".{}.dnnctl-{}.", file_name(dest), std::process::id())
}

pub(crate) const SUFFIX: &str = ".tmp";

fn file_name(dest: &Path) -> String {
    dest.file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned())
}

/// Whether process `pid` runs now. Only Linux (through `/proc`) can tell; elsewhere every
/// process is taken to run, so nothing is removed.
fn alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

/// The temporaries beside `dest` left by processes that no longer run.
pub(crate) fn stale_beside(dest: &Path) -> Vec<PathBuf> {
    let head = format!(".{}.dnnctl-", file_name(dest));
    let Ok(entries) = fs::read_dir(parent_of(dest)) else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let rest = name.strip_prefix(&head)?.strip_suffix(SUFFIX)?;
            let pid: u32 = rest.split('.').next()?.parse().ok()?;
            (pid != std::process::id() && !alive(pid)).then(|| e.path())
        })
        .collect()
}

/// Removes the temporaries beside `dest` of processes that no longer run (best effort: a
/// temporary that cannot be removed is left, and harms nothing).
pub(crate) fn clean(dest: &Path) {
    for path in stale_beside(dest) {
        let is_dir = fs::symlink_metadata(&path).is_ok_and(|m| m.is_dir());
        let _ = if is_dir {
            fs::remove_dir_all(&path)
        } else {
            fs::remove_file(&path)
        };
    }
}
