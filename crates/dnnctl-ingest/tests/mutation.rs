//! A seeded mutation loop: MCAP and CSV bytes with flipped, cut, duplicated and overwritten
//! spans go through the readers, which must return (an error or data) and never panic.

use crate::common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use dnnctl_ingest::extract::read_mcap_bytes;
use dnnctl_ingest::mapping::CsvMapping;
use dnnctl_ingest::{read_csv_log, Mapping};
use dnnctl_logs::{write_flight_csv, Ros2McapWriter};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn mutate(rng: &mut ChaCha8Rng, src: &[u8]) -> Vec<u8> {
    let mut b = src.to_vec();
    for _ in 0..rng.random_range(1..4) {
        if b.is_empty() {
            break;
        }
        let at = rng.random_range(0..b.len());
        match rng.random_range(0..6) {
            0 => b[at] ^= 1 << rng.random_range(0..8),
            1 => b.truncate(at),
            2 => {
                let end = (at + rng.random_range(1..64)).min(b.len());
                let span = b[at..end].to_vec();
                let to = rng.random_range(0..b.len());
                b.splice(to..to, span);
            }
            3 => {
                // A length or count field set to something huge.
                let end = (at + 8).min(b.len());
                for x in &mut b[at..end] {
                    *x = 0xFF;
                }
            }
            4 => {
                let end = (at + rng.random_range(1..32)).min(b.len());
                b.drain(at..end);
            }
            _ => b[at] = rng.random(),
        }
    }
    b
}

#[test]
fn mutated_mcap_never_panics() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    let (poses, steps) = common::synthetic_flight(2.0);
    let mut w = Ros2McapWriter::create(&path, &BTreeMap::new()).unwrap();
    common::write_flight(&mut w, &poses, &steps);
    w.finish().unwrap();
    let good = std::fs::read(&path).unwrap();
    let m = Mapping::default();
    let name = PathBuf::from("mutated.mcap");
    // The unmutated file reads.
    read_mcap_bytes("x", &[(name.clone(), good.clone())], &m, false, &mut |_| {}).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(20190520);
    let mut errors = 0;
    for _ in 0..600 {
        let bad = mutate(&mut rng, &good);
        for strict in [false, true] {
            if read_mcap_bytes("x", &[(name.clone(), bad.clone())], &m, strict, &mut |_| {})
                .is_err()
            {
                errors += 1;
            }
        }
    }
    assert!(errors > 0);
}

#[test]
fn mutated_csv_never_panics() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.csv");
    let (_, steps) = common::synthetic_flight(1.0);
    write_flight_csv(&path, &steps).unwrap();
    let good = std::fs::read(&path).unwrap();
    let map = CsvMapping::fly();
    read_csv_log("x", &path, &good, &map, false).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..2000 {
        let bad = mutate(&mut rng, &good);
        let _ = read_csv_log("x", &path, &bad, &map, false);
    }
}

#[test]
fn garbage_never_panics() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let m = Mapping::default();
    for n in 0..300 {
        let mut b: Vec<u8> = (0..rng.random_range(0..400))
            .map(|_| rng.random())
            .collect();
        if n % 2 == 0 {
            // Valid magic, garbage after it.
            b.splice(0..0, *b"\x89MCAP0\r\n");
        }
        let _ = read_mcap_bytes(
            "x",
            &[(PathBuf::from("g.mcap"), b.clone())],
            &m,
            false,
            &mut |_| {},
        );
        let _ = read_csv_log("x", "g.csv".as_ref(), &b, &CsvMapping::fly(), false);
    }
}
