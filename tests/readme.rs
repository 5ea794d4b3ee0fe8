//! The README runs as written: every command of its `sh` blocks (but the first block, the two
//! commands, which build and test the repository itself) is run in a fresh temporary
//! directory, in order, with the built binary in place of `target/release/dnnctl` (`$B`);
//! `cargo build` is skipped. Each must exit 0, and every relative path it names (inputs and
//! outputs) must exist after it. The quick start must be there, must write its report under
//! its own name, must not write `reports/paper/` (the committed report), its online DNN must
//! beat the PID and DNN0 on all three test trajectories, and the README must quote its MAE.
//! The README stays a newcomer's page: under 12 KB, with one example of every subcommand
//! (what leaves it goes to docs/, issue 19).

use std::collections::BTreeMap;
use std::path::Path;

use crate::util::{dnnctl, ok, repo_root, sh_blocks, shell_words, tempdir};

/// The README's ceiling, bytes (issue 19: "README back to a newcomer's page under 12 KB").
const README_MAX_BYTES: usize = 12 * 1024;

/// The subcommands the README shows one example of each.
const SUBCOMMANDS: [&str; 7] = [
    "fly",
    "ingest",
    "pretrain",
    "evaluate",
    "identify",
    "seeds",
    "reproduce",
];

/// Expands `$VAR` words from the block's assignments.
fn expand(word: &str, vars: &BTreeMap<String, String>) -> String {
    match word.strip_prefix('$') {
        Some(name) => vars
            .get(name)
            .unwrap_or_else(|| panic!("README uses ${name} before assigning it"))
            .clone(),
        None => {
            assert!(
                !word.contains('$'),
                "README word `{word}`: only whole-word $VAR is run"
            );
            word.to_string()
        }
    }
}

/// Runs one block's commands in `dir`; returns the subcommand of each dnnctl command run.
fn run_block(
    section: &str,
    block: &str,
    dir: &Path,
    vars: &mut BTreeMap<String, String>,
) -> Vec<String> {
    let mut ran = Vec::new();
    for line in block.lines() {
        let words = shell_words(line);
        if words.is_empty() {
            continue;
        }
        if words[0] == "cargo" && words.get(1).map(String::as_str) == Some("build") {
            continue;
        }
        if words.len() == 1 && words[0].contains('=') && !words[0].starts_with('-') {
            let (k, v) = words[0].split_once('=').unwrap_or_default();
            vars.insert(k.to_string(), v.to_string());
            continue;
        }
        let words: Vec<String> = words.iter().map(|w| expand(w, vars)).collect();
        assert!(
            words[0] == "target/release/dnnctl" || words[0] == "dnnctl",
            "README section {section:?}: `{line}` is not a dnnctl command; the README test runs only those"
        );
        let args = &words[1..];
        eprintln!("README [{section}] dnnctl {}", args.join(" "));
        ok(dnnctl().current_dir(dir).args(args));
        for path in args
            .iter()
            .filter(|a| a.contains('/') && !a.starts_with(['-', '/']))
        {
            assert!(
                dir.join(path).exists(),
                "README section {section:?}: after `{line}`, {path} does not exist"
            );
        }
        if args.first().map(String::as_str) == Some("evaluate") {
            let value = |flag: &str| {
                args.iter()
                    .position(|a| a == flag)
                    .and_then(|i| args.get(i + 1))
                    .cloned()
            };
            let report = Path::new(&value("--reports").unwrap_or_else(|| "reports".into()))
                .join(value("--name").unwrap_or_else(|| "evaluate".into()))
                .join(if args.iter().any(|a| a == "--open-loop") {
                    "shadow.md"
                } else {
                    "report.md"
                });
            assert!(
                dir.join(&report).exists(),
                "README section {section:?}: `{line}` wrote no {}",
                report.display()
            );
        }
        ran.push(
            args.iter()
                .find(|a| !a.starts_with('-'))
                .cloned()
                .unwrap_or_default(),
        );
    }
    ran
}

#[test]
fn the_readme_is_a_newcomers_page() {
    let readme = std::fs::read(repo_root().join("README.md")).expect("README.md");
    assert!(
        readme.len() < README_MAX_BYTES,
        "README.md is {} bytes, over {README_MAX_BYTES}: move the detail into docs/",
        readme.len()
    );
}

#[test]
fn every_readme_command_runs_as_written() {
    let readme = std::fs::read_to_string(repo_root().join("README.md")).expect("README.md");
    let blocks = sh_blocks(&readme);
    assert!(
        blocks.iter().any(|(s, _)| s == "Quick start"),
        "README has no ```sh block under `## Quick start`"
    );
    let dir = tempdir();
    let mut vars = BTreeMap::new();
    let mut quick_start = 0;
    let mut shown = Vec::new();
    for (i, (section, block)) in blocks.iter().enumerate() {
        if i == 0 {
            // The two commands: `cargo run --release -- reproduce` and `bash scripts/test.sh`
            // (which runs this test).
            assert!(
                block.contains("cargo run --release -- reproduce")
                    && block.contains("bash scripts/test.sh"),
                "the README's first block is no longer the two commands"
            );
            continue;
        }
        let ran = run_block(section, block, dir.path(), &mut vars);
        if section == "Quick start" {
            quick_start += ran.len();
            assert!(
                !dir.path().join("reports/paper").exists(),
                "the quick start writes reports/paper/, over the committed report"
            );
        }
        shown.extend(ran);
    }
    for sub in SUBCOMMANDS {
        assert!(
            shown.iter().any(|s| s == sub),
            "the README runs no example of `dnnctl {sub}`"
        );
    }
    assert!(
        quick_start >= 5,
        "the quick start ran {quick_start} dnnctl commands (fly, fly, ingest, pretrain, evaluate expected)"
    );
    for f in [
        "data/logs/circle_xy.mcap",
        "data/dataset.parquet",
        "data/dataset.json",
        "models/dnn0.json",
        "reports/quickstart/report.md",
    ] {
        assert!(dir.path().join(f).exists(), "the quick start left no {f}");
    }
    // The quick start's learner wins too (issue 13), and the README quotes what it measures.
    let mae = crate::reproduce::headline(&dir.path().join("reports/quickstart/report.json"), false);
    let dnn = |t: &str| mae[&(t.to_string(), "DNN".to_string())];
    let quoted = format!(
        "{:.3} / {:.3} / {:.3}",
        dnn("slow circle"),
        dnn("fast circle"),
        dnn("square")
    );
    assert!(
        readme.contains(&quoted),
        "the README's quick start paragraph does not give the online DNN's MAE it measures ({quoted} m)"
    );
}
