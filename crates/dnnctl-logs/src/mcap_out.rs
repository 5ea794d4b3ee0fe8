//! The ROS 2 MCAP writer behind `dnnctl fly`. See the crate documentation for the topics,
//! types, frames and units it writes; `dnnctl ingest` reads them back by
//! default.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dnnctl_io::AtomicFile;
use mcap::records::{MessageHeader, Metadata};

use crate::cdr::CdrWriter;
use crate::flight::{CommandSample, ControlStep, OdomSample, PoseSample};
use crate::mcap_chunk::Chunk;
use crate::mcap_file::McapFile;
use crate::mcap_thread::{Sample, WriterThread};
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

/// The zstd level of the chunks. Chosen by measurement (docs/benchmarks.md, "The flight
/// log's compression"): on a 600 s flight's 157 MB of messages level 1 is 2.4 times as fast
/// as the `mcap` crate's default (3) and the file no larger (23.2 MB of chunks against 23.1).
pub const ZSTD_LEVEL: i32 = 1;

/// Writes one flight as a ROS 2 MCAP (profile `ros2`, `ros2msg` schemas, CDR, zstd chunks).
///
/// Messages are encoded on the caller's thread into whole chunks (`mcap_chunk`), compressed
/// and written on the writer's own (`mcap_thread`, `mcap_file`); the file's bytes do not
/// depend on the timing of the two.
/// Messages must come in non-decreasing time order (an earlier time than one already written
/// is an [`LogError::InvalidInput`]); times must be finite and non-negative.
/// Nothing appears at `path` until [`Ros2McapWriter::finish`] succeeds.
pub struct Ros2McapWriter {
    path: PathBuf,
    thread: WriterThread,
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
        let library = concat!("dnnctl-logs ", env!("CARGO_PKG_VERSION"));
        let mut file = McapFile::create(path, tmp, "ros2", library, ZSTD_LEVEL)?;
        let pose_schema = file.add_schema(
            "geometry_msgs/msg/PoseStamped",
            "ros2msg",
            msgdefs::pose_stamped().as_bytes(),
        )?;
        let odom_schema = file.add_schema(
            "nav_msgs/msg/Odometry",
            "ros2msg",
            msgdefs::odometry().as_bytes(),
        )?;
        let twist_schema = file.add_schema(
            "geometry_msgs/msg/Twist",
            "ros2msg",
            msgdefs::twist().as_bytes(),
        )?;
        let mut ch = |schema, topic| -> Result<Channel, LogError> {
            Ok(Channel {
                id: file.add_channel(schema, topic, "cdr")?,
                seq: 0,
            })
        };
        let pose = ch(pose_schema, topics::POSE)?;
        let odom = ch(odom_schema, topics::ODOM)?;
        let reference = ch(odom_schema, topics::REFERENCE)?;
        let truth = ch(odom_schema, topics::GROUND_TRUTH)?;
        let cmd = ch(twist_schema, topics::CMD_VEL)?;
        file.write_metadata(&Metadata {
            name: METADATA_NAME.into(),
            metadata: metadata.clone(),
        })?;
        Ok(Ros2McapWriter {
            path: path.to_path_buf(),
            thread: WriterThread::spawn(path, file)?,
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

    /// The next header of `which`'s channel.
    fn header(&mut self, which: Which, ns: u64) -> MessageHeader {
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
        header
    }

    /// `/pose`: `geometry_msgs/msg/PoseStamped`, frame `world`, stamp = log time = `t_s`.
    pub fn pose(&mut self, p: &PoseSample) -> Result<(), LogError> {
        let ns = self.stamp(p.t_s, topics::POSE)?;
        let header = self.header(Which::Pose, ns);
        self.thread.push(Sample::Pose(header, *p))
    }

    /// `/odom` (estimate), `/reference`, `/ground_truth` (`nav_msgs/msg/Odometry`) and
    /// `/cmd_vel` (`geometry_msgs/msg/Twist`), in that order.
    pub fn control_step(&mut self, s: &ControlStep) -> Result<(), LogError> {
        let mut headers = [MessageHeader {
            channel_id: 0,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        }; 4];
        for (header, (which, t_s, name)) in headers.iter_mut().zip([
            (Which::Odom, s.estimate.t_s, topics::ODOM),
            (Which::Reference, s.reference.t_s, topics::REFERENCE),
            (Which::Truth, s.truth.t_s, topics::GROUND_TRUTH),
            (Which::Cmd, s.command.t_s, topics::CMD_VEL),
        ]) {
            let ns = self.stamp(t_s, name)?;
            *header = self.header(which, ns);
        }
        self.thread.push(Sample::Step(headers, *s))
    }

    /// Writes the summary, flushes, and renames the file into place.
    pub fn finish(self) -> Result<(), LogError> {
        Ok(self.thread.finish()?.commit()?)
    }
}

/// Encodes `sample`'s messages into `chunk` (on the writer's thread).
pub(crate) fn encode_sample(chunk: &mut Chunk, sample: &Sample) {
    match sample {
        Sample::Pose(h, p) => put(chunk, h, |w| encode_pose(w, h.log_time, p)),
        Sample::Step(h, s) => {
            for (h, o) in h.iter().zip([&s.estimate, &s.reference, &s.truth]) {
                put(chunk, h, |w| encode_odometry(w, h.log_time, o));
            }
            put(chunk, &h[3], |w| encode_twist(w, &s.command));
        }
    }
}

/// Appends one message, its payload encoded by `encode`, to `chunk`.
fn put(chunk: &mut Chunk, header: &MessageHeader, encode: impl FnOnce(&mut CdrWriter)) {
    let mut w = CdrWriter::append_to(chunk.begin_message(header));
    encode(&mut w);
    chunk.end_message(w.into_bytes());
}

#[derive(Clone, Copy)]
enum Which {
    Pose,
    Odom,
    Reference,
    Truth,
    Cmd,
}

fn encode_pose(w: &mut CdrWriter, ns: u64, p: &PoseSample) {
    w.time_ns(ns);
    w.string(WORLD_FRAME);
    w.f64s(&p.position_m);
    w.f64s(&p.orientation_xyzw);
}

fn encode_odometry(w: &mut CdrWriter, ns: u64, o: &OdomSample) {
    w.time_ns(ns);
    w.string(WORLD_FRAME);
    w.string(BODY_FRAME);
    w.f64s(&o.position_m);
    w.f64s(&o.orientation_xyzw);
    w.zero_f64s(36);
    w.f64s(&world_to_body(&o.orientation_xyzw, &o.velocity_world_m_s));
    w.f64s(&o.angular_velocity_body_rad_s);
    w.zero_f64s(36);
}

fn encode_twist(w: &mut CdrWriter, c: &CommandSample) {
    w.f64s(&[c.pitch_rad, c.roll_rad, c.vertical_velocity_m_s]);
    w.f64s(&[0.0, 0.0, c.yaw_rate_rad_s]);
}

#[cfg(test)]
mod tests {
    //! The log written through the writer's thread holds exactly the messages the encoders
    //! make, in order, read back by the `mcap` crate's own reader, and is the same file byte
    //! for byte when written twice.
    use super::*;

    fn odom(t_s: f64, k: f64) -> OdomSample {
        OdomSample {
            t_s,
            position_m: [k.sin(), k.cos(), 2.0 + 0.1 * k],
            orientation_xyzw: [0.0, 0.0, (k / 2.0).sin(), (k / 2.0).cos()],
            velocity_world_m_s: [k.cos(), -k.sin(), 0.01 * k],
            angular_velocity_body_rad_s: [0.1, -0.2, 0.3 * k],
        }
    }

    /// Enough control steps for several batches and chunks (about 2.3 kB each).
    fn flight() -> (Vec<PoseSample>, Vec<ControlStep>) {
        let steps = (0..3000)
            .map(|i| {
                let t_s = i as f64 * 0.01;
                let k = i as f64 * 1e-3;
                ControlStep {
                    estimate: odom(t_s, k),
                    reference: odom(t_s, 2.0 * k),
                    command: CommandSample {
                        t_s,
                        pitch_rad: k,
                        roll_rad: -k,
                        vertical_velocity_m_s: 0.5 * k,
                        yaw_rate_rad_s: 0.1,
                    },
                    truth: odom(t_s, 3.0 * k),
                }
            })
            .collect();
        let poses = (0..7200)
            .map(|i| PoseSample {
                t_s: i as f64 / 240.0,
                position_m: [i as f64, 1.0, 2.0],
                orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
            })
            .collect();
        (poses, steps)
    }

    /// The messages the log must hold, in order: (topic, sequence, time, payload).
    fn expected(poses: &[PoseSample], steps: &[ControlStep]) -> Vec<(String, u32, u64, Vec<u8>)> {
        let ns = |t_s: f64| (t_s * 1e9).round() as u64;
        let mut out = Vec::new();
        let mut seq = BTreeMap::<&str, u32>::new();
        let mut push = |topic: &'static str, t_s: f64, encode: &dyn Fn(&mut CdrWriter)| {
            let s = seq.entry(topic).or_insert(0);
            let mut w = CdrWriter::new();
            encode(&mut w);
            out.push((topic.to_string(), *s, ns(t_s), w.into_bytes()));
            *s += 1;
        };
        let mut poses = poses.iter().peekable();
        for step in steps {
            while let Some(p) = poses.next_if(|p| p.t_s <= step.command.t_s) {
                push(topics::POSE, p.t_s, &|w| encode_pose(w, ns(p.t_s), p));
            }
            for (topic, o) in [
                (topics::ODOM, &step.estimate),
                (topics::REFERENCE, &step.reference),
                (topics::GROUND_TRUTH, &step.truth),
            ] {
                push(topic, o.t_s, &|w| encode_odometry(w, ns(o.t_s), o));
            }
            push(topics::CMD_VEL, step.command.t_s, &|w| {
                encode_twist(w, &step.command)
            });
        }
        out
    }

    fn write(path: &Path, poses: &[PoseSample], steps: &[ControlStep]) {
        let mut w = Ros2McapWriter::create(path, &BTreeMap::new()).unwrap();
        let mut poses = poses.iter().peekable();
        for step in steps {
            while let Some(p) = poses.next_if(|p| p.t_s <= step.command.t_s) {
                w.pose(p).unwrap();
            }
            w.control_step(step).unwrap();
        }
        w.finish().unwrap();
    }

    #[test]
    fn the_log_holds_the_encoded_messages_in_order_and_is_reproducible() {
        let dir = tempfile::tempdir().unwrap();
        let (poses, steps) = flight();
        let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
        write(&a, &poses, &steps);
        write(&b, &poses, &steps);
        let bytes = std::fs::read(&a).unwrap();
        assert!(bytes == std::fs::read(&b).unwrap(), "two writes differ");
        let read: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                let (topic, data) = (m.channel.topic.clone(), m.data.into_owned());
                assert_eq!(m.log_time, m.publish_time);
                (topic, m.sequence, m.log_time, data)
            })
            .collect();
        let want = expected(&poses, &steps);
        assert_eq!(read.len(), want.len());
        for (i, (got, want)) in read.iter().zip(&want).enumerate() {
            assert!(got == want, "message {i}: {:?} against {:?}", got.0, want.0);
        }
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert!(summary.chunk_indexes.len() > 3, "one chunk only");
        assert!(summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd"));
        assert_eq!(indexed_messages(&bytes, &summary), want.len());
        let stats = summary.stats.as_ref().unwrap();
        assert_eq!(stats.message_count, want.len() as u64);
        assert_eq!(stats.channel_message_counts.len(), 5);
        assert_eq!(stats.message_end_time, want.last().unwrap().2);
        // dnnctl's own reader, strict: every chunk's CRC, the data section's and the
        // summary's, the message indexes against their chunks, the statistics.
        let report = crate::container::scan_file(&a, true, &mut Count(0)).unwrap();
        assert!(report.findings.is_empty(), "{:?}", report.findings);
        assert_eq!(report.messages, want.len() as u64);
    }

    /// Checks that each chunk is one zstd frame that says its content size (compressed
    /// whole, in one call: the `mcap` crate's writer streams each message into the frame,
    /// which then does not say it) and that each message index entry leads to a message of
    /// its channel and time; returns the entries' count.
    fn indexed_messages(bytes: &[u8], summary: &mcap::Summary) -> usize {
        let mut indexed = 0;
        for chunk in &summary.chunk_indexes {
            let at = chunk.compressed_data_offset().unwrap() as usize;
            let frame = &bytes[at..at + chunk.compressed_size as usize];
            let content = zstd::zstd_safe::get_frame_content_size(frame).unwrap();
            assert_eq!(content, Some(chunk.uncompressed_size));
            let frame_bytes = zstd::zstd_safe::find_frame_compressed_size(frame).unwrap();
            assert_eq!(frame_bytes, frame.len());
            if chunk.message_index_offsets.is_empty() {
                continue; // the first chunk: the schemas and channels
            }
            for (channel, entries) in summary.read_message_indexes(bytes, chunk).unwrap() {
                for e in entries {
                    let m = summary.seek_message(bytes, chunk, &e).unwrap();
                    assert_eq!((m.channel.id, m.log_time), (channel.id, e.log_time));
                    indexed += 1;
                }
            }
        }
        indexed
    }

    struct Count(u64);

    impl crate::container::Visitor for Count {
        fn channel(&mut self, _: &crate::container::ChannelRec) -> Result<(), LogError> {
            Ok(())
        }

        fn message(&mut self, _: &crate::container::Message<'_>) -> Result<(), LogError> {
            self.0 += 1;
            Ok(())
        }
    }
}
