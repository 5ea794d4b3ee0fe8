//! Property tests of the MCAP and CSV readers: arbitrary flips, truncations, insertions and
//! deletions of a valid small log never panic, and either give an error or a result whose
//! report accounts for every message (row) of the original: read + counted lost == original.
//! A truncation is the one case where the number lost is not known (the summary is gone, or
//! a CSV cut at a line end looks like a shorter log): then read + lost <= original, and the
//! MCAP report says where the file ends. Under `strict` a result is the whole log.
//! Seeded and bounded (256 cases each, no regression files), so the runs are the same every
//! time and take seconds.

use crate::common;
use crate::scan;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use dnnctl_ingest::extract::read_mcap_bytes;
use dnnctl_ingest::mapping::CsvMapping;
use dnnctl_ingest::{read_csv_log, Mapping};
use dnnctl_logs::mcap_in;
use dnnctl_logs::write_flight_csv;
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngSeed};

#[derive(Debug, Clone)]
enum Mutation {
    Flip(Index, u8),
    Truncate(Index),
    Insert(Index, Vec<u8>),
    Delete(Index, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| Mutation::Flip(i, b)),
        1 => any::<Index>().prop_map(Mutation::Truncate),
        1 => (any::<Index>(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(i, v)| Mutation::Insert(i, v)),
        1 => (any::<Index>(), 1usize..32).prop_map(|(i, n)| Mutation::Delete(i, n)),
    ]
}

/// Applies the mutations; returns the bytes and the shortest truncation point, if any.
fn apply(src: &[u8], ms: &[Mutation]) -> (Vec<u8>, Option<usize>) {
    let mut b = src.to_vec();
    let mut cut = None;
    for m in ms {
        if b.is_empty() {
            break;
        }
        match m {
            Mutation::Flip(i, bit) => {
                let at = i.index(b.len());
                b[at] ^= 1 << bit;
            }
            Mutation::Truncate(i) => {
                let at = i.index(b.len());
                b.truncate(at);
                cut = Some(at);
            }
            Mutation::Insert(i, v) => {
                // Not after the last byte: text appended to a CSV's end is a new last line.
                let at = i.index(b.len());
                b.splice(at..at, v.iter().copied());
            }
            Mutation::Delete(i, n) => {
                let at = i.index(b.len());
                let end = (at + n).min(b.len());
                b.drain(at..end);
            }
        }
    }
    (b, cut)
}

fn config() -> Config {
    Config {
        cases: 256,
        rng_seed: RngSeed::Fixed(20190520),
        failure_persistence: None,
        ..Config::default()
    }
}

/// The crate writer's log (zstd chunks) and the same messages in uncompressed chunks without
/// chunk and data section CRCs (so that flips inside a chunk reach the record walk and the
/// message indexes), with their message counts.
fn mcaps() -> &'static [(Vec<u8>, u64); 2] {
    static LOGS: OnceLock<[(Vec<u8>, u64); 2]> = OnceLock::new();
    LOGS.get_or_init(|| {
        let zstd = scan::flight_mcap(0.5);
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(None)
            .calculate_chunk_crcs(false)
            .calculate_data_section_crc(false)
            .chunk_size(Some(4_000))
            .create(std::io::Cursor::new(Vec::new()))
            .unwrap();
        for m in mcap::MessageStream::new(&zstd).unwrap() {
            w.write(&m.unwrap()).unwrap();
        }
        w.finish().unwrap();
        let plain = w.into_inner().into_inner();
        let count = |b: &[u8]| {
            mcap_in::scan(Path::new("f.mcap"), b, true, &mut scan::Count)
                .unwrap()
                .messages
        };
        let (nz, np) = (count(&zstd), count(&plain));
        [(zstd, nz), (plain, np)]
    })
}

fn csv() -> &'static (Vec<u8>, usize) {
    static LOG: OnceLock<(Vec<u8>, usize)> = OnceLock::new();
    LOG.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.csv");
        let (_, steps) = common::synthetic_flight(0.3);
        write_flight_csv(&path, &steps).unwrap();
        (std::fs::read(&path).unwrap(), steps.len())
    })
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn mutated_mcap_is_an_error_or_fully_accounted_for(
        which in 0usize..2,
        ms in prop::collection::vec(mutation(), 1..4),
    ) {
        let (src, total) = &mcaps()[which];
        let (bad, _) = apply(src, &ms);
        let name = Path::new("bad.mcap");
        if let Ok(rep) = mcap_in::scan(name, &bad, false, &mut scan::Count) {
            let accounted = rep.messages + rep.lost_total();
            if rep.truncated_at.is_some() {
                prop_assert!(accounted <= *total, "{rep:?}");
            } else {
                prop_assert_eq!(accounted, *total, "{:?}", rep);
            }
        }
        if let Ok(rep) = mcap_in::scan(name, &bad, true, &mut scan::Count) {
            prop_assert_eq!(rep.messages, *total, "{:?}", rep);
            prop_assert!(rep.findings.is_empty() && rep.lost.is_empty() && rep.truncated_at.is_none());
        }
        // The whole reader (decoding, roles) never panics either.
        let files = [(PathBuf::from("bad.mcap"), bad)];
        let _ = read_mcap_bytes("x", &files, &Mapping::default(), false, &mut |_| {});
    }

    #[test]
    fn mutated_csv_is_an_error_or_fully_accounted_for(
        ms in prop::collection::vec(mutation(), 1..4),
    ) {
        let (src, rows) = csv();
        let (bad, cut) = apply(src, &ms);
        let map = CsvMapping::fly();
        let name = Path::new("bad.csv");
        if let Ok(s) = read_csv_log("x", name, &bad, &map, false) {
            let accounted = s.command.t_s.len() as u64 + s.lost.values().sum::<u64>();
            if cut.is_some() {
                prop_assert!(accounted <= *rows as u64);
            } else {
                prop_assert_eq!(accounted, *rows as u64, "{:?}", s.warnings);
            }
        }
        if let Ok(s) = read_csv_log("x", name, &bad, &map, true) {
            prop_assert!(s.lost.is_empty());
        }
    }
}
