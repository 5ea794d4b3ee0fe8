//! The CSV form of a flight (`dnnctl fly --format csv`): one row per control step, every
//! column named with its unit. Velocities are in the world frame here (not rotated into the
//! body frame as in the MCAP odometry), since a CSV has no frame metadata to say otherwise.

use std::fmt::Write as _;
use std::path::Path;

use crate::flight::{ControlStep, OdomSample};
use crate::LogError;

/// The columns of a flight CSV, in order. `t_s` is the control step's (command's) time;
/// the estimate, reference and truth are those of the same step. Quaternion components are
/// unitless, `[x, y, z, w]` of the body in the world.
pub const FLIGHT_CSV_COLUMNS: [&str; 44] = [
    "t_s",
    "x_m",
    "y_m",
    "z_m",
    "qx",
    "qy",
    "qz",
    "qw",
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",
    "p_rad_s",
    "q_rad_s",
    "r_rad_s",
    "ref_x_m",
    "ref_y_m",
    "ref_z_m",
    "ref_qx",
    "ref_qy",
    "ref_qz",
    "ref_qw",
    "ref_vx_m_s",
    "ref_vy_m_s",
    "ref_vz_m_s",
    "ref_p_rad_s",
    "ref_q_rad_s",
    "ref_r_rad_s",
    "cmd_pitch_rad",
    "cmd_roll_rad",
    "cmd_vz_m_s",
    "cmd_yaw_rate_rad_s",
    "true_x_m",
    "true_y_m",
    "true_z_m",
    "true_qx",
    "true_qy",
    "true_qz",
    "true_qw",
    "true_vx_m_s",
    "true_vy_m_s",
    "true_vz_m_s",
    "true_p_rad_s",
    "true_q_rad_s",
    "true_r_rad_s",
];

fn push_odom(row: &mut Vec<f64>, o: &OdomSample) {
    row.extend_from_slice(&o.position_m);
    row.extend_from_slice(&o.orientation_xyzw);
    row.extend_from_slice(&o.velocity_world_m_s);
    row.extend_from_slice(&o.angular_velocity_body_rad_s);
}

/// Writes `steps` as a flight CSV at `path`, atomically. Numbers are written in Rust's
/// shortest round-trip form, so reading them back gives the same `f64`s.
pub fn write_flight_csv(path: &Path, steps: &[ControlStep]) -> Result<(), LogError> {
    let header = FLIGHT_CSV_COLUMNS;
    let mut out = String::with_capacity(64 + steps.len() * header.len() * 12);
    out.push_str(&header.join(","));
    out.push('\n');
    let mut row = Vec::with_capacity(header.len());
    for (i, s) in steps.iter().enumerate() {
        row.clear();
        row.push(s.command.t_s);
        push_odom(&mut row, &s.estimate);
        push_odom(&mut row, &s.reference);
        row.extend_from_slice(&[
            s.command.pitch_rad,
            s.command.roll_rad,
            s.command.vertical_velocity_m_s,
            s.command.yaw_rate_rad_s,
        ]);
        push_odom(&mut row, &s.truth);
        debug_assert_eq!(row.len(), header.len());
        for (j, v) in row.iter().enumerate() {
            if !v.is_finite() {
                return Err(LogError::InvalidInput {
                    path: path.to_path_buf(),
                    what: format!(
                        "control step {i}, column {}: {v} is not a finite number",
                        header[j]
                    ),
                });
            }
            if j > 0 {
                out.push(',');
            }
            // `{:?}` keeps a decimal point (`0.0`, not `0`), so readers that infer column types
            // (polars, pandas) see floats from the first row on; it is still the shortest
            // representation that reads back to the same f64.
            let _ = write!(out, "{v:?}");
        }
        out.push('\n');
    }
    Ok(dnnctl_io::write_file(path, out.as_bytes())?)
}
