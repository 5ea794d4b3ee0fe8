//! The options that say where a log's pose, reference and command are (a mapping file,
//! topics, fields, the time source): one clap definition, flattened into `ingest` and into
//! `evaluate` (for `--log` and `--open-loop`), so that a log is read the same way by both.

use std::path::PathBuf;

use anyhow::Result;
use clap::ValueEnum;
use dnnctl_ingest::mapping::{TimeSource, VecPath};
use dnnctl_ingest::Mapping;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TimeArg {
    /// Header stamps when every selected topic has them, else log times.
    Auto,
    Header,
    LogTime,
}

#[derive(clap::Args, Debug, Clone)]
pub struct SourceArgs {
    /// A TOML file mapping the log format onto pose, reference and command (the README's
    /// "Mapping file"; every key in docs/formats.md).
    #[arg(long)]
    pub mapping: Option<PathBuf>,
    /// Topic of the measured pose (default /odom, else /pose; PX4 ULog: vehicle_local_position).
    #[arg(long)]
    pub pose_topic: Option<String>,
    /// Topic of the reference (default /reference; PX4 ULog: trajectory_setpoint).
    #[arg(long)]
    pub reference_topic: Option<String>,
    /// Topic of the command (default /cmd_vel; PX4 ULog: vehicle_attitude_setpoint).
    #[arg(long)]
    pub command_topic: Option<String>,
    /// Field path of the measured position in its message (e.g. pose.position).
    #[arg(long)]
    pub pose_field: Option<String>,
    /// Field path of the reference position in its message.
    #[arg(long)]
    pub reference_field: Option<String>,
    /// Field paths of the x, y and z axis commands, comma-separated (e.g. linear.x,linear.y,linear.z).
    #[arg(long, value_delimiter = ',')]
    pub command_fields: Option<Vec<String>>,
    /// The child frame whose transform is the measured pose, on a /tf topic
    /// (tf2_msgs/TFMessage, which carries several); the mapping's [pose] child_frame.
    #[arg(long)]
    pub child_frame: Option<String>,
    /// The child frame whose transform is the reference, on a transform topic (the same /tf
    /// as the pose's, with --reference-topic /tf); the mapping's [reference] child_frame.
    #[arg(long)]
    pub reference_child_frame: Option<String>,
    /// Which message times to use.
    #[arg(long, value_enum)]
    pub time: Option<TimeArg>,
    /// PX4 ULog: keep only the command steps flown in these flight modes, comma-separated
    /// (POSCTL, OFFBOARD, ... as the summary names them, or position, offboard, mission, ...);
    /// the others are gaps.
    #[arg(long, value_delimiter = ',')]
    pub flight_modes: Option<Vec<String>>,
}

/// Refuses `--flight-modes` when no input is a PX4 ULog (the only format with flight modes):
/// it would be ignored without a word.
pub fn check_flight_modes(flight_modes: Option<&Vec<String>>, inputs: &[PathBuf]) -> Result<()> {
    if flight_modes.is_none() {
        return Ok(());
    }
    let sources = dnnctl_ingest::ingest::find_sources(inputs)?;
    if sources
        .iter()
        .any(|s| s.kind == dnnctl_ingest::ingest::SourceKind::Ulog)
    {
        return Ok(());
    }
    let first = sources
        .first()
        .map_or(String::new(), |s| format!(" ({} is {:?})", s.name, s.kind));
    anyhow::bail!(
        "--flight-modes keeps the steps of PX4 ULog logs flown in those modes, and none of the \
         inputs is a ULog{first}; leave --flight-modes out"
    )
}

impl SourceArgs {
    /// Whether no option is given.
    pub fn is_empty(&self) -> bool {
        self.mapping.is_none()
            && self.pose_topic.is_none()
            && self.reference_topic.is_none()
            && self.command_topic.is_none()
            && self.pose_field.is_none()
            && self.reference_field.is_none()
            && self.command_fields.is_none()
            && self.child_frame.is_none()
            && self.reference_child_frame.is_none()
            && self.time.is_none()
            && self.flight_modes.is_none()
    }

    /// The mapping file (if any) with the flags applied over it, validated.
    pub fn mapping(&self) -> Result<Mapping> {
        let mut m = match &self.mapping {
            Some(p) => Mapping::from_file(p)?,
            None => Mapping::default(),
        };
        if let Some(t) = &self.pose_topic {
            m.pose.topic = Some(t.clone());
        }
        if let Some(t) = &self.reference_topic {
            m.reference.topic = Some(t.clone());
        }
        if let Some(t) = &self.command_topic {
            m.command.topic = Some(t.clone());
        }
        if let Some(f) = &self.pose_field {
            m.pose.position = Some(VecPath::Base(f.clone()));
        }
        if let Some(f) = &self.reference_field {
            m.reference.position = Some(VecPath::Base(f.clone()));
        }
        if let Some(f) = &self.command_fields {
            m.command.fields = Some(f.clone());
        }
        if let Some(c) = &self.child_frame {
            m.pose.child_frame = Some(c.clone());
        }
        if let Some(c) = &self.reference_child_frame {
            m.reference.child_frame = Some(c.clone());
        }
        if let Some(t) = self.time {
            m.options.time = match t {
                TimeArg::Auto => TimeSource::Auto,
                TimeArg::Header => TimeSource::Header,
                TimeArg::LogTime => TimeSource::LogTime,
            };
        }
        if let Some(f) = &self.flight_modes {
            m.ulog.flight_modes = Some(f.clone());
        }
        m.validate(self.mapping.as_deref().unwrap_or("(command line)".as_ref()))?;
        Ok(m)
    }
}
