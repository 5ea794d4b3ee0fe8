//! The gates a fitted value passes before it is written as identified: the fit explains the
//! data (R^2 at least the fit's threshold), the data excites what is fitted (the command or
//! velocity varies at least the threshold), the value is inside the range scanned (not at a
//! bound, where the true value may lie beyond it) and it is physically plausible. A value
//! that fails a gate stays at the base vehicle's, with the gate's reason; the thresholds are
//! here, in one place, so that the docs and the reports can state them.
//!
//! The thresholds were set between the simulator's own flights (a 60 s eight and a 60 s
//! circle at 1 m/s, as `tests/identify.rs` flies them) and a 60 s hover of the same vehicle,
//! measured on 2026-12-20 (the values beside each threshold).

/// Least R^2 of each attitude axis's least-squares fit (the latency and both loops): a hover
/// gives 0.27-0.29, the simulator's flights 0.80-0.97.
pub const ATTITUDE_MIN_R2: f64 = 0.5;
/// Least standard deviation of each tilt command, rad (1.4 degrees): a hover's PID answering
/// 1 mm of position noise commands 0.013 rad, the simulator's 1 m figure eights and circles
/// at 1 m/s 0.085-0.36 rad.
pub const ATTITUDE_MIN_COMMAND_STD_RAD: f64 = 0.025;
/// Least R^2 of the vertical loop's fit (its gain and the mass factor). The fit is of the
/// velocity change over 0.1 s windows, velocities from differenced positions: a perfect
/// simulated vehicle at 1 mm of noise gives 0.15-0.16 (and the right mass factor), a log
/// without vertical excitation 0.002.
pub const VERTICAL_MIN_R2: f64 = 0.05;
/// Least standard deviation of the vertical-velocity command, m/s: a hover commands 0.008,
/// the simulator's flights 0.38-0.49.
pub const VERTICAL_MIN_COMMAND_STD_M_S: f64 = 0.05;
/// Least standard deviation of a thrust command over its mean (a thrust-commanded vehicle's
/// vertical excitation): 1 %, the share the vertical-velocity threshold (0.05 m/s of a loop
/// of gain 4 1/s: 0.2 m/s^2, 2 % of g) halves. Not yet measured on hover logs.
pub const THRUST_MIN_COMMAND_STD_FRACTION: f64 = 0.01;
/// Least R^2 of the horizontal fit (the drag): the simulator's flights give 0.52-0.55.
pub const DRAG_MIN_R2: f64 = 0.2;
/// Least standard deviation of the horizontal velocity, m/s: a hover moves 0.07 (noise),
/// the simulator's flights 0.72-1.75.
pub const DRAG_MIN_VELOCITY_STD_M_S: f64 = 0.2;
/// Least R^2 of a PID axis's fit of the command: a PID's own log gives 0.98-1.0.
pub const PID_MIN_R2: f64 = 0.5;

/// Plausible attitude damping ratios.
pub const DAMPING_RANGE: [f64; 2] = [0.3, 2.0];
/// Plausible mass factors (true mass over the mass the inner loop assumes).
pub const MASS_FACTOR_RANGE: [f64; 2] = [0.5, 2.0];
/// Plausible vertical-velocity loop gains, 1/s (the loop's bandwidth): the simulator's
/// vehicle has 4.0 (fitted 4.3); a hover's fit gives 56, an eight at 3 cm of position noise 61.
pub const VERTICAL_GAIN_RANGE_1_S: [f64; 2] = [0.5, 20.0];
/// Plausible tilt gains of the horizontal fit (1: the tilt explains the acceleration).
pub const TILT_GAIN_RANGE: [f64; 2] = [0.5, 2.0];

/// `what`'s R^2 is at least `min`.
pub fn fits(what: &str, r2: f64, min: f64) -> Result<(), String> {
    if r2 >= min {
        Ok(())
    } else {
        Err(format!(
            "the {what} fit explains too little of the data: R^2 {r2:.4}, at least {min} needed"
        ))
    }
}

/// `what` varies by at least `min` (standard deviation, in `unit`).
pub fn excited(what: &str, std: f64, min: f64, unit: &str) -> Result<(), String> {
    if std >= min {
        Ok(())
    } else {
        Err(format!(
            "too little excitation: {what} varies by {std:.4} {unit} (standard deviation), \
             at least {min} {unit} needed"
        ))
    }
}

/// `value` lies within `range` (the physically plausible values of `what`).
pub fn plausible(what: &str, value: f64, range: [f64; 2]) -> Result<(), String> {
    if (range[0]..=range[1]).contains(&value) {
        Ok(())
    } else {
        Err(format!(
            "not physically plausible: the fit gives {what} {value:.4}, expected {} to {}",
            range[0], range[1]
        ))
    }
}

/// `value` is positive (`what` in `unit`).
pub fn positive(what: &str, value: f64, unit: &str) -> Result<(), String> {
    if value > 0.0 {
        Ok(())
    } else {
        Err(format!(
            "not physically plausible: the fit gives {what} {value:.4} {unit}, expected a positive value"
        ))
    }
}

/// `value` lies inside the scanned `range` by more than `margin`: a value at a bound says
/// only that the best value is there or beyond.
pub fn inside_scan(what: &str, value: f64, range: [f64; 2], margin: f64) -> Result<(), String> {
    if value - range[0] > margin && range[1] - value > margin {
        Ok(())
    } else {
        Err(format!(
            "at a bound of the scan: the fit gives {what} {value:.4}, scanned {} to {} \
             (the best value may lie at or beyond the bound)",
            range[0], range[1]
        ))
    }
}

/// The first failed gate's reason, if any.
pub fn first(gates: impl IntoIterator<Item = Result<(), String>>) -> Result<(), String> {
    gates.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_gate_passes_inside_and_fails_outside_with_the_reason() {
        assert!(fits("pitch", 0.9, ATTITUDE_MIN_R2).is_ok());
        let e = fits("pitch", 0.26, ATTITUDE_MIN_R2).unwrap_err();
        assert!(e.contains("R^2 0.2600") && e.contains("0.5"), "{e}");
        assert!(excited("the pitch command", 0.05, 0.005, "rad").is_ok());
        let e = excited("the pitch command", 0.00005, 0.005, "rad").unwrap_err();
        assert!(e.contains("too little excitation"), "{e}");
        assert!(plausible("damping", 0.8, DAMPING_RANGE).is_ok());
        assert!(plausible("damping", 0.2, DAMPING_RANGE).is_err());
        assert!(plausible("damping", 2.5, DAMPING_RANGE).is_err());
        assert!(positive("drag", 0.1, "N s/m").is_ok());
        let e = positive("drag", -0.184, "N s/m").unwrap_err();
        assert!(e.contains("-0.1840"), "{e}");
        assert!(positive("drag", 0.0, "N s/m").is_err());
    }

    #[test]
    fn a_value_at_a_bound_of_its_scan_is_refused() {
        let r = [0.0, 0.3];
        assert!(inside_scan("latency", 0.05, r, 0.005).is_ok());
        for v in [0.0, 0.001, 0.3, 0.299] {
            let e = inside_scan("latency", v, r, 0.005).unwrap_err();
            assert!(e.contains("at a bound of the scan"), "{v}: {e}");
        }
    }

    #[test]
    fn first_gives_the_first_failure() {
        assert_eq!(first([Ok(()), Ok(())]), Ok(()));
        assert_eq!(
            first([Ok(()), Err("a".into()), Err("b".into())]),
            Err("a".to_string())
        );
    }
}
