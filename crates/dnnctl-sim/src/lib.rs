//! The quadrotor of the paper, simulated: where PID flights come from when no drone is at
//! hand, and where learned controllers are flown side by side.
//!
//! - [`params`]: vehicle parameters as data, each with its unit and source;
//! - [`dynamics`]: the paper's 12-state rigid-body model (its eq. 2) and RK4;
//! - [`inner`]: the vehicle's own loop, a geometric attitude controller on SO(3) and a
//!   vertical-velocity loop, with tilt, rate and thrust limits and rotor lag;
//! - [`sensors`]: motion capture at 240 Hz with noise, and the velocity estimator;
//! - [`wind`]: drag, wind and gusts, mass mismatch and payload change;
//! - [`trajectory`]: circle, eight, square, hover, and tables read from files;
//! - [`paper`]: the paper's protocol, its training flights and test set;
//! - [`tune`]: the grid search of the PID "tuned to the limit", the evaluation's reference row;
//! - [`pid`]: the paper's PID per axis;
//! - [`vehicle`]: vehicle files (TOML, units in the keys, a source per value), the built-in one;
//! - [`sim`]: the one loop, which calls a [`controller::Controller`] and knows nothing of nets.
//!
//! ```
//! use dnnctl_sim::{pid::{Pid, PidGains}, sim::{simulate, SimConfig}, trajectory::*};
//! let config = SimConfig { duration_s: 10.0, ..SimConfig::default() };
//! let circle = BuiltIn::new(Shape::Circle { radius_m: 1.0, speed_m_s: 1.0 }, Plane::Xy, [0.0, 0.0, 2.0], 2.0).unwrap();
//! let mut pid = Pid::new(PidGains::default(), &config.vehicle, 1.0 / config.control_rate_hz);
//! let flight = simulate(&config, &circle, &mut pid, &mut |_| {}).unwrap();
//! assert_eq!(flight.steps.len(), 1000);
//! ```

mod config_check;
pub mod controller;
pub mod dynamics;
pub mod inner;
pub mod math;
pub mod paper;
pub mod params;
pub mod pid;
pub mod reference_csv;
pub mod sensors;
pub mod sim;
pub mod trajectory;
pub mod tune;
pub mod vehicle;
pub mod wind;
