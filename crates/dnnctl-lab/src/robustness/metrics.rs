//! What the robustness study keeps of one flight: its mean position error per minute after
//! the hover, for each change of the vehicle the time the error takes to return within 1.25x
//! of its level before the change, and (for the figure) the error per second.

use dnnctl_sim::math::{norm, sub};
use dnnctl_sim::sim::Flight;
use serde::Serialize;

/// Error level after a change counts as returned within this factor of the level before.
pub const RETURN_FACTOR: f64 = 1.25;
/// The level before a change: the mean error over this long before it, s.
pub const BEFORE_S: f64 = 30.0;
/// After a change, the mean error over windows this long, s (a lap of the slow circle is
/// 6.3 s, a side of the square 2 s), stepped by [`WINDOW_STEP_S`]; the first one within
/// [`RETURN_FACTOR`] of the level before gives the time to return (its start).
pub const WINDOW_S: f64 = 5.0;
pub const WINDOW_STEP_S: f64 = 0.5;

/// The metrics of one flight, times after the hover.
#[derive(Debug, Clone, Serialize)]
pub struct FlightMetrics {
    /// Mean position error per whole minute after the hover, m.
    pub minute_mae_m: Vec<f64>,
    /// Per change of the vehicle: seconds until the error returned within 1.25x of its level
    /// before (`None`: not before the next change or the end).
    pub return_s: Vec<Option<f64>>,
    /// Mean position error per second after the hover, m (only when asked for).
    #[serde(skip)]
    pub per_second_m: Vec<f64>,
}

/// The error of each control step after the hover: (time after the hover, error).
fn errors(flight: &Flight, hover_s: f64) -> Vec<(f64, f64)> {
    flight
        .steps
        .iter()
        .filter(|s| s.t_s >= hover_s)
        .map(|s| {
            (
                s.t_s - hover_s,
                norm(sub(s.reference.position_m, s.truth.position_m)),
            )
        })
        .collect()
}

/// The mean of the errors in `[from_s, to_s)`, `None` when there are none.
fn mean_in(errors: &[(f64, f64)], from_s: f64, to_s: f64) -> Option<f64> {
    let (sum, n) = errors
        .iter()
        .filter(|(t, _)| *t >= from_s && *t < to_s)
        .fold((0.0, 0usize), |(s, n), (_, e)| (s + e, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// Seconds from `change_s` until a window's mean error is within [`RETURN_FACTOR`] of the
/// level before it, searched until `until_s` (the next change or the end).
fn return_time_s(errors: &[(f64, f64)], change_s: f64, until_s: f64) -> Option<f64> {
    let before = mean_in(errors, change_s - BEFORE_S, change_s)?;
    let mut k = 0u32;
    loop {
        let start = change_s + f64::from(k) * WINDOW_STEP_S;
        if start + WINDOW_S > until_s {
            return None;
        }
        if mean_in(errors, start, start + WINDOW_S)? <= RETURN_FACTOR * before {
            return Some(start - change_s);
        }
        k += 1;
    }
}

/// The metrics of `flight` scored after `hover_s` for `scored_s`, with the vehicle changing
/// at `changes_s` (after the hover); `per_second`: also the error per second.
pub fn measure(
    flight: &Flight,
    hover_s: f64,
    scored_s: f64,
    changes_s: &[f64],
    per_second: bool,
) -> FlightMetrics {
    let e = errors(flight, hover_s);
    let minutes = (scored_s / 60.0).floor() as u32;
    let minute_mae_m = (0..minutes)
        .filter_map(|m| mean_in(&e, 60.0 * f64::from(m), 60.0 * f64::from(m + 1)))
        .collect();
    let return_s = changes_s
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let until = changes_s.get(i + 1).copied().unwrap_or(scored_s);
            return_time_s(&e, c, until)
        })
        .collect();
    let per_second_m = if per_second {
        (0..scored_s.floor() as u32)
            .filter_map(|s| mean_in(&e, f64::from(s), f64::from(s + 1)))
            .collect()
    } else {
        Vec::new()
    };
    FlightMetrics {
        minute_mae_m,
        return_s,
        per_second_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Errors of 0.1 m, 0.5 m from 60 s, falling back to 0.1 m from 70 s.
    fn stepped() -> Vec<(f64, f64)> {
        (0..12_000)
            .map(|i| {
                let t = f64::from(i) * 0.01;
                let e = if (60.0..70.0).contains(&t) { 0.5 } else { 0.1 };
                (t, e)
            })
            .collect()
    }

    #[test]
    fn the_return_time_is_the_first_window_back_within_the_factor() {
        let e = stepped();
        assert!((mean_in(&e, 0.0, 60.0).unwrap() - 0.1).abs() < 1e-12);
        // The first 5 s window starting at or after 70 s - a little: windows from 66 s hold
        // 4 s of 0.5 m; the first within 0.125 m starts where at most 1/16 of it is 0.5 m.
        let r = return_time_s(&e, 60.0, 120.0).unwrap();
        assert!((9.5..=10.0).contains(&r), "{r}");
        // Never back before the end: None.
        assert_eq!(return_time_s(&e, 60.0, 70.0), None);
        // No rise: back at once.
        assert_eq!(return_time_s(&e, 30.0, 60.0), Some(0.0));
    }
}
