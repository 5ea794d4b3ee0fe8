//! One MCAP chunk built whole in memory: its records back to back in one buffer (the chunk's
//! uncompressed content, byte for byte as the file holds it once decompressed) and each
//! message's index entry. The caller encodes message payloads straight into the buffer; the
//! writer's thread ([`crate::mcap_file`]) compresses the buffer in one zstd call.
//!
//! Why not the `mcap` crate's writer for the chunks: its writer (0.26, the newest release)
//! feeds each message record into a zstd *stream* as it comes, so every message of `fly`'s
//! 384,000 costs a copy into zstd's window, four calls through `zio`, `zstd-safe` and
//! `ZSTD_compressStream2`, and a window that wraps (zstd's slower `extDict` path): 15 to 20 %
//! of `fly`'s cycles went there (docs/benchmarks.md). Built whole, nothing is copied between
//! the encoder and the compressor.

use mcap::records::{op, MessageHeader};

/// A chunk is handed to the writer once its records pass this many bytes: the `mcap`
/// crate's default chunk size (1 MiB of uncompressed records).
pub(crate) const CHUNK_BYTES: usize = 1 << 20;

/// The bytes of a record before its body: the opcode and the body's length (u64).
pub(crate) const RECORD_HEAD_BYTES: usize = 1 + 8;

/// Where one message is in its chunk (a message index entry, with its channel).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct IndexEntry {
    pub(crate) channel_id: u16,
    pub(crate) log_time: u64,
    /// Offset of the message's record in the chunk's uncompressed records.
    pub(crate) offset: u64,
}

/// The records of one chunk and the index of its messages.
#[derive(Default)]
pub(crate) struct Chunk {
    records: Vec<u8>,
    index: Vec<IndexEntry>,
}

impl Chunk {
    /// Starts a message record (opcode, a length [`Chunk::end_message`] sets, the header) and
    /// returns the buffer to append its payload to; hand it back with `end_message`.
    pub(crate) fn begin_message(&mut self, header: &MessageHeader) -> Vec<u8> {
        let mut records = std::mem::take(&mut self.records);
        self.index.push(IndexEntry {
            channel_id: header.channel_id,
            log_time: header.log_time,
            offset: records.len() as u64,
        });
        records.push(op::MESSAGE);
        records.extend_from_slice(&0u64.to_le_bytes());
        records.extend_from_slice(&header.channel_id.to_le_bytes());
        records.extend_from_slice(&header.sequence.to_le_bytes());
        records.extend_from_slice(&header.log_time.to_le_bytes());
        records.extend_from_slice(&header.publish_time.to_le_bytes());
        records
    }

    /// Takes back the buffer of [`Chunk::begin_message`], the payload appended, and writes
    /// the record's length.
    pub(crate) fn end_message(&mut self, mut records: Vec<u8>) {
        let start = self.index.last().map_or(0, |e| e.offset as usize);
        let body_bytes = (records.len() - start - RECORD_HEAD_BYTES) as u64;
        records[start + 1..start + RECORD_HEAD_BYTES].copy_from_slice(&body_bytes.to_le_bytes());
        self.records = records;
    }

    /// Appends a record that is not a message (the schemas and channels).
    pub(crate) fn push_record(&mut self, opcode: u8, body: &[u8]) {
        self.records.push(opcode);
        self.records
            .extend_from_slice(&(body.len() as u64).to_le_bytes());
        self.records.extend_from_slice(body);
    }

    pub(crate) fn records(&self) -> &[u8] {
        &self.records
    }

    pub(crate) fn index(&self) -> &[IndexEntry] {
        &self.index
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    pub(crate) fn is_full(&self) -> bool {
        self.records.len() >= CHUNK_BYTES
    }

    /// Empties the chunk, keeping its buffers.
    pub(crate) fn clear(&mut self) {
        self.records.clear();
        self.index.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_message_record_is_laid_out_as_the_mcap_spec_says() {
        let mut chunk = Chunk::default();
        chunk.push_record(op::SCHEMA, b"abc");
        let header = MessageHeader {
            channel_id: 0x0102,
            sequence: 7,
            log_time: 11,
            publish_time: 13,
        };
        let mut buf = chunk.begin_message(&header);
        buf.extend_from_slice(b"payload");
        chunk.end_message(buf);
        let r = chunk.records();
        assert_eq!(
            &r[..12],
            &[op::SCHEMA, 3, 0, 0, 0, 0, 0, 0, 0, b'a', b'b', b'c']
        );
        let m = &r[12..];
        assert_eq!(m[0], op::MESSAGE);
        assert_eq!(u64::from_le_bytes(m[1..9].try_into().unwrap()), 22 + 7);
        assert_eq!(&m[9..11], &[0x02, 0x01]);
        assert_eq!(u32::from_le_bytes(m[11..15].try_into().unwrap()), 7);
        assert_eq!(u64::from_le_bytes(m[15..23].try_into().unwrap()), 11);
        assert_eq!(u64::from_le_bytes(m[23..31].try_into().unwrap()), 13);
        assert_eq!(&m[31..], b"payload");
        let entry = IndexEntry {
            channel_id: 0x0102,
            log_time: 11,
            offset: 12,
        };
        assert_eq!(chunk.index(), &[entry]);
    }
}
