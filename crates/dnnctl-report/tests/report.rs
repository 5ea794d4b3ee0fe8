//! End-to-end tests of the report on hand-computable traces.

use std::collections::BTreeMap;
use std::fs;

use dnnctl_report::{
    axis_mae_m, mae_m, max_error_m, paper_reference, rmse_m, Report, ReportError, ReportSpec,
    Trace, Window, SCORED,
};

const DT_S: f64 = 0.01;

/// A hover at (0, 0, 1) sampled at 100 Hz from 0 to `duration_s`, the actual position
/// displaced by `offset_m(t)`.
fn trace(
    trajectory: &str,
    controller: &str,
    repetition: u32,
    duration_s: f64,
    offset_m: impl Fn(f64) -> [f64; 3],
) -> Trace {
    let n = (duration_s / DT_S).round() as usize;
    let t_s: Vec<f64> = (0..n).map(|k| k as f64 * DT_S).collect();
    let reference: Vec<[f64; 3]> = t_s.iter().map(|_| [0.0, 0.0, 1.0]).collect();
    let actual = t_s
        .iter()
        .map(|&t| {
            let d = offset_m(t);
            [d[0], d[1], 1.0 + d[2]]
        })
        .collect();
    Trace::new(
        trajectory,
        controller,
        repetition,
        100 + u64::from(repetition),
        t_s,
        reference,
        actual,
    )
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn constant_offset_gives_the_offset() {
    // offset (0.3, 0.4, 0) m: Euclidean error 0.5 m at every step
    let t = trace("hover", "PID", 0, 10.0, |_| [0.3, 0.4, 0.0]);
    assert!(close(mae_m(&t.reference_m, &t.actual_m).unwrap(), 0.5));
    assert!(close(rmse_m(&t.reference_m, &t.actual_m).unwrap(), 0.5));
    assert!(close(
        max_error_m(&t.reference_m, &t.actual_m).unwrap(),
        0.5
    ));
    let axis = axis_mae_m(&t.reference_m, &t.actual_m).unwrap();
    assert!(close(axis[0], 0.3) && close(axis[1], 0.4) && close(axis[2], 0.0));

    let report = Report::compute(&ReportSpec::new("r", "R"), &[t]).unwrap();
    let m = &report.traces[0].scored;
    assert_eq!(m.samples, 1000);
    assert!(close(m.mae_m, 0.5) && close(m.rmse_m, 0.5) && close(m.max_error_m, 0.5));
}

#[test]
fn rmse_and_max_differ_from_mae_on_uneven_error() {
    // error 0 on half the samples, 1 m on the other half
    let t = trace("hover", "PID", 0, 2.0, |t| {
        [if t < 1.0 { 0.0 } else { 1.0 }, 0.0, 0.0]
    });
    assert!(close(mae_m(&t.reference_m, &t.actual_m).unwrap(), 0.5));
    assert!(close(
        rmse_m(&t.reference_m, &t.actual_m).unwrap(),
        0.5f64.sqrt()
    ));
    assert!(close(
        max_error_m(&t.reference_m, &t.actual_m).unwrap(),
        1.0
    ));
}

#[test]
fn windows_pick_the_right_samples() {
    // scoring starts at 5 s; error 9 m before, 1 m in 0-60 s, 2 m in 60-120 s after it
    let err = |t: f64| {
        let e = if t < 5.0 {
            9.0
        } else if t < 65.0 {
            1.0
        } else {
            2.0
        };
        [0.0, 0.0, e]
    };
    let mut spec = ReportSpec::new("w", "W");
    spec.scoring_start_s = 5.0;
    let report = Report::compute(&spec, &[trace("hover", "PID", 0, 125.0, err)]).unwrap();
    let tm = &report.traces[0];
    assert_eq!(tm.samples, 12_500);
    assert_eq!(tm.scored.samples, 12_000);
    assert!(close(tm.scored.mae_m, 1.5));
    assert!(
        close(tm.scored.max_error_m, 2.0),
        "the 9 m hover is not scored"
    );
    let w: Vec<(usize, f64)> = tm
        .windows
        .iter()
        .map(|w| {
            let m = w.metrics.unwrap();
            (m.samples, m.mae_m)
        })
        .collect();
    assert_eq!(w[0].0, 6000);
    assert!(close(w[0].1, 1.0));
    assert_eq!(w[1].0, 6000);
    assert!(close(w[1].1, 2.0));
    assert_eq!(w[2].0, 12_000);
    assert!(close(w[2].1, 1.5));
    assert!(tm.windows.iter().all(|w| !w.partial));
    let span = tm.windows[1].span_s.unwrap();
    assert!(close(span[0], 60.0) && span[1] < 60.0 + 60.0);
}

#[test]
fn short_flights_mark_windows_partial_or_empty() {
    let mut spec = ReportSpec::new("p", "P");
    spec.windows.push(Window::between(200.0, 300.0));
    let report = Report::compute(
        &spec,
        &[trace("hover", "PID", 0, 90.0, |_| [0.1, 0.0, 0.0])],
    )
    .unwrap();
    let w = &report.traces[0].windows;
    assert!(!w[0].partial && w[1].partial && !w[2].partial);
    assert!(w[3].metrics.is_none() && w[3].span_s.is_none());
    let md = String::from_utf8(render(&report, "report.md")).unwrap();
    assert!(md.contains("covers only part"), "{md}");
}

fn render(report: &Report, name: &str) -> Vec<u8> {
    report
        .render()
        .unwrap()
        .into_iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no {name}"))
        .bytes
}

/// Three repetitions of PID (MAE 0.1, 0.2, 0.3) and DNN (0.05, 0.1, 0.15), and DNN0 once.
fn three_controllers() -> Vec<Trace> {
    let mut v = Vec::new();
    for (rep, e) in [0.1, 0.2, 0.3].into_iter().enumerate() {
        v.push(trace("circle", "PID", rep as u32, 10.0, move |_| {
            [e, 0.0, 0.0]
        }));
        let mut d = trace("circle", "DNN", rep as u32, 10.0, move |_| {
            [0.0, e / 2.0, 0.0]
        });
        d.compute_us = Some(vec![1.0 + rep as f64; d.t_s.len()]);
        d.events = BTreeMap::from([("clamp".to_string(), 2), ("rollback".to_string(), 1)]);
        v.push(d);
    }
    v.push(trace("circle", "DNN0", 0, 10.0, |_| [0.25, 0.0, 0.0]));
    v
}

#[test]
fn aggregation_and_improvement_math() {
    let report = Report::compute(&ReportSpec::new("a", "A"), &three_controllers()).unwrap();
    // baselines come first in the column order, then the rest as seen
    assert_eq!(report.controllers, ["PID", "DNN0", "DNN"]);
    let pid = report.group("circle", "PID").unwrap();
    assert_eq!(pid.mae_m.n, 3);
    assert!(close(pid.mae_m.mean, 0.2) && close(pid.mae_m.std, 0.1));
    assert!(close(pid.mae_m.min, 0.1) && close(pid.mae_m.max, 0.3));
    assert_eq!(pid.repetitions, [0, 1, 2]);
    assert_eq!(pid.seeds, [100, 101, 102]);
    let dnn = report.group("circle", "DNN").unwrap();
    assert!(close(dnn.mae_m.mean, 0.1) && close(dnn.mae_m.std, 0.05));
    assert!(close(dnn.axis_mae_m[1].mean, 0.1) && close(dnn.axis_mae_m[0].mean, 0.0));

    let imp = |c, b| report.improvement("circle", c, b, SCORED).unwrap();
    assert!(close(imp("DNN", "PID"), 50.0));
    assert!(close(imp("DNN", "DNN0"), 60.0));
    assert!(close(imp("DNN0", "PID"), -25.0));
    // the mirror of a baseline pair is not reported
    assert!(report
        .improvement("circle", "PID", "DNN0", SCORED)
        .is_none());
    assert!(close(
        report
            .improvement("circle", "DNN", "PID", "0-60 s")
            .unwrap(),
        50.0
    ));
}

#[test]
fn compute_time_and_events_per_controller() {
    let report = Report::compute(&ReportSpec::new("c", "C"), &three_controllers()).unwrap();
    let s = |c: &str| {
        report
            .controller_summaries
            .iter()
            .find(|s| s.controller == c)
            .unwrap()
            .clone()
    };
    let dnn = s("DNN");
    let ct = dnn.compute.unwrap();
    assert_eq!(ct.steps, 3000);
    assert!(close(ct.mean_us, 2.0) && close(ct.max_us, 3.0));
    assert_eq!(dnn.events["clamp"], 6);
    assert_eq!(dnn.events["rollback"], 3);
    assert!(s("PID").compute.is_none() && s("PID").events.is_empty());
    let md = String::from_utf8(render(&report, "report.md")).unwrap();
    assert!(md.contains("| DNN | 3000 | 2.00 | 3.00 | 3.00 |"), "{md}");
    assert!(md.contains("| DNN | clamp | 6 |"));
    assert!(md.contains("| PID | not measured |"));
}

#[test]
fn paper_numbers_and_their_improvements() {
    let mut spec = ReportSpec::new("paper", "Paper");
    spec.paper = paper_table(["slow", "fast", "square"]);
    let traces: Vec<Trace> = ["PID", "DNN0", "DNN"]
        .iter()
        .map(|c| trace("slow", c, 0, 5.0, |_| [0.2, 0.0, 0.0]))
        .collect();
    let report = Report::compute(&spec, &traces).unwrap();
    assert_eq!(report.paper_mae_m("fast", "DNN0"), Some(0.833));
    let p = report
        .paper_improvements
        .iter()
        .find(|i| i.trajectory == "slow" && i.controller == "DNN" && i.baseline == "PID")
        .unwrap();
    assert!((p.improvement_pct.unwrap() - 59.75).abs() < 0.01);
    let md = String::from_utf8(render(&report, "report.md")).unwrap();
    assert!(
        md.contains("| Trajectory | PID | DNN0 | DNN | PID (paper) | DNN0 (paper) | DNN (paper) |")
    );
    assert!(
        md.contains("| slow | 0.200 | 0.200 | 0.200 | 0.241 | 0.254 | 0.097 |")
            || md.contains("| slow | **0.200** | **0.200** | **0.200** | 0.241 | 0.254 | 0.097 |"),
        "{md}"
    );
    assert!(md.contains("+59.8"));
}

#[test]
fn same_input_gives_identical_bytes() {
    let mut spec = ReportSpec::new("det", "Determinism");
    spec.paper = paper_table(["circle", "fast", "square"]);
    spec.settings.insert("seed".into(), 7.into());
    spec.settings
        .insert("z".into(), serde_json::json!({"b": 1, "a": [1.5, 2]}));
    let traces = three_controllers();
    let a = Report::compute(&spec, &traces).unwrap().render().unwrap();
    let b = Report::compute(&spec, &traces).unwrap().render().unwrap();
    assert_eq!(a, b);
    let tmp = tempfile::tempdir().unwrap();
    let report = Report::compute(&spec, &traces).unwrap();
    for d in ["one", "two"] {
        report.write(&tmp.path().join(d)).unwrap();
    }
    for f in &a {
        let one = fs::read(tmp.path().join("one").join(&f.name)).unwrap();
        let two = fs::read(tmp.path().join("two").join(&f.name)).unwrap();
        assert!(one == two && one == f.bytes, "{} differs", f.name);
    }
}

/// All text of an SVG, parsed as XML (so a malformed file fails here).
fn svg_text(name: &str, bytes: &[u8]) -> String {
    let text = std::str::from_utf8(bytes).unwrap();
    let doc = roxmltree::Document::parse(text).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "svg", "{name}");
    doc.descendants()
        .filter(|n| n.is_text())
        .filter_map(|n| n.text())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn every_svg_is_xml_with_title_labels_and_legend() {
    let mut spec = ReportSpec::new("svg", "SVG");
    spec.paper = paper_table(["circle", "fast", "square"]);
    let report = Report::compute(&spec, &three_controllers()).unwrap();
    let files = report.render().unwrap();
    let names: Vec<&str> = files.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "report.md",
            "report.json",
            "path3d-circle.svg",
            "xyz-circle.svg",
            "error-circle.svg",
            "mae-box.svg"
        ]
    );
    let md = String::from_utf8(files[0].bytes.clone()).unwrap();
    for f in files.iter().filter(|f| f.name.ends_with(".svg")) {
        assert!(
            md.contains(&format!("({})", f.name)),
            "report.md links {}",
            f.name
        );
        let text = svg_text(&f.name, &f.bytes);
        let expect: &[&str] = match f.name.split('-').next().unwrap() {
            "path3d" => &["circle: 3D path", "x [m]", "y [m]", "z [m]", "reference"],
            "xyz" => &[
                "position against time",
                "t [s]",
                "x [m]",
                "y [m]",
                "z [m]",
                "reference",
                "scoring start",
            ],
            "error" => &["Euclidean position error", "t [s]", "[m]"],
            _ => &[
                "MAE across repetitions",
                "MAE [m]",
                "trajectory",
                "circle",
                "one repetition",
                "paper",
            ],
        };
        for e in expect.iter().chain(&["Legend", "PID", "DNN0", "DNN"]) {
            assert!(text.contains(e), "{} lacks {e:?}:\n{text}", f.name);
        }
    }
}

#[test]
fn long_traces_are_decimated_for_plots_only() {
    // 50 000 samples (500 s); metrics on all of them, at most 4000 points per line
    let traces = vec![
        trace("long", "PID", 0, 500.0, |t| {
            [0.1 * (t * 0.1).sin(), 0.0, 0.0]
        }),
        trace("long", "DNN", 0, 500.0, |_| [0.0, 0.05, 0.0]),
    ];
    let report = Report::compute(&ReportSpec::new("long", "Long"), &traces).unwrap();
    assert_eq!(report.traces[0].scored.samples, 50_000);
    for f in report.render().unwrap() {
        if !f.name.ends_with(".svg") {
            continue;
        }
        assert!(
            f.bytes.len() < 2_000_000,
            "{} is {} bytes",
            f.name,
            f.bytes.len()
        );
        let text = String::from_utf8(f.bytes).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap();
        for n in doc.descendants().filter(|n| n.has_tag_name("polyline")) {
            let points = n
                .attribute("points")
                .unwrap_or("")
                .split_whitespace()
                .count();
            assert!(points <= 4000, "{}: a line of {points} points", f.name);
        }
    }
}

#[test]
fn bad_traces_are_clear_errors() {
    let good = || trace("t", "PID", 0, 1.0, |_| [0.1, 0.0, 0.0]);
    let spec = ReportSpec::new("bad", "Bad");
    let msg = |traces: &[Trace]| Report::compute(&spec, traces).unwrap_err().to_string();

    assert_eq!(msg(&[]), "no traces to report on");

    let mut t = good();
    t.t_s.clear();
    t.reference_m.clear();
    t.actual_m.clear();
    assert!(matches!(
        Report::compute(&spec, &[t]),
        Err(ReportError::EmptyTrace { .. })
    ));

    let mut t = good();
    t.actual_m.pop();
    assert_eq!(
        msg(&[t]),
        "trace t/PID/rep 0: actual_m has 99 samples but t_s has 100"
    );

    let mut t = good();
    t.compute_us = Some(vec![1.0; 3]);
    assert!(msg(&[t]).contains("compute_us has 3 samples"));

    let mut t = good();
    t.actual_m[17][1] = f64::NAN;
    assert_eq!(
        msg(&[t]),
        "trace t/PID/rep 0: actual_m[17] is NaN, not a finite value"
    );

    let mut t = good();
    t.reference_m[3][2] = f64::INFINITY;
    assert!(msg(&[t]).contains("reference_m[3] is inf"));

    let mut t = good();
    t.t_s[50] = t.t_s[49];
    assert!(msg(&[t]).contains("t_s[50] is not after t_s[49]"));

    let mut t = good();
    t.compute_us = Some(vec![-1.0; 100]);
    assert!(msg(&[t]).contains("compute_us[0] is -1"));

    assert!(msg(&[good(), good()]).contains("appears more than once"));

    let mut late = spec.clone();
    late.scoring_start_s = 5.0;
    let e = Report::compute(&late, &[good()]).unwrap_err();
    assert!(matches!(e, ReportError::NothingScored { .. }), "{e}");

    assert!(matches!(
        mae_m(&[[0.0; 3]; 2], &[[0.0; 3]; 3]),
        Err(ReportError::SeriesMismatch {
            reference: 2,
            actual: 3
        })
    ));
    assert!(mae_m(&[], &[]).is_err());
}

#[test]
fn bad_specs_are_clear_errors() {
    let t = [trace("t", "PID", 0, 1.0, |_| [0.1, 0.0, 0.0])];
    for name in ["", "../x", ".hidden", "a/b", "with space"] {
        let e = Report::compute(&ReportSpec::new(name, "T"), &t).unwrap_err();
        assert!(
            matches!(e, ReportError::InvalidSpec { .. }),
            "{name:?}: {e}"
        );
    }
    let mut s = ReportSpec::new("ok", "T");
    s.windows = vec![Window::between(60.0, 10.0)];
    assert!(Report::compute(&s, &t)
        .unwrap_err()
        .to_string()
        .contains("window"));
    let mut s = ReportSpec::new("ok", "T");
    s.scoring_start_s = f64::NAN;
    assert!(Report::compute(&s, &t).is_err());
}

#[test]
fn write_is_all_or_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let report = Report::compute(&ReportSpec::new("w", "W"), &three_controllers()).unwrap();
    let dir = report.dir_in(&tmp.path().join("reports"));
    assert!(dir.ends_with("reports/w"));
    report.write(&dir).unwrap();
    let md = fs::read(dir.join("report.md")).unwrap();

    // a report dir is replaced whole by a new report
    fs::write(dir.join("stale.svg"), "old").unwrap();
    report.write(&dir).unwrap();
    assert!(!dir.join("stale.svg").exists());
    assert_eq!(fs::read(dir.join("report.md")).unwrap(), md);

    // a directory that is not a report is left alone
    let foreign = tmp.path().join("home");
    fs::create_dir(&foreign).unwrap();
    fs::write(foreign.join("notes.txt"), "keep").unwrap();
    assert!(matches!(
        report.write(&foreign),
        Err(ReportError::Output(dnnctl_io::OutputError::NotOurs { .. }))
    ));
    assert_eq!(
        fs::read_to_string(foreign.join("notes.txt")).unwrap(),
        "keep"
    );

    // the parent is a file: an error, nothing written anywhere
    let file = tmp.path().join("plain-file");
    fs::write(&file, "x").unwrap();
    let e = report.write(&file.join("r")).unwrap_err();
    assert!(
        matches!(e, ReportError::Output(dnnctl_io::OutputError::Io { .. })),
        "{e}"
    );

    // only the report directories are left, no staging or backup directories
    let mut left: Vec<String> = fs::read_dir(tmp.path().join("reports"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["w"]);
}

#[test]
fn report_json_has_every_number_and_reads_back() {
    let report = Report::compute(&ReportSpec::new("j", "J"), &three_controllers()).unwrap();
    let json = render(&report, "report.json");
    let back: Report = serde_json::from_slice(&json).unwrap();
    assert_eq!(back.format, "dnnctl-report/1");
    assert_eq!(back.groups.len(), 3);
    assert_eq!(back.traces.len(), 7);
    let g = back.group("circle", "PID").unwrap();
    assert!(close(g.mae_m.mean, 0.2));
    // a report read back renders again, without the per-trajectory figures
    let files = back.render().unwrap();
    assert!(files.iter().any(|f| f.name == "mae-box.svg"));
    assert!(!files.iter().any(|f| f.name.starts_with("path3d")));
}

#[test]
fn markup_in_names_stays_well_formed() {
    let traces = vec![
        trace("a<b> & \"c\"", "P|D", 0, 2.0, |_| [0.1, 0.0, 0.0]),
        trace("a<b> & \"c\"", "<DNN>", 0, 2.0, |_| [0.0, 0.1, 0.0]),
    ];
    let report = Report::compute(&ReportSpec::new("m", "M"), &traces).unwrap();
    let files = report.render().unwrap();
    for f in files.iter().filter(|f| f.name.ends_with(".svg")) {
        let text = svg_text(&f.name, &f.bytes);
        assert!(text.contains("<DNN>") && text.contains("P|D"), "{}", f.name);
    }
    let md = String::from_utf8(files[0].bytes.clone()).unwrap();
    assert!(
        md.contains("P\\|D"),
        "a pipe in a name is escaped in tables"
    );
    assert!(files.iter().any(|f| f.name == "xyz-a-b-c.svg"));
}

/// "Findings" reads the table out in words, from the numbers: who beats whom where, the
/// mirror pair once, the best per trajectory, the spread, then the caller's notes.
#[test]
fn findings_say_what_the_table_says() {
    let mut spec = ReportSpec::new("f", "F");
    spec.notes = vec!["a caller's note".to_string()];
    let mut traces = three_controllers();
    traces.push(trace("line", "PID", 0, 10.0, |_| [0.1, 0.0, 0.0]));
    traces.push(trace("line", "DNN", 0, 10.0, |_| [0.3, 0.0, 0.0]));
    traces.push(trace("line", "DNN0", 0, 10.0, |_| [0.2, 0.0, 0.0]));
    let report = Report::compute(&spec, &traces).unwrap();
    let md = String::from_utf8(render(&report, "report.md")).unwrap();
    let findings = md
        .split("## Findings")
        .nth(1)
        .and_then(|s| s.split("\n## ").next())
        .unwrap_or_else(|| panic!("no findings in {md}"));
    assert!(
        findings.contains(
            "**DNN** has a lower MAE than **PID** on 1 of 2 trajectories: circle +50.0 %; not on line -200.0 %."
        ),
        "{findings}"
    );
    assert!(findings.contains("**DNN** has a lower MAE than **DNN0** on 1 of 2"));
    assert!(findings.contains("**DNN0** has a lower MAE than **PID** on 0 of 2"));
    assert!(!findings.contains("**PID** has a lower MAE than **DNN0**"));
    assert!(
        findings.contains("Lowest MAE: DNN on the circle (0.100 m), PID on the line (0.100 m).")
    );
    assert!(findings.contains("Largest spread across repetitions: ± 0.1000 m (PID on the circle"));
    assert!(findings.contains("- a caller's note"));
}

/// The paper's numbers under the test's own trajectory names.
fn paper_table(names: [&str; 3]) -> Vec<dnnctl_report::PaperValue> {
    let [a, b, c] = dnnctl_sim::paper::MAE_M.map(|(_, mae)| mae);
    let rows = [(names[0], a), (names[1], b), (names[2], c)];
    paper_reference(&rows, &dnnctl_sim::paper::CONTROLLERS)
}
