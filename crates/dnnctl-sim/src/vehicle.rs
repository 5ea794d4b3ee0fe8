//! Vehicle files: everything that makes one simulated vehicle differ from another, as a TOML
//! file with the unit in every key and a `source` per value (measured, identified with its
//! fit quality, or assumed). The built-in Bebop 2-class vehicle is `data/vehicles/bebop2.toml`,
//! compiled in; [`SimConfig::default`] holds the same values (tested).
//!
//! Each key is `key = { value = ..., source = "..." }`. An optional `[pid]` table holds the
//! PID that flew the logs a vehicle was identified from (`dnnctl identify`), per axis
//! `x = { kp = ..., ki = ..., kd = ..., integral_limit = ... }` and a `source`.
//!
//! A file must give every key of [`KEYS`], no other, each finite and in its range: the error
//! names the file and the key. One key is optional: `z_command = { value = "thrust", source
//! = "..." }` says that the vehicle takes a collective thrust in newtons on its z channel
//! (hover `mass_kg * gravity_m_s2`, limits `[0, max_thrust_n]`); without it, or with
//! `"vertical_velocity"`, it takes a vertical velocity (the Bebop's), and a file without it
//! is read, flown and written exactly as before the key existed.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use crate::params::ZCommand;
use crate::pid::{AxisGains, PidGains};
use crate::sim::SimConfig;

/// The built-in vehicle file.
pub const BUILTIN_TOML: &str = include_str!("../../../data/vehicles/bebop2.toml");
/// How the built-in vehicle is named in messages and sources.
pub const BUILTIN_NAME: &str = "data/vehicles/bebop2.toml (built in)";

/// One key of a vehicle file: its name, how many numbers it holds, its range and whether
/// the lower end is allowed.
#[derive(Debug, Clone, Copy)]
pub struct Key {
    pub name: &'static str,
    pub len: usize,
    pub lo: f64,
    pub lo_inclusive: bool,
    pub hi: f64,
    /// The unit, for messages.
    pub unit: &'static str,
}

const fn key(
    name: &'static str,
    len: usize,
    lo: f64,
    lo_inclusive: bool,
    hi: f64,
    unit: &'static str,
) -> Key {
    Key {
        name,
        len,
        lo,
        lo_inclusive,
        hi,
        unit,
    }
}

/// Every key of a vehicle file, in file order. The ranges are the simulator's
/// ([`SimConfig::validate`]) where it has one.
pub const KEYS: [Key; 21] = [
    key("mass_kg", 1, 0.0, false, 1e3, "kg"),
    key("inertia_kg_m2", 3, 0.0, false, 100.0, "kg m^2"),
    key("max_thrust_n", 1, 0.0, false, 1e5, "N"),
    key("max_torque_n_m", 3, 0.0, false, 1e3, "N m"),
    key("motor_time_constant_s", 1, 0.0, true, 1.0, "s"),
    key(
        "attitude_natural_frequency_rad_s",
        1,
        0.0,
        false,
        1e3,
        "rad/s",
    ),
    key("attitude_damping_ratio", 1, 0.0, false, 10.0, ""),
    key("vertical_velocity_gain_1_s", 1, 0.0, false, 1e3, "1/s"),
    key("max_rate_rad_s", 1, 0.0, false, 100.0, "rad/s"),
    key("mass_factor", 1, 0.0, false, 1.9, ""),
    key("max_tilt_rad", 1, 0.0, false, 1.0471975511965976, "rad"),
    key("max_vertical_speed_m_s", 1, 0.0, false, 100.0, "m/s"),
    key("max_yaw_rate_rad_s", 1, 0.0, false, 100.0, "rad/s"),
    key("latency_s", 1, 0.0, true, 2.0, "s"),
    key("control_rate_hz", 1, 0.0, false, 1e3, "Hz"),
    key("drag_n_s_per_m", 1, 0.0, true, 10.0, "N s/m"),
    key("mocap_rate_hz", 1, 0.0, false, 1e3, "Hz"),
    key("position_noise_std_m", 1, 0.0, true, 1.0, "m"),
    key("attitude_noise_std_rad", 1, 0.0, true, 1.0, "rad"),
    key("velocity_window", 1, 1.0, true, 1e3, "samples"),
    // Kept last: gravity is not a vehicle property but the file says which was assumed.
    key("gravity_m_s2", 1, 0.0, false, 100.0, "m/s^2"),
];

/// A value and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Sourced {
    pub value: Vec<f64>,
    pub source: String,
}

/// The PID stored with a vehicle (the one that flew its logs).
#[derive(Debug, Clone, PartialEq)]
pub struct VehiclePid {
    pub gains: PidGains,
    pub source: String,
}

/// The optional key that says what the z command is.
pub const Z_COMMAND_KEY: &str = "z_command";

/// What the z command is, and where that came from.
#[derive(Debug, Clone, PartialEq)]
pub struct SourcedZCommand {
    pub value: ZCommand,
    pub source: String,
}

/// A vehicle file, read and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    pub name: String,
    /// Every key of [`KEYS`].
    pub values: BTreeMap<&'static str, Sourced>,
    /// `z_command`, when the file gives it (`None`: vertical velocity, not written).
    pub z_command: Option<SourcedZCommand>,
    pub pid: Option<VehiclePid>,
}

/// A vehicle file that cannot be used: the file, the key (or `None` for the file as a
/// whole) and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleError {
    pub path: PathBuf,
    pub key: Option<String>,
    pub what: String,
}

impl fmt::Display for VehicleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.key {
            Some(k) => write!(
                f,
                "vehicle file {}: key `{k}`: {}",
                self.path.display(),
                self.what
            ),
            None => write!(f, "vehicle file {}: {}", self.path.display(), self.what),
        }
    }
}

impl std::error::Error for VehicleError {}

fn range_text(k: &Key) -> String {
    let (open, close) = (if k.lo_inclusive { '[' } else { '(' }, ']');
    format!("{open}{}, {}{close} {}", k.lo, k.hi, k.unit)
}

/// Whether `v` is in the key's range (NaN is not).
pub fn in_range(k: &Key, v: f64) -> bool {
    v.is_finite() && v <= k.hi && (v > k.lo || (k.lo_inclusive && v == k.lo))
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

impl Vehicle {
    /// The built-in Bebop 2-class vehicle.
    pub fn builtin() -> Vehicle {
        Vehicle::parse(BUILTIN_TOML, Path::new(BUILTIN_NAME))
            .expect("the built-in vehicle file is valid (tested)")
    }

    /// Reads and checks a vehicle file.
    pub fn read(path: &Path) -> Result<Vehicle, VehicleError> {
        let text = std::fs::read_to_string(path).map_err(|e| VehicleError {
            path: path.to_path_buf(),
            key: None,
            what: format!("cannot read it: {e}"),
        })?;
        Vehicle::parse(&text, path)
    }

    /// Parses and checks the text of a vehicle file (`path` is for messages).
    pub fn parse(text: &str, path: &Path) -> Result<Vehicle, VehicleError> {
        let err = |key: Option<&str>, what: String| VehicleError {
            path: path.to_path_buf(),
            key: key.map(str::to_string),
            what,
        };
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| err(None, format!("not valid TOML: {}", e.message())))?;
        let name = match table.get("name") {
            Some(toml::Value::String(s)) => s.clone(),
            Some(_) => return Err(err(Some("name"), "expected a string".into())),
            None => path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
        };
        for k in table.keys() {
            let known = k == "name" || k == "pid" || k == Z_COMMAND_KEY;
            if !known && !KEYS.iter().any(|key| key.name == k) {
                return Err(err(
                    Some(k),
                    format!(
                        "unknown key (expected one of: name, pid, {Z_COMMAND_KEY}, {})",
                        KEYS.map(|k| k.name).join(", ")
                    ),
                ));
            }
        }
        let mut values = BTreeMap::new();
        for k in &KEYS {
            let Some(entry) = table.get(k.name) else {
                return Err(err(
                    Some(k.name),
                    format!(
                        "missing (every vehicle file gives it: `{} = {{ value = ..., source = \"...\" }}`, {})",
                        k.name,
                        range_text(k)
                    ),
                ));
            };
            values.insert(k.name, sourced(entry, k).map_err(|w| err(Some(k.name), w))?);
        }
        let pid = table
            .get("pid")
            .map(|p| pid_table(p).map_err(|(key, w)| err(Some(&key), w)))
            .transpose()?;
        let z_command = table
            .get(Z_COMMAND_KEY)
            .map(|z| sourced_z_command(z).map_err(|w| err(Some(Z_COMMAND_KEY), w)))
            .transpose()?;
        let v = Vehicle {
            name,
            values,
            z_command,
            pid,
        };
        let mut c = SimConfig::default();
        v.apply(&mut c);
        c.validate().map_err(|e| err(None, e.to_string()))?;
        Ok(v)
    }

    /// What the vehicle takes on its z channel.
    pub fn z_command(&self) -> ZCommand {
        self.z_command
            .as_ref()
            .map_or(ZCommand::default(), |z| z.value)
    }

    /// The first number of a key.
    pub fn get(&self, key: &str) -> f64 {
        self.values[key].value[0]
    }

    fn get3(&self, key: &str) -> [f64; 3] {
        let v = &self.values[key].value;
        [v[0], v[1], v[2]]
    }

    /// Sets a key (which must be one of [`KEYS`]).
    pub fn set(&mut self, key: &'static str, value: Vec<f64>, source: String) {
        self.values.insert(key, Sourced { value, source });
    }

    /// Writes the vehicle's values into a simulator configuration (the other settings,
    /// duration, seed, wind, are left as they are).
    pub fn apply(&self, c: &mut SimConfig) {
        let v = &mut c.vehicle;
        v.mass_kg = self.get("mass_kg");
        v.inertia_kg_m2 = self.get3("inertia_kg_m2");
        v.gravity_m_s2 = self.get("gravity_m_s2");
        v.max_thrust_n = self.get("max_thrust_n");
        v.max_torque_n_m = self.get3("max_torque_n_m");
        v.motor_time_constant_s = self.get("motor_time_constant_s");
        v.max_tilt_rad = self.get("max_tilt_rad");
        v.max_rate_rad_s = self.get("max_rate_rad_s");
        v.max_vertical_speed_m_s = self.get("max_vertical_speed_m_s");
        v.max_yaw_rate_rad_s = self.get("max_yaw_rate_rad_s");
        v.z_command = self.z_command();
        c.inner.attitude_natural_frequency_rad_s = self.get("attitude_natural_frequency_rad_s");
        c.inner.attitude_damping_ratio = self.get("attitude_damping_ratio");
        c.inner.vertical_velocity_gain_1_s = self.get("vertical_velocity_gain_1_s");
        c.disturbances.mass_factor = self.get("mass_factor");
        c.disturbances.drag_n_s_per_m = self.get("drag_n_s_per_m");
        c.latency_s = self.get("latency_s");
        c.control_rate_hz = self.get("control_rate_hz");
        c.sensing.mocap_rate_hz = self.get("mocap_rate_hz");
        c.sensing.position_noise_std_m = self.get("position_noise_std_m");
        c.sensing.attitude_noise_std_rad = self.get("attitude_noise_std_rad");
        c.sensing.velocity_window = self.get("velocity_window").round() as usize;
    }

    /// The vehicle file's text: a header of comment lines, then every key with its source.
    pub fn to_toml(&self, header: &[String]) -> String {
        let mut out = String::new();
        for line in header {
            out.push_str(&format!("# {line}\n"));
        }
        out.push_str(&format!("\nname = {}\n\n", quote(&self.name)));
        for k in &KEYS {
            let s = &self.values[k.name];
            let value = if k.len == 1 {
                float(s.value[0], k.name == "velocity_window")
            } else {
                let parts: Vec<String> = s.value.iter().map(|v| float(*v, false)).collect();
                format!("[{}]", parts.join(", "))
            };
            out.push_str(&format!(
                "{} = {{ value = {value}, source = {} }}\n",
                k.name,
                quote(&s.source)
            ));
        }
        if let Some(z) = &self.z_command {
            out.push_str(&format!(
                "{Z_COMMAND_KEY} = {{ value = {}, source = {} }}\n",
                quote(z.value.name()),
                quote(&z.source)
            ));
        }
        if let Some(pid) = &self.pid {
            out.push_str(&format!("\n[pid]\nsource = {}\n", quote(&pid.source)));
            for (axis, g) in ["x", "y", "z"].iter().zip(&pid.gains.axes) {
                out.push_str(&format!(
                    "{axis} = {{ kp = {}, ki = {}, kd = {}, integral_limit = {} }}\n",
                    float(g.kp, false),
                    float(g.ki, false),
                    float(g.kd, false),
                    float(g.integral_limit, false)
                ));
            }
        }
        out
    }
}

/// A TOML float that reads back to the same bits (an integer for a count).
fn float(v: f64, integer: bool) -> String {
    if integer {
        return format!("{}", v.round() as i64);
    }
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

fn quote(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

fn sourced(entry: &toml::Value, k: &Key) -> Result<Sourced, String> {
    let shape = if k.len == 1 {
        "a number"
    } else {
        "an array of 3 numbers"
    };
    let Some(t) = entry.as_table() else {
        return Err(format!(
            "expected a table `{{ value = ..., source = \"...\" }}` with {shape} in `value`"
        ));
    };
    for field in t.keys() {
        if field != "value" && field != "source" {
            return Err(format!(
                "unknown field `{field}` (expected `value` and `source`)"
            ));
        }
    }
    let source =
        match t.get("source") {
            Some(toml::Value::String(s)) if !s.trim().is_empty() => s.clone(),
            _ => return Err(
                "no `source` (every value says where it came from: measured, identified, assumed)"
                    .into(),
            ),
        };
    let value: Vec<f64> = match t.get("value") {
        None => return Err(format!("no `value` (expected {shape})")),
        Some(v) if k.len == 1 => {
            vec![number(v).ok_or(format!("`value` is not a number (expected {shape})"))?]
        }
        Some(toml::Value::Array(a)) if a.len() == k.len => a
            .iter()
            .map(number)
            .collect::<Option<Vec<f64>>>()
            .ok_or(format!(
                "`value` holds something other than numbers (expected {shape})"
            ))?,
        Some(_) => return Err(format!("`value` is not {shape}")),
    };
    for v in &value {
        if !in_range(k, *v) {
            return Err(format!("value {v} must be in {}", range_text(k)));
        }
    }
    if k.name == "velocity_window" && value[0].fract() != 0.0 {
        return Err(format!(
            "value {} must be a whole number of samples",
            value[0]
        ));
    }
    Ok(Sourced { value, source })
}

/// `z_command = { value = "thrust" | "vertical_velocity", source = "..." }`.
fn sourced_z_command(entry: &toml::Value) -> Result<SourcedZCommand, String> {
    let expected = "expected `{ value = \"vertical_velocity\" or \"thrust\", source = \"...\" }`";
    let t = entry.as_table().ok_or(expected.to_string())?;
    if let Some(field) = t.keys().find(|f| *f != "value" && *f != "source") {
        return Err(format!("unknown field `{field}` ({expected})"));
    }
    let value = match t.get("value") {
        Some(toml::Value::String(s)) => {
            ZCommand::from_name(s).ok_or(format!("value {s:?} is not a z command ({expected})"))?
        }
        _ => return Err(format!("no string `value` ({expected})")),
    };
    match t.get("source") {
        Some(toml::Value::String(s)) if !s.trim().is_empty() => Ok(SourcedZCommand {
            value,
            source: s.clone(),
        }),
        _ => Err(format!("no `source` ({expected})")),
    }
}

fn pid_table(p: &toml::Value) -> Result<VehiclePid, (String, String)> {
    let bad = |key: &str, what: String| (format!("pid.{key}"), what);
    let t = p
        .as_table()
        .ok_or_else(|| ("pid".to_string(), "expected a table".to_string()))?;
    let mut gains = PidGains::default();
    for k in t.keys() {
        if !["source", "x", "y", "z"].contains(&k.as_str()) {
            return Err(bad(k, "unknown key (expected source, x, y, z)".into()));
        }
    }
    let source = match t.get("source") {
        Some(toml::Value::String(s)) => s.clone(),
        _ => {
            return Err(bad(
                "source",
                "missing (a string saying where the gains came from)".into(),
            ))
        }
    };
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let Some(a) = t.get(*axis).and_then(|a| a.as_table()) else {
            return Err(bad(
                axis,
                "missing (expected { kp, ki, kd, integral_limit })".into(),
            ));
        };
        let get = |name: &str| -> Result<f64, (String, String)> {
            let v = a
                .get(name)
                .and_then(number)
                .ok_or_else(|| bad(&format!("{axis}.{name}"), "missing or not a number".into()))?;
            if !v.is_finite() || !(0.0..=crate::pid::MAX_GAIN).contains(&v) {
                return Err(bad(
                    &format!("{axis}.{name}"),
                    format!("value {v} must be in [0, {}]", crate::pid::MAX_GAIN),
                ));
            }
            Ok(v)
        };
        gains.axes[i] = AxisGains {
            kp: get("kp")?,
            ki: get("ki")?,
            kd: get("kd")?,
            integral_limit: get("integral_limit")?,
        };
        for k in a.keys() {
            if !["kp", "ki", "kd", "integral_limit"].contains(&k.as_str()) {
                return Err(bad(
                    &format!("{axis}.{k}"),
                    "unknown key (expected kp, ki, kd, integral_limit)".into(),
                ));
            }
        }
    }
    Ok(VehiclePid { gains, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_file_is_the_simulators_default() {
        let mut c = SimConfig::default();
        let v = Vehicle::builtin();
        v.apply(&mut c);
        assert_eq!(c, SimConfig::default());
        assert_eq!(v.name, "bebop2");
    }

    #[test]
    fn a_file_without_z_command_takes_vertical_velocity_and_is_written_as_before() {
        let v = Vehicle::builtin();
        assert_eq!(v.z_command(), ZCommand::VerticalVelocity);
        assert!(!v.to_toml(&[]).contains("z_command"));
        let text =
            format!("{BUILTIN_TOML}\nz_command = {{ value = \"thrust\", source = \"x\" }}\n");
        let t = Vehicle::parse(&text, Path::new("t.toml")).unwrap();
        let mut c = SimConfig::default();
        t.apply(&mut c);
        assert_eq!(c.vehicle.z_command, ZCommand::Thrust);
    }

    #[test]
    fn a_written_file_reads_back_the_same() {
        let mut v = Vehicle::builtin();
        v.set(
            "latency_s",
            vec![0.07300000000000001],
            "identified: \"R^2\" 0.99".into(),
        );
        v.pid = Some(VehiclePid {
            gains: PidGains::default(),
            source: "identified".into(),
        });
        let text = v.to_toml(&["a header".into()]);
        let back = Vehicle::parse(&text, Path::new("x.toml")).unwrap();
        assert_eq!(back, v);
    }

    #[test]
    fn bad_files_name_the_key_and_the_file() {
        let p = Path::new("my.toml");
        let cases = [
            (
                BUILTIN_TOML.replace("mass_kg = { value = 0.5", "mass_kg = { value = -0.5"),
                "mass_kg",
                "(0, 1000] kg",
            ),
            (
                BUILTIN_TOML.replace("latency_s = { value = 0.05", "latency_s = { value = nan"),
                "latency_s",
                "[0, 2] s",
            ),
            (
                format!("{BUILTIN_TOML}\nlatency_ms = {{ value = 1, source = \"x\" }}\n"),
                "latency_ms",
                "unknown key",
            ),
            (
                BUILTIN_TOML
                    .lines()
                    .filter(|l| !l.starts_with("drag_n_s_per_m"))
                    .collect::<Vec<_>>()
                    .join("\n"),
                "drag_n_s_per_m",
                "missing",
            ),
            (
                BUILTIN_TOML.replace("value = 4.0, source = \"assumed\"", "value = 4.0"),
                "vertical_velocity_gain_1_s",
                "no `source`",
            ),
            (
                BUILTIN_TOML.replace("[0.0023, 0.0023, 0.0046]", "[0.0023, 0.0023]"),
                "inertia_kg_m2",
                "array of 3",
            ),
            (
                format!("{BUILTIN_TOML}\nz_command = {{ value = \"throttle\", source = \"x\" }}\n"),
                "z_command",
                "\"throttle\" is not a z command",
            ),
            (
                format!("{BUILTIN_TOML}\nz_command = {{ value = \"thrust\" }}\n"),
                "z_command",
                "no `source`",
            ),
            (
                format!("{BUILTIN_TOML}\nz_command = \"thrust\"\n"),
                "z_command",
                "expected `{ value",
            ),
        ];
        for (text, key, what) in cases {
            let e = Vehicle::parse(&text, p).unwrap_err();
            assert_eq!(e.key.as_deref(), Some(key), "{e}");
            let msg = e.to_string();
            assert!(
                msg.contains("my.toml") && msg.contains(key) && msg.contains(what),
                "{msg}"
            );
        }
    }
}
