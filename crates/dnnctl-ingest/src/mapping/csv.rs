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
    pub reference_position: Vec<String>,
    pub reference_velocity: Option<Vec<String>>,
    pub command: Vec<String>,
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
            reference_position: s(&["ref_x_m", "ref_y_m", "ref_z_m"]),
            reference_velocity: Some(s(&["ref_vx_m_s", "ref_vy_m_s", "ref_vz_m_s"])),
            command: s(&["cmd_pitch_rad", "cmd_roll_rad", "cmd_vz_m_s"]),
            delimiter: None,
            frame: WorldFrame::Enu,
            velocity_frame: Frame::World,
            filter: None,
            fields: BTreeMap::new(),
        }
    }

    /// The quantity a mapped column holds ("length", "speed", "angle"), None for unitless
    /// (quaternion) or unmapped columns.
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
        } else if self.command.get(2).map(String::as_str) == Some(col) {
            Some("speed")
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
            .chain(&self.reference_position)
            .chain(self.reference_velocity.iter().flatten())
            .chain(&self.command)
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
