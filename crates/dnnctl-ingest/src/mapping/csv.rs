//! The `[csv]` section of a mapping file: which column is what in a CSV export, the per-column
//! transforms (`[csv.fields]`) and the row filter (`where`).

use super::*;

/// Column mapping of a CSV export.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CsvMapping {
    pub time: String,
    #[serde(default = "default_unit")]
    pub time_unit: String,
    pub position: Vec<String>,
    pub velocity: Option<Vec<String>>,
    pub yaw: Option<String>,
    pub quaternion: Option<Vec<String>>,
    /// Where `quaternion`'s scalar is: last (`x, y, z, w`, the default) or first.
    #[serde(default)]
    pub quaternion_scalar: ScalarAt,
    /// The measured attitude as roll, pitch, yaw columns (instead of `quaternion` or `yaw`).
    pub euler: Option<Vec<String>>,
    /// The unit of the `euler` columns (`deg` or `rad`; required with them).
    pub euler_unit: Option<Unit>,
    /// The convention of the `euler` columns (required with them).
    pub euler_convention: Option<EulerConvention>,
    pub reference_position: Vec<String>,
    pub reference_velocity: Option<Vec<String>>,
    /// The x (pitch), y (roll) and z commands; empty with `command_quaternion`, and in a
    /// tracking log (no command columns: pose and reference only).
    #[serde(default)]
    pub command: Vec<String>,
    /// The commanded attitude as a quaternion setpoint: the x and y commands are its pitch
    /// and roll (ZYX), the z command is `command_z`.
    pub command_quaternion: Option<Vec<String>>,
    /// Where `command_quaternion`'s scalar is.
    #[serde(default)]
    pub command_quaternion_scalar: ScalarAt,
    /// The z command column with `command_quaternion`.
    pub command_z: Option<String>,
    /// What the z command is ([`CsvZCommand`]); undeclared, it is read as it is and taken as
    /// a thrust by the plausibility warning only when positive at every step.
    pub z_command: Option<CsvZCommand>,
    /// With `z_command = "throttle"`: the normalised throttle of a hover (else estimated
    /// from the near-hover steps, as a ULog's; [`crate::ulog::throttle`]).
    pub hover_throttle: Option<f64>,
    /// With `z_command = "throttle"`: the thrust of a hover, N; with it the throttle is read
    /// in N, `throttle / hover_throttle * hover_thrust_n`, else it stays normalised.
    pub hover_thrust_n: Option<f64>,
    pub delimiter: Option<char>,
    /// The world frame of positions, velocities and yaw: ENU (dnnctl's) or NED (converted).
    #[serde(default)]
    pub frame: WorldFrame,
    /// The frame of the pose's velocity columns (body: rotated by the orientation).
    #[serde(default)]
    pub velocity_frame: Frame,
    /// A row filter, `COLUMN OP NUMBER [and ...]` with OP one of `> >= < <= == !=`, on the
    /// column's value after its transform; rows that fail it are gaps.
    #[serde(rename = "where")]
    pub filter: Option<String>,
    /// Per column: unit, scale, offset, sign (see [`FieldTransform`]).
    #[serde(default)]
    pub fields: BTreeMap<String, FieldTransform>,
}

/// What a CSV's z command column holds.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CsvZCommand {
    /// A vertical velocity, m/s up (dnnctl's own).
    VerticalVelocity,
    /// A collective thrust in N, as a thrust-commanded vehicle file takes it.
    Thrust,
    /// A normalised collective thrust, 0 to 1 (read in N with `hover_thrust_n`).
    Throttle,
}

impl CsvZCommand {
    pub fn name(self) -> &'static str {
        match self {
            CsvZCommand::VerticalVelocity => "vertical_velocity",
            CsvZCommand::Thrust => "thrust",
            CsvZCommand::Throttle => "throttle",
        }
    }

    /// The quantity its column holds, as [`CsvMapping::quantity_of`] names it.
    fn quantity(self) -> &'static str {
        match self {
            CsvZCommand::VerticalVelocity => "speed",
            CsvZCommand::Thrust => "force",
            CsvZCommand::Throttle => "throttle",
        }
    }
}

/// Where a quaternion's scalar part is among its four columns.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ScalarAt {
    /// `x, y, z, w` (ROS, Eigen's coefficients, scipy).
    #[default]
    Last,
    /// `w, x, y, z` (PX4's `q[0..4]`, Crazyflie, MATLAB).
    First,
}

impl ScalarAt {
    /// `[x, y, z, w]` from four values in this order.
    pub fn xyzw(self, v: &[f64]) -> [f64; 4] {
        match self {
            ScalarAt::Last => [v[0], v[1], v[2], v[3]],
            ScalarAt::First => [v[1], v[2], v[3], v[0]],
        }
    }
}

/// The convention of Euler angle columns (roll about x, pitch about y, yaw about z).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
pub enum EulerConvention {
    /// Yaw, then pitch about the new y, then roll about the newest x: `R = Rz Ry Rx` (the
    /// aerospace convention: PX4, ROS's RPY, Crazyflie, dnnctl's own).
    #[serde(rename = "zyx_intrinsic", alias = "xyz_extrinsic")]
    ZyxIntrinsic,
    /// Roll, then pitch about the new y, then yaw about the newest z: `R = Rx Ry Rz`.
    #[serde(rename = "xyz_intrinsic", alias = "zyx_extrinsic")]
    XyzIntrinsic,
}

/// The world frame of a CSV export.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum WorldFrame {
    #[default]
    Enu,
    /// North, east, down (PX4, many autopilots): `(x, y, z) -> (y, x, -z)`, yaw `-> pi/2 - yaw`.
    Ned,
}

/// A unit a CSV column is in; values are converted to SI (m, m/s, rad, s).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
pub enum Unit {
    #[serde(rename = "deg")]
    Deg,
    #[serde(rename = "rad")]
    Rad,
    #[serde(rename = "mm")]
    Mm,
    #[serde(rename = "m")]
    M,
    #[serde(rename = "m/s")]
    MPerS,
    /// Standard gravity, 9.80665 m/s^2 (the CGPM's 1901 definition).
    #[serde(rename = "g")]
    G,
    #[serde(rename = "ms")]
    Ms,
    #[serde(rename = "us")]
    Us,
    #[serde(rename = "ns")]
    Ns,
    #[serde(rename = "s")]
    S,
}

impl Unit {
    /// SI units per unit.
    pub fn factor(self) -> f64 {
        match self {
            Unit::Deg => std::f64::consts::PI / 180.0,
            Unit::Mm => 1e-3,
            Unit::G => 9.80665,
            Unit::Ms => 1e-3,
            Unit::Us => 1e-6,
            Unit::Ns => 1e-9,
            Unit::Rad | Unit::M | Unit::MPerS | Unit::S => 1.0,
        }
    }

    /// As a mapping file spells it.
    pub fn name(self) -> &'static str {
        match self {
            Unit::Deg => "deg",
            Unit::Rad => "rad",
            Unit::Mm => "mm",
            Unit::M => "m",
            Unit::MPerS => "m/s",
            Unit::G => "g",
            Unit::Ms => "ms",
            Unit::Us => "us",
            Unit::Ns => "ns",
            Unit::S => "s",
        }
    }

    /// The quantity: "angle", "length", "speed", "acceleration" or "time".
    pub fn quantity(self) -> &'static str {
        match self {
            Unit::Deg | Unit::Rad => "angle",
            Unit::Mm | Unit::M => "length",
            Unit::MPerS => "speed",
            Unit::G => "acceleration",
            Unit::Ms | Unit::Us | Unit::Ns | Unit::S => "time",
        }
    }
}

/// How one CSV column becomes a number in SI units:
/// `value = sign * scale * raw * unit + offset` (offset in the SI unit).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FieldTransform {
    pub unit: Option<Unit>,
    pub scale: f64,
    pub offset: f64,
    /// 1 or -1.
    pub sign: f64,
}

impl Default for FieldTransform {
    fn default() -> Self {
        FieldTransform {
            unit: None,
            scale: 1.0,
            offset: 0.0,
            sign: 1.0,
        }
    }
}

impl FieldTransform {
    pub fn apply(&self, raw: f64) -> f64 {
        self.sign * self.scale * raw * self.unit.map_or(1.0, Unit::factor) + self.offset
    }
}

/// One condition of a `where` row filter.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    pub column: String,
    pub op: &'static str,
    pub value: f64,
}

impl Condition {
    pub fn holds(&self, x: f64) -> bool {
        match self.op {
            ">" => x > self.value,
            ">=" => x >= self.value,
            "<" => x < self.value,
            "<=" => x <= self.value,
            "==" => x == self.value,
            _ => x != self.value,
        }
    }
}

/// Parses a `where` filter: `COLUMN OP NUMBER`, conditions joined by ` and `.
pub fn parse_filter(s: &str) -> Result<Vec<Condition>, String> {
    let mut out = Vec::new();
    for part in s.split(" and ") {
        let p = part.trim();
        let op = [">=", "<=", "==", "!=", ">", "<"]
            .into_iter()
            .find(|op| p.contains(op))
            .ok_or_else(|| {
                format!("`{p}`: expected `COLUMN OP NUMBER` with OP one of > >= < <= == !=")
            })?;
        let (c, v) = p.split_once(op).unwrap_or_default();
        let value: f64 = v
            .trim()
            .parse()
            .map_err(|_| format!("`{p}`: `{}` is not a number", v.trim()))?;
        if c.trim().is_empty() || !value.is_finite() {
            return Err(format!("`{p}`: expected `COLUMN OP NUMBER`"));
        }
        out.push(Condition {
            column: c.trim().to_string(),
            op,
            value,
        });
    }
    Ok(out)
}

fn default_unit() -> String {
    "s".into()
}

impl CsvMapping {
    /// The columns `dnnctl fly --format csv` writes.
    pub fn fly() -> CsvMapping {
        let s = |v: &[&str]| v.iter().map(|c| c.to_string()).collect::<Vec<_>>();
        CsvMapping {
            time: "t_s".into(),
            time_unit: "s".into(),
            position: s(&["x_m", "y_m", "z_m"]),
            velocity: Some(s(&["vx_m_s", "vy_m_s", "vz_m_s"])),
            yaw: None,
            quaternion: Some(s(&["qx", "qy", "qz", "qw"])),
            quaternion_scalar: ScalarAt::Last,
            euler: None,
            euler_unit: None,
            euler_convention: None,
            reference_position: s(&["ref_x_m", "ref_y_m", "ref_z_m"]),
            reference_velocity: Some(s(&["ref_vx_m_s", "ref_vy_m_s", "ref_vz_m_s"])),
            command: s(&["cmd_pitch_rad", "cmd_roll_rad", "cmd_vz_m_s"]),
            command_quaternion: None,
            command_quaternion_scalar: ScalarAt::Last,
            command_z: None,
            z_command: None,
            hover_throttle: None,
            hover_thrust_n: None,
            delimiter: None,
            frame: WorldFrame::Enu,
            velocity_frame: Frame::World,
            filter: None,
            fields: BTreeMap::new(),
        }
    }

    /// The quantity a mapped column holds ("length", "speed", "angle"; the z command's
    /// "force" or "throttle" as `z_command` says), None for unitless (quaternion) or
    /// unmapped columns.
    pub fn quantity_of(&self, col: &str) -> Option<&'static str> {
        let is = |v: &[String]| v.iter().any(|c| c == col);
        let opt = |v: &Option<Vec<String>>| v.as_deref().is_some_and(is);
        if is(&self.position) || is(&self.reference_position) {
            Some("length")
        } else if opt(&self.velocity) || opt(&self.reference_velocity) {
            Some("speed")
        } else if self.yaw.as_deref() == Some(col) || is(&self.command[..2.min(self.command.len())])
        {
            Some("angle")
        } else if self.command.get(2).map(String::as_str) == Some(col)
            || self.command_z.as_deref() == Some(col)
        {
            Some(self.z_command.map_or("speed", CsvZCommand::quantity))
        } else if opt(&self.euler) {
            Some("angle")
        } else {
            None
        }
    }

    /// Every column the table maps (as the mapping spells them), the filter's included: the
    /// columns a `[csv.fields]` transform may name.
    pub fn mapped_columns(&self) -> Vec<String> {
        let mut out: Vec<String> = std::iter::once(&self.time)
            .chain(&self.position)
            .chain(self.velocity.iter().flatten())
            .chain(self.yaw.iter())
            .chain(self.quaternion.iter().flatten())
            .chain(self.euler.iter().flatten())
            .chain(&self.reference_position)
            .chain(self.reference_velocity.iter().flatten())
            .chain(&self.command)
            .chain(self.command_quaternion.iter().flatten())
            .chain(self.command_z.iter())
            .cloned()
            .collect();
        if let Some(f) = &self.filter {
            out.extend(
                parse_filter(f)
                    .unwrap_or_default()
                    .into_iter()
                    .map(|c| c.column),
            );
        }
        out
    }

    /// Whether the mapping names command columns: without them the log is a tracking log
    /// (pose and reference only), which `identify` and `evaluate --log` read and `ingest`
    /// refuses.
    pub fn has_commands(&self) -> bool {
        !self.command.is_empty() || self.command_quaternion.is_some()
    }

    /// The command role's columns: the three commands, or the quaternion setpoint's four
    /// and the z command.
    pub fn command_columns(&self) -> Vec<&String> {
        match &self.command_quaternion {
            Some(q) => q.iter().chain(self.command_z.iter()).collect(),
            None => self.command.iter().collect(),
        }
    }

    /// Checks the attitude keys (one of `yaw`, `quaternion`, `euler`, each complete) and the
    /// command keys (`command`, or `command_quaternion` with `command_z`).
    pub fn check_attitude_and_command(&self) -> Result<(), String> {
        let given = [
            self.yaw.is_some(),
            self.quaternion.is_some(),
            self.euler.is_some(),
        ];
        if given.iter().filter(|g| **g).count() > 1 {
            return Err(
                "give one of yaw, quaternion and euler (the orientation is one of \
                        them)"
                    .into(),
            );
        }
        let count = |k: &str, v: &Option<Vec<String>>, n: usize, what: &str| match v {
            Some(v) if v.len() != n => Err(format!(
                "{k}: expected {n} column names ({what}), found {}",
                v.len()
            )),
            _ => Ok(()),
        };
        count("quaternion", &self.quaternion, 4, "x, y, z, w by default")?;
        count(
            "command_quaternion",
            &self.command_quaternion,
            4,
            "x, y, z, w by default",
        )?;
        count("euler", &self.euler, 3, "roll, pitch, yaw")?;
        if self.euler.is_some() {
            match self.euler_unit {
                Some(Unit::Deg | Unit::Rad) => {}
                Some(u) => {
                    return Err(format!(
                        "euler_unit = \"{}\": expected \"deg\" or \"rad\"",
                        u.name()
                    ))
                }
                None => return Err("euler needs euler_unit (\"deg\" or \"rad\")".into()),
            }
            if self.euler_convention.is_none() {
                return Err(
                    "euler needs euler_convention (\"zyx_intrinsic\": R = Rz Ry Rx, \
                            the aerospace one; or \"xyz_intrinsic\")"
                        .into(),
                );
            }
        } else if self.euler_unit.is_some() || self.euler_convention.is_some() {
            return Err("euler_unit and euler_convention go with euler".into());
        }
        match (
            &self.command_quaternion,
            self.command.len(),
            &self.command_z,
        ) {
            // No command at all: a tracking log (pose and reference only).
            (None, 0 | 3, None) | (Some(_), 0, Some(_)) => Ok(()),
            (None, n, None) => Err(format!(
                "command: expected 3 column names (x, y, z axis commands), found {n} (leave \
                 command out for a tracking log without commands)"
            )),
            (Some(_), 0, None) => Err("command_quaternion needs command_z (the z command \
                                       column)"
                .into()),
            (Some(_), _, _) => Err("give command or command_quaternion with command_z, not \
                                    both"
                .into()),
            (None, _, Some(_)) => Err("command_z goes with command_quaternion (else the z \
                                       command is command's third column)"
                .into()),
        }
    }

    /// The z command column (`command`'s third, or `command_z`).
    pub fn z_column(&self) -> Option<&String> {
        self.command_columns().last().copied()
    }

    /// Checks the z command keys: the hover keys in range, and only with
    /// `z_command = "throttle"`. The errors name the key (with its table).
    pub fn check_z_command(&self) -> Result<(), String> {
        crate::ulog::throttle::check_mapping(self.hover_keys())?;
        if self.z_command == Some(CsvZCommand::Throttle) {
            return Ok(());
        }
        let given = [
            ("hover_throttle", self.hover_throttle.is_some()),
            ("hover_thrust_n", self.hover_thrust_n.is_some()),
        ];
        match given.iter().find(|g| g.1) {
            Some((key, _)) => Err(format!(
                "csv.{key} goes with csv.z_command = \"throttle\" (a normalised z command), but \
                 the z command is {}",
                match self.z_command {
                    Some(z) => format!("declared z_command = \"{}\"", z.name()),
                    None => "undeclared (a vertical velocity)".into(),
                }
            )),
            None => Ok(()),
        }
    }

    /// Seconds per unit of the time column.
    pub fn time_scale(&self) -> Result<f64, String> {
        Ok(match self.time_unit.as_str() {
            "s" => 1.0,
            "ms" => 1e-3,
            "us" => 1e-6,
            "ns" => 1e-9,
            u => return Err(format!("time_unit `{u}`: expected s, ms, us or ns")),
        })
    }
}
