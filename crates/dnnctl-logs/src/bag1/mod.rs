//! ROS 1 bags (format 2.0, what `rosbag record` writes) read straight from the file, chunk by
//! chunk, through the same [`Visitor`] as MCAP: a connection is a channel (message
//! encoding `ros1`, its message definition a `ros1msg` schema), a message data record a
//! message stamped with the record's time.
//!
//! Why our own reader: the `rosbag` crate reads the whole index into memory and has no
//! answer for a damaged chunk but an error; here a damaged chunk is a counted loss.
//!
//! An indexed bag (the bag header's `index_pos` points at its connection and chunk info
//! records) is read through its index: the connections first, then only the chunks whose
//! chunk info lists a connection the visitor wants ([`Visitor::wants`]); the others are
//! counted from their chunk info and never read. A chunk that cannot be read or decompressed
//! loses the messages its chunk info lists (counted, by reason); a chunk holding fewer
//! messages than listed loses the difference. A bag without a usable index (not closed by
//! its recorder, index damaged, file cut short) is read in file order, and a file cut short
//! gives the complete messages before the cut. Every such case is a [`Finding`]; `strict`
//! makes it an error.
//!
//! What cannot be checked: ROS 1 bags carry no checksums, so a flipped byte in an
//! uncompressed or lz4 chunk's message bytes decodes to a different number (bz2 chunks have
//! bzip2's own CRC).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use crate::container::{ChannelRec, Finding, Format, Message, ScanReport, SchemaRec, Visitor};
use crate::LogError;

mod index;
mod order;
mod record;

use index::{check_index, read_index};
use order::{indexed, sequential, Index};
use record::{parse_in, read_at, time_ns, Fields, RecError, Record};

/// The first line of a version 2.0 bag.
pub const MAGIC: &[u8; 13] = b"#ROSBAG V2.0\n";

/// The format's name in messages.
pub const FORMAT: &str = "ROS 1 bag";

/// Loss reasons, the keys of [`ScanReport::lost`].
pub mod lost {
    pub const BAD_CHUNK: &str =
        "in a ROS 1 bag chunk that cannot be read (counted by its chunk info)";
    pub const SHORT_CHUNK: &str = "listed by a ROS 1 bag chunk info but missing from its chunk";
}

const OP_MSG: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_INDEX: u8 = 0x04;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

fn kind(op: u8) -> String {
    match op {
        OP_MSG => "MessageData",
        OP_BAG_HEADER => "BagHeader",
        OP_INDEX => "IndexData",
        OP_CHUNK => "Chunk",
        OP_CHUNK_INFO => "ChunkInfo",
        OP_CONNECTION => "Connection",
        _ => return format!("unknown (op 0x{op:02X})"),
    }
    .to_string()
}

struct ChunkInfo {
    /// Byte offset of the chunk info record (for findings).
    at: u64,
    chunk_pos: u64,
    /// Messages per connection.
    counts: Vec<(u32, u32)>,
}

/// A connection record's id and the channel it defines.
fn parse_connection(fields: &Fields, data: &[u8]) -> Result<(u32, ChannelRec), String> {
    let id = fields.u32("conn")?;
    let topic = fields.string("topic")?;
    let ch = Fields::parse(data)?;
    let ty = ch.string("type")?;
    let def = ch.get("message_definition")?.to_vec();
    let id16 =
        u16::try_from(id).map_err(|_| format!("connection id {id} (at most 65535 are read)"))?;
    Ok((
        id,
        ChannelRec {
            id: id16,
            topic,
            message_encoding: "ros1".into(),
            schema: Some(SchemaRec {
                name: ty,
                encoding: "ros1msg".into(),
                data: def,
            }),
        },
    ))
}

struct Scan<'v> {
    path: &'v Path,
    v: &'v mut dyn Visitor,
    report: ScanReport,
    /// Connections passed to the visitor.
    known: BTreeMap<u32, ()>,
    buf: Vec<u8>,
}

impl Scan<'_> {
    fn error(&self, offset: u64, what: String) -> LogError {
        LogError::Container {
            path: self.path.to_path_buf(),
            format: FORMAT,
            place: format!("byte offset {offset}"),
            what,
        }
    }

    fn finding(&mut self, offset: u64, record: String, what: String) {
        self.report.findings.push(Finding {
            offset,
            record,
            what,
        });
    }

    fn lose(&mut self, why: &str, n: u64) {
        if n > 0 {
            *self.report.lost.entry(why.into()).or_default() += n;
        }
    }

    /// A connection record (header `conn`, `topic`; data: the connection header), passed to
    /// the visitor the first time its id is seen.
    fn connection(&mut self, at: u64, fields: &Fields, data: &[u8]) -> Result<(), LogError> {
        let (id, ch) = parse_connection(fields, data)
            .map_err(|w| self.error(at, format!("connection record: {w}")))?;
        if self.known.contains_key(&id) {
            return Ok(());
        }
        self.known.insert(id, ());
        self.v.channel(&ch)
    }

    /// Decompresses a chunk record's data into `self.buf`.
    fn decompress(&mut self, rec: &Record) -> Result<(), String> {
        let comp = rec.fields.string("compression")?;
        let size = rec.fields.u32("size")? as u64;
        if size > record::MAX_DATA as u64 {
            return Err(format!("the chunk claims {size} bytes uncompressed"));
        }
        if !self.report.compression.contains(&comp) {
            self.report.compression.push(comp.clone());
        }
        self.buf.clear();
        let r = match comp.as_str() {
            "none" => {
                self.buf.extend_from_slice(&rec.data);
                Ok(())
            }
            "bz2" => bzip2::read::BzDecoder::new(&rec.data[..])
                .take(size + 1)
                .read_to_end(&mut self.buf)
                .map(|_| ()),
            "lz4" => lz4::Decoder::new(&rec.data[..])
                .and_then(|d| d.take(size + 1).read_to_end(&mut self.buf))
                .map(|_| ()),
            c => {
                return Err(format!(
                    "chunk compression `{c}` (expected none, bz2 or lz4)"
                ))
            }
        };
        r.map_err(|e| format!("the {comp} chunk does not decompress: {e}"))?;
        if self.buf.len() as u64 != size {
            return Err(format!(
                "the chunk decompresses to {} bytes, its header says {size}",
                self.buf.len()
            ));
        }
        Ok(())
    }

    /// Walks a decompressed chunk; returns the messages found per connection.
    fn walk_chunk(&mut self, at: u64) -> Result<BTreeMap<u32, u64>, LogError> {
        let buf = std::mem::take(&mut self.buf);
        let mut found: BTreeMap<u32, u64> = BTreeMap::new();
        let mut i = 0usize;
        let mut result = Ok(());
        while i < buf.len() {
            let (fields, data, next) = match parse_in(&buf, i) {
                Ok(x) => x,
                Err(e) => {
                    self.finding(
                        at,
                        "Chunk".into(),
                        format!("inside the chunk: {e}; the rest of the chunk is skipped"),
                    );
                    break;
                }
            };
            match fields.op() {
                Ok(OP_CONNECTION) => {
                    if let Err(e) = self.connection(at, &fields, data) {
                        result = Err(e);
                        break;
                    }
                }
                Ok(OP_MSG) => {
                    if let Err(e) = self.chunk_message(at, i, &fields, data, &mut found) {
                        result = Err(e);
                        break;
                    }
                }
                Ok(op) => self.finding(
                    at,
                    "Chunk".into(),
                    format!(
                        "inside the chunk, at byte {i}: a {} record, which cannot be in a chunk \
                         (expected Connection or MessageData); skipped",
                        kind(op)
                    ),
                ),
                Err(e) => self.finding(
                    at,
                    "Chunk".into(),
                    format!("inside the chunk, at byte {i}: {e}; skipped"),
                ),
            }
            i = next;
        }
        self.buf = buf;
        result.map(|_| found)
    }

    /// A message data record at byte `i` of the chunk at `at`: counted in `found`, passed on
    /// when its connection is known and wanted; without `conn` and `time`, or of a connection
    /// no record defines, it is a finding.
    fn chunk_message(
        &mut self,
        at: u64,
        i: usize,
        fields: &Fields,
        data: &[u8],
        found: &mut BTreeMap<u32, u64>,
    ) -> Result<(), LogError> {
        let (conn, time) = match (fields.u32("conn"), fields.get("time")) {
            (Ok(c), Ok(t)) if t.len() == 8 => (c, time_ns(t.try_into().expect("8 bytes"))),
            _ => {
                self.finding(
                    at,
                    "Chunk".into(),
                    format!(
                        "inside the chunk, at byte {i}: a message record without `conn` and an \
                         8-byte `time`; skipped"
                    ),
                );
                return Ok(());
            }
        };
        *found.entry(conn).or_default() += 1;
        match u16::try_from(conn) {
            Ok(c) if self.known.contains_key(&conn) => {
                if self.v.wants(c) {
                    let m = Message {
                        channel: c,
                        log_time_ns: time,
                        publish_time_ns: time,
                        data,
                    };
                    self.report.messages += 1;
                    self.v.message(&m)?;
                } else {
                    self.v.skipped(c, 1);
                }
            }
            _ => self.finding(
                at,
                "Chunk".into(),
                format!(
                    "inside the chunk, at byte {i}: a message of connection {conn}, which no \
                     connection record defines; skipped"
                ),
            ),
        }
        Ok(())
    }
}

/// Scans a ROS 1 bag, calling `v` for each connection and each wanted message.
pub fn scan(path: &Path, strict: bool, v: &mut dyn Visitor) -> Result<ScanReport, LogError> {
    let file = File::open(path).map_err(|e| LogError::io(path, "opening", e))?;
    let len = file
        .metadata()
        .map_err(|e| LogError::io(path, "reading", e))?
        .len();
    let mut r = BufReader::with_capacity(1 << 16, file);
    let mut s = Scan {
        path,
        v,
        report: ScanReport {
            format: Format::Bag1,
            profile: "ros1".into(),
            ..Default::default()
        },
        known: BTreeMap::new(),
        buf: Vec::new(),
    };
    let header = s.bag_header(&mut r, len)?;
    let cut = header.index_pos >= len;
    match header.index {
        Some((conns, infos)) => indexed(&mut s, &mut r, len, conns, infos)?,
        None => {
            // Where the header says the index is (and it is in the file), the data ends.
            let index_at = (header.index_pos >= header.next && header.index_pos < len)
                .then_some(header.index_pos);
            sequential(&mut s, &mut r, header.next, len, index_at)?
        }
    }
    if cut && s.report.truncated_at.is_none() {
        // The index the header points at was cut off with the end of the file.
        s.report.truncated_at = Some(len);
    }
    s.v.progress(len);
    s.finish(strict)
}

/// What the start of a bag says: where its records begin and its index, if usable.
struct BagHeader {
    /// The byte offset of the record after the bag header.
    next: u64,
    /// The header's `index_pos`.
    index_pos: u64,
    /// The connections and chunk infos, `None` when the bag is to be read in file order.
    index: Option<Index>,
}

impl Scan<'_> {
    /// Checks the magic line and reads the bag header record and the index it points at (an
    /// index that is missing, out of the file or damaged is a finding).
    fn bag_header(&mut self, r: &mut BufReader<File>, len: u64) -> Result<BagHeader, LogError> {
        let mut magic = [0u8; 13];
        if r.read_exact(&mut magic).is_err() || &magic != MAGIC {
            return Err(self.error(
                0,
                format!(
                    "expected the line `#ROSBAG V2.0` at byte 0, found {:?} (dnnctl reads format \
                     2.0)",
                    String::from_utf8_lossy(&magic).trim_end_matches('\0')
                ),
            ));
        }
        let hdr = read_at(r, 13, len, false).map_err(|e| match e {
            RecError::Io(e) => LogError::io(self.path, "reading", e),
            RecError::Truncated => {
                self.error(13, "the file ends inside the bag header record".into())
            }
            RecError::Bad(w) => self.error(13, format!("bag header record: {w}")),
        })?;
        let field = |f: Result<u64, String>| {
            f.map_err(|w| self.error(13, format!("bag header record: {w}")))
        };
        if hdr.fields.op().ok() != Some(OP_BAG_HEADER) {
            return Err(self.error(13, "the first record is not a bag header (op 0x03)".into()));
        }
        let index_pos = field(hdr.fields.u64("index_pos"))?;
        let chunk_count = field(hdr.fields.u32("chunk_count").map(u64::from))?;
        let conn_count = field(hdr.fields.u32("conn_count").map(u64::from))?;
        let index = if index_pos == 0 {
            self.finding(
                13,
                "BagHeader".into(),
                "the bag is not indexed (index_pos 0: its recorder did not close it; `rosbag \
                 reindex` repairs it); read in file order"
                    .into(),
            );
            None
        } else if index_pos < hdr.next || index_pos >= len {
            self.finding(
                13,
                "BagHeader".into(),
                format!(
                    "index_pos {index_pos} is outside the file's {len} bytes (a file cut short, \
                     or a damaged header); read in file order"
                ),
            );
            None
        } else {
            let ix = read_index(r, index_pos, len, conn_count, chunk_count)
                .and_then(|ix| check_index(r, &ix, hdr.next, index_pos, len).map(|()| ix));
            match ix {
                Ok(ix) => Some(ix),
                Err((at, what)) => {
                    self.finding(
                        at,
                        "index".into(),
                        format!(
                            "{what}: the index is damaged; every chunk precedes it (from byte \
                             offset {index_pos}), so the bag is read in file order instead"
                        ),
                    );
                    None
                }
            }
        };
        Ok(BagHeader {
            next: hdr.next,
            index_pos,
            index,
        })
    }

    /// The end of the scan: a truncation (under `strict`, or with no message read), any finding
    /// under `strict`, or a bag of which every message is lost is an error.
    fn finish(self, strict: bool) -> Result<ScanReport, LogError> {
        let report = &self.report;
        if let Some(at) = report.truncated_at {
            if strict || report.messages == 0 {
                return Err(self.error(
                    at,
                    format!(
                        "the file ends inside a record ({} complete messages before it); without \
                         --strict the complete messages are used",
                        report.messages
                    ),
                ));
            }
        }
        if strict {
            if let Some(f) = report.findings.first() {
                return Err(self.error(
                    f.offset,
                    format!(
                        "{} record: {}; --strict accepts no damaged input",
                        f.record, f.what
                    ),
                ));
            }
        }
        if report.messages == 0 && report.lost.values().sum::<u64>() > 0 {
            let f = report.findings.first();
            return Err(self.error(
                f.map(|f| f.offset).unwrap_or(0),
                format!(
                    "no message could be read: all {} are lost ({})",
                    report.lost.values().sum::<u64>(),
                    f.map(|f| f.what.as_str()).unwrap_or("")
                ),
            ));
        }
        Ok(self.report)
    }
}
