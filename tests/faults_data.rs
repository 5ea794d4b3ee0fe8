//! Data that reads fine but would poison the dataset or the model (issue 20, items 6 and 7):
//! one absurd command among thousands, one absurd time, every message duplicated at the same
//! time, the same log given twice, one model given twice. Each is counted and named, or
//! refused; none is used silently.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::util::{dnnctl, fails, manifest, ok, refused, small_dataset, stderr, tempdir};

/// `dnnctl fly`'s CSV, 30 s (3,000 steps), with row `row` (1-based data row) of column
/// `column` replaced by `value`.
fn csv_with(dir: &Path, name: &str, edits: &[(usize, &str, &str)]) -> PathBuf {
    let good = dir.join("good.csv");
    if !good.exists() {
        ok(dnnctl()
            .args(["--quiet", "fly", "--duration", "30", "--seed", "7", "-o"])
            .arg(&good));
    }
    let text = std::fs::read_to_string(&good).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let cols: Vec<usize> = edits
        .iter()
        .map(|(_, c, _)| header.iter().position(|h| h == c).unwrap())
        .collect();
    for ((row, _, value), col) in edits.iter().zip(cols) {
        let mut cells: Vec<String> = lines[*row].split(',').map(str::to_string).collect();
        cells[col] = value.to_string();
        lines[*row] = cells.join(",");
    }
    let p = dir.join(name);
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    p
}

fn ingest_json(log: &Path, out: &Path, args: &[&str]) -> (Value, String) {
    let o = ok(dnnctl()
        .args(["ingest", "--samples-per-axis", "2000"])
        .arg(log)
        .arg("-o")
        .arg(out)
        .args(args));
    (manifest(out), stderr(&o))
}

/// `ingest --strict LOG -o OUT`, which must fail: its stderr.
fn strict_error(log: &Path, out: &Path) -> String {
    let mut c = dnnctl();
    c.args([
        "--quiet",
        "ingest",
        "--strict",
        "--samples-per-axis",
        "2000",
    ]);
    stderr(&fails(c.arg(log).arg("-o").arg(out)))
}

/// The sum of a log's `gaps` (or `lost_messages`) whose reason contains `needle`.
fn counted(log: &Value, key: &str, needle: &str) -> u64 {
    log[key]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(k, _)| k.contains(needle))
        .map(|(_, v)| v.as_u64().unwrap())
        .sum()
}

#[test]
fn one_absurd_command_is_an_outlier_left_out_at_ingest() {
    let dir = tempdir();
    let d = dir.path();
    let log = csv_with(d, "u.csv", &[(1500, "cmd_pitch_rad", "1e300")]);
    let (m, err) = ingest_json(&log, &d.join("u.parquet"), &[]);
    let l = &m["logs"][0];
    assert_eq!(counted(l, "gaps", "command outliers on axis x"), 1, "{l}");
    assert!(
        err.contains("1 command steps of axis x (pitch) are outliers"),
        "{err}"
    );
    assert!(err.contains("1.000e300"), "{err}");
    assert!(
        m["axes"]["x"]["u"]["max"].as_f64().unwrap() < 1.0,
        "{}",
        m["axes"]["x"]
    );
    // The model trained on it keeps the built-in limit, not 1e300.
    let model = d.join("u-model.json");
    ok(&mut crate::util::pretrain_cmd(&d.join("u.parquet"), &model));
    let mj: Value = serde_json::from_slice(&std::fs::read(&model).unwrap()).unwrap();
    let limit = mj["axes"][0]["control"]["command_limit"].as_f64().unwrap();
    assert!((limit - 25f64.to_radians()).abs() < 1e-9, "{limit}");
    // --strict refuses it, naming the axis and the worst value.
    let err = strict_error(&log, &d.join("s.parquet"));
    assert!(
        err.contains("u.csv") && err.contains("axis x") && err.contains("--strict"),
        "{err}"
    );
}

/// A dataset written by an ingest that kept outliers (or by hand): `pretrain` leaves the
/// outlier's sample out of training, its limit and its ranges, says so, and records it.
#[test]
fn pretrain_leaves_out_an_outlier_command_and_records_it() {
    let dir = tempdir();
    let d = dir.path();
    let clean = small_dataset(d);
    let mut ds = dnnctl_dataset::read_dataset(&clean).unwrap();
    ds.axes[1].targets[1234] = -1e300;
    let bad = d.join("bad.parquet");
    let mut manifest = ds.manifest.clone();
    dnnctl_dataset::write_dataset(&bad, &ds.axes, &ds.log_names, &mut manifest).unwrap();
    let model = d.join("bad-model.json");
    let o = ok(crate::util::pretrain_cmd(&bad, &model).arg("--json"));
    let err = stderr(&o);
    assert!(
        err.contains("axis y: 1 samples have an outlier command (the worst -1.000e300"),
        "{err}"
    );
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["outliers"][0]["axis"], "y", "{summary}");
    assert_eq!(summary["outliers"][0]["samples"], 1);
    let limits: Vec<f64> = summary["command_limits"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["limit"].as_f64().unwrap())
        .collect();
    assert!(limits.iter().all(|l| *l <= 1.0), "{limits:?}");
    let mj: Value = serde_json::from_slice(&std::fs::read(&model).unwrap()).unwrap();
    let y = &mj["axes"][1];
    assert_eq!(y["training"]["outliers"]["samples"], 1, "{}", y["training"]);
    assert_eq!(y["training"]["outliers"]["worst"].as_f64(), Some(-1e300));
    assert!(
        y["control"]["u_range"][0].as_f64().unwrap() > -1.0,
        "{}",
        y["control"]
    );
    let scale = y["output_scaling"]["minimum"][0].as_f64().unwrap();
    assert!(scale > -1.0, "{}", y["output_scaling"]);
    assert_eq!(
        y["training"]["train_rows"].as_u64().unwrap()
            + y["training"]["validation_rows"].as_u64().unwrap(),
        2999
    );
    // A clean axis records nothing: the model file of clean data is what it was.
    assert!(mj["axes"][0]["training"].get("outliers").is_none());
    assert!(mj["axes"][2]["training"].get("outliers").is_none());
}

/// One absurd error (e, m) and one absurd error rate (edot, m/s) among 3,000 samples: the
/// same rule as for commands, so those samples are left out of training, the input scaling
/// and the stored ranges, named in a warning and recorded in the model.
#[test]
fn pretrain_leaves_out_outlier_inputs_and_records_them() {
    let dir = tempdir();
    let d = dir.path();
    let clean = small_dataset(d);
    let mut ds = dnnctl_dataset::read_dataset(&clean).unwrap();
    ds.axes[0].inputs[1500][0] = 1e300;
    ds.axes[0].inputs[77][4] = -3e5;
    let bad = d.join("bad-e.parquet");
    let mut manifest = ds.manifest.clone();
    dnnctl_dataset::write_dataset(&bad, &ds.axes, &ds.log_names, &mut manifest).unwrap();
    let model = d.join("bad-e-model.json");
    let o = ok(crate::util::pretrain_cmd(&bad, &model).arg("--json"));
    let err = stderr(&o);
    assert!(
        err.contains("axis x: 2 samples have an outlier input (the worst 1.000e300 m in e0"),
        "{err}"
    );
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["input_outliers"][0]["axis"], "x", "{summary}");
    assert_eq!(summary["input_outliers"][0]["samples"], 2);
    let mj: Value = serde_json::from_slice(&std::fs::read(&model).unwrap()).unwrap();
    let x = &mj["axes"][0];
    let rec = &x["training"]["input_outliers"];
    assert_eq!(rec["samples"], 2, "{}", x["training"]);
    assert_eq!(rec["column"], "e0");
    assert_eq!(rec["worst"].as_f64(), Some(1e300));
    // Neither the scaling nor the ranges are stretched by them: every input statistic and
    // range stays within the flight's metres.
    let scaling = &x["input_scaling"];
    for key in ["minimum", "maximum"] {
        for v in scaling[key].as_array().unwrap() {
            assert!(v.as_f64().unwrap().abs() < 100.0, "{scaling}");
        }
    }
    for key in ["e_range", "edot_range"] {
        for v in x["control"][key].as_array().unwrap() {
            assert!(v.as_f64().unwrap().abs() < 100.0, "{}", x["control"]);
        }
    }
    assert_eq!(
        x["training"]["train_rows"].as_u64().unwrap()
            + x["training"]["validation_rows"].as_u64().unwrap(),
        2998
    );
    // The other axes record nothing (a clean axis's model is what it was).
    assert!(mj["axes"][1]["training"].get("input_outliers").is_none());
    assert!(mj["axes"][1]["training"].get("outliers").is_none());
}

/// Commands every one of which is beyond what a model may store (degrees read as radians):
/// not outliers of their series, so kept, but `pretrain` refuses to store such a limit.
#[test]
fn pretrain_refuses_a_limit_beyond_its_range() {
    let dir = tempdir();
    let d = dir.path();
    let clean = small_dataset(d);
    let mut ds = dnnctl_dataset::read_dataset(&clean).unwrap();
    ds.axes[0]
        .targets
        .iter_mut()
        .for_each(|u| *u = u.to_degrees());
    let bad = d.join("deg.parquet");
    let mut manifest = ds.manifest.clone();
    dnnctl_dataset::write_dataset(&bad, &ds.axes, &ds.log_names, &mut manifest).unwrap();
    let model = d.join("deg-model.json");
    let o = fails(&mut crate::util::pretrain_cmd(&bad, &model));
    refused(
        &o,
        &[
            "axis x",
            "beyond the largest command limit",
            "--tilt-limit-deg",
        ],
    );
    assert!(!model.exists());
    // Given the limit, it trains.
    ok(crate::util::pretrain_cmd(&bad, &model).args(["--tilt-limit-deg", "25"]));
}

#[test]
fn one_absurd_time_is_one_row_left_out() {
    let dir = tempdir();
    let d = dir.path();
    let log = csv_with(d, "t.csv", &[(1000, "t_s", "1e300")]);
    let (m, err) = ingest_json(&log, &d.join("t.parquet"), &[]);
    let l = &m["logs"][0];
    assert_eq!(counted(l, "lost_messages", "time outliers"), 1, "{l}");
    assert_eq!(counted(l, "lost_messages", "goes back"), 0, "{l}");
    assert_eq!(l["control_steps"], 2999, "{l}");
    assert!(err.contains("t.csv: line 1001, column t_s"), "{err}");
    // --strict refuses it, naming the line.
    let err = strict_error(&log, &d.join("s.parquet"));
    assert!(
        err.contains("t.csv: line 1001, column t_s") && err.contains("time outlier"),
        "{err}"
    );
    // Many are a broken clock: an error, not 2 % of the rows quietly gone.
    let edits: Vec<(usize, &str, &str)> = (1..=60).map(|k| (k * 45, "t_s", "1e300")).collect();
    let many = csv_with(d, "many.csv", &edits);
    let o = fails(
        dnnctl()
            .args(["--quiet", "ingest", "--samples-per-axis", "100"])
            .arg(&many)
            .arg("-o")
            .arg(d.join("m.parquet")),
    );
    let err = stderr(&o);
    assert!(
        err.contains("60 of 3000 rows are") && err.contains("the clock is broken"),
        "{err}"
    );
}

/// `dnnctl fly`'s CSV as control steps, for writing other logs of the same flight.
fn steps_of(csv: &Path) -> Vec<dnnctl_logs::flight::ControlStep> {
    use dnnctl_logs::flight::{CommandSample, ControlStep, OdomSample};
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            let odom = |p: &str| {
                let g = |c: &str| v[col(&format!("{p}{c}"))];
                OdomSample {
                    t_s: v[0],
                    position_m: [g("x_m"), g("y_m"), g("z_m")],
                    orientation_xyzw: [g("qx"), g("qy"), g("qz"), g("qw")],
                    velocity_world_m_s: [g("vx_m_s"), g("vy_m_s"), g("vz_m_s")],
                    angular_velocity_body_rad_s: [g("p_rad_s"), g("q_rad_s"), g("r_rad_s")],
                }
            };
            ControlStep {
                estimate: odom(""),
                reference: odom("ref_"),
                truth: odom("true_"),
                command: CommandSample {
                    t_s: v[0],
                    pitch_rad: v[col("cmd_pitch_rad")],
                    roll_rad: v[col("cmd_roll_rad")],
                    vertical_velocity_m_s: v[col("cmd_vz_m_s")],
                    yaw_rate_rad_s: v[col("cmd_yaw_rate_rad_s")],
                },
            }
        })
        .collect()
}

/// Every message of an MCAP written twice at the same time, the command's second copy with
/// its sign flipped: the first at each time is kept, the repeats counted and named, and the
/// control steps are the flight's, not twice as many; `--strict` refuses the first repeat.
#[test]
fn every_message_duplicated_at_the_same_time_is_counted_not_doubled() {
    let dir = tempdir();
    let d = dir.path();
    let good = csv_with(d, "plain.csv", &[]);
    let steps = steps_of(&good);
    let write = |name: &str, twice: bool| {
        let p = d.join(name);
        let mut w =
            dnnctl_logs::Ros2McapWriter::create(&p, &std::collections::BTreeMap::new()).unwrap();
        for s in &steps {
            w.control_step(s).unwrap();
            let mut flipped = *s;
            flipped.command.pitch_rad = -s.command.pitch_rad;
            flipped.command.roll_rad = -s.command.roll_rad;
            flipped.command.vertical_velocity_m_s = -s.command.vertical_velocity_m_s;
            if twice {
                w.control_step(&flipped).unwrap();
            }
        }
        w.finish().unwrap();
        p
    };
    let mcap = write("dup.mcap", true);
    let (m, err) = ingest_json(&mcap, &d.join("dup.parquet"), &[]);
    let l = &m["logs"][0];
    assert_eq!(l["control_steps"].as_u64(), Some(steps.len() as u64), "{l}");
    assert_eq!(
        counted(l, "gaps", "duplicate times in /cmd_vel"),
        3000,
        "{l}"
    );
    assert!(
        err.contains("topic /cmd_vel: 3000 messages repeat the time"),
        "{err}"
    );
    assert!(err.contains("(3000 of them with other values)"), "{err}");
    // The same samples as the flight written once.
    let (once, _) = ingest_json(&write("once.mcap", false), &d.join("once.parquet"), &[]);
    assert_eq!(m["axes"]["x"]["u"], once["axes"]["x"]["u"]);
    let err = strict_error(&mcap, &d.join("s.parquet"));
    assert!(
        err.contains("dup.mcap") && err.contains("repeats that of the message before"),
        "{err}"
    );
}

/// One file under three spellings is refused before anything is read; the same bytes under
/// two names are read, with a warning in the summary and the manifest.
#[test]
fn one_log_given_twice_is_refused_and_the_same_bytes_warned_of() {
    let dir = tempdir();
    let d = dir.path();
    let good = csv_with(d, "a.csv", &[]);
    let out = d.join("two.parquet");
    let o = fails(
        dnnctl()
            .current_dir(d)
            .args([
                "--quiet",
                "ingest",
                "a.csv",
                "./a.csv",
                "--samples-per-axis",
                "100",
                "-o",
            ])
            .arg(&out),
    );
    refused(
        &o,
        &[
            "./a.csv",
            "is the same file as a.csv",
            "expected each log once",
        ],
    );
    assert!(!out.exists());
    // A folder and a file in it.
    let o = fails(
        dnnctl()
            .args(["--quiet", "ingest", "--samples-per-axis", "100", "-o"])
            .arg(&out)
            .arg(d)
            .arg(&good),
    );
    refused(&o, &["is the same file as"]);
    // Another name, the same bytes.
    let copy = d.join("sub");
    std::fs::create_dir_all(&copy).unwrap();
    std::fs::copy(&good, copy.join("b.csv")).unwrap();
    let (m, err) = ingest_json(&good, &out, &[copy.join("b.csv").to_str().unwrap()]);
    assert!(
        err.contains("has the same bytes as") && err.contains("a.csv"),
        "{err}"
    );
    let w = m["logs"][1]["warnings"].to_string();
    assert!(w.contains("one log under two names"), "{w}");
}

/// A folder's sub-folders that are not logs are named, not skipped silently.
#[test]
fn an_input_folders_sub_folders_are_named_when_not_read() {
    let dir = tempdir();
    let d = dir.path();
    csv_with(d, "a.csv", &[]);
    let deeper = d.join("more");
    std::fs::create_dir_all(&deeper).unwrap();
    std::fs::copy(d.join("a.csv"), deeper.join("c.csv")).unwrap();
    let o = ok(dnnctl()
        .args(["--quiet", "ingest", "--samples-per-axis", "100", "-o"])
        .arg(dir.path().join("out/x.parquet"))
        .arg(d));
    let err = stderr(&o);
    assert!(
        err.contains("more: a folder that is not a log") && err.contains("is not read"),
        "{err}"
    );
}

#[test]
fn seeds_refuses_one_model_given_twice() {
    let dir = tempdir();
    let d = dir.path();
    let m = d.join("m.json");
    std::fs::write(&m, "{}").unwrap();
    let study = "--quiet seeds --pid-tuned-xy 0.09,0.7 --reports r --models m.json ./m.json";
    let o = fails(dnnctl().current_dir(d).args(study.split(' ')));
    refused(
        &o,
        &[
            "--models: m.json and ./m.json are the same file",
            "each model once",
        ],
    );
    assert!(!d.join("r").exists());
}

/// `dnnctl fly`'s columns as a mapping, with `extra` lines in `[csv]` and `fields` as the
/// `[csv.fields]` table.
fn fly_mapping(dir: &Path, time_unit: &str, extra: &str, fields: &str) -> PathBuf {
    let text = format!(
        r#"[csv]
time = "t_s"
time_unit = "{time_unit}"
position = ["x_m", "y_m", "z_m"]
quaternion = ["qx", "qy", "qz", "qw"]
reference_position = ["ref_x_m", "ref_y_m", "ref_z_m"]
command = ["cmd_pitch_rad", "cmd_roll_rad", "cmd_vz_m_s"]
{extra}
[csv.fields]
{fields}
"#
    );
    crate::util::write_file(dir, "map.toml", &text)
}

fn ingest_mapped(log: &Path, map: &Path, out: &Path) -> std::process::Output {
    dnnctl()
        .args([
            "--quiet",
            "ingest",
            "--samples-per-axis",
            "100",
            "--mapping",
        ])
        .arg(map)
        .arg(log)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

/// A millisecond time column read as seconds would give a 0.1 Hz control rate: refused,
/// naming the column and the likely unit.
#[test]
fn a_time_unit_that_gives_an_implausible_rate_is_refused() {
    let dir = tempdir();
    let d = dir.path();
    let good = csv_with(d, "s.csv", &[]);
    let text = std::fs::read_to_string(&good).unwrap();
    let mut out = String::new();
    for (i, l) in text.lines().enumerate() {
        let (t, rest) = l.split_once(',').unwrap();
        let t = if i == 0 {
            t.to_string()
        } else {
            format!("{}", t.parse::<f64>().unwrap() * 1000.0)
        };
        out += &format!("{t},{rest}\n");
    }
    let ms = crate::util::write_file(d, "ms.csv", &out);
    let o = ingest_mapped(&ms, &fly_mapping(d, "s", "", ""), &d.join("o.parquet"));
    refused(
        &o,
        &["ms.csv", "column t_s", "1.0000e1 s", "is the column in ms?"],
    );
    assert!(!d.join("o.parquet").exists());
    // The right unit reads it.
    let o = ingest_mapped(&ms, &fly_mapping(d, "ms", "", ""), &d.join("o.parquet"));
    assert!(o.status.success(), "{}", stderr(&o));
}

/// `[csv]` mapping mistakes that were ignored: a transform of a column nothing maps, and
/// both a yaw and a quaternion.
#[test]
fn csv_mapping_keys_that_would_be_ignored_are_refused() {
    let dir = tempdir();
    let d = dir.path();
    let good = csv_with(d, "f.csv", &[]);
    let out = d.join("o.parquet");
    let o = ingest_mapped(
        &good,
        &fly_mapping(d, "s", "", "cmd_yaw = { sign = -1 }"),
        &out,
    );
    refused(
        &o,
        &[
            "map.toml",
            "csv.fields.\"cmd_yaw\": no such mapped column",
            "cmd_pitch_rad",
        ],
    );
    let o = ingest_mapped(&good, &fly_mapping(d, "s", "yaw = \"r_rad_s\"", ""), &out);
    refused(&o, &["map.toml", "give one of yaw, quaternion and euler"]);
    // A transform of a mapped column (and of the filter's) is used.
    let fields = "cmd_roll_rad = { sign = 1 }\nref_z_m = { scale = 1.0 }";
    let o = ingest_mapped(
        &good,
        &fly_mapping(d, "s", "where = \"ref_z_m > 0\"", fields),
        &out,
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The numbers in `text` with more than 6 significant digits (issue 20: "no message prints a
/// number with more than 6 significant digits unless asked"): a number with a fraction or
/// an exponent whose mantissa has more than 6 digits after its leading zeros (trailing zeros
/// count: `1.000000e300` is float noise too), or an integer of more than 20 digits (no
/// count or byte offset has more; only a float prints so). A number touching a letter, `_`
/// or `.` is part of a name or a version, not a number, unless it has more than 20 digits.
fn long_numbers(text: &str) -> Vec<String> {
    let c: Vec<char> = text.chars().collect();
    let part_of_word = |i: Option<usize>| {
        i.and_then(|i| c.get(i))
            .is_some_and(|&ch| ch.is_alphanumeric() || ch == '_' || ch == '.')
    };
    let digits = |mut i: usize| {
        while i < c.len() && c[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        let after_dot = i > 0 && c[i - 1] == '.';
        if !c[i].is_ascii_digit() || after_dot {
            i += 1;
            continue;
        }
        let mut end = digits(i);
        let mut float = false;
        if end + 1 < c.len() && c[end] == '.' && c[end + 1].is_ascii_digit() {
            end = digits(end + 1);
            float = true;
        }
        let mantissa_end = end;
        if end + 1 < c.len() && (c[end] == 'e' || c[end] == 'E') {
            let j = if matches!(c.get(end + 1), Some('-' | '+')) {
                end + 2
            } else {
                end + 1
            };
            if c.get(j).is_some_and(char::is_ascii_digit) {
                end = digits(j);
                float = true;
            }
        }
        let token: String = c[i..end].iter().collect();
        let significant = c[i..mantissa_end]
            .iter()
            .filter(|ch| ch.is_ascii_digit())
            .skip_while(|&&ch| ch == '0')
            .count();
        let long = if float {
            significant > 6
        } else {
            token.len() > 20
        };
        let in_word = part_of_word(i.checked_sub(1)) || part_of_word(Some(end));
        // A run of more than 20 digits is noise even inside a name (`v0.000...01`).
        if (long && !in_word) || digits(i) - i > 20 {
            out.push(token);
        }
        i = end;
    }
    out
}

#[test]
fn the_number_scanner_tells_noise_from_counts_and_names() {
    let noisy = "speed 1e-320 is 0.0000000000000001234567, 1.000000e300, 12.340000 s, r1.5-v2";
    assert_eq!(
        long_numbers(noisy),
        ["0.0000000000000001234567", "1.000000e300", "12.340000"]
    );
    let fine =
        "3000 rows, byte offset 1234567, t 1700000010 s, 1.23457e300, v0.1.0, sha abc1234567";
    assert!(long_numbers(fine).is_empty(), "{:?}", long_numbers(fine));
    assert_eq!(long_numbers(&"9".repeat(25)).len(), 1);
}

/// A set of runs with bad or odd input, refused or warned of: every number in everything
/// they print on stderr has at most 6 significant digits, whichever crate wrote the
/// message (the trajectory's name in `fly`'s summary, a time outlier's error and warning,
/// ingest's outlier warning, the options' refusals).
#[test]
fn no_message_prints_a_number_with_more_than_six_significant_digits() {
    let dir = tempdir();
    let d = dir.path();
    let mut runs: Vec<(String, String)> = Vec::new();
    let mut run = |what: &str, cmd: &mut std::process::Command| {
        let o = cmd.current_dir(d).output().unwrap();
        runs.push((what.to_string(), stderr(&o)));
    };
    // Flights with settings the name and summary print (accepted: a tiny speed flies).
    for (i, extra) in [
        &["--speed", "1e-320"][..],
        &["--radius", "1.23456789"][..],
        &[
            "--trajectory",
            "square",
            "--side",
            "0.333333333",
            "--speed",
            "0.1234567",
        ][..],
    ]
    .iter()
    .enumerate()
    {
        let out = format!("f{i}.mcap");
        run(
            &format!("fly {extra:?}"),
            dnnctl()
                .args(["fly", "--duration", "1", "-o", &out])
                .args(*extra),
        );
    }
    // Options refused.
    for args in [
        &["fly", "--duration", "1e-320", "-o", "x.mcap"][..],
        &["fly", "--radius", "1e300", "-o", "x.mcap"][..],
        &[
            "fly",
            "--speed",
            "0.1234567891",
            "--duration",
            "0.1234567891",
            "-o",
            "y.mcap",
        ][..],
        &["evaluate", "--duration", "1e300"][..],
    ] {
        run(&format!("{args:?}"), dnnctl().args(args));
    }
    // A time outlier, under --strict (its time in the error) and without (the warning).
    let log = csv_with(d, "t.csv", &[(1000, "t_s", "1234.56789012")]);
    for strict in [true, false] {
        let mut c = dnnctl();
        c.args(["ingest", "--samples-per-axis", "2000"]).arg(&log);
        if strict {
            c.arg("--strict");
        }
        run(
            &format!("ingest t.csv strict {strict}"),
            c.arg("-o").arg(d.join(format!("t{strict}.parquet"))),
        );
    }
    // An absurd command among 3,000: ingest's warning, and pretrain's on a dataset kept so.
    let log = csv_with(d, "u.csv", &[(1500, "cmd_pitch_rad", "1.23456789e300")]);
    run(
        "ingest u.csv",
        dnnctl()
            .args(["ingest", "--samples-per-axis", "2000"])
            .arg(&log)
            .arg("-o")
            .arg(d.join("u.parquet")),
    );
    for (what, stderr) in &runs {
        let long = long_numbers(stderr);
        assert!(long.is_empty(), "{what}: {long:?} in:\n{stderr}");
    }
    // The names round their settings as every message does.
    assert!(
        runs.iter().any(|(_, e)| e.contains("circle-xy-r1-v1e-320")),
        "{runs:?}"
    );
    assert!(
        runs.iter()
            .any(|(_, e)| e.contains("circle-xy-r1.23457-v1")),
        "{runs:?}"
    );
}
