//! A simulated flight as a flight log: its control steps and motion-capture poses in the log
//! conventions of `dnnctl-logs`, written as a ROS 2 MCAP (for Foxglove, and what `ingest`
//! reads back) or as the CSV of `fly`'s columns.

use std::collections::BTreeMap;
use std::path::Path;

use dnnctl_frames::rotation::quaternion_from_euler;
use dnnctl_logs::flight::{CommandSample, ControlStep, OdomSample, PoseSample};
use dnnctl_sim::sim::Flight;

use crate::error::{LabError, Result};

/// The container a flight is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogFormat {
    Mcap,
    Csv,
}

/// What a flight log [`write_flight`] wrote holds near its start, in either format: the
/// MCAP header's library (`dnnctl-logs <version>`), or the CSV header's first columns. Used
/// to tell dnnctl's own log (which `fly` may replace beside its output) from a user's file.
pub const MARKS: [&[u8]; 2] = [b"dnnctl-logs ", b"t_s,x_m,y_m,z_m,qx,qy,qz,qw,"];

/// The flight in the log conventions of `dnnctl-logs`.
pub fn control_steps(flight: &Flight) -> Vec<ControlStep> {
    flight
        .steps
        .iter()
        .map(|s| {
            let e = &s.estimate;
            let r = &s.reference;
            let truth = &s.truth;
            ControlStep {
                estimate: OdomSample {
                    t_s: s.t_s,
                    position_m: e.position_m,
                    orientation_xyzw: quaternion_from_euler(
                        e.euler_rad[0],
                        e.euler_rad[1],
                        e.euler_rad[2],
                    ),
                    velocity_world_m_s: e.velocity_m_s,
                    angular_velocity_body_rad_s: [0.0; 3],
                },
                reference: OdomSample {
                    t_s: s.t_s,
                    position_m: r.position_m,
                    orientation_xyzw: quaternion_from_euler(0.0, 0.0, r.yaw_rad),
                    velocity_world_m_s: r.velocity_m_s,
                    angular_velocity_body_rad_s: [0.0; 3],
                },
                command: CommandSample {
                    t_s: s.t_s,
                    pitch_rad: s.command.pitch_rad,
                    roll_rad: s.command.roll_rad,
                    vertical_velocity_m_s: s.command.vertical_velocity_m_s,
                    yaw_rate_rad_s: s.command.yaw_rate_rad_s,
                },
                truth: OdomSample {
                    t_s: s.t_s,
                    position_m: truth.position_m,
                    orientation_xyzw: quaternion_from_euler(
                        truth.euler_rad[0],
                        truth.euler_rad[1],
                        truth.euler_rad[2],
                    ),
                    velocity_world_m_s: truth.velocity_m_s,
                    angular_velocity_body_rad_s: truth.body_rates_rad_s,
                },
            }
        })
        .collect()
}

/// Writes `flight` to `path`; an MCAP gets `metadata` (the flight's settings).
pub fn write_flight(
    flight: &Flight,
    path: &Path,
    format: LogFormat,
    metadata: &BTreeMap<String, String>,
) -> Result<()> {
    let steps = control_steps(flight);
    let writing = |source| LabError::WriteFlight {
        path: path.to_path_buf(),
        source,
    };
    match format {
        LogFormat::Csv => dnnctl_logs::write_flight_csv(path, &steps).map_err(writing)?,
        LogFormat::Mcap => {
            let mut w = dnnctl_logs::Ros2McapWriter::create(path, metadata).map_err(writing)?;
            // Messages in time order: the poses up to each control step, then the step.
            let mut poses = flight.mocap.iter().peekable();
            for step in &steps {
                while let Some(p) = poses.next_if(|p| p.t_s <= step.command.t_s) {
                    w.pose(&pose_sample(p))?;
                }
                w.control_step(step)?;
            }
            for p in poses {
                w.pose(&pose_sample(p))?;
            }
            w.finish().map_err(writing)?;
        }
    }
    Ok(())
}

fn pose_sample(p: &dnnctl_sim::sensors::MocapSample) -> PoseSample {
    PoseSample {
        t_s: p.t_s,
        position_m: p.position_m,
        orientation_xyzw: quaternion_from_euler(p.euler_rad[0], p.euler_rad[1], p.euler_rad[2]),
    }
}
