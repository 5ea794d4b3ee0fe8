//! From flight logs to the training dataset: which topic or column of a log is the measured
//! pose, the reference and the command ([`extract`], [`csv_log`], [`ulog`], through a
//! [`Mapping`] where the names are not dnnctl's), the one row rule (what is left out, why it is
//! counted, where a segment ends), the resampling onto the command steps and the errors in the
//! heading frame ([`resample`]), plausibility warnings ([`plausible`]), and [`ingest()`]: N
//! samples per axis written as the dataset (`dnnctl-dataset`).
//!
//! The containers are read by `dnnctl-logs`; this crate gives their messages a meaning.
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
//! says so; otherwise the error lists every topic with its schema and message count. A log
//! with no command topic at all (or `[command] none = true`) is a tracking log, pose and
//! reference only ([`series::LogSeries::no_commands`]), as a CSV without command columns is:
//! `identify` and `evaluate --log` read it, `ingest` refuses it. Times:
//! header stamps when every selected topic has them, else log times (one clock for all).
//!
//! Plausibility warnings (units, frames, rates) are in [`plausible`].
//!
//! The resampling, the heading frame, dropouts and segments are defined in [`resample`]; the
//! selection of exactly N samples per axis and the control sign in [`ingest()`]; the files
//! in [`dataset`] ([`read_dataset`] for the learners).
//!

pub mod csv_log;
mod csv_roles;
mod error;
pub mod extract;
pub mod ingest;
pub mod mapping;
pub mod plausible;
mod provenance;
pub mod resample;
pub mod rows;
pub mod series;
mod sources;
pub mod ulog;

pub use csv_log::read_csv_log;
pub use error::{IngestError, TopicListing};
pub use ingest::{ingest, IngestOptions, Ingested};
pub use mapping::Mapping;
