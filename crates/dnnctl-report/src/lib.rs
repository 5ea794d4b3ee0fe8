//! Metrics and report files for dnnctl: flight traces in, `reports/<name>/` out.
//!
//! This crate turns flights of several controllers over several trajectories into the
//! evidence of the paper (Sarabakha & Kayacan, ICRA 2019): the MAE table laid out like its
//! Table of MAE with mean ± std over repetitions and the paper's numbers beside ours,
//! improvements in % against named baselines (PID, DNN0), the error per time window,
//! maximum error, compute time per step, and SVG figures drawn with plotters.
//!
//! Main types:
//! - [`Trace`]: one flight (controller, trajectory, repetition, seed, times, reference and
//!   true positions, optional compute times and event counters). Plain serde data: this
//!   crate depends on no other dnnctl crate, whoever flies fills it.
//! - [`ReportSpec`]: name, title, settings, paper numbers, scoring start, windows,
//!   baselines.
//! - [`Report`]: every number, from [`Report::compute`]; [`Report::render`] gives the files
//!   in memory and [`Report::write`] writes them atomically (staging directory + rename),
//!   so a failure never leaves a half-written report.
//! - Helpers on plain slices: [`mae_m`], [`rmse_m`], [`max_error_m`], [`axis_mae_m`],
//!   [`improvement_pct`], [`Stats`].
//!
//! Why so: numbers are computed once, on full data, and only formatted by the Markdown,
//! JSON and SVG writers, so the three can never disagree; plots are decimated, metrics
//! never. Output is deterministic: fixed orderings, no clock read, so the same input gives
//! the same bytes (a timestamp belongs in the spec's settings if wanted).
//!
//! ```
//! use dnnctl_report::{mae_m, Report, ReportSpec, Trace};
//!
//! let t_s: Vec<f64> = (0..1000).map(|k| k as f64 * 0.01).collect();
//! let reference: Vec<[f64; 3]> = t_s.iter().map(|&t| [t.cos(), t.sin(), 1.0]).collect();
//! let actual: Vec<[f64; 3]> = reference.iter().map(|p| [p[0] + 0.1, p[1], p[2]]).collect();
//! assert!((mae_m(&reference, &actual).unwrap() - 0.1).abs() < 1e-12);
//!
//! let traces = vec![Trace::new("circle", "PID", 0, 42, t_s, reference, actual)];
//! let report = Report::compute(&ReportSpec::new("demo", "Demo"), &traces).unwrap();
//! assert!((report.group("circle", "PID").unwrap().mae_m.mean - 0.1).abs() < 1e-12);
//! let files = report.render().unwrap();
//! assert!(files.iter().any(|f| f.name == "report.md"));
//! ```

mod error;
mod markdown;
mod metrics;
mod plot_data;
mod plots;
mod report;
mod spec;
mod trace;
mod write;

use std::path::{Path, PathBuf};

pub use error::ReportError;
pub use metrics::{
    axis_mae_m, distance_m, error_metrics, euclidean_errors_m, improvement_pct, mae_m, max_error_m,
    nse, rmse_m, ComputeStats, ErrorMetrics, Stats,
};
pub use plot_data::slug;
pub use plots::{time_series_svg, Series, BOX_PLOT_FILE};
pub use report::{
    ControllerSummary, GroupMetrics, Improvement, Report, TraceMetrics, WindowResult, WindowStats,
    REPORT_FORMAT, SCORED,
};
pub use spec::{default_windows, paper_reference, PaperValue, ReportSpec, Window};
pub use trace::Trace;
pub use write::{ReportFile, REPORT_DIR};

impl Report {
    /// Renders every file of the report in memory, in a fixed order: `report.md`,
    /// `report.json`, then the SVG figures. Nothing touches the disk.
    pub fn render(&self) -> Result<Vec<ReportFile>, ReportError> {
        let mut json = serde_json::to_string_pretty(self).map_err(|e| ReportError::Json {
            message: e.to_string(),
        })?;
        json.push('\n');
        let mut files = vec![
            ReportFile {
                name: "report.md".to_string(),
                bytes: markdown::render(self).into_bytes(),
            },
            ReportFile {
                name: "report.json".to_string(),
                bytes: json.into_bytes(),
            },
        ];
        for (name, svg) in plots::render_all(self)? {
            files.push(ReportFile {
                name,
                bytes: svg.into_bytes(),
            });
        }
        Ok(files)
    }

    /// The conventional directory of this report under a reports root:
    /// `<reports_root>/<spec.name>`.
    pub fn dir_in(&self, reports_root: &Path) -> PathBuf {
        reports_root.join(&self.spec.name)
    }

    /// Renders the report and writes it as the directory `dir` (e.g. `reports/<name>`),
    /// atomically: everything is rendered first, written into a hidden staging directory
    /// beside `dir`, and renamed into place; on failure the previous contents of `dir`
    /// (or its absence) are left as they were. An existing `dir` is replaced whole, and
    /// only if it is empty or holds a report of this crate
    /// ([`ReportError::Output`] otherwise).
    pub fn write(&self, dir: &Path) -> Result<(), ReportError> {
        let staged = dnnctl_io::StagedDir::create(dir, REPORT_DIR)?;
        self.write_into(&staged)?;
        Ok(staged.commit()?)
    }

    /// Renders the report into a staging directory of [`REPORT_DIR`] kind, for a caller that
    /// adds files of its own (figures, flight logs) before committing the whole directory.
    pub fn write_into(&self, staged: &dnnctl_io::StagedDir) -> Result<(), ReportError> {
        write::write_files(staged, &self.render()?)
    }
}
