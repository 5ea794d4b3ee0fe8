//! The paper's protocol in one place (Sarabakha & Kayacan, ICRA 2019): the training flights
//! DNN0 learns from, the test set the controllers are scored on, with their trajectories, and
//! the paper's MAE on that test set (which the reports show beside ours).

use crate::trajectory::{BuiltIn, Plane, Shape, TrajectoryError};

/// Centre of every flight of the protocol, m (2 m above the origin).
pub const CENTRE_M: [f64; 3] = [0.0, 0.0, 2.0];

/// The paper's test set: slow circle (r = 1 m, 1 m/s, seen in training), fast circle
/// (r = 1 m, 2 m/s) and square (side 2 m, 1 m/s), by the names its table uses.
pub fn test_set() -> [(&'static str, Shape); 3] {
    [
        (
            "slow circle",
            Shape::Circle {
                radius_m: 1.0,
                speed_m_s: 1.0,
            },
        ),
        (
            "fast circle",
            Shape::Circle {
                radius_m: 1.0,
                speed_m_s: 2.0,
            },
        ),
        (
            "square",
            Shape::Square {
                side_m: 2.0,
                speed_m_s: 1.0,
            },
        ),
    ]
}

/// The paper's controllers, in the order of its MAE table's columns.
pub const CONTROLLERS: [&str; 3] = ["PID", "DNN0", "DNN"];

/// The paper's MAE in metres (its table "Comparison of different controllers in terms of
/// MAE"), per test trajectory by the names of [`test_set`], for the [`CONTROLLERS`].
pub const MAE_M: [(&str, [f64; 3]); 3] = [
    ("slow circle", [0.241, 0.254, 0.097]),
    ("fast circle", [0.632, 0.833, 0.250]),
    ("square", [0.284, 0.431, 0.154]),
];

/// One of the paper's training flights.
pub struct TrainingFlight {
    pub trajectory: BuiltIn,
    /// The plane it is flown in.
    pub plane: Plane,
    /// Its file stem, `train_<shape>_<plane>`.
    pub stem: String,
}

/// The paper's training flights: slow circle and eight, in the three planes, 1 m/s.
pub fn training_set(hover_s: f64) -> Result<Vec<TrainingFlight>, TrajectoryError> {
    training_set_with(hover_s, &[])
}

/// The paper's training flights, then an eight (size 1 m) in each plane at each of
/// `extra_eight_speeds_m_s`, named `train_eight_<plane>_v<speed>`.
pub fn training_set_with(
    hover_s: f64,
    extra_eight_speeds_m_s: &[f64],
) -> Result<Vec<TrainingFlight>, TrajectoryError> {
    let mut out = paper_training_set(hover_s)?;
    for &speed_m_s in extra_eight_speeds_m_s {
        for plane in [Plane::Xy, Plane::Xz, Plane::Yz] {
            let eight = Shape::Eight {
                size_m: 1.0,
                speed_m_s,
            };
            out.push(TrainingFlight {
                trajectory: BuiltIn::new(eight, plane, CENTRE_M, hover_s)?,
                plane,
                stem: format!("train_eight_{}_v{speed_m_s}", plane.as_str()),
            });
        }
    }
    Ok(out)
}

fn paper_training_set(hover_s: f64) -> Result<Vec<TrainingFlight>, TrajectoryError> {
    let mut out = Vec::new();
    for plane in [Plane::Xy, Plane::Xz, Plane::Yz] {
        let circle = Shape::Circle {
            radius_m: 1.0,
            speed_m_s: 1.0,
        };
        let eight = Shape::Eight {
            size_m: 1.0,
            speed_m_s: 1.0,
        };
        for (shape, name) in [(circle, "circle"), (eight, "eight")] {
            out.push(TrainingFlight {
                trajectory: BuiltIn::new(shape, plane, CENTRE_M, hover_s)?,
                plane,
                stem: format!("train_{name}_{}", plane.as_str()),
            });
        }
    }
    Ok(out)
}
