//! Flight logs in and out: MCAP (ROS 2, ROS 1, JSON), rosbag2 folders and CSV, and the
//! dataset that `dnnctl ingest` builds from them.
//!
//! # The flight-log conventions (`dnnctl fly` writes them, `dnnctl ingest` reads them by default)
//!
//! An MCAP file, profile `ros2`, schema encoding `ros2msg` (full concatenated message
//! definitions), message encoding `cdr` (little endian), zstd-compressed chunks:
//!
//! | topic | type | rate | content |
//! |---|---|---|---|
//! | `/pose` | `geometry_msgs/msg/PoseStamped` | 240 Hz | motion-capture measurement: position (m) and orientation of `base_link` in `world`; `header.frame_id = "world"` |
//! | `/odom` | `nav_msgs/msg/Odometry` | control rate (100 Hz) | the estimate the controller used |
//! | `/reference` | `nav_msgs/msg/Odometry` | control rate | the reference position and velocity |
//! | `/ground_truth` | `nav_msgs/msg/Odometry` | control rate | the simulator's true state |
//! | `/cmd_vel` | `geometry_msgs/msg/Twist` | control rate | `linear.x` = pitch command (rad), `linear.y` = roll command (rad), `linear.z` = vertical-velocity command (m/s), `angular.z` = yaw-rate command (rad/s); stamped by the record's log time |
//!
//! Odometry: `header.frame_id = "world"`, `child_frame_id = "base_link"`; the pose is in
//! `world` (m, unit quaternion), the twist in `base_link` as REP 105 says (linear m/s,
//! angular rad/s), covariances zero. Times: header stamps are the flight time `t_s`
//! (seconds since the start of the flight), and every record's `log_time = publish_time`
//! is the same instant in nanoseconds; messages are in non-decreasing time order.
//! World frame: z up. A metadata record named `dnnctl` holds the vehicle, trajectory,
//! controller gains, seed and dnnctl version as string pairs.
//!
//! The CSV form has one row per control step with the columns of
//! [`FLIGHT_CSV_COLUMNS`] (`t_s`, `x_m`, ..., units in the names); its velocities are in the
//! world frame.
//!
//! # Reading (`dnnctl ingest`)
//!
//! Inputs: MCAP files (ROS 2 `cdr`/`ros2msg`, ROS 1 `ros1`/`ros1msg`, `json` channels),
//! ROS 1 bags ([`bag1`]), rosbag2 folders (`metadata.yaml` + MCAP or sqlite3 splits, zstd
//! file or message compression, one log: [`rosbag2`], [`db3`]), PX4 ULog files ([`ulog`]),
//! directories of them, and CSV files (one per flight, or a folder of one flight's files
//! through a mapping, [`csv_in`]). Every container is streamed from disk ([`container`]):
//! memory does not grow with the log's size or its other topics. zstd, lz4 and uncompressed chunks; every chunk's CRC-32 is checked, and so are the
//! data section's and the summary's CRC, the message indexes against their chunks and the
//! statistics against the messages read (see [`mcap_in`]). A truncated file gives its
//! complete messages and a warning; damage the reader recovers from gives a warning that
//! counts the messages lost, by reason (in the manifest's `lost_messages`); `strict` makes
//! either an error.
//!
//! Types read without a mapping ([`extract::SUPPORTED_TYPES`]): `geometry_msgs/PoseStamped`,
//! `TransformStamped`, `PoseWithCovarianceStamped`, `TwistStamped`, `Twist`, `Vector3Stamped`,
//! `PointStamped`, `nav_msgs/Odometry` (the twist in `child_frame_id`: rotated to the world
//! unless that is empty or equal to `header.frame_id`), `tf2_msgs/TFMessage` (the transforms
//! of one child frame, chosen with `child_frame`), and Foxglove's `foxglove.PoseInFrame` in
//! JSON. Any other type (or JSON schema) through field paths in a
//! [`Mapping`] (TOML, see [`mapping`]).
//!
//! Roles: the measured pose (default `/odom`, else `/pose`), the reference (`/reference`),
//! the command (`/cmd_vel`; fields x, y, z = pitch, roll, vertical velocity). Without those
//! names: a role with exactly one candidate type among the topics is taken (the reference
//! also by a name containing ref/setpoint/target/goal/desired/trajectory) and the summary
//! says so; otherwise the error lists every topic with its schema and message count. Times:
//! header stamps when every selected topic has them, else log times (one clock for all).
//!
//! Plausibility warnings (units, frames, rates) are in [`plausible`].
//!
//! The resampling, the heading frame, dropouts and segments are defined in [`resample`]; the
//! selection of exactly N samples per axis and the control sign in [`ingest()`]; the files
//! in [`dataset`] ([`read_dataset`] for the learners).
//!
//! # Writing
//! ```no_run
//! use std::collections::BTreeMap;
//! use dnnctl_logs::{flight::PoseSample, Ros2McapWriter};
//! let mut w = Ros2McapWriter::create("flight.mcap".as_ref(), &BTreeMap::new())?;
//! w.pose(&PoseSample { t_s: 0.0, position_m: [0.0, 0.0, 1.0], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] })?;
//! w.finish()?;
//! # Ok::<(), dnnctl_logs::LogError>(())
//! ```

pub mod bag1;
mod cdr;
pub mod container;
pub mod csv_in;
mod csv_out;
mod csv_roles;
pub mod dataset;
pub mod db3;
mod error;
pub mod extract;
pub mod flight;
pub mod ingest;
pub mod mapping;
pub mod mcap_in;
mod mcap_out;
pub mod msgdefs;
pub mod plausible;
pub mod resample;
pub mod rosbag2;
pub mod rosmsg;
pub mod series;
mod sources;
pub mod ulog;

pub use csv_in::read_csv_log;
pub use csv_out::{write_flight_csv, FLIGHT_CSV_COLUMNS};
pub use dataset::{read_dataset, write_dataset, AxisSamples, Dataset, Manifest, ManifestCopy};
pub use error::{LogError, TopicListing};
pub use ingest::{ingest, IngestOptions, Ingested};
pub use mapping::Mapping;
pub use mcap_out::{
    body_to_world, rotation_matrix, topics, world_to_body, Ros2McapWriter, BODY_FRAME,
    METADATA_NAME, WORLD_FRAME,
};
