//! Reference trajectories: circle, eight-shaped curve, square and hover on the xy, xz or yz
//! plane, with analytic position, velocity and acceleration; and a reference table (read from
//! a CSV file by the caller) interpolated in time.
//!
//! Every flight starts with `hover_s` seconds of hover at the trajectory's first point, as a
//! real flight does after take-off; the trajectory's own clock starts after it.

use std::f64::consts::TAU;
use std::fmt;

use dnnctl_io::short;
use serde::{Deserialize, Serialize};

use crate::math::Vec3;

/// The reference at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ReferenceSample {
    pub position_m: Vec3,
    pub velocity_m_s: Vec3,
    pub acceleration_m_s2: Vec3,
    pub yaw_rad: f64,
}

/// A reference to follow.
pub trait Trajectory: Send + Sync {
    /// The reference at `t_s` seconds after the start of the flight.
    fn sample(&self, t_s: f64) -> ReferenceSample;
    /// A short name for reports and logs, e.g. `circle-xy-r1-v1`.
    fn name(&self) -> String;
}

/// The plane a planar trajectory lies in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Plane {
    Xy,
    Xz,
    Yz,
}

impl Plane {
    /// Maps in-plane coordinates `(a, b)` to a world offset.
    fn embed(self, a: f64, b: f64) -> Vec3 {
        match self {
            Plane::Xy => [a, b, 0.0],
            Plane::Xz => [a, 0.0, b],
            Plane::Yz => [0.0, a, b],
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Plane::Xy => "xy",
            Plane::Xz => "xz",
            Plane::Yz => "yz",
        }
    }
}

/// The shape of a built-in trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// Circle of `radius_m` flown at constant `speed_m_s`, counter-clockwise in the plane.
    Circle { radius_m: f64, speed_m_s: f64 },
    /// Lemniscate of Gerono `(A sin s, A sin s cos s)` with half-width `size_m`, its phase
    /// rate set so that the *mean* speed over a lap is `speed_m_s`.
    Eight { size_m: f64, speed_m_s: f64 },
    /// Square of side `side_m`, flown at constant `speed_m_s` along the edges, starting at a
    /// corner.
    Square { side_m: f64, speed_m_s: f64 },
    /// Hold the centre.
    Hover,
}

/// A built-in trajectory: a shape on a plane around a centre, after a hover.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BuiltIn {
    pub shape: Shape,
    pub plane: Plane,
    pub centre_m: Vec3,
    pub hover_s: f64,
    /// Phase rate of the eight, rad/s (derived from its speed).
    eight_rate_rad_s: f64,
}

/// Why a trajectory cannot be built.
#[derive(Debug, Clone, PartialEq)]
pub enum TrajectoryError {
    /// A parameter out of range: says which and why.
    Invalid(String),
    /// A reference table row that is not usable: row index (0-based, data rows) and reason.
    BadRow { row: usize, reason: String },
    /// A setting of a built-in shape out of range: its name (`radius_m`, `speed_m_s`,
    /// `hover_s`, `centre_m`, ...), the value given and what it must be.
    OutOfRange {
        setting: &'static str,
        value: String,
        requirement: String,
    },
}

impl fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrajectoryError::Invalid(why) => write!(f, "invalid trajectory: {why}"),
            TrajectoryError::BadRow { row, reason } => write!(f, "reference row {row}: {reason}"),
            TrajectoryError::OutOfRange {
                setting,
                value,
                requirement,
            } => write!(
                f,
                "invalid trajectory: {setting} {value}: must {requirement}"
            ),
        }
    }
}

impl std::error::Error for TrajectoryError {}

/// Largest radius, size or side of a built-in shape, m (the flight box is 20 m).
pub const MAX_SHAPE_M: f64 = 100.0;
/// Highest speed along a built-in shape, m/s.
pub const MAX_SPEED_M_S: f64 = 50.0;
/// Farthest centre of a built-in shape from the origin per axis, m.
pub const MAX_CENTRE_M: f64 = 1000.0;

fn positive(name: &'static str, v: f64, max: f64, unit: &str) -> Result<(), TrajectoryError> {
    if v.is_finite() && v > 0.0 && v <= max {
        Ok(())
    } else {
        Err(TrajectoryError::OutOfRange {
            setting: name,
            value: short(v),
            requirement: format!("be in (0, {max}] {unit}"),
        })
    }
}

/// How far the path of `shape` in `plane` goes below its centre, m (the in-plane second
/// coordinate is z in the xz and yz planes; see [`BuiltIn::planar`]).
fn vertical_half_extent_m(shape: Shape, plane: Plane) -> f64 {
    if plane == Plane::Xy {
        return 0.0;
    }
    match shape {
        Shape::Circle { radius_m, .. } => radius_m,
        Shape::Eight { size_m, .. } => size_m / 2.0,
        Shape::Square { side_m, .. } => side_m / 2.0,
        Shape::Hover => 0.0,
    }
}

impl BuiltIn {
    pub fn new(
        shape: Shape,
        plane: Plane,
        centre_m: Vec3,
        hover_s: f64,
    ) -> Result<BuiltIn, TrajectoryError> {
        let max_hover = crate::sim::MAX_DURATION_S;
        if !(hover_s.is_finite() && (0.0..=max_hover).contains(&hover_s)) {
            return Err(TrajectoryError::OutOfRange {
                setting: "hover_s",
                value: short(hover_s),
                requirement: format!("be in [0, {max_hover}] s (the longest flight)"),
            });
        }
        if centre_m
            .iter()
            .any(|v| !(v.is_finite() && v.abs() <= MAX_CENTRE_M))
        {
            return Err(TrajectoryError::OutOfRange {
                setting: "centre_m",
                value: format!("{centre_m:?}"),
                requirement: format!("have each coordinate in [-{MAX_CENTRE_M}, {MAX_CENTRE_M}] m"),
            });
        }
        let mut eight_rate_rad_s = 0.0;
        match shape {
            Shape::Circle {
                radius_m,
                speed_m_s,
            } => {
                positive("radius_m", radius_m, MAX_SHAPE_M, "m")?;
                positive("speed_m_s", speed_m_s, MAX_SPEED_M_S, "m/s")?;
            }
            Shape::Eight { size_m, speed_m_s } => {
                positive("size_m", size_m, MAX_SHAPE_M, "m")?;
                positive("speed_m_s", speed_m_s, MAX_SPEED_M_S, "m/s")?;
                eight_rate_rad_s = TAU * speed_m_s / gerono_perimeter(size_m);
            }
            Shape::Square { side_m, speed_m_s } => {
                positive("side_m", side_m, MAX_SHAPE_M, "m")?;
                positive("speed_m_s", speed_m_s, MAX_SPEED_M_S, "m/s")?;
            }
            Shape::Hover => {}
        }
        let lowest_m = centre_m[2] - vertical_half_extent_m(shape, plane);
        if lowest_m < 0.0 {
            return Err(TrajectoryError::OutOfRange {
                setting: "centre_m",
                value: format!("{centre_m:?}"),
                requirement: format!(
                    "keep the path above the ground (z = 0 m): its lowest point would be at \
                     z = {lowest_m} m; raise the centre's z"
                ),
            });
        }
        Ok(BuiltIn {
            shape,
            plane,
            centre_m,
            hover_s,
            eight_rate_rad_s,
        })
    }

    /// In-plane position, velocity and acceleration at trajectory time `tau_s`.
    fn planar(&self, tau_s: f64) -> [[f64; 2]; 3] {
        match self.shape {
            Shape::Circle {
                radius_m: r,
                speed_m_s: v,
            } => {
                let w = v / r;
                let (s, c) = (w * tau_s).sin_cos();
                [
                    [r * c, r * s],
                    [-r * w * s, r * w * c],
                    [-r * w * w * c, -r * w * w * s],
                ]
            }
            Shape::Eight { size_m: a, .. } => {
                let w = self.eight_rate_rad_s;
                let (s, c) = (w * tau_s).sin_cos();
                let (s2, c2) = (2.0 * w * tau_s).sin_cos();
                [
                    [a * s, a / 2.0 * s2],
                    [a * w * c, a * w * c2],
                    [-a * w * w * s, -2.0 * a * w * w * s2],
                ]
            }
            Shape::Square {
                side_m: l,
                speed_m_s: v,
            } => {
                let d = (v * tau_s).rem_euclid(4.0 * l);
                let edge = ((d / l).floor() as usize).min(3);
                let f = d - edge as f64 * l;
                let h = l / 2.0;
                // Counter-clockwise from the corner (-h, -h).
                let (p, dir) = match edge {
                    0 => ([-h + f, -h], [1.0, 0.0]),
                    1 => ([h, -h + f], [0.0, 1.0]),
                    2 => ([h - f, h], [-1.0, 0.0]),
                    _ => ([-h, h - f], [0.0, -1.0]),
                };
                [p, [v * dir[0], v * dir[1]], [0.0, 0.0]]
            }
            Shape::Hover => [[0.0; 2]; 3],
        }
    }
}

impl Trajectory for BuiltIn {
    fn sample(&self, t_s: f64) -> ReferenceSample {
        let moving = t_s >= self.hover_s;
        let [p, v, a] = self.planar((t_s - self.hover_s).max(0.0));
        let offset = self.plane.embed(p[0], p[1]);
        let (v, a) = if moving { (v, a) } else { ([0.0; 2], [0.0; 2]) };
        ReferenceSample {
            position_m: crate::math::add(self.centre_m, offset),
            velocity_m_s: self.plane.embed(v[0], v[1]),
            acceleration_m_s2: self.plane.embed(a[0], a[1]),
            yaw_rad: 0.0,
        }
    }

    fn name(&self) -> String {
        let plane = self.plane.as_str();
        match self.shape {
            Shape::Circle {
                radius_m,
                speed_m_s,
            } => format!("circle-{plane}-r{}-v{}", short(radius_m), short(speed_m_s)),
            Shape::Eight { size_m, speed_m_s } => {
                format!("eight-{plane}-a{}-v{}", short(size_m), short(speed_m_s))
            }
            Shape::Square { side_m, speed_m_s } => {
                format!("square-{plane}-s{}-v{}", short(side_m), short(speed_m_s))
            }
            Shape::Hover => "hover".to_string(),
        }
    }
}

/// Arc length of one lap of the lemniscate of Gerono with half-width `a` (Simpson's rule on
/// 20,000 intervals: relative error far below 1e-9).
fn gerono_perimeter(a: f64) -> f64 {
    let speed = |s: f64| a * (s.cos().powi(2) + (2.0 * s).cos().powi(2)).sqrt();
    let n = 20_000;
    let h = TAU / n as f64;
    let mut sum = speed(0.0) + speed(TAU);
    for i in 1..n {
        sum += speed(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

/// A reference given as a table of times and positions (and optionally velocities), linearly
/// interpolated; held at its last row after the end. Velocities absent from the table are
/// taken by central differences, accelerations always by differencing the velocities.
#[derive(Debug, Clone)]
pub struct Table {
    name: String,
    t_s: Vec<f64>,
    position_m: Vec<Vec3>,
    velocity_m_s: Vec<Vec3>,
    acceleration_m_s2: Vec<Vec3>,
}

impl Table {
    /// Checks the table: at least two rows, finite values, strictly increasing time.
    pub fn new(
        name: String,
        t_s: Vec<f64>,
        position_m: Vec<Vec3>,
        velocity_m_s: Option<Vec<Vec3>>,
    ) -> Result<Table, TrajectoryError> {
        if t_s.len() < 2 {
            return Err(TrajectoryError::Invalid(format!(
                "a reference table needs at least 2 rows, got {}",
                t_s.len()
            )));
        }
        if position_m.len() != t_s.len()
            || velocity_m_s.as_ref().is_some_and(|v| v.len() != t_s.len())
        {
            return Err(TrajectoryError::Invalid(
                "reference columns have different lengths".into(),
            ));
        }
        for (row, &t) in t_s.iter().enumerate() {
            let finite = t.is_finite()
                && position_m[row].iter().all(|v| v.is_finite())
                && velocity_m_s
                    .as_ref()
                    .is_none_or(|v| v[row].iter().all(|x| x.is_finite()));
            if !finite {
                return Err(TrajectoryError::BadRow {
                    row,
                    reason: "not a finite number (NaN or infinite)".into(),
                });
            }
            if row > 0 && t <= t_s[row - 1] {
                return Err(TrajectoryError::BadRow {
                    row,
                    reason: format!(
                        "time {t} s does not increase (previous row: {} s)",
                        t_s[row - 1]
                    ),
                });
            }
        }
        let differentiate = |values: &[Vec3]| -> Vec<Vec3> {
            let n = values.len();
            (0..n)
                .map(|i| {
                    let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
                    let dt = t_s[b] - t_s[a];
                    crate::math::scale(crate::math::sub(values[b], values[a]), 1.0 / dt)
                })
                .collect()
        };
        let velocity_m_s = velocity_m_s.unwrap_or_else(|| differentiate(&position_m));
        let acceleration_m_s2 = differentiate(&velocity_m_s);
        Ok(Table {
            name,
            t_s,
            position_m,
            velocity_m_s,
            acceleration_m_s2,
        })
    }

    pub fn duration_s(&self) -> f64 {
        self.t_s[self.t_s.len() - 1] - self.t_s[0]
    }
}

impl Trajectory for Table {
    fn sample(&self, t_s: f64) -> ReferenceSample {
        let t = t_s + self.t_s[0];
        let last = self.t_s.len() - 1;
        if t >= self.t_s[last] {
            return ReferenceSample {
                position_m: self.position_m[last],
                ..ReferenceSample::default()
            };
        }
        let i = self
            .t_s
            .partition_point(|&x| x <= t)
            .saturating_sub(1)
            .min(last - 1);
        let f = ((t - self.t_s[i]) / (self.t_s[i + 1] - self.t_s[i])).clamp(0.0, 1.0);
        let lerp = |a: Vec3, b: Vec3| {
            [
                a[0] + f * (b[0] - a[0]),
                a[1] + f * (b[1] - a[1]),
                a[2] + f * (b[2] - a[2]),
            ]
        };
        ReferenceSample {
            position_m: lerp(self.position_m[i], self.position_m[i + 1]),
            velocity_m_s: lerp(self.velocity_m_s[i], self.velocity_m_s[i + 1]),
            acceleration_m_s2: lerp(self.acceleration_m_s2[i], self.acceleration_m_s2[i + 1]),
            yaw_rad: 0.0,
        }
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_settings_out_of_range_are_named() {
        let circle = |radius_m, speed_m_s| Shape::Circle {
            radius_m,
            speed_m_s,
        };
        let cases = [
            (
                circle(0.0, 1.0),
                [0.0, 0.0, 2.0],
                5.0,
                "radius_m",
                "(0, 100] m",
            ),
            (
                circle(1e300, 1.0),
                [0.0, 0.0, 2.0],
                5.0,
                "radius_m",
                "(0, 100] m",
            ),
            (
                circle(1.0, f64::NAN),
                [0.0, 0.0, 2.0],
                5.0,
                "speed_m_s",
                "(0, 50] m/s",
            ),
            (
                circle(1.0, 1.0),
                [0.0, 0.0, 1e9],
                5.0,
                "centre_m",
                "[-1000, 1000] m",
            ),
            (
                circle(1.0, 1.0),
                [0.0, 0.0, 2.0],
                1e9,
                "hover_s",
                "[0, 1800] s",
            ),
            (
                circle(1.0, 1.0),
                [0.0, 0.0, 2.0],
                -1.0,
                "hover_s",
                "[0, 1800] s",
            ),
        ];
        for (shape, centre, hover, setting, range) in cases {
            match BuiltIn::new(shape, Plane::Xy, centre, hover) {
                Err(TrajectoryError::OutOfRange {
                    setting: s,
                    requirement,
                    ..
                }) => {
                    assert_eq!(s, setting);
                    assert!(requirement.contains(range), "{requirement}");
                }
                other => panic!("{setting}: {:?}", other.map(|b| b.name())),
            }
        }
    }

    fn check_derivatives(tr: &dyn Trajectory, from: f64, to: f64) {
        let h = 1e-5;
        let mut t = from;
        while t < to {
            let s = tr.sample(t);
            let (a, b) = (tr.sample(t - h), tr.sample(t + h));
            for i in 0..3 {
                let v = (b.position_m[i] - a.position_m[i]) / (2.0 * h);
                let acc = (b.velocity_m_s[i] - a.velocity_m_s[i]) / (2.0 * h);
                assert!(
                    (v - s.velocity_m_s[i]).abs() < 1e-6,
                    "{} t={t} v[{i}] {v} vs {}",
                    tr.name(),
                    s.velocity_m_s[i]
                );
                assert!(
                    (acc - s.acceleration_m_s2[i]).abs() < 1e-4,
                    "{} t={t} a[{i}]",
                    tr.name()
                );
            }
            t += 0.37;
        }
    }

    #[test]
    fn analytic_derivatives_are_right() {
        for plane in [Plane::Xy, Plane::Xz, Plane::Yz] {
            let c = BuiltIn::new(
                Shape::Circle {
                    radius_m: 1.0,
                    speed_m_s: 2.0,
                },
                plane,
                [0.0, 0.0, 2.0],
                1.0,
            )
            .unwrap();
            check_derivatives(&c, 1.01, 20.0);
            let e = BuiltIn::new(
                Shape::Eight {
                    size_m: 1.5,
                    speed_m_s: 1.0,
                },
                plane,
                [0.0, 0.0, 2.0],
                1.0,
            )
            .unwrap();
            check_derivatives(&e, 1.01, 20.0);
        }
    }

    #[test]
    fn circle_speed_and_radius() {
        let c = BuiltIn::new(
            Shape::Circle {
                radius_m: 1.0,
                speed_m_s: 2.0,
            },
            Plane::Xy,
            [0.0, 0.0, 2.0],
            0.0,
        )
        .unwrap();
        for k in 0..100 {
            let s = c.sample(k as f64 * 0.1);
            let r = (s.position_m[0].powi(2) + s.position_m[1].powi(2)).sqrt();
            assert!(
                (r - 1.0).abs() < 1e-12 && (crate::math::norm(s.velocity_m_s) - 2.0).abs() < 1e-12
            );
            assert_eq!(s.position_m[2], 2.0);
        }
    }

    #[test]
    fn eight_mean_speed_is_the_asked_speed() {
        let e = BuiltIn::new(
            Shape::Eight {
                size_m: 1.0,
                speed_m_s: 1.0,
            },
            Plane::Xz,
            [0.0, 0.0, 2.0],
            0.0,
        )
        .unwrap();
        let lap_s = TAU / e.eight_rate_rad_s;
        let n = 100_000;
        let dist: f64 = (0..n)
            .map(|k| {
                crate::math::norm(e.sample((k as f64 + 0.5) * lap_s / n as f64).velocity_m_s)
                    * lap_s
                    / n as f64
            })
            .sum();
        assert!(
            (dist / lap_s - 1.0).abs() < 1e-6,
            "mean speed {}",
            dist / lap_s
        );
    }

    #[test]
    fn square_goes_round_at_constant_speed() {
        let s = BuiltIn::new(
            Shape::Square {
                side_m: 2.0,
                speed_m_s: 1.0,
            },
            Plane::Xy,
            [0.0, 0.0, 2.0],
            0.0,
        )
        .unwrap();
        assert_eq!(s.sample(0.0).position_m, [-1.0, -1.0, 2.0]);
        assert_eq!(s.sample(2.5).position_m, [1.0, -0.5, 2.0]);
        assert_eq!(s.sample(8.0).position_m, [-1.0, -1.0, 2.0]);
        assert!((crate::math::norm(s.sample(5.5).velocity_m_s) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn hover_prefix_holds_the_first_point() {
        let c = BuiltIn::new(
            Shape::Circle {
                radius_m: 1.0,
                speed_m_s: 1.0,
            },
            Plane::Xy,
            [0.0, 0.0, 2.0],
            5.0,
        )
        .unwrap();
        let s = c.sample(3.0);
        assert_eq!(s.position_m, [1.0, 0.0, 2.0]);
        assert_eq!(s.velocity_m_s, [0.0; 3]);
    }

    #[test]
    fn bad_parameters_are_refused() {
        let e = BuiltIn::new(
            Shape::Circle {
                radius_m: 1.0,
                speed_m_s: -1.0,
            },
            Plane::Xy,
            [0.0; 3],
            0.0,
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("speed_m_s -1: must be in (0, 50] m/s"),
            "{e}"
        );
        assert!(BuiltIn::new(
            Shape::Square {
                side_m: f64::NAN,
                speed_m_s: 1.0
            },
            Plane::Xy,
            [0.0; 3],
            0.0
        )
        .is_err());
    }

    #[test]
    fn table_interpolates_and_differentiates() {
        let t: Vec<f64> = (0..11).map(|k| k as f64 * 0.5).collect();
        let p: Vec<Vec3> = t.iter().map(|&t| [2.0 * t, 0.0, 1.0]).collect();
        let tab = Table::new("line".into(), t, p, None).unwrap();
        let s = tab.sample(1.25);
        assert!((s.position_m[0] - 2.5).abs() < 1e-12 && (s.velocity_m_s[0] - 2.0).abs() < 1e-12);
        assert_eq!(tab.sample(100.0).position_m, [10.0, 0.0, 1.0]);
    }

    #[test]
    fn table_refuses_time_going_backwards_and_nan() {
        let e = Table::new("x".into(), vec![0.0, 1.0, 0.5], vec![[0.0; 3]; 3], None).unwrap_err();
        assert_eq!(
            e,
            TrajectoryError::BadRow {
                row: 2,
                reason: "time 0.5 s does not increase (previous row: 1 s)".into()
            }
        );
        let e = Table::new(
            "x".into(),
            vec![0.0, 1.0],
            vec![[0.0; 3], [f64::NAN, 0.0, 0.0]],
            None,
        )
        .unwrap_err();
        assert!(matches!(e, TrajectoryError::BadRow { row: 1, .. }));
    }
}
