//! The official MCAP conformance suite (foxglove/mcap `tests/conformance/data`, MIT; see
//! `mcap-conformance/README.md`): 416 valid files, every combination of chunks, message
//! indexes, statistics, repeated schemas and channels in the summary, chunk, attachment and
//! metadata indexes, summary offsets and record padding, over six inputs. Each JSON beside
//! a file lists the records a reader must see in it, a message as
//! `{"type": "Message", "fields": [["channel_id", "1"], ["data", ["1", "2", "3"]],
//! ["log_time", "2"], ["publish_time", "1"], ["sequence", "10"]]}` (numbers as decimal
//! strings, the data as one string per byte), in file order with the chunks' contents in
//! place. Every file must be read as its JSON says, with and without `strict` (they are
//! valid: nothing is a finding): the same channels (topic, encoding, schema) and the same
//! messages per channel, in the same order, with their times and bytes.
//!
//! Then a sample of them cut at every byte: no panic, and never more messages, nor other
//! messages, than the whole file has.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dnnctl_logs::container::{ChannelRec, Message, Visitor};
use dnnctl_logs::mcap_in;
use dnnctl_logs::LogError;
use serde_json::Value;

/// One message as the test compares it: log time, publish time, bytes.
type Msg = (u64, u64, Vec<u8>);

/// A channel as the test compares it: topic, message encoding, schema (name, encoding, bytes).
type Chan = (String, String, Option<(String, String, Vec<u8>)>);

/// What a reader saw, or the JSON says a reader must see.
#[derive(Debug, Default, PartialEq)]
struct Seen {
    channels: BTreeMap<u16, Chan>,
    messages: BTreeMap<u16, Vec<Msg>>,
}

impl Visitor for Seen {
    fn channel(&mut self, ch: &ChannelRec) -> Result<(), LogError> {
        let schema = ch
            .schema
            .as_ref()
            .map(|s| (s.name.clone(), s.encoding.clone(), s.data.clone()));
        let c = (ch.topic.clone(), ch.message_encoding.clone(), schema);
        assert!(
            self.channels.insert(ch.id, c).is_none(),
            "channel {} passed twice",
            ch.id
        );
        Ok(())
    }

    fn message(&mut self, m: &Message<'_>) -> Result<(), LogError> {
        assert!(
            self.channels.contains_key(&m.channel),
            "{m:?} before its channel"
        );
        self.messages.entry(m.channel).or_default().push((
            m.log_time_ns,
            m.publish_time_ns,
            m.data.to_vec(),
        ));
        Ok(())
    }
}

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mcap-conformance/data")
}

/// Every `.mcap` of the suite, sorted.
fn files() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for d in std::fs::read_dir(dir()).unwrap() {
        for f in std::fs::read_dir(d.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            if p.extension().is_some_and(|e| e == "mcap") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn field<'a>(rec: &'a Value, name: &str) -> &'a Value {
    rec["fields"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f[0] == name)
        .map(|f| &f[1])
        .unwrap_or_else(|| panic!("no field {name} in {rec}"))
}

fn num(rec: &Value, name: &str) -> u64 {
    field(rec, name).as_str().unwrap().parse().unwrap()
}

fn text(rec: &Value, name: &str) -> String {
    field(rec, name).as_str().unwrap().to_string()
}

fn bytes(rec: &Value, name: &str) -> Vec<u8> {
    let a = field(rec, name).as_array().unwrap();
    a.iter()
        .map(|b| b.as_str().unwrap().parse().unwrap())
        .collect()
}

/// What the JSON beside `mcap` says a reader sees: the data section's schemas and channels
/// (the summary's repeat them) and its messages.
fn expected(mcap: &Path) -> Seen {
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(mcap.with_extension("json")).unwrap())
            .unwrap();
    let mut schemas = BTreeMap::new();
    let mut out = Seen::default();
    for rec in json["records"].as_array().unwrap() {
        match rec["type"].as_str().unwrap() {
            "Schema" => {
                let s = (text(rec, "name"), text(rec, "encoding"), bytes(rec, "data"));
                schemas.entry(num(rec, "id")).or_insert(s);
            }
            "Channel" => {
                let schema = schemas.get(&num(rec, "schema_id")).cloned();
                let c = (text(rec, "topic"), text(rec, "message_encoding"), schema);
                out.channels.entry(num(rec, "id") as u16).or_insert(c);
            }
            "Message" => {
                let m = (
                    num(rec, "log_time"),
                    num(rec, "publish_time"),
                    bytes(rec, "data"),
                );
                let c = num(rec, "channel_id") as u16;
                out.messages.entry(c).or_default().push(m);
            }
            "DataEnd" => break,
            _ => {}
        }
    }
    out
}

fn name(p: &Path) -> String {
    p.file_name().unwrap().to_string_lossy().into_owned()
}

#[test]
fn the_suite_is_complete() {
    let files = files();
    assert_eq!(files.len(), 416);
    let per_input = |base: &str| {
        files
            .iter()
            .filter(|p| p.file_stem().unwrap().to_string_lossy().split('-').next() == Some(base))
            .count()
    };
    // The variants of each input (`generateTestVariants.ts` leaves out the features an input
    // has nothing for: repeated schemas without a schema, chunks without a message, ...).
    let counts: Vec<usize> = [
        "NoData",
        "OneAttachment",
        "OneMetadata",
        "OneSchemalessMessage",
        "OneMessage",
        "TenMessages",
    ]
    .iter()
    .map(|b| per_input(b))
    .collect();
    assert_eq!(counts, [6, 14, 14, 74, 154, 154]);
    // Among them 120 repeat the channels but not the schemas in the summary, 80 of them with
    // a schema (which the summary then does not repeat: the spec makes that optional).
    let rch_only = files
        .iter()
        .filter(|p| {
            let n = name(p);
            n.contains("-rch") && !n.contains("-rsh")
        })
        .count();
    assert_eq!(rch_only, 120);
}

#[test]
fn every_file_reads_as_its_json_says_with_and_without_strict() {
    let mut failed = Vec::new();
    for p in files() {
        let b = std::fs::read(&p).unwrap();
        let want = expected(&p);
        for strict in [false, true] {
            let mut got = Seen::default();
            match mcap_in::scan(&p, &b, strict, &mut got) {
                Err(e) => failed.push(format!("strict {strict}: {e}")),
                Ok(r) => {
                    let n: usize = want.messages.values().map(Vec::len).sum();
                    if got != want || r.messages != n as u64 || !r.findings.is_empty() {
                        failed.push(format!(
                            "{} (strict {strict}): read {got:?}, expected {want:?}; {r:?}",
                            name(&p)
                        ));
                    }
                }
            }
        }
    }
    assert!(
        failed.is_empty(),
        "{} of 832 reads failed:\n{}",
        failed.len(),
        failed.join("\n")
    );
}

/// The messages of `got` are those of `full` or a prefix of them on each channel (a cut
/// file yields what comes before the cut, in order).
fn is_prefix(got: &Seen, full: &Seen) -> bool {
    got.messages.iter().all(|(c, ms)| {
        full.messages
            .get(c)
            .is_some_and(|all| all.len() >= ms.len() && all[..ms.len()] == ms[..])
    }) && got
        .channels
        .iter()
        .all(|(c, ch)| full.channels.get(c) == Some(ch))
}

/// The files cut at every byte: chunked with every index and summary record, padded; chunked
/// with message indexes but no summary; chunked with neither; unchunked with and without a
/// summary; a schemaless channel; an attachment and a metadata record with their indexes.
const CUT: [&str; 9] = [
    "TenMessages/TenMessages-ch-chx-mx-pad-rch-rsh-st-sum.mcap",
    "TenMessages/TenMessages-ch-mx.mcap",
    "TenMessages/TenMessages-ch.mcap",
    "TenMessages/TenMessages.mcap",
    "OneMessage/OneMessage-pad-rch-rsh-st-sum.mcap",
    "OneMessage/OneMessage-ch-chx-mx-rch-st-sum.mcap",
    "OneSchemalessMessage/OneSchemalessMessage-ch-chx-mx-pad-rch-st-sum.mcap",
    "OneAttachment/OneAttachment-ax-pad-st-sum.mcap",
    "OneMetadata/OneMetadata-mdx-pad-st-sum.mcap",
];

/// A sample of the suite ([`CUT`]) cut at every byte, read with and without `strict`: never
/// a panic, and what is read is a prefix of the whole file's messages on every channel.
#[test]
fn files_cut_at_every_byte_read_a_prefix_or_fail_cleanly() {
    let mut cuts = 0u64;
    for f in CUT {
        let p = dir().join(f);
        let b = std::fs::read(&p).unwrap();
        let full = expected(&p);
        for len in 0..b.len() {
            for strict in [false, true] {
                let mut got = Seen::default();
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    mcap_in::scan(&p, &b[..len], strict, &mut got)
                }));
                let r = r.unwrap_or_else(|_| panic!("{} cut at {len}: panicked", name(&p)));
                match r {
                    Ok(report) => {
                        assert!(
                            is_prefix(&got, &full),
                            "{} cut at {len} (strict {strict}): read {got:?}, the whole file \
                             has {full:?}",
                            name(&p)
                        );
                        let n: usize = got.messages.values().map(Vec::len).sum();
                        assert_eq!(report.messages, n as u64);
                        // A file cut before its end is never taken for the whole file.
                        assert!(!strict, "{} cut at {len}: --strict accepted it", name(&p));
                        assert!(report.truncated_at.is_some() || !report.findings.is_empty());
                    }
                    Err(e) => {
                        let e = e.to_string();
                        assert!(e.contains(&name(&p)), "{e}");
                    }
                }
                cuts += 1;
            }
        }
    }
    assert!(cuts > 8_000, "{cuts}");
}

/// The summary's channel still has to be the data section's: a file of the suite whose
/// summary repeats the channel but not its schema, with the summary's topic changed (and
/// its CRC made to match), is an error naming the channel, strict or not.
#[test]
fn a_summary_channel_unlike_the_data_sections_is_still_an_error() {
    let p = dir().join("TenMessages/TenMessages-ch-chx-mx-rch-st-sum.mcap");
    let mut b = std::fs::read(&p).unwrap();
    let footer = b.len() - 8 - 29;
    let start = u64::from_le_bytes(b[footer + 9..footer + 17].try_into().unwrap()) as usize;
    let at = start + b[start..].windows(7).position(|w| w == b"example").unwrap();
    b[at + 2] = b'b';
    let crc = crc32fast::hash(&b[start..footer + 25]);
    b[footer + 25..footer + 29].copy_from_slice(&crc.to_le_bytes());
    for strict in [false, true] {
        let e = mcap_in::scan(&p, &b, strict, &mut Seen::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(
                "channel 1 is exbmple (schema 1, a) in the summary but example \
                        (schema 1 `Example`, a) in the data section"
            ),
            "{e}"
        );
    }
}
