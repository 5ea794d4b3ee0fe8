//! The control rate an evaluation flies at: the model's own ([`dnnctl_nn::rate`]), unless
//! `--control-rate` says otherwise, and then with a warning naming both rates.
//!
//! Why: every controller of a report flies at one rate, and DNN0 and the online DNN were
//! trained on errors one and two steps back at the model's rate; flown at another, they are
//! not the controller the logs taught. The rate is the nearest that divides the physics rate
//! (a log's measured 49.98 Hz is flown at 50 Hz), and that is said when it differs.

use dnnctl_nn::rate::{agrees, RateOf};
use dnnctl_sim::sim::SimConfig;

/// The rate to fly, and what the report and the command line say of it.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightRate {
    pub hz: f64,
    /// A warning or a note when the rate is not simply the model's stated one.
    pub note: Option<String>,
}

/// The nearest rate to `hz` that divides `physics_hz` (at most `physics_hz`).
fn dividing(hz: f64, physics_hz: f64) -> f64 {
    let steps = (physics_hz / hz).round().max(1.0);
    physics_hz / steps
}

/// The rate `sim` flies at for a model trained at `model`: `sim`'s when `given` (the
/// `--control-rate` option), else the model's.
pub fn flight_rate(sim: &SimConfig, given: bool, model: RateOf) -> FlightRate {
    let short = dnnctl_io::short;
    if given {
        let note = (!agrees(model.hz(), sim.control_rate_hz)).then(|| {
            format!(
                "warning: --control-rate {} Hz flies every controller at {} Hz, but the model \
                 was trained at {}: DNN0 and the online DNN are not the controllers their logs \
                 taught (their inputs e_k-1, e_k-2 are the errors one and two steps back at the \
                 model's rate)",
                short(sim.control_rate_hz),
                short(sim.control_rate_hz),
                model.describe()
            )
        });
        return FlightRate {
            hz: sim.control_rate_hz,
            note,
        };
    }
    let hz = dividing(model.hz(), sim.physics_rate_hz);
    let mut note = match model {
        RateOf::Assumed => Some(format!(
            "every controller flies at {} Hz, the model's rate: {}",
            short(hz),
            model.describe()
        )),
        RateOf::Stated(stated) if hz != stated => Some(format!(
            "every controller flies at {} Hz: the model's rate, {}, rounded to divide the \
             physics rate {} Hz",
            short(hz),
            model.describe(),
            short(sim.physics_rate_hz)
        )),
        RateOf::Stated(_) => None,
    };
    if !agrees(hz, sim.control_rate_hz) {
        let vehicle = format!(
            "the model's rate {} Hz flies, not the vehicle's {} Hz (its control_rate_hz, 100 \
             built in; --control-rate chooses)",
            short(hz),
            short(sim.control_rate_hz)
        );
        note = Some(match note {
            Some(n) => format!("{n}; {vehicle}"),
            None => vehicle,
        });
    }
    FlightRate { hz, note }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_model_s_rate_flies_unless_the_option_gives_one() {
        let sim = SimConfig::default();
        let r = flight_rate(&sim, false, RateOf::Stated(100.0));
        assert_eq!(r.note, None);
        let r = flight_rate(&sim, false, RateOf::Stated(50.0));
        assert_eq!(r.hz, 50.0);
        let note = r.note.unwrap();
        assert!(note.contains("not the vehicle's 100 Hz"), "{note}");
        assert!(!note.contains("warning"), "{note}");
        let r = flight_rate(&sim, false, RateOf::Stated(49.98));
        assert_eq!(r.hz, 50.0);
        assert!(r
            .note
            .unwrap()
            .contains("rounded to divide the physics rate 1000 Hz"));
        let r = flight_rate(&sim, false, RateOf::Assumed);
        assert_eq!(r.hz, 100.0);
        assert!(r.note.unwrap().contains("the paper's, assumed"));
        let r = flight_rate(&sim, true, RateOf::Stated(50.0));
        assert_eq!(r.hz, 100.0);
        let note = r.note.unwrap();
        assert!(note.starts_with("warning: --control-rate 100 Hz"), "{note}");
        assert!(note.contains("trained at 50 Hz"), "{note}");
        assert_eq!(flight_rate(&sim, true, RateOf::Stated(100.0)).note, None);
    }
}
