//! The message types read without a mapping and where their fields are (a [`Spec`] per
//! type), a mapping file's fields applied on top, and the decoder a topic gets: a compiled
//! [`Plan`] for ROS 1 and ROS 2 messages, field paths for JSON.

use super::*;

/// The message types read without a mapping, by normalized name (`pkg/Type`).
pub const SUPPORTED_TYPES: [&str; 9] = [
    "geometry_msgs/PoseStamped",
    "geometry_msgs/TransformStamped",
    "tf2_msgs/TFMessage",
    "geometry_msgs/PoseWithCovarianceStamped",
    "nav_msgs/Odometry",
    "geometry_msgs/TwistStamped",
    "geometry_msgs/Twist",
    "geometry_msgs/Vector3Stamped",
    "geometry_msgs/PointStamped",
];

/// Which fields of a message fill which value.
#[derive(Debug, Clone, Default)]
pub(super) struct Spec {
    pub(super) stamp: Option<String>,
    pub(super) position: Option<Vec<String>>,
    pub(super) orientation: Option<Vec<String>>,
    pub(super) yaw: Option<String>,
    pub(super) velocity: Option<Vec<String>>,
    pub(super) velocity_frame: Frame,
    pub(super) command: Option<Vec<String>>,
    /// `header.frame_id` and `child_frame_id`: read as strings, to tell an odometry twist's
    /// frame and to pick one child frame of a transform topic.
    pub(super) frame_id: Option<String>,
    pub(super) child_frame: Option<String>,
    /// The twist's frame is told per message by `child_frame_id` (nav_msgs/Odometry: empty
    /// or equal to `header.frame_id`, the header's frame; otherwise the body frame).
    pub(super) velocity_frame_from_child: bool,
    /// A top-level array of messages, each element a row (tf2_msgs/TFMessage's `transforms`).
    pub(super) each: Option<String>,
    /// The topic carries several child frames: only the chosen one's rows are kept.
    pub(super) needs_child: bool,
}

pub(super) fn v(base: &str, n: usize) -> Option<Vec<String>> {
    Some(
        ["x", "y", "z", "w"][..n]
            .iter()
            .map(|c| format!("{base}.{c}"))
            .collect(),
    )
}

pub(super) fn normalize_type(name: &str) -> String {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", ty] => format!("{pkg}/{ty}"),
        _ => name.to_string(),
    }
}

/// The standard fields of a supported type.
pub(super) fn default_spec(schema: &str) -> Option<Spec> {
    let hs = Some("header.stamp".to_string());
    Some(match normalize_type(schema).as_str() {
        "geometry_msgs/PoseStamped" => Spec {
            stamp: hs,
            position: v("pose.position", 3),
            orientation: v("pose.orientation", 4),
            ..Spec::default()
        },
        // vicon_bridge's type: the body's pose as the transform from the header's frame.
        "geometry_msgs/TransformStamped" => Spec {
            stamp: hs,
            position: v("transform.translation", 3),
            orientation: v("transform.rotation", 4),
            frame_id: Some("header.frame_id".into()),
            child_frame: Some("child_frame_id".into()),
            ..Spec::default()
        },
        // /tf: several transforms per message, of several child frames; one is chosen
        // (`--child-frame`, `[pose] child_frame`).
        "tf2_msgs/TFMessage" => Spec {
            stamp: Some("transforms.header.stamp".into()),
            position: v("transforms.transform.translation", 3),
            orientation: v("transforms.transform.rotation", 4),
            frame_id: Some("transforms.header.frame_id".into()),
            child_frame: Some("transforms.child_frame_id".into()),
            each: Some("transforms".into()),
            needs_child: true,
            ..Spec::default()
        },
        "geometry_msgs/PoseWithCovarianceStamped" => Spec {
            stamp: hs,
            position: v("pose.pose.position", 3),
            orientation: v("pose.pose.orientation", 4),
            ..Spec::default()
        },
        "nav_msgs/Odometry" => Spec {
            stamp: hs,
            position: v("pose.pose.position", 3),
            orientation: v("pose.pose.orientation", 4),
            velocity: v("twist.twist.linear", 3),
            velocity_frame: Frame::Body,
            frame_id: Some("header.frame_id".into()),
            child_frame: Some("child_frame_id".into()),
            velocity_frame_from_child: true,
            ..Spec::default()
        },
        "geometry_msgs/TwistStamped" => Spec {
            stamp: hs,
            command: v("twist.linear", 3),
            ..Spec::default()
        },
        "geometry_msgs/Twist" => Spec {
            command: v("linear", 3),
            ..Spec::default()
        },
        "geometry_msgs/Vector3Stamped" => Spec {
            stamp: hs,
            position: v("vector", 3),
            command: v("vector", 3),
            ..Spec::default()
        },
        "geometry_msgs/PointStamped" => Spec {
            stamp: hs,
            position: v("point", 3),
            ..Spec::default()
        },
        "foxglove.PoseInFrame" => Spec {
            stamp: Some("timestamp".into()),
            position: v("pose.position", 3),
            orientation: v("pose.orientation", 4),
            ..Spec::default()
        },
        _ => return None,
    })
}

pub(super) fn apply_pose_mapping(spec: &mut Spec, m: &PoseMapping) {
    if let Some(p) = &m.position {
        spec.position = p.components(3).ok();
    }
    if let Some(p) = &m.orientation {
        spec.orientation = p.components(4).ok();
        spec.yaw = None;
    }
    if let Some(y) = &m.yaw {
        spec.yaw = Some(y.clone());
        spec.orientation = None;
    }
    if let Some(p) = &m.velocity {
        spec.velocity = p.components(3).ok();
        spec.velocity_frame = m.velocity_frame.unwrap_or(Frame::World);
        spec.velocity_frame_from_child = false;
    } else if let Some(f) = m.velocity_frame {
        spec.velocity_frame = f;
        spec.velocity_frame_from_child = false;
    }
    if let Some(s) = &m.stamp {
        spec.stamp = if s == "log_time" {
            None
        } else {
            Some(s.clone())
        };
    }
}

/// Value slots of a decoded message, as indices into its row (after the log time).
#[derive(Debug, Clone, Default)]
pub(super) struct Slots {
    pub(super) paths: Vec<String>,
    pub(super) stamp: Option<usize>,
    pub(super) position: Option<[usize; 3]>,
    pub(super) orientation: Option<[usize; 4]>,
    pub(super) yaw: Option<usize>,
    pub(super) velocity: Option<[usize; 3]>,
    pub(super) command: Option<[usize; 3]>,
    /// String paths; `frame_id` and `child_frame` index into them.
    pub(super) strings: Vec<String>,
    pub(super) frame_id: Option<usize>,
    pub(super) child_frame: Option<usize>,
    pub(super) each: Option<String>,
}

pub(super) fn add_path(paths: &mut Vec<String>, p: &str) -> usize {
    if let Some(i) = paths.iter().position(|q| q == p) {
        return i;
    }
    paths.push(p.to_string());
    paths.len() - 1
}

impl Slots {
    pub(super) fn from_spec(spec: &Spec) -> Slots {
        let mut paths = Vec::new();
        let stamp = spec.stamp.as_deref().map(|p| add_path(&mut paths, p));
        let mut arr3 = |v: &Option<Vec<String>>| {
            v.as_ref().map(|v| {
                [
                    add_path(&mut paths, &v[0]),
                    add_path(&mut paths, &v[1]),
                    add_path(&mut paths, &v[2]),
                ]
            })
        };
        let position = arr3(&spec.position);
        let velocity = arr3(&spec.velocity);
        let command = arr3(&spec.command);
        let orientation = spec.orientation.as_ref().map(|v| {
            [
                add_path(&mut paths, &v[0]),
                add_path(&mut paths, &v[1]),
                add_path(&mut paths, &v[2]),
                add_path(&mut paths, &v[3]),
            ]
        });
        let yaw = spec.yaw.as_deref().map(|p| add_path(&mut paths, p));
        let mut strings = Vec::new();
        let frame_id = spec.frame_id.as_deref().map(|p| add_path(&mut strings, p));
        let child_frame = spec
            .child_frame
            .as_deref()
            .map(|p| add_path(&mut strings, p));
        Slots {
            paths,
            stamp,
            position,
            orientation,
            yaw,
            velocity,
            command,
            strings,
            frame_id,
            child_frame,
            each: spec.each.clone(),
        }
    }
}

pub(super) enum Decoder {
    Ros(Plan),
    /// Field paths split at the dots (relative to an `each` array's elements when given).
    Json {
        numbers: Vec<Vec<String>>,
        strings: Vec<Vec<String>>,
        each: Option<String>,
    },
}

/// `path`'s value in `doc`, or an error naming the path.
fn json_at<'v>(doc: &'v Value, path: &[String]) -> Result<&'v Value, String> {
    let mut cur = doc;
    for part in path {
        cur = cur
            .get(part.as_str())
            .ok_or_else(|| format!("no field `{}` (at `{part}`)", path.join(".")))?;
    }
    Ok(cur)
}

impl Decoder {
    pub(super) fn json(slots: &Slots) -> Decoder {
        let rel = |p: &String| -> Vec<String> {
            let p = match &slots.each {
                Some(e) => p.strip_prefix(&format!("{e}.")).unwrap_or(p),
                None => p,
            };
            p.split('.').map(str::to_string).collect()
        };
        Decoder::Json {
            numbers: slots.paths.iter().map(rel).collect(),
            strings: slots.strings.iter().map(rel).collect(),
            each: slots.each.clone(),
        }
    }

    /// Decodes one message; `emit` gets the values and strings of each row (one per
    /// message, or one per element of the `each` array).
    pub(super) fn run(
        &self,
        data: &[u8],
        out: &mut [f64],
        emit: &mut EmitRow<'_>,
    ) -> Result<(), String> {
        match self {
            Decoder::Ros(p) => p.run_each(data, out, emit),
            Decoder::Json {
                numbers,
                strings,
                each,
            } => {
                let doc: Value =
                    serde_json::from_slice(data).map_err(|e| format!("not valid JSON: {e}"))?;
                let one = |el: &Value,
                           out: &mut [f64],
                           emit: &mut EmitRow<'_>|
                 -> Result<(), String> {
                    for (slot, path) in numbers.iter().enumerate() {
                        let cur = json_at(el, path)?;
                        out[slot] = json_number(cur).ok_or_else(|| {
                            format!(
                                "field `{}` is not a number or a time: {cur}",
                                path.join(".")
                            )
                        })?;
                    }
                    let mut s: Vec<&[u8]> = Vec::with_capacity(strings.len());
                    // A string field left out of a JSON message counts as empty
                    // (JSON writers drop empty fields); the summary's `frames` shows it.
                    for path in strings {
                        match json_at(el, path) {
                            Err(_) | Ok(Value::Null) => s.push(b""),
                            Ok(cur) => s.push(
                                cur.as_str()
                                    .ok_or_else(|| {
                                        format!("field `{}` is not a string: {cur}", path.join("."))
                                    })?
                                    .as_bytes(),
                            ),
                        }
                    }
                    emit(out, &s);
                    Ok(())
                };
                match each {
                    None => one(&doc, out, emit),
                    Some(e) => {
                        let arr = doc
                            .get(e.as_str())
                            .and_then(Value::as_array)
                            .ok_or_else(|| format!("no array field `{e}`"))?;
                        for el in arr {
                            one(el, out, emit)?;
                        }
                        Ok(())
                    }
                }
            }
        }
    }
}

pub(super) fn json_number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        // JSON has no NaN: writers emit null or a string; keep it as NaN so that the
        // finiteness check names the field.
        Value::Null => Some(f64::NAN),
        Value::String(s) if matches!(s.as_str(), "NaN" | "nan" | "Infinity" | "-Infinity") => {
            Some(f64::NAN)
        }
        Value::Object(o) => {
            let sec = o.get("sec")?.as_f64()?;
            let ns = o.get("nsec").or_else(|| o.get("nanosec"))?.as_f64()?;
            Some(sec + ns * 1e-9)
        }
        _ => None,
    }
}
