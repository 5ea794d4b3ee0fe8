//! Disturbance scenarios: the vehicle as it is, then wind, gusts, a heavier airframe and a
//! payload that comes and goes, each a change of the simulator's disturbances that no
//! controller is told of. `evaluate --scenario NAME` flies one, the robustness study
//! ([`crate::robustness`]) every one.
//!
//! A scenario changes the flights only: the tuned reference rows are tuned on the vehicle
//! without it (as DNN0 is pretrained on flights without it), so every controller meets the
//! disturbance unprepared. Times are counted from the end of the hover (the scored flight).

use dnnctl_sim::sim::SimConfig;
use dnnctl_sim::wind::Disturbances;

use crate::error::{LabError, Result};

/// Drag in wind when the vehicle file gives none, N s/m (the CLI's `--wind` default, the
/// prototype's value for a Bebop-class vehicle): wind without drag would push nothing.
pub const WIND_DRAG_N_S_PER_M: f64 = 0.2;
/// The heavier airframe and the payload: 30 % of the vehicle's mass.
pub const MASS_INCREASE: f64 = 0.3;
/// Payload step: picked up and dropped at these times after the hover, s.
pub const PAYLOAD_PICK_UP_S: f64 = 60.0;
pub const PAYLOAD_DROP_S: f64 = 120.0;
/// Gusts: standard deviation per axis, m/s (correlation time: the simulator's default, 5 s).
pub const GUST_STD_M_S: f64 = 1.0;

/// One scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scenario {
    /// The vehicle as it is (its file's disturbances, none built in).
    Nominal,
    /// Steady wind along x at this speed, m/s, with the vehicle's drag (0 m/s: the drag alone).
    Wind(u8),
    /// Gusts of [`GUST_STD_M_S`] around no mean wind, with the vehicle's drag.
    Gusts,
    /// Mass +30 %.
    Mass,
    /// Mass +30 % in a 1 m/s wind (issue 22's mismatch).
    MassWind,
    /// Mass +30 % picked up at [`PAYLOAD_PICK_UP_S`] and dropped at [`PAYLOAD_DROP_S`].
    PayloadStep,
}

impl Scenario {
    /// Every scenario, in the robustness table's order.
    pub const ALL: [Scenario; 9] = [
        Scenario::Nominal,
        Scenario::Wind(0),
        Scenario::Wind(1),
        Scenario::Wind(3),
        Scenario::Wind(6),
        Scenario::Gusts,
        Scenario::Mass,
        Scenario::MassWind,
        Scenario::PayloadStep,
    ];

    /// Its name on the command line and in the reports.
    pub fn name(self) -> String {
        match self {
            Scenario::Nominal => "nominal".into(),
            Scenario::Wind(w) => format!("wind-{w}"),
            Scenario::Gusts => "gusts".into(),
            Scenario::Mass => "mass-1.3".into(),
            Scenario::MassWind => "mass-1.3-wind-1".into(),
            Scenario::PayloadStep => "payload-step".into(),
        }
    }

    /// The scenario named `name`, or an error listing the names.
    pub fn from_name(name: &str) -> Result<Scenario> {
        Scenario::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| LabError::UnknownScenario {
                name: name.to_string(),
                known: Scenario::ALL.map(|s| s.name()).join(", "),
            })
    }

    /// What it is, in words (for the reports).
    pub fn describe(self) -> String {
        match self {
            Scenario::Nominal => "the vehicle as it is".into(),
            Scenario::Wind(w) => format!("steady wind {w} m/s along x, with drag"),
            Scenario::Gusts => format!("gusts {GUST_STD_M_S} m/s per axis (5 s), with drag"),
            Scenario::Mass => "mass +30 %".into(),
            Scenario::MassWind => "mass +30 % in 1 m/s wind along x, with drag".into(),
            Scenario::PayloadStep => format!(
                "mass +30 % picked up at {PAYLOAD_PICK_UP_S} s, dropped at {PAYLOAD_DROP_S} s"
            ),
        }
    }

    /// The times after the hover at which the vehicle changes, s (the payload's).
    pub fn changes_s(self) -> Vec<f64> {
        match self {
            Scenario::PayloadStep => vec![PAYLOAD_PICK_UP_S, PAYLOAD_DROP_S],
            _ => Vec::new(),
        }
    }

    /// The scored time a flight needs to show the scenario whole, s: two minutes, and for the
    /// payload step a minute after the drop.
    pub fn scored_s(self) -> f64 {
        match self {
            Scenario::PayloadStep => PAYLOAD_DROP_S + 60.0,
            _ => 120.0,
        }
    }

    /// `base` (the vehicle, after a hover of `hover_s`) with this scenario's disturbances.
    pub fn apply(self, base: &SimConfig, hover_s: f64) -> SimConfig {
        let own = base.disturbances;
        let drag = if own.drag_n_s_per_m > 0.0 {
            own.drag_n_s_per_m
        } else {
            WIND_DRAG_N_S_PER_M
        };
        let heavier = own.mass_factor * (1.0 + MASS_INCREASE);
        let disturbances = match self {
            Scenario::Nominal => own,
            Scenario::Wind(w) => Disturbances {
                drag_n_s_per_m: drag,
                wind_mean_m_s: [f64::from(w), 0.0, 0.0],
                ..own
            },
            Scenario::Gusts => Disturbances {
                drag_n_s_per_m: drag,
                gust_std_m_s: GUST_STD_M_S,
                ..own
            },
            Scenario::Mass => Disturbances {
                mass_factor: heavier,
                ..own
            },
            Scenario::MassWind => Disturbances {
                drag_n_s_per_m: drag,
                wind_mean_m_s: [1.0, 0.0, 0.0],
                mass_factor: heavier,
                ..own
            },
            Scenario::PayloadStep => Disturbances {
                payload: Some((
                    hover_s + PAYLOAD_PICK_UP_S,
                    MASS_INCREASE * own.mass_factor * base.vehicle.mass_kg,
                )),
                payload_drop_s: Some(hover_s + PAYLOAD_DROP_S),
                ..own
            },
        };
        SimConfig {
            disturbances,
            ..*base
        }
    }

    /// Refuses a scored time too short to reach the scenario's last change.
    pub fn check_scored(self, scored_s: f64) -> Result<()> {
        match self.changes_s().last() {
            Some(&last) if scored_s <= last => Err(LabError::ScenarioTooShort {
                scenario: self.name(),
                last_change_s: last,
                scored_s,
                needed_s: self.scored_s(),
            }),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_reads_back_and_an_unknown_one_lists_them() {
        for s in Scenario::ALL {
            assert_eq!(Scenario::from_name(&s.name()).unwrap(), s);
        }
        let e = Scenario::from_name("wind-2").unwrap_err().to_string();
        assert!(
            e.contains("wind-2") && e.contains("mass-1.3-wind-1, payload-step"),
            "{e}"
        );
        assert!(e.contains("nominal, wind-0, wind-1"), "{e}");
    }

    #[test]
    fn scenarios_change_the_disturbances_as_named() {
        let base = SimConfig::default();
        let d = |s: Scenario| s.apply(&base, 5.0).disturbances;
        assert_eq!(d(Scenario::Nominal), base.disturbances);
        assert_eq!(d(Scenario::Wind(6)).wind_mean_m_s, [6.0, 0.0, 0.0]);
        assert_eq!(d(Scenario::Wind(0)).drag_n_s_per_m, WIND_DRAG_N_S_PER_M);
        assert_eq!(d(Scenario::Mass).mass_factor, 1.3);
        let p = d(Scenario::PayloadStep);
        assert_eq!(p.payload, Some((65.0, 0.3 * base.vehicle.mass_kg)));
        assert_eq!(p.payload_drop_s, Some(125.0));
        assert!(Scenario::PayloadStep.apply(&base, 5.0).validate().is_ok());
        // A vehicle file's own drag is kept.
        let mut dragged = base;
        dragged.disturbances.drag_n_s_per_m = 0.35;
        let w = Scenario::Wind(3).apply(&dragged, 5.0).disturbances;
        assert_eq!(w.drag_n_s_per_m, 0.35);
    }

    #[test]
    fn a_flight_too_short_for_the_payload_step_is_refused() {
        let e = Scenario::PayloadStep.check_scored(120.0).unwrap_err();
        assert!(e.to_string().contains("180"), "{e}");
        assert!(Scenario::PayloadStep.check_scored(121.0).is_ok());
        assert!(Scenario::Wind(3).check_scored(1.0).is_ok());
    }
}
