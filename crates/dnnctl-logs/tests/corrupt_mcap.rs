//! Corrupt MCAP that used to pass silently (issue 9, defect 6): each test builds the damaged
//! file from a small log of the crate's writer, and checks that the scan counts what was lost
//! (default) or fails (`strict`), naming the byte offset and the record kind.

use crate::scan;

use std::io::Cursor;
use std::path::Path;

use dnnctl_logs::container::ScanReport;
use dnnctl_logs::mcap_in::{self, lost};
use dnnctl_logs::LogError;

fn scan(b: &[u8], strict: bool) -> Result<ScanReport, LogError> {
    mcap_in::scan(Path::new("bad.mcap"), b, strict, &mut scan::Count)
}

fn flight(seconds: f64) -> Vec<u8> {
    scan::flight_mcap(seconds)
}

/// The same messages written again with other writer options (small chunks by default).
fn rewrite(b: &[u8], opts: impl FnOnce(mcap::WriteOptions) -> mcap::WriteOptions) -> Vec<u8> {
    let base = mcap::WriteOptions::new()
        .profile("ros2")
        .chunk_size(Some(8_000));
    let mut w = opts(base).create(Cursor::new(Vec::new())).unwrap();
    for m in mcap::MessageStream::new(b).unwrap() {
        w.write(&m.unwrap()).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// Uncompressed chunks without chunk CRCs: a byte changed inside a chunk is not caught by a CRC.
/// (Without chunk CRCs the mcap writer cannot compute the data section's CRC either.)
fn plain(b: &[u8]) -> Vec<u8> {
    rewrite(b, |o| {
        o.compression(None)
            .calculate_chunk_crcs(false)
            .calculate_data_section_crc(false)
    })
}

fn records(b: &[u8]) -> Vec<(usize, u8, usize)> {
    mcap_in::top_level_records(b)
}

fn first(b: &[u8], op: u8) -> (usize, usize) {
    let r = records(b);
    let (p, _, l) = r.iter().find(|r| r.1 == op).copied().unwrap();
    (p, l)
}

/// A chunk with messages that is not the first chunk (so its channels are defined earlier),
/// and the offsets of its message records inside its (uncompressed) data.
fn later_chunk(b: &[u8]) -> (usize, Vec<usize>) {
    let chunks: Vec<_> = records(b).into_iter().filter(|r| r.1 == 0x06).collect();
    let (pos, _, len) = chunks[chunks.len() / 2];
    let body = &b[pos + 9..pos + 9 + len];
    let clen = u32::from_le_bytes(body[28..32].try_into().unwrap()) as usize;
    let start = 32 + clen + 8;
    let mut msgs = Vec::new();
    let mut i = start;
    while i < body.len() {
        let l = u64::from_le_bytes(body[i + 1..i + 9].try_into().unwrap()) as usize;
        if body[i] == 0x05 {
            msgs.push(pos + 9 + i);
        }
        i += 9 + l;
    }
    (pos, msgs)
}

fn err_text(r: Result<ScanReport, LogError>) -> String {
    match r {
        Ok(rep) => panic!("expected an error, got {rep:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_flipped_opcode_inside_a_chunk_is_a_message_lost_by_its_index() {
    let good = plain(&flight(2.0));
    let total = scan(&good, true).unwrap().messages;
    let (chunk, msgs) = later_chunk(&good);
    let mut bad = good.clone();
    bad[msgs[10]] = 0x85;
    let rep = scan(&bad, false).unwrap();
    assert_eq!(rep.lost.get(lost::IN_CHUNK), Some(&1), "{rep:?}");
    assert_eq!(rep.messages + rep.lost_total(), total);
    assert!(rep
        .findings
        .iter()
        .any(|f| f.offset == chunk as u64 && f.record == "Chunk"));
    let e = err_text(scan(&bad, true));
    assert!(
        e.contains(&format!("byte offset {chunk} (Chunk record)")) && e.contains("opcode 0x85"),
        "{e}"
    );
}

#[test]
fn without_indexes_the_lost_message_is_counted_by_the_statistics_or_refused() {
    let src = flight(2.0);
    let good = rewrite(&src, |o| {
        o.compression(None)
            .calculate_chunk_crcs(false)
            .calculate_data_section_crc(false)
            .emit_message_indexes(false)
    });
    let total = scan(&good, true).unwrap().messages;
    let (_, msgs) = later_chunk(&good);
    let mut bad = good.clone();
    bad[msgs[3]] = 0x42;
    let rep = scan(&bad, false).unwrap();
    assert_eq!(rep.lost.get(lost::NOT_FOUND), Some(&1), "{rep:?}");
    assert_eq!(rep.messages + 1, total);
    // Neither indexes nor statistics: the loss cannot be counted, which is an error.
    let good = rewrite(&src, |o| {
        o.compression(None)
            .calculate_chunk_crcs(false)
            .calculate_data_section_crc(false)
            .emit_message_indexes(false)
            .emit_statistics(false)
    });
    let (chunk, msgs) = later_chunk(&good);
    let mut bad = good.clone();
    bad[msgs[3]] = 0x42;
    let e = err_text(scan(&bad, false));
    assert!(
        e.contains(&format!("byte offset {chunk}")) && e.contains("cannot be counted"),
        "{e}"
    );
}

#[test]
fn a_chunk_with_a_flipped_opcode_is_counted_by_its_message_indexes() {
    let good = rewrite(&flight(2.0), |o| o);
    let total = scan(&good, true).unwrap().messages;
    let chunks: Vec<_> = records(&good).into_iter().filter(|r| r.1 == 0x06).collect();
    let (pos, _, _) = chunks[chunks.len() / 2];
    let mut bad = good.clone();
    bad[pos] ^= 0x80;
    let rep = scan(&bad, false).unwrap();
    let n = *rep.lost.get(lost::SKIPPED_CHUNK).expect("counted");
    assert!(n > 10, "{rep:?}");
    assert_eq!(rep.messages + rep.lost_total(), total);
    let e = err_text(scan(&bad, true));
    assert!(
        e.contains(&format!("byte offset {pos} (unknown (opcode 0x86) record)")),
        "{e}"
    );
}

#[test]
fn a_flipped_high_byte_of_a_record_length_is_corruption_not_truncation() {
    let good = flight(3.0);
    let (pos, len) = records(&good)
        .into_iter()
        .filter(|r| r.1 == 0x06)
        .map(|r| (r.0, r.2))
        .max_by_key(|r| r.1)
        .unwrap();
    assert!(len > 10_000);
    let mut bad = good.clone();
    bad[pos + 8] ^= 0x01;
    for strict in [false, true] {
        let e = scan(&bad, strict).unwrap_err();
        assert!(!matches!(e, LogError::Truncated { .. }), "{e}");
        let e = e.to_string();
        assert!(
            e.contains(&format!("byte offset {pos} (Chunk record)"))
                && e.contains("corrupted, not a truncation"),
            "{e}"
        );
    }
}

#[test]
fn the_data_section_crc_is_checked() {
    let good = flight(1.0);
    let total = scan(&good, true).unwrap().messages;
    // The metadata record is covered by no other check.
    let (meta, len) = first(&good, 0x0C);
    let mut bad = good.clone();
    bad[meta + 9 + len / 2] ^= 0x04;
    let rep = scan(&bad, false).unwrap();
    let (end, _) = first(&good, 0x0F);
    assert_eq!(rep.messages, total);
    assert_eq!(rep.lost_total(), 0);
    assert!(
        rep.findings
            .iter()
            .any(|f| f.offset == end as u64 && f.record == "DataEnd"),
        "{rep:?}"
    );
    let e = err_text(scan(&bad, true));
    assert!(
        e.contains(&format!("byte offset {end} (DataEnd record)")) && e.contains("CRC-32"),
        "{e}"
    );
}

#[test]
fn a_summary_cut_off_is_reported_and_fails_strict() {
    let good = flight(1.0);
    let total = scan(&good, true).unwrap().messages;
    let (ci, _) = first(&good, 0x08);
    let cut = &good[..ci + 5];
    let rep = scan(cut, false).unwrap();
    assert_eq!(rep.messages, total);
    assert!(rep.truncated_at.is_none());
    assert!(
        rep.findings
            .iter()
            .any(|f| f.what.contains("summary is cut off")),
        "{rep:?}"
    );
    let e = err_text(scan(cut, true));
    assert!(
        e.contains("summary is cut off") && e.contains("byte offset"),
        "{e}"
    );
}

#[test]
fn a_flipped_byte_in_a_message_index_is_noticed() {
    // Without the data section CRC too: the index is checked against its chunk.
    for good in [
        flight(1.0),
        rewrite(&flight(1.0), |o| o.calculate_data_section_crc(false)),
    ] {
        let total = scan(&good, true).unwrap().messages;
        let (idx, _) = first(&good, 0x07);
        let mut bad = good.clone();
        // channel id (2), entries length (4), then the first entry's log time.
        bad[idx + 9 + 6 + 2] ^= 0x01;
        let rep = scan(&bad, false).unwrap();
        assert_eq!(rep.messages, total);
        assert!(
            rep.findings
                .iter()
                .any(|f| f.offset == idx as u64 && f.record == "MessageIndex"),
            "{rep:?}"
        );
        let e = err_text(scan(&bad, true));
        assert!(
            e.contains(&format!("byte offset {idx} (MessageIndex record)")),
            "{e}"
        );
    }
}

#[test]
fn the_summary_crc_and_the_statistics_are_checked() {
    let good = flight(1.0);
    let (stats, _) = first(&good, 0x0B);
    let mut bad = good.clone();
    bad[stats + 9] ^= 0x02;
    let rep = scan(&bad, false).unwrap();
    assert!(
        rep.findings
            .iter()
            .any(|f| f.record == "Footer" && f.what.contains("CRC-32 of the summary")),
        "{rep:?}"
    );
    assert!(scan(&bad, true).is_err());
    // Without a summary CRC the counts themselves disagree.
    let good = rewrite(&good, |o| o.calculate_summary_section_crc(false));
    let (stats, len) = first(&good, 0x0B);
    let mut bad = good.clone();
    // The last channel count, one less: fewer messages than the data section has.
    let at = stats + 9 + len - 8;
    let n = u64::from_le_bytes(bad[at..at + 8].try_into().unwrap());
    bad[at..at + 8].copy_from_slice(&(n - 1).to_le_bytes());
    let e = err_text(scan(&bad, false));
    assert!(
        e.contains(&format!("byte offset {stats} (Statistics record)")),
        "{e}"
    );
}
