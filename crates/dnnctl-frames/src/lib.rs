//! Frames and clocks of a logged flight, in one place for the readers, the writers, the
//! simulator, the identification and the CLI.
//!
//! - [`rotation`]: unit quaternions `[x, y, z, w]` (body to world), rotation matrices, yaw and
//!   ZYX Euler angles, the heading frame the nets' errors are taken in, angle wrapping, and
//!   PX4's NED/FRD into dnnctl's ENU/FLU (REP 103).
//! - [`clock`]: the median sampling period of a series and the one rule for a gap (two
//!   consecutive samples further apart than a number of median periods), which both `ingest`
//!   and `identify` cut their segments at.
//! - [`steps`]: a run of control steps without a gap (error, error rate and command in the
//!   heading frame), what `ingest` resamples a log into and `identify` fits the PID on.
//! - [`zcommand`]: what a z command is (a vertical velocity or a collective thrust), the
//!   one enum the vehicle files, the log series, the manifests and the model files share.
//!
//! Why a crate of its own: every other crate needs these and none should depend on another
//! crate's internals to get them (the simulator knows nothing of logs, the log readers nothing
//! of the simulator). It depends on nothing but serde (for the z command kind's spelling).
//!
//! ```
//! use dnnctl_frames::{clock, rotation};
//! let q = rotation::quaternion_from_euler(0.0, 0.0, std::f64::consts::FRAC_PI_2);
//! assert!((rotation::yaw_of(&q) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
//! assert_eq!(clock::median_period(&[0.0, 0.01, 0.02, 0.5]), Some(0.01));
//! ```

pub mod clock;
pub mod rotation;
pub mod steps;
pub mod zcommand;
