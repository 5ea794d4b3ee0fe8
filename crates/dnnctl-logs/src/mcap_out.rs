//! The ROS 2 MCAP writer behind `dnnctl fly`. See the crate documentation for the topics,
//! types, frames and units it writes; `dnnctl ingest` reads them back by
//! default.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use dnnctl_io::AtomicFile;
use mcap::records::{MessageHeader, Metadata};

use crate::cdr::CdrWriter;
use crate::flight::{CommandSample, ControlStep, OdomSample, PoseSample};
use crate::{msgdefs, LogError};
use dnnctl_frames::rotation::world_to_body;

/// The topics `dnnctl fly` writes and `dnnctl ingest` reads by default.
pub mod topics {
    pub const POSE: &str = "/pose";
    pub const ODOM: &str = "/odom";
    pub const REFERENCE: &str = "/reference";
    pub const GROUND_TRUTH: &str = "/ground_truth";
    pub const CMD_VEL: &str = "/cmd_vel";
}

/// Frame of positions and of the pose; child frame of the odometry twist.
pub const WORLD_FRAME: &str = "world";
pub const BODY_FRAME: &str = "base_link";
/// Name of the MCAP metadata record holding the flight's description.
pub const METADATA_NAME: &str = "dnnctl";

struct Channel {
    id: u16,
    seq: u32,
}

/// Writes one flight as a ROS 2 MCAP (profile `ros2`, `ros2msg` schemas, CDR, zstd chunks).
///
/// Messages must come in non-decreasing time order (an earlier time than one already written
/// is an [`LogError::InvalidInput`]); times must be finite and non-negative.
/// Nothing appears at `path` until [`Ros2McapWriter::finish`] succeeds.
pub struct Ros2McapWriter {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<AtomicFile>>,
    pose: Channel,
    odom: Channel,
    reference: Channel,
    truth: Channel,
    cmd: Channel,
    last_ns: u64,
}

impl Ros2McapWriter {
    /// Writes to a temp file next to `path`; `finish` renames it into place. `metadata` goes
    /// into an MCAP metadata record named `dnnctl`.
    pub fn create(path: &Path, metadata: &BTreeMap<String, String>) -> Result<Self, LogError> {
        let tmp = AtomicFile::create(path)?;
        let mk = |e: mcap::McapError| LogError::Mcap {
            path: path.to_path_buf(),
            offset: 0,
            what: format!("writing: {e}"),
        };
        let mut writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("dnnctl-logs ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .create(BufWriter::with_capacity(1 << 20, tmp))
            .map_err(mk)?;
        let pose_schema = writer
            .add_schema(
                "geometry_msgs/msg/PoseStamped",
                "ros2msg",
                msgdefs::pose_stamped().as_bytes(),
            )
            .map_err(mk)?;
        let odom_schema = writer
            .add_schema(
                "nav_msgs/msg/Odometry",
                "ros2msg",
                msgdefs::odometry().as_bytes(),
            )
            .map_err(mk)?;
        let twist_schema = writer
            .add_schema(
                "geometry_msgs/msg/Twist",
                "ros2msg",
                msgdefs::twist().as_bytes(),
            )
            .map_err(mk)?;
        let none = BTreeMap::new();
        let mut ch = |schema, topic| -> Result<Channel, LogError> {
            Ok(Channel {
                id: writer
                    .add_channel(schema, topic, "cdr", &none)
                    .map_err(mk)?,
                seq: 0,
            })
        };
        let pose = ch(pose_schema, topics::POSE)?;
        let odom = ch(odom_schema, topics::ODOM)?;
        let reference = ch(odom_schema, topics::REFERENCE)?;
        let truth = ch(odom_schema, topics::GROUND_TRUTH)?;
        let cmd = ch(twist_schema, topics::CMD_VEL)?;
        writer
            .write_metadata(&Metadata {
                name: METADATA_NAME.into(),
                metadata: metadata.clone(),
            })
            .map_err(mk)?;
        Ok(Ros2McapWriter {
            path: path.to_path_buf(),
            writer,
            pose,
            odom,
            reference,
            truth,
            cmd,
            last_ns: 0,
        })
    }

    fn stamp(&mut self, t_s: f64, what: &str) -> Result<u64, LogError> {
        if !t_s.is_finite() || t_s < 0.0 {
            return Err(LogError::InvalidInput {
                path: self.path.clone(),
                what: format!("{what}: time {t_s} s is not a finite, non-negative number"),
            });
        }
        let ns = (t_s * 1e9).round() as u64;
        if ns < self.last_ns {
            return Err(LogError::InvalidInput {
                path: self.path.clone(),
                what: format!(
                    "{what}: time {t_s} s is earlier than the last message written ({} s); \
                     messages must be written in time order",
                    self.last_ns as f64 * 1e-9
                ),
            });
        }
        self.last_ns = ns;
        Ok(ns)
    }

    fn put(&mut self, which: Which, ns: u64, data: &[u8]) -> Result<(), LogError> {
        let ch = match which {
            Which::Pose => &mut self.pose,
            Which::Odom => &mut self.odom,
            Which::Reference => &mut self.reference,
            Which::Truth => &mut self.truth,
            Which::Cmd => &mut self.cmd,
        };
        let header = MessageHeader {
            channel_id: ch.id,
            sequence: ch.seq,
            log_time: ns,
            publish_time: ns,
        };
        ch.seq = ch.seq.wrapping_add(1);
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| LogError::Mcap {
                path: self.path.clone(),
                offset: 0,
                what: format!("writing a message: {e}"),
            })
    }

    /// `/pose`: `geometry_msgs/msg/PoseStamped`, frame `world`, stamp = log time = `t_s`.
    pub fn pose(&mut self, p: &PoseSample) -> Result<(), LogError> {
        let ns = self.stamp(p.t_s, "/pose")?;
        let mut w = CdrWriter::new();
        w.time_ns(ns);
        w.string(WORLD_FRAME);
        w.f64s(&p.position_m);
        w.f64s(&p.orientation_xyzw);
        self.put(Which::Pose, ns, &w.into_bytes())
    }

    /// `/odom` (estimate), `/reference`, `/ground_truth` (`nav_msgs/msg/Odometry`) and
    /// `/cmd_vel` (`geometry_msgs/msg/Twist`), in that order.
    pub fn control_step(&mut self, s: &ControlStep) -> Result<(), LogError> {
        for (which, o, name) in [
            (Which::Odom, &s.estimate, topics::ODOM),
            (Which::Reference, &s.reference, topics::REFERENCE),
            (Which::Truth, &s.truth, topics::GROUND_TRUTH),
        ] {
            let ns = self.stamp(o.t_s, name)?;
            let data = encode_odometry(ns, o);
            self.put(which, ns, &data)?;
        }
        let ns = self.stamp(s.command.t_s, topics::CMD_VEL)?;
        let data = encode_twist(&s.command);
        self.put(Which::Cmd, ns, &data)
    }

    /// Writes the summary, flushes, and renames the file into place.
    pub fn finish(mut self) -> Result<(), LogError> {
        let path = self.path.clone();
        self.writer.finish().map_err(|e| LogError::Mcap {
            path: path.clone(),
            offset: 0,
            what: format!("finishing the file: {e}"),
        })?;
        let buf = self.writer.into_inner();
        let tmp = buf
            .into_inner()
            .map_err(|e| LogError::io(&path, "flushing", e.into_error()))?;
        Ok(tmp.commit()?)
    }
}

#[derive(Clone, Copy)]
enum Which {
    Pose,
    Odom,
    Reference,
    Truth,
    Cmd,
}

fn encode_odometry(ns: u64, o: &OdomSample) -> Vec<u8> {
    let mut w = CdrWriter::new();
    w.time_ns(ns);
    w.string(WORLD_FRAME);
    w.string(BODY_FRAME);
    w.f64s(&o.position_m);
    w.f64s(&o.orientation_xyzw);
    w.f64s(&[0.0; 36]);
    w.f64s(&world_to_body(&o.orientation_xyzw, &o.velocity_world_m_s));
    w.f64s(&o.angular_velocity_body_rad_s);
    w.f64s(&[0.0; 36]);
    w.into_bytes()
}

fn encode_twist(c: &CommandSample) -> Vec<u8> {
    let mut w = CdrWriter::new();
    w.f64s(&[c.pitch_rad, c.roll_rad, c.vertical_velocity_m_s]);
    w.f64s(&[0.0, 0.0, c.yaw_rate_rad_s]);
    w.into_bytes()
}
