//! Issue 20's flag conflicts and messages, end to end (items 10 and 11): options that the
//! command would ignore are refused by name (clap's conflicts, or the check of the options
//! before any work), values that make no flight are refused (underground, NaN sizes), and the
//! messages print no more than 200 bytes of the input, no control character, no number with
//! more than 6 significant digits, and say which file and why.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use crate::util::*;

/// Runs `dnnctl ARGS` with the watchdog and checks it was refused (exit 2, quickly, no panic)
/// with every `expected` text in its message. Returns the message.
fn refused_args(args: &[&str], expected: &[&str]) -> String {
    let mut cmd = dnnctl();
    cmd.args(args);
    refused_cmd(&mut cmd, expected)
}

fn refused_cmd(cmd: &mut Command, expected: &[&str]) -> String {
    crate::faults_paths::refused_within(cmd, expected)
}

/// A 30 s flight log, made once per run.
fn log() -> PathBuf {
    static LOG: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    LOG.get_or_init(|| {
        let dir = tempdir();
        let log = dir.path().join("a.mcap");
        fly_to(&log, &[]);
        (dir, log)
    })
    .1
    .clone()
}

#[test]
fn fly_refuses_options_it_would_ignore() {
    let t = tempdir();
    let out = t.path().join("out");
    let o = out.to_str().unwrap();
    for (extra, needle) in [
        (&["--trajectory", "circle"][..], "--trajectory"),
        (&["--duration", "10"][..], "--duration"),
        (&["--radius", "2"][..], "--radius"),
        (&["--plane", "xz"][..], "--plane"),
    ] {
        let mut args = vec!["fly", "--training-set", "-o", o];
        args.extend(extra);
        refused_args(&args, &["cannot be used with", needle]);
    }
    refused_args(
        &["fly", "--extra-eights", "2", "-o", o],
        &["--extra-eights", "--training-set"],
    );
    refused_args(
        &["fly", "--training-set", "--extra-eights", "2,2", "-o", o],
        &["--extra-eights", "the speed 2 is given twice"],
    );
    assert!(!out.exists());
}

#[test]
fn fly_refuses_a_path_underground_and_unused_nan_sizes() {
    let t = tempdir();
    let o = t.path().join("f.mcap");
    let o = o.to_str().unwrap();
    refused_args(
        &["fly", "--centre", "0,0,-1000", "-o", o],
        &["--centre", "above the ground", "z = -1000 m"],
    );
    refused_args(
        &[
            "fly", "--plane", "xz", "--radius", "3", "--centre", "0,0,2", "-o", o,
        ],
        &["--centre", "above the ground", "z = -1 m"],
    );
    refused_args(
        &[
            "fly",
            "--trajectory",
            "hover",
            "--centre",
            "0,0,-0.5",
            "-o",
            o,
        ],
        &["--centre", "above the ground"],
    );
    for (flag, value) in [("--size", "NaN"), ("--side", "NaN"), ("--radius", "inf")] {
        refused_args(
            &["fly", "--trajectory", "square", flag, value, "-o", o],
            &[flag],
        );
    }
    refused_args(
        &["fly", "--trajectory", "circle", "--size", "NaN", "-o", o],
        &["--size NaN"],
    );
    assert!(!Path::new(o).exists());
}

#[test]
fn evaluate_and_pretrain_refuse_options_of_what_they_do_not_run() {
    let t = tempdir();
    let log = log();
    let l = log.to_str().unwrap();
    let r = t.path().to_str().unwrap();
    for (flag, value) in [
        ("--wind", "1,0,0"),
        ("--duration", "10"),
        ("--vehicle", "v.toml"),
        ("--repetitions", "2"),
        ("--trajectory", "square"),
        ("--mass-factor", "1.2"),
        ("--scenario", "wind-3"),
        ("--tune-cache", "tuned"),
    ] {
        refused_args(
            &[
                "evaluate",
                "--log",
                l,
                "--open-loop",
                "--reports",
                r,
                flag,
                value,
            ],
            &["cannot be used with", flag],
        );
    }
    refused_args(
        &[
            "evaluate",
            "--reports",
            r,
            "--update",
            "gradient",
            "--window",
            "5",
        ],
        &["--window 5", "--update quasi-newton"],
    );
    refused_args(
        &["evaluate", "--reports", r, "--window", "5"],
        &["--window 5", "--update quasi-newton"],
    );
    refused_args(
        &[
            "evaluate",
            "--reports",
            r,
            "--update",
            "quasi-newton",
            "--gradient-steps",
            "3",
        ],
        &["--gradient-steps 3", "--update gradient"],
    );
    refused_args(
        &["seeds", "--models", l, "--reports", r, "--window", "5"],
        &["--window 5"],
    );
    for bounding in [&[][..], &["--bounding", "projection"]] {
        let mut args = vec!["evaluate", "--reports", r, "--dead-zone", "1"];
        args.extend(bounding);
        refused_args(&args, &["--dead-zone 1", "--bounding dead-zone"]);
    }
    let model = t.path().join("m.json");
    refused_args(
        &[
            "pretrain",
            "--dataset",
            l,
            "-o",
            model.to_str().unwrap(),
            "--optimizer",
            "bfgs",
            "--lbfgs-memory",
            "5",
        ],
        &["--lbfgs-memory 5", "--optimizer lbfgs"],
    );
    assert!(!model.exists());
    assert_eq!(fs::read_dir(t.path()).unwrap().count(), 0);
}

#[test]
fn flight_modes_are_refused_when_no_input_is_a_ulog() {
    let t = tempdir();
    let log = log();
    let ds = t.path().join("ds.parquet");
    refused_cmd(
        dnnctl()
            .args(["ingest", "--flight-modes", "POSCTL"])
            .arg(&log)
            .arg("-o")
            .arg(&ds),
        &["--flight-modes", "none of the inputs is a ULog", "a.mcap"],
    );
    refused_cmd(
        dnnctl()
            .args(["identify", "--flight-modes", "POSCTL"])
            .arg(&log)
            .arg("-o")
            .arg(t.path().join("v.toml")),
        &["--flight-modes", "none of the inputs is a ULog"],
    );
    assert!(!ds.exists());
}

/// Whether `text` has a run of more than `n` digits.
fn digit_run_longer_than(text: &str, n: usize) -> bool {
    let mut run = 0;
    for c in text.chars() {
        run = if c.is_ascii_digit() { run + 1 } else { 0 };
        if run > n {
            return true;
        }
    }
    false
}

#[test]
fn messages_quote_little_input_and_print_short_numbers() {
    let t = tempdir();
    let d = t.path();
    // a CSV of NUL bytes
    let mut bytes = b"t_s,x_m,y_m\n1,".to_vec();
    bytes.extend(std::iter::repeat_n(0u8, 5000));
    bytes.extend(b",3\n");
    let nul = d.join("nul.csv");
    fs::write(&nul, &bytes).unwrap();
    let err = refused_cmd(
        dnnctl()
            .args(["--quiet", "ingest"])
            .arg(&nul)
            .arg("-o")
            .arg(d.join("ds.parquet")),
        &["nul.csv"],
    );
    assert!(!err.contains('\0'), "NUL bytes printed");
    assert!(err.len() < 1000, "{} bytes of message:\n{err}", err.len());
    // a cell of 5,000 letters: at most 200 bytes of it
    let long = write_file(
        d,
        "long.csv",
        &format!("t_s,x_m,y_m\n1,{},3\n", "a".repeat(5000)),
    );
    let err = refused_cmd(
        dnnctl()
            .args(["--quiet", "ingest"])
            .arg(&long)
            .arg("-o")
            .arg(d.join("ds.parquet")),
        &["long.csv", "(4800 bytes more)"],
    );
    assert!(err.len() < 1000, "{} bytes of message:\n{err}", err.len());

    // a truncated MCAP with no complete message: not "without --strict ... are used"
    let log = log();
    let cut = d.join("cut.mcap");
    fs::write(&cut, &fs::read(&log).unwrap()[..100]).unwrap();
    let err = refused_cmd(
        dnnctl()
            .args(["--quiet", "ingest"])
            .arg(&cut)
            .arg("-o")
            .arg(d.join("ds.parquet")),
        &["cut.mcap", "truncated"],
    );
    assert!(
        !err.contains("without --strict the complete messages are used"),
        "{err}"
    );

    // numbers of 300 digits
    for args in [
        &["fly", "--radius", "1e300", "-o", "x.mcap"][..],
        &["fly", "--hover", "1e300", "-o", "x.mcap"][..],
        &["fly", "--speed", "1e300", "-o", "x.mcap"][..],
        &["evaluate", "--duration", "1e300"][..],
    ] {
        let mut cmd = dnnctl();
        cmd.current_dir(d).args(args);
        let err = refused_cmd(&mut cmd, &[]);
        assert!(!digit_run_longer_than(&err, 20), "{args:?}: {err}");
    }

    // seeds' --hover is --hover's fault, not --duration's
    let err = refused_args(
        &["seeds", "--models", log.to_str().unwrap(), "--hover", "NaN"],
        &["--hover NaN"],
    );
    assert!(!err.contains("--duration"), "{err}");

    // not enough samples: which log, and why
    let err = refused_cmd(
        dnnctl()
            .args(["--quiet", "ingest", "--samples-per-axis", "100000000"])
            .arg(&log)
            .arg("-o")
            .arg(d.join("ds.parquet")),
        &["not enough samples", "a.mcap:", "control steps"],
    );
    assert!(err.contains("--samples-per-axis"), "{err}");
}
