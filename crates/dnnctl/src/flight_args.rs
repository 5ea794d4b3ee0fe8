//! Command-line options shared by every subcommand that flies the simulator (`fly`, later
//! `evaluate`): the trajectory, the vehicle and its disturbances, sensing and timing.
//!
//! The ranges are checked by the simulator crate (`SimConfig::validate`,
//! `PidGains::validate`, `BuiltIn::new`), before anything flies; this module only turns the
//! setting an error names back into the option that set it, so that the message says
//! `--duration 1e9: must be in (0, 1800] s`.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use clap::ValueEnum;
use dnnctl_sim::pid::{AxisGains, PidGains};
use dnnctl_sim::sim::{ConfigError, SimConfig, MAX_DURATION_S};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape, Trajectory, TrajectoryError};
use dnnctl_sim::vehicle::Vehicle;
use dnnctl_sim::wind::Disturbances;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TrajectoryKind {
    Circle,
    Eight,
    Square,
    Hover,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlaneArg {
    Xy,
    Xz,
    Yz,
}

impl From<PlaneArg> for Plane {
    fn from(p: PlaneArg) -> Plane {
        match p {
            PlaneArg::Xy => Plane::Xy,
            PlaneArg::Xz => Plane::Xz,
            PlaneArg::Yz => Plane::Yz,
        }
    }
}

/// Which reference to fly.
#[derive(clap::Args, Debug, Clone)]
pub struct TrajectoryArgs {
    /// Built-in trajectory [default: circle].
    #[arg(long, value_enum)]
    pub trajectory: Option<TrajectoryKind>,
    /// Plane of the trajectory.
    #[arg(long, value_enum, default_value = "xy")]
    pub plane: PlaneArg,
    /// Circle radius, m (up to 100).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub radius: f64,
    /// Eight-shaped curve: half-width, m (up to 100).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub size: f64,
    /// Square: side, m (up to 100).
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    pub side: f64,
    /// Speed along the path (for the eight: mean speed), m/s (up to 50).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub speed: f64,
    /// Centre of the trajectory `x,y,z`, m (high enough to keep the xz and yz shapes clear of the ground).
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 0.0, 2.0], allow_negative_numbers = true)]
    pub centre: Vec<f64>,
    /// Hover at the first point before the trajectory starts, s (0 to 1800).
    #[arg(long, default_value_t = 5.0)]
    pub hover: f64,
    /// Fly a reference read from a CSV file (t_s, x_m, y_m, z_m, optional vx_m_s, vy_m_s, vz_m_s) instead.
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
}

impl TrajectoryArgs {
    pub fn build(&self) -> Result<Box<dyn Trajectory>> {
        if let Some(path) = &self.reference {
            return Ok(Box::new(dnnctl_lab::reference::read_reference_csv(path)?));
        }
        let built = self.built_in(
            self.trajectory.unwrap_or(TrajectoryKind::Circle),
            &self.centre,
        )?;
        Ok(Box::new(built))
    }

    /// The built-in trajectory `kind` with these options, centred at `centre`.
    fn built_in(&self, kind: TrajectoryKind, centre: &[f64]) -> Result<BuiltIn> {
        let shape = match kind {
            TrajectoryKind::Circle => Shape::Circle {
                radius_m: self.radius,
                speed_m_s: self.speed,
            },
            TrajectoryKind::Eight => Shape::Eight {
                size_m: self.size,
                speed_m_s: self.speed,
            },
            TrajectoryKind::Square => Shape::Square {
                side_m: self.side,
                speed_m_s: self.speed,
            },
            TrajectoryKind::Hover => Shape::Hover,
        };
        let c = triple(centre, "centre")?;
        BuiltIn::new(shape, self.plane.into(), c, self.hover).map_err(|e| match e {
            TrajectoryError::OutOfRange {
                setting,
                value,
                requirement,
            } => {
                let flag = match setting {
                    "radius_m" => "radius",
                    "size_m" => "size",
                    "side_m" => "side",
                    "speed_m_s" => "speed",
                    "hover_s" => "hover",
                    "centre_m" => "centre",
                    other => other,
                };
                anyhow!("--{flag} {value}: must {requirement}")
            }
            other => other.into(),
        })
    }

    /// Checks the options without reading files: the shape's (also when a --reference is
    /// given, so that a bad --hover is refused either way).
    pub fn validate(&self) -> Result<()> {
        let shape_only = TrajectoryArgs {
            reference: None,
            ..self.clone()
        };
        shape_only.build()?;
        // The shape options of the other shapes too (a NaN --size with a circle was taken
        // without a word): their ranges only, each shape put high above the ground so that
        // the centre, checked above with the shape flown, does not count twice.
        let high = [0.0, 0.0, dnnctl_sim::trajectory::MAX_CENTRE_M];
        for kind in [
            TrajectoryKind::Circle,
            TrajectoryKind::Eight,
            TrajectoryKind::Square,
        ] {
            self.built_in(kind, &high)?;
        }
        Ok(())
    }
}

/// The option of a simulator setting, for messages (`None`: not a command-line option).
fn sim_flag(setting: &str) -> Option<&'static str> {
    Some(match setting {
        "duration_s" => "--duration",
        "latency_s" => "--latency",
        "control_rate_hz" => "--control-rate",
        "physics_rate_hz" => "--physics-rate",
        "sensing.mocap_rate_hz" => "--mocap-rate",
        "sensing.position_noise_std_m" => "--position-noise",
        "disturbances.drag_n_s_per_m" => "--drag",
        "disturbances.wind_mean_m_s" => "--wind",
        "disturbances.gust_std_m_s" => "--gusts",
        "disturbances.mass_factor" => "--mass-factor",
        "disturbances.payload" | "disturbances.payload_drop_s" => "--payload",
        "pid_gains.x" | "pid_gains.y" => "--pid-xy",
        "pid_gains.z" => "--pid-z",
        _ => return None,
    })
}

/// A simulator settings error in terms of the command line.
pub fn sim_error(e: ConfigError) -> anyhow::Error {
    match sim_flag(e.setting) {
        Some(flag) => anyhow!("{flag} {}: must {}", e.value, e.requirement),
        None => e.into(),
    }
}

/// The simulated vehicle, its sensing and timing, and the disturbances acting on it.
#[derive(clap::Args, Debug, Clone)]
pub struct SimArgs {
    /// Flight duration, s (including the initial hover); at most 1800 (a flight is held in
    /// memory, and 30 min outlasts the vehicle's battery).
    #[arg(long, default_value_t = SimConfig::default().duration_s, allow_negative_numbers = true)]
    pub duration: f64,
    /// Seed of every random draw (sensor noise, gusts).
    #[arg(long, default_value_t = SimConfig::default().seed)]
    pub seed: u64,
    /// The vehicle file (TOML, see docs/vehicles.md) [default: the built-in
    /// data/vehicles/bebop2.toml]; the options below override its values.
    #[arg(long, value_name = "FILE")]
    pub vehicle: Option<PathBuf>,
    /// Fly the PID stored in this vehicle file's [pid] table (`dnnctl identify` writes the
    /// PID that flew the logs there); --pid-xy and --pid-z override it.
    #[arg(long, value_name = "FILE")]
    pub pid_from: Option<PathBuf>,
    /// Command latency (the Wi-Fi link), s (0 to 2) [default: the vehicle's, 0.05 built in].
    #[arg(long, allow_negative_numbers = true)]
    pub latency: Option<f64>,
    /// High-level control rate, Hz (up to 1000; must divide the physics rate) [default: the
    /// vehicle's, 100 built in].
    #[arg(long)]
    pub control_rate: Option<f64>,
    /// Rigid-body integration rate, Hz (up to 10000).
    #[arg(long, default_value_t = SimConfig::default().physics_rate_hz)]
    pub physics_rate: f64,
    /// Motion-capture rate, Hz (up to 1000 and the physics rate) [default: the vehicle's,
    /// 240 built in].
    #[arg(long)]
    pub mocap_rate: Option<f64>,
    /// Motion-capture position noise (standard deviation), m (0 to 1) [default: the
    /// vehicle's, 0.001 built in].
    #[arg(long, allow_negative_numbers = true)]
    pub position_noise: Option<f64>,
    /// Linear drag on the air-relative velocity, N s/m, 0 to 10 (default: a --vehicle
    /// file's; else 0, off, or 0.2 when --wind or --gusts is given without it).
    #[arg(long, allow_negative_numbers = true)]
    pub drag: Option<f64>,
    /// Mean wind `vx,vy,vz`, m/s (each -30 to 30).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub wind: Option<Vec<f64>>,
    /// Gust standard deviation per axis, m/s (0 to 10).
    #[arg(long, default_value_t = SimConfig::default().disturbances.gust_std_m_s, allow_negative_numbers = true)]
    pub gusts: f64,
    /// True mass over the mass the inner loop assumes (1.3 = 30 % heavier), in (0, 1.9]
    /// [default: the vehicle's, 1 built in].
    #[arg(long, allow_negative_numbers = true)]
    pub mass_factor: Option<f64>,
    /// A payload picked up during the flight: `time_s,mass_kg` (0 to 1800 s, 0 to 10 kg), or
    /// `time_s,mass_kg,drop_s` to drop it again at `drop_s` (after the pick-up). The
    /// controller is told of neither.
    #[arg(long, value_delimiter = ',')]
    pub payload: Option<Vec<f64>>,
    /// PID gains for x and y: `kp,ki,kd` (rad/m, rad/(m s), rad/(m/s)), each 0 to 1000.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub pid_xy: Option<Vec<f64>>,
    /// PID gains for z: `kp,ki,kd` (1/s, 1/s^2, 1), each 0 to 1000.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub pid_z: Option<Vec<f64>>,
}

impl SimArgs {
    /// The files these options read: the vehicle file and the one the PID comes from.
    pub fn reads(&self) -> impl Iterator<Item = &Path> {
        self.vehicle
            .iter()
            .chain(&self.pid_from)
            .map(PathBuf::as_path)
    }

    pub fn config(&self) -> Result<SimConfig> {
        let mut c = SimConfig {
            duration_s: self.duration,
            seed: self.seed,
            physics_rate_hz: self.physics_rate,
            ..SimConfig::default()
        };
        let vehicle = self.vehicle.as_deref().map(Vehicle::read).transpose()?;
        if let Some(v) = &vehicle {
            v.apply(&mut c);
        }
        c.latency_s = self.latency.unwrap_or(c.latency_s);
        c.control_rate_hz = self.control_rate.unwrap_or(c.control_rate_hz);
        c.sensing.mocap_rate_hz = self.mocap_rate.unwrap_or(c.sensing.mocap_rate_hz);
        c.sensing.position_noise_std_m = self
            .position_noise
            .unwrap_or(c.sensing.position_noise_std_m);
        let wind = self
            .wind
            .as_deref()
            .map(|w| triple(w, "wind"))
            .transpose()?;
        let (payload, payload_drop_s) = match self.payload.as_deref() {
            None => (None, None),
            Some([t, kg]) => (Some((*t, *kg)), None),
            Some([t, kg, drop]) => (Some((*t, *kg)), Some(*drop)),
            Some(other) => bail!(
                "--payload takes time_s,mass_kg or time_s,mass_kg,drop_s, got {} values",
                other.len()
            ),
        };
        let unset_drag = if vehicle.is_some() {
            c.disturbances.drag_n_s_per_m
        } else if wind.is_some() || self.gusts > 0.0 {
            0.2
        } else {
            0.0
        };
        c.disturbances = Disturbances {
            drag_n_s_per_m: self.drag.unwrap_or(unset_drag),
            wind_mean_m_s: wind.unwrap_or([0.0; 3]),
            gust_std_m_s: self.gusts,
            mass_factor: self.mass_factor.unwrap_or(c.disturbances.mass_factor),
            payload,
            payload_drop_s,
            ..Disturbances::default()
        };
        c.validate().map_err(sim_error)?;
        Ok(c)
    }

    /// As [`SimArgs::config`] for `evaluate`, where --duration is the scored time after a
    /// hover of `hover_s`: the whole flight is checked, and the message says so when only
    /// the sum is too long.
    pub fn config_after_hover(&self, hover_s: f64) -> Result<SimConfig> {
        let scored = self.config()?;
        let c = SimConfig {
            duration_s: hover_s + self.duration,
            ..scored
        };
        if c.duration_s.is_nan() || c.duration_s > MAX_DURATION_S {
            bail!(
                "--duration {} with --hover {hover_s}: the flight of {} s must be at most \
                 {MAX_DURATION_S} s (a flight is held in memory); give --duration {} or less",
                self.duration,
                c.duration_s,
                MAX_DURATION_S - hover_s
            );
        }
        c.validate().map_err(sim_error)?;
        Ok(c)
    }

    pub fn pid_gains(&self) -> Result<PidGains> {
        let mut g = match &self.pid_from {
            // The default gains for the vehicle flown: z in N on a thrust-commanded one.
            None => PidGains::for_vehicle(&self.config()?.vehicle),
            Some(path) => {
                Vehicle::read(path)?
                    .pid
                    .with_context(|| {
                        format!(
                            "--pid-from {}: the vehicle file has no [pid] table (`dnnctl identify` \
                             writes the PID that flew the logs there)",
                            path.display()
                        )
                    })?
                    .gains
            }
        };
        let set = |a: &mut AxisGains, v: &[f64], name: &str| -> Result<()> {
            let [kp, ki, kd] = v[..] else {
                bail!(
                    "--{name} takes three gains kp,ki,kd, got {} values",
                    v.len()
                );
            };
            (a.kp, a.ki, a.kd) = (kp, ki, kd);
            Ok(())
        };
        if let Some(v) = &self.pid_xy {
            let mut xy = g.axes[0];
            set(&mut xy, v, "pid-xy")?;
            g.axes[0] = xy;
            g.axes[1] = xy;
        }
        if let Some(v) = &self.pid_z {
            set(&mut g.axes[2], v, "pid-z")?;
        }
        g.validate().map_err(sim_error)?;
        Ok(g)
    }
}

/// Three comma-separated numbers, or an error naming the option.
fn triple(v: &[f64], option: &str) -> Result<[f64; 3]> {
    match v {
        [a, b, c] => Ok([*a, *b, *c]),
        _ => bail!(
            "--{option} takes three comma-separated numbers x,y,z, got {} values",
            v.len()
        ),
    }
}

/// Where the tuned reference rows are cached (`evaluate`, `seeds`, `reproduce`).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct TuneCacheArgs {
    /// Keep the tuned reference rows (PID tuned, PID tuned+FF) in this directory, one JSON file
    /// per vehicle, timing and build of dnnctl, and read them from there instead of searching
    /// their grids again (about 3/4 of an evaluation's time); it only ever holds these files
    /// [default: none, searched every time; `reproduce` uses data/tuned].
    #[arg(long, value_name = "DIR")]
    pub tune_cache: Option<PathBuf>,
}

impl TuneCacheArgs {
    /// Refuses, before any work, a cache path that is not a directory or is one of `inputs`.
    pub fn check(&self, inputs: &[&Path]) -> Result<()> {
        let Some(dir) = &self.tune_cache else {
            return Ok(());
        };
        if dir.exists() && !dir.is_dir() {
            bail!(
                "--tune-cache {}: not a directory (expected a directory of tuned gains, or a \
                 path where one can be made)",
                dir.display()
            );
        }
        if inputs.iter().any(|i| dnnctl_io::same_file(i, dir)) {
            bail!("--tune-cache {}: is one of the inputs", dir.display());
        }
        Ok(())
    }

    /// The cache, keyed by this executable.
    pub fn cache(&self) -> Result<Option<dnnctl_lab::TuneCache>> {
        Ok(self
            .tune_cache
            .clone()
            .map(dnnctl_lab::TuneCache::for_this_program)
            .transpose()?)
    }
}
