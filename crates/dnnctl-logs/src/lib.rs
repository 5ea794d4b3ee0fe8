//! Flight-log containers in and out, with no opinion on what a flight is: MCAP (ROS 2 `cdr`,
//! ROS 1, JSON channels), ROS 1 bags ([`bag1`]), rosbag2 folders ([`rosbag2`]; sqlite3
//! storage in [`db3`]), PX4 ULog ([`ulog`]) and CSV tables ([`csv_in`]), the ROS message
//! decoding ([`rosmsg`]), and the writers of dnnctl's own flight logs (MCAP and CSV).
//!
//! Every container is streamed from disk and yields through one interface
//! ([`container::Visitor`]: channels, then messages with their times and bytes), so no
//! container pretends to be another; [`container::scan_file`] tells a file's container by its
//! first bytes. zstd, lz4 and uncompressed MCAP chunks; every chunk's CRC-32 is checked, and so
//! are the data section's and the summary's CRC, the message indexes against their chunks and
//! the statistics against the messages read (see [`mcap_in`]). Damage a reader recovers from
//! is a [`container::Finding`] and a count of the messages lost, by reason; `strict` makes it
//! an error. Which topic or column is the pose, the reference or the command is
//! `dnnctl-ingest`'s job, not this crate's.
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
pub mod db3;
mod error;
pub mod flight;
mod mcap_chunk;
mod mcap_file;
pub mod mcap_in;
mod mcap_out;
mod mcap_thread;
pub mod msgdefs;
pub mod rosbag2;
pub mod rosmsg;
pub mod ulog;
mod writeback;

pub use csv_out::{write_flight_csv, FLIGHT_CSV_COLUMNS};
pub use error::LogError;
pub use mcap_out::{topics, Ros2McapWriter, BODY_FRAME, METADATA_NAME, WORLD_FRAME, ZSTD_LEVEL};
