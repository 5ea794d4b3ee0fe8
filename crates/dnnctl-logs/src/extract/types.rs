//! The message types read without a mapping and where their fields are (a [`Spec`] per
//! type), a mapping file's fields applied on top, and the decoder a topic gets: a compiled
//! [`Plan`] for ROS 1 and ROS 2 messages, field paths for JSON.

use super::*;

/// The message types read without a mapping, by normalized name (`pkg/Type`).
pub const SUPPORTED_TYPES: [&str; 8] = [
    "geometry_msgs/PoseStamped",
    "geometry_msgs/TransformStamped",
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
        // vicon_bridge's type: the body's pose in header.frame_id, with its rotation.
        "geometry_msgs/TransformStamped" => Spec {
            stamp: hs,
            position: v("transform.translation", 3),
            orientation: v("transform.rotation", 4),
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
    } else if let Some(f) = m.velocity_frame {
        spec.velocity_frame = f;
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
        Slots {
            paths,
            stamp,
            position,
            orientation,
            yaw,
            velocity,
            command,
        }
    }
}

pub(super) enum Decoder {
    Ros(Plan),
    Json(Vec<Vec<String>>),
}

impl Decoder {
    pub(super) fn run(&self, data: &[u8], out: &mut [f64]) -> Result<(), String> {
        match self {
            Decoder::Ros(p) => p.run(data, out),
            Decoder::Json(paths) => {
                let doc: Value =
                    serde_json::from_slice(data).map_err(|e| format!("not valid JSON: {e}"))?;
                for (slot, path) in paths.iter().enumerate() {
                    let mut cur = &doc;
                    for part in path {
                        cur = cur.get(part.as_str()).ok_or_else(|| {
                            format!("no field `{}` (at `{part}`)", path.join("."))
                        })?;
                    }
                    out[slot] = json_number(cur).ok_or_else(|| {
                        format!(
                            "field `{}` is not a number or a time: {cur}",
                            path.join(".")
                        )
                    })?;
                }
                Ok(())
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
