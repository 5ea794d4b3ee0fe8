//! Which topic or column is what: the mapping of a log format onto the three roles ingest
//! needs (the measured pose, the reference, the command). Defaults are `dnnctl fly`'s
//! conventions and the standard field layout of each supported message type; a TOML
//! mapping file or CLI flags override any part. Unknown keys in a mapping file are errors,
//! so a typo never silently falls back to a default.
//!
//! ```toml
//! [pose]                       # the measured pose (also [reference])
//! topic = "/vicon/quad"
//! position = "pose.position"   # a message with x, y, z, or three paths
//! orientation = "pose.orientation"   # optional: quaternion with x, y, z, w
//! velocity = "twist.twist.linear"    # optional
//! velocity_frame = "body"      # "body" (REP 105 odometry twist) or "world"
//! stamp = "header.stamp"       # or "log_time"
//! child_frame = "quad"         # a transform topic's child frame (/tf: tf2_msgs/TFMessage)
//!
//! [command]
//! topic = "/cmd"
//! fields = ["linear.x", "linear.y", "linear.z"]  # pitch (x axis), roll (y axis), vertical velocity (z axis)
//! control_sign = [1, -1, 1]    # optional: declared, instead of the regression's (any format)
//! # none = true                # or: the log has no command (a tracking log; docs/formats.md)
//!
//! [csv]                        # column mapping for CSV exports
//! time = "timestamp"
//! time_unit = "ms"             # s, ms, us or ns
//! position = ["x", "y", "z"]
//! velocity = ["vx", "vy", "vz"]       # optional (world frame)
//! yaw = "yaw"                  # optional, rad; or quaternion = ["qx", "qy", "qz", "qw"]
//! # quaternion_scalar = "first"       # w, x, y, z; or euler = ["roll", "pitch", "yaw"] with
//! # euler_unit = "deg" and euler_convention = "zyx_intrinsic" (both required)
//! reference_position = ["xr", "yr", "zr"]
//! reference_velocity = ["vxr", "vyr", "vzr"]   # optional
//! command = ["pitch", "roll", "thrust_vz"]     # vector elements too: "cmd[0]", "R[0][2]"
//! # or command_quaternion = ["q_d[0]", ...] (command_quaternion_scalar) and command_z = "vz"
//! z_command = "throttle"       # or "vertical_velocity" (m/s up), "thrust" (N)
//! hover_throttle = 0.42        # throttle only: as [ulog]'s (else estimated from the log)
//! hover_thrust_n = 19.6        # throttle only: with it read in N, throttle / hover * this
//! frame = "enu"                # or "ned"; velocity_frame = "world" or "body"
//! where = "zr > 0.2"           # row filter: COLUMN OP NUMBER [and ...]
//! # columns may be FILE:column for a folder of one flight's CSVs (ulog2csv)
//!
//! [csv.fields]                 # per column: value = sign * scale * raw * unit + offset
//! pitch = { unit = "deg", sign = -1 }
//!
//! [ulog]                       # PX4 ULog (.ulg); topics as [pose] topic = "vehicle_local_position:1"
//! z_command = "auto"           # "velocity" (vehicle_local_position_setpoint.vz), "thrust" or "auto"
//! hover_throttle = 0.42        # the normalised thrust of a hover (else estimated from the log)
//! hover_thrust_n = 19.6        # with it, the thrust is read in N: throttle / hover * this
//!
//! [options]
//! time = "auto"                # "auto", "header" or "log_time" for MCAP message times
//! gap_periods = 4.0            # a dropout is a gap longer than this many median periods
//! derivative_half_window_periods = 2.5
//! ```

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::IngestError;

/// A vector field given either as one message path (whose `x`, `y`, `z` [, `w`] are taken) or
/// as explicit paths per component.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum VecPath {
    Base(String),
    Each(Vec<String>),
}

impl VecPath {
    /// The component paths, `n` of them (3 for vectors, 4 for quaternions).
    pub fn components(&self, n: usize) -> Result<Vec<String>, String> {
        let names = ["x", "y", "z", "w"];
        match self {
            VecPath::Base(b) => Ok(names[..n].iter().map(|c| format!("{b}.{c}")).collect()),
            VecPath::Each(v) if v.len() == n => Ok(v.clone()),
            VecPath::Each(v) => Err(format!("expected {n} field paths, found {}", v.len())),
        }
    }
}

/// The frame a velocity is expressed in.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Frame {
    #[default]
    World,
    Body,
}

/// Where a pose-like role (pose, reference) is found in a topic.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PoseMapping {
    pub topic: Option<String>,
    pub position: Option<VecPath>,
    pub orientation: Option<VecPath>,
    /// A scalar yaw in rad, instead of an orientation.
    pub yaw: Option<String>,
    pub velocity: Option<VecPath>,
    pub velocity_frame: Option<Frame>,
    /// `header.stamp`-like path, or `log_time`.
    pub stamp: Option<String>,
    /// The one child frame to read from a transform topic (`tf2_msgs/TFMessage`, whose
    /// messages carry several; or a `geometry_msgs/TransformStamped` topic named here).
    pub child_frame: Option<String>,
}

impl PoseMapping {
    /// Whether any field (not only the topic) is given.
    pub fn fields_given(&self) -> bool {
        self.position.is_some()
            || self.orientation.is_some()
            || self.yaw.is_some()
            || self.velocity.is_some()
            || self.velocity_frame.is_some()
            || self.stamp.is_some()
    }
}

/// Where the command is found.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CommandMapping {
    pub topic: Option<String>,
    pub fields: Option<Vec<String>>,
    pub stamp: Option<String>,
    /// The control direction per axis (x, y, z; 1 or -1: the sign of the command's response
    /// to a positive error), declared instead of found by regression (any log format). A
    /// regressed sign flips on vehicles flown with feed-forward; ingest warns where the
    /// regression disagrees.
    pub control_sign: Option<[i8; 3]>,
    /// The log has no command (a tracking log: pose and reference only), even if a topic
    /// of a command type is there (a velocity published as a `Twist`, a PX4 attitude
    /// setpoint that did not fly the vehicle). Without it a bag, MCAP or ULog is a tracking
    /// log only when it has no command topic at all ([`crate::extract`], [`crate::ulog`]).
    #[serde(default)]
    pub none: bool,
}

/// Why a log is a tracking log when its mapping says `[command] none = true`.
pub const NONE_BY_MAPPING: &str =
    "the mapping says so, [command] none = true: a tracking log, pose and reference only";

impl CommandMapping {
    /// The keys given besides `none` (a command to read), by name.
    fn given(&self) -> Vec<&'static str> {
        [
            ("topic", self.topic.is_some()),
            ("fields", self.fields.is_some()),
            ("stamp", self.stamp.is_some()),
            ("control_sign", self.control_sign.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, given)| given.then_some(k))
        .collect()
    }

    /// Whether the mapping says where a command is (a topic, its fields, stamp or signs):
    /// then a log without it is an error, never a tracking log.
    pub fn expects_command(&self) -> bool {
        !self.given().is_empty()
    }
}

mod csv;
pub use csv::{
    parse_filter, Condition, CsvMapping, CsvZCommand, EulerConvention, FieldTransform, ScalarAt,
    Unit, WorldFrame,
};

/// How message times are taken.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeSource {
    /// Header stamps when every selected topic has them (and they are not all zero), else
    /// the records' log times, so that all roles share one clock.
    #[default]
    Auto,
    Header,
    LogTime,
}

/// Numeric options of the resampling.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Options {
    pub time: TimeSource,
    pub gap_periods: f64,
    pub derivative_half_window_periods: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            time: TimeSource::Auto,
            gap_periods: 4.0,
            derivative_half_window_periods: 2.5,
        }
    }
}

/// The whole mapping of one log format.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Mapping {
    #[serde(default)]
    pub pose: PoseMapping,
    #[serde(default)]
    pub reference: PoseMapping,
    #[serde(default)]
    pub command: CommandMapping,
    pub csv: Option<CsvMapping>,
    #[serde(default)]
    pub options: Options,
    #[serde(default)]
    pub ulog: UlogMapping,
}

/// Where a ULog's z-axis command comes from.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum UlogZCommand {
    /// The vertical-velocity setpoint when `vehicle_local_position_setpoint` is logged, else
    /// the collective thrust (with a warning).
    #[default]
    Auto,
    /// `-vehicle_local_position_setpoint.vz` (m/s up); an error when it is not logged.
    Velocity,
    /// The collective thrust `-vehicle_attitude_setpoint.thrust_body[2]` (normalized).
    Thrust,
}

/// Options of PX4 ULog reading (see [`crate::ulog`]).
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct UlogMapping {
    pub z_command: UlogZCommand,
    /// Keep only the command steps flown in these flight modes (`vehicle_status.nav_state`
    /// names as the summary reports them, or aliases such as `position`, `offboard`; see
    /// [`crate::ulog::flight_mode`]); the others are gaps. All modes when absent.
    pub flight_modes: Option<Vec<String>>,
    /// The normalised collective thrust (`-thrust_body[2]`, 0 to 1) that holds a hover, as
    /// PX4's `MPC_THR_HOVER`; when absent and the z command is the thrust, estimated from
    /// the log's near-hover steps ([`crate::ulog::throttle`]).
    pub hover_throttle: Option<f64>,
    /// The thrust that holds a hover, N (the vehicle's mass times gravity): with it the
    /// normalised thrust is read in newtons, `throttle / hover_throttle * hover_thrust_n`, as
    /// a thrust-commanded vehicle file takes it; without it the z command stays normalised.
    pub hover_thrust_n: Option<f64>,
}

impl Mapping {
    /// `[command] none = true` is refused beside any key that reads a command.
    fn check_no_command(&self) -> Result<(), String> {
        if !self.command.none {
            return Ok(());
        }
        let mut given: Vec<String> = self
            .command
            .given()
            .iter()
            .map(|k| format!("command.{k}"))
            .collect();
        if self.csv.as_ref().is_some_and(CsvMapping::has_commands) {
            given.push("csv.command".into());
        }
        if given.is_empty() {
            return Ok(());
        }
        Err(format!(
            "command.none = true says the log has no command, but {} say(s) where one is: \
             expected one or the other",
            given.join(", ")
        ))
    }

    /// Reads a TOML mapping file. Unknown keys, wrong types and bad values are errors naming
    /// the line and column.
    pub fn from_file(path: &Path) -> Result<Mapping, IngestError> {
        let text =
            std::fs::read_to_string(path).map_err(|e| IngestError::io(path, "reading", e))?;
        Mapping::from_toml(path, &text)
    }

    pub fn from_toml(path: &Path, text: &str) -> Result<Mapping, IngestError> {
        let m: Mapping = toml::from_str(text).map_err(|e| IngestError::Mapping {
            path: path.to_path_buf(),
            what: format!("invalid mapping file: {}", e.to_string().trim_end()),
        })?;
        m.validate(path)?;
        Ok(m)
    }

    pub fn validate(&self, path: &Path) -> Result<(), IngestError> {
        let bad = |what: String| IngestError::Mapping {
            path: path.to_path_buf(),
            what,
        };
        if let Some(modes) = &self.ulog.flight_modes {
            crate::ulog::flight_modes(modes).map_err(bad)?;
        }
        crate::ulog::throttle::check_mapping(self.ulog.hover_keys()).map_err(bad)?;
        let o = &self.options;
        if !(o.gap_periods.is_finite() && o.gap_periods > 1.0) {
            return Err(bad(format!(
                "options.gap_periods = {}: expected a number greater than 1",
                o.gap_periods
            )));
        }
        if !(o.derivative_half_window_periods.is_finite()
            && o.derivative_half_window_periods >= 0.5)
        {
            return Err(bad(format!(
                "options.derivative_half_window_periods = {}: expected a number of at least 0.5",
                o.derivative_half_window_periods
            )));
        }
        for (role, p) in [("pose", &self.pose), ("reference", &self.reference)] {
            for (k, v, n) in [
                ("position", &p.position, 3),
                ("orientation", &p.orientation, 4),
                ("velocity", &p.velocity, 3),
            ] {
                if let Some(v) = v {
                    v.components(n)
                        .map_err(|e| bad(format!("{role}.{k}: {e}")))?;
                }
            }
            if p.orientation.is_some() && p.yaw.is_some() {
                return Err(bad(format!("{role}: give orientation or yaw, not both")));
            }
        }
        if let Some(signs) = self.command.control_sign {
            if signs.iter().any(|s| s.abs() != 1) {
                return Err(bad(format!(
                    "command.control_sign = {signs:?}: expected 1 or -1 per axis (x, y, z)"
                )));
            }
        }
        self.check_no_command().map_err(bad)?;
        if let Some(f) = &self.command.fields {
            if f.len() != 3 {
                return Err(bad(format!(
                    "command.fields: expected 3 field paths (x, y, z axis commands), found {}",
                    f.len()
                )));
            }
        }
        if let Some(c) = &self.csv {
            c.time_scale().map_err(|e| bad(format!("csv.{e}")))?;
            for (k, v) in [
                ("position", Some(&c.position)),
                ("velocity", c.velocity.as_ref()),
                ("reference_position", Some(&c.reference_position)),
                ("reference_velocity", c.reference_velocity.as_ref()),
            ] {
                if let Some(v) = v {
                    if v.len() != 3 {
                        return Err(bad(format!(
                            "csv.{k}: expected 3 column names, found {}",
                            v.len()
                        )));
                    }
                }
            }
            if let Some(f) = &c.filter {
                parse_filter(f).map_err(|e| bad(format!("csv.where: {e}")))?;
            }
            c.check_attitude_and_command()
                .map_err(|e| bad(format!("csv.{e}")))?;
            c.check_z_command().map_err(bad)?;
            let no_attitude = c.quaternion.is_none() && c.yaw.is_none() && c.euler.is_none();
            if c.velocity_frame == Frame::Body && no_attitude {
                return Err(bad(
                    "csv.velocity_frame = \"body\" needs the orientation (csv.quaternion, \
                     csv.euler or csv.yaw) to rotate the velocity to the world"
                        .into(),
                ));
            }
            let mapped = c.mapped_columns();
            for (col, t) in &c.fields {
                let bare = |m: &String| m.rsplit_once(':').is_some_and(|(_, b)| b == col);
                if !mapped.iter().any(|m| m == col || bare(m)) {
                    return Err(bad(format!(
                        "csv.fields.\"{col}\": no such mapped column (a transform applies to \
                         a column the [csv] table maps; mapped: {})",
                        mapped.join(", ")
                    )));
                }
                if !(t.sign == 1.0 || t.sign == -1.0) {
                    return Err(bad(format!(
                        "csv.fields.\"{col}\".sign = {}: expected 1 or -1",
                        t.sign
                    )));
                }
                if !(t.scale.is_finite() && t.scale != 0.0 && t.offset.is_finite()) {
                    return Err(bad(format!(
                        "csv.fields.\"{col}\": expected a finite, non-zero scale and a finite offset"
                    )));
                }
                if col == &c.time {
                    return Err(bad(format!(
                        "csv.fields.\"{col}\": the time column's unit is csv.time_unit"
                    )));
                }
                if t.unit.is_some() && c.euler.iter().flatten().any(|e| e == col) {
                    return Err(bad(format!(
                        "csv.fields.\"{col}\": the euler columns' unit is csv.euler_unit"
                    )));
                }
                if let (Some(u), Some(want)) = (t.unit, c.quantity_of(col)) {
                    if u.quantity() != want {
                        return Err(bad(format!(
                            "csv.fields.\"{col}\".unit = \"{}\" is a unit of {}, but the column \
                             is mapped as {}",
                            u.name(),
                            u.quantity(),
                            match want {
                                "angle" => "an angle",
                                "length" => "a length (position)",
                                "force" =>
                                    "a thrust in N (z_command = \"thrust\"; a scale \
                                            converts another unit)",
                                "throttle" =>
                                    "a normalised throttle (z_command = \
                                               \"throttle\"; a scale converts a percentage)",
                                _ => "a speed (velocity)",
                            }
                        )));
                    }
                }
            }
        }
        Ok(())
    }
}
