//! After the data section: the summary and the footer, checked against what the scan saw
//! (CRC, offsets, chunk indexes, channels, the statistics' message counts).

use super::*;

/// The summary section's records, as read after the data section.
#[derive(Default)]
struct SummaryRecords {
    /// Every record: (byte offset, opcode).
    recs: Vec<(usize, u8)>,
    /// Channels by id: (topic, message encoding, schema id).
    channels: BTreeMap<u16, (String, String, u16)>,
    schema_names: BTreeMap<u16, String>,
    chunk_indexes: Vec<(usize, records::ChunkIndex)>,
    offsets: Vec<(usize, records::SummaryOffset)>,
    stats: Option<(usize, records::Statistics)>,
    /// Every record was read and parsed, and none is out of place.
    trusted: bool,
}

impl Scanner<'_, '_> {
    /// Checks the summary section (from `start`, right after DataEnd) and the footer, and
    /// counts against the statistics.
    pub(super) fn summary(&mut self, start: usize) -> Result<(), LogError> {
        let Some(footer_pos) = self.footer_pos else {
            self.finding(
                self.bytes.len(),
                "Footer",
                format!(
                    "the file ends {} bytes after DataEnd without a footer and the closing MCAP \
                     magic (the summary is cut off); the data section ends with DataEnd, so its \
                     messages were all read",
                    self.bytes.len() - start
                ),
            );
            return Ok(());
        };
        let (footer, footer_trusted) = self.footer(start, footer_pos)?;
        let summary = self.summary_records(start, footer_pos)?;
        if !footer_trusted || !summary.trusted {
            return Ok(());
        }
        self.check_offsets(&footer, footer_pos, &summary);
        self.check_chunk_indexes(&summary.chunk_indexes);
        self.check_channels(footer_pos, &summary)?;
        if let Some((at, stats)) = &summary.stats {
            self.check_statistics(*at, stats)?;
        }
        Ok(())
    }

    /// The footer, and whether the summary it describes can be used: its CRC and its
    /// `summary_start`.
    fn footer(
        &mut self,
        start: usize,
        footer_pos: usize,
    ) -> Result<(records::Footer, bool), LogError> {
        let bytes = self.bytes;
        let footer = match mcap::read::parse_record(
            op::FOOTER,
            &bytes[footer_pos + 9..footer_pos + FOOTER_LEN],
        ) {
            Ok(Record::Footer(f)) => f,
            _ => return Err(self.corrupt(footer_pos, "Footer", "cannot be parsed".into())),
        };
        let mut trusted = true;
        if footer.summary_crc != 0 {
            let calculated = crc32fast::hash(&bytes[start..footer_pos + 9 + 16]);
            if calculated != footer.summary_crc {
                self.finding(
                    footer_pos,
                    "Footer",
                    format!(
                        "the CRC-32 of the summary (bytes {start} to {}) is {calculated:08X}, \
                         the footer says {:08X}: the summary is not used",
                        footer_pos + 25,
                        footer.summary_crc
                    ),
                );
                trusted = false;
            }
        }
        if footer.summary_start != 0 && footer.summary_start != start as u64 && start < footer_pos {
            self.finding(
                footer_pos,
                "Footer",
                format!(
                    "summary_start is {}, the summary starts at byte offset {start} (right \
                     after DataEnd)",
                    footer.summary_start
                ),
            );
            trusted = false;
        }
        Ok((footer, trusted))
    }

    /// Reads the summary's records, up to the footer. A data-section record among them is an
    /// error; one that runs past the footer, does not parse or is not of the summary is a
    /// finding (and the summary is not trusted).
    fn summary_records(
        &mut self,
        start: usize,
        footer_pos: usize,
    ) -> Result<SummaryRecords, LogError> {
        let bytes = self.bytes;
        let mut out = SummaryRecords {
            trusted: true,
            ..Default::default()
        };
        let mut pos = start;
        while pos < footer_pos {
            if pos + 9 > footer_pos || le_u64(bytes, pos + 1) > (footer_pos - pos - 9) as u64 {
                self.finding(
                    pos,
                    record_kind(bytes[pos]),
                    format!(
                        "the record runs past the footer at byte offset {footer_pos} (a \
                         corrupted length); the rest of the summary is skipped"
                    ),
                );
                out.trusted = false;
                break;
            }
            let opcode = bytes[pos];
            let len = le_u64(bytes, pos + 1) as usize;
            let body = &bytes[pos + 9..pos + 9 + len];
            out.recs.push((pos, opcode));
            match (opcode, mcap::read::parse_record(opcode, body)) {
                (
                    op::SCHEMA
                    | op::CHANNEL
                    | op::CHUNK_INDEX
                    | op::ATTACHMENT_INDEX
                    | op::STATISTICS
                    | op::METADATA_INDEX
                    | op::SUMMARY_OFFSET,
                    Err(e),
                ) => {
                    self.finding(
                        pos,
                        record_kind(opcode),
                        format!("cannot be parsed ({e}); skipped"),
                    );
                    out.trusted = false;
                }
                (_, Ok(Record::Schema { header, .. })) => {
                    out.schema_names.insert(header.id, header.name);
                }
                (_, Ok(Record::Channel(c))) => {
                    out.channels
                        .insert(c.id, (c.topic, c.message_encoding, c.schema_id));
                }
                (_, Ok(Record::ChunkIndex(c))) => out.chunk_indexes.push((pos, c)),
                (_, Ok(Record::Statistics(s))) => out.stats = Some((pos, s)),
                (_, Ok(Record::SummaryOffset(s))) => out.offsets.push((pos, s)),
                (_, Ok(Record::AttachmentIndex(_) | Record::MetadataIndex(_))) => {}
                (op::HEADER | op::MESSAGE | op::CHUNK | op::MESSAGE_INDEX | op::DATA_END, _) => {
                    return Err(self.corrupt(
                        pos,
                        record_kind(opcode),
                        "a data-section record after DataEnd (expected the summary): the data \
                         section goes on past a DataEnd record, so messages after it would be \
                         missed"
                            .into(),
                    ));
                }
                _ => {
                    self.finding(
                        pos,
                        record_kind(opcode),
                        "not a record of the summary section (expected Schema, Channel, \
                         ChunkIndex, AttachmentIndex, MetadataIndex, Statistics or \
                         SummaryOffset); skipped"
                            .into(),
                    );
                    out.trusted = false;
                }
            }
            pos += 9 + len;
        }
        Ok(out)
    }

    /// The footer's `summary_offset_start` and the SummaryOffset records point at the
    /// summary's records.
    fn check_offsets(
        &mut self,
        footer: &records::Footer,
        footer_pos: usize,
        summary: &SummaryRecords,
    ) {
        let recs = &summary.recs;
        let first_offset = recs
            .iter()
            .find(|r| r.1 == op::SUMMARY_OFFSET)
            .map(|r| r.0 as u64);
        if footer.summary_offset_start != 0 && Some(footer.summary_offset_start) != first_offset {
            self.finding(
                footer_pos,
                "Footer",
                format!(
                    "summary_offset_start is {}, expected the offset of the first SummaryOffset \
                     record ({})",
                    footer.summary_offset_start,
                    first_offset.map_or("there is none".to_string(), |o| o.to_string())
                ),
            );
        }
        for (at, s) in summary.offsets.iter().filter(|(_, s)| s.group_length > 0) {
            let begins = recs
                .iter()
                .any(|r| r.0 as u64 == s.group_start && r.1 == s.group_opcode);
            let ends = recs
                .iter()
                .map(|r| r.0 as u64)
                .chain([first_offset.unwrap_or(footer_pos as u64)])
                .any(|o| o == s.group_start.saturating_add(s.group_length));
            if !begins || !ends {
                self.finding(
                    *at,
                    "SummaryOffset",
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
    }

    /// Every ChunkIndex points at a chunk of the data section (or at a record skipped for its
    /// unknown opcode).
    fn check_chunk_indexes(&mut self, chunk_indexes: &[(usize, records::ChunkIndex)]) {
        for (at, c) in chunk_indexes {
            let found = self
                .chunk_offsets
                .iter()
                .any(|&(o, l)| o as u64 == c.chunk_start_offset && l as u64 == c.chunk_length);
            let skipped = self
                .report
                .findings
                .iter()
                .any(|f| f.offset == c.chunk_start_offset && f.record.starts_with("unknown"));
            if !found && !skipped {
                self.finding(
                    *at,
                    "ChunkIndex",
                    format!(
                        "points at a chunk of {} bytes at byte offset {}, where the data \
                         section has none",
                        c.chunk_length, c.chunk_start_offset
                    ),
                );
            }
        }
    }

    /// The summary's channels are the data section's: a difference is an error. The summary
    /// need not repeat the schemas (the spec makes that optional): a channel's schema is
    /// compared by id, and by name too where the summary has the schema.
    fn check_channels(&self, footer_pos: usize, summary: &SummaryRecords) -> Result<(), LogError> {
        for (id, (topic, enc, schema_id)) in &summary.channels {
            let Some(d) = &self.st.channels[*id as usize] else {
                continue;
            };
            let name = summary.schema_names.get(schema_id);
            let same = d.topic == *topic
                && d.message_encoding == *enc
                && d.schema_id == *schema_id
                && name.is_none_or(|n| *n == d.schema_name);
            if !same {
                let shown = |sid: u16, name: Option<&String>| match (sid, name) {
                    (0, _) => "no schema".to_string(),
                    (s, Some(n)) => format!("schema {s} `{n}`"),
                    (s, None) => format!("schema {s}"),
                };
                return Err(self.corrupt(
                    footer_pos,
                    "Channel",
                    format!(
                        "channel {id} is {topic} ({}, {enc}) in the summary but {} ({}, {}) in \
                         the data section; one of them is corrupted",
                        shown(*schema_id, name),
                        d.topic,
                        shown(d.schema_id, Some(&d.schema_name)),
                        d.message_encoding
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The statistics' message counts per channel against the messages read plus those
    /// counted lost: a shortfall is lost messages, a surplus an error. With every channel
    /// counted, the skipped bytes are accounted for.
    fn check_statistics(&mut self, at: usize, stats: &records::Statistics) -> Result<(), LogError> {
        let mut ids: Vec<u16> = stats.channel_message_counts.keys().copied().collect();
        ids.extend(self.st.read.keys().copied());
        ids.sort_unstable();
        ids.dedup();
        let mut missing = 0u64;
        for id in ids {
            let want = stats.channel_message_counts.get(&id).copied().unwrap_or(0);
            let got = self.st.read.get(&id).copied().unwrap_or(0)
                + self.st.lost.get(&id).copied().unwrap_or(0);
            if got > want {
                return Err(self.corrupt(
                    at,
                    "Statistics",
                    format!(
                        "the statistics count {want} messages on channel {id}, the data section \
                         has {got}; one of them is corrupted"
                    ),
                ));
            }
            if got < want {
                self.finding(
                    at,
                    "Statistics",
                    format!(
                        "the statistics count {want} messages on channel {id}, the data section \
                         has {got}: {} messages lost",
                        want - got
                    ),
                );
                *self.st.lost.entry(id).or_default() += want - got;
                missing += want - got;
            }
        }
        if missing > 0 {
            *self.report.lost.entry(lost::NOT_FOUND.into()).or_default() += missing;
        }
        let total: u64 = stats.channel_message_counts.values().sum();
        if stats.message_count != total {
            self.finding(
                at,
                "Statistics",
                format!(
                    "message_count is {}, its channel counts add up to {total}",
                    stats.message_count
                ),
            );
        }
        self.uncounted.clear();
        Ok(())
    }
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
    /// The summary's Schema and Channel records, `(byte offset, opcode, content length)`:
    /// the channels a damaged chunk defined are defined from them.
    pub(super) definitions: Vec<(usize, u8, usize)>,
}

impl ChunkMap {
    /// Reads the summary ahead of the walk. `None` when it cannot be trusted or has no chunk
    /// indexes (no footer, no summary, a CRC mismatch, a record that runs past the footer or
    /// does not parse): then every chunk is read, as in an unindexed file. [`Scanner::summary`] checks
    /// the same records afterwards and reports what is wrong with them.
    pub(super) fn read(bytes: &[u8], footer_pos: Option<usize>) -> Option<ChunkMap> {
        let footer_pos = footer_pos?;
        let Ok(Record::Footer(footer)) =
            mcap::read::parse_record(op::FOOTER, &bytes[footer_pos + 9..footer_pos + FOOTER_LEN])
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
            definitions: Vec::new(),
        };
        let mut pos = start;
        while pos < footer_pos {
            if pos + 9 > footer_pos || le_u64(bytes, pos + 1) > (footer_pos - pos - 9) as u64 {
                return None;
            }
            let opcode = bytes[pos];
            let len = le_u64(bytes, pos + 1) as usize;
            if opcode == op::SCHEMA || opcode == op::CHANNEL {
                map.definitions.push((pos, opcode, len));
            }
            if opcode == op::CHANNEL || opcode == op::CHUNK_INDEX {
                match mcap::read::parse_record(opcode, &bytes[pos + 9..pos + 9 + len]) {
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
