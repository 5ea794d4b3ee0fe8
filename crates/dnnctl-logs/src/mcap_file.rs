//! The flight writer's MCAP file, written record by record on the writer's thread, with
//! whole chunks ([`crate::mcap_chunk`]) each compressed in one zstd call.
//!
//! The layout is the one the `mcap` crate's writer gave the same calls (so readers see what
//! they saw before): magic, header, a first chunk with the schemas and channels, the
//! metadata record, the chunks of messages each followed by its message indexes, data end
//! (with the data section's CRC-32), then the summary (schemas, channels, statistics, chunk
//! indexes, metadata indexes, summary offsets), the footer (with the summary's CRC-32) and
//! the magic again. Every chunk carries the CRC-32 of its uncompressed records. The record
//! bodies are the `mcap` crate's own types, serialized by its `binrw` derivations; only the
//! message records are laid out here (in `mcap_chunk`, 31 bytes before each payload).

use std::collections::BTreeMap;
use std::io::{BufWriter, Cursor, Write};
use std::path::{Path, PathBuf};

use binrw::BinWrite;
use dnnctl_io::AtomicFile;
use mcap::records::{
    op, Channel, ChunkHeader, ChunkIndex, DataEnd, Header, MessageIndex, MessageIndexEntry,
    Metadata, MetadataIndex, SchemaHeader, Statistics, SummaryOffset,
};

use crate::mcap_chunk::{Chunk, RECORD_HEAD_BYTES};
use crate::writeback::Writeback;
use crate::LogError;

/// The file being written: where it is, what the summary will need.
pub(crate) struct McapFile {
    path: PathBuf,
    out: BufWriter<AtomicFile>,
    /// The file's data sent to disk while the rest is written.
    writeback: Writeback,
    /// Bytes written so far: the next record's offset.
    position: u64,
    /// CRC-32 of the section being written (the data section, then the summary).
    crc: crc32fast::Hasher,
    zstd: zstd::bulk::Compressor<'static>,
    /// Buffers kept from chunk to chunk: the compressed records, one record's body.
    compressed: Vec<u8>,
    body: Vec<u8>,
    /// The schemas and channels, in the first chunk (until the first chunk of messages or
    /// the metadata), and their record bodies again for the summary.
    definitions: Chunk,
    schemas: Vec<Vec<u8>>,
    channels: Vec<Vec<u8>>,
    chunk_indexes: Vec<ChunkIndex>,
    metadata_indexes: Vec<MetadataIndex>,
    /// Message index entries of the chunk being written, per channel (kept, emptied).
    per_channel: BTreeMap<u16, Vec<MessageIndexEntry>>,
    stats: Statistics,
}

impl McapFile {
    /// Starts the file in `out` with the magic and a header of `profile` and `library`,
    /// its chunks compressed at zstd `level`.
    pub(crate) fn create(
        path: &Path,
        mut out: AtomicFile,
        profile: &str,
        library: &str,
        level: i32,
    ) -> Result<Self, LogError> {
        let zstd = zstd::bulk::Compressor::new(level)
            .map_err(|e| LogError::io(path, "setting up the zstd compressor", e))?;
        let writeback = Writeback::start(out.as_file_mut());
        let mut file = McapFile {
            path: path.to_path_buf(),
            writeback,
            // The compressed chunks (about 200 kB each) go past this buffer, straight to
            // the file; the small records gather in it.
            out: BufWriter::with_capacity(64 << 10, out),
            position: 0,
            crc: crc32fast::Hasher::new(),
            zstd,
            compressed: Vec::new(),
            body: Vec::new(),
            definitions: Chunk::default(),
            schemas: Vec::new(),
            channels: Vec::new(),
            chunk_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            per_channel: BTreeMap::new(),
            stats: Statistics::default(),
        };
        file.put(mcap::MAGIC)?;
        let header = Header {
            profile: profile.into(),
            library: library.into(),
        };
        file.record(op::HEADER, &header)?;
        Ok(file)
    }

    /// Adds a schema (ids count from 1, as the `mcap` crate's do) and returns its id.
    pub(crate) fn add_schema(
        &mut self,
        name: &str,
        encoding: &str,
        data: &[u8],
    ) -> Result<u16, LogError> {
        let id = self.schemas.len() as u16 + 1;
        let header = SchemaHeader {
            id,
            name: name.into(),
            encoding: encoding.into(),
        };
        self.serialize(&header)?;
        let mut body = std::mem::take(&mut self.body);
        body.extend_from_slice(&(data.len() as u32).to_le_bytes());
        body.extend_from_slice(data);
        self.definitions.push_record(op::SCHEMA, &body);
        self.schemas.push(body);
        self.stats.schema_count += 1;
        Ok(id)
    }

    /// Adds a channel of `schema_id` without channel metadata and returns its id.
    pub(crate) fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
    ) -> Result<u16, LogError> {
        let id = self.channels.len() as u16 + 1;
        let channel = Channel {
            id,
            schema_id,
            topic: topic.into(),
            message_encoding: message_encoding.into(),
            metadata: BTreeMap::new(),
        };
        self.serialize(&channel)?;
        let body = std::mem::take(&mut self.body);
        self.definitions.push_record(op::CHANNEL, &body);
        self.channels.push(body);
        self.stats.channel_count += 1;
        Ok(id)
    }

    /// Writes a metadata record (after the chunk of schemas and channels).
    pub(crate) fn write_metadata(&mut self, metadata: &Metadata) -> Result<(), LogError> {
        self.write_definitions()?;
        let offset = self.position;
        self.record(op::METADATA, metadata)?;
        self.metadata_indexes.push(MetadataIndex {
            offset,
            length: self.position - offset,
            name: metadata.name.clone(),
        });
        self.stats.metadata_count += 1;
        Ok(())
    }

    fn write_definitions(&mut self) -> Result<(), LogError> {
        let definitions = std::mem::take(&mut self.definitions);
        self.write_chunk(&definitions)
    }

    /// Writes `chunk` (nothing if it is empty) compressed, and its message indexes.
    pub(crate) fn write_chunk(&mut self, chunk: &Chunk) -> Result<(), LogError> {
        if !self.definitions.is_empty() {
            self.write_definitions()?;
        }
        if chunk.is_empty() {
            return Ok(());
        }
        let records = chunk.records();
        self.compressed.clear();
        self.compressed
            .reserve(zstd::zstd_safe::compress_bound(records.len()));
        self.zstd
            .compress_to_buffer(records, &mut self.compressed)
            .map_err(|e| LogError::io(&self.path, "compressing a chunk", e))?;
        let times = chunk.index().iter().map(|e| e.log_time);
        let (start, end) = (times.clone().min().unwrap_or(0), times.max().unwrap_or(0));
        let header = ChunkHeader {
            message_start_time: start,
            message_end_time: end,
            uncompressed_size: records.len() as u64,
            uncompressed_crc: crc32fast::hash(records),
            compression: "zstd".into(),
            compressed_size: self.compressed.len() as u64,
        };
        let chunk_start_offset = self.position;
        self.serialize(&header)?;
        let body_bytes = (self.body.len() + self.compressed.len()) as u64;
        self.put_head(op::CHUNK, body_bytes)?;
        let body = std::mem::take(&mut self.body);
        self.put(&body)?;
        self.body = body;
        let compressed = std::mem::take(&mut self.compressed);
        self.put(&compressed)?;
        self.compressed = compressed;
        self.writeback.wrote(self.position);
        let chunk_length = self.position - chunk_start_offset;
        let message_index_start = self.position;
        let message_index_offsets = self.write_message_indexes(chunk)?;
        self.chunk_indexes.push(ChunkIndex {
            message_start_time: start,
            message_end_time: end,
            chunk_start_offset,
            chunk_length,
            message_index_offsets,
            message_index_length: self.position - message_index_start,
            compression: header.compression,
            compressed_size: header.compressed_size,
            uncompressed_size: header.uncompressed_size,
        });
        self.count_messages(chunk, start, end);
        Ok(())
    }

    /// The message index records of `chunk`, one per channel with messages in it, in
    /// channel order; returns where each is.
    fn write_message_indexes(&mut self, chunk: &Chunk) -> Result<BTreeMap<u16, u64>, LogError> {
        for e in chunk.index() {
            self.per_channel
                .entry(e.channel_id)
                .or_default()
                .push(MessageIndexEntry {
                    log_time: e.log_time,
                    offset: e.offset,
                });
        }
        let mut offsets = BTreeMap::new();
        let mut per_channel = std::mem::take(&mut self.per_channel);
        for (&channel_id, entries) in per_channel.iter_mut().filter(|(_, v)| !v.is_empty()) {
            offsets.insert(channel_id, self.position);
            let index = MessageIndex {
                channel_id,
                records: std::mem::take(entries),
            };
            let written = self.record(op::MESSAGE_INDEX, &index);
            *entries = index.records;
            entries.clear();
            written?;
        }
        self.per_channel = per_channel;
        Ok(offsets)
    }

    fn count_messages(&mut self, chunk: &Chunk, start: u64, end: u64) {
        let stats = &mut self.stats;
        let messages = chunk.index().len() as u64;
        if messages > 0 {
            if stats.message_count == 0 {
                (stats.message_start_time, stats.message_end_time) = (start, end);
            }
            stats.message_start_time = stats.message_start_time.min(start);
            stats.message_end_time = stats.message_end_time.max(end);
        }
        stats.message_count += messages;
        stats.chunk_count += 1;
        for e in chunk.index() {
            *stats
                .channel_message_counts
                .entry(e.channel_id)
                .or_insert(0) += 1;
        }
    }

    /// Ends the data section, writes the summary, the footer and the closing magic, and
    /// returns the file (not yet renamed into place).
    pub(crate) fn finish(mut self) -> Result<AtomicFile, LogError> {
        self.write_definitions()?;
        let data_section_crc = std::mem::take(&mut self.crc).finalize();
        self.record(op::DATA_END, &DataEnd { data_section_crc })?;
        self.crc = crc32fast::Hasher::new();
        let summary_start = self.position;
        let offsets = self.write_summary()?;
        let summary_offset_start = self.position;
        for offset in &offsets {
            self.record(op::SUMMARY_OFFSET, offset)?;
        }
        self.put_head(op::FOOTER, 8 + 8 + 4)?;
        self.put(&summary_start.to_le_bytes())?;
        self.put(&summary_offset_start.to_le_bytes())?;
        let summary_crc = std::mem::take(&mut self.crc).finalize();
        self.put(&summary_crc.to_le_bytes())?;
        self.put(mcap::MAGIC)?;
        drop(self.writeback);
        let path = self.path;
        self.out
            .into_inner()
            .map_err(|e| LogError::io(&path, "flushing", e.into_error()))
    }

    /// The summary's groups of records; returns each group's summary offset.
    fn write_summary(&mut self) -> Result<Vec<SummaryOffset>, LogError> {
        let mut offsets = Vec::new();
        let schemas = std::mem::take(&mut self.schemas);
        let channels = std::mem::take(&mut self.channels);
        let chunk_indexes = std::mem::take(&mut self.chunk_indexes);
        let metadata_indexes = std::mem::take(&mut self.metadata_indexes);
        let stats = std::mem::take(&mut self.stats);
        self.raw_group(&mut offsets, op::SCHEMA, &schemas)?;
        self.raw_group(&mut offsets, op::CHANNEL, &channels)?;
        self.group(&mut offsets, op::STATISTICS, std::slice::from_ref(&stats))?;
        self.group(&mut offsets, op::CHUNK_INDEX, &chunk_indexes)?;
        self.group(&mut offsets, op::METADATA_INDEX, &metadata_indexes)?;
        Ok(offsets)
    }

    /// One group of the summary: a record of each of `items`, serialized.
    fn group<T>(
        &mut self,
        offsets: &mut Vec<SummaryOffset>,
        opcode: u8,
        items: &[T],
    ) -> Result<(), LogError>
    where
        T: for<'a> BinWrite<Args<'a> = ()>,
    {
        let start = self.position;
        for item in items {
            self.record(opcode, item)?;
        }
        self.push_offset(offsets, opcode, start);
        Ok(())
    }

    /// One group of the summary: a record of each of `bodies`.
    fn raw_group(
        &mut self,
        offsets: &mut Vec<SummaryOffset>,
        opcode: u8,
        bodies: &[Vec<u8>],
    ) -> Result<(), LogError> {
        let start = self.position;
        for body in bodies {
            self.raw_record(opcode, body)?;
        }
        self.push_offset(offsets, opcode, start);
        Ok(())
    }

    /// The summary offset of the group that started at `group_start` (none if it is empty).
    fn push_offset(&self, offsets: &mut Vec<SummaryOffset>, group_opcode: u8, group_start: u64) {
        if self.position > group_start {
            offsets.push(SummaryOffset {
                group_opcode,
                group_start,
                group_length: self.position - group_start,
            });
        }
    }

    /// Serializes `body` into `self.body` (emptied first).
    fn serialize<T>(&mut self, body: &T) -> Result<(), LogError>
    where
        T: for<'a> BinWrite<Args<'a> = ()>,
    {
        self.body.clear();
        body.write_le(&mut Cursor::new(&mut self.body))
            .map_err(|e| LogError::Mcap {
                path: self.path.clone(),
                offset: self.position,
                what: format!("encoding a record: {e}"),
            })
    }

    /// Writes a record whose body is `body`, serialized.
    fn record<T>(&mut self, opcode: u8, body: &T) -> Result<(), LogError>
    where
        T: for<'a> BinWrite<Args<'a> = ()>,
    {
        self.serialize(body)?;
        let body = std::mem::take(&mut self.body);
        let written = self.raw_record(opcode, &body);
        self.body = body;
        written
    }

    fn raw_record(&mut self, opcode: u8, body: &[u8]) -> Result<(), LogError> {
        self.put_head(opcode, body.len() as u64)?;
        self.put(body)
    }

    fn put_head(&mut self, opcode: u8, body_bytes: u64) -> Result<(), LogError> {
        let mut head = [0u8; RECORD_HEAD_BYTES];
        head[0] = opcode;
        head[1..].copy_from_slice(&body_bytes.to_le_bytes());
        self.put(&head)
    }

    /// Writes `bytes`, counted in the position and the section's CRC.
    fn put(&mut self, bytes: &[u8]) -> Result<(), LogError> {
        self.out
            .write_all(bytes)
            .map_err(|e| LogError::io(&self.path, "writing", e))?;
        self.crc.update(bytes);
        self.position += bytes.len() as u64;
        Ok(())
    }
}
