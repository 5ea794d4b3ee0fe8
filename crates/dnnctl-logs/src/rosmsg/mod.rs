//! ROS message definitions (`ros2msg` and `ros1msg` schema text) and a decoder driven by
//! them, for CDR (ROS 2) and ROS 1 serialization.
//!
//! Why not generated structs: logs in the wild carry the definitions they were recorded
//! with, and users point at fields by path (`pose.pose.position`). So the schema is parsed
//! once per channel into a [`Layout`], the requested field paths are compiled into slots,
//! and each message is walked once, storing the requested numbers and skipping the rest
//! (fixed arrays of primitives in one step). No allocation per message.
//!
//! Besides numbers a plan can read strings (as byte ranges of the message, e.g.
//! `child_frame_id`, which says the frame of an odometry twist) and can emit one row per
//! element of a top-level array of messages (`tf2_msgs/TFMessage`'s `transforms`), so that a
//! message carrying several transforms gives one row for each.

use std::collections::HashMap;

/// How the message bytes are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wire {
    /// ROS 2: CDR with a 4-byte encapsulation header, aligned primitives, NUL-terminated
    /// strings.
    Cdr,
    /// ROS 1: packed little endian, strings without terminator, `time` as two u32.
    Ros1,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Prim {
    Bool,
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
    Str,
    /// ROS 1 `time`: u32 sec, u32 nsec.
    Time,
    /// ROS 1 `duration`: i32 sec, i32 nsec.
    Duration,
}

impl Prim {
    fn parse(s: &str) -> Option<Prim> {
        Some(match s {
            "bool" => Prim::Bool,
            "int8" => Prim::I8,
            "uint8" | "byte" | "char" => Prim::U8,
            "int16" => Prim::I16,
            "uint16" => Prim::U16,
            "int32" => Prim::I32,
            "uint32" => Prim::U32,
            "int64" => Prim::I64,
            "uint64" => Prim::U64,
            "float32" => Prim::F32,
            "float64" => Prim::F64,
            "string" => Prim::Str,
            "time" => Prim::Time,
            "duration" => Prim::Duration,
            _ => return None,
        })
    }

    /// Size on the wire (strings: of the length prefix) and CDR alignment.
    fn size(self) -> usize {
        match self {
            Prim::Bool | Prim::I8 | Prim::U8 => 1,
            Prim::I16 | Prim::U16 => 2,
            Prim::I32 | Prim::U32 | Prim::F32 | Prim::Str => 4,
            Prim::I64 | Prim::U64 | Prim::F64 | Prim::Time | Prim::Duration => 8,
        }
    }

    fn align(self) -> usize {
        match self {
            Prim::Time | Prim::Duration => 4,
            p => p.size(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Count {
    One,
    Fixed(usize),
    Seq,
}

#[derive(Debug, Clone)]
enum Ty {
    Prim(Prim),
    Msg(usize),
}

#[derive(Debug, Clone)]
struct Field {
    name: String,
    ty: Ty,
    count: Count,
}

#[derive(Debug, Clone)]
struct MsgType {
    name: String,
    fields: Vec<Field>,
}

/// A parsed message definition with all its dependencies.
#[derive(Debug, Clone)]
pub struct Layout {
    types: Vec<MsgType>,
    wire: Wire,
}

/// Normalizes `pkg/msg/Type` to `pkg/Type`.
fn normalize(name: &str) -> String {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", ty] => format!("{pkg}/{ty}"),
        _ => name.to_string(),
    }
}

fn package(name: &str) -> &str {
    name.split('/').next().unwrap_or("")
}

fn short(name: &str) -> &str {
    name.rsplit('/').next().unwrap_or(name)
}

/// One field line's type token, parsed.
fn parse_type_token(tok: &str) -> Result<(String, Count), String> {
    let (base, count) = match tok.find('[') {
        Some(i) => {
            let inner = tok[i + 1..]
                .strip_suffix(']')
                .ok_or_else(|| format!("unclosed array bracket in `{tok}`"))?;
            let count = if inner.is_empty() || inner.starts_with("<=") {
                Count::Seq
            } else {
                Count::Fixed(
                    inner
                        .parse()
                        .map_err(|_| format!("bad array length in `{tok}`"))?,
                )
            };
            (&tok[..i], count)
        }
        None => (tok, Count::One),
    };
    // Bounded strings `string<=10`.
    let base = match base.find("<=") {
        Some(i) => &base[..i],
        None => base,
    };
    Ok((base.to_string(), count))
}

impl Layout {
    /// Parses a concatenated definition; `root` is the schema name (e.g.
    /// `geometry_msgs/msg/PoseStamped`).
    pub fn parse(root: &str, text: &str, wire: Wire) -> Result<Layout, String> {
        // Split into sections: (type name, lines).
        let mut sections: Vec<(String, Vec<&str>)> = vec![(normalize(root), Vec::new())];
        for line in text.lines() {
            let t = line.trim();
            if t.len() >= 3 && t.bytes().all(|b| b == b'=') {
                sections.push((String::new(), Vec::new()));
                continue;
            }
            let last = sections.last_mut().expect("non-empty");
            if last.0.is_empty() {
                if let Some(name) = t.strip_prefix("MSG:") {
                    last.0 = normalize(name.trim());
                    continue;
                }
                if t.is_empty() || t.starts_with('#') {
                    continue;
                }
                return Err(format!(
                    "expected `MSG: pkg/Type` after a separator line, found `{t}`"
                ));
            }
            last.1.push(line);
        }
        let index: HashMap<String, usize> = sections
            .iter()
            .enumerate()
            .map(|(i, (n, _))| (n.clone(), i))
            .collect();
        let mut types = Vec::with_capacity(sections.len());
        for (name, lines) in &sections {
            let mut fields = Vec::new();
            for line in lines {
                let line = match line.find('#') {
                    Some(i) => &line[..i],
                    None => line,
                };
                let line = line.trim();
                if line.is_empty() {
                    continue;
                }
                let mut it = line.splitn(2, char::is_whitespace);
                let tok = it.next().unwrap_or("");
                let rest = it.next().unwrap_or("").trim();
                let fname_end = rest
                    .find(|c: char| c.is_whitespace() || c == '=')
                    .unwrap_or(rest.len());
                let fname = &rest[..fname_end];
                if fname.is_empty() {
                    return Err(format!("{name}: field without a name: `{line}`"));
                }
                if rest[fname_end..].trim_start().starts_with('=') {
                    continue; // a constant
                }
                let (base, count) = parse_type_token(tok).map_err(|e| format!("{name}: {e}"))?;
                let ty = if let Some(p) = Prim::parse(&base) {
                    Ty::Prim(p)
                } else {
                    if base == "wstring" {
                        return Err(format!("{name}.{fname}: wstring fields are not supported"));
                    }
                    let full = if base.contains('/') {
                        normalize(&base)
                    } else if base == "Header" {
                        "std_msgs/Header".to_string()
                    } else {
                        format!("{}/{}", package(name), base)
                    };
                    let i = index
                        .get(&full)
                        .copied()
                        .or_else(|| {
                            // Lenient: a dependency listed under another package spelling.
                            sections.iter().position(|(n, _)| short(n) == short(&full))
                        })
                        .ok_or_else(|| {
                            format!("{name}.{fname}: type `{base}` has no definition in the schema")
                        })?;
                    Ty::Msg(i)
                };
                fields.push(Field {
                    name: fname.to_string(),
                    ty,
                    count,
                });
            }
            types.push(MsgType {
                name: name.clone(),
                fields,
            });
        }
        let layout = Layout { types, wire };
        layout.check_acyclic(0, &mut Vec::new())?;
        Ok(layout)
    }

    fn check_acyclic(&self, t: usize, stack: &mut Vec<usize>) -> Result<(), String> {
        if stack.contains(&t) {
            return Err(format!("type {} contains itself", self.types[t].name));
        }
        stack.push(t);
        for f in &self.types[t].fields {
            if let Ty::Msg(i) = f.ty {
                self.check_acyclic(i, stack)?;
            }
        }
        stack.pop();
        Ok(())
    }

    /// Resolves a path to the field chain from type `root`; returns the final type.
    fn resolve(&self, root: usize, path: &str) -> Result<Ty, String> {
        let mut t = root;
        let mut ty = Ty::Msg(root);
        for (k, part) in path.split('.').enumerate() {
            let Ty::Msg(cur) = ty else {
                return Err(format!("`{path}`: `{part}` is inside a number"));
            };
            t = cur;
            let f = self.types[t]
                .fields
                .iter()
                .find(|f| f.name == part)
                .ok_or_else(|| {
                    let names: Vec<&str> = self.types[t]
                        .fields
                        .iter()
                        .map(|f| f.name.as_str())
                        .collect();
                    format!(
                        "no field `{part}` in {} (at `{}`); its fields are: {}",
                        self.types[t].name,
                        path.split('.').take(k + 1).collect::<Vec<_>>().join("."),
                        names.join(", ")
                    )
                })?;
            if f.count != Count::One {
                return Err(format!("`{path}`: `{part}` is an array"));
            }
            ty = f.ty.clone();
        }
        let _ = t;
        Ok(ty)
    }

    /// Compiles the requested paths into a [`Plan`]. Each request is one number: a numeric
    /// field, or a time (ROS 1 `time`, or a message with `sec` and `nanosec`/`nsec`), in
    /// seconds. Slot `i` of the output is request `i`.
    pub fn plan(&self, requests: &[String]) -> Result<Plan, String> {
        self.plan_full(requests, &[], None)
    }

    /// Like [`Layout::plan`], and also reads the string fields `strings` (slot `i` of the
    /// strings is `strings[i]`, at most [`MAX_STRINGS`]). With `each`, the name of a
    /// top-level array of messages, every path must be inside it (`transforms.header.stamp`)
    /// and the plan emits one row per element.
    pub fn plan_full(
        &self,
        requests: &[String],
        strings: &[String],
        each: Option<&str>,
    ) -> Result<Plan, String> {
        if strings.len() > MAX_STRINGS {
            return Err(format!("at most {MAX_STRINGS} string fields can be read"));
        }
        // Where paths are resolved from: the root type, or the element type of `each`.
        let (root, prefix) = match each {
            None => (0, String::new()),
            Some(name) => {
                let f = self.types[0]
                    .fields
                    .iter()
                    .find(|f| f.name == name)
                    .ok_or_else(|| format!("no field `{name}` in {}", self.types[0].name))?;
                match (&f.ty, f.count) {
                    (Ty::Msg(i), Count::Seq | Count::Fixed(_)) => (*i, format!("{name}.")),
                    _ => return Err(format!("`{name}` is not an array of messages")),
                }
            }
        };
        let inner = |req: &str| -> Result<String, String> {
            if prefix.is_empty() {
                return Ok(req.to_string());
            }
            req.strip_prefix(prefix.as_str())
                .map(str::to_string)
                .ok_or_else(|| format!("`{req}` is not inside `{}`", &prefix[..prefix.len() - 1]))
        };
        // Map each leaf (type index, field index path) to a slot; build the op program.
        let mut leaves: Vec<(Vec<String>, usize, Scale)> = Vec::new();
        for (slot, req) in strings.iter().enumerate() {
            match self.resolve(root, &inner(req)?)? {
                Ty::Prim(Prim::Str) => leaves.push((split(req), slot, Scale::Str)),
                _ => return Err(format!("`{req}` is not a string")),
            }
        }
        for (slot, req) in requests.iter().enumerate() {
            let ty = self.resolve(root, &inner(req)?)?;
            match ty {
                Ty::Prim(Prim::Str) => return Err(format!("`{req}` is a string, not a number")),
                Ty::Prim(_) => leaves.push((split(req), slot, Scale::One)),
                Ty::Msg(i) => {
                    let names: Vec<&str> = self.types[i]
                        .fields
                        .iter()
                        .map(|f| f.name.as_str())
                        .collect();
                    let nsec = if names.contains(&"nanosec") {
                        "nanosec"
                    } else {
                        "nsec"
                    };
                    if names.contains(&"sec") && names.contains(&nsec) {
                        leaves.push((split(&format!("{req}.sec")), slot, Scale::One));
                        leaves.push((split(&format!("{req}.{nsec}")), slot, Scale::Nano));
                    } else {
                        return Err(format!(
                            "`{req}` is a {} message, not a number (name one of its fields: {})",
                            self.types[i].name,
                            names.join(", ")
                        ));
                    }
                }
            }
        }
        let mut ops = Vec::new();
        self.compile(0, &mut Vec::new(), &leaves, &mut ops);
        Ok(Plan {
            ops,
            wire: self.wire,
            slots: requests.len(),
            strings: strings.len(),
            each: each.is_some(),
        })
    }

    fn compile(
        &self,
        t: usize,
        prefix: &mut Vec<String>,
        leaves: &[(Vec<String>, usize, Scale)],
        ops: &mut Vec<Op>,
    ) {
        for f in &self.types[t].fields {
            prefix.push(f.name.clone());
            let wanted: Vec<(usize, Scale)> = leaves
                .iter()
                .filter(|(p, _, _)| p == prefix)
                .map(|(_, s, sc)| (*s, *sc))
                .collect();
            let inside = leaves
                .iter()
                .any(|(p, _, _)| p.len() > prefix.len() && p[..prefix.len()] == prefix[..]);
            match (&f.ty, f.count) {
                (Ty::Prim(Prim::Str), Count::One) => {
                    let store = wanted.iter().find(|w| w.1 == Scale::Str).map(|w| w.0);
                    ops.push(Op::Str(store));
                }
                (Ty::Prim(p), Count::One) => {
                    let store = wanted.first().copied();
                    push_prim(ops, *p, store);
                }
                (Ty::Prim(p), Count::Fixed(n)) => ops.push(Op::SkipPrims(*p, Some(n))),
                (Ty::Prim(p), Count::Seq) => ops.push(Op::SkipPrims(*p, None)),
                (Ty::Msg(i), Count::One) => {
                    if inside {
                        self.compile(*i, prefix, leaves, ops);
                    } else {
                        let mut sub = Vec::new();
                        self.compile(*i, prefix, &[], &mut sub);
                        ops.extend(sub);
                    }
                }
                (Ty::Msg(i), count) if inside => {
                    // Only `each` has paths inside an array (plan_full checks it).
                    let mut sub = Vec::new();
                    self.compile(*i, prefix, leaves, &mut sub);
                    let n = match count {
                        Count::Fixed(n) => Some(n),
                        _ => None,
                    };
                    ops.push(Op::Each(n, sub));
                }
                (Ty::Msg(i), count) => {
                    let mut sub = Vec::new();
                    self.compile(*i, prefix, &[], &mut sub);
                    let n = match count {
                        Count::Fixed(n) => Some(n),
                        _ => None,
                    };
                    ops.push(Op::Repeat(n, sub));
                }
            }
            prefix.pop();
        }
    }
}

fn split(p: &str) -> Vec<String> {
    p.split('.').map(str::to_string).collect()
}

fn push_prim(ops: &mut Vec<Op>, p: Prim, store: Option<(usize, Scale)>) {
    // Merge runs of skipped fixed-size primitives of one kind.
    if store.is_none() && p != Prim::Str {
        if let Some(Op::SkipPrims(q, Some(n))) = ops.last_mut() {
            if *q == p {
                *n += 1;
                return;
            }
        }
        ops.push(Op::SkipPrims(p, Some(1)));
        return;
    }
    ops.push(Op::Prim(p, store));
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scale {
    One,
    Nano,
    /// A string slot (only with [`Op::Str`]).
    Str,
}

/// The most string fields a plan reads.
pub const MAX_STRINGS: usize = 4;

#[derive(Debug, Clone)]
enum Op {
    /// Read one primitive; store it (times `scale`, added) into the slot.
    Prim(Prim, Option<(usize, Scale)>),
    /// Skip `n` primitives (`None`: a u32 count on the wire first).
    SkipPrims(Prim, Option<usize>),
    /// Repeat a sub-program `n` times (`None`: a u32 count first).
    Repeat(Option<usize>, Vec<Op>),
    /// Read a string; store its byte range (without CDR's NUL) into the string slot.
    Str(Option<usize>),
    /// Like `Repeat`, emitting a row after each element (the slots cleared before each).
    Each(Option<usize>, Vec<Op>),
}

/// A compiled extraction: run it on each message's bytes.
#[derive(Debug, Clone)]
pub struct Plan {
    ops: Vec<Op>,
    wire: Wire,
    slots: usize,
    strings: usize,
    /// One row per element of a top-level array ([`Op::Each`]), else one per message.
    each: bool,
}

mod decode;

pub use decode::EmitRow;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cdr::CdrWriter;
    use crate::msgdefs;

    #[test]
    fn decodes_pose_stamped() {
        let layout = Layout::parse(
            "geometry_msgs/msg/PoseStamped",
            &msgdefs::pose_stamped(),
            Wire::Cdr,
        )
        .unwrap();
        let mut w = CdrWriter::new();
        w.time_ns(1_500_000_000);
        w.string("base_link");
        w.f64s(&[1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0]);
        let bytes = w.into_bytes();
        assert_eq!(bytes.len(), 84);
        let plan = layout
            .plan(&[
                "header.stamp".into(),
                "pose.position.x".into(),
                "pose.position.z".into(),
                "pose.orientation.w".into(),
            ])
            .unwrap();
        let mut out = [0.0; 4];
        plan.run(&bytes, &mut out).unwrap();
        assert_eq!(out, [1.5, 1.0, 3.0, 1.0]);
        // Truncated: an error, no panic.
        for n in 0..bytes.len() {
            let _ = plan.run(&bytes[..n], &mut out);
        }
        assert!(plan.run(&bytes[..80], &mut out).is_err());
    }

    /// Strings come back without CDR's NUL; a TFMessage gives one row per transform; a
    /// wrong element count or a cut message is an error, never a panic.
    #[test]
    fn reads_strings_and_one_row_per_transform() {
        let layout =
            Layout::parse("tf2_msgs/msg/TFMessage", &msgdefs::tf_message(), Wire::Cdr).unwrap();
        let mut w = CdrWriter::new();
        w.u32(2);
        for (k, child) in ["cam", "quad"].iter().enumerate() {
            w.time_ns(2_000_000_000 + k as u64);
            w.string("world");
            w.string(child);
            w.f64s(&[k as f64, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0]);
        }
        let bytes = w.into_bytes();
        let plan = layout
            .plan_full(
                &[
                    "transforms.header.stamp".into(),
                    "transforms.transform.translation.x".into(),
                ],
                &[
                    "transforms.header.frame_id".into(),
                    "transforms.child_frame_id".into(),
                ],
                Some("transforms"),
            )
            .unwrap();
        let mut rows = Vec::new();
        let mut out = [0.0; 2];
        plan.run_each(&bytes, &mut out, &mut |v, s| {
            rows.push((v.to_vec(), s[0].to_vec(), s[1].to_vec()))
        })
        .unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].0[1], 1.0);
        assert_eq!(rows[0].1, b"world");
        assert_eq!(rows[1].2, b"quad");
        for n in 0..bytes.len() {
            let _ = plan.run_each(&bytes[..n], &mut out, &mut |_, _| {});
        }
        assert!(plan
            .run_each(&bytes[..60], &mut out, &mut |_, _| {})
            .is_err());
        let mut huge = bytes.clone();
        huge[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = plan.run_each(&huge, &mut out, &mut |_, _| {}).unwrap_err();
        assert!(e.contains("cannot fit"), "{e}");
        // A path outside the array, or a string asked for as a number: plan errors.
        assert!(layout
            .plan_full(&["transforms".into()], &[], Some("transforms"))
            .is_err());
        let e = layout
            .plan_full(
                &["transforms.child_frame_id".into()],
                &[],
                Some("transforms"),
            )
            .unwrap_err();
        assert!(e.contains("is a string"), "{e}");
    }

    #[test]
    fn reads_ros1_strings() {
        let layout = Layout::parse(
            "nav_msgs/Odometry",
            "std_msgs/Header header\nstring child_frame_id\n=====\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n",
            Wire::Ros1,
        )
        .unwrap();
        let mut b = vec![7, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0];
        for s in ["world", ""] {
            b.extend_from_slice(&(s.len() as u32).to_le_bytes());
            b.extend_from_slice(s.as_bytes());
        }
        let plan = layout
            .plan_full(
                &["header.stamp".into()],
                &["header.frame_id".into(), "child_frame_id".into()],
                None,
            )
            .unwrap();
        let mut got = Vec::new();
        plan.run_each(&b, &mut [0.0], &mut |v, s| {
            got.push((v[0], s[0].to_vec(), s[1].to_vec()))
        })
        .unwrap();
        assert_eq!(got, vec![(1.0, b"world".to_vec(), Vec::new())]);
        assert!(plan
            .run_each(&b[..b.len() - 5], &mut [0.0], &mut |_, _| {})
            .is_err());
    }

    #[test]
    fn reports_unknown_field() {
        let layout =
            Layout::parse("geometry_msgs/msg/Twist", &msgdefs::twist(), Wire::Cdr).unwrap();
        let e = layout.plan(&["linear.q".into()]).unwrap_err();
        assert!(e.contains("no field `q`"), "{e}");
        assert!(layout.plan(&["linear".into()]).is_err());
    }
}
