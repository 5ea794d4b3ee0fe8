//! A reader of the PX4 ULog container (version 1, as the PX4 developer guide documents it):
//! the 16-byte header, the flag bits (appended data), the format definitions (nested types and
//! arrays flattened to `a.b[2]`-style names), the subscriptions (`A`, one per topic instance),
//! the data messages, sync and dropout messages. Only the file structure is interpreted here;
//! which topic is what lives in the parent module.
//!
//! Damage: a message cut by the end of a part (the file's end, or the start of appended data)
//! ends that part and is counted; a message whose header makes no sense (an unknown type, a data
//! message for no subscription or of the wrong size) is skipped up to the next sync message
//! and the bytes counted; with no sync message after it, it is an error naming the offset.

use std::collections::BTreeMap;

/// The first 7 bytes of every ULog file.
pub const MAGIC: [u8; 7] = [b'U', b'L', b'o', b'g', 0x01, 0x12, 0x35];
const SYNC: [u8; 8] = [0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12];

/// A scalar type of a ULog field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
    Bool,
    Char,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        use Scalar::*;
        Some(match s {
            "int8_t" => I8,
            "uint8_t" => U8,
            "int16_t" => I16,
            "uint16_t" => U16,
            "int32_t" => I32,
            "uint32_t" => U32,
            "int64_t" => I64,
            "uint64_t" => U64,
            "float" => F32,
            "double" => F64,
            "bool" => Bool,
            "char" => Char,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        use Scalar::*;
        match self {
            I8 | U8 | Bool | Char => 1,
            I16 | U16 => 2,
            I32 | U32 | F32 => 4,
            I64 | U64 | F64 => 8,
        }
    }

    /// The value at the start of `b` (at least `size()` bytes), as f64.
    pub fn read(self, b: &[u8]) -> f64 {
        use Scalar::*;
        let a = |n: usize| -> [u8; 8] {
            let mut x = [0u8; 8];
            x[..n].copy_from_slice(&b[..n]);
            x
        };
        match self {
            I8 => b[0] as i8 as f64,
            U8 | Bool | Char => b[0] as f64,
            I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            I64 => i64::from_le_bytes(a(8)) as f64,
            U64 => u64::from_le_bytes(a(8)) as f64,
            F64 => f64::from_le_bytes(a(8)),
        }
    }
}

/// One flattened field of a topic.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub scalar: Scalar,
    pub offset: usize,
}

/// One subscribed topic instance with its data messages.
#[derive(Debug, Clone)]
pub struct Topic {
    pub name: String,
    pub multi_id: u8,
    pub fields: Vec<Field>,
    /// Size of a data message's payload with and without the trailing padding fields (PX4
    /// leaves the trailing padding out).
    pub size: usize,
    pub size_unpadded: usize,
    /// Byte ranges of the payloads (after the message id) in the file.
    pub samples: Vec<(usize, usize)>,
}

impl Topic {
    pub fn field(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// `name` for instance 0, `name:N` for instance N (how mappings name topics).
    pub fn label(&self) -> String {
        if self.multi_id == 0 {
            self.name.clone()
        } else {
            format!("{}:{}", self.name, self.multi_id)
        }
    }
}

/// A parsed ULog file.
#[derive(Debug, Clone, Default)]
pub struct Ulog {
    pub version: u8,
    pub topics: Vec<Topic>,
    /// Logger dropouts (`O` messages): count and total duration in ms.
    pub dropouts: (u64, u64),
    /// Damage skipped or cut, by reason.
    pub damage: BTreeMap<String, Damage>,
    pub appended_parts: usize,
}

/// What makes a file unreadable as ULog: the byte offset and what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct UlogError {
    pub offset: usize,
    pub what: String,
}

fn bad(offset: usize, what: impl Into<String>) -> UlogError {
    UlogError {
        offset,
        what: what.into(),
    }
}

/// Flattens the format `name` into fields at `base`; returns the size.
fn flatten(
    formats: &BTreeMap<String, Vec<(String, usize, String)>>,
    name: &str,
    prefix: &str,
    base: usize,
    out: &mut Vec<Field>,
    depth: usize,
) -> Result<usize, String> {
    if depth > 16 {
        return Err(format!("format `{name}` nests itself"));
    }
    let fields = formats
        .get(name)
        .ok_or_else(|| format!("no format definition for type `{name}`"))?;
    let mut at = base;
    for (ty, n, fname) in fields {
        let count = (*n).max(1);
        for i in 0..count {
            let full = if *n > 0 {
                format!("{prefix}{fname}[{i}]")
            } else {
                format!("{prefix}{fname}")
            };
            match Scalar::parse(ty) {
                Some(s) => {
                    if !fname.starts_with("_padding") {
                        out.push(Field {
                            name: full,
                            scalar: s,
                            offset: at,
                        });
                    }
                    at += s.size();
                }
                None => at += flatten(formats, ty, &format!("{full}."), at, out, depth + 1)?,
            }
        }
    }
    Ok(at - base)
}

/// `type[n] name` or `type name`.
fn parse_field(f: &str) -> Option<(String, usize, String)> {
    let (ty, name) = f.trim().split_once(' ')?;
    let (ty, n) = match ty.split_once('[') {
        Some((t, rest)) => (t, rest.strip_suffix(']')?.parse::<usize>().ok()?),
        None => (ty, 0),
    };
    (!ty.is_empty() && !name.is_empty() && n <= 0xFFFF).then(|| (ty.into(), n, name.trim().into()))
}

/// Trailing padding of a format: bytes after the last non-padding field.
fn trailing_padding(fields: &[(String, usize, String)]) -> usize {
    let mut pad = 0;
    for (ty, n, name) in fields.iter().rev() {
        match Scalar::parse(ty) {
            Some(s) if name.starts_with("_padding") => pad += s.size() * (*n).max(1),
            _ => break,
        }
    }
    pad
}

/// Damage of one kind: how often, the bytes it cost, where it was first seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Damage {
    pub times: u64,
    pub bytes: u64,
    pub first_offset: usize,
}

/// The parts of the file: after the header, and from each appended-data offset on.
fn parts(b: &[u8]) -> Result<Vec<(usize, usize)>, UlogError> {
    if b.len() < 19 + 40 || b[18] != b'B' {
        return Ok(vec![(16, b.len())]);
    }
    let size = u16::from_le_bytes([b[16], b[17]]) as usize;
    if size < 40 {
        return Err(bad(
            16,
            format!("the flag-bits message has {size} bytes (expected 40)"),
        ));
    }
    let m = &b[19..19 + 40];
    let incompat = &m[8..16];
    if incompat[0] & !1 != 0 || incompat[1..].iter().any(|x| *x != 0) {
        return Err(bad(
            19 + 8,
            "the log sets incompatible flags this reader does not know (expected only \
             DATA_APPENDED)",
        ));
    }
    let mut cuts = vec![16];
    if incompat[0] & 1 == 1 {
        let first = 19 + size;
        let mut offs: Vec<usize> = (0..3)
            .map(|i| {
                let o = 16 + 8 * i;
                let mut x = [0u8; 8];
                x.copy_from_slice(&m[o..o + 8]);
                u64::from_le_bytes(x) as usize
            })
            .filter(|o| *o > 0)
            .collect();
        offs.sort_unstable();
        if let Some(o) = offs.iter().find(|o| **o > b.len() || **o < first) {
            return Err(bad(
                19 + 16,
                format!(
                    "appended-data offset {o} is outside the file's data (expected one between \
                     {first} and {})",
                    b.len()
                ),
            ));
        }
        cuts.extend(offs);
    }
    cuts.push(b.len());
    Ok(cuts.windows(2).map(|w| (w[0], w[1])).collect())
}

/// Parses the whole file.
pub fn parse(b: &[u8]) -> Result<Ulog, UlogError> {
    if b.len() < 16 || b[..7] != MAGIC {
        return Err(bad(
            0,
            "not a ULog file (expected the magic bytes 55 4C 6F 67 01 12 35 at byte 0)",
        ));
    }
    let parts = parts(b)?;
    let mut log = Ulog {
        version: b[7],
        appended_parts: parts.len() - 1,
        ..Default::default()
    };
    let mut formats: BTreeMap<String, Vec<(String, usize, String)>> = BTreeMap::new();
    let mut by_id: BTreeMap<u16, usize> = BTreeMap::new();
    for (start, end) in parts {
        let mut pos = start;
        while pos < end {
            if let Err(why) = message(b, pos, end, &mut log, &mut formats, &mut by_id)? {
                let note = |log: &mut Ulog, why: String, bytes: usize| {
                    let d = log.damage.entry(why).or_insert(Damage {
                        first_offset: pos,
                        ..Default::default()
                    });
                    d.times += 1;
                    d.bytes += bytes as u64;
                };
                if why.cut {
                    note(&mut log, why.what, end - pos);
                    break;
                }
                // Resume at the next sync message of this part.
                let from = pos + 1;
                let found = b[from..end]
                    .windows(SYNC.len())
                    .position(|w| w == SYNC)
                    .map(|i| from + i - 3)
                    .filter(|s| *s > pos);
                match found {
                    Some(s) => {
                        note(
                            &mut log,
                            format!("{} (skipped to the next sync message)", why.what),
                            s - pos,
                        );
                        pos = s;
                    }
                    None => {
                        return Err(bad(
                            pos,
                            format!(
                                "{} (expected a ULog message: 2-byte size, 1-byte type; no sync \
                                 message after it to resume from)",
                                why.what
                            ),
                        ))
                    }
                }
                continue;
            }
            pos += 3 + u16::from_le_bytes([b[pos], b[pos + 1]]) as usize;
        }
    }
    Ok(log)
}

/// A message that cannot be used: cut by the end of its part, or damaged.
struct Skip {
    cut: bool,
    what: String,
}

fn damaged(what: impl Into<String>) -> Result<Result<(), Skip>, UlogError> {
    Ok(Err(Skip {
        cut: false,
        what: what.into(),
    }))
}

/// Reads the message at `pos`: `Ok(Ok(()))` when used, `Ok(Err(skip))` when it is cut or
/// damaged, `Err` when the file cannot be read on.
fn message(
    b: &[u8],
    pos: usize,
    end: usize,
    log: &mut Ulog,
    formats: &mut BTreeMap<String, Vec<(String, usize, String)>>,
    by_id: &mut BTreeMap<u16, usize>,
) -> Result<Result<(), Skip>, UlogError> {
    let cut = || {
        Ok(Err(Skip {
            cut: true,
            what: "a message cut short (the file, or the part before appended data, ends inside \
                   it)"
            .into(),
        }))
    };
    if pos + 3 > end {
        return cut();
    }
    let size = u16::from_le_bytes([b[pos], b[pos + 1]]) as usize;
    let kind = b[pos + 2];
    let body = pos + 3;
    if body + size > end {
        return cut();
    }
    let m = &b[body..body + size];
    match kind {
        b'B' if pos == 16 => {}
        b'B' => return damaged("a flag-bits message after the first message"),
        b'F' => return format_definition(pos, m, formats),
        b'A' => return subscription(pos, m, log, formats, by_id),
        b'R' if size >= 2 => {
            by_id.remove(&u16::from_le_bytes([m[0], m[1]]));
        }
        b'D' => {
            if size < 2 {
                return damaged("a data message shorter than its 2-byte id");
            }
            let Some(&t) = by_id.get(&u16::from_le_bytes([m[0], m[1]])) else {
                return damaged(
                    "a data message for a message id never subscribed (no `A` message)",
                );
            };
            let tp = &mut log.topics[t];
            if size - 2 != tp.size && size - 2 != tp.size_unpadded {
                return damaged(format!(
                    "a data message of {} bytes for `{}` (expected {})",
                    size - 2,
                    tp.name,
                    tp.size_unpadded
                ));
            }
            tp.samples.push((body + 2, body + size));
        }
        b'O' if size >= 2 => {
            log.dropouts.0 += 1;
            log.dropouts.1 += u16::from_le_bytes([m[0], m[1]]) as u64;
        }
        b'S' if m != SYNC => return damaged("a sync message without the sync bytes"),
        b'I' | b'M' | b'P' | b'Q' | b'L' | b'C' | b'S' | b'R' | b'O' => {}
        k => return damaged(format!("an unknown message type 0x{k:02X}")),
    }
    Ok(Ok(()))
}

/// A format message (`F`, `name:type field;...`): the format is defined.
fn format_definition(
    pos: usize,
    m: &[u8],
    formats: &mut BTreeMap<String, Vec<(String, usize, String)>>,
) -> Result<Result<(), Skip>, UlogError> {
    let Some((name, rest)) = std::str::from_utf8(m).ok().and_then(|s| s.split_once(':')) else {
        return damaged("a format message that is not `name:fields` text");
    };
    let mut fields = Vec::new();
    for f in rest.split(';').filter(|f| !f.trim().is_empty()) {
        match parse_field(f) {
            Some(x) => fields.push(x),
            None => {
                return Err(bad(
                    pos,
                    format!("format `{name}`: field `{f}` is not `type name` or `type[n] name`"),
                ))
            }
        }
    }
    formats.insert(name.to_string(), fields);
    Ok(Ok(()))
}

/// An add-logged message (`A`: multi id, message id, format name): a topic instance
/// subscribed, its fields flattened.
fn subscription(
    pos: usize,
    m: &[u8],
    log: &mut Ulog,
    formats: &BTreeMap<String, Vec<(String, usize, String)>>,
    by_id: &mut BTreeMap<u16, usize>,
) -> Result<Result<(), Skip>, UlogError> {
    if m.len() < 4 {
        return damaged("an add-logged message shorter than 4 bytes");
    }
    let name = String::from_utf8_lossy(&m[3..]).into_owned();
    let mut fields = Vec::new();
    let full = flatten(formats, &name, "", 0, &mut fields, 0)
        .map_err(|w| bad(pos, format!("subscription of `{name}`: {w}")))?;
    let pad = formats.get(&name).map_or(0, |f| trailing_padding(f));
    by_id.insert(u16::from_le_bytes([m[1], m[2]]), log.topics.len());
    log.topics.push(Topic {
        name,
        multi_id: m[0],
        fields,
        size: full,
        size_unpadded: full - pad,
        samples: Vec::new(),
    });
    Ok(Ok(()))
}
