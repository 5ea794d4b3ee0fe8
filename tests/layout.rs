//! Every test file is built. The root crate and each library crate with tests build their
//! `tests/*.rs` as modules of one test binary (`tests/tests.rs`; the root's interop tests
//! `tests/interop/main.rs`), with `autotests = false`: one binary per crate links once where
//! a binary per file linked once per file (docs/benchmarks.md). A file without its
//! `mod name;` line in that root file would be silently left out; this test names it.

use std::path::{Path, PathBuf};

use crate::util::{repo_root, tempdir};

/// The `*.rs` files of `dir` (other than `root`) that `dir/root` does not declare with a
/// `mod name;` line.
fn undeclared(dir: &Path, root: &str) -> Vec<PathBuf> {
    let text = std::fs::read_to_string(dir.join(root))
        .unwrap_or_else(|e| panic!("{}: {e}", dir.join(root).display()));
    let declared: Vec<&str> = text
        .lines()
        .filter_map(|l| l.trim().strip_prefix("mod ")?.strip_suffix(';'))
        .collect();
    let mut missing: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|path| {
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
            let stem = name.strip_suffix(".rs");
            stem.is_some_and(|stem| name != root && !declared.contains(&stem))
        })
        .collect();
    missing.sort();
    missing
}

/// The test directories and their root files: the root crate's two, and each crate's
/// `tests/` that has a `tests.rs`.
fn test_roots(repo: &Path) -> Vec<(PathBuf, &'static str)> {
    let mut roots = vec![
        (repo.join("tests"), "tests.rs"),
        (repo.join("tests/interop"), "main.rs"),
    ];
    for entry in std::fs::read_dir(repo.join("crates")).unwrap() {
        let tests = entry.unwrap().path().join("tests");
        if tests.join("tests.rs").is_file() {
            roots.push((tests, "tests.rs"));
        }
    }
    roots
}

#[test]
fn every_test_file_is_a_module_of_its_crates_test_binary() {
    let roots = test_roots(&repo_root());
    // The root crate's two and the nine library crates with tests today.
    assert!(roots.len() >= 11, "{roots:?}");
    let missing: Vec<PathBuf> = roots
        .iter()
        .flat_map(|(dir, root)| undeclared(dir, root))
        .collect();
    assert!(
        missing.is_empty(),
        "test files that no test binary builds (add `mod <name>;` to the tests.rs or main.rs \
         beside them): {missing:?}"
    );
}

#[test]
fn a_file_without_its_mod_line_is_named() {
    let dir = tempdir();
    let write = |name: &str, text: &str| std::fs::write(dir.path().join(name), text).unwrap();
    write(
        "tests.rs",
        "//! root\n\nmod a;\n#[cfg(feature = \"interop\")]\nmod c;\n",
    );
    write("a.rs", "");
    write("b.rs", "");
    write("c.rs", "");
    write("notes.md", "");
    assert_eq!(
        undeclared(dir.path(), "tests.rs"),
        vec![dir.path().join("b.rs")]
    );
}
