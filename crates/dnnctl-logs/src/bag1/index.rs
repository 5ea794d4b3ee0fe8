//! The bag's index: the connection and chunk info records that the bag header's `index_pos`
//! points at, read before any chunk so that only the chunks holding a wanted connection are
//! read.

use super::*;

/// The connection and chunk info records at `index_pos`: `Err((offset, what))` when they are
/// not what the bag header says.
pub(super) fn read_index(
    r: &mut BufReader<File>,
    index_pos: u64,
    len: u64,
    conn_count: u64,
    chunk_count: u64,
) -> Result<Index, (u64, String)> {
    let mut conns = Vec::new();
    let mut infos = Vec::new();
    let mut pos = index_pos;
    while pos < len {
        let rec = read_at(r, pos, len, true).map_err(|e| {
            (
                pos,
                match e {
                    RecError::Truncated => "the file ends inside an index record".to_string(),
                    RecError::Bad(w) => w,
                    RecError::Io(e) => e.to_string(),
                },
            )
        })?;
        match rec.fields.op() {
            Ok(OP_CONNECTION) => conns.push((pos, rec.fields, rec.data)),
            Ok(OP_CHUNK_INFO) => {
                let info = (|| -> Result<ChunkInfo, String> {
                    let chunk_pos = rec.fields.u64("chunk_pos")?;
                    let n = rec.fields.u32("count")? as usize;
                    if rec.data.len() != 8 * n {
                        return Err(format!(
                            "chunk info lists {n} connections in {} bytes (expected {})",
                            rec.data.len(),
                            8 * n
                        ));
                    }
                    let counts = rec
                        .data
                        .chunks_exact(8)
                        .map(|c| {
                            (
                                u32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                                u32::from_le_bytes([c[4], c[5], c[6], c[7]]),
                            )
                        })
                        .collect();
                    Ok(ChunkInfo {
                        at: pos,
                        chunk_pos,
                        counts,
                    })
                })()
                .map_err(|w| (pos, w))?;
                if info.chunk_pos >= index_pos {
                    return Err((
                        pos,
                        format!("chunk info points at byte {} past the data", info.chunk_pos),
                    ));
                }
                infos.push(info);
            }
            Ok(op) => return Err((pos, format!("a {} record in the index", kind(op)))),
            Err(w) => return Err((pos, w)),
        }
        pos = rec.next;
    }
    if conns.len() as u64 != conn_count || infos.len() as u64 != chunk_count {
        return Err((
            index_pos,
            format!(
                "the index has {} connections and {} chunk infos, the bag header says {conn_count} \
                 and {chunk_count}",
                conns.len(),
                infos.len()
            ),
        ));
    }
    infos.sort_by_key(|i| i.chunk_pos);
    Ok((conns, infos))
}

/// A connection record names its topic twice, in its header and in the connection header
/// of its data (where rosbag and rosbags both write it): they must agree, or one of the two
/// was damaged and the index cannot say which connection is which topic (the chunks' own
/// connection records, read in file order, can). A data without `topic` is not checked.
fn check_topic_twice(id: u32, topic: &str, data: &[u8]) -> Result<(), String> {
    let Some(inner) = Fields::parse(data)
        .ok()
        .and_then(|f| f.string("topic").ok())
    else {
        return Ok(());
    };
    if inner == topic {
        return Ok(());
    }
    let shown = |t: &str| t.chars().take(80).collect::<String>();
    Err(format!(
        "connection record {id}: its header names topic `{}`, its connection header `{}`",
        shown(topic),
        shown(&inner)
    ))
}

/// What [`read_index`] cannot see: every connection parses, every chunk info points at a
/// chunk record between the bag header (`data_start`) and the index, and lists only
/// connections of the index. `Err((offset, what))` for the first that does not.
pub(super) fn check_index(
    r: &mut BufReader<File>,
    (conns, infos): &Index,
    data_start: u64,
    index_pos: u64,
    len: u64,
) -> Result<(), (u64, String)> {
    let mut ids = Vec::with_capacity(conns.len());
    for (at, fields, data) in conns {
        let (id, ch) =
            parse_connection(fields, data).map_err(|w| (*at, format!("connection record: {w}")))?;
        check_topic_twice(id, &ch.topic, data).map_err(|w| (*at, w))?;
        ids.push(id);
    }
    for info in infos {
        let bad = |what: String| (info.at, format!("chunk info: {what}"));
        if info.chunk_pos < data_start {
            return Err(bad(format!(
                "points at byte {}, inside the bag header",
                info.chunk_pos
            )));
        }
        match read_at(r, info.chunk_pos, len, false) {
            Ok(rec) if rec.fields.op().ok() == Some(OP_CHUNK) && rec.next <= index_pos => {}
            _ => {
                return Err(bad(format!(
                    "points at byte {}, where no chunk record before the index begins",
                    info.chunk_pos
                )))
            }
        }
        if let Some((c, _)) = info.counts.iter().find(|(c, _)| !ids.contains(c)) {
            return Err(bad(format!(
                "lists connection {c}, which the index does not have"
            )));
        }
    }
    Ok(())
}
