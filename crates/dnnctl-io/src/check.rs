//! Output paths checked before any work: what exists there, and whether it is an input.

use std::fs;
use std::io;
use std::path::{Component, Path, PathBuf};

use crate::OutputError;

/// What an existing path is, for messages; `None` for a regular file.
fn special_kind(ft: &fs::FileType) -> Option<&'static str> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_char_device() {
            return Some("character device");
        }
        if ft.is_block_device() {
            return Some("block device");
        }
        if ft.is_fifo() {
            return Some("FIFO (named pipe)");
        }
        if ft.is_socket() {
            return Some("socket");
        }
    }
    if ft.is_file() {
        None
    } else {
        Some("special file")
    }
}

/// The parent folder of `path` (`.` for a bare name).
pub(crate) fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Checks what is at `dest` now: nothing, or a regular writable file.
pub(crate) fn check_existing_file(dest: &Path) -> Result<(), OutputError> {
    let meta = match fs::symlink_metadata(dest) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(OutputError::io(dest, "inspecting", e)),
    };
    let ft = meta.file_type();
    if ft.is_symlink() {
        return Err(OutputError::Symlink {
            path: dest.to_path_buf(),
            target: fs::read_link(dest).unwrap_or_default(),
        });
    }
    if ft.is_dir() {
        return Err(OutputError::IsDirectory {
            path: dest.to_path_buf(),
        });
    }
    if let Some(kind) = special_kind(&ft) {
        return Err(OutputError::NotRegular {
            path: dest.to_path_buf(),
            kind,
        });
    }
    if meta.permissions().readonly() {
        return Err(OutputError::ReadOnly {
            path: dest.to_path_buf(),
        });
    }
    Ok(())
}

/// Whether `a` and `b` are the same existing file (same device and inode on Unix, the same
/// canonical path elsewhere). A path that does not exist is the same as nothing.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (fs::metadata(a), fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        match (fs::canonicalize(a), fs::canonicalize(b)) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        }
    }
}

/// Every file under `dir` (recursively, not following links), bounded so that a huge tree
/// costs no more than a moment.
fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    const MAX_FILES: usize = 100_000;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            if out.len() >= MAX_FILES {
                return;
            }
            match e.file_type() {
                Ok(t) if t.is_dir() => stack.push(e.path()),
                Ok(_) => out.push(e.path()),
                Err(_) => {}
            }
        }
    }
}

/// The input (a file, or a file inside an input folder) that is the same file as `dest`.
fn input_equal_to(dest: &Path, inputs: &[&Path]) -> Option<PathBuf> {
    if fs::symlink_metadata(dest).is_err() {
        return None;
    }
    for input in inputs {
        if input.is_dir() {
            let mut files = Vec::new();
            files_under(input, &mut files);
            if let Some(f) = files.into_iter().find(|f| same_file(f, dest)) {
                return Some(f);
            }
        } else if same_file(input, dest) {
            return Some(input.to_path_buf());
        }
    }
    None
}

/// Proves that `dest` can be created: its folder, or the nearest folder above it that
/// exists (the rest is created when writing), is a folder and takes a file created there.
/// The probe is an unnamed file (`O_TMPFILE` on Linux, through [`tempfile::tempfile_in`]),
/// so no name ever appears in the folder and a run killed meanwhile leaves nothing behind.
fn probe_folder(dest: &Path) -> Result<(), OutputError> {
    let mut folder = parent_of(dest);
    loop {
        match fs::metadata(&folder) {
            Ok(m) if m.is_dir() => break,
            Ok(_) => return Err(OutputError::NotADirectory { path: folder }),
            Err(e) if e.kind() == io::ErrorKind::NotFound => match folder.parent() {
                Some(p) if !p.as_os_str().is_empty() => folder = p.to_path_buf(),
                _ => folder = PathBuf::from("."),
            },
            Err(e) => return Err(OutputError::io(&folder, "inspecting the folder", e)),
        }
    }
    tempfile::tempfile_in(&folder)
        .map(drop)
        .map_err(|e| OutputError::io(&folder, "writing in the folder", e))
}

/// Longest file name of an output, bytes: the temporary file beside it is named
/// `.<name>.dnnctl-<pid>.<random>.tmp`, and file systems end names at 255 bytes, so a longer
/// name would fail only when writing, after the work.
pub const MAX_OUTPUT_NAME_BYTES: usize = 200;

/// Refuses a `dest` that names no file (`out/`, `out/.`, `..`) or whose name is too long to
/// be written.
fn check_file_name(dest: &Path) -> Result<(), OutputError> {
    let text = dest.as_os_str().to_string_lossy();
    let bad = |reason| {
        Err(OutputError::BadName {
            what: "output file",
            name: text.to_string(),
            reason,
        })
    };
    let trailing = text.ends_with(std::path::MAIN_SEPARATOR) || text.ends_with('/');
    match dest.components().next_back() {
        Some(Component::Normal(_)) if !trailing => {}
        _ => {
            return bad("does not end in a file name (a trailing `/`, `.` or `..`); give the file's path, e.g. out/model.json")
        }
    }
    if dest.file_name().map_or(0, |n| n.len()) > MAX_OUTPUT_NAME_BYTES {
        return bad("has a file name longer than 200 bytes (the temporary file beside it would not fit the file system's 255)");
    }
    Ok(())
}

/// Checks, before any work, that a file can be written at `dest` without losing anything:
/// a file name, nothing there or a regular, writable file that is none of `inputs` (files,
/// or folders whose files are compared), and a folder where it can be created.
pub fn check_output_file(dest: &Path, inputs: &[&Path]) -> Result<(), OutputError> {
    check_file_name(dest)?;
    check_existing_file(dest)?;
    if let Some(input) = input_equal_to(dest, inputs) {
        return Err(OutputError::SameAsInput {
            output: dest.to_path_buf(),
            input,
        });
    }
    probe_folder(dest)
}

/// Checks, before any work, that the directory `dest` can be written as a report of `kind`:
/// nothing there, an empty directory or one holding a report of that kind; none of `inputs`
/// inside it (the whole directory is replaced); its folder writable.
pub fn check_output_dir(
    dest: &Path,
    kind: &crate::DirKind,
    inputs: &[&Path],
) -> Result<(), OutputError> {
    crate::dir::check_replaceable(dest, kind)?;
    if fs::symlink_metadata(dest).is_ok() {
        let mut files = Vec::new();
        files_under(dest, &mut files);
        for input in inputs {
            let inside = files.iter().any(|f| same_file(f, input))
                || match (fs::canonicalize(input), fs::canonicalize(dest)) {
                    (Ok(i), Ok(d)) => i.starts_with(&d),
                    _ => false,
                };
            if inside {
                return Err(OutputError::InputInside {
                    input: input.to_path_buf(),
                    output: dest.to_path_buf(),
                });
            }
        }
    }
    probe_folder(dest)
}

/// Checks, before any work, that every input that exists is a regular file or a folder
/// (links followed): a FIFO, device or socket is refused before it is opened. A missing
/// input is left to the reader, whose message names it.
pub fn check_inputs(inputs: &[&Path]) -> Result<(), OutputError> {
    for input in inputs {
        let Ok(meta) = fs::metadata(input) else {
            continue;
        };
        if meta.is_dir() {
            continue;
        }
        if let Some(kind) = special_kind(&meta.file_type()) {
            return Err(OutputError::InputNotRegular {
                path: input.to_path_buf(),
                kind,
            });
        }
    }
    Ok(())
}

/// Checks that two outputs a command replaces whole (report directories) are apart:
/// neither is, or lies inside, the other (compared as written and, where they exist, as
/// canonical paths).
pub fn check_apart(a: &Path, b: &Path) -> Result<(), OutputError> {
    let absolute = |p: &Path| -> PathBuf {
        let mut out = match fs::canonicalize(parent_of(p)) {
            Ok(parent) => parent,
            Err(_) => std::env::current_dir()
                .unwrap_or_default()
                .join(parent_of(p)),
        };
        if let Some(name) = p.file_name() {
            out.push(name);
        }
        out
    };
    let (x, y) = (absolute(a), absolute(b));
    let inside = |inner: &Path, outer: &Path, ip: &Path, op: &Path| {
        (inner.starts_with(outer) || ip.starts_with(op)).then(|| OutputError::OutputInside {
            inner: ip.to_path_buf(),
            outer: op.to_path_buf(),
        })
    };
    match inside(&x, &y, a, b).or_else(|| inside(&y, &x, b, a)) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Checks, before any work, a file a command writes beside the output it was given (a
/// sibling the user did not name: the dataset's manifest, `identify`'s report files, the log
/// of a flight that did not finish). Nothing there, `force`, or a file whose first 64 KiB
/// hold one of `marks` (what dnnctl writes in that kind of file) may be replaced; anything
/// else is refused, naming `expected` (e.g. "a dnnctl dataset manifest"). The checks of
/// [`check_output_file`] apply too.
pub fn check_sibling(
    dest: &Path,
    inputs: &[&Path],
    marks: &[&[u8]],
    expected: &str,
    force: bool,
) -> Result<(), OutputError> {
    check_output_file(dest, inputs)?;
    if force || fs::symlink_metadata(dest).is_err() {
        return Ok(());
    }
    let mut head = Vec::new();
    let read = fs::File::open(dest).and_then(|f| {
        use std::io::Read;
        f.take(64 * 1024).read_to_end(&mut head)
    });
    read.map_err(|e| OutputError::io(dest, "reading", e))?;
    let ours = marks
        .iter()
        .any(|m| !m.is_empty() && head.windows(m.len()).any(|w| w == *m));
    if ours {
        Ok(())
    } else {
        Err(OutputError::NotOurFile {
            path: dest.to_path_buf(),
            expected: expected.to_string(),
        })
    }
}

/// Longest report name, bytes (its staging directory adds a prefix and suffix, and a file
/// system's names end at 255 bytes).
pub const MAX_NAME_BYTES: usize = 200;

/// Checks that `name` is one plain path component (not empty, `.`, `..`, absolute, with a
/// separator or a leading dot; letters, digits, `-`, `_` and `.` only), as a report name
/// under a reports folder must be. `what` names it in the
/// message (e.g. "--name").
pub fn check_name(name: &str, what: &'static str) -> Result<(), OutputError> {
    let bad = |reason| {
        Err(OutputError::BadName {
            what,
            name: name.to_string(),
            reason,
        })
    };
    if name.is_empty() {
        return bad("is empty; expected a plain name such as `paper`");
    }
    if name.contains('/') || name.contains('\\') {
        return bad("contains a path separator; expected one plain name such as `paper`");
    }
    if name.contains('\0') {
        return bad("contains a NUL byte");
    }
    if name.len() > MAX_NAME_BYTES {
        return bad("is longer than 200 bytes (a file system's names end at 255, and the staging directory needs the rest)");
    }
    let mut components = Path::new(name).components();
    match (components.next(), components.next()) {
        (Some(Component::Normal(_)), None) => {}
        _ => {
            return bad("is not a plain name (`.` and `..` are not); expected one such as `paper`")
        }
    }
    if name.starts_with('.') {
        return bad("starts with a dot; such names are dnnctl's hidden temporary files");
    }
    if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
    {
        return bad("may use only letters, digits, '-', '_' and '.'");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_one_plain_component() {
        for good in ["paper", "paper-300s", "x.y", "run_2"] {
            assert!(check_name(good, "--name").is_ok(), "{good}");
        }
        for bad in [
            "", ".", "..", "../x", "/abs", "a/b", "a\\b", ".hidden", "x\0y", "a b", "ü",
        ] {
            let e = check_name(bad, "--name").unwrap_err().to_string();
            assert!(e.starts_with("--name"), "{bad}: {e}");
        }
    }

    #[test]
    fn an_input_is_never_an_output() {
        let t = tempfile::tempdir().unwrap();
        let input = t.path().join("in.csv");
        fs::write(&input, "x").unwrap();
        let alias = t.path().join("sub/../in.csv");
        fs::create_dir(t.path().join("sub")).unwrap();
        let e = check_output_file(&alias, &[&input]).unwrap_err();
        assert!(matches!(e, OutputError::SameAsInput { .. }), "{e}");
        // a file inside an input folder
        let e = check_output_file(&input, &[t.path()]).unwrap_err();
        assert!(matches!(e, OutputError::SameAsInput { .. }), "{e}");
        // a hard link
        let link = t.path().join("hard.csv");
        fs::hard_link(&input, &link).unwrap();
        assert!(check_output_file(&link, &[&input]).is_err());
        assert!(check_output_file(&t.path().join("new.parquet"), &[&input]).is_ok());
    }

    #[cfg(unix)]
    #[test]
    fn special_files_links_and_read_only_files_are_refused() {
        use std::os::unix::fs::PermissionsExt;
        let t = tempfile::tempdir().unwrap();
        let e = check_output_file(Path::new("/dev/null"), &[]).unwrap_err();
        assert!(
            matches!(
                e,
                OutputError::NotRegular {
                    kind: "character device",
                    ..
                }
            ),
            "{e}"
        );
        let target = t.path().join("target");
        fs::write(&target, "keep").unwrap();
        let link = t.path().join("link");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = check_output_file(&link, &[]).unwrap_err();
        assert!(matches!(e, OutputError::Symlink { .. }), "{e}");
        let e = check_output_file(t.path(), &[]).unwrap_err();
        assert!(matches!(e, OutputError::IsDirectory { .. }), "{e}");
        fs::set_permissions(&target, fs::Permissions::from_mode(0o444)).unwrap();
        let e = check_output_file(&target, &[]).unwrap_err();
        assert!(matches!(e, OutputError::ReadOnly { .. }), "{e}");
        assert_eq!(fs::read(&target).unwrap(), b"keep");
    }

    #[test]
    fn the_probe_leaves_no_name_in_the_folder() {
        let t = tempfile::tempdir().unwrap();
        let kept = t.path().join("notes.txt");
        fs::write(&kept, "mine").unwrap();
        check_output_file(&t.path().join("out.json"), &[]).unwrap();
        let names: Vec<_> = fs::read_dir(t.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("notes.txt")]);
    }
}
