//! Inside a chunk: decompressing it and checking its CRC, walking its records, and checking
//! them against the chunk's MessageIndex records.

use super::*;

/// How many entries of an index point at a message of the chunk.
pub(super) fn matching(idx: &records::MessageIndex, c: &ChunkSeen) -> usize {
    idx.records
        .iter()
        .filter(|e| {
            c.messages
                .binary_search_by_key(&e.offset, |m| m.0)
                .is_ok_and(|k| c.messages[k].1 == idx.channel_id && c.messages[k].2 == e.log_time)
        })
        .count()
}

/// Checks one MessageIndex record against the chunk before it.
pub(super) fn check_index(
    pos: usize,
    idx: &records::MessageIndex,
    c: &mut ChunkSeen,
    report: &mut ScanReport,
    st: &mut State,
) {
    c.indexed = true;
    let mut bad = 0usize;
    let mut first_bad = None;
    for (i, e) in idx.records.iter().enumerate() {
        match c.messages.binary_search_by_key(&e.offset, |m| m.0) {
            Ok(k)
                if c.messages[k].1 == idx.channel_id
                    && c.messages[k].2 == e.log_time
                    && !c.matched[k] =>
            {
                c.matched[k] = true;
            }
            Err(_) => {
                let skipped = c.skipped.iter_mut().find(|s| s.0 == e.offset && !s.2);
                if let Some(s) = skipped {
                    s.2 = true;
                    *report.lost.entry(lost::IN_CHUNK.into()).or_default() += 1;
                    *st.lost.entry(idx.channel_id).or_default() += 1;
                } else {
                    bad += 1;
                    first_bad.get_or_insert(i);
                }
            }
            Ok(_) => {
                bad += 1;
                first_bad.get_or_insert(i);
            }
        }
    }
    if let Some(i) = first_bad {
        let e = &idx.records[i];
        report.findings.push(Finding {
            offset: pos as u64,
            record: "MessageIndex".into(),
            what: format!(
                "{bad} of its {} entries (channel {}) do not match the chunk at byte offset {}: \
                 entry {i} says a message with log time {} at byte {} of the chunk's data \
                 (expected each entry to point at a message of that channel and log time)",
                idx.records.len(),
                idx.channel_id,
                c.offset,
                e.log_time,
                e.offset
            ),
        });
    }
}

impl Scanner<'_, '_> {
    /// The end of a chunk and its indexes: what the indexes did not account for.
    pub(super) fn close_chunk(&mut self) {
        let Some(c) = self.chunk.take() else { return };
        if c.unread {
            return;
        }
        if !c.indexed {
            if let Some(k) = c.finding {
                self.uncounted.push(k);
            }
            return;
        }
        let unindexed = c.matched.iter().filter(|m| !**m).count();
        if unindexed > 0 {
            self.finding(
                c.offset,
                "Chunk",
                format!(
                    "{unindexed} of its {} messages are in none of its message indexes \
                     (expected every message to be indexed); they were read",
                    c.messages.len()
                ),
            );
        }
    }
}

/// Largest decompressed chunk accepted (a corrupted size field must not exhaust memory).
pub(super) const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// Decompresses a chunk into `buf` and checks its CRC-32; returns the records' bytes.
pub(super) fn decompress_chunk<'b>(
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

/// The records inside a decompressed chunk; messages are passed on without a copy. Records
/// that cannot be in a chunk are skipped and noted in `seen`, for its message indexes.
pub(super) fn walk_chunk(
    path: &Path,
    pos: usize,
    recs: &[u8],
    st: &mut State,
    report: &mut ScanReport,
    seen: &mut ChunkSeen,
    v: &mut dyn Visitor,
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
        let opcode = recs[i];
        let len = le_u64(recs, i + 1);
        if len > (recs.len() - i - 9) as u64 {
            return Err(bad(
                i,
                format!("a record of {len} bytes overruns the chunk"),
            ));
        }
        let body = &recs[i + 9..i + 9 + len as usize];
        match opcode {
            op::MESSAGE => {
                if body.len() < 22 {
                    return Err(bad(i, "a message record shorter than its header".into()));
                }
                let header = records::MessageHeader {
                    channel_id: u16::from_le_bytes([body[0], body[1]]),
                    sequence: u32::from_le_bytes([body[2], body[3], body[4], body[5]]),
                    log_time: le_u64(body, 6),
                    publish_time: le_u64(body, 14),
                };
                seen.messages
                    .push((i as u64, header.channel_id, header.log_time));
                message(path, pos, &header, &body[22..], st, report, v)?;
            }
            op::SCHEMA | op::CHANNEL => {
                let rec = mcap::read::parse_record(opcode, body)
                    .map_err(|e| bad(i, format!("record with opcode 0x{opcode:02X}: {e}")))?;
                handle(path, pos, rec, st, report, v)?;
            }
            _ => {
                seen.skipped.push((i as u64, opcode, false));
                report.findings.push(Finding {
                    offset: pos as u64,
                    record: "Chunk".into(),
                    what: format!(
                        "at byte {i} of the chunk's data, a {} record of {} bytes, which cannot \
                         be in a chunk (expected Schema, Channel or Message); skipped",
                        record_kind(opcode),
                        9 + len
                    ),
                });
                seen.finding.get_or_insert(report.findings.len() - 1);
            }
        }
        i += 9 + len as usize;
    }
    Ok(())
}

pub(super) fn message(
    path: &Path,
    pos: usize,
    header: &records::MessageHeader,
    data: &[u8],
    st: &mut State,
    report: &mut ScanReport,
    v: &mut dyn Visitor,
) -> Result<(), LogError> {
    if st.channels[header.channel_id as usize].is_none() {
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
    *st.read.entry(header.channel_id).or_default() += 1;
    v.message(&Message {
        channel: header.channel_id,
        log_time_ns: header.log_time,
        publish_time_ns: header.publish_time,
        data,
    })
}

pub(super) fn handle(
    path: &Path,
    pos: usize,
    rec: Record<'_>,
    st: &mut State,
    report: &mut ScanReport,
    v: &mut dyn Visitor,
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
            if st.channels[c.id as usize].is_some() {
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
            st.channels[c.id as usize] = Some(DataChannel {
                topic: c.topic.clone(),
                message_encoding: c.message_encoding.clone(),
                schema_id: c.schema_id,
                schema_name: schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
            });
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
