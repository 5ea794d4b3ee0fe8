//! `dnnctl ingest` on damaged copies of its own logs and on files it recognises but cannot
//! read: a truncated MCAP is recovered (or refused under `--strict`), a flipped byte in a
//! compressed chunk loses that chunk, counted (or is an error naming its offset under
//! `--strict`), and a ULog, an old bag or a fake sqlite3
//! file under another name is named for what it is; a bad mapping names its key; the
//! manifest's hashes are `sha256sum`'s. No
//! third-party writer is needed here; the interop binary (`tests/interop/ingest.rs`) holds the
//! logs written by other libraries.

use std::path::{Path, PathBuf};

use crate::util::{
    crazyflie_mapping, dnnctl, fails, ingest_cmd, manifest, ok, stderr, tempdir, write_file,
};

/// Byte offsets of the top-level chunk records of an MCAP.
fn chunk_offsets(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let op = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if op == 0x06 {
            out.push((pos, len));
        }
        if op == 0x0F || op == 0x02 {
            break;
        }
        pos += 9 + len;
    }
    out
}

fn fly_log(dir: &Path, seconds: u32) -> PathBuf {
    let log = dir.join("fly.mcap");
    ok(dnnctl()
        .args([
            "--quiet",
            "fly",
            "--trajectory",
            "circle",
            "--plane",
            "xy",
            "--radius",
            "1",
            "--speed",
            "1",
        ])
        .args(["--duration", &seconds.to_string(), "--seed", "3", "-o"])
        .arg(&log));
    log
}

#[test]
fn truncated_mcap_is_recovered_or_refused_under_strict() {
    let dir = tempdir();
    let log = fly_log(dir.path(), 60);
    let bytes = std::fs::read(&log).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let ds = dir.path().join("d.parquet");
    let out = ok(&mut ingest_cmd(
        &cut,
        None,
        &ds,
        &["--samples-per-axis", "1000"],
    ));
    let err = stderr(&out);
    assert!(err.contains("truncated at byte offset"), "{err}");
    let m = manifest(&ds);
    let steps = m["logs"][0]["control_steps"].as_u64().unwrap();
    assert!(
        steps > 2000 && steps < 6000,
        "part of the 6000 steps recovered: {steps}"
    );
    assert!(m["logs"][0]["warnings"][0]
        .as_str()
        .unwrap()
        .contains("truncated"));

    let ds2 = dir.path().join("strict.parquet");
    let out = fails(
        dnnctl()
            .arg("ingest")
            .arg(&cut)
            .arg("-o")
            .arg(&ds2)
            .arg("--strict"),
    );
    let err = stderr(&out);
    assert!(
        err.contains("truncated MCAP") && err.contains("byte offset"),
        "{err}"
    );
    assert!(!ds2.exists() && !ds2.with_extension("json").exists());
}

/// A flipped byte in a compressed chunk of an indexed MCAP: the chunk fails its CRC-32 or
/// does not decompress, so it is skipped, its messages counted lost in the manifest with a
/// warning naming its byte offset, and the rest of the flight ingested (issue 20: it used to
/// fail the whole file); `--strict` fails naming the offset, and writes nothing.
#[test]
fn flipped_byte_in_a_compressed_chunk_loses_that_chunk_or_fails_strict() {
    let dir = tempdir();
    let log = fly_log(dir.path(), 20);
    let bytes = std::fs::read(&log).unwrap();
    let chunks = chunk_offsets(&bytes);
    assert!(chunks.len() >= 2, "the fly log has several chunks");
    let (pos, len) = chunks[1];
    let mut crc_errors = 0;
    for k in 1..=10 {
        let mut bad = bytes.clone();
        let at = pos + 9 + 80 + (len - 100) * k / 11;
        bad[at] ^= 0x10;
        let f = dir.path().join("bad.mcap");
        std::fs::write(&f, &bad).unwrap();
        let ds = dir.path().join("d.parquet");
        let ingest = || {
            let mut c = dnnctl();
            c.args(["ingest", "--samples-per-axis", "500"]).arg(&f);
            c.arg("-o").arg(&ds);
            c
        };
        let out = ok(&mut ingest());
        let err = stderr(&out);
        assert!(
            err.contains(&format!("byte offset {pos}, Chunk record")),
            "flip at {at}: {err}"
        );
        let m = manifest(&ds);
        let lost = &m["logs"][0]["lost_messages"];
        let n = lost
            .as_object()
            .and_then(|o| o.iter().find(|(k, _)| k.contains("fails its CRC-32")))
            .and_then(|(_, n)| n.as_u64());
        assert!(n.is_some_and(|n| n > 0), "flip at {at}: {m}");
        if err.contains("CRC-32 of its decompressed data") {
            crc_errors += 1;
        }
        std::fs::remove_file(&ds).unwrap();
        std::fs::remove_file(ds.with_extension("json")).unwrap();
        let out = fails(ingest().arg("--strict"));
        let err = stderr(&out);
        assert!(
            err.contains(&format!("byte offset {pos}")),
            "flip at {at}: {err}"
        );
        assert!(err.contains("messages are lost"), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!ds.exists());
    }
    assert!(
        crc_errors > 0,
        "at least one flip decompresses and is caught by the CRC"
    );
}

#[test]
fn formats_dnnctl_recognises_under_another_name_or_cannot_read_are_named() {
    let dir = tempdir();
    let ds = dir.path().join("d.parquet");
    let cases: [(&str, &[u8], &str); 3] = [
        (
            "flight.mcap",
            b"ULog\x01\x12\x35\x01rest",
            "PX4 ULog, byte offset 0",
        ),
        (
            "old.bag",
            b"#ROSBAG V1.2\nxxxxxxxxxxxxxxxx",
            "expected the line `#ROSBAG V2.0`",
        ),
        ("x.db3", b"SQLite format 3\0 not really", "rosbag2 sqlite3"),
    ];
    for (name, bytes, want) in cases {
        let f = dir.path().join(name);
        std::fs::write(&f, bytes).unwrap();
        let out = fails(&mut ingest_cmd(&f, None, &ds, &[]));
        let err = stderr(&out);
        assert!(err.contains(want) && err.contains(name), "{name}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(out.status.code(), Some(2));
    }
}

#[test]
fn mapping_errors_name_the_key() {
    let dir = tempdir();
    let d = dir.path();
    let log = write_file(d, "x.csv", "t,a\n0,1\n");
    for (text, want) in [
        (
            crazyflie_mapping(true).replace("{ unit = \"deg\" }", "{ unit = \"furlong\" }"),
            "unknown variant `furlong`",
        ),
        (
            crazyflie_mapping(true).replace("{ unit = \"deg\" }", "{ unit = \"mm\" }"),
            "csv.fields.\"stateYaw\".unit = \"mm\" is a unit of length, but the column is mapped as an angle",
        ),
        (
            crazyflie_mapping(true).replace("sign = 1", "sign = 2"),
            "csv.fields.\"ctrl_roll\".sign = 2: expected 1 or -1",
        ),
        (
            crazyflie_mapping(true).replace("target_z > 0.2", "target_z is high"),
            "csv.where: `target_z is high`: expected `COLUMN OP NUMBER`",
        ),
    ] {
        let map = write_file(d, "m.toml", &text);
        let out = fails(&mut ingest_cmd(&log, Some(&map), &d.join("o.parquet"), &[]));
        assert!(stderr(&out).contains(want), "{want}: {}", stderr(&out));
    }
}

/// With `--provenance-hash sha256` the manifest's SHA-256 of each input, hashed on its own
/// thread while the log is decoded, is coreutils' `sha256sum` of the file: for a log of
/// several read buffers (MCAP) and for a small CSV, ingested together. By default the record
/// is BLAKE3 (`tests/interop/ingest.rs` checks it against the reference implementation's
/// Python binding); a hash it does not know is refused before anything is written.
#[test]
fn the_manifests_hashes_are_sha256sums() {
    let dir = tempdir();
    let mcap = fly_log(dir.path(), 30);
    let csv = dir.path().join("fly.csv");
    crate::util::fly_to(&csv, &[]);
    let ds = dir.path().join("d.parquet");
    let ingest = |ds: &Path, hash: &[&str]| {
        let mut c = dnnctl();
        c.args(["--quiet", "ingest"])
            .args([&mcap, &csv])
            .arg("-o")
            .arg(ds)
            .args(["--samples-per-axis", "500"])
            .args(hash);
        c
    };
    let out = fails(&mut ingest(&ds, &["--provenance-hash", "md5"]));
    let err = stderr(&out);
    assert!(
        err.contains("md5") && err.contains("blake3") && err.contains("sha256"),
        "{err}"
    );
    assert!(!ds.exists());
    let default = dir.path().join("default.parquet");
    ok(&mut ingest(&default, &[]));
    for f in manifest(&default)["logs"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|l| l["files"].as_array().unwrap())
    {
        assert_eq!(f["blake3"].as_str().map(str::len), Some(64), "{f}");
        assert!(f.get("sha256").is_none(), "{f}");
    }
    ok(&mut ingest(&ds, &["--provenance-hash", "sha256"]));
    let m = manifest(&ds);
    let files: Vec<&serde_json::Value> = m["logs"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|l| l["files"].as_array().unwrap())
        .collect();
    assert_eq!(files.len(), 2, "{m}");
    for f in files {
        let path = f["path"].as_str().unwrap();
        let out = std::process::Command::new("sha256sum")
            .arg(path)
            .output()
            .unwrap();
        assert!(out.status.success(), "sha256sum {path}");
        let want = String::from_utf8(out.stdout).unwrap();
        assert_eq!(f["sha256"].as_str().unwrap(), &want[..64], "{path}");
        assert_eq!(
            f["bytes"].as_u64().unwrap(),
            std::fs::metadata(path).unwrap().len()
        );
    }
}
