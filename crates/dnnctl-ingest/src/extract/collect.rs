//! Collecting an MCAP pass: every topic whose type is known decoded into rows of numbers
//! ([`TopicData`]), by the visitor the MCAP reader calls ([`Collector`]).

use super::*;

/// Everything decoded from one topic.
pub(super) struct TopicData {
    pub(super) topic: String,
    pub(super) schema: String,
    pub(super) schema_encoding: String,
    pub(super) encoding: String,
    pub(super) count: u64,
    pub(super) decoder: Result<(Decoder, Slots), String>,
    /// Rows of `1 + slots` values: log time (s), then the slots.
    pub(super) rows: Vec<f64>,
    pub(super) width: usize,
    /// The message index (0-based, on the topic) of each row: a row is a message, or one
    /// transform of a tf2_msgs/TFMessage, and rows of other child frames are not kept.
    pub(super) row_msg: Vec<u64>,
    /// First decoding failure: (message index, what).
    pub(super) error: Option<(u64, String)>,
    /// The child frames kept (`--child-frame`, `[pose]`/`[reference] child_frame`; two when
    /// the pose and the reference are transforms of one topic): rows of other child frames
    /// are left out.
    pub(super) children: Vec<String>,
    /// The index into `children` of each row's child frame (0 when none is chosen).
    pub(super) row_child: Vec<u8>,
    /// The type carries several child frames (tf2_msgs/TFMessage): without a chosen child
    /// no row is kept.
    pub(super) needs_child: bool,
    /// The last column of a row says whether the twist is in the body frame (1) or the
    /// header's (0), from the message's `child_frame_id` (nav_msgs/Odometry).
    pub(super) vel_from_child: bool,
    /// `(header.frame_id, child_frame_id)` pairs seen, with their counts (the first
    /// [`MAX_FRAMES`]).
    pub(super) frames: Vec<(Vec<u8>, Vec<u8>, u64)>,
}

impl TopicData {
    /// Puts the rows in log-time order, stably (rows of one time keep their file order):
    /// MCAP does not require a file's messages to be in time order, nor do bags, and a
    /// sqlite3 storage is read in timestamp order, so every container is read alike. Returns
    /// how many rows came behind a later one in the file, and the message index of the
    /// first, when any did.
    pub(super) fn sort_by_log_time(&mut self) -> Option<(u64, u64)> {
        let w = self.width;
        let n = self.row_msg.len();
        let mut latest = f64::NEG_INFINITY;
        let mut behind = 0u64;
        let mut first = None;
        for m in 0..n {
            let t = self.rows[m * w];
            if t < latest {
                behind += 1;
                first.get_or_insert(self.row_msg[m]);
            }
            latest = latest.max(t);
        }
        let first = first?;
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| self.rows[a * w].total_cmp(&self.rows[b * w]));
        self.rows = order
            .iter()
            .flat_map(|&m| self.rows[m * w..(m + 1) * w].iter().copied())
            .collect();
        self.row_msg = order.iter().map(|&m| self.row_msg[m]).collect();
        self.row_child = order.iter().map(|&m| self.row_child[m]).collect();
        Some((behind, first))
    }
}

/// The most distinct frame pairs a topic records (for messages and errors).
pub(super) const MAX_FRAMES: usize = 64;

impl TopicData {
    /// The frame pairs seen, as `child (in parent, N)`, most common first.
    pub(super) fn frames_text(&self) -> String {
        let mut f: Vec<_> = self.frames.iter().collect();
        f.sort_by(|a, b| b.2.cmp(&a.2).then(a.1.cmp(&b.1)));
        let name = |b: &[u8]| {
            if b.is_empty() {
                "(empty)".to_string()
            } else {
                format!("`{}`", String::from_utf8_lossy(b))
            }
        };
        f.iter()
            .map(|(p, c, n)| format!("{} (in {}, {n} times)", name(c), name(p)))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

pub(super) struct Collector<'m> {
    pub(super) mapping: &'m Mapping,
    pub(super) topics: Vec<TopicData>,
    pub(super) by_topic: BTreeMap<String, usize>,
    /// Channel id -> topic index, for the current file.
    pub(super) by_channel: Vec<Option<usize>>,
    pub(super) path: PathBuf,
    pub(super) scratch: Vec<f64>,
    pub(super) progress: &'m mut dyn FnMut(u64),
    /// Bytes of the log's earlier files, for progress.
    pub(super) base: u64,
    /// Every message's bytes are zstd-compressed (rosbag2 `compression_mode: message`).
    pub(super) message_zstd: bool,
    pub(super) unzipped: Vec<u8>,
}

impl Collector<'_> {
    /// The child frames kept from a topic: the pose's and the reference's, each when its
    /// role names the topic or (for a type that needs one) names no topic.
    pub(super) fn children_for(&self, topic: &str, spec: &Spec) -> Vec<String> {
        let m = self.mapping;
        let mut out: Vec<String> = Vec::new();
        for r in [&m.pose, &m.reference] {
            let applies = match &r.topic {
                Some(t) => t == topic,
                None => spec.needs_child,
            };
            if let Some(c) = r.child_frame.as_ref().filter(|_| applies) {
                if !out.contains(c) {
                    out.push(c.clone());
                }
            }
        }
        out
    }

    pub(super) fn spec_for(&self, topic: &str, schema: &str) -> Option<Spec> {
        let m = self.mapping;
        let named = |t: &Option<String>| t.as_deref() == Some(topic);
        let mut spec = default_spec(schema);
        if named(&m.pose.topic) || named(&m.reference.topic) || named(&m.command.topic) {
            let mut s = spec.unwrap_or_default();
            if named(&m.pose.topic) {
                apply_pose_mapping(&mut s, &m.pose);
            } else if named(&m.reference.topic) {
                apply_pose_mapping(&mut s, &m.reference);
            }
            if named(&m.command.topic) {
                if let Some(f) = &m.command.fields {
                    s.command = Some(f.clone());
                }
                if let Some(st) = &m.command.stamp {
                    s.stamp = if st == "log_time" {
                        None
                    } else {
                        Some(st.clone())
                    };
                }
            }
            spec = Some(s);
        }
        spec.filter(|s| s.position.is_some() || s.command.is_some())
    }
}

impl Visitor for Collector<'_> {
    fn channel(&mut self, ch: &ChannelRec) -> Result<(), LogError> {
        let (schema, schema_enc, text) = match &ch.schema {
            Some(s) => (s.name.clone(), s.encoding.clone(), s.data.clone()),
            None => (String::new(), String::new(), Vec::new()),
        };
        if let Some(&i) = self.by_topic.get(&ch.topic) {
            let t = &self.topics[i];
            if t.schema != schema || t.encoding != ch.message_encoding {
                return Err(LogError::Schema {
                    path: self.path.clone(),
                    topic: ch.topic.clone(),
                    schema,
                    what: format!(
                        "the topic appears twice with different types ({} and this one)",
                        t.schema
                    ),
                });
            }
            self.by_channel[ch.id as usize] = Some(i);
            return Ok(());
        }
        let spec = self.spec_for(&ch.topic, &schema);
        let children = spec
            .as_ref()
            .map(|s| self.children_for(&ch.topic, s))
            .unwrap_or_default();
        let needs_child = spec.as_ref().is_some_and(|s| s.needs_child);
        let vel_from_child = spec
            .as_ref()
            .is_some_and(|s| s.velocity_frame_from_child && s.velocity.is_some());
        let decoder =
            match spec {
                None => Err(format!(
                "type {} is not one ingest reads without a mapping (supported: {}; or name its \
                 fields in a mapping file)",
                if schema.is_empty() { "(no schema)" } else { &schema },
                SUPPORTED_TYPES.join(", ")
            )),
                Some(spec) => {
                    let slots = Slots::from_spec(&spec);
                    let dec = match (ch.message_encoding.as_str(), schema_enc.as_str()) {
                        ("cdr", "ros2msg") | ("ros1", "ros1msg") => {
                            let wire = if ch.message_encoding == "cdr" {
                                Wire::Cdr
                            } else {
                                Wire::Ros1
                            };
                            String::from_utf8(text)
                                .map_err(|_| "the message definition is not UTF-8".to_string())
                                .and_then(|t| Layout::parse(&schema, &t, wire))
                                .and_then(|l| {
                                    l.plan_full(&slots.paths, &slots.strings, slots.each.as_deref())
                                })
                                .map(Decoder::Ros)
                        }
                        ("json", _) => Ok(Decoder::json(&slots)),
                        (me, se) => Err(format!(
                            "message encoding `{me}` with schema encoding `{se}` is not supported \
                         (expected cdr/ros2msg, ros1/ros1msg or json)"
                        )),
                    };
                    dec.map(|d| (d, slots))
                }
            };
        let width = 1
            + decoder.as_ref().map(|(_, s)| s.paths.len()).unwrap_or(0)
            + usize::from(vel_from_child);
        self.topics.push(TopicData {
            topic: ch.topic.clone(),
            schema,
            schema_encoding: schema_enc,
            encoding: ch.message_encoding.clone(),
            count: 0,
            decoder,
            rows: Vec::new(),
            width,
            row_msg: Vec::new(),
            error: None,
            children,
            row_child: Vec::new(),
            needs_child,
            vel_from_child,
            frames: Vec::new(),
        });
        let i = self.topics.len() - 1;
        self.by_topic.insert(ch.topic.clone(), i);
        self.by_channel[ch.id as usize] = Some(i);
        Ok(())
    }

    fn message(&mut self, m: &Message<'_>) -> Result<(), LogError> {
        let (channel, data) = (m.channel, m.data);
        let Some(i) = self.by_channel[channel as usize] else {
            return Ok(());
        };
        let scratch = &mut self.scratch;
        let t = &mut self.topics[i];
        let index = t.count;
        t.count += 1;
        if t.error.is_some() {
            return Ok(());
        }
        if let Ok((dec, slots)) = &t.decoder {
            let data = if self.message_zstd {
                self.unzipped.clear();
                if let Err(e) = zstd::stream::copy_decode(data, &mut self.unzipped) {
                    t.error = Some((
                        index,
                        format!(
                            "the message does not decompress (metadata.yaml says compression_mode \
                             message, zstd): {e}"
                        ),
                    ));
                    return Ok(());
                }
                &self.unzipped[..]
            } else {
                data
            };
            scratch.resize(slots.paths.len(), 0.0);
            let log_time_s = m.log_time_ns as f64 * 1e-9;
            let (rows, row_msg, row_child, frames) =
                (&mut t.rows, &mut t.row_msg, &mut t.row_child, &mut t.frames);
            let (children, needs_child, vel_from_child) =
                (&t.children, t.needs_child, t.vel_from_child);
            let mut emit = |vals: &[f64], strs: &[&[u8]]| {
                let fid = slots.frame_id.map_or(&b""[..], |k| strs[k]);
                let cid = slots.child_frame.map_or(&b""[..], |k| strs[k]);
                if slots.child_frame.is_some() {
                    if let Some(f) = frames.iter_mut().find(|f| f.0 == fid && f.1 == cid) {
                        f.2 += 1;
                    } else if frames.len() < MAX_FRAMES {
                        frames.push((fid.to_vec(), cid.to_vec(), 1));
                    }
                }
                let which = children.iter().position(|c| c.as_bytes() == cid);
                if which.is_none() && (needs_child || !children.is_empty()) {
                    return;
                }
                rows.push(log_time_s);
                rows.extend_from_slice(vals);
                row_msg.push(index);
                row_child.push(which.unwrap_or(0) as u8);
                if vel_from_child {
                    let body = !cid.is_empty() && cid != fid;
                    rows.push(if body { 1.0 } else { 0.0 });
                }
            };
            if let Err(e) = dec.run(data, scratch, &mut emit) {
                t.error = Some((index, e));
            }
        }
        Ok(())
    }

    fn progress(&mut self, bytes: u64) {
        (self.progress)(self.base + bytes);
    }

    fn wants(&self, channel: u16) -> bool {
        self.by_channel[channel as usize].is_some_and(|i| self.topics[i].decoder.is_ok())
    }

    fn skipped(&mut self, channel: u16, n: u64) {
        if let Some(i) = self.by_channel[channel as usize] {
            self.topics[i].count += n;
        }
    }
}
