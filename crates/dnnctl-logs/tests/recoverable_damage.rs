//! Damage the readers recover from (issue 20, item 8): an MCAP chunk that fails its CRC or
//! does not decompress is skipped, its messages counted lost by its message indexes, and
//! the rest of the file read; a ROS 1 bag whose trailing index is damaged is read in file
//! order (every chunk precedes the index). Each is a finding that `strict` turns into an
//! error naming the byte offset and what was lost.

use crate::scan;

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use dnnctl_logs::container::{scan_file, ChannelRec, Message, ScanReport, Visitor};
use dnnctl_logs::mcap_in::{self, lost};
use dnnctl_logs::LogError;

/// Counts the messages per topic.
#[derive(Default)]
struct PerTopic {
    topics: BTreeMap<u16, String>,
    counts: BTreeMap<String, u64>,
}

impl Visitor for PerTopic {
    fn channel(&mut self, ch: &ChannelRec) -> Result<(), LogError> {
        self.topics.insert(ch.id, ch.topic.clone());
        Ok(())
    }
    fn message(&mut self, m: &Message<'_>) -> Result<(), LogError> {
        *self
            .counts
            .entry(self.topics[&m.channel].clone())
            .or_default() += 1;
        Ok(())
    }
}

fn mcap_scan(b: &[u8], strict: bool) -> Result<(ScanReport, PerTopic), LogError> {
    let mut v = PerTopic::default();
    let r = mcap_in::scan(Path::new("bad.mcap"), b, strict, &mut v)?;
    Ok((r, v))
}

/// The chunks of an MCAP: (byte offset, content length).
fn chunks(b: &[u8]) -> Vec<(usize, usize)> {
    mcap_in::top_level_records(b)
        .into_iter()
        .filter(|r| r.1 == mcap::records::op::CHUNK)
        .map(|r| (r.0, r.2))
        .collect()
}

/// The messages of chunk `k` of `b`, as its MessageIndex records (right after it) list them.
fn in_chunk(b: &[u8], k: usize) -> u64 {
    let recs = mcap_in::top_level_records(b);
    let i = recs.iter().position(|r| r.0 == chunks(b)[k].0).unwrap();
    recs[i + 1..]
        .iter()
        .take_while(|r| r.1 == mcap::records::op::MESSAGE_INDEX)
        .map(
            |&(at, op, len)| match mcap::read::parse_record(op, &b[at + 9..at + 9 + len]) {
                Ok(mcap::records::Record::MessageIndex(idx)) => idx.records.len() as u64,
                _ => panic!("a message index at {at}"),
            },
        )
        .sum()
}

/// A flight of the crate's writer (zstd chunks with CRCs, message and chunk indexes,
/// statistics, channels and schemas repeated in the summary) with smaller chunks.
fn flight() -> Vec<u8> {
    let b = scan::flight_mcap(3.0);
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .chunk_size(Some(20_000))
        .create(Cursor::new(Vec::new()))
        .unwrap();
    for m in mcap::MessageStream::new(&b).unwrap() {
        w.write(&m.unwrap()).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// A chunk whose CRC fails (a flipped byte of its stored CRC: it decompresses, so only the
/// CRC tells) and one whose compressed bytes are damaged (zstd refuses them, or the CRC
/// does): each skipped, its messages lost and counted, every other message read; the first
/// chunk too (its Channel records are lost with it: the summary's define the channels).
#[test]
fn a_damaged_chunk_in_an_indexed_mcap_loses_only_its_messages() {
    let clean = flight();
    let (_, full) = mcap_scan(&clean, true).unwrap();
    let total: u64 = full.counts.values().sum();
    let cs = chunks(&clean);
    assert!(cs.len() >= 4, "{}", cs.len());
    for k in [cs.len() / 2, 0] {
        let (at, len) = cs[k];
        let n = in_chunk(&clean, k);
        assert!(n > 0);
        // The chunk record: opcode, length, message start and end times, uncompressed
        // size, then the uncompressed CRC.
        let crc_at = at + 9 + 8 + 8 + 8;
        for (what, flip) in [("CRC", crc_at), ("data", at + 9 + len - 20)] {
            let mut b = clean.clone();
            b[flip] ^= 0x10;
            let (r, got) = mcap_scan(&b, false).unwrap_or_else(|e| panic!("{what} {k}: {e}"));
            assert_eq!(
                r.lost.get(lost::BAD_CHUNK),
                Some(&n),
                "{what} {k}: {:?}",
                r.lost
            );
            assert_eq!(r.messages, total - n, "{what} {k}");
            assert_eq!(got.counts.values().sum::<u64>(), total - n);
            // Every topic still read where the other chunks hold it.
            assert_eq!(
                got.counts.len(),
                full.counts.len(),
                "{what} {k}: {:?}",
                got.counts
            );
            let f = &r.findings[0];
            assert_eq!((f.offset, f.record.as_str()), (at as u64, "Chunk"), "{f:?}");
            assert!(f.what.contains("its messages are lost"), "{f:?}");
            let e = mcap_scan(&b, true).err().expect("strict").to_string();
            assert!(
                e.contains(&format!("byte offset {at}")) && e.contains("messages are lost"),
                "{e}"
            );
            assert!(e.contains("--strict accepts no damaged input"), "{e}");
        }
    }
}

/// Without message indexes or statistics the messages lost with a damaged chunk cannot be
/// counted: that is still an error, naming the chunk (nothing is lost silently).
#[test]
fn a_damaged_chunk_whose_messages_cannot_be_counted_is_an_error() {
    let b = scan::flight_mcap(3.0);
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .chunk_size(Some(20_000))
        .emit_message_indexes(false)
        .emit_statistics(false)
        .emit_chunk_indexes(false)
        .emit_summary_offsets(false)
        .emit_summary_records(false)
        .create(Cursor::new(Vec::new()))
        .unwrap();
    for m in mcap::MessageStream::new(&b).unwrap() {
        w.write(&m.unwrap()).unwrap();
    }
    w.finish().unwrap();
    let mut b = w.into_inner().into_inner();
    let (at, _) = chunks(&b)[1];
    b[at + 9 + 24] ^= 0x10;
    for strict in [false, true] {
        let e = mcap_in::scan(Path::new("bad.mcap"), &b, strict, &mut scan::Count)
            .expect_err("uncounted")
            .to_string();
        assert!(e.contains(&format!("byte offset {at}")), "{e}");
        if !strict {
            assert!(e.contains("cannot be counted"), "{e}");
        }
    }
}

/// The fixture bags' bytes and where their index starts (the bag header's `index_pos`).
fn bag(name: &str) -> (Vec<u8>, usize) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    let b = std::fs::read(p).unwrap();
    let key = b"index_pos=";
    let at = b.windows(key.len()).position(|w| w == key).unwrap() + key.len();
    let index_pos = u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize;
    assert!(index_pos > 4096 && index_pos < b.len());
    (b, index_pos)
}

fn bag_scan(dir: &Path, b: &[u8], strict: bool) -> Result<(ScanReport, PerTopic), LogError> {
    let p: PathBuf = dir.join("bad.bag");
    std::fs::write(&p, b).unwrap();
    let mut v = PerTopic::default();
    let r = scan_file(&p, strict, &mut v)?;
    Ok((r, v))
}

/// Every byte of a bag's trailing index flipped in turn (bz2 and lz4 chunks): never an
/// error without `strict`, every message read (the chunks all precede the index; a damaged
/// index is read past in file order); each damage found is a finding, which `strict` makes
/// an error naming the byte offset.
#[test]
fn a_flipped_byte_in_a_bags_index_never_costs_a_message() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["ros1_bz2.bag", "ros1_lz4.bag"] {
        let (clean, index_pos) = bag(name);
        let (_, full) = bag_scan(dir.path(), &clean, true).unwrap();
        let total: u64 = full.counts.values().sum();
        let mut fell_back = 0;
        for at in index_pos..clean.len() {
            let mut b = clean.clone();
            b[at] ^= 0x04;
            let (r, got) = bag_scan(dir.path(), &b, false)
                .unwrap_or_else(|e| panic!("{name}, byte {at} flipped: {e}"));
            assert_eq!(r.messages, total, "{name}, byte {at}: {:?}", r.findings);
            assert_eq!(got.counts.values().sum::<u64>(), total);
            // Every message under its own topic: a flipped topic name in the index is found
            // (the record names its topic twice) and the chunks' own records are read instead.
            assert_eq!(
                got.counts, full.counts,
                "{name}, byte {at}: {:?}",
                r.findings
            );
            if r.findings
                .iter()
                .any(|f| f.what.contains("read in file order"))
            {
                fell_back += 1;
            }
            if let Some(f) = r.findings.first() {
                let e = bag_scan(dir.path(), &b, true).err().expect("strict");
                let e = e.to_string();
                assert!(e.contains(&format!("byte offset {}", f.offset)), "{e}");
            }
        }
        // Flips of a field name, a length, an id or a chunk position are found and read
        // past in file order (480 of the bz2 bag's), and so is a flip in a topic name; a flip
        // inside a message definition's text is not found (ROS 1 bags have no checksum).
        assert!(
            fell_back >= 100,
            "{name}: {fell_back} of {}",
            clean.len() - index_pos
        );
    }
}
