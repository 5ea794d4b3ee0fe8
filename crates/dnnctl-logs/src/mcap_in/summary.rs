//! After the data section: the summary and the footer, checked against what the scan saw
//! (CRC, offsets, chunk indexes, channels, the statistics' message counts).

use super::*;

/// Checks the summary section and the footer, and counts against the statistics.
#[allow(clippy::too_many_arguments)]
pub(super) fn summary(
    path: &Path,
    bytes: &[u8],
    start: usize,
    footer_pos: Option<usize>,
    chunk_offsets: &[(usize, usize)],
    st: &mut State,
    report: &mut ScanReport,
    uncounted: &mut Vec<usize>,
) -> Result<(), LogError> {
    let corrupt = |offset: usize, record: String, what: String| LogError::Corrupt {
        path: path.to_path_buf(),
        offset: offset as u64,
        record,
        what,
    };
    let Some(footer_pos) = footer_pos else {
        report.findings.push(Finding {
            offset: bytes.len() as u64,
            record: "Footer".into(),
            what: format!(
                "the file ends {} bytes after DataEnd without a footer and the closing MCAP \
                 magic (the summary is cut off); the data section ends with DataEnd, so its \
                 messages were all read",
                bytes.len() - start
            ),
        });
        return Ok(());
    };
    let mut trusted = true;
    let footer =
        match mcap::read::parse_record(0x02, &bytes[footer_pos + 9..footer_pos + FOOTER_LEN]) {
            Ok(Record::Footer(f)) => f,
            _ => {
                return Err(corrupt(
                    footer_pos,
                    "Footer".into(),
                    "cannot be parsed".into(),
                ))
            }
        };
    if footer.summary_crc != 0 {
        let calculated = crc32fast::hash(&bytes[start..footer_pos + 9 + 16]);
        if calculated != footer.summary_crc {
            report.findings.push(Finding {
                offset: footer_pos as u64,
                record: "Footer".into(),
                what: format!(
                    "the CRC-32 of the summary (bytes {start} to {}) is {calculated:08X}, the \
                     footer says {:08X}: the summary is not used",
                    footer_pos + 25,
                    footer.summary_crc
                ),
            });
            trusted = false;
        }
    }
    let find = |report: &mut ScanReport, offset: usize, record: String, what: String| {
        report.findings.push(Finding {
            offset: offset as u64,
            record,
            what,
        });
    };
    if footer.summary_start != 0 && footer.summary_start != start as u64 && start < footer_pos {
        find(
            report,
            footer_pos,
            "Footer".into(),
            format!(
                "summary_start is {}, the summary starts at byte offset {start} (right after \
                 DataEnd)",
                footer.summary_start
            ),
        );
        trusted = false;
    }
    // The summary's records.
    let mut recs: Vec<(usize, u8)> = Vec::new();
    let mut channels: BTreeMap<u16, (String, String, u16)> = BTreeMap::new();
    let mut schema_names: BTreeMap<u16, String> = BTreeMap::new();
    let mut chunk_indexes = Vec::new();
    let mut offsets = Vec::new();
    let mut stats = None;
    let mut pos = start;
    while pos < footer_pos {
        if pos + 9 > footer_pos || le_u64(bytes, pos + 1) > (footer_pos - pos - 9) as u64 {
            find(
                report,
                pos,
                record_kind(bytes[pos]),
                format!(
                    "the record runs past the footer at byte offset {footer_pos} (a corrupted \
                     length); the rest of the summary is skipped"
                ),
            );
            trusted = false;
            break;
        }
        let op = bytes[pos];
        let len = le_u64(bytes, pos + 1) as usize;
        let body = &bytes[pos + 9..pos + 9 + len];
        recs.push((pos, op));
        match (op, mcap::read::parse_record(op, body)) {
            (0x03 | 0x04 | 0x08 | 0x0A | 0x0B | 0x0D | 0x0E, Err(e)) => {
                find(
                    report,
                    pos,
                    record_kind(op),
                    format!("cannot be parsed ({e}); skipped"),
                );
                trusted = false;
            }
            (_, Ok(Record::Schema { header, .. })) => {
                schema_names.insert(header.id, header.name);
            }
            (_, Ok(Record::Channel(c))) => {
                channels.insert(c.id, (c.topic, c.message_encoding, c.schema_id));
            }
            (_, Ok(Record::ChunkIndex(c))) => chunk_indexes.push((pos, c)),
            (_, Ok(Record::Statistics(s))) => stats = Some((pos, s)),
            (_, Ok(Record::SummaryOffset(s))) => offsets.push((pos, s)),
            (_, Ok(Record::AttachmentIndex(_) | Record::MetadataIndex(_))) => {}
            (0x01 | 0x05 | 0x06 | 0x07 | 0x0F, _) => {
                return Err(corrupt(
                    pos,
                    record_kind(op),
                    "a data-section record after DataEnd (expected the summary): the data \
                     section goes on past a DataEnd record, so messages after it would be \
                     missed"
                        .into(),
                ));
            }
            _ => {
                find(
                    report,
                    pos,
                    record_kind(op),
                    "not a record of the summary section (expected Schema, Channel, ChunkIndex, \
                     AttachmentIndex, MetadataIndex, Statistics or SummaryOffset); skipped"
                        .into(),
                );
                trusted = false;
            }
        }
        pos += 9 + len;
    }
    if !trusted {
        return Ok(());
    }
    // The footer's offsets and the summary offsets point at the summary's records.
    let first_offset = recs.iter().find(|r| r.1 == 0x0E).map(|r| r.0 as u64);
    if footer.summary_offset_start != 0 && Some(footer.summary_offset_start) != first_offset {
        find(
            report,
            footer_pos,
            "Footer".into(),
            format!(
                "summary_offset_start is {}, expected the offset of the first SummaryOffset \
                 record ({})",
                footer.summary_offset_start,
                first_offset.map_or("there is none".to_string(), |o| o.to_string())
            ),
        );
    }
    for (at, s) in offsets.iter().filter(|(_, s)| s.group_length > 0) {
        let begins = recs
            .iter()
            .any(|r| r.0 as u64 == s.group_start && r.1 == s.group_opcode);
        let ends = recs
            .iter()
            .map(|r| r.0 as u64)
            .chain([first_offset.unwrap_or(footer_pos as u64)])
            .any(|o| o == s.group_start.saturating_add(s.group_length));
        if !begins || !ends {
            find(
                report,
                *at,
                "SummaryOffset".into(),
                format!(
                    "the group of {} records at byte offset {} ({} bytes) is not where the \
                     summary has them",
                    record_kind(s.group_opcode),
                    s.group_start,
                    s.group_length
                ),
            );
        }
    }
    for (at, c) in &chunk_indexes {
        let found = chunk_offsets
            .iter()
            .any(|&(o, l)| o as u64 == c.chunk_start_offset && l as u64 == c.chunk_length);
        let skipped = report
            .findings
            .iter()
            .any(|f| f.offset == c.chunk_start_offset && f.record.starts_with("unknown"));
        if !found && !skipped {
            find(
                report,
                *at,
                "ChunkIndex".into(),
                format!(
                    "points at a chunk of {} bytes at byte offset {}, where the data section \
                     has none",
                    c.chunk_length, c.chunk_start_offset
                ),
            );
        }
    }
    for (id, (topic, enc, schema_id)) in &channels {
        if let Some((t, e, s)) = &st.channels[*id as usize] {
            let schema = schema_names.get(schema_id).cloned().unwrap_or_default();
            if t != topic || e != enc || *s != schema {
                return Err(corrupt(
                    footer_pos,
                    "Channel".into(),
                    format!(
                        "channel {id} is {topic} ({schema}, {enc}) in the summary but {t} ({s}, \
                         {e}) in the data section; one of them is corrupted"
                    ),
                ));
            }
        }
    }
    let Some((at, stats)) = stats else {
        return Ok(());
    };
    let mut ids: Vec<u16> = stats.channel_message_counts.keys().copied().collect();
    ids.extend(st.read.keys().copied());
    ids.sort_unstable();
    ids.dedup();
    let mut missing = 0u64;
    for id in ids {
        let want = stats.channel_message_counts.get(&id).copied().unwrap_or(0);
        let got = st.read.get(&id).copied().unwrap_or(0) + st.lost.get(&id).copied().unwrap_or(0);
        if got > want {
            return Err(corrupt(
                at,
                "Statistics".into(),
                format!(
                    "the statistics count {want} messages on channel {id}, the data section \
                     has {got}; one of them is corrupted"
                ),
            ));
        }
        if got < want {
            find(
                report,
                at,
                "Statistics".into(),
                format!(
                    "the statistics count {want} messages on channel {id}, the data section \
                     has {got}: {} messages lost",
                    want - got
                ),
            );
            *st.lost.entry(id).or_default() += want - got;
            missing += want - got;
        }
    }
    if missing > 0 {
        *report.lost.entry(lost::NOT_FOUND.into()).or_default() += missing;
    }
    let total: u64 = stats.channel_message_counts.values().sum();
    if stats.message_count != total {
        find(
            report,
            at,
            "Statistics".into(),
            format!(
                "message_count is {}, its channel counts add up to {total}",
                stats.message_count
            ),
        );
    }
    // With every channel counted, skipped bytes are accounted for.
    uncounted.clear();
    Ok(())
}

/// What the summary says before the data section is walked: the channels of each chunk (the
/// keys of its ChunkIndex's `message_index_offsets`) and every channel the file has, so that
/// a chunk holding only unwanted channels is left compressed.
pub(super) struct ChunkMap {
    /// Chunk start offset -> the channel ids with messages in it.
    by_offset: BTreeMap<u64, Vec<u16>>,
    /// The summary's channel ids: a chunk is skipped only once each of them has been seen
    /// in the data section, so that no Channel record is ever inside a skipped chunk.
    channels: Vec<u16>,
    all_seen: bool,
}

impl ChunkMap {
    /// Reads the summary ahead of the walk. `None` when it cannot be trusted or has no chunk
    /// indexes (no footer, no summary, a CRC mismatch, a record that runs past the footer or
    /// does not parse): then every chunk is read, as in an unindexed file. [`summary`] checks
    /// the same records afterwards and reports what is wrong with them.
    pub(super) fn read(bytes: &[u8], footer_pos: Option<usize>) -> Option<ChunkMap> {
        let footer_pos = footer_pos?;
        let Ok(Record::Footer(footer)) =
            mcap::read::parse_record(0x02, &bytes[footer_pos + 9..footer_pos + FOOTER_LEN])
        else {
            return None;
        };
        let start = usize::try_from(footer.summary_start).ok()?;
        if start == 0 || start >= footer_pos {
            return None;
        }
        if footer.summary_crc != 0
            && crc32fast::hash(&bytes[start..footer_pos + 9 + 16]) != footer.summary_crc
        {
            return None;
        }
        let mut map = ChunkMap {
            by_offset: BTreeMap::new(),
            channels: Vec::new(),
            all_seen: false,
        };
        let mut pos = start;
        while pos < footer_pos {
            if pos + 9 > footer_pos || le_u64(bytes, pos + 1) > (footer_pos - pos - 9) as u64 {
                return None;
            }
            let op = bytes[pos];
            let len = le_u64(bytes, pos + 1) as usize;
            if op == 0x04 || op == 0x08 {
                match mcap::read::parse_record(op, &bytes[pos + 9..pos + 9 + len]) {
                    Ok(Record::Channel(c)) => map.channels.push(c.id),
                    Ok(Record::ChunkIndex(c)) => {
                        let ids = c.message_index_offsets.keys().copied().collect();
                        map.by_offset.insert(c.chunk_start_offset, ids);
                    }
                    _ => return None,
                }
            }
            pos += 9 + len;
        }
        (!map.by_offset.is_empty() && !map.channels.is_empty()).then_some(map)
    }

    /// Whether the chunk at `offset` can be left compressed: the summary lists its channels,
    /// every channel of the file has been seen, and none of its channels is wanted.
    pub(super) fn skippable(&mut self, offset: usize, st: &State, v: &dyn Visitor) -> bool {
        if !self.all_seen {
            self.all_seen = self
                .channels
                .iter()
                .all(|&id| st.channels[id as usize].is_some());
            if !self.all_seen {
                return false;
            }
        }
        self.by_offset
            .get(&(offset as u64))
            .is_some_and(|ids| !ids.is_empty() && ids.iter().all(|&c| !v.wants(c)))
    }
}
