//! The input fault matrix of `dnnctl ingest` (issue 9, "nothing lost, nothing hangs, nothing
//! corrupt passes silently"): the real binary on a small MCAP cut at every record boundary and
//! inside every record kind, with a byte flipped at a sample of offsets of every record kind,
//! on garbage, and on every kind of broken CSV. Every case is damaged, so each must either
//! exit 0 with a warning that names the file and the place (a counted loss), or fail naming
//! the file and the place; under `--strict` every case fails; nothing panics; a failed run
//! writes no output. Plus the CLI side of the defects: counted losses in the JSON summary and
//! the manifest, and message-field flags that used to be ignored.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::util::{fails, ingest, mcap_records, ok, stderr, tempdir};

const SAMPLES: &str = "100";

fn fly(dir: &Path, name: &str, seconds: u32) -> PathBuf {
    let p = dir.join(name);
    ok(crate::util::dnnctl()
        .args([
            "--quiet",
            "fly",
            "--seed",
            "3",
            "--duration",
            &seconds.to_string(),
            "-o",
        ])
        .arg(&p));
    p
}

/// What the matrix saw, for its summary line.
#[derive(Default)]
struct Tally {
    cases: usize,
    recovered: usize,
    refused: usize,
}

/// Runs one damaged file through `ingest` and `ingest --strict` and checks the invariants.
fn check(dir: &Path, tally: &mut Tally, case: &str, bytes: &[u8], ext: &str) {
    let file = dir.join(format!("case{}.{ext}", tally.cases));
    std::fs::write(&file, bytes).unwrap();
    let fname = file.file_name().unwrap().to_string_lossy().into_owned();
    tally.cases += 1;
    for strict in [false, true] {
        let out = dir.join(format!("out{}_{strict}.parquet", tally.cases));
        let mut args = vec!["--samples-per-axis", SAMPLES];
        if strict {
            args.push("--strict");
        }
        let o = ingest(&file, &out, &args);
        let err = stderr(&o);
        let ctx = format!(
            "{case} (strict: {strict}), exit {:?}:\n{err}",
            o.status.code()
        );
        assert!(!err.contains("panicked"), "{ctx}");
        let place = ["byte offset", "at byte", "line "]
            .iter()
            .any(|p| err.contains(p));
        assert!(err.contains(&fname) && place, "file and place named: {ctx}");
        if o.status.success() {
            assert!(!strict, "--strict accepts damaged input: {ctx}");
            assert!(err.contains("warning"), "a loss without a warning: {ctx}");
            assert!(out.exists());
            let m: Value =
                serde_json::from_slice(&std::fs::read(out.with_extension("json")).unwrap())
                    .unwrap();
            let warned = m["logs"][0]["warnings"].as_array().unwrap();
            assert!(!warned.is_empty(), "the manifest records the damage: {ctx}");
            tally.recovered += 1;
        } else {
            assert_eq!(o.status.code(), Some(2), "{ctx}");
            assert!(
                !out.exists() && !out.with_extension("json").exists(),
                "output written on failure: {ctx}"
            );
            if !strict {
                tally.refused += 1;
            }
        }
    }
}

fn kinds() -> [(u8, &'static str); 11] {
    [
        (0x01, "header"),
        (0x03, "schema"),
        (0x04, "channel"),
        (0x06, "chunk"),
        (0x07, "message index"),
        (0x08, "chunk index"),
        (0x0B, "statistics"),
        (0x0C, "metadata"),
        (0x0D, "metadata index"),
        (0x0E, "summary offset"),
        (0x0F, "data end"),
    ]
}

#[test]
fn mcap_fault_matrix() {
    let dir = tempdir();
    let d = dir.path();
    let good = std::fs::read(fly(d, "small.mcap", 3)).unwrap();
    let recs = mcap_records(&good);
    assert_eq!(recs.last().unwrap().1, 0x02, "ends with a footer");
    let mut t = Tally::default();
    // Truncation at every record boundary (the magic's end included), and inside the closing
    // magic.
    for &(pos, op, _) in &recs {
        check(
            d,
            &mut t,
            &format!("cut at the {op:#04x} record at {pos}"),
            &good[..pos],
            "mcap",
        );
    }
    check(
        d,
        &mut t,
        "cut before the closing magic",
        &good[..good.len() - 8],
        "mcap",
    );
    check(
        d,
        &mut t,
        "cut inside the closing magic",
        &good[..good.len() - 3],
        "mcap",
    );
    // Truncation inside each record kind, and a flipped byte at a sample of its offsets:
    // opcode, length (low and high byte), first content byte, middle, last.
    for (op, kind) in kinds().into_iter().chain([(0x02, "footer")]) {
        let Some(&(pos, _, len)) = recs.iter().rfind(|r| r.1 == op) else {
            panic!("the small log has a {kind} record");
        };
        check(
            d,
            &mut t,
            &format!("cut inside the {kind} at {}", pos + 9 + len / 2),
            &good[..pos + 9 + len / 2],
            "mcap",
        );
        check(
            d,
            &mut t,
            &format!("cut inside the {kind}'s length"),
            &good[..pos + 4],
            "mcap",
        );
        for at in [
            pos,
            pos + 1,
            pos + 8,
            pos + 9,
            pos + 9 + len / 2,
            pos + 8 + len,
        ] {
            let mut bad = good.clone();
            bad[at] ^= 0x10;
            check(
                d,
                &mut t,
                &format!("{kind} at {pos}: byte {at} flipped"),
                &bad,
                "mcap",
            );
        }
    }
    for at in [0, 5, good.len() - 1] {
        let mut bad = good.clone();
        bad[at] ^= 0x01;
        check(d, &mut t, &format!("magic byte {at} flipped"), &bad, "mcap");
    }
    // Garbage: random bytes, and random bytes after the magic (seeded, small).
    let mut x = 0x2545F4914F6CDD1Du64;
    let mut garbage = |n: usize| -> Vec<u8> {
        (0..n)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect()
    };
    let g = garbage(4000);
    check(d, &mut t, "garbage", &g, "mcap");
    let mut m = good[..8].to_vec();
    m.extend(garbage(4000));
    check(d, &mut t, "magic, then garbage", &m, "mcap");
    let mut m = good[..46].to_vec();
    m.extend(garbage(4000));
    check(d, &mut t, "header, then garbage", &m, "mcap");
    println!(
        "mcap fault matrix: {} cases, {} recovered with a counted-loss warning, {} refused",
        t.cases, t.recovered, t.refused
    );
    assert!(t.recovered > 0 && t.refused > 0);
}

#[test]
fn csv_fault_matrix() {
    let dir = tempdir();
    let d = dir.path();
    let good = std::fs::read_to_string(fly(d, "small.csv", 3)).unwrap();
    let lines: Vec<&str> = good.lines().collect();
    let with = |k: usize, line: &str| -> String {
        let mut out = String::new();
        for (i, l) in lines.iter().enumerate() {
            out.push_str(if i == k { line } else { l });
            out.push('\n');
        }
        out
    };
    let cells = |k: usize| lines[k].split(',').map(str::to_string).collect::<Vec<_>>();
    let set = |k: usize, c: usize, v: &str| {
        let mut x = cells(k);
        x[c] = v.to_string();
        x.join(",")
    };
    let short = cells(5)[..10].join(",");
    let extra = format!("{},0.5", lines[5]);
    let dup = set(6, 0, &cells(5)[0]);
    let back = set(6, 0, &cells(4)[0]);
    let non_number = set(7, 3, "1.2.3");
    let nan = set(7, 2, "NaN");
    let cut_want = format!("line {}: the last line has no line end", lines.len());
    let mut t = Tally::default();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "short row",
            with(5, &short).into_bytes(),
            "line 6: the row has 10 fields",
        ),
        (
            "extra field",
            with(5, &extra).into_bytes(),
            "line 6: the row has 45 fields, the header has 44",
        ),
        (
            "non-number",
            with(7, &non_number).into_bytes(),
            "line 8, column z_m: expected a number",
        ),
        (
            "NaN",
            with(7, &nan).into_bytes(),
            "line 8, column y_m: expected a finite number",
        ),
        (
            "duplicate time",
            with(6, &dup).into_bytes(),
            "line 7, column t_s: the time",
        ),
        (
            "decreasing time",
            with(6, &back).into_bytes(),
            "line 7, column t_s: time goes backwards",
        ),
        (
            "truncated last line",
            good.as_bytes()[..good.len() - 7].to_vec(),
            cut_want.as_str(),
        ),
        (
            "non-UTF-8",
            {
                let mut b = good.as_bytes().to_vec();
                let at = lines[0].len() + 1 + lines[1].len() + 3;
                b[at] = 0xFF;
                b
            },
            "line 3: byte 3 of the line",
        ),
        ("empty file", Vec::new(), "line 1: the file is empty"),
        (
            "header only",
            format!("{}\n", lines[0]).into_bytes(),
            "line 2: the file has a header but no rows",
        ),
    ];
    for (case, bytes, want) in cases {
        let before = t.cases;
        check(d, &mut t, case, &bytes, "csv");
        let file = d.join(format!("case{before}.csv"));
        let o = ingest(
            &file,
            &d.join("x.parquet"),
            &["--samples-per-axis", SAMPLES, "--strict"],
        );
        assert!(
            stderr(&o).contains(want),
            "{case}: expected `{want}` in\n{}",
            stderr(&o)
        );
    }
    println!(
        "csv fault matrix: {} cases, {} recovered with a counted-loss warning, {} refused",
        t.cases, t.recovered, t.refused
    );
    assert_eq!(
        t.recovered, 4,
        "the cut last line, the NaN and the repeated and decreasing times are dropouts"
    );
}

#[test]
fn a_lost_chunk_is_counted_in_the_summary_and_the_manifest() {
    let dir = tempdir();
    let d = dir.path();
    let log = fly(d, "long.mcap", 20);
    let mut bytes = std::fs::read(&log).unwrap();
    let chunks: Vec<_> = mcap_records(&bytes)
        .into_iter()
        .filter(|r| r.1 == 0x06)
        .collect();
    assert!(chunks.len() >= 4, "{chunks:?}");
    let pos = chunks[2].0;
    bytes[pos] = 0x86;
    let bad = d.join("lost_chunk.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let ds = d.join("d.parquet");
    let o = ok(crate::util::dnnctl()
        .args(["ingest", "--json", "--samples-per-axis", "500"])
        .arg(&bad)
        .arg("-o")
        .arg(&ds));
    let err = stderr(&o);
    assert!(
        err.contains(&format!("byte offset {pos}, unknown (opcode 0x86) record"))
            && err.contains("warning: lost"),
        "{err}"
    );
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    let lost = &summary["logs"][0]["lost_messages"];
    let n = lost
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum::<u64>();
    assert!(n > 1000, "about four seconds of messages: {lost}");
    let m: Value =
        serde_json::from_slice(&std::fs::read(ds.with_extension("json")).unwrap()).unwrap();
    assert_eq!(&m["logs"][0]["lost_messages"], lost);
    let ds2 = d.join("strict.parquet");
    let o = fails(
        crate::util::dnnctl()
            .arg("ingest")
            .arg(&bad)
            .arg("-o")
            .arg(&ds2)
            .arg("--strict"),
    );
    assert!(
        stderr(&o).contains(&format!("byte offset {pos}")),
        "{}",
        stderr(&o)
    );
    assert!(!ds2.exists());
}

#[test]
fn message_field_flags_are_used_or_refused_never_ignored() {
    let dir = tempdir();
    let d = dir.path();
    let log = fly(d, "f.mcap", 3);
    let csv = fly(d, "f.csv", 3);
    let ds = d.join("d.parquet");
    for (flag, file, want) in [
        ("--pose-field", &log, "no field `bogus`"),
        ("--reference-field", &log, "no field `bogus`"),
        (
            "--pose-field",
            &csv,
            "the pose field `bogus` names a message field, but this log is a CSV file",
        ),
        ("--reference-field", &csv, "the reference field `bogus`"),
    ] {
        let o = fails(
            crate::util::dnnctl()
                .arg("ingest")
                .arg(file)
                .arg("-o")
                .arg(&ds)
                .args([flag, "bogus"]),
        );
        let err = stderr(&o);
        assert!(err.contains(want), "{flag} on {}: {err}", file.display());
        let lists = if file == &csv {
            "t_s, x_m, y_m"
        } else {
            "its fields are: header, child_frame_id, pose, twist"
        };
        assert!(err.contains(lists), "{err}");
        assert!(!ds.exists());
    }
    // A field that exists is used on the topic chosen for the role.
    ok(crate::util::dnnctl()
        .arg("ingest")
        .arg(&log)
        .arg("-o")
        .arg(&ds)
        .args([
            "--pose-field",
            "pose.pose.position",
            "--samples-per-axis",
            SAMPLES,
            "--quiet",
        ]));
}
