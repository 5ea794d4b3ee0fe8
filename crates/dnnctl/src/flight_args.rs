//! Command-line options shared by every subcommand that flies the simulator (`fly`, later
//! `evaluate`): the trajectory, the vehicle and its disturbances, sensing and timing.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::ValueEnum;
use dnnctl_sim::pid::{AxisGains, PidGains};
use dnnctl_sim::sim::SimConfig;
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape, Trajectory};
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
    /// Circle radius, m.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub radius: f64,
    /// Eight-shaped curve: half-width, m.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub size: f64,
    /// Square: side, m.
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    pub side: f64,
    /// Speed along the path (for the eight: mean speed), m/s.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub speed: f64,
    /// Centre of the trajectory `x,y,z`, m (high enough to keep the xz and yz shapes clear of the ground).
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 0.0, 2.0], allow_negative_numbers = true)]
    pub centre: Vec<f64>,
    /// Hover at the first point before the trajectory starts, s.
    #[arg(long, default_value_t = 5.0)]
    pub hover: f64,
    /// Fly a reference read from a CSV file (t_s, x_m, y_m, z_m, optional vx_m_s, vy_m_s, vz_m_s) instead.
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
}

impl TrajectoryArgs {
    pub fn build(&self) -> Result<Box<dyn Trajectory>> {
        if let Some(path) = &self.reference {
            return Ok(Box::new(crate::reference::read_reference_csv(path)?));
        }
        let shape = match self.trajectory.unwrap_or(TrajectoryKind::Circle) {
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
        let c = triple(&self.centre, "centre")?;
        Ok(Box::new(BuiltIn::new(
            shape,
            self.plane.into(),
            c,
            self.hover,
        )?))
    }
}

/// The simulated vehicle, its sensing and timing, and the disturbances acting on it.
#[derive(clap::Args, Debug, Clone)]
pub struct SimArgs {
    /// Flight duration, s (including the initial hover).
    #[arg(long, default_value_t = 120.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Seed of every random draw (sensor noise, gusts).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Command latency (the Wi-Fi link), s.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    pub latency: f64,
    /// High-level control rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub control_rate: f64,
    /// Rigid-body integration rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub physics_rate: f64,
    /// Motion-capture rate, Hz.
    #[arg(long, default_value_t = 240.0)]
    pub mocap_rate: f64,
    /// Motion-capture position noise (standard deviation), m.
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    pub position_noise: f64,
    /// Linear drag on the air-relative velocity, N s/m (0: off; 0.2 when --wind is given without it).
    #[arg(long, allow_negative_numbers = true)]
    pub drag: Option<f64>,
    /// Mean wind `vx,vy,vz`, m/s.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub wind: Option<Vec<f64>>,
    /// Gust standard deviation per axis, m/s.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub gusts: f64,
    /// True mass over the mass the inner loop assumes (1.3 = 30 % heavier).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub mass_factor: f64,
    /// A payload picked up during the flight: `time_s,mass_kg`.
    #[arg(long, value_delimiter = ',')]
    pub payload: Option<Vec<f64>>,
    /// PID gains for x and y: `kp,ki,kd` (rad/m, rad/(m s), rad/(m/s)).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub pid_xy: Option<Vec<f64>>,
    /// PID gains for z: `kp,ki,kd` (1/s, 1/s^2, 1).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub pid_z: Option<Vec<f64>>,
}

impl SimArgs {
    pub fn config(&self) -> Result<SimConfig> {
        let mut c = SimConfig {
            duration_s: self.duration,
            seed: self.seed,
            latency_s: self.latency,
            control_rate_hz: self.control_rate,
            physics_rate_hz: self.physics_rate,
            ..SimConfig::default()
        };
        c.sensing.mocap_rate_hz = self.mocap_rate;
        c.sensing.position_noise_std_m = self.position_noise;
        let wind = self
            .wind
            .as_deref()
            .map(|w| triple(w, "wind"))
            .transpose()?;
        let payload = match self.payload.as_deref() {
            None => None,
            Some([t, kg]) => Some((*t, *kg)),
            Some(other) => bail!("--payload takes time_s,mass_kg, got {} values", other.len()),
        };
        c.disturbances = Disturbances {
            drag_n_s_per_m: self.drag.unwrap_or(if wind.is_some() || self.gusts > 0.0 {
                0.2
            } else {
                0.0
            }),
            wind_mean_m_s: wind.unwrap_or([0.0; 3]),
            gust_std_m_s: self.gusts,
            mass_factor: self.mass_factor,
            payload,
            ..Disturbances::default()
        };
        c.validate()?;
        Ok(c)
    }

    pub fn pid_gains(&self) -> Result<PidGains> {
        let mut g = PidGains::default();
        let set = |a: &mut AxisGains, v: &[f64], name: &str| -> Result<()> {
            if v.len() != 3 || v.iter().any(|x| !x.is_finite() || *x < 0.0) {
                bail!("--{name} takes three finite non-negative gains kp,ki,kd, got {v:?}");
            }
            (a.kp, a.ki, a.kd) = (v[0], v[1], v[2]);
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
