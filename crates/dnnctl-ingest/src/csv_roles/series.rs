//! The role series of a CSV flight from its kept rows: the pose and the reference in
//! dnnctl's ENU frame (positions, yaw, orientation, the velocity in the world frame) and where
//! each role came from.

use std::collections::BTreeMap;

use dnnctl_dataset::RoleSource;
use dnnctl_frames::clock::rate_and_span;
use dnnctl_frames::rotation::{body_to_world, ned_frd_to_enu_flu, yaw_of};
use dnnctl_logs::csv_in::Table;

use super::{RolePlan, Rows};
use crate::mapping::{CsvMapping, Frame, WorldFrame};
use crate::series::PoseSeries;

/// The pose's rows in dnnctl's ENU frame: position, yaw (of the quaternion, else the yaw
/// column), orientation, and the velocity in the world frame.
pub(super) fn pose_series(p: &Rows, map: &CsvMapping) -> PoseSeries {
    let frame = map.frame;
    let nv = map.velocity.is_some();
    let nq = map.quaternion.is_some() || map.euler.is_some();
    let mut pose = PoseSeries {
        t_s: p.t_s.clone(),
        yaw_rad: (nq || map.yaw.is_some()).then(Vec::new),
        // The attitude (identify's roll and pitch) in dnnctl's ENU/FLU frames.
        orientation_xyzw: nq.then(Vec::new),
        velocity_world_m_s: nv.then(Vec::new),
        ..Default::default()
    };
    for v in &p.vals {
        pose.position_m.push(to_enu(frame, v3(v)));
        let o = if nv { 6 } else { 3 };
        let q = super::attitude::measured(map, &v[o..]);
        let yaw_src = match q {
            Some(q) => yaw_of(&q),
            None => map.yaw.as_ref().map_or(0.0, |_| v[o]),
        };
        if let (Some(q), Some(o)) = (q, pose.orientation_xyzw.as_mut()) {
            o.push(orientation_enu_flu(frame, q));
        }
        if let Some(y) = pose.yaw_rad.as_mut() {
            y.push(match frame {
                WorldFrame::Enu => yaw_src,
                WorldFrame::Ned => std::f64::consts::FRAC_PI_2 - yaw_src,
            });
        }
        if let Some(vs) = pose.velocity_world_m_s.as_mut() {
            let b = v3(&v[3..6]);
            let w = match (map.velocity_frame, q) {
                (Frame::World, _) => b,
                (Frame::Body, Some(q)) => body_to_world(&q, &b),
                (Frame::Body, None) => {
                    let (s, c) = yaw_src.sin_cos();
                    [c * b[0] - s * b[1], s * b[0] + c * b[1], b[2]]
                }
            };
            vs.push(to_enu(frame, w));
        }
    }
    pose
}

/// The reference's rows in dnnctl's ENU frame.
pub(super) fn reference_series(r: &Rows, map: &CsvMapping) -> PoseSeries {
    let frame = map.frame;
    let mut reference = PoseSeries {
        t_s: r.t_s.clone(),
        velocity_world_m_s: map.reference_velocity.is_some().then(Vec::new),
        ..Default::default()
    };
    for v in &r.vals {
        reference.position_m.push(to_enu(frame, v3(v)));
        if let Some(vs) = reference.velocity_world_m_s.as_mut() {
            vs.push(to_enu(frame, v3(&v[3..6])));
        }
    }
    reference
}

/// Where a role came from, for the manifest.
pub(super) fn role_source(
    tables: &BTreeMap<usize, Table>,
    map: &CsvMapping,
    rp: &RolePlan,
    s: &[f64],
    has_velocity: bool,
) -> RoleSource {
    let (rate_hz, span_s) = rate_and_span(s);
    let t = &tables[&rp.file];
    RoleSource {
        source: if tables.len() > 1 {
            format!(
                "{}:{}",
                t.path.file_name().unwrap_or_default().to_string_lossy(),
                rp.cols.join(",")
            )
        } else {
            rp.cols.join(",")
        },
        schema: "csv".into(),
        fields: rp.keys.clone(),
        chosen_by: if *map == CsvMapping::fly() {
            "default (dnnctl fly's columns)".into()
        } else {
            "mapping".into()
        },
        messages: s.len() as u64,
        rate_hz,
        span_s,
        has_velocity,
    }
}

/// A measured orientation `[x, y, z, w]` in dnnctl's ENU world and FLU body: as it is, or
/// from an NED world's FRD body (PX4's convention) as the ULog reader converts it.
fn orientation_enu_flu(frame: WorldFrame, [x, y, z, w]: [f64; 4]) -> [f64; 4] {
    match frame {
        WorldFrame::Enu => [x, y, z, w],
        WorldFrame::Ned => ned_frd_to_enu_flu([w, x, y, z]),
    }
}

pub(super) fn to_enu(frame: WorldFrame, v: [f64; 3]) -> [f64; 3] {
    match frame {
        WorldFrame::Enu => v,
        WorldFrame::Ned => [v[1], v[0], -v[2]],
    }
}

pub(super) fn v3(v: &[f64]) -> [f64; 3] {
    [v[0], v[1], v[2]]
}
