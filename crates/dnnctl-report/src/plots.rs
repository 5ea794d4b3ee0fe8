//! The SVG figures, drawn with plotters' SVG backend into strings.
//!
//! Per trajectory: the 3D path (reference and each controller), x/y/z against time
//! (three panels), the Euclidean error against time; and one box plot of the MAE across
//! repetitions per trajectory and controller on a segmented axis. The plotted flight of a
//! controller is its lowest-numbered repetition.
//!
//! Why it is done this way:
//! - Legends are drawn in a strip right of the chart, never over the data.
//! - Lines are decimated to at most `max_plot_points` points (stride for positions,
//!   min/max per bucket for the error, so its peaks survive); metrics use full data.
//! - The boxes are drawn by hand (Tukey: whiskers to the furthest repetition within
//!   1.5 IQR) because plotters' `Boxplot` puts its whiskers at the 1.5 IQR fences even
//!   where there is no data (below zero for an MAE); every repetition is shown as a dot.
//! - What is drawn (the decimated series, the axis ranges, the box-plot statistics) is
//!   computed in [`crate::plot_data`]; this module only draws it.
//! - No fonts are needed to draw: SVG text is laid out by the viewer, so sizes here are
//!   estimates and the strips leave room to spare.

use std::error::Error;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::ReportError;
use crate::plot_data::{self, BoxStats, TrajectoryPlot};
use crate::report::Report;

type DrawResult = Result<(), Box<dyn Error>>;
type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// Ten well-separated colours (Tableau 10); controller `i` gets colour `i % 10`.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Colour of the vertical line at the scoring start.
const SCORING_GRAY: RGBColor = RGBColor(170, 170, 170);

/// Colour of the per-repetition dots of the box plot.
const DOT_COLOR: RGBColor = RGBColor(60, 60, 60);

const FONT: &str = "sans-serif";
const TITLE_PX: u32 = 22;
const LABEL_PX: u32 = 13;
const DESC_PX: u32 = 15;

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// File name of the box plot.
pub const BOX_PLOT_FILE: &str = "mae-box.svg";

/// The figure files of a trajectory: 3D path, x/y/z, error.
pub(crate) fn trajectory_files(slug: &str) -> [String; 3] {
    [
        format!("path3d-{slug}.svg"),
        format!("xyz-{slug}.svg"),
        format!("error-{slug}.svg"),
    ]
}

/// Renders every figure: `(file name, SVG text)`, in a fixed order.
pub(crate) fn render_all(report: &Report) -> Result<Vec<(String, String)>, ReportError> {
    let mut out = Vec::new();
    let scoring_start_s = report.spec.scoring_start_s;
    for tp in &report.plots.trajectories {
        let colors = |c: &str| color(report.controllers.iter().position(|x| x == c).unwrap_or(0));
        let [f3d, fxyz, ferr] = trajectory_files(&tp.slug);
        out.push((
            f3d.clone(),
            svg(&f3d, (900, 720), |a| path3d(a, tp, &colors))?,
        ));
        out.push((
            fxyz.clone(),
            svg(&fxyz, (1100, 900), |a| xyz(a, tp, &colors, scoring_start_s))?,
        ));
        out.push((
            ferr.clone(),
            svg(&ferr, (1100, 520), |a| {
                error(a, tp, &colors, scoring_start_s)
            })?,
        ));
    }
    if !report.traces.is_empty() {
        out.push((
            BOX_PLOT_FILE.to_string(),
            svg(BOX_PLOT_FILE, (1100, 600), |a| box_plot(a, report))?,
        ));
    }
    Ok(out)
}

fn svg(
    figure: &str,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> DrawResult,
) -> Result<String, ReportError> {
    let plot_err = |e: Box<dyn Error>| ReportError::Plot {
        figure: figure.to_string(),
        message: e.to_string(),
    };
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(e.into()))?;
        draw(&root).map_err(plot_err)?;
        root.present().map_err(|e| plot_err(e.into()))?;
    }
    Ok(buf)
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mark {
    Line,
    Cross,
    Dot,
}

type Entry = (String, RGBColor, Mark);

/// Width in pixels that leaves room for the longest legend entry.
fn legend_width(entries: &[Entry]) -> u32 {
    let longest = entries
        .iter()
        .map(|e| e.0.chars().count())
        .max()
        .unwrap_or(0) as u32;
    (64 + 9 * longest).clamp(150, 340)
}

/// A boxed legend at the top of `area`: a line sample and the name per entry.
fn legend(area: &Area<'_>, entries: &[Entry], top_px: i32) -> DrawResult {
    let (w, _) = area.dim_in_pixel();
    let row = 24;
    let n = entries.len() as i32;
    area.draw(&Rectangle::new(
        [(6, top_px), (w as i32 - 8, top_px + 30 + row * n)],
        ShapeStyle::from(&BLACK.mix(0.6)).stroke_width(1),
    ))?;
    let head = TextStyle::from((FONT, DESC_PX).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    area.draw(&Text::new("Legend", (16, top_px + 14), head.clone()))?;
    for (i, (name, c, mark)) in entries.iter().enumerate() {
        let y = top_px + 40 + row * i as i32;
        match mark {
            Mark::Line => {
                area.draw(&PathElement::new(vec![(16, y), (44, y)], c.stroke_width(3)))?
            }
            Mark::Cross => area.draw(&Cross::new((30, y), 6, c.stroke_width(2)))?,
            Mark::Dot => area.draw(&Circle::new((30, y), 3, c.filled()))?,
        }
        area.draw(&Text::new(name.clone(), (52, y), head.clone()))?;
    }
    Ok(())
}

/// Decimals for tick labels on an axis spanning `span`: two significant steps.
fn decimals(span: f64) -> usize {
    if !(span.is_finite() && span > 0.0) {
        return 2;
    }
    (1.0 - span.log10().floor()).clamp(0.0, 4.0) as usize
}

/// A tick label with `prec` decimals, never `-0.00`.
fn tick(v: f64, prec: usize) -> String {
    let s = format!("{v:.prec$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

fn entries(tp: &TrajectoryPlot, colors: &dyn Fn(&str) -> RGBColor) -> Vec<Entry> {
    let mut e = vec![("reference".to_string(), BLACK, Mark::Line)];
    for f in &tp.flights {
        e.push((
            format!("{} (rep {})", f.controller, f.repetition),
            colors(&f.controller),
            Mark::Line,
        ));
    }
    e
}

fn path3d(root: &Area<'_>, tp: &TrajectoryPlot, colors: &dyn Fn(&str) -> RGBColor) -> DrawResult {
    let entries = entries(tp, colors);
    let (w, _) = root.dim_in_pixel();
    let title = format!("{}: 3D path, reference and controllers", tp.trajectory);
    let body = root.titled(&title, (FONT, TITLE_PX))?;
    let (chart_area, legend_area) = body.split_horizontally(w - legend_width(&entries));
    let [(x0, x1), (y0, y1), (z0, z1)] = plot_data::path3d_ranges(tp);
    // plotters' 3D frame draws its second axis upwards: pass (x, z, y) so height is up
    let mut chart = ChartBuilder::on(&chart_area)
        .margin(30)
        .build_cartesian_3d(x0..x1, z0..z1, y0..y1)?;
    chart.with_projection(|mut p| {
        p.yaw = 0.7;
        p.pitch = 0.45;
        p.scale = 0.8;
        p.into_matrix()
    });
    let (pxy, pz) = (decimals(x1 - x0), decimals(z1 - z0));
    let fxy = move |v: &f64| tick(*v, pxy);
    let fz = move |v: &f64| tick(*v, pz);
    chart
        .configure_axes()
        .light_grid_style(BLACK.mix(0.08))
        .max_light_lines(4)
        .label_style((FONT, LABEL_PX))
        .x_formatter(&fxy)
        .y_formatter(&fz)
        .z_formatter(&fxy)
        .draw()?;
    for f in &tp.flights {
        chart.draw_series(LineSeries::new(
            f.pos_m.iter().map(|p| (p[0], p[2], p[1])),
            colors(&f.controller).stroke_width(1),
        ))?;
    }
    // the reference last, so it stays visible on top of the flights
    chart.draw_series(LineSeries::new(
        tp.ref_m.iter().map(|p| (p[0], p[2], p[1])),
        BLACK.stroke_width(1),
    ))?;
    let desc = TextStyle::from((FONT, DESC_PX).into_font()).color(&BLACK);
    let centre = desc.pos(Pos::new(HPos::Center, VPos::Center));
    let mx = 0.5 * (x0 + x1);
    let my = 0.5 * (y0 + y1);
    let off = 0.22 * (x1 - x0);
    // with this projection the x ticks run along the near-left edge (y = y1), the y ticks
    // along the near-right edge (x = x1), the z ticks up the left corner (x0, y1)
    chart.draw_series([
        Text::new("x [m]", (mx, z0, y1 + off), centre.clone()),
        Text::new("y [m]", (x1 + off, z0, my), centre.clone()),
        Text::new("z [m]", (x0, z1 + 0.12 * (z1 - z0), y1), centre),
    ])?;
    legend(&legend_area, &entries, 20)?;
    Ok(())
}

fn scoring_line<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    t_s: f64,
    lo: f64,
    hi: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    chart
        .draw_series(LineSeries::new(
            [(t_s, lo), (t_s, hi)],
            SCORING_GRAY.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// The mesh of a chart against time, shared by the x/y/z, error and time-series figures: a
/// light grid, tick labels with as many decimals as the spans need, `t [s]` and `y_desc`.
fn time_mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    t_span: f64,
    v_span: f64,
    y_desc: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (pt, pv) = (decimals(t_span), decimals(v_span));
    chart
        .configure_mesh()
        .light_line_style(BLACK.mix(0.05))
        .x_label_formatter(&|v| tick(*v, pt))
        .y_label_formatter(&|v| tick(*v, pv))
        .x_desc("t [s]")
        .y_desc(y_desc)
        .label_style((FONT, LABEL_PX))
        .axis_desc_style((FONT, DESC_PX))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

fn xyz(
    root: &Area<'_>,
    tp: &TrajectoryPlot,
    colors: &dyn Fn(&str) -> RGBColor,
    scoring_start_s: f64,
) -> DrawResult {
    let mut entries = entries(tp, colors);
    entries.push(("scoring start".to_string(), SCORING_GRAY, Mark::Line));
    let (w, _) = root.dim_in_pixel();
    let title = format!("{}: position against time", tp.trajectory);
    let body = root.titled(&title, (FONT, TITLE_PX))?;
    let (charts, legend_area) = body.split_horizontally(w - legend_width(&entries));
    let panels = charts.split_evenly((3, 1));
    let (t0, t1) = plot_data::xyz_time_range(tp);
    for (k, panel) in panels.iter().enumerate() {
        let axis = ["x", "y", "z"][k];
        let (v0, v1) = plot_data::xyz_value_range(tp, k);
        let mut chart = ChartBuilder::on(panel)
            .margin(8)
            .x_label_area_size(38)
            .y_label_area_size(62)
            .build_cartesian_2d(t0..t1, v0..v1)?;
        time_mesh(&mut chart, t1 - t0, v1 - v0, &format!("{axis} [m]"))?;
        if scoring_start_s > t0 {
            scoring_line(&mut chart, scoring_start_s, v0, v1)?;
        }
        chart.draw_series(LineSeries::new(
            tp.ref_t_s.iter().zip(&tp.ref_m).map(|(&t, p)| (t, p[k])),
            BLACK.stroke_width(2),
        ))?;
        for f in &tp.flights {
            chart.draw_series(LineSeries::new(
                f.t_s.iter().zip(&f.pos_m).map(|(&t, p)| (t, p[k])),
                colors(&f.controller).stroke_width(1),
            ))?;
        }
    }
    legend(&legend_area, &entries, 20)?;
    Ok(())
}

fn error(
    root: &Area<'_>,
    tp: &TrajectoryPlot,
    colors: &dyn Fn(&str) -> RGBColor,
    scoring_start_s: f64,
) -> DrawResult {
    let mut entries: Vec<Entry> = entries(tp, colors).into_iter().skip(1).collect();
    entries.push(("scoring start".to_string(), SCORING_GRAY, Mark::Line));
    let (w, _) = root.dim_in_pixel();
    let title = format!("{}: Euclidean position error against time", tp.trajectory);
    let body = root.titled(&title, (FONT, TITLE_PX))?;
    let (chart_area, legend_area) = body.split_horizontally(w - legend_width(&entries));
    let ((t0, t1), e1) = plot_data::error_ranges(tp);
    let mut chart = ChartBuilder::on(&chart_area)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(62)
        .build_cartesian_2d(t0..t1, 0.0..e1)?;
    time_mesh(&mut chart, t1 - t0, e1, "error ||ref - actual|| [m]")?;
    if scoring_start_s > t0 {
        scoring_line(&mut chart, scoring_start_s, 0.0, e1)?;
    }
    for f in &tp.flights {
        chart.draw_series(LineSeries::new(
            f.err_t_s.iter().copied().zip(f.err_m.iter().copied()),
            colors(&f.controller).stroke_width(1),
        ))?;
    }
    legend(&legend_area, &entries, 20)?;
    Ok(())
}

fn box_plot(root: &Area<'_>, report: &Report) -> DrawResult {
    let mut entries: Vec<Entry> = report
        .controllers
        .iter()
        .enumerate()
        .map(|(i, c)| (c.clone(), color(i), Mark::Line))
        .collect();
    entries.push(("one repetition".to_string(), DOT_COLOR, Mark::Dot));
    if !report.spec.paper.is_empty() {
        entries.push(("paper".to_string(), BLACK, Mark::Cross));
    }
    let (w, _) = root.dim_in_pixel();
    let reps = report.groups.iter().map(|g| g.mae_m.n).max().unwrap_or(0);
    let title = format!("MAE across repetitions (up to {reps} per box)");
    let body = root.titled(&title, (FONT, TITLE_PX))?;
    let (chart_area, legend_area) = body.split_horizontally(w - legend_width(&entries));
    let hi = plot_data::box_plot_top(report);
    let names = &report.trajectories[..];
    let mut chart = ChartBuilder::on(&chart_area)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(62)
        .build_cartesian_2d(names.into_segmented(), 0.0..hi)?;
    chart
        .configure_mesh()
        .light_line_style(BLACK.mix(0.05))
        .disable_x_mesh()
        .x_desc("trajectory")
        .y_desc("MAE [m]")
        .y_label_formatter(&|v| tick(*v, decimals(hi)))
        .x_label_formatter(&|v| match v {
            SegmentValue::CenterOf(s) => (*s).clone(),
            _ => String::new(),
        })
        .label_style((FONT, LABEL_PX))
        .axis_desc_style((FONT, DESC_PX))
        .draw()?;
    let (plot_w, _) = chart.plotting_area().dim_in_pixel();
    let seg_px = plot_w as f64 / names.len().max(1) as f64;
    let nc = report.controllers.len().max(1) as f64;
    let slot_px = seg_px / (nc + 1.0);
    let half_box = (0.3 * slot_px).clamp(3.0, 24.0) as i32;
    for traj in names {
        let (cx, _) = chart.backend_coord(&(SegmentValue::CenterOf(traj), 0.0));
        for (ci, ctrl) in report.controllers.iter().enumerate() {
            let v = plot_data::sorted_maes(report, traj, ctrl);
            let px = |y: f64| chart.backend_coord(&(SegmentValue::CenterOf(traj), y)).1;
            let x = cx + ((ci as f64 - 0.5 * (nc - 1.0)) * slot_px).round() as i32;
            if let Some(p) = report.paper_mae_m(traj, ctrl) {
                root.draw(&Cross::new((x, px(p)), 7, BLACK.stroke_width(2)))?;
            }
            if v.is_empty() {
                continue;
            }
            let c = color(ci);
            let BoxStats {
                low_whisker: lo,
                q1,
                median: med,
                q3,
                high_whisker: hi,
            } = BoxStats::of_sorted(&v);
            let line = c.stroke_width(2);
            root.draw(&PathElement::new(vec![(x, px(lo)), (x, px(q1))], line))?;
            root.draw(&PathElement::new(vec![(x, px(q3)), (x, px(hi))], line))?;
            for y in [lo, hi] {
                root.draw(&PathElement::new(
                    vec![(x - half_box / 2, px(y)), (x + half_box / 2, px(y))],
                    line,
                ))?;
            }
            root.draw(&Rectangle::new(
                [(x - half_box, px(q3)), (x + half_box, px(q1))],
                c.mix(0.25).filled(),
            ))?;
            root.draw(&Rectangle::new(
                [(x - half_box, px(q3)), (x + half_box, px(q1))],
                line,
            ))?;
            root.draw(&PathElement::new(
                vec![(x - half_box, px(med)), (x + half_box, px(med))],
                c.stroke_width(3),
            ))?;
            let n = v.len() as f64;
            for (i, &y) in v.iter().enumerate() {
                // spread the dots across the box so equal values stay visible
                let dx = if n > 1.0 {
                    ((i as f64 / (n - 1.0) - 0.5) * 1.2 * half_box as f64).round() as i32
                } else {
                    0
                };
                root.draw(&Circle::new((x + dx, px(y)), 3, DOT_COLOR.filled()))?;
            }
        }
    }
    legend(&legend_area, &entries, 20)?;
    Ok(())
}

/// One line of [`time_series_svg`]: its legend name, times (s) and values.
pub struct Series {
    pub name: String,
    pub t_s: Vec<f64>,
    pub values: Vec<f64>,
}

/// A titled line plot of several series against time, with a legend; the figures of a report
/// that are not per trajectory (e.g. a net's command against the PID's).
pub fn time_series_svg(
    figure: &str,
    title: &str,
    y_desc: &str,
    series: &[Series],
) -> Result<String, ReportError> {
    let entries: Vec<Entry> = series
        .iter()
        .enumerate()
        .map(|(i, s)| (s.name.clone(), color(i), Mark::Line))
        .collect();
    svg(figure, (1100, 450), |root| {
        let (w, _) = root.dim_in_pixel();
        let body = root.titled(title, (FONT, TITLE_PX))?;
        let (chart_area, legend_area) = body.split_horizontally(w - legend_width(&entries));
        let ((t0, t1), (v0, v1)) = plot_data::series_ranges(series);
        let mut chart = ChartBuilder::on(&chart_area)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, v0..v1)?;
        time_mesh(&mut chart, t1 - t0, v1 - v0, y_desc)?;
        for (i, s) in series.iter().enumerate() {
            chart.draw_series(LineSeries::new(
                s.t_s.iter().copied().zip(s.values.iter().copied()),
                color(i).stroke_width(2),
            ))?;
        }
        legend(&legend_area, &entries, 20)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `f` on a thread and fails if it has not returned within a minute (so that a
    /// regression hangs no test run).
    fn within_a_minute<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(f());
        });
        rx.recv_timeout(std::time::Duration::from_secs(60))
            .expect("the figure was not drawn within 60 s (plotters looping on a bad range?)")
    }

    #[test]
    fn empty_and_huge_series_are_drawn_not_hung() {
        let svg = within_a_minute(|| {
            let empty = Series {
                name: "nothing in the window".into(),
                t_s: vec![],
                values: vec![],
            };
            time_series_svg("empty.svg", "empty", "v", &[empty])
        });
        assert!(svg.unwrap().contains("<svg"));
        let svg = within_a_minute(|| {
            let huge = Series {
                name: "huge".into(),
                t_s: vec![0.0, 1.0],
                values: vec![-1e308, 1e308],
            };
            time_series_svg("huge.svg", "huge", "v", &[huge])
        });
        assert!(svg.unwrap().contains("<svg"));
    }
}
