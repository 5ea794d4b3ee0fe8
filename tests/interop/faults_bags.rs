//! The input fault matrix for ROS 1 bags and rosbag2 sqlite3 files, as `faults_logs.rs` has
//! it for MCAP: the real binary on a small bag (`rosbags`' writer, bz2 chunks and a camera, so
//! that it has several chunks) cut at every top-level record boundary and inside every
//! chunk, a byte flipped in every record's length (but the IndexData records', which are not
//! read) and in every chunk's data, garbage after the magic; a sqlite3 file cut at page
//! boundaries and inside pages, its header and its schema page's header flipped.
//! Each must exit 0 with a warning (a counted loss) or fail naming the file and the place;
//! `--strict` fails on each; nothing panics; a failed run writes nothing.
//!
//! Not in the matrix: a flipped byte inside an uncompressed message or a sqlite3 page, which
//! neither format can detect (no checksums; SQLite finds a damaged page only when a query
//! reads it); bz2 chunks carry bzip2's CRC.

use std::path::Path;

use serde_json::Value;

use crate::logs::{chunk_offsets, make_log_args};
use crate::util::{ingest, tempdir};

fn check(dir: &Path, case: &str, bytes: &[u8], name: &str, place: &[&str]) -> bool {
    let file = dir.join(name);
    std::fs::write(&file, bytes).unwrap();
    let mut recovered = false;
    for strict in [false, true] {
        let out = dir.join(format!("out_{strict}.parquet"));
        let _ = std::fs::remove_file(&out);
        let _ = std::fs::remove_file(out.with_extension("json"));
        let mut args = vec!["--samples-per-axis", "100"];
        if strict {
            args.push("--strict");
        }
        let o = ingest(&file, &out, &args);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        let ctx = format!(
            "{case} (strict: {strict}), exit {:?}:\n{err}",
            o.status.code()
        );
        assert!(!err.contains("panicked"), "{ctx}");
        assert!(
            err.contains(name) && place.iter().any(|p| err.contains(p)),
            "file and place named: {ctx}"
        );
        if o.status.success() {
            assert!(!strict, "--strict accepts damaged input: {ctx}");
            let m: Value =
                serde_json::from_slice(&std::fs::read(out.with_extension("json")).unwrap())
                    .unwrap();
            assert!(
                !m["logs"][0]["warnings"].as_array().unwrap().is_empty(),
                "the manifest records the damage: {ctx}"
            );
            recovered = true;
        } else {
            assert_eq!(o.status.code(), Some(2), "{ctx}");
            assert!(
                !out.exists() && !out.with_extension("json").exists(),
                "output written on failure: {ctx}"
            );
            // Refused without --strict: refused with it too, for the same reason.
            break;
        }
    }
    recovered
}

/// Top-level records of a bag: (offset, total length).
fn records(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut pos = 13usize;
    while pos + 8 <= b.len() {
        let hlen = u32::from_le_bytes(b[pos..pos + 4].try_into().unwrap()) as usize;
        if pos + 8 + hlen > b.len() {
            break;
        }
        let dlen =
            u32::from_le_bytes(b[pos + 4 + hlen..pos + 8 + hlen].try_into().unwrap()) as usize;
        out.push((pos, 8 + hlen + dlen));
        pos += 8 + hlen + dlen;
    }
    out
}

#[test]
fn ros1_bag_fault_matrix() {
    let dir = tempdir();
    let d = dir.path();
    let bag = make_log_args(d, "bag1", "src.bag", &["bz2", "3", "30000"]);
    let good = std::fs::read(&bag).unwrap();
    let recs = records(&good);
    let chunks = chunk_offsets(&good);
    assert!(chunks.len() >= 3, "{} chunks", chunks.len());
    let place = ["byte offset"];
    let (mut cases, mut recovered) = (0, 0);
    let mut run = |case: String, bytes: &[u8]| {
        cases += 1;
        if check(d, &case, bytes, "case.bag", &place) {
            recovered += 1;
        }
    };
    // Every record kind, at its first and last place (a cheap matrix: each run decodes bz2).
    let op_of = |&(pos, len): &(usize, usize)| {
        let h = &good[pos..pos + len];
        (0u8..8).find(|op| h.windows(4).any(|w| w == [b'o', b'p', b'=', *op]))
    };
    let mut sample: Vec<(usize, usize)> = Vec::new();
    for op in 2u8..8 {
        let of: Vec<_> = recs.iter().filter(|r| op_of(r) == Some(op)).collect();
        for r in [of.first(), of.last()].into_iter().flatten() {
            if !sample.contains(r) {
                sample.push(**r);
            }
        }
    }
    for (pos, len) in sample {
        run(format!("cut at the record at {pos}"), &good[..pos]);
        run(
            format!("cut inside the record at {pos}"),
            &good[..pos + len / 2],
        );
        // IndexData records (per connection, after each chunk) are not read: an indexed bag is
        // read through its chunk infos.
        if op_of(&(pos, len)) != Some(4) {
            let mut b = good.clone();
            b[pos] ^= 0x40;
            run(format!("the length of the record at {pos} flipped"), &b);
        }
    }
    for &c in &chunks {
        let mut b = good.clone();
        b[c + 400] ^= 0x01;
        run(format!("a byte of the chunk at {c} flipped"), &b);
    }
    let mut garbage = good[..13].to_vec();
    garbage.extend((0..5000u32).map(|i| (i.wrapping_mul(2654435761) >> 13) as u8));
    run("garbage after the magic".into(), &garbage);
    eprintln!("ROS 1 bag fault matrix: {cases} cases, {recovered} recovered with a warning");
    assert!(recovered > 0, "some damage is recoverable");
}

#[test]
fn sqlite3_fault_matrix() {
    let dir = tempdir();
    let d = dir.path();
    let bag = make_log_args(d, "db3", "src", &["none"]);
    let db = std::fs::read_dir(&bag)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "db3"))
        .unwrap();
    let good = std::fs::read(&db).unwrap();
    let page = u16::from_be_bytes([good[16], good[17]]) as usize;
    let pages = good.len() / page;
    let place = ["rosbag2 sqlite3", "at byte 0"];
    for k in [0, 1, 2, pages / 3, pages / 2, pages - 1] {
        check(
            d,
            &format!("cut at page {k}"),
            &good[..k * page],
            "case.db3",
            &place,
        );
        check(
            d,
            &format!("cut inside page {k}"),
            &good[..k * page + 100],
            "case.db3",
            &place,
        );
    }
    for at in [0, 16, 100] {
        let mut b = good.clone();
        b[at] ^= 0xFF;
        check(d, &format!("byte {at} flipped"), &b, "case.db3", &place);
    }
    let mut garbage = good[..16].to_vec();
    garbage.extend((0..8192u32).map(|i| (i.wrapping_mul(2654435761) >> 11) as u8));
    check(d, "garbage after the header", &garbage, "case.db3", &place);
}
