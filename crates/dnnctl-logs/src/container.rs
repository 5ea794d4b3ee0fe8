//! Which container a log file is, told by its first bytes (the name does not decide), and the
//! streaming reader of each: MCAP memory-mapped and walked record by record (the pages
//! behind the walk released, so memory does not grow with the file), ROS 1 bags chunk by
//! chunk ([`crate::bag1`]), rosbag2 sqlite3 storage by a query of the wanted topics
//! ([`crate::db3`]), and a zstd-compressed rosbag2 split (`compression_mode: file`)
//! decompressed as a stream into a temporary file, then read as what it holds.

use std::path::Path;

use std::collections::BTreeMap;

use crate::{bag1, db3, mcap_in, LogError};

/// What a file's first bytes say it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    Mcap,
    /// `#ROSBAG V2.0` (any `#ROSBAG` line: other versions get an error naming theirs).
    Bag1,
    /// `SQLite format 3\0`: a rosbag2 sqlite3 storage file.
    Sqlite,
    /// zstd frame magic `28 B5 2F FD`: a rosbag2 split with `compression_mode: file`.
    Zstd,
    /// PX4 ULog magic `ULog` `01 12 35`.
    Ulog,
    #[default]
    Unknown,
}

impl Format {
    pub fn of(b: &[u8]) -> Format {
        if b.starts_with(mcap_in::MAGIC) {
            Format::Mcap
        } else if b.starts_with(b"#ROSBAG") {
            Format::Bag1
        } else if b.starts_with(b"SQLite format 3\0") {
            Format::Sqlite
        } else if b.starts_with(&[0x28, 0xB5, 0x2F, 0xFD]) {
            Format::Zstd
        } else if b.starts_with(b"ULog\x01\x12\x35") {
            Format::Ulog
        } else {
            Format::Unknown
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Format::Mcap => "MCAP",
            Format::Bag1 => bag1::FORMAT,
            Format::Sqlite => db3::FORMAT,
            Format::Zstd => "zstd-compressed file",
            Format::Ulog => "PX4 ULog",
            Format::Unknown => "unknown",
        }
    }
}

/// One message as every container yields it: its channel, the container's own times (ns) and
/// the serialized bytes.
#[derive(Debug, Clone, Copy)]
pub struct Message<'a> {
    pub channel: u16,
    /// The time the message was logged (MCAP `log_time`, a bag's record time, sqlite3's
    /// `timestamp`), ns.
    pub log_time_ns: u64,
    /// MCAP `publish_time`; the log time where the container has no other.
    pub publish_time_ns: u64,
    pub data: &'a [u8],
}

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

/// One place where the scan skipped bytes or found the file inconsistent.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Finding {
    /// Byte offset in the file of the record concerned.
    pub offset: u64,
    /// The record kind: "Chunk", "MessageIndex", "unknown (opcode 0x85)", ...
    pub record: String,
    /// What was found and what was expected.
    pub what: String,
}

impl Finding {
    /// The finding as an error of `path` (what `strict` returns).
    pub fn to_error(&self, path: &Path) -> LogError {
        LogError::Corrupt {
            path: path.to_path_buf(),
            offset: self.offset,
            record: self.record.clone(),
            what: self.what.clone(),
        }
    }
}

/// What a scan found besides the messages.
#[derive(Debug, Clone, Default)]
pub struct ScanReport {
    /// The container read.
    pub format: Format,
    /// MCAP's profile (`ros2`, `ros1`, ...), `ros1` for a bag, `rosbag2 sqlite3` for sqlite3.
    pub profile: String,
    /// Messages read (passed to the visitor).
    pub messages: u64,
    /// The byte offset where a truncated file ended inside a record.
    pub truncated_at: Option<u64>,
    pub chunks: u64,
    /// Chunks left compressed: they held only unwanted channels.
    pub chunks_skipped: u64,
    pub compression: Vec<String>,
    /// Messages the file holds that were not read, by reason (see [`lost`]).
    pub lost: BTreeMap<String, u64>,
    /// Every record skipped or found inconsistent, in the order found.
    pub findings: Vec<Finding>,
}

impl ScanReport {
    /// A finding as a warning line of `path`: where it is (a byte offset, except in SQLite
    /// storage, whose findings name their table) and what was found.
    pub fn warning(&self, path: &Path, f: &Finding) -> String {
        if self.format == Format::Sqlite {
            format!("{}: {}: {}", path.display(), f.record, f.what)
        } else {
            format!(
                "{}: byte offset {}, {} record: {}",
                path.display(),
                f.offset,
                f.record,
                f.what
            )
        }
    }

    /// All messages counted lost.
    pub fn lost_total(&self) -> u64 {
        self.lost.values().sum()
    }
}

/// Receives the records of a scan, whatever the container: every reader (MCAP, ROS 1 bag,
/// rosbag2 sqlite3) yields through this one interface.
pub trait Visitor {
    /// A new channel (called once per channel id, before its messages).
    fn channel(&mut self, ch: &ChannelRec) -> Result<(), LogError>;
    /// One message of a channel passed to [`Visitor::channel`].
    fn message(&mut self, message: &Message<'_>) -> Result<(), LogError>;
    /// Progress: bytes of the file consumed so far.
    fn progress(&mut self, _bytes: u64) {}
    /// Whether the messages of a channel are wanted: a reader that can skip a chunk or a
    /// query unread (ROS 1 bags, sqlite3) skips those holding no wanted channel.
    fn wants(&self, _channel: u16) -> bool {
        true
    }
    /// `n` messages of a channel that the reader counted but did not read (not wanted).
    fn skipped(&mut self, _channel: u16, _n: u64) {}
}

/// The first 16 bytes of a file (fewer when it is shorter).
fn head(path: &Path) -> Result<Vec<u8>, LogError> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| LogError::io(path, "opening", e))?;
    let mut b = Vec::with_capacity(16);
    f.by_ref()
        .take(16)
        .read_to_end(&mut b)
        .map_err(|e| LogError::io(path, "reading", e))?;
    Ok(b)
}

/// Reads one log file through `v`, whatever its container. Errors name `path`.
pub fn scan_file(path: &Path, strict: bool, v: &mut dyn Visitor) -> Result<ScanReport, LogError> {
    scan_as(path, path, strict, v)
}

/// [`scan_file`] on the bytes of `file`, named `shown` in messages (a decompressed split).
fn scan_as(
    shown: &Path,
    file: &Path,
    strict: bool,
    v: &mut dyn Visitor,
) -> Result<ScanReport, LogError> {
    let b = head(file)?;
    match Format::of(&b) {
        Format::Mcap => scan_mcap(shown, file, strict, v),
        Format::Bag1 if shown == file => bag1::scan(file, strict, v),
        Format::Sqlite => db3::scan(shown, file, strict, v),
        Format::Zstd if shown == file => {
            let tmp = decompress_to_temp(shown)?;
            scan_as(shown, tmp.path(), strict, v)
        }
        Format::Ulog => Err(LogError::Container {
            path: shown.to_path_buf(),
            format: Format::Ulog.name(),
            place: "byte offset 0".into(),
            what: "a PX4 ULog file (magic `ULog` 01 12 35) where an MCAP, bag or sqlite3 file was \
                   expected; give it the extension .ulg (or none) to read it as a ULog"
                .into(),
        }),
        f if shown != file => Err(LogError::Container {
            path: shown.to_path_buf(),
            format: Format::Zstd.name(),
            place: "byte offset 0".into(),
            what: format!(
                "decompressed, it is {} (expected an MCAP or sqlite3 rosbag2 split)",
                match f {
                    Format::Unknown => "no format dnnctl reads".to_string(),
                    f => format!("a {}", f.name()),
                }
            ),
        }),
        _ => Err(LogError::NotMcap {
            path: shown.to_path_buf(),
            found: b[..b.len().min(8)].to_vec(),
        }),
    }
}

/// Streams a zstd file into a temporary file (in the system's temporary directory, removed
/// when dropped).
fn decompress_to_temp(path: &Path) -> Result<tempfile::NamedTempFile, LogError> {
    let src = std::fs::File::open(path).map_err(|e| LogError::io(path, "opening", e))?;
    let mut tmp = tempfile::NamedTempFile::new()
        .map_err(|e| LogError::io(std::env::temp_dir(), "creating a temporary file in", e))?;
    let mut out = std::io::BufWriter::new(tmp.as_file_mut());
    zstd::stream::copy_decode(std::io::BufReader::new(src), &mut out).map_err(|e| {
        LogError::Container {
            path: path.to_path_buf(),
            format: Format::Zstd.name(),
            place: "its zstd stream".into(),
            what: format!("does not decompress: {e}"),
        }
    })?;
    std::io::Write::flush(&mut out)
        .map_err(|e| LogError::io(std::env::temp_dir(), "writing a temporary file in", e))?;
    drop(out);
    Ok(tmp)
}

/// An MCAP file memory-mapped; `progress` releases the pages the scan has passed.
fn scan_mcap(
    shown: &Path,
    file: &Path,
    strict: bool,
    v: &mut dyn Visitor,
) -> Result<ScanReport, LogError> {
    let f = std::fs::File::open(file).map_err(|e| LogError::io(shown, "opening", e))?;
    // SAFETY: the map is read-only and private to this call; a log file changed by another
    // process while it is read gives wrong bytes (which the CRCs catch), not unsoundness in
    // this process's own data.
    let map = unsafe { memmap2::Mmap::map(&f) }.map_err(|e| LogError::io(shown, "mapping", e))?;
    let mut r = Releasing {
        inner: v,
        map: &map,
        released: 0,
    };
    mcap_in::scan(shown, &map, strict, &mut r)
}

struct Releasing<'a> {
    inner: &'a mut dyn Visitor,
    map: &'a memmap2::Mmap,
    released: usize,
}

impl Visitor for Releasing<'_> {
    fn channel(&mut self, ch: &ChannelRec) -> Result<(), LogError> {
        self.inner.channel(ch)
    }

    fn message(&mut self, m: &Message<'_>) -> Result<(), LogError> {
        self.inner.message(m)
    }

    fn progress(&mut self, bytes: u64) {
        self.inner.progress(bytes);
        const PAGE: usize = 1 << 16;
        let upto = (bytes as usize).min(self.map.len()) / PAGE * PAGE;
        if upto > self.released {
            // SAFETY: a released page of a read-only file mapping is read back from the file
            // when touched again, so no byte the scan sees changes; the scan does not come
            // back below `bytes` but for the summary and footer after the data section.
            let _ = unsafe {
                self.map.unchecked_advise_range(
                    memmap2::UncheckedAdvice::DontNeed,
                    self.released,
                    upto - self.released,
                )
            };
            self.released = upto;
        }
    }

    fn wants(&self, c: u16) -> bool {
        self.inner.wants(c)
    }

    fn skipped(&mut self, c: u16, n: u64) {
        self.inner.skipped(c, n)
    }
}
