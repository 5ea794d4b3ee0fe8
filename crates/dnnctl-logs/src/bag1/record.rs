//! One ROS 1 bag record: `header_len: u32`, the header (fields `len: u32`, `name=value`),
//! `data_len: u32`, the data; read from the file (top level) or from a decompressed chunk.

use std::io::{Read, Seek, SeekFrom};

/// Longest record header accepted (a connection's message definition is in its data).
pub(super) const MAX_HEADER: u32 = 1 << 20;
/// Largest record data accepted: a chunk, compressed or not (as MCAP's `MAX_CHUNK_BYTES`).
pub(super) const MAX_DATA: u32 = 1 << 30;

/// The header fields of a record, in file order.
#[derive(Debug, Default)]
pub(super) struct Fields(Vec<(String, Vec<u8>)>);

impl Fields {
    /// Parses a header block (also the data of a connection record, which has the same form).
    pub(super) fn parse(b: &[u8]) -> Result<Fields, String> {
        let mut out = Vec::new();
        let mut i = 0usize;
        while i < b.len() {
            if b.len() - i < 4 {
                return Err(format!("a header field length is cut short at byte {i}"));
            }
            let n = u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]) as usize;
            i += 4;
            if n > b.len() - i {
                return Err(format!(
                    "a header field of {n} bytes at byte {} overruns the header of {} bytes",
                    i - 4,
                    b.len()
                ));
            }
            let f = &b[i..i + n];
            let eq = f.iter().position(|c| *c == b'=').ok_or_else(|| {
                format!(
                    "a header field at byte {} has no `=` (expected name=value)",
                    i - 4
                )
            })?;
            out.push((
                String::from_utf8_lossy(&f[..eq]).into_owned(),
                f[eq + 1..].to_vec(),
            ));
            i += n;
        }
        Ok(Fields(out))
    }

    pub(super) fn get(&self, name: &str) -> Result<&[u8], String> {
        self.0
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_slice())
            .ok_or_else(|| format!("no `{name}` field in the record header"))
    }

    fn fixed<const N: usize>(&self, name: &str) -> Result<[u8; N], String> {
        let v = self.get(name)?;
        v.try_into()
            .map_err(|_| format!("field `{name}` has {} bytes (expected {N})", v.len()))
    }

    pub(super) fn op(&self) -> Result<u8, String> {
        Ok(self.fixed::<1>("op")?[0])
    }

    pub(super) fn u32(&self, name: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.fixed(name)?))
    }

    pub(super) fn u64(&self, name: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.fixed(name)?))
    }

    pub(super) fn string(&self, name: &str) -> Result<String, String> {
        String::from_utf8(self.get(name)?.to_vec())
            .map_err(|_| format!("field `{name}` is not UTF-8"))
    }
}

/// ROS 1 `time` (u32 seconds, u32 nanoseconds) as nanoseconds.
pub(super) fn time_ns(b: [u8; 8]) -> u64 {
    let sec = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64;
    let nsec = u32::from_le_bytes([b[4], b[5], b[6], b[7]]) as u64;
    sec * 1_000_000_000 + nsec
}

/// Why a record could not be read.
#[derive(Debug)]
pub(super) enum RecError {
    /// The file ends inside it.
    Truncated,
    /// A length or header field that cannot be right.
    Bad(String),
    Io(std::io::Error),
}

/// A record at the top level of the file.
pub(super) struct Record {
    pub(super) fields: Fields,
    pub(super) data: Vec<u8>,
    /// Byte offset of the next record.
    pub(super) next: u64,
}

fn read_u32<R: Read>(r: &mut R) -> Result<u32, RecError> {
    let mut b = [0u8; 4];
    r.read_exact(&mut b).map_err(eof)?;
    Ok(u32::from_le_bytes(b))
}

fn eof(e: std::io::Error) -> RecError {
    if e.kind() == std::io::ErrorKind::UnexpectedEof {
        RecError::Truncated
    } else {
        RecError::Io(e)
    }
}

/// Reads the record at `pos` of a file of `len` bytes; `data` is read only when `with_data`.
pub(super) fn read_at<R: Read + Seek>(
    r: &mut R,
    pos: u64,
    len: u64,
    with_data: bool,
) -> Result<Record, RecError> {
    r.seek(SeekFrom::Start(pos)).map_err(RecError::Io)?;
    let hlen = read_u32(r)?;
    if hlen > MAX_HEADER {
        return if pos + 4 + hlen as u64 > len {
            Err(RecError::Truncated)
        } else {
            Err(RecError::Bad(format!(
                "a record header of {hlen} bytes (more than the {MAX_HEADER} accepted)"
            )))
        };
    }
    if pos + 4 + hlen as u64 + 4 > len {
        return Err(RecError::Truncated);
    }
    let mut h = vec![0u8; hlen as usize];
    r.read_exact(&mut h).map_err(eof)?;
    let fields = Fields::parse(&h).map_err(RecError::Bad)?;
    let dlen = read_u32(r)?;
    let next = pos + 8 + hlen as u64 + dlen as u64;
    if next > len {
        return Err(RecError::Truncated);
    }
    if dlen > MAX_DATA {
        return Err(RecError::Bad(format!(
            "record data of {dlen} bytes (more than the {MAX_DATA} accepted)"
        )));
    }
    let mut data = Vec::new();
    if with_data {
        data.resize(dlen as usize, 0);
        r.read_exact(&mut data).map_err(eof)?;
    }
    Ok(Record { fields, data, next })
}

/// The record at byte `i` of a decompressed chunk: its fields, its data and the next offset.
pub(super) fn parse_in(b: &[u8], i: usize) -> Result<(Fields, &[u8], usize), String> {
    let u32_at = |at: usize| -> Result<usize, String> {
        b.get(at..at + 4)
            .map(|x| u32::from_le_bytes([x[0], x[1], x[2], x[3]]) as usize)
            .ok_or_else(|| format!("a record length at byte {at} is cut short"))
    };
    let hlen = u32_at(i)?;
    let h_end = (i + 4)
        .checked_add(hlen)
        .filter(|e| *e + 4 <= b.len())
        .ok_or_else(|| format!("a record header of {hlen} bytes at byte {i} overruns the chunk"))?;
    let fields = Fields::parse(&b[i + 4..h_end])?;
    let dlen = u32_at(h_end)?;
    let d_end = (h_end + 4)
        .checked_add(dlen)
        .filter(|e| *e <= b.len())
        .ok_or_else(|| format!("record data of {dlen} bytes at byte {i} overruns the chunk"))?;
    Ok((fields, &b[h_end + 4..d_end], d_end))
}
