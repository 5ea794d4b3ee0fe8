//! The plausibility check a model file gets on load, beside the shape checks of
//! [`crate::model`] and the parameter check of [`crate::param_check`]: every number a
//! controller acts on (the command limit, the training ranges the learner clamps to, the
//! scaling layers, the fuzzy scales) finite, ordered and inside the range that `dnnctl
//! pretrain` itself can write, and at most one entry per axis `x`, `y`, `z`.
//!
//! Why: issue 20 found model files that loaded and then panicked in flight (`e_range` of
//! `[1, -1]`: "min > max" in a clamp, through the C ABI too) or flew meaningless commands (a
//! command limit of 1e300, an output scaling of 1e308, a fourth axis). One error names the
//! file, the axis, the field and the range, so a hand-edited or corrupted file is refused
//! before anything flies.

use std::path::Path;

use crate::error::NnError;
use crate::model::AxisModel;
use crate::scaling::Scaling;

/// The axes a model file may hold, each at most once.
pub const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];
/// Largest pitch or roll command limit, rad (60 degrees: `pretrain --tilt-limit-deg` and a
/// vehicle file's `max_tilt_rad` end there).
pub const MAX_TILT_LIMIT_RAD: f64 = crate::train::MAX_TILT_LIMIT_DEG * std::f64::consts::PI / 180.0;
/// Largest vertical-velocity command limit, m/s (a vehicle file's `max_vertical_speed_m_s`).
pub const MAX_VZ_LIMIT_M_S: f64 = 100.0;
/// Largest magnitude of a training range or scaling statistic: errors in m, rates in m/s,
/// commands in rad or m/s. A flight that strays a kilometre is not training data.
pub const MAX_RANGE_MAGNITUDE: f64 = 1e3;
/// Largest fuzzy scale, m or m/s (`pretrain --fuzzy-e-scale`, `--fuzzy-edot-scale`).
pub const MAX_FUZZY_SCALE: f64 = 100.0;

/// An error naming the file, the axis, the field, the value and the range it must be in.
fn implausible(path: &Path, axis: &str, field: String, value: String, range: &str) -> NnError {
    NnError::Implausible {
        path: path.to_path_buf(),
        axis: axis.to_string(),
        field,
        value,
        range: range.to_string(),
    }
}

/// A number for a message: at most 6 significant digits (the one rule, [`dnnctl_io::short`]).
pub use dnnctl_io::short;

/// Checks that the axis names are `x`, `y`, `z`, each at most once, and at most three.
pub fn check_axis_names(names: &[&str], path: &Path) -> Result<(), NnError> {
    for (i, name) in names.iter().enumerate() {
        if !AXIS_NAMES.contains(name) {
            return Err(implausible(
                path,
                name,
                format!("axes[{i}].axis"),
                format!("{name:?}"),
                "one of \"x\", \"y\", \"z\"",
            ));
        }
        if names[..i].contains(name) {
            return Err(implausible(
                path,
                name,
                format!("axes[{i}].axis"),
                format!("{name:?}"),
                "each axis at most once (a second entry for this axis)",
            ));
        }
    }
    Ok(())
}

/// A stated control rate finite, positive and at most [`crate::rate::MAX_CONTROL_RATE_HZ`].
pub fn check_control_rate(rate_hz: Option<f64>, path: &Path) -> Result<(), NnError> {
    let Some(hz) = rate_hz else {
        return Ok(());
    };
    if hz.is_finite() && hz > 0.0 && hz <= crate::rate::MAX_CONTROL_RATE_HZ {
        return Ok(());
    }
    Err(NnError::Shape {
        path: path.to_path_buf(),
        message: format!(
            "control_rate_hz is {}, expected a rate in (0, {}] Hz",
            short(hz),
            crate::rate::MAX_CONTROL_RATE_HZ
        ),
    })
}

/// `[lo, hi]` finite, within [`MAX_RANGE_MAGNITUDE`], and `lo < hi` (or `lo <= hi` when
/// `strict` is false).
fn check_range(
    path: &Path,
    axis: &str,
    field: &str,
    [lo, hi]: [f64; 2],
    strict: bool,
) -> Result<(), NnError> {
    let bounded = |v: f64| v.is_finite() && v.abs() <= MAX_RANGE_MAGNITUDE;
    let ordered = if strict { lo < hi } else { lo <= hi };
    if bounded(lo) && bounded(hi) && ordered {
        return Ok(());
    }
    let range = if strict {
        "[min, max] with min < max, each within ±1000"
    } else {
        "[min, max] with min <= max, each within ±1000"
    };
    Err(implausible(
        path,
        axis,
        format!("control.{field}"),
        format!("[{}, {}]", short(lo), short(hi)),
        range,
    ))
}

/// A scaling layer's statistics: each within [`MAX_RANGE_MAGNITUDE`]; for the output
/// (`strict`), a spread (maximum above minimum, or a deviation above 0): a net whose output
/// is unscaled from a point would give one command whatever the error.
fn check_scaling(
    path: &Path,
    axis: &str,
    field: &str,
    s: &Scaling,
    strict: bool,
) -> Result<(), NnError> {
    let bounded = |v: f64| v.is_finite() && v.abs() <= MAX_RANGE_MAGNITUDE;
    let (a_name, b_name, pairs): (&str, &str, Vec<(f64, f64)>) = match s {
        Scaling::MinimumMaximum { minimum, maximum } => (
            "minimum",
            "maximum",
            minimum
                .iter()
                .copied()
                .zip(maximum.iter().copied())
                .collect(),
        ),
        Scaling::MeanStandardDeviation {
            mean,
            standard_deviation,
        } => (
            "mean",
            "standard_deviation",
            mean.iter()
                .copied()
                .zip(standard_deviation.iter().copied())
                .collect(),
        ),
    };
    let min_max = matches!(s, Scaling::MinimumMaximum { .. });
    for (i, (a, b)) in pairs.into_iter().enumerate() {
        let spread_ok = match (min_max, strict) {
            (true, true) => b > a,
            (true, false) => b >= a,
            (false, true) => b > 0.0,
            (false, false) => b >= 0.0,
        };
        if bounded(a) && bounded(b) && spread_ok {
            continue;
        }
        let range = match (min_max, strict) {
            (true, true) => "minimum < maximum, each within ±1000",
            (true, false) => "minimum <= maximum, each within ±1000",
            (false, true) => "mean within ±1000, standard_deviation in (0, 1000]",
            (false, false) => "mean within ±1000, standard_deviation in [0, 1000]",
        };
        return Err(implausible(
            path,
            axis,
            format!("{field}.{a_name}[{i}], {field}.{b_name}[{i}]"),
            format!("{}, {}", short(a), short(b)),
            range,
        ));
    }
    Ok(())
}

impl AxisModel {
    /// The first number a controller acts on that is outside the range `pretrain` writes,
    /// as an error naming the file, axis, field and range. Shapes are checked before.
    pub fn check_plausible(&self, path: &Path) -> Result<(), NnError> {
        let axis = self.axis.as_str();
        let c = &self.control;
        let (max_limit, limit_range) = if axis == "z" {
            (MAX_VZ_LIMIT_M_S, "(0, 100] m/s")
        } else {
            (MAX_TILT_LIMIT_RAD, "(0, 1.0472] rad (60 degrees)")
        };
        if !(c.command_limit > 0.0 && c.command_limit <= max_limit) {
            return Err(implausible(
                path,
                axis,
                "control.command_limit".into(),
                short(c.command_limit),
                limit_range,
            ));
        }
        check_range(path, axis, "e_range", c.e_range, true)?;
        check_range(path, axis, "edot_range", c.edot_range, true)?;
        check_range(path, axis, "u_range", c.u_range, false)?;
        for (field, v) in [
            ("fuzzy_e_scale", c.fuzzy_e_scale),
            ("fuzzy_edot_scale", c.fuzzy_edot_scale),
        ] {
            if !(v > 0.0 && v <= MAX_FUZZY_SCALE) {
                return Err(implausible(
                    path,
                    axis,
                    format!("control.{field}"),
                    short(v),
                    "(0, 100]",
                ));
            }
        }
        check_scaling(path, axis, "input_scaling", &self.input_scaling, false)?;
        check_scaling(path, axis, "output_scaling", &self.output_scaling, true)
    }
}
