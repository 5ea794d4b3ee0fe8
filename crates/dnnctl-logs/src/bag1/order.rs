//! The two orders a bag is read in: through its index (only the chunks holding a wanted
//! connection, in index order), or record by record in file order when the index is missing,
//! cut or damaged.

use super::*;

pub(super) type Index = (Vec<(u64, Fields, Vec<u8>)>, Vec<ChunkInfo>);

pub(super) fn indexed(
    s: &mut Scan,
    r: &mut BufReader<File>,
    len: u64,
    conns: Vec<(u64, Fields, Vec<u8>)>,
    infos: Vec<ChunkInfo>,
) -> Result<(), LogError> {
    for (at, f, d) in &conns {
        s.connection(*at, f, d)?;
    }
    for info in infos {
        let wanted = info
            .counts
            .iter()
            .any(|(c, _)| u16::try_from(*c).is_ok_and(|c| s.v.wants(c)));
        let listed: u64 = info.counts.iter().map(|(_, n)| *n as u64).sum();
        if !wanted {
            for (c, n) in &info.counts {
                if let Ok(c) = u16::try_from(*c) {
                    s.v.skipped(c, *n as u64);
                }
            }
            continue;
        }
        s.report.chunks += 1;
        let at = info.chunk_pos;
        let rec = match read_at(r, at, len, true) {
            Ok(rec) if rec.fields.op().ok() == Some(OP_CHUNK) => Ok(rec),
            Ok(_) => Err("the chunk info points at a record that is not a chunk".to_string()),
            Err(RecError::Io(e)) => return Err(LogError::io(s.path, "reading", e)),
            Err(RecError::Truncated) => Err("the chunk runs past the end of the file".to_string()),
            Err(RecError::Bad(w)) => Err(w),
        };
        let rec = rec.and_then(|rec| s.decompress(&rec));
        if let Err(w) = rec {
            s.finding(
                at,
                "Chunk".into(),
                format!(
                    "{w} (chunk info at byte offset {}); its {listed} messages are lost",
                    info.at
                ),
            );
            s.lose(lost::BAD_CHUNK, listed);
            continue;
        }
        let found = s.walk_chunk(at)?;
        for (c, n) in &info.counts {
            let got = found.get(c).copied().unwrap_or(0);
            let n = *n as u64;
            if got < n {
                s.finding(
                    at,
                    "Chunk".into(),
                    format!(
                        "{} of connection {c}'s {n} messages that its chunk info lists are not in \
                         the chunk",
                        n - got
                    ),
                );
                s.lose(lost::SHORT_CHUNK, n - got);
            } else if got > n {
                s.finding(
                    at,
                    "Chunk".into(),
                    format!(
                        "the chunk holds {got} messages of connection {c}, its chunk info lists {n}; \
                         they were read"
                    ),
                );
            }
        }
        s.v.progress(at);
    }
    Ok(())
}

/// Reads the bag in file order from `start`. `index_at`: where the bag header says the index
/// begins; a record there or after it that cannot be read is the damaged index (a finding,
/// the end of the scan: the chunks all precede it), not lost data.
pub(super) fn sequential(
    s: &mut Scan,
    r: &mut BufReader<File>,
    start: u64,
    len: u64,
    index_at: Option<u64>,
) -> Result<(), LogError> {
    let mut pos = start;
    while pos < len {
        let in_index = index_at.is_some_and(|i| pos >= i);
        let rec = match read_at(r, pos, len, true) {
            Ok(rec) => rec,
            Err(RecError::Truncated) => {
                s.report.truncated_at = Some(pos);
                break;
            }
            Err(RecError::Bad(w)) if in_index => {
                s.finding(
                    pos,
                    "index".into(),
                    format!("{w}; the rest of the index is skipped (no chunk follows it)"),
                );
                break;
            }
            Err(RecError::Bad(w)) => {
                return Err(s.error(
                    pos,
                    format!(
                        "{w}; the bag has no usable index, so the records after it cannot be \
                         found"
                    ),
                ))
            }
            Err(RecError::Io(e)) => return Err(LogError::io(s.path, "reading", e)),
        };
        match rec.fields.op() {
            Ok(OP_CHUNK) => {
                s.report.chunks += 1;
                if let Err(w) = s.decompress(&rec) {
                    return Err(s.error(
                        pos,
                        format!(
                            "chunk record: {w}; the bag has no usable index, so the messages \
                             lost with it cannot be counted"
                        ),
                    ));
                }
                s.walk_chunk(pos)?;
            }
            Ok(OP_CONNECTION) if in_index => {
                if let Err(e) = s.connection(pos, &rec.fields, &rec.data) {
                    s.finding(
                        pos,
                        "Connection".into(),
                        format!("{e}; skipped (in the index)"),
                    );
                }
            }
            Ok(OP_CONNECTION) => s.connection(pos, &rec.fields, &rec.data)?,
            Ok(OP_INDEX | OP_CHUNK_INFO) => {}
            Ok(op) => s.finding(
                pos,
                kind(op),
                "a record that cannot be at the top level of the data; skipped".into(),
            ),
            Err(w) => s.finding(pos, "record".into(), format!("{w}; skipped")),
        }
        pos = rec.next;
        s.v.progress(pos);
    }
    Ok(())
}
