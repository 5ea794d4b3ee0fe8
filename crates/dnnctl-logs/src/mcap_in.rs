//! Reading MCAP files record by record, with the byte offset of every record known, so that
//! errors say where. Chunks are decompressed (zstd, lz4, none) and their CRC-32 always
//! checked: a flipped byte in a compressed chunk is an error with the chunk's offset, never
//! silently wrong numbers. A file cut short yields every message before the cut, and says
//! where it ended; `strict` makes that an error.

use std::path::Path;

use mcap::records::{self, Record};

use crate::LogError;

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// A schema as stored in the file.
#[derive(Debug, Clone)]
pub struct SchemaRec {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

/// A channel as stored in the file, with its schema (if any).
#[derive(Debug, Clone)]
pub struct ChannelRec {
    pub id: u16,
    pub topic: String,
    pub message_encoding: String,
    pub schema: Option<SchemaRec>,
}

/// What a scan found besides the messages.
#[derive(Debug, Clone, Default)]
pub struct ScanReport {
    pub profile: String,
    pub messages: u64,
    /// The byte offset where a truncated file ended inside a record.
    pub truncated_at: Option<u64>,
    pub chunks: u64,
    pub compression: Vec<String>,
}

/// Receives the records of a scan.
pub trait McapVisitor {
    /// A new channel (called once per channel id, before its messages).
    fn channel(&mut self, ch: &ChannelRec) -> Result<(), LogError>;
    /// One message of a channel passed to [`McapVisitor::channel`].
    fn message(
        &mut self,
        channel: u16,
        header: &records::MessageHeader,
        data: &[u8],
    ) -> Result<(), LogError>;
    /// Progress: bytes of the file consumed so far.
    fn progress(&mut self, _bytes: u64) {}
}

/// Checks the start of a file: MCAP magic, or a recognizable ROS 1 bag.
pub fn check_magic(path: &Path, bytes: &[u8]) -> Result<(), LogError> {
    if bytes.len() >= 8 && &bytes[..8] == MAGIC {
        return Ok(());
    }
    if bytes.starts_with(b"#ROSBAG") {
        return Err(LogError::RosBag1 {
            path: path.to_path_buf(),
        });
    }
    Err(LogError::NotMcap {
        path: path.to_path_buf(),
        found: bytes[..bytes.len().min(8)].to_vec(),
    })
}

struct State {
    schemas: Vec<Option<SchemaRec>>,
    channels: Vec<bool>,
}

/// Scans an MCAP held in memory, in file order, calling `v` for each channel and message.
pub fn scan(
    path: &Path,
    bytes: &[u8],
    strict: bool,
    v: &mut dyn McapVisitor,
) -> Result<ScanReport, LogError> {
    check_magic(path, bytes)?;
    let mut report = ScanReport::default();
    let mut st = State {
        schemas: vec![None; 1 << 16],
        channels: vec![false; 1 << 16],
    };
    let mut pos = 8usize;
    let bad = |offset: usize, what: String| LogError::Mcap {
        path: path.to_path_buf(),
        offset: offset as u64,
        what,
    };
    let mut last_progress = 0usize;
    let mut chunk_buf: Vec<u8> = Vec::new();
    loop {
        if pos + 9 > bytes.len() {
            // The end: cleanly only after the footer, which returns below.
            report.truncated_at = Some(pos as u64);
            break;
        }
        let op = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().expect("8 bytes"));
        let body_start = pos + 9;
        let remaining = (bytes.len() - body_start) as u64;
        if len > remaining {
            report.truncated_at = Some(pos as u64);
            break;
        }
        let body = &bytes[body_start..body_start + len as usize];
        let record = mcap::read::parse_record(op, body)
            .map_err(|e| bad(pos, format!("record with opcode 0x{op:02X}: {e}")))?;
        match record {
            Record::Header(h) => report.profile = h.profile,
            Record::Chunk { header, data } => {
                report.chunks += 1;
                if !report.compression.contains(&header.compression) {
                    report.compression.push(header.compression.clone());
                }
                let records = decompress_chunk(path, pos, &header, &data, &mut chunk_buf)?;
                walk_chunk(path, pos, records, &mut st, &mut report, v)?;
            }
            Record::DataEnd(_) | Record::Footer(_) => {
                // Everything after is the summary: schemas and channels repeated, indexes.
                return Ok(report);
            }
            rec => handle(path, pos, rec, &mut st, &mut report, v)?,
        }
        pos = body_start + len as usize;
        if pos - last_progress > (1 << 20) {
            v.progress(pos as u64);
            last_progress = pos;
        }
    }
    if let Some(at) = report.truncated_at {
        if strict || report.messages == 0 {
            return Err(LogError::Truncated {
                path: path.to_path_buf(),
                offset: at,
                messages: report.messages,
            });
        }
    }
    Ok(report)
}

/// Largest decompressed chunk accepted (a corrupted size field must not exhaust memory).
const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// Decompresses a chunk into `buf` and checks its CRC-32; returns the records' bytes.
fn decompress_chunk<'b>(
    path: &Path,
    pos: usize,
    header: &records::ChunkHeader,
    data: &'b [u8],
    buf: &'b mut Vec<u8>,
) -> Result<&'b [u8], LogError> {
    let bad = |what: String| LogError::Mcap {
        path: path.to_path_buf(),
        offset: pos as u64,
        what,
    };
    let size = header.uncompressed_size;
    if size > MAX_CHUNK_BYTES {
        return Err(bad(format!(
            "chunk claims {size} bytes uncompressed (more than the {MAX_CHUNK_BYTES} accepted)"
        )));
    }
    let out: &[u8] = match header.compression.as_str() {
        "" => data,
        "zstd" => {
            buf.clear();
            buf.reserve(size as usize);
            let n = zstd::bulk::Decompressor::new()
                .and_then(|mut d| d.decompress_to_buffer(data, buf))
                .map_err(|e| bad(format!("zstd chunk does not decompress: {e}")))?;
            &buf[..n]
        }
        "lz4" => {
            use std::io::Read;
            buf.clear();
            buf.reserve(size as usize);
            let mut dec = lz4::Decoder::new(data)
                .map_err(|e| bad(format!("lz4 chunk does not decompress: {e}")))?;
            (&mut dec)
                .take(size + 1)
                .read_to_end(buf)
                .map_err(|e| bad(format!("lz4 chunk does not decompress: {e}")))?;
            &buf[..]
        }
        c => {
            return Err(bad(format!(
                "chunk compression `{c}` is not supported (expected zstd, lz4 or none)"
            )))
        }
    };
    if out.len() as u64 != size {
        return Err(bad(format!(
            "chunk decompresses to {} bytes, its header says {size}",
            out.len()
        )));
    }
    if header.uncompressed_crc != 0 {
        let calculated = crc32fast::hash(out);
        if calculated != header.uncompressed_crc {
            return Err(LogError::BadChunkCrc {
                path: path.to_path_buf(),
                offset: pos as u64,
                saved: header.uncompressed_crc,
                calculated,
            });
        }
    }
    Ok(out)
}

/// The records inside a decompressed chunk; messages are passed on without a copy.
fn walk_chunk(
    path: &Path,
    pos: usize,
    recs: &[u8],
    st: &mut State,
    report: &mut ScanReport,
    v: &mut dyn McapVisitor,
) -> Result<(), LogError> {
    let bad = |at: usize, what: String| LogError::Mcap {
        path: path.to_path_buf(),
        offset: pos as u64,
        what: format!("inside the chunk, at byte {at} of its data: {what}"),
    };
    let mut i = 0usize;
    while i < recs.len() {
        if recs.len() - i < 9 {
            return Err(bad(i, "a record header is cut short".into()));
        }
        let op = recs[i];
        let len = u64::from_le_bytes(recs[i + 1..i + 9].try_into().expect("8 bytes"));
        if len > (recs.len() - i - 9) as u64 {
            return Err(bad(
                i,
                format!("a record of {len} bytes overruns the chunk"),
            ));
        }
        let body = &recs[i + 9..i + 9 + len as usize];
        if op == 0x05 {
            if body.len() < 22 {
                return Err(bad(i, "a message record shorter than its header".into()));
            }
            let header = records::MessageHeader {
                channel_id: u16::from_le_bytes([body[0], body[1]]),
                sequence: u32::from_le_bytes(body[2..6].try_into().expect("4")),
                log_time: u64::from_le_bytes(body[6..14].try_into().expect("8")),
                publish_time: u64::from_le_bytes(body[14..22].try_into().expect("8")),
            };
            message(path, pos, &header, &body[22..], st, report, v)?;
        } else {
            let rec = mcap::read::parse_record(op, body)
                .map_err(|e| bad(i, format!("record with opcode 0x{op:02X}: {e}")))?;
            handle(path, pos, rec, st, report, v)?;
        }
        i += 9 + len as usize;
    }
    Ok(())
}

fn message(
    path: &Path,
    pos: usize,
    header: &records::MessageHeader,
    data: &[u8],
    st: &mut State,
    report: &mut ScanReport,
    v: &mut dyn McapVisitor,
) -> Result<(), LogError> {
    if !st.channels[header.channel_id as usize] {
        return Err(LogError::Mcap {
            path: path.to_path_buf(),
            offset: pos as u64,
            what: format!(
                "message on channel {} which was not defined before it",
                header.channel_id
            ),
        });
    }
    report.messages += 1;
    v.message(header.channel_id, header, data)
}

fn handle(
    path: &Path,
    pos: usize,
    rec: Record<'_>,
    st: &mut State,
    report: &mut ScanReport,
    v: &mut dyn McapVisitor,
) -> Result<(), LogError> {
    match rec {
        Record::Schema { header, data } => {
            st.schemas[header.id as usize] = Some(SchemaRec {
                name: header.name,
                encoding: header.encoding,
                data: data.into_owned(),
            });
        }
        Record::Channel(c) => {
            if st.channels[c.id as usize] {
                return Ok(());
            }
            let schema = if c.schema_id == 0 {
                None
            } else {
                Some(
                    st.schemas[c.schema_id as usize]
                        .clone()
                        .ok_or_else(|| LogError::Mcap {
                            path: path.to_path_buf(),
                            offset: pos as u64,
                            what: format!(
                                "channel {} ({}) refers to schema {} which was not defined before it",
                                c.id, c.topic, c.schema_id
                            ),
                        })?,
                )
            };
            st.channels[c.id as usize] = true;
            v.channel(&ChannelRec {
                id: c.id,
                topic: c.topic,
                message_encoding: c.message_encoding,
                schema,
            })?;
        }
        Record::Message { header, data } => {
            message(path, pos, &header, &data, st, report, v)?;
        }
        _ => {}
    }
    Ok(())
}
