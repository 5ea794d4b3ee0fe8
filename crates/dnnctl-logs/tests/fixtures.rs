//! The readers on the committed fixtures of `tests/data/` (written once by third-party writers,
//! see its README): every container gives exactly the messages, rows and first and last values
//! that a third-party reader saw (`expected.json`), and damaged copies made here (cut, a byte
//! flipped) give an error or a counted loss, never a panic. No Python runs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use dnnctl_logs::container::scan_file;
use dnnctl_logs::container::{ChannelRec, Message, ScanReport, Visitor};
use dnnctl_logs::csv_in::parse_table;
use dnnctl_logs::mcap_in;
use dnnctl_logs::rosmsg::{Layout, Wire};
use dnnctl_logs::ulog::parse as parse_ulog;
use dnnctl_logs::{bag1, db3, rosbag2, LogError};
use serde_json::Value;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// What the third-party reader saw in fixture `name`.
fn expected(name: &str) -> &'static Value {
    static EXPECTED: OnceLock<Value> = OnceLock::new();
    let all = EXPECTED.get_or_init(|| {
        let text = std::fs::read(data("expected.json")).expect("tests/data/expected.json");
        serde_json::from_slice(&text).expect("expected.json is JSON")
    });
    let v = &all["files"][name];
    assert!(v.is_object(), "expected.json has no entry {name}");
    v
}

/// Every channel and message of a scan, kept (the fixtures are a few KB).
#[derive(Default)]
struct Messages {
    channels: BTreeMap<u16, ChannelRec>,
    /// By topic: (log time in ns, message bytes), in the order read.
    by_topic: BTreeMap<String, Vec<(u64, Vec<u8>)>>,
}

impl Visitor for Messages {
    fn channel(&mut self, ch: &ChannelRec) -> Result<(), LogError> {
        self.channels.insert(ch.id, ch.clone());
        Ok(())
    }

    fn message(&mut self, m: &Message<'_>) -> Result<(), LogError> {
        let topic = self.channels[&m.channel].topic.clone();
        self.by_topic
            .entry(topic)
            .or_default()
            .push((m.log_time_ns, m.data.to_vec()));
        Ok(())
    }
}

impl Messages {
    fn channel_of(&self, topic: &str) -> &ChannelRec {
        self.channels
            .values()
            .find(|c| c.topic == topic)
            .unwrap_or_else(|| panic!("no channel {topic}"))
    }
}

/// Reads a file, or every split of a rosbag2 folder, through the container reader.
fn scan(path: &Path, strict: bool) -> Result<(Messages, Vec<ScanReport>), LogError> {
    let files = if path.is_dir() {
        rosbag2::splits(path)?.0
    } else {
        vec![path.to_path_buf()]
    };
    let mut m = Messages::default();
    let mut reports = Vec::new();
    for f in files {
        reports.push(scan_file(&f, strict, &mut m)?);
    }
    Ok((m, reports))
}

/// `pkg/msg/Type` as `pkg/Type`.
fn short_type(name: &str) -> String {
    let parts: Vec<&str> = name.split('/').collect();
    format!("{}/{}", parts[0], parts[parts.len() - 1])
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .expect("an array of strings")
        .iter()
        .map(|s| s.as_str().expect("a string").to_string())
        .collect()
}

/// A number of expected.json (`null` is NaN).
fn number(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn same(got: f64, want: f64) -> bool {
    got == want || (got.is_nan() && want.is_nan())
}

/// Decodes every message of every topic with the definitions the file carries and compares
/// the counts, log times, key fields and strings of the first and last with `want`.
fn check_topics(file: &str, got: &Messages, want: &Value) {
    let want = want["topics"].as_object().expect("topics");
    let topics: Vec<&String> = got.by_topic.keys().collect();
    assert_eq!(topics, want.keys().collect::<Vec<_>>(), "{file}: topics");
    for (topic, w) in want {
        let msgs = &got.by_topic[topic];
        assert_eq!(
            msgs.len() as u64,
            w["count"].as_u64().unwrap(),
            "{file} {topic}"
        );
        let ch = got.channel_of(topic);
        let schema = ch.schema.as_ref().expect("a schema");
        assert_eq!(short_type(&schema.name), w["type"].as_str().unwrap());
        let wire = match ch.message_encoding.as_str() {
            "cdr" => Wire::Cdr,
            "ros1" => Wire::Ros1,
            other => panic!("{file} {topic}: message encoding {other}"),
        };
        let text = std::str::from_utf8(&schema.data).expect("a UTF-8 definition");
        let layout = Layout::parse(&schema.name, text, wire).expect("the definition parses");
        let (fields, names) = (strings(&w["fields"]), strings(&w["strings"]));
        let plan = layout.plan_full(&fields, &names, None).expect("a plan");
        let mut decoded = Vec::new();
        for (i, (_, bytes)) in msgs.iter().enumerate() {
            let mut out = vec![0.0; plan.slots()];
            let mut row = None;
            plan.run_each(bytes, &mut out, &mut |v, s| {
                let s = s.iter().map(|b| String::from_utf8_lossy(b).into_owned());
                row = Some((v.to_vec(), s.collect::<Vec<_>>()));
            })
            .unwrap_or_else(|e| panic!("{file} {topic} message {i}: {e}"));
            decoded.push(row.expect("one row per message"));
        }
        for (which, k) in [("first", 0), ("last", msgs.len() - 1)] {
            let w = &w[which];
            let place = format!("{file} {topic}, {which} message");
            assert_eq!(
                msgs[k].0,
                w["log_time_ns"].as_u64().unwrap(),
                "{place}: log time"
            );
            let (values, strs) = &decoded[k];
            for ((name, got), want) in fields
                .iter()
                .zip(values)
                .zip(w["values"].as_array().unwrap())
            {
                let want = number(want);
                // A stamp is seconds since 1970 as f64 here and in Python (sec + nanosec 1e-9).
                let tol = if name.ends_with("stamp") { 1e-6 } else { 0.0 };
                assert!(
                    (got - want).abs() <= tol || same(*got, want),
                    "{place}, {name}: {got} (Python read {want})"
                );
            }
            assert_eq!(strs, &strings(&w["strings"]), "{place}: strings");
        }
    }
}

/// A complete fixture: read as a third-party reader read it, in strict mode and not, with
/// nothing lost and nothing found wrong.
fn check_complete(name: &str) {
    let want = expected(name);
    for strict in [false, true] {
        let (got, reports) =
            scan(&data(name), strict).unwrap_or_else(|e| panic!("{name} (strict {strict}): {e}"));
        for r in &reports {
            assert_eq!(r.lost_total(), 0, "{name}: {:?}", r.lost);
            assert!(r.findings.is_empty(), "{name}: {:?}", r.findings);
            assert_eq!(r.truncated_at, None, "{name}");
        }
        let read: u64 = reports.iter().map(|r| r.messages).sum();
        let total: usize = got.by_topic.values().map(Vec::len).sum();
        assert_eq!(
            read, total as u64,
            "{name}: the report counts what was read"
        );
        check_topics(name, &got, want);
    }
}

#[test]
fn mcap_ros2_from_the_mcap_ros2_writer() {
    check_complete("ros2.mcap");
    let (_, reports) = scan(&data("ros2.mcap"), true).unwrap();
    assert_eq!(reports[0].profile, "ros2");
    assert_eq!(reports[0].compression, vec!["zstd".to_string()]);
    assert!(reports[0].chunks > 1, "{} chunks", reports[0].chunks);
}

#[test]
fn mcap_ros1_from_the_mcap_ros1_writer() {
    check_complete("ros1.mcap");
    let (_, reports) = scan(&data("ros1.mcap"), true).unwrap();
    assert_eq!(reports[0].profile, "ros1");
}

#[test]
fn ros1_bags_with_bz2_and_lz4_chunks_from_rosbags() {
    for name in ["ros1_bz2.bag", "ros1_lz4.bag"] {
        check_complete(name);
        let (_, reports) = scan(&data(name), true).unwrap();
        assert!(
            reports[0].chunks > 1,
            "{name}: {} chunks",
            reports[0].chunks
        );
    }
}

#[test]
fn rosbag2_folders_in_sqlite3_and_mcap_from_rosbags() {
    check_complete("rosbag2_sqlite3");
    check_complete("rosbag2_mcap");
    let (files, per_message) = rosbag2::splits(&data("rosbag2_sqlite3")).unwrap();
    assert_eq!(files, vec![data("rosbag2_sqlite3/rosbag2_sqlite3.db3")]);
    assert!(!per_message);
}

/// The MCAP cut inside a chunk: the complete chunks' messages (what Foxglove's non-seeking
/// reader yields before the end of the file), and a report of where it ends; strict refuses it.
#[test]
fn a_truncated_mcap_gives_its_complete_chunks_and_says_where_it_ends() {
    let name = "truncated.mcap";
    let (got, reports) = scan(&data(name), false).unwrap();
    check_topics(name, &got, expected(name));
    let len = std::fs::metadata(data(name)).unwrap().len();
    let at = reports[0].truncated_at.expect("a truncation reported");
    assert!(at < len, "truncated at {at} of {len}");
    let e = scan(&data(name), true)
        .err()
        .expect("strict refuses a cut file");
    assert!(e.to_string().contains("truncated.mcap"), "{e}");
}

#[test]
fn px4_ulog_rows_and_first_values_as_pyulog_reads_them() {
    let want = expected("px4.ulg");
    let b = std::fs::read(data("px4.ulg")).unwrap();
    let u = parse_ulog(&b).unwrap_or_else(|e| panic!("px4.ulg: {e:?}"));
    assert!(u.damage.is_empty(), "{:?}", u.damage);
    let dropouts = &want["dropouts"];
    assert_eq!(u.dropouts.0, dropouts[0].as_u64().unwrap());
    assert_eq!(u.dropouts.1, dropouts[1].as_u64().unwrap());
    let topics = want["topics"].as_object().unwrap();
    let mut labels: Vec<String> = u.topics.iter().map(|t| t.label()).collect();
    labels.sort();
    assert_eq!(labels, topics.keys().cloned().collect::<Vec<_>>());
    for t in &u.topics {
        let w = &topics[&t.label()];
        assert_eq!(
            t.samples.len() as u64,
            w["rows"].as_u64().unwrap(),
            "{}",
            t.label()
        );
        let first = w["first"].as_object().unwrap();
        let mut names: Vec<&str> = t.fields.iter().map(|f| f.name.as_str()).collect();
        names.sort();
        assert_eq!(names, first.keys().map(String::as_str).collect::<Vec<_>>());
        let start = t.samples[0].0;
        for f in &t.fields {
            let got = f.scalar.read(&b[start + f.offset..]);
            let want = number(&first[&f.name]);
            assert!(
                same(got, want),
                "{} {}: {got} (pyulog {want})",
                t.label(),
                f.name
            );
        }
    }
}

#[test]
fn csv_with_a_quoted_header_and_quoted_cells_as_python_csv_reads_it() {
    let want = expected("table.csv");
    let path = data("table.csv");
    let t = parse_table(&path, &std::fs::read(&path).unwrap(), ',').unwrap();
    assert_eq!(t.header, strings(&want["header"]));
    assert_eq!(t.header_line, 1);
    assert_eq!(t.cut_line, None);
    assert_eq!(t.rows.len() as u64, want["rows"].as_u64().unwrap());
    let row = |k: usize, w: &Value| {
        let w: Vec<f64> = w.as_array().unwrap().iter().map(number).collect();
        assert_eq!(t.rows[k].1.len(), w.len());
        for (c, (got, want)) in t.rows[k].1.iter().zip(&w).enumerate() {
            assert!(
                same(*got, *want),
                "row {k}, {}: {got} vs {want}",
                t.header[c]
            );
        }
    };
    row(0, &want["first"]);
    row(t.rows.len() - 1, &want["last"]);
    let empty = want["with_empty"].as_u64().unwrap() as usize;
    assert!(t.rows[empty].1.iter().any(|v| v.is_nan()));
    // Line numbers count the header: data row k is on line k + 2.
    assert_eq!(t.rows[empty].0, empty as u64 + 2);
}

// ---------------------------------------------------------------- damaged copies

/// A copy of fixture `name` (a file, or a rosbag2 folder) in a temporary directory, its
/// container file changed by `damage`; returns the directory and the copy's path.
fn damaged(name: &str, damage: impl FnOnce(&mut Vec<u8>)) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let src = data(name);
    let (copy, file) = if src.is_dir() {
        let copy = dir.path().join(name);
        std::fs::create_dir(&copy).unwrap();
        let mut file = None;
        for e in std::fs::read_dir(&src).unwrap() {
            let p = e.unwrap().path();
            let to = copy.join(p.file_name().unwrap());
            std::fs::copy(&p, &to).unwrap();
            if p.extension().is_some_and(|x| x != "yaml") {
                file = Some(to);
            }
        }
        (copy, file.expect("a split"))
    } else {
        let copy = dir.path().join(name);
        std::fs::copy(&src, &copy).unwrap();
        (copy.clone(), copy)
    };
    let mut b = std::fs::read(&file).unwrap();
    damage(&mut b);
    std::fs::write(&file, b).unwrap();
    (dir, copy)
}

/// How many messages the intact fixture holds.
fn total(name: &str) -> u64 {
    expected(name)["topics"]
        .as_object()
        .unwrap()
        .values()
        .map(|t| t["count"].as_u64().unwrap())
        .sum()
}

/// A damaged container read without `strict`: an error naming the file, or messages of
/// which none is invented (read + counted lost <= the original), with the damage reported
/// (a loss, a finding or the truncation) when messages are missing. Under `strict`, an error
/// or the whole log.
fn check_damaged(name: &str, path: &Path, what: &str) {
    let all = total(name);
    match scan(path, false) {
        Err(e) => assert!(!e.to_string().is_empty(), "{name} {what}"),
        Ok((_, reports)) => {
            let read: u64 = reports.iter().map(|r| r.messages).sum();
            let lost: u64 = reports.iter().map(|r| r.lost_total()).sum();
            assert!(
                read + lost <= all,
                "{name} {what}: {read} read + {lost} lost"
            );
            let said = reports
                .iter()
                .any(|r| r.lost_total() > 0 || !r.findings.is_empty() || r.truncated_at.is_some());
            assert!(
                read == all || said,
                "{name} {what}: {read} of {all} read, no damage reported"
            );
        }
    }
    if let Ok((_, reports)) = scan(path, true) {
        let read: u64 = reports.iter().map(|r| r.messages).sum();
        assert!(read <= all, "{name} {what} (strict): {read} of {all}");
    }
}

const CONTAINERS: [&str; 6] = [
    "ros2.mcap",
    "ros1.mcap",
    "ros1_bz2.bag",
    "ros1_lz4.bag",
    "rosbag2_sqlite3",
    "rosbag2_mcap",
];

#[test]
fn containers_cut_anywhere_give_an_error_or_what_they_hold() {
    for name in CONTAINERS {
        for frac in [0.0, 0.1, 0.35, 0.5, 0.75, 0.99] {
            let (_dir, path) = damaged(name, |b| b.truncate((b.len() as f64 * frac) as usize));
            check_damaged(name, &path, &format!("cut at {frac}"));
        }
    }
}

#[test]
fn containers_with_a_flipped_byte_give_an_error_or_a_counted_loss() {
    for name in CONTAINERS {
        for frac in [0.02, 0.2, 0.4, 0.6, 0.8, 0.97] {
            let (_dir, path) = damaged(name, |b| {
                let at = (b.len() as f64 * frac) as usize;
                b[at] ^= 0x5A;
            });
            check_damaged(name, &path, &format!("byte {frac} flipped"));
        }
    }
}

/// A chunk of a bz2-compressed bag whose bytes are damaged: bzip2's own CRC catches it, the
/// messages it held are counted lost (by its chunk info), the others read; `strict` refuses
/// it. (An lz4 chunk has no checksum in the bag format: damaged bytes may decompress to other
/// bytes, which only the message decoding can then notice; there it must not panic.)
#[test]
fn a_damaged_bag_chunk_is_counted_lost() {
    for name in ["ros1_bz2.bag", "ros1_lz4.bag"] {
        let (_dir, path) = damaged(name, |b| {
            // The first chunk's compressed data starts within its first few hundred bytes.
            let at = b.windows(4).position(|w| w == b"op=\x05").expect("a chunk") + 200;
            for x in &mut b[at..at + 16] {
                *x ^= 0xFF;
            }
        });
        let lenient = scan(&path, false);
        if name == "ros1_lz4.bag" {
            if let Ok((_, reports)) = &lenient {
                let r = &reports[0];
                assert!(
                    r.messages + r.lost_total() <= total(name),
                    "{name}: {:?}",
                    r.lost
                );
            }
            continue;
        }
        let (_, reports) = lenient.unwrap();
        let r = &reports[0];
        assert!(r.lost.contains_key(bag1::lost::BAD_CHUNK), "{:?}", r.lost);
        assert_eq!(r.messages + r.lost_total(), total(name), "{name}");
        assert!(scan(&path, true).is_err(), "{name}: strict");
    }
}

/// The sqlite3 split cut in its messages table: an error before any message is read, else
/// the messages before the damage and the rest of the wanted topics counted lost.
#[test]
fn a_damaged_sqlite3_split_is_an_error_or_a_counted_loss() {
    for frac in [0.3, 0.6, 0.9] {
        let (_dir, path) = damaged("rosbag2_sqlite3", |b| {
            let at = (b.len() as f64 * frac) as usize;
            for x in &mut b[at..at + 64] {
                *x = 0xFF;
            }
        });
        if let Ok((_, reports)) = scan(&path, false) {
            let r = &reports[0];
            let after = r.lost.get(db3::lost::AFTER_DAMAGE).copied().unwrap_or(0);
            assert!(
                r.messages + after <= total("rosbag2_sqlite3"),
                "{:?}",
                r.lost
            );
        }
    }
}

/// A flipped byte inside a chunk of a third-party MCAP (indexed, with statistics): the
/// chunk does not decompress or fails its CRC-32, so it is skipped and its messages are
/// counted lost (by its message indexes), and every other chunk is read; `strict` makes it
/// an error naming the chunk's byte offset. (Until issue 20 the whole file was an error.)
#[test]
fn a_damaged_mcap_chunk_is_skipped_and_counted_or_a_strict_error_naming_its_offset() {
    let b = std::fs::read(data("ros2.mcap")).unwrap();
    let chunks: Vec<_> = mcap_in::top_level_records(&b)
        .into_iter()
        .filter(|r| r.1 == mcap::records::op::CHUNK)
        .collect();
    assert!(chunks.len() > 1);
    let (off, _, len) = chunks[1];
    let (_dir, path) = damaged("ros2.mcap", |b| b[off + 9 + len / 2] ^= 0x01);
    let (m, reports) = scan(&path, false).unwrap();
    let lost = reports[0].lost[mcap_in::lost::BAD_CHUNK];
    assert!(lost > 0);
    let read: u64 = m.by_topic.values().map(|v| v.len() as u64).sum();
    assert_eq!(read + lost, total("ros2.mcap"));
    assert_eq!(reports[0].findings[0].offset, off as u64);
    let e = scan(&path, true)
        .err()
        .expect("a bad chunk under --strict")
        .to_string();
    assert!(e.contains(&format!("byte offset {off}")), "{e}");
    assert!(e.contains("messages are lost"), "{e}");
}

#[test]
fn a_ulog_cut_or_with_a_flipped_byte_is_an_error_or_counted_damage() {
    let b = std::fs::read(data("px4.ulg")).unwrap();
    let full = parse_ulog(&b).unwrap();
    let rows =
        |u: &dnnctl_logs::ulog::Ulog| u.topics.iter().map(|t| t.samples.len()).sum::<usize>();
    for frac in [0.0, 0.05, 0.3, 0.5, 0.77, 0.99] {
        let cut = &b[..(b.len() as f64 * frac) as usize];
        if let Ok(u) = parse_ulog(cut) {
            assert!(rows(&u) <= rows(&full), "cut at {frac}");
        }
        let mut flipped = b.clone();
        flipped[(b.len() as f64 * frac) as usize] ^= 0x5A;
        if let Ok(u) = parse_ulog(&flipped) {
            assert!(rows(&u) <= rows(&full) + 1, "byte {frac} flipped");
        }
    }
    // Cut in the middle of a data message: the complete ones are read, the cut one counted.
    let (start, end) = full.topics[0].samples[full.topics[0].samples.len() / 2];
    let u = parse_ulog(&b[..(start + end) / 2]).unwrap();
    assert!(!u.damage.is_empty(), "the cut message is counted");
    assert!(rows(&u) < rows(&full));
}

#[test]
fn a_csv_cut_mid_line_or_with_a_letter_in_a_number_is_reported_by_line() {
    let path = data("table.csv");
    let b = std::fs::read(&path).unwrap();
    let cut = &b[..b.len() - 5];
    let t = parse_table(&path, cut, ',').unwrap();
    let rows = expected("table.csv")["rows"].as_u64().unwrap() as usize;
    assert_eq!(t.rows.len(), rows - 1);
    assert_eq!(t.cut_line, Some(rows as u64 + 1));
    let text = String::from_utf8(b).unwrap().replacen("0.9", "0.x", 1);
    let e = parse_table(&path, text.as_bytes(), ',')
        .unwrap_err()
        .to_string();
    assert!(e.contains("line") && e.contains("0.x"), "{e}");
}
