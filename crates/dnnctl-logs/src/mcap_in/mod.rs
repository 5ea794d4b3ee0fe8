//! Reading MCAP files record by record, with the byte offset of every record known, so that
//! errors say where. Nothing corrupt passes silently: every byte the scan skips or finds
//! inconsistent is a [`Finding`] in the [`ScanReport`], every message it knows of but cannot
//! read is counted in [`ScanReport::lost`] by reason, and `strict` makes either an error.
//!
//! What is checked, and against what:
//! - every chunk's CRC-32 (a flipped byte in a compressed chunk is never silently wrong
//!   numbers): a chunk that fails it or does not decompress is skipped, a finding, and its
//!   messages are lost, counted by its MessageIndex records (else by the statistics; else the
//!   scan fails); channels it may have defined are defined from the summary;
//! - the records inside a chunk against the chunk's MessageIndex records: a record that is
//!   not a message where the index has one is a lost message of that channel, an index entry
//!   that points at no such message is a finding;
//! - DataEnd's `data_section_crc` over the bytes before it (magic and header included);
//! - the summary: its CRC (Footer's `summary_crc`), its records, the Footer's offsets, the
//!   ChunkIndex and SummaryOffset records against what the scan saw, the channels against the
//!   data section's (by schema id, and by schema name where the summary repeats the schemas:
//!   the spec makes that optional), and the Statistics' message counts per channel against the messages read
//!   plus those counted lost (a shortfall is lost messages, a surplus an error);
//! - whether the file is complete (it ends with a Footer and the magic): then a record length
//!   that runs past the footer is a corrupted length (an error), not a truncation.
//!
//! A chunk that holds only channels the visitor does not want (a camera) is skipped unread
//! when the summary's chunk indexes say so ([`Visitor::wants`]; the ChunkIndex records'
//! `message_index_offsets` list a chunk's channels), once every channel of the summary has
//! been seen (so that no Channel record is in a skipped chunk): its message indexes count its
//! messages as skipped. Its bytes are never touched (a bag on disk is not read there), so
//! neither its CRC nor DataEnd's CRC of the data section is checked; every chunk that is read
//! still has its own CRC checked. A file without a usable summary is read chunk by chunk in
//! order, as before.
//!
//! A file cut short yields every message before the cut and says where it ended (the number
//! of messages after the cut is not known); `strict` makes that an error. Bytes skipped whose
//! lost messages cannot be counted (no message index and no statistics) are an error.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::records::{self, op, Record};

use crate::container::{ChannelRec, Finding, Format, Message, ScanReport, SchemaRec, Visitor};
use crate::LogError;

mod chunk;
mod summary;
mod walk;

use chunk::*;
use summary::*;

pub(crate) const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Footer record: opcode, length, `summary_start`, `summary_offset_start`, `summary_crc`.
const FOOTER_LEN: usize = 9 + 8 + 8 + 4;

/// Loss reasons, the keys of [`ScanReport::lost`].
pub mod lost {
    pub const IN_CHUNK: &str = "a record inside a chunk that is not the message its index lists";
    pub const SKIPPED_CHUNK: &str =
        "a chunk whose opcode is unknown (skipped; counted by its message indexes)";
    pub const NOT_FOUND: &str =
        "missing from the data section (counted by the summary's statistics)";
    pub const BAD_CHUNK: &str =
        "in a chunk that does not decompress or fails its CRC-32 (counted by its message indexes)";
}

/// Checks the start of a file: MCAP magic, else an error naming the format it is when it is
/// one dnnctl recognises ([`crate::container::Format`]).
pub fn check_magic(path: &Path, bytes: &[u8]) -> Result<(), LogError> {
    if bytes.len() >= 8 && &bytes[..8] == MAGIC {
        return Ok(());
    }
    let format = crate::container::Format::of(bytes);
    if format != crate::container::Format::Unknown {
        return Err(LogError::Container {
            path: path.to_path_buf(),
            format: format.name(),
            place: "byte offset 0".into(),
            what: "not an MCAP file (this reader takes MCAP bytes; `dnnctl ingest` reads the \
                   file itself)"
                .into(),
        });
    }
    Err(LogError::NotMcap {
        path: path.to_path_buf(),
        found: bytes[..bytes.len().min(8)].to_vec(),
    })
}

/// The name of a record kind, for messages.
pub fn record_kind(opcode: u8) -> String {
    match opcode {
        op::HEADER => "Header",
        op::FOOTER => "Footer",
        op::SCHEMA => "Schema",
        op::CHANNEL => "Channel",
        op::MESSAGE => "Message",
        op::CHUNK => "Chunk",
        op::MESSAGE_INDEX => "MessageIndex",
        op::CHUNK_INDEX => "ChunkIndex",
        op::ATTACHMENT => "Attachment",
        op::ATTACHMENT_INDEX => "AttachmentIndex",
        op::STATISTICS => "Statistics",
        op::METADATA => "Metadata",
        op::METADATA_INDEX => "MetadataIndex",
        op::SUMMARY_OFFSET => "SummaryOffset",
        op::DATA_END => "DataEnd",
        _ => return format!("unknown (opcode 0x{opcode:02X})"),
    }
    .to_string()
}

/// Whether MCAP defines the opcode.
fn is_known(opcode: u8) -> bool {
    (op::HEADER..=op::DATA_END).contains(&opcode)
}

fn le_u64(b: &[u8], at: usize) -> u64 {
    let mut x = [0u8; 8];
    x.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(x)
}

/// The top-level records of an MCAP as `(byte offset, opcode, content length)`, up to the
/// footer or the first record that overruns the end: for tools and tests that damage a file
/// at chosen places.
pub fn top_level_records(b: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= b.len() {
        let opcode = b[pos];
        let len = le_u64(b, pos + 1);
        out.push((pos, opcode, len as usize));
        if opcode == op::FOOTER || len > (b.len() - pos - 9) as u64 {
            break;
        }
        pos += 9 + len as usize;
    }
    out
}

/// A channel as the data section defines it, to check the summary's copy against.
#[derive(Clone)]
struct DataChannel {
    topic: String,
    message_encoding: String,
    /// 0: no schema.
    schema_id: u16,
    /// The schema's name ("" without a schema).
    schema_name: String,
}

struct State {
    schemas: Vec<Option<SchemaRec>>,
    /// Data-section channels by id.
    channels: Vec<Option<DataChannel>>,
    /// Messages read per channel.
    read: BTreeMap<u16, u64>,
    /// Messages counted lost per channel.
    lost: BTreeMap<u16, u64>,
}

/// The last chunk read, until the records after it (its message indexes) are done.
struct ChunkSeen {
    offset: usize,
    /// Messages found: (offset in the decompressed data, channel, log time), in order.
    messages: Vec<(u64, u16, u64)>,
    matched: Vec<bool>,
    /// Records skipped inside the chunk: (offset in the decompressed data, opcode, counted).
    skipped: Vec<(u64, u8, bool)>,
    indexed: bool,
    /// Index of the chunk's first finding about a skipped record.
    finding: Option<usize>,
    /// Left compressed (only unwanted channels): its message indexes count its messages.
    unread: bool,
    /// Damaged (it does not decompress, or its CRC fails): not read, its message indexes
    /// count its messages as lost.
    damaged: bool,
}

impl ChunkSeen {
    fn new(offset: usize) -> Self {
        ChunkSeen {
            offset,
            messages: Vec::new(),
            matched: Vec::new(),
            skipped: Vec::new(),
            indexed: false,
            finding: None,
            unread: false,
            damaged: false,
        }
    }
}

/// Scans an MCAP held in memory, in file order, calling `v` for each channel and message.
pub fn scan(
    path: &Path,
    bytes: &[u8],
    strict: bool,
    v: &mut dyn Visitor,
) -> Result<ScanReport, LogError> {
    check_magic(path, bytes)?;
    let mut scanner = Scanner::new(path, bytes, v);
    if let Some(summary_start) = scanner.walk()? {
        scanner.summary(summary_start)?;
    }
    scanner.finish(strict)
}

/// The walk of one file: where it is, what it has seen and what it still owes. The data
/// section's records are read by the methods in `walk.rs` (one per record kind), the
/// summary is checked by those in `summary.rs`, and [`Scanner::finish`] decides whether
/// what was found is an error.
struct Scanner<'a, 'v> {
    path: &'a Path,
    bytes: &'a [u8],
    v: &'v mut dyn Visitor,
    report: ScanReport,
    st: State,
    /// The footer's byte offset, when the file is complete (it ends with a Footer record and
    /// the magic).
    footer_pos: Option<usize>,
    /// Where the data section's records must end: the footer, else the end of the file.
    limit: usize,
    /// The byte offset of the record being read.
    pos: usize,
    /// Where progress was last reported.
    last_progress: usize,
    /// Findings about skipped bytes whose lost messages are not counted yet.
    uncounted: Vec<usize>,
    /// The last chunk, until the records after it (its message indexes) are done.
    chunk: Option<ChunkSeen>,
    /// The previous top-level record was skipped (its index in `findings`).
    after_skip: Option<usize>,
    /// Every chunk of the data section: (byte offset, record length).
    chunk_offsets: Vec<(usize, usize)>,
    /// The buffer chunks are decompressed into.
    chunk_buf: Vec<u8>,
    /// The data section's CRC, kept as the walk goes (a memory-mapped file is then read
    /// once); `None` once a chunk is left unread.
    data_crc: Option<crc32fast::Hasher>,
    /// The summary's chunk indexes, to leave chunks of unwanted channels unread.
    chunk_map: Option<ChunkMap>,
}

impl<'a, 'v> Scanner<'a, 'v> {
    fn new(path: &'a Path, bytes: &'a [u8], v: &'v mut dyn Visitor) -> Self {
        // A complete file ends with a Footer record and the magic.
        let footer_pos = (bytes.len() >= 8 + 8 + FOOTER_LEN
            && &bytes[bytes.len() - 8..] == MAGIC
            && bytes[bytes.len() - 8 - FOOTER_LEN] == op::FOOTER
            && le_u64(bytes, bytes.len() - 8 - FOOTER_LEN + 1) == 20)
            .then(|| bytes.len() - 8 - FOOTER_LEN);
        let mut data_crc = crc32fast::Hasher::new();
        data_crc.update(&bytes[..8]);
        Scanner {
            path,
            bytes,
            v,
            report: ScanReport {
                format: Format::Mcap,
                ..Default::default()
            },
            st: State {
                schemas: vec![None; 1 << 16],
                channels: vec![None; 1 << 16],
                read: BTreeMap::new(),
                lost: BTreeMap::new(),
            },
            footer_pos,
            limit: footer_pos.unwrap_or(bytes.len()),
            pos: 8,
            last_progress: 0,
            uncounted: Vec::new(),
            chunk: None,
            after_skip: None,
            chunk_offsets: Vec::new(),
            chunk_buf: Vec::new(),
            data_crc: Some(data_crc),
            chunk_map: ChunkMap::read(bytes, footer_pos),
        }
    }

    fn corrupt(&self, offset: usize, record: impl Into<String>, what: String) -> LogError {
        LogError::Corrupt {
            path: self.path.to_path_buf(),
            offset: offset as u64,
            record: record.into(),
            what,
        }
    }

    fn finding(&mut self, offset: usize, record: impl Into<String>, what: String) {
        self.report.findings.push(Finding {
            offset: offset as u64,
            record: record.into(),
            what,
        });
    }

    /// The end of the scan: a truncation, skipped bytes whose losses are not counted, a file
    /// of which nothing could be read, or (with `strict`) any finding is an error.
    fn finish(self, strict: bool) -> Result<ScanReport, LogError> {
        let report = &self.report;
        if let Some(at) = report.truncated_at {
            if strict || report.messages == 0 {
                return Err(LogError::Truncated {
                    path: self.path.to_path_buf(),
                    offset: at,
                    messages: report.messages,
                });
            }
        } else if let Some(&k) = self.uncounted.first() {
            let f = &report.findings[k];
            return Err(self.corrupt(
                f.offset as usize,
                f.record.clone(),
                format!(
                    "{}, and the messages lost with it cannot be counted (no message index for \
                     it and no usable statistics in the summary)",
                    f.what
                ),
            ));
        }
        if report.messages == 0 && report.lost_total() > 0 {
            let f = report.findings.first().cloned().unwrap_or(Finding {
                offset: 0,
                record: "Header".into(),
                what: String::new(),
            });
            return Err(self.corrupt(
                f.offset as usize,
                f.record,
                format!(
                    "{}; no message could be read: all {} messages are lost",
                    f.what,
                    report.lost_total()
                ),
            ));
        }
        if strict {
            if let Some(f) = report.findings.first() {
                let mut e = f.to_error(self.path);
                if let LogError::Corrupt { what, .. } = &mut e {
                    let more = report.findings.len() - 1;
                    if more > 0 {
                        what.push_str(&format!(" ({more} more findings after it)"));
                    }
                    what.push_str("; --strict accepts no damaged input");
                }
                return Err(e);
            }
        }
        Ok(self.report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wants `/odom` only; counts what it gets (odom, camera) and what is skipped.
    #[derive(Default)]
    struct OdomOnly {
        topics: BTreeMap<u16, String>,
        read: u64,
        camera: u64,
        skipped: u64,
    }

    impl Visitor for OdomOnly {
        fn channel(&mut self, ch: &ChannelRec) -> Result<(), LogError> {
            self.topics.insert(ch.id, ch.topic.clone());
            Ok(())
        }
        fn message(&mut self, m: &Message<'_>) -> Result<(), LogError> {
            let c = m.channel;
            // Messages of unwanted channels in a chunk that is read are passed on (and
            // ignored by the collector); only whole chunks are skipped.
            if self.topics[&c] == "/odom" {
                self.read += 1;
            } else {
                self.camera += 1;
            }
            Ok(())
        }
        fn wants(&self, c: u16) -> bool {
            self.topics.get(&c).is_some_and(|t| t == "/odom")
        }
        fn skipped(&mut self, _: u16, n: u64) {
            self.skipped += n;
        }
    }

    /// An MCAP whose chunks are: odom + camera, camera only (x2), odom only, repeated 3
    /// times. `indexed`: with chunk indexes in the summary.
    fn mcap_with_camera_chunks(indexed: bool) -> Vec<u8> {
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(None)
            .emit_chunk_indexes(indexed)
            .create(std::io::Cursor::new(Vec::new()))
            .unwrap();
        let none = BTreeMap::new();
        let odom = w.add_channel(0, "/odom", "cdr", &none).unwrap();
        let cam = w.add_channel(0, "/camera", "cdr", &none).unwrap();
        let mut t = 0u64;
        let mut put = |w: &mut mcap::Writer<_>, ch: u16, n: usize| {
            for _ in 0..n {
                t += 1;
                let h = records::MessageHeader {
                    channel_id: ch,
                    sequence: 0,
                    log_time: t,
                    publish_time: t,
                };
                w.write_to_known_channel(&h, &[7u8; 300]).unwrap();
            }
        };
        for _ in 0..3 {
            put(&mut w, odom, 4);
            put(&mut w, cam, 2);
            w.flush().unwrap();
            put(&mut w, cam, 5);
            w.flush().unwrap();
            put(&mut w, cam, 5);
            w.flush().unwrap();
            put(&mut w, odom, 4);
            w.flush().unwrap();
        }
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    #[test]
    fn chunks_of_unwanted_channels_are_left_compressed() {
        let b = mcap_with_camera_chunks(true);
        let mut v = OdomOnly::default();
        let r = scan(Path::new("x.mcap"), &b, true, &mut v).unwrap();
        assert_eq!(r.chunks, 12);
        assert_eq!(r.chunks_skipped, 6, "{r:?}");
        assert_eq!((v.read, v.camera, v.skipped), (24, 6, 30));
        assert!(r.findings.is_empty() && r.lost.is_empty(), "{r:?}");

        // Unindexed: every chunk read in order, the camera messages passed over unread.
        let b = mcap_with_camera_chunks(false);
        let mut v = OdomOnly::default();
        let r = scan(Path::new("x.mcap"), &b, false, &mut v).unwrap();
        assert_eq!(
            (r.chunks, r.chunks_skipped, v.read, v.camera),
            (12, 0, 24, 36)
        );
    }

    /// A byte flipped in a skipped chunk is never read (neither it nor the data section's
    /// CRC is checked: that would read every byte of the camera): the flight is intact and
    /// even --strict accepts the file; the same byte in a chunk that is read is an error.
    #[test]
    fn a_skipped_chunk_is_never_read() {
        let clean = mcap_with_camera_chunks(true);
        let chunks: Vec<_> = top_level_records(&clean)
            .into_iter()
            .filter(|r| r.1 == op::CHUNK)
            .collect();
        for (k, skipped) in [(1, true), (0, false)] {
            let mut b = clean.clone();
            let (at, _, len) = chunks[k];
            b[at + 9 + len - 10] ^= 0x40;
            let mut v = OdomOnly::default();
            let r = scan(Path::new("x.mcap"), &b, true, &mut v);
            if skipped {
                let r = r.unwrap();
                assert_eq!((v.read, r.chunks_skipped), (24, 6));
                assert!(r.findings.is_empty(), "{:?}", r.findings);
            } else {
                let e = r.unwrap_err().to_string();
                assert!(e.contains("x.mcap") && e.contains(&format!("{at}")), "{e}");
            }
        }
    }
}
