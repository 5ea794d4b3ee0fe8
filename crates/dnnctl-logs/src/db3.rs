//! rosbag2 sqlite3 storage (`.db3`, the default through ROS 2 Humble), read through SQLite
//! itself (compiled in): the `topics` table gives the channels, `message_definitions`
//! (schema version 4 on) their definitions, else the built-in ones of the supported types
//! ([`crate::msgdefs::ros2_builtin`]); then one query of only the wanted topics' messages, in
//! timestamp order, so that a camera topic's rows are never read. The other topics are
//! counted with `COUNT(*)`.
//!
//! Damage: an SQLite error part-way through the messages (a damaged or truncated file)
//! keeps the messages read before it and counts the rest of the wanted topics' messages as
//! lost; an error before any message is read, or any under `strict`, is an error naming the
//! file, the table and the row.

use std::collections::BTreeMap;
use std::path::Path;

use rusqlite::{Connection, OpenFlags};

use crate::container::{ChannelRec, Finding, Format, Message, ScanReport, SchemaRec, Visitor};
use crate::LogError;

/// The format's name in messages.
pub const FORMAT: &str = "rosbag2 sqlite3";

/// Loss reasons, the keys of [`ScanReport::lost`].
pub mod lost {
    pub const AFTER_DAMAGE: &str =
        "after damage in a sqlite3 storage file (the rest of the query could not be read)";
}

/// Reads the sqlite3 file `file`, named `shown` in messages.
pub fn scan(
    shown: &Path,
    file: &Path,
    strict: bool,
    v: &mut dyn Visitor,
) -> Result<ScanReport, LogError> {
    let db = Db3::open(shown, file)?;
    let tables = db.tables()?;
    let definitions = if tables.iter().any(|x| x == "message_definitions") {
        db.message_definitions()?
    } else {
        BTreeMap::new()
    };
    let ids = db.channels(&definitions, v)?;
    let counts = db.counts()?;
    let wanted: Vec<u16> = ids.iter().copied().filter(|c| v.wants(*c)).collect();
    for c in &ids {
        if !wanted.contains(c) {
            v.skipped(*c, counts.get(&(*c as i64)).copied().unwrap_or(0));
        }
    }
    let expected: u64 = wanted
        .iter()
        .map(|c| counts.get(&(*c as i64)).copied().unwrap_or(0))
        .sum();
    let mut report = ScanReport {
        format: Format::Sqlite,
        profile: FORMAT.into(),
        ..Default::default()
    };
    if wanted.is_empty() {
        return Ok(report);
    }
    let size = std::fs::metadata(file).map(|m| m.len()).unwrap_or(0);
    let query = db.messages(&wanted, expected, size, &mut report, v)?;
    db.check_query(query, expected, strict, &mut report)?;
    v.progress(size);
    Ok(report)
}

/// Message definitions by type: (encoding, definition).
type Definitions = BTreeMap<String, (String, Vec<u8>)>;

/// How the query of the wanted topics' messages ended.
struct Query {
    /// The last row read.
    last_row: Option<i64>,
    /// `Err` where SQLite stopped part-way (a damaged or truncated file).
    result: Result<(), rusqlite::Error>,
}

/// An open storage file and its name in messages.
struct Db3<'a> {
    shown: &'a Path,
    db: Connection,
}

impl<'a> Db3<'a> {
    fn open(shown: &'a Path, file: &Path) -> Result<Self, LogError> {
        let db = Connection::open_with_flags(
            file,
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(|e| error(shown, "opening", e.to_string()))?;
        Ok(Db3 { shown, db })
    }

    fn error(&self, place: &str, what: String) -> LogError {
        error(self.shown, place, what)
    }

    /// The database's tables, which must include rosbag2's `topics` and `messages`.
    fn tables(&self) -> Result<Vec<String>, LogError> {
        let tables: Vec<String> = (|| {
            let mut q = self
                .db
                .prepare("SELECT name FROM sqlite_master WHERE type = 'table'")?;
            let rows = q.query_map([], |r| r.get::<_, String>(0))?;
            rows.collect::<Result<Vec<_>, _>>()
        })()
        .map_err(|e| self.error("the schema (sqlite_master)", e.to_string()))?;
        for t in ["topics", "messages"] {
            if !tables.iter().any(|x| x == t) {
                return Err(self.error(
                    "the schema",
                    format!(
                        "an SQLite database without a `{t}` table (expected rosbag2's tables \
                         topics and messages; it has: {})",
                        tables.join(", ")
                    ),
                ));
            }
        }
        Ok(tables)
    }

    /// The table `message_definitions` (schema version 4 on), by type; empty definitions are
    /// left out.
    fn message_definitions(&self) -> Result<Definitions, LogError> {
        let mut defs = Definitions::new();
        (|| {
            let mut q = self.db.prepare(
                "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions",
            )?;
            let mut rows = q.query([])?;
            while let Some(r) = rows.next()? {
                let text: String = r.get(2)?;
                if !text.is_empty() {
                    defs.insert(r.get(0)?, (r.get(1)?, text.into_bytes()));
                }
            }
            Ok::<_, rusqlite::Error>(())
        })()
        .map_err(|e| self.error("table message_definitions", e.to_string()))?;
        Ok(defs)
    }

    /// Passes every topic to the visitor as a channel, with its definition (from the file,
    /// else the built-in one); returns the channel ids in order.
    fn channels(&self, defs: &Definitions, v: &mut dyn Visitor) -> Result<Vec<u16>, LogError> {
        let topics: Vec<(i64, String, String, String)> = (|| {
            let mut q = self
                .db
                .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")?;
            let rows = q.query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))?;
            rows.collect::<Result<Vec<_>, _>>()
        })()
        .map_err(|e| self.error("table topics", e.to_string()))?;
        let mut ids = Vec::new();
        for (id, name, ty, ser) in &topics {
            let id16 = u16::try_from(*id).map_err(|_| {
                self.error(
                    "table topics",
                    format!("topic {name} has id {id} (expected 0 to 65535)"),
                )
            })?;
            let (encoding, data) = defs
                .get(ty)
                .cloned()
                .or_else(|| {
                    crate::msgdefs::ros2_builtin(ty).map(|d| ("ros2msg".into(), d.into_bytes()))
                })
                .unwrap_or_else(|| ("ros2msg".into(), Vec::new()));
            v.channel(&ChannelRec {
                id: id16,
                topic: name.clone(),
                message_encoding: ser.clone(),
                schema: Some(SchemaRec {
                    name: ty.clone(),
                    encoding,
                    data,
                }),
            })?;
            ids.push(id16);
        }
        Ok(ids)
    }

    /// The number of messages of each topic id.
    fn counts(&self) -> Result<BTreeMap<i64, u64>, LogError> {
        (|| {
            let mut q = self
                .db
                .prepare("SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id")?;
            let rows = q.query_map([], |r| {
                Ok((r.get::<_, i64>(0)?, r.get::<_, i64>(1)? as u64))
            })?;
            rows.collect::<Result<BTreeMap<_, _>, _>>()
        })()
        .map_err(|e| self.error("table messages (counting them)", e.to_string()))
    }

    /// One query of the wanted topics' messages, in timestamp order, each passed to the
    /// visitor (whose error ends the scan). `size`: the file's, for progress.
    fn messages(
        &self,
        wanted: &[u16],
        expected: u64,
        size: u64,
        report: &mut ScanReport,
        v: &mut dyn Visitor,
    ) -> Result<Query, LogError> {
        let list = wanted
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join(", ");
        let sql = format!(
            "SELECT id, topic_id, timestamp, data FROM messages WHERE topic_id IN ({list}) \
             ORDER BY timestamp, id"
        );
        let mut last_row: Option<i64> = None;
        let mut visit_error = None;
        let result = (|| {
            let mut q = self.db.prepare(&sql)?;
            let mut rows = q.query([])?;
            while let Some(r) = rows.next()? {
                let row: i64 = r.get(0)?;
                let topic: i64 = r.get(1)?;
                let t: i64 = r.get(2)?;
                let data = r.get_ref(3)?.as_blob().map_err(|e| {
                    rusqlite::Error::FromSqlConversionFailure(
                        3,
                        rusqlite::types::Type::Blob,
                        Box::new(e),
                    )
                })?;
                last_row = Some(row);
                let m = Message {
                    channel: topic as u16,
                    log_time_ns: t.max(0) as u64,
                    publish_time_ns: t.max(0) as u64,
                    data,
                };
                report.messages += 1;
                if let Err(e) = v.message(&m) {
                    visit_error = Some(e);
                    break;
                }
                if report.messages.is_multiple_of(4096) && expected > 0 {
                    v.progress(size * report.messages / expected);
                }
            }
            Ok::<_, rusqlite::Error>(())
        })();
        match visit_error {
            Some(e) => Err(e),
            None => Ok(Query { last_row, result }),
        }
    }

    /// The end of the query: damage part-way is a finding and the rest of the wanted topics'
    /// messages lost (an error under `strict`, before any message, or with none missing); a
    /// count that differs from `COUNT(*)` is an error.
    fn check_query(
        &self,
        query: Query,
        expected: u64,
        strict: bool,
        report: &mut ScanReport,
    ) -> Result<(), LogError> {
        let place = match query.last_row {
            Some(r) => format!("table messages, after row id {r}"),
            None => "table messages".to_string(),
        };
        if let Err(e) = query.result {
            let missing = expected.saturating_sub(report.messages);
            if strict || report.messages == 0 || missing == 0 {
                return Err(self.error(
                    &place,
                    format!(
                        "{e} ({} of the {expected} messages of the topics read were read{})",
                        report.messages,
                        if strict {
                            "; --strict accepts no damaged input"
                        } else {
                            ""
                        }
                    ),
                ));
            }
            report.findings.push(Finding {
                offset: 0,
                record: place,
                what: format!("{e}; the {missing} messages of the topics read after it are lost"),
            });
            *report.lost.entry(lost::AFTER_DAMAGE.into()).or_default() += missing;
        } else if report.messages != expected {
            return Err(self.error(
                &place,
                format!(
                    "the query gave {} messages of the topics read, COUNT(*) {expected}",
                    report.messages
                ),
            ));
        }
        Ok(())
    }
}

fn error(shown: &Path, place: &str, what: String) -> LogError {
    LogError::Container {
        path: shown.to_path_buf(),
        format: FORMAT,
        place: place.to_string(),
        what,
    }
}
