//! The one error type of output paths and writes.

use std::fmt;
use std::io;
use std::path::PathBuf;

/// Why an output cannot be written (or was refused before any work).
#[derive(Debug)]
pub enum OutputError {
    /// An operating-system call failed.
    Io {
        path: PathBuf,
        action: &'static str,
        source: io::Error,
    },
    /// A file was expected, the path is a directory.
    IsDirectory { path: PathBuf },
    /// A directory was expected, the path is something else.
    NotADirectory { path: PathBuf },
    /// The path is a device, FIFO or socket: renaming over it would replace it.
    NotRegular { path: PathBuf, kind: &'static str },
    /// The path is a symbolic link: renaming over it would replace the link, not its target.
    Symlink { path: PathBuf, target: PathBuf },
    /// The existing file is read-only: the user protected it.
    ReadOnly { path: PathBuf },
    /// The output is one of the inputs (or the same file under another name).
    SameAsInput { output: PathBuf, input: PathBuf },
    /// An input lies inside a directory the output would replace.
    InputInside { input: PathBuf, output: PathBuf },
    /// An existing directory that is not a report of the expected kind.
    NotOurs { path: PathBuf, expected: String },
    /// An input that is not a regular file or a folder (a FIFO would block the read forever,
    /// a device would be read without end).
    InputNotRegular { path: PathBuf, kind: &'static str },
    /// One output lies inside (or is) another that is replaced whole.
    OutputInside { inner: PathBuf, outer: PathBuf },
    /// An existing file beside the output that this command would replace but did not
    /// write (not recognisably dnnctl's output of the same kind): refused without `--force`.
    NotOurFile { path: PathBuf, expected: String },
    /// A name that must be one path component is not.
    BadName {
        what: &'static str,
        name: String,
        reason: &'static str,
    },
}

impl OutputError {
    /// An I/O error on `path` while doing `action` (e.g. "writing").
    pub fn io(path: &std::path::Path, action: &'static str, source: io::Error) -> Self {
        OutputError::Io {
            path: path.to_path_buf(),
            action,
            source,
        }
    }
}

impl fmt::Display for OutputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OutputError::Io {
                path,
                action,
                source,
            } => write!(f, "{}: {action}: {source}", path.display()),
            OutputError::IsDirectory { path } => write!(
                f,
                "{}: is a directory; expected the path of a file to write",
                path.display()
            ),
            OutputError::NotADirectory { path } => write!(
                f,
                "{}: exists and is not a directory; expected a directory (or nothing) there",
                path.display()
            ),
            OutputError::NotRegular { path, kind } => write!(
                f,
                "{}: is a {kind}; dnnctl writes only regular files and will not replace it",
                path.display()
            ),
            OutputError::Symlink { path, target } => write!(
                f,
                "{}: is a symbolic link (to {}); outputs are renamed into place, which would \
                 replace the link: give the target's path instead",
                path.display(),
                target.display()
            ),
            OutputError::ReadOnly { path } => write!(
                f,
                "{}: exists and is read-only; dnnctl will not replace a protected file",
                path.display()
            ),
            OutputError::SameAsInput { output, input } => write!(
                f,
                "{}: is the same file as the input {}; writing it would destroy the input",
                output.display(),
                input.display()
            ),
            OutputError::InputInside { input, output } => write!(
                f,
                "{}: the input {} is inside it, and writing the output replaces the whole directory",
                output.display(),
                input.display()
            ),
            OutputError::NotOurs { path, expected } => write!(
                f,
                "{}: exists and is not {expected}; dnnctl replaces only an empty directory or \
                 one it wrote itself (choose another name, or move it away)",
                path.display()
            ),
            OutputError::InputNotRegular { path, kind } => write!(
                f,
                "{}: is a {kind}, not a regular file; dnnctl reads only regular files and \
                 folders (reading it could block forever or never end)",
                path.display()
            ),
            OutputError::OutputInside { inner, outer } => write!(
                f,
                "{}: is inside {}, which this command also writes (and replaces whole); \
                 give two separate places",
                inner.display(),
                outer.display()
            ),
            OutputError::NotOurFile { path, expected } => write!(
                f,
                "{}: exists and is not {expected}; this command would replace it beside its \
                 output: move it away, choose another output name, or pass --force",
                path.display()
            ),
            OutputError::BadName { what, name, reason } => {
                write!(f, "{what} {name:?}: {reason}")
            }
        }
    }
}

impl std::error::Error for OutputError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            OutputError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}
