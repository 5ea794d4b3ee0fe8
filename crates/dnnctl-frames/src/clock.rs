//! Sampling clocks: the median period of a series, and where it has a gap.

/// Median of the positive differences of non-decreasing times `t_s`; `None` if there are
/// none (fewer than two distinct times).
pub fn median_period(t_s: &[f64]) -> Option<f64> {
    let mut d: Vec<f64> = t_s
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if d.is_empty() {
        return None;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    Some(*m)
}

/// The median rate (Hz, 0 without a period) and the first and last time (s, zeros when
/// empty) of a series.
pub fn rate_and_span(t_s: &[f64]) -> (f64, [f64; 2]) {
    let rate = median_period(t_s).map(|p| 1.0 / p).unwrap_or(0.0);
    let span = match (t_s.first(), t_s.last()) {
        (Some(a), Some(b)) => [*a, *b],
        _ => [0.0, 0.0],
    };
    (rate, span)
}

/// The one rule for a gap: two consecutive samples `dt_s` apart are a gap when that is more
/// than `gap_periods` median periods `period_s`.
pub fn is_gap(dt_s: f64, period_s: f64, gap_periods: f64) -> bool {
    dt_s > gap_periods * period_s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_period_ignores_repeats_and_is_none_without_a_difference() {
        assert_eq!(median_period(&[0.0, 0.0, 0.1, 0.2, 0.2, 0.3]), Some(0.1));
        assert_eq!(median_period(&[1.0, 1.0]), None);
        assert_eq!(median_period(&[]), None);
    }

    #[test]
    fn rate_and_span_of_a_series() {
        let (rate, span) = rate_and_span(&[1.0, 1.5, 2.0]);
        assert!((rate - 2.0).abs() < 1e-12);
        assert_eq!(span, [1.0, 2.0]);
        assert_eq!(rate_and_span(&[]), (0.0, [0.0, 0.0]));
    }

    #[test]
    fn a_gap_is_strictly_more_than_the_limit() {
        assert!(!is_gap(0.03, 0.01, 4.0));
        assert!(is_gap(0.05, 0.01, 4.0));
    }
}
