//! A simulated flight as a flight log: its control steps and motion-capture poses in the log
//! conventions of `dnnctl-logs`, written as a ROS 2 MCAP (for Foxglove, and what `ingest`
//! reads back) or as the CSV of `fly`'s columns.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dnnctl_frames::rotation::quaternion_from_euler;
use dnnctl_logs::flight::{CommandSample, ControlStep, OdomSample, PoseSample};
use dnnctl_logs::Ros2McapWriter;
use dnnctl_sim::sim::{Flight, StepRecord};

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
    flight.steps.iter().map(control_step).collect()
}

/// One control step in the log conventions of `dnnctl-logs`.
fn control_step(s: &StepRecord) -> ControlStep {
    let e = &s.estimate;
    let r = &s.reference;
    let truth = &s.truth;
    ControlStep {
        estimate: OdomSample {
            t_s: s.t_s,
            position_m: e.position_m,
            orientation_xyzw: quaternion_from_euler(e.euler_rad[0], e.euler_rad[1], e.euler_rad[2]),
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
}

/// Writes `flight` to `path`; an MCAP gets `metadata` (the flight's settings).
pub fn write_flight(
    flight: &Flight,
    path: &Path,
    format: LogFormat,
    metadata: &BTreeMap<String, String>,
) -> Result<()> {
    match format {
        LogFormat::Csv => {
            dnnctl_logs::write_flight_csv(path, &control_steps(flight)).map_err(|source| {
                LabError::WriteFlight {
                    path: path.to_path_buf(),
                    source,
                }
            })
        }
        LogFormat::Mcap => McapFlightLog::create(path, metadata)?.finish(flight),
    }
}

/// A flight's MCAP log written while it is flown: [`McapFlightLog::write_new`] with the
/// flight so far writes what was not yet written (`simulate_streamed`'s `flown`), so the
/// log's compression, on the writer's thread, runs beside the simulation. The file is the
/// same as [`write_flight`]'s, which is this with one call.
pub struct McapFlightLog {
    path: PathBuf,
    writer: Ros2McapWriter,
    /// Control steps and motion-capture samples written.
    steps: usize,
    poses: usize,
    /// The first error, kept for [`McapFlightLog::finish`] (`flown` cannot return one).
    error: Option<LabError>,
}

impl McapFlightLog {
    /// Starts the log (a temporary file beside `path` until [`McapFlightLog::finish`]).
    pub fn create(path: &Path, metadata: &BTreeMap<String, String>) -> Result<McapFlightLog> {
        let writer =
            Ros2McapWriter::create(path, metadata).map_err(|source| LabError::WriteFlight {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(McapFlightLog {
            path: path.to_path_buf(),
            writer,
            steps: 0,
            poses: 0,
            error: None,
        })
    }

    /// Writes the control steps of `flight` not yet written, each after the poses up to
    /// its time. After an error nothing more is written; `finish` returns it.
    pub fn write_new(&mut self, flight: &Flight) {
        if self.error.is_none() {
            if let Err(e) = self.try_write_new(flight) {
                self.error = Some(e);
            }
        }
    }

    fn try_write_new(&mut self, flight: &Flight) -> Result<()> {
        // Messages in time order: the poses up to each control step, then the step.
        for step in &flight.steps[self.steps..] {
            while let Some(p) = flight.mocap.get(self.poses).filter(|p| p.t_s <= step.t_s) {
                self.writer.pose(&pose_sample(p))?;
                self.poses += 1;
            }
            self.writer.control_step(&control_step(step))?;
            self.steps += 1;
        }
        Ok(())
    }

    /// Writes the rest of `flight` (the whole flight as flown), the summary, and renames
    /// the file into place.
    pub fn finish(mut self, flight: &Flight) -> Result<()> {
        self.write_new(flight);
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        for p in &flight.mocap[self.poses..] {
            self.writer.pose(&pose_sample(p))?;
        }
        self.writer
            .finish()
            .map_err(|source| LabError::WriteFlight {
                path: self.path.clone(),
                source,
            })
    }
}

fn pose_sample(p: &dnnctl_sim::sensors::MocapSample) -> PoseSample {
    PoseSample {
        t_s: p.t_s,
        position_m: p.position_m,
        orientation_xyzw: quaternion_from_euler(p.euler_rad[0], p.euler_rad[1], p.euler_rad[2]),
    }
}
