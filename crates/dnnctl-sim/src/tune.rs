//! The PID "tuned to the limit", a reference row of the evaluation: a grid search over the
//! x/y gains (`ki = kp / 6`, the other axes as given), each pair scored by its mean MAE after
//! the hover over some flights; the best pair among those that finish every flight wins.
//! Only the simulator and the PID are involved, so it lives here; the caller runs the grid
//! in parallel ([`score`] is one pair).

use crate::pid::{AxisGains, Pid, PidGains};
use crate::sim::{mean_position_error_m, simulate, ConfigError, SimConfig, StopReason};
use crate::trajectory::Trajectory;

/// The (kp, kd) pairs searched. Log-spaced, wide enough that the optimum is inside the grid
/// both with the default vehicle and with mass +30 % in a 1 m/s wind (which was at kp 0.48,
/// the old edge).
pub fn grid() -> Vec<(f64, f64)> {
    let kps = [
        0.03, 0.045, 0.065, 0.09, 0.12, 0.17, 0.24, 0.34, 0.48, 0.68, 0.96,
    ];
    let kds = [0.25, 0.35, 0.5, 0.7, 0.85, 1.0, 1.2, 1.45, 1.75];
    let mut grid = Vec::new();
    for &kp in &kps {
        for &kd in &kds {
            grid.push((kp, kd));
        }
    }
    grid
}

/// `start` with its x and y gains set to `kp`, `ki = kp / 6`, `kd`.
pub fn with_xy(start: &PidGains, (kp, kd): (f64, f64)) -> PidGains {
    let mut gains = *start;
    let xy = AxisGains {
        kp,
        ki: kp / 6.0,
        kd,
        ..start.axes[0]
    };
    gains.axes[0] = xy;
    gains.axes[1] = xy;
    gains
}

/// The mean MAE after `hover_s` of `gains` over `flights`, or `None` when one does not finish.
pub fn score(
    config: &SimConfig,
    start: &PidGains,
    pair: (f64, f64),
    flights: &[&dyn Trajectory],
    hover_s: f64,
) -> Result<Option<f64>, ConfigError> {
    let gains = with_xy(start, pair);
    let mut total = 0.0;
    for tr in flights {
        let mut pid = Pid::new(gains, &config.vehicle, 1.0 / config.control_rate_hz);
        let f = simulate(config, *tr, &mut pid, &mut |_| {})?;
        match (f.stop, mean_position_error_m(&f, hover_s)) {
            (StopReason::Finished, Some(m)) => total += m,
            _ => return Ok(None),
        }
    }
    Ok(Some(total / flights.len() as f64))
}

/// The point of `grid` (gain pairs here, any settings elsewhere) with the lowest score (the
/// first of equals), `None` when none finished.
pub fn best<T: Copy>(grid: &[T], scores: &[Option<f64>]) -> Option<T> {
    grid.iter()
        .zip(scores)
        .filter_map(|(g, s)| s.map(|s| (g, s)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(g, _)| *g)
}
