//! Which simulation settings can be flown: every setting of [`SimConfig`] checked against its
//! range before a flight, the error naming the setting, the value given and what it must be.

use std::fmt;

use crate::sim::*;

/// A setting of [`SimConfig`] that cannot be flown: which (its path in the struct, e.g.
/// `duration_s` or `disturbances.wind_mean_m_s`), the value given, and what it must be.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub setting: &'static str,
    pub value: String,
    /// The valid range (and why), completing "must ...".
    pub requirement: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "invalid simulation settings: {} {}: must {}",
            self.setting, self.value, self.requirement
        )
    }
}

impl std::error::Error for ConfigError {}

/// `Ok` when `ok`, else the error for `setting` = `value`.
fn require(
    ok: bool,
    setting: &'static str,
    value: impl fmt::Debug,
    requirement: impl Into<String>,
) -> Result<(), ConfigError> {
    if ok {
        return Ok(());
    }
    Err(ConfigError {
        setting,
        value: format!("{value:?}"),
        requirement: requirement.into(),
    })
}

/// Whether `v` is finite and in `[lo, hi]`.
fn within(v: f64, lo: f64, hi: f64) -> bool {
    v.is_finite() && (lo..=hi).contains(&v)
}

/// Whether `v` is finite and in `(0, hi]`.
fn positive_within(v: f64, hi: f64) -> bool {
    within(v, 0.0, hi) && v > 0.0
}

impl SimConfig {
    pub(crate) fn steps_per_control(&self) -> usize {
        (self.physics_rate_hz / self.control_rate_hz).round() as usize
    }

    /// Checks every setting; the error names the setting, the value and the valid range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_rates()?;
        self.validate_sensing()?;
        self.validate_flight()?;
        self.validate_vehicle()?;
        self.validate_disturbances()
    }

    /// The physics, control and motion-capture rates.
    fn validate_rates(&self) -> Result<(), ConfigError> {
        require(
            positive_within(self.physics_rate_hz, MAX_PHYSICS_RATE_HZ),
            "physics_rate_hz",
            self.physics_rate_hz,
            format!("be in (0, {MAX_PHYSICS_RATE_HZ}] Hz"),
        )?;
        require(
            positive_within(self.control_rate_hz, MAX_SAMPLE_RATE_HZ),
            "control_rate_hz",
            self.control_rate_hz,
            format!("be in (0, {MAX_SAMPLE_RATE_HZ}] Hz"),
        )?;
        let ratio = self.physics_rate_hz / self.control_rate_hz;
        require(
            ratio >= 1.0 && (ratio - ratio.round()).abs() < 1e-9,
            "control_rate_hz",
            self.control_rate_hz,
            format!("divide the physics rate {} Hz", self.physics_rate_hz),
        )?;
        let mocap_max = self.physics_rate_hz.min(MAX_SAMPLE_RATE_HZ);
        require(
            positive_within(self.sensing.mocap_rate_hz, mocap_max),
            "sensing.mocap_rate_hz",
            self.sensing.mocap_rate_hz,
            format!(
                "be in (0, {mocap_max}] Hz (at most the physics rate and {MAX_SAMPLE_RATE_HZ} Hz)"
            ),
        )
    }

    /// The motion capture's noise and the velocity estimator's window.
    fn validate_sensing(&self) -> Result<(), ConfigError> {
        let sensing = &self.sensing;
        require(
            within(sensing.position_noise_std_m, 0.0, 1.0),
            "sensing.position_noise_std_m",
            sensing.position_noise_std_m,
            "be in [0, 1] m",
        )?;
        require(
            within(sensing.attitude_noise_std_rad, 0.0, 1.0),
            "sensing.attitude_noise_std_rad",
            sensing.attitude_noise_std_rad,
            "be in [0, 1] rad",
        )?;
        require(
            (1..=1000).contains(&sensing.velocity_window),
            "sensing.velocity_window",
            sensing.velocity_window,
            "be 1 to 1000 samples",
        )
    }

    /// The latency, duration, yaw hold and flight box.
    fn validate_flight(&self) -> Result<(), ConfigError> {
        require(
            within(self.latency_s, 0.0, 2.0),
            "latency_s",
            self.latency_s,
            "be in [0, 2] s",
        )?;
        require(
            positive_within(self.duration_s, MAX_DURATION_S),
            "duration_s",
            self.duration_s,
            format!(
                "be in (0, {MAX_DURATION_S}] s (a flight is held in memory; 30 min is longer \
                 than the vehicle's battery lasts)"
            ),
        )?;
        // At least one control period: a shorter flight has no step to score, and was
        // refused only after simulating (issue 20: `--duration 1e-320`).
        let period_s = 1.0 / self.control_rate_hz;
        require(
            self.duration_s >= period_s,
            "duration_s",
            self.duration_s,
            format!("be at least one control period, {period_s} s (a shorter flight has no step)"),
        )?;
        require(
            within(self.yaw_gain_1_s, 0.0, 100.0),
            "yaw_gain_1_s",
            self.yaw_gain_1_s,
            "be in [0, 100] 1/s",
        )?;
        require(
            self.flight_box_m.iter().all(|&b| positive_within(b, 1e4)),
            "flight_box_m",
            self.flight_box_m,
            "be three sizes in (0, 10000] m",
        )
    }

    /// The vehicle's tilt limit, mass, thrust and gravity.
    fn validate_vehicle(&self) -> Result<(), ConfigError> {
        let v = &self.vehicle;
        require(
            positive_within(v.max_tilt_rad, 60f64.to_radians()),
            "vehicle.max_tilt_rad",
            v.max_tilt_rad,
            "be in (0, 60 degrees] (the inner loop holds altitude with the thrust's vertical part)",
        )?;
        require(
            positive_within(v.mass_kg, 1e3)
                && positive_within(v.max_thrust_n, 1e5)
                && positive_within(v.gravity_m_s2, 100.0),
            "vehicle",
            (v.mass_kg, v.max_thrust_n, v.gravity_m_s2),
            "have a positive mass (kg), maximum thrust (N) and gravity (m/s^2)",
        )
    }

    /// Drag, wind, gusts, the mass factor and the payload.
    fn validate_disturbances(&self) -> Result<(), ConfigError> {
        let d = &self.disturbances;
        require(
            within(d.drag_n_s_per_m, 0.0, 10.0),
            "disturbances.drag_n_s_per_m",
            d.drag_n_s_per_m,
            "be in [0, 10] N s/m",
        )?;
        require(
            d.wind_mean_m_s.iter().all(|&w| within(w, -30.0, 30.0)),
            "disturbances.wind_mean_m_s",
            d.wind_mean_m_s,
            "have each component in [-30, 30] m/s",
        )?;
        require(
            within(d.gust_std_m_s, 0.0, 10.0),
            "disturbances.gust_std_m_s",
            d.gust_std_m_s,
            "be in [0, 10] m/s",
        )?;
        require(
            positive_within(d.gust_time_constant_s, 1e3),
            "disturbances.gust_time_constant_s",
            d.gust_time_constant_s,
            "be in (0, 1000] s",
        )?;
        require(
            positive_within(d.mass_factor, 1.9),
            "disturbances.mass_factor",
            d.mass_factor,
            "be in (0, 1.9] (thrust-to-weight 2)",
        )?;
        if let Some((t, m)) = d.payload {
            require(
                within(t, 0.0, MAX_DURATION_S) && within(m, 0.0, 10.0),
                "disturbances.payload",
                (t, m),
                format!("be a time in [0, {MAX_DURATION_S}] s and a mass in [0, 10] kg"),
            )?;
        }
        if let Some(drop_s) = d.payload_drop_s {
            let picked_up_s = d.payload.map(|(t, _)| t);
            require(
                picked_up_s.is_some_and(|t| drop_s > t && drop_s <= MAX_DURATION_S),
                "disturbances.payload_drop_s",
                drop_s,
                format!(
                    "be after the payload's pick-up time and at most {MAX_DURATION_S} s (a \
                     payload must be picked up before it is dropped)"
                ),
            )?;
        }
        Ok(())
    }
}
