//! What the figures show, computed apart from the drawing in [`crate::plots`]: the series
//! picked and decimated for each trajectory, the axis ranges of each figure, and the
//! box-plot statistics (Tukey: quartiles by linear interpolation, whiskers to the furthest
//! repetition within 1.5 IQR of the box).

use crate::plots::Series;
use crate::report::Report;
use crate::spec::ReportSpec;
use crate::trace::Trace;

/// One controller's plotted flight on one trajectory, decimated.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Flight {
    pub controller: String,
    pub repetition: u32,
    pub t_s: Vec<f64>,
    pub pos_m: Vec<[f64; 3]>,
    pub err_t_s: Vec<f64>,
    pub err_m: Vec<f64>,
}

/// Everything plotted for one trajectory.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct TrajectoryPlot {
    pub trajectory: String,
    pub slug: String,
    pub ref_t_s: Vec<f64>,
    pub ref_m: Vec<[f64; 3]>,
    pub flights: Vec<Flight>,
}

/// The decimated series of all figures.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct PlotSet {
    pub trajectories: Vec<TrajectoryPlot>,
}

/// Indices `0, k, 2k, ..., n-1`: at most `max` of them, first and last included.
pub(crate) fn stride_indices(n: usize, max: usize) -> Vec<usize> {
    if n <= max || max < 2 {
        return (0..n).collect();
    }
    let step = (n - 1).div_ceil(max - 1);
    let mut idx: Vec<usize> = (0..n).step_by(step).collect();
    if idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    idx
}

/// Indices of the minimum and maximum of each of `max / 2` buckets, in time order, so a
/// decimated line keeps its peaks.
pub(crate) fn min_max_indices(values: &[f64], max: usize) -> Vec<usize> {
    let n = values.len();
    if n <= max || max < 4 {
        return (0..n).collect();
    }
    let buckets = max / 2;
    let mut idx = Vec::with_capacity(max);
    for b in 0..buckets {
        let lo = b * n / buckets;
        let hi = ((b + 1) * n / buckets).max(lo + 1);
        let (mut imin, mut imax) = (lo, lo);
        for i in lo..hi {
            if values[i] < values[imin] {
                imin = i;
            }
            if values[i] > values[imax] {
                imax = i;
            }
        }
        idx.push(imin.min(imax));
        if imin != imax {
            idx.push(imin.max(imax));
        }
    }
    idx
}

/// File-name-safe form of a name: lowercase ASCII letters and digits, one `-` for each run
/// of anything else (`trajectory` for a name with neither).
pub fn slug(name: &str) -> String {
    let mut s = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('-') {
            s.push('-');
        }
    }
    let s = s.trim_matches('-').to_string();
    if s.is_empty() {
        "trajectory".to_string()
    } else {
        s
    }
}

/// Picks and decimates the series to plot; `sorted` is ordered by trajectory, controller,
/// repetition, so the first trace of a pair is its lowest repetition.
pub(crate) fn collect(
    spec: &ReportSpec,
    trajectories: &[String],
    controllers: &[String],
    sorted: &[&Trace],
) -> PlotSet {
    let max = spec.max_plot_points;
    let mut used_slugs: Vec<String> = Vec::new();
    let mut out = Vec::new();
    for traj in trajectories {
        let Some(first) = sorted.iter().find(|t| &t.trajectory == traj) else {
            continue;
        };
        let mut s = slug(traj);
        let base = s.clone();
        let mut k = 2;
        while used_slugs.contains(&s) {
            s = format!("{base}-{k}");
            k += 1;
        }
        used_slugs.push(s.clone());
        let idx = stride_indices(first.t_s.len(), max);
        let mut plot = TrajectoryPlot {
            trajectory: traj.clone(),
            slug: s,
            ref_t_s: idx.iter().map(|&i| first.t_s[i]).collect(),
            ref_m: idx.iter().map(|&i| first.reference_m[i]).collect(),
            flights: Vec::new(),
        };
        for ctrl in controllers {
            let Some(t) = sorted
                .iter()
                .find(|t| &t.trajectory == traj && &t.controller == ctrl)
            else {
                continue;
            };
            let idx = stride_indices(t.t_s.len(), max);
            let err: Vec<f64> = t
                .reference_m
                .iter()
                .zip(&t.actual_m)
                .map(|(r, a)| crate::metrics::distance_m(r, a))
                .collect();
            let eidx = min_max_indices(&err, max);
            plot.flights.push(Flight {
                controller: ctrl.clone(),
                repetition: t.repetition,
                t_s: idx.iter().map(|&i| t.t_s[i]).collect(),
                pos_m: idx.iter().map(|&i| t.actual_m[i]).collect(),
                err_t_s: eidx.iter().map(|&i| t.t_s[i]).collect(),
                err_m: eidx.iter().map(|&i| err[i]).collect(),
            });
        }
        out.push(plot);
    }
    PlotSet { trajectories: out }
}

/// `[lo, hi]` widened by `frac` of its span on each side and to at least `min_half_span`
/// either side of its middle; always finite.
pub(crate) fn padded(lo: f64, hi: f64, frac: f64, min_half_span: f64) -> (f64, f64) {
    let (lo, hi) = if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo) * (1.0 + 2.0 * frac)).max(min_half_span);
    if (mid - half).is_finite() && (mid + half).is_finite() {
        (mid - half, mid + half)
    } else {
        // values near f64::MAX: an infinite range would hang plotters (see `time_range`)
        let cap = f64::MAX / 4.0;
        (lo.max(-cap), hi.min(cap).max(lo.max(-cap) + 1.0))
    }
}

/// The smallest and largest of `values`; `(inf, -inf)` when there are none.
pub(crate) fn min_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// A time axis `[t0, t1)` that plotters can lay out: finite, and `span_if_empty` long when
/// `t1 <= t0`. `min_max` of no values is `(inf, -inf)`, and plotters looks for tick marks on
/// an infinite range forever (`evaluate` hung at 100 % CPU when a figure's window held no
/// sample: a flight shorter than the window, or one that stopped early); so no data gives
/// `[0, 1)`.
pub(crate) fn time_range(t0: f64, t1: f64, span_if_empty: f64) -> (f64, f64) {
    if !(t0.is_finite() && t1.is_finite()) {
        return (0.0, 1.0);
    }
    (t0, if t1 > t0 { t1 } else { t0 + span_if_empty })
}

/// The axis ranges of the 3D path, `[x, y, z]`: equal half-spans in x and y so that a
/// circle looks round, the height at least +-0.5 m.
pub(crate) fn path3d_ranges(tp: &TrajectoryPlot) -> [(f64, f64); 3] {
    let all = || {
        tp.ref_m
            .iter()
            .chain(tp.flights.iter().flat_map(|f| f.pos_m.iter()))
    };
    let (x0, x1) = min_max(all().map(|p| p[0]));
    let (y0, y1) = min_max(all().map(|p| p[1]));
    let (z0, z1) = min_max(all().map(|p| p[2]));
    let half_xy = (0.5 * (x1 - x0)).max(0.5 * (y1 - y0)).max(0.25) * 1.1;
    [
        padded(x0, x1, 0.0, half_xy),
        padded(y0, y1, 0.0, half_xy),
        padded(z0, z1, 0.1, 0.5),
    ]
}

/// The time axis of the x/y/z figure: the reference's and the flights' times.
pub(crate) fn xyz_time_range(tp: &TrajectoryPlot) -> (f64, f64) {
    let (t0, t1) = min_max(
        tp.ref_t_s
            .iter()
            .chain(tp.flights.iter().flat_map(|f| f.t_s.iter()))
            .copied(),
    );
    time_range(t0, t1, 1e-9)
}

/// The value axis of panel `k` (0: x, 1: y, 2: z) of the x/y/z figure.
pub(crate) fn xyz_value_range(tp: &TrajectoryPlot, k: usize) -> (f64, f64) {
    let (v0, v1) = min_max(
        tp.ref_m
            .iter()
            .chain(tp.flights.iter().flat_map(|f| f.pos_m.iter()))
            .map(|p| p[k]),
    );
    padded(v0, v1, 0.05, 0.1)
}

/// The time axis and the top of the error axis (from 0) of the error figure.
pub(crate) fn error_ranges(tp: &TrajectoryPlot) -> ((f64, f64), f64) {
    let (t0, t1) = min_max(tp.flights.iter().flat_map(|f| f.err_t_s.iter()).copied());
    let (_, e1) = min_max(tp.flights.iter().flat_map(|f| f.err_m.iter()).copied());
    let e1 = if e1.is_finite() && e1 > 0.0 {
        e1 * 1.05
    } else {
        1.0
    };
    (time_range(t0, t1, 1.0), e1)
}

/// The time and value axes of a [`crate::time_series_svg`] figure.
pub(crate) fn series_ranges(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let (t0, t1) = min_max(series.iter().flat_map(|s| s.t_s.iter()).copied());
    let (v0, v1) = min_max(series.iter().flat_map(|s| s.values.iter()).copied());
    (time_range(t0, t1, 1.0), padded(v0, v1, 0.05, 1e-6))
}

/// The top of the box plot's MAE axis (from 0): above every repetition and paper value.
pub(crate) fn box_plot_top(report: &Report) -> f64 {
    let (_, hi) = min_max(
        report
            .traces
            .iter()
            .map(|t| t.scored.mae_m)
            .chain(report.spec.paper.iter().map(|p| p.mae_m)),
    );
    if hi.is_finite() && hi > 0.0 {
        hi * 1.1
    } else {
        1.0
    }
}

/// The MAE of every repetition of `controller` on `trajectory`, sorted.
pub(crate) fn sorted_maes(report: &Report, trajectory: &str, controller: &str) -> Vec<f64> {
    let mut v: Vec<f64> = report
        .traces
        .iter()
        .filter(|t| t.trajectory == trajectory && t.controller == controller)
        .map(|t| t.scored.mae_m)
        .collect();
    v.sort_by(f64::total_cmp);
    v
}

/// Linear-interpolation percentile of sorted values (`q` in 0..=1).
pub(crate) fn percentile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// One box of the box plot (Tukey).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BoxStats {
    /// The smallest value within 1.5 IQR below the first quartile.
    pub low_whisker: f64,
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    /// The largest value within 1.5 IQR above the third quartile.
    pub high_whisker: f64,
}

impl BoxStats {
    /// The box of `sorted`, which must be sorted and not empty.
    pub(crate) fn of_sorted(sorted: &[f64]) -> BoxStats {
        let (q1, median, q3) = (
            percentile(sorted, 0.25),
            percentile(sorted, 0.5),
            percentile(sorted, 0.75),
        );
        let iqr = q3 - q1;
        let low_whisker = sorted
            .iter()
            .copied()
            .find(|&y| y >= q1 - 1.5 * iqr)
            .unwrap_or(q1);
        let high_whisker = sorted
            .iter()
            .rev()
            .copied()
            .find(|&y| y <= q3 + 1.5 * iqr)
            .unwrap_or(q3);
        BoxStats {
            low_whisker,
            q1,
            median,
            q3,
            high_whisker,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stride_keeps_ends_and_bound() {
        for n in [0, 1, 5, 4000, 4001, 12_345, 100_000] {
            let idx = stride_indices(n, 4000);
            assert!(idx.len() <= 4000, "{n}: {}", idx.len());
            if n > 0 {
                assert_eq!((idx[0], *idx.last().unwrap()), (0, n - 1));
            }
            assert!(idx.windows(2).all(|w| w[0] < w[1]));
        }
    }

    #[test]
    fn min_max_keeps_peaks() {
        let mut v = vec![0.0; 10_000];
        v[7777] = 5.0;
        v[1234] = -1.0;
        let idx = min_max_indices(&v, 4000);
        assert!(idx.len() <= 4000);
        assert!(idx.contains(&7777) && idx.contains(&1234));
        assert!(idx.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn ranges_are_finite() {
        assert_eq!(
            time_range(f64::INFINITY, f64::NEG_INFINITY, 1.0),
            (0.0, 1.0)
        );
        assert_eq!(time_range(3.0, 3.0, 1.0), (3.0, 4.0));
        assert_eq!(time_range(3.0, 5.0, 1.0), (3.0, 5.0));
        let (lo, hi) = padded(-1e308, 1e308, 0.05, 1e-6);
        assert!(lo.is_finite() && hi.is_finite() && hi > lo);
        assert_eq!(padded(0.0, 1.0, 0.0, 0.1), (0.0, 1.0));
    }

    #[test]
    fn slugs() {
        assert_eq!(slug("Slow circle"), "slow-circle");
        assert_eq!(slug("  fast/circle (2 m/s) "), "fast-circle-2-m-s");
        assert_eq!(slug("***"), "trajectory");
    }

    #[test]
    fn percentiles_interpolate() {
        let v = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 1.0), 8.0);
        assert_eq!(percentile(&v, 0.5), 3.0);
        assert_eq!(percentile(&v, 0.25), 1.75);
        assert_eq!(percentile(&[5.0], 0.75), 5.0);
    }

    #[test]
    fn whiskers_end_at_data_within_the_fences() {
        // q1 = 2, q3 = 4, IQR 2: fences at -1 and 7; 20 is an outlier beyond them.
        let b = BoxStats::of_sorted(&[1.0, 2.0, 3.0, 4.0, 20.0]);
        assert_eq!(
            b,
            BoxStats {
                low_whisker: 1.0,
                q1: 2.0,
                median: 3.0,
                q3: 4.0,
                high_whisker: 4.0,
            }
        );
        // whiskers never reach below the data (an MAE is never negative)
        let b = BoxStats::of_sorted(&[0.5, 0.6]);
        assert!(b.low_whisker >= 0.5 && b.high_whisker <= 0.6);
    }

    #[test]
    fn empty_plots_get_finite_ranges() {
        let tp = TrajectoryPlot::default();
        for (lo, hi) in path3d_ranges(&tp)
            .into_iter()
            .chain([xyz_time_range(&tp), xyz_value_range(&tp, 2)])
        {
            assert!(lo.is_finite() && hi.is_finite() && hi > lo, "{lo} {hi}");
        }
        assert_eq!(error_ranges(&tp), ((0.0, 1.0), 1.0));
        assert_eq!(series_ranges(&[]).0, (0.0, 1.0));
    }

    #[test]
    fn the_3d_path_is_round_in_x_and_y() {
        let tp = TrajectoryPlot {
            ref_m: vec![[-2.0, -1.0, 1.0], [2.0, 1.0, 1.0]],
            ..TrajectoryPlot::default()
        };
        let [(x0, x1), (y0, y1), (z0, z1)] = path3d_ranges(&tp);
        assert_eq!(x1 - x0, y1 - y0);
        assert!(x0 < -2.0 && x1 > 2.0);
        assert!(z0 <= 0.5 && z1 >= 1.5);
    }
}
