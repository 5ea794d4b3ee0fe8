//! The data section, record by record: [`Scanner::walk`] reads each top-level record's
//! header and hands its body to the method for its kind (chunk, message index, data end,
//! footer, the other records MCAP defines, an unknown opcode), matched by the mcap crate's
//! names for the opcodes ([`mcap::records::op`]).

use super::*;

/// What reading one record left for the walk to do.
enum Walked {
    /// The record was read: its bytes count towards the data section's CRC.
    Read,
    /// A chunk left compressed: its bytes were not touched.
    LeftCompressed,
    /// DataEnd: the data section is over.
    DataEnd,
}

impl Scanner<'_, '_> {
    /// Walks the data section to its end; returns where the summary starts when the data
    /// section ends with a DataEnd record.
    pub(super) fn walk(&mut self) -> Result<Option<usize>, LogError> {
        while let Some((opcode, len)) = self.next_record()? {
            let bytes = self.bytes;
            let end = self.pos + 9 + len;
            let body = &bytes[self.pos + 9..end];
            // A chunk's context lasts through its message indexes (and records skipped among them).
            if opcode != op::MESSAGE_INDEX && is_known(opcode) {
                self.close_chunk();
            }
            let skipped_before = self.after_skip.take();
            let walked = match opcode {
                op::CHUNK => self.chunk(body)?,
                op::MESSAGE_INDEX => self.message_index(body, skipped_before),
                op::DATA_END => self.data_end(body)?,
                op::FOOTER => return Err(self.footer_in_data()),
                // Attachments are not read (nothing here uses them), so not parsed either.
                op::ATTACHMENT => Walked::Read,
                op::HEADER
                | op::SCHEMA
                | op::CHANNEL
                | op::MESSAGE
                | op::CHUNK_INDEX
                | op::ATTACHMENT_INDEX
                | op::STATISTICS
                | op::METADATA
                | op::METADATA_INDEX
                | op::SUMMARY_OFFSET => self.other_record(opcode, body)?,
                _ => self.unknown_record(opcode, len),
            };
            match walked {
                Walked::DataEnd => return Ok(Some(end)),
                Walked::LeftCompressed => self.pos = end,
                Walked::Read => {
                    if let Some(c) = self.data_crc.as_mut() {
                        c.update(&bytes[self.pos..end]);
                    }
                    self.pos = end;
                    if self.pos - self.last_progress > (1 << 20) {
                        self.v.progress(self.pos as u64);
                        self.last_progress = self.pos;
                    }
                }
            }
        }
        Ok(None)
    }

    /// The opcode and content length of the record at `pos`, or `None` where the data
    /// section ends without a DataEnd record (the file is cut short, or the footer follows).
    fn next_record(&mut self) -> Result<Option<(u8, usize)>, LogError> {
        let pos = self.pos;
        if pos + 9 > self.limit {
            self.no_data_end()?;
            return Ok(None);
        }
        let opcode = self.bytes[pos];
        let len = le_u64(self.bytes, pos + 1);
        if len > (self.limit - pos - 9) as u64 {
            if let Some(f) = self.footer_pos {
                return Err(self.corrupt(
                    pos,
                    record_kind(opcode),
                    format!(
                        "the record claims {len} bytes, which runs past the footer at byte \
                         offset {f}; the file is complete (it ends with a footer and the MCAP \
                         magic), so this length is corrupted, not a truncation"
                    ),
                ));
            }
            self.report.truncated_at = Some(pos as u64);
            return Ok(None);
        }
        Ok(Some((opcode, len as usize)))
    }

    /// The records end with no room for another: at the footer (a data section without
    /// DataEnd), else where the file is cut short.
    fn no_data_end(&mut self) -> Result<(), LogError> {
        let pos = self.pos;
        let Some(f) = self.footer_pos else {
            self.report.truncated_at = Some(pos as u64);
            return Ok(());
        };
        if pos != f {
            return Err(self.corrupt(
                pos,
                "DataEnd",
                format!(
                    "{} bytes before the footer at byte offset {f} are not a record (expected a \
                     DataEnd record)",
                    f - pos
                ),
            ));
        }
        self.close_chunk();
        self.finding(
            pos,
            "Footer",
            "the data section has no DataEnd record (expected one before the footer), so its \
             CRC cannot be checked"
                .into(),
        );
        Ok(())
    }

    /// A chunk: read (decompressed, its CRC checked, its records passed on), or left
    /// compressed when it holds only channels the visitor does not want.
    fn chunk(&mut self, body: &[u8]) -> Result<Walked, LogError> {
        let pos = self.pos;
        let record = mcap::read::parse_record(op::CHUNK, body)
            .map_err(|e| self.corrupt(pos, "Chunk", format!("cannot be parsed: {e}")))?;
        let Record::Chunk { header, data } = record else {
            return Err(self.corrupt(pos, "Chunk", "is not a chunk".into()));
        };
        self.report.chunks += 1;
        self.chunk_offsets.push((pos, 9 + body.len()));
        if !self.report.compression.contains(&header.compression) {
            self.report.compression.push(header.compression.clone());
        }
        let mut seen = ChunkSeen::new(pos);
        if self
            .chunk_map
            .as_mut()
            .is_some_and(|m| m.skippable(pos, &self.st, &*self.v))
        {
            // Its bytes are never touched: not decompressed, not checksummed (so the data
            // section's CRC cannot be checked either).
            self.report.chunks_skipped += 1;
            seen.unread = true;
            self.chunk = Some(seen);
            self.data_crc = None;
            return Ok(Walked::LeftCompressed);
        }
        let records = match decompress_chunk(self.path, pos, &header, &data, &mut self.chunk_buf) {
            Ok(r) => r,
            Err(e) => return Ok(self.damaged_chunk(seen, e)),
        };
        walk_chunk(
            self.path,
            pos,
            records,
            &mut self.st,
            &mut self.report,
            &mut seen,
            &mut *self.v,
        )?;
        seen.matched = vec![false; seen.messages.len()];
        self.chunk = Some(seen);
        Ok(Walked::Read)
    }

    /// A chunk that does not decompress or fails its CRC: a finding, and its messages lost,
    /// counted by its message indexes (else by the statistics; else the scan fails, as for
    /// any bytes skipped uncounted). Channels the summary has but the data section has not
    /// defined yet are defined from the summary: the damaged chunk may have held their
    /// Channel records. Its bytes still count towards DataEnd's CRC.
    fn damaged_chunk(&mut self, mut seen: ChunkSeen, e: LogError) -> Walked {
        let what = match e {
            LogError::BadChunkCrc {
                saved, calculated, ..
            } => format!(
                "the CRC-32 of its decompressed data is {calculated:08X}, the chunk says \
                 {saved:08X}"
            ),
            LogError::Mcap { what, .. } => what,
            e => e.to_string(),
        };
        self.finding(
            seen.offset,
            "Chunk",
            format!("{what}; the chunk is skipped and its messages are lost"),
        );
        let k = self.report.findings.len() - 1;
        self.uncounted.push(k);
        seen.unread = true;
        seen.damaged = true;
        seen.finding = Some(k);
        self.chunk = Some(seen);
        self.define_summary_channels();
        Walked::Read
    }

    /// Defines, from the summary's Schema and Channel records, the channels the data section
    /// has not defined (each whose schema is known: in the summary or defined already).
    fn define_summary_channels(&mut self) {
        let Some(defs) = self.chunk_map.as_ref().map(|m| m.definitions.clone()) else {
            return;
        };
        for (at, opcode, len) in defs {
            let body = &self.bytes[at + 9..at + 9 + len];
            let Ok(rec) = mcap::read::parse_record(opcode, body) else {
                continue;
            };
            let defined = match &rec {
                Record::Schema { header, .. } => self.st.schemas[header.id as usize].is_some(),
                Record::Channel(c) => {
                    self.st.channels[c.id as usize].is_some()
                        || (c.schema_id != 0 && self.st.schemas[c.schema_id as usize].is_none())
                }
                _ => true,
            };
            if !defined {
                // Cannot fail: the channel's schema is defined.
                let _ = handle(
                    self.path,
                    at,
                    rec,
                    &mut self.st,
                    &mut self.report,
                    &mut *self.v,
                );
            }
        }
    }

    /// A message index: checked against the chunk before it, or counting the messages of a
    /// chunk left compressed or skipped. `skipped_before`: the previous record was skipped
    /// (its finding).
    fn message_index(&mut self, body: &[u8], skipped_before: Option<usize>) -> Walked {
        let pos = self.pos;
        let idx = match mcap::read::parse_record(op::MESSAGE_INDEX, body) {
            Ok(Record::MessageIndex(idx)) => idx,
            other => {
                let e = match other {
                    Err(e) => e.to_string(),
                    Ok(_) => "not a message index".to_string(),
                };
                self.finding(
                    pos,
                    "MessageIndex",
                    format!("cannot be parsed ({e}); skipped"),
                );
                if let Some(c) = self.chunk.as_mut() {
                    // The chunk's messages cannot all be checked against its index.
                    c.indexed = true;
                }
                return Walked::Read;
            }
        };
        // After a skipped record, an index that fits nothing of the open chunk is that of the
        // skipped record: a chunk whose opcode was damaged.
        if skipped_before.is_some() && self.chunk.as_ref().is_some_and(|c| matching(&idx, c) == 0) {
            self.close_chunk();
        }
        if let Some(c) = self.chunk.as_mut().filter(|c| c.damaged) {
            // A damaged chunk: its index counts the messages lost with it.
            c.indexed = true;
            let n = idx.records.len() as u64;
            *self.report.lost.entry(lost::BAD_CHUNK.into()).or_default() += n;
            *self.st.lost.entry(idx.channel_id).or_default() += n;
            let k = c.finding;
            self.uncounted.retain(|u| Some(*u) != k);
        } else if let Some(c) = self.chunk.as_mut().filter(|c| c.unread) {
            // A chunk left compressed: its index counts its messages.
            c.indexed = true;
            let n = idx.records.len() as u64;
            self.v.skipped(idx.channel_id, n);
            *self.st.read.entry(idx.channel_id).or_default() += n;
        } else if let Some(c) = self.chunk.as_mut() {
            check_index(pos, &idx, c, &mut self.report, &mut self.st);
        } else if let Some(k) = skipped_before {
            // The skipped record was a chunk: its index counts what it held.
            let n = idx.records.len() as u64;
            *self
                .report
                .lost
                .entry(lost::SKIPPED_CHUNK.into())
                .or_default() += n;
            *self.st.lost.entry(idx.channel_id).or_default() += n;
            self.uncounted.retain(|u| *u != k);
            self.after_skip = Some(k);
        } else {
            self.finding(
                pos,
                "MessageIndex",
                format!(
                    "an index of channel {} with no chunk before it (expected message indexes \
                     only right after their chunk)",
                    idx.channel_id
                ),
            );
        }
        Walked::Read
    }

    /// DataEnd: its CRC of the data section checked (unless a chunk was left unread).
    fn data_end(&mut self, body: &[u8]) -> Result<Walked, LogError> {
        let pos = self.pos;
        let record = mcap::read::parse_record(op::DATA_END, body)
            .map_err(|e| self.corrupt(pos, "DataEnd", format!("cannot be parsed: {e}")))?;
        if let Record::DataEnd(d) = record {
            let calculated = self.data_crc.clone().map(|c| c.finalize());
            let calculated = calculated.unwrap_or(d.data_section_crc);
            if d.data_section_crc != 0 && d.data_section_crc != calculated {
                self.finding(
                    pos,
                    "DataEnd",
                    format!(
                        "the CRC-32 of the {pos} bytes before it is {calculated:08X}, DataEnd \
                         says {:08X}: some byte of the data section changed",
                        d.data_section_crc
                    ),
                );
            }
        }
        Ok(Walked::DataEnd)
    }

    /// A footer before the end of the file: what follows it is not the MCAP.
    fn footer_in_data(&self) -> LogError {
        self.corrupt(
            self.pos,
            "Footer",
            format!(
                "a footer in the data section, {} bytes before the end of the file (expected the \
                 data section to end with a DataEnd record, and the footer to be the last \
                 record)",
                self.bytes.len() - self.pos
            ),
        )
    }

    /// Any other record MCAP defines: the header's profile, schemas, channels and messages
    /// outside chunks; the summary's records in the data section are parsed and ignored.
    fn other_record(&mut self, opcode: u8, body: &[u8]) -> Result<Walked, LogError> {
        let pos = self.pos;
        let rec = mcap::read::parse_record(opcode, body).map_err(|e| {
            self.corrupt(pos, record_kind(opcode), format!("cannot be parsed: {e}"))
        })?;
        match rec {
            Record::Header(h) => self.report.profile = h.profile,
            rec => handle(
                self.path,
                pos,
                rec,
                &mut self.st,
                &mut self.report,
                &mut *self.v,
            )?,
        }
        Ok(Walked::Read)
    }

    /// An opcode MCAP does not define: skipped, a finding whose lost messages are counted
    /// only if a message index or the statistics account for them.
    fn unknown_record(&mut self, opcode: u8, len: usize) -> Walked {
        self.finding(
            self.pos,
            record_kind(opcode),
            format!(
                "a record of {} bytes with an opcode MCAP does not define; skipped",
                9 + len
            ),
        );
        let k = self.report.findings.len() - 1;
        self.uncounted.push(k);
        self.after_skip = Some(k);
        Walked::Read
    }
}
