//! CSV layouts beyond one number per cell, through the CLI (no Python; the pandas-written
//! layouts are `tests/interop/ingest_layouts.rs`): `dnnctl fly`'s CSV rewritten with vector
//! cells (`"[x, y, z]"`, a scalar-first quaternion vector) gives the dataset the plain CSV
//! gives; a malformed vector cell, an element index out of range, a quaternion of norm 0 and
//! incomplete attitude or command keys are refused or counted, naming file, line and column.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::util::{fly_to, ingest, manifest, ok, refused, stderr, tempdir, write_file};

const SAMPLES: &str = "2000";

/// `dnnctl fly`'s CSV and the same flight with vector cells: `p`, `v`, `q` (w, x, y, z),
/// `r`, `rv`, `cmd`; row `bad.0` (1-based data row) of vector column `bad.1` replaced by
/// `bad.2`.
fn vector_csv(d: &Path, name: &str, bad: Option<(usize, &str, &str)>) -> (PathBuf, PathBuf) {
    let plain = d.join("plain.csv");
    if !plain.exists() {
        fly_to(&plain, &[]);
    }
    let text = std::fs::read_to_string(&plain).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let groups: [(&str, Vec<usize>); 6] = [
        ("p", ["x_m", "y_m", "z_m"].map(col).to_vec()),
        ("v", ["vx_m_s", "vy_m_s", "vz_m_s"].map(col).to_vec()),
        ("q", ["qw", "qx", "qy", "qz"].map(col).to_vec()),
        ("r", ["ref_x_m", "ref_y_m", "ref_z_m"].map(col).to_vec()),
        (
            "rv",
            ["ref_vx_m_s", "ref_vy_m_s", "ref_vz_m_s"].map(col).to_vec(),
        ),
        (
            "cmd",
            ["cmd_pitch_rad", "cmd_roll_rad", "cmd_vz_m_s"]
                .map(col)
                .to_vec(),
        ),
    ];
    let mut out = format!(
        "t,{}\n",
        groups.iter().map(|g| g.0).collect::<Vec<_>>().join(",")
    );
    for (row, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let mut fields = vec![cells[col("t_s")].to_string()];
        for (g, idx) in &groups {
            let v: Vec<&str> = idx.iter().map(|&i| cells[i]).collect();
            fields.push(match bad {
                Some((r, c, cell)) if r == row + 1 && c == *g => format!("\"{cell}\""),
                _ => format!("\"[{}]\"", v.join(", ")),
            });
        }
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    (plain, write_file(d, name, &out))
}

fn mapping(d: &Path, position: &str, extra: &str) -> PathBuf {
    let text = format!(
        r#"[csv]
time = "t"
position = {position}
velocity = ["v[0]", "v[1]", "v[2]"]
quaternion = ["q[0]", "q[1]", "q[2]", "q[3]"]
quaternion_scalar = "first"
reference_position = ["r[0]", "r[1]", "r[2]"]
reference_velocity = ["rv[0]", "rv[1]", "rv[2]"]
{extra}
"#
    );
    write_file(d, "map.toml", &text)
}

const P: &str = r#"["p[0]", "p[1]", "p[2]"]"#;
const CMD: &str = r#"command = ["cmd[0]", "cmd[1]", "cmd[2]"]"#;

fn ingest_mapped(csv: &Path, map: &Path, out: &Path, strict: bool) -> std::process::Output {
    let m = map.to_str().unwrap();
    let mut args = vec!["--samples-per-axis", SAMPLES, "--mapping", m];
    if strict {
        args.push("--strict");
    }
    ingest(csv, out, &args)
}

/// The manifest's per-axis facts (every sample's statistics).
fn axes(ds: &Path) -> Value {
    manifest(ds)["axes"].clone()
}

#[test]
fn vector_cells_give_the_dataset_of_the_plain_columns() {
    let dir = tempdir();
    let d = dir.path();
    let (plain, vec) = vector_csv(d, "vec.csv", None);
    let a = d.join("plain.parquet");
    ok(&mut crate::util::ingest_cmd(
        &plain,
        None,
        &a,
        &["--samples-per-axis", SAMPLES],
    ));
    let b = d.join("vec.parquet");
    let o = ingest_mapped(&vec, &mapping(d, P, CMD), &b, true);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(axes(&a), axes(&b));
    assert_eq!(manifest(&b)["logs"][0]["pose"]["fields"][0], "p[0]");
}

#[test]
fn a_malformed_vector_cell_or_a_missing_element_names_line_column_and_byte() {
    let dir = tempdir();
    let d = dir.path();
    let out = d.join("o.parquet");
    let map = mapping(d, P, CMD);
    for (cell, want) in [
        ("[1.0, x, 2.0]", "expected a number, found `x` (byte offset"),
        (
            "[1.0, 2.0",
            "this `[` is never closed (expected `]`) (byte offset",
        ),
        (
            "[1.0, 2.0]",
            "expected a vector of shape [3] (as on line 2)",
        ),
    ] {
        let (_, bad) = vector_csv(d, "bad.csv", Some((10, "p", cell)));
        let o = ingest_mapped(&bad, &map, &out, false);
        refused(&o, &["bad.csv: line 11, column p: ", want]);
        assert!(!out.exists());
    }
    let (_, good) = vector_csv(d, "good.csv", None);
    let far = mapping(d, r#"["p[0]", "p[1]", "p[3]"]"#, CMD);
    refused(
        &ingest_mapped(&good, &far, &out, false),
        &["good.csv: line 1, column p[3]: ", "`p[0]` to `p[2]`"],
    );
    let whole = mapping(d, r#"["p", "p[1]", "p[2]"]"#, CMD);
    refused(
        &ingest_mapped(&good, &whole, &out, false),
        &["good.csv: line 1, column p: ", "holds vectors of shape [3]"],
    );
}

#[test]
fn a_quaternion_of_norm_zero_is_left_out_or_with_strict_refused() {
    let dir = tempdir();
    let d = dir.path();
    let out = d.join("o.parquet");
    let (_, bad) = vector_csv(d, "zero.csv", Some((20, "q", "[0, 0, 0, 0]")));
    let map = mapping(d, P, CMD);
    refused(
        &ingest_mapped(&bad, &map, &out, true),
        &[
            "zero.csv: line 21, column q[0]: ",
            "has norm 0.000e0 (expected a rotation",
        ],
    );
    assert!(!out.exists());
    let o = ingest_mapped(&bad, &map, &out, false);
    assert!(o.status.success(), "{}", stderr(&o));
    let why = "rows whose quaternion (from column q[0]) is not a rotation";
    assert_eq!(manifest(&out)["logs"][0]["lost_messages"][why], 1);
}

#[test]
fn incomplete_attitude_and_command_keys_are_refused_before_reading() {
    let dir = tempdir();
    let d = dir.path();
    let out = d.join("o.parquet");
    let (_, good) = vector_csv(d, "good.csv", None);
    let two_attitudes =
        "euler = [\"v[0]\", \"v[1]\", \"v[2]\"]\neuler_convention = \"zyx_intrinsic\"";
    for (extra, want) in [
        (two_attitudes, "csv.give one of yaw, quaternion and euler"),
        (
            "command_quaternion = [\"q[0]\", \"q[1]\", \"q[2]\", \"q[3]\"]",
            "csv.command_quaternion needs command_z",
        ),
        (
            &format!("{CMD}\ncommand_z = \"cmd[2]\""),
            "csv.command_z goes with command_quaternion",
        ),
        (
            "command = [\"cmd[0]\"]",
            "csv.command: expected 3 column names",
        ),
    ] {
        let o = ingest_mapped(&good, &mapping(d, P, extra), &out, false);
        refused(&o, &["map.toml", want]);
    }
    // No command key at all is a tracking log: ingest refuses it, naming the log (on main:
    // "csv.command: expected 3 column names, found 0").
    let o = ingest_mapped(&good, &mapping(d, P, ""), &out, false);
    refused(
        &o,
        &[
            "good.csv",
            "the log has no commands",
            "csv.command = [x, y, z]",
        ],
    );
    assert!(!out.exists());
    // Euler columns without their unit or convention.
    let text = std::fs::read_to_string(mapping(d, P, CMD)).unwrap();
    let euler = text.replace(
        "quaternion = [\"q[0]\", \"q[1]\", \"q[2]\", \"q[3]\"]\nquaternion_scalar = \"first\"",
        "euler = [\"q[1]\", \"q[2]\", \"q[3]\"]",
    );
    let m = write_file(d, "euler.toml", &euler);
    refused(
        &ingest_mapped(&good, &m, &out, false),
        &["euler needs euler_unit (\"deg\" or \"rad\")"],
    );
    let m = write_file(
        d,
        "euler.toml",
        &euler.replace("[csv]", "[csv]\neuler_unit = \"deg\""),
    );
    refused(
        &ingest_mapped(&good, &m, &out, false),
        &["euler needs euler_convention"],
    );
}

#[test]
fn a_declared_control_sign_is_used_and_a_disagreeing_one_warned() {
    let dir = tempdir();
    let d = dir.path();
    let (plain, _) = vector_csv(d, "vec.csv", None);
    let out = d.join("o.parquet");
    let with_sign = |signs: &str| {
        let map = write_file(
            d,
            "sign.toml",
            &format!("[command]\ncontrol_sign = {signs}\n"),
        );
        ingest_mapped(&plain, &map, &out, false)
    };
    // The fly PID's own directions: used, no warning.
    let o = with_sign("[1, -1, 1]");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning: axis"), "{}", stderr(&o));
    let y = &axes(&out)["y"];
    assert_eq!(
        (y["control_sign"].as_i64(), y["declared_sign"].as_i64()),
        (Some(-1), Some(-1))
    );
    assert!(y.get("sign_warning").is_none(), "{y}");
    // A declaration the data contradicts: the declared sign is used, with a warning (also
    // under --quiet) and in the manifest.
    let o = with_sign("[1, 1, 1]");
    assert!(o.status.success(), "{}", stderr(&o));
    let want = "warning: axis y: the mapping declares control_sign +1 but the regression of \
                the command on the error gives -1";
    assert!(stderr(&o).contains(want), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning: axis x"), "{}", stderr(&o));
    let y = &axes(&out)["y"];
    assert_eq!(y["control_sign"], 1);
    assert!(
        y["sign_warning"].as_str().unwrap().contains("feed-forward"),
        "{y}"
    );
    // Without a declaration the manifest has no declared sign.
    ok(&mut crate::util::ingest_cmd(
        &plain,
        None,
        &out,
        &["--samples-per-axis", SAMPLES],
    ));
    assert!(axes(&out)["y"].get("declared_sign").is_none());
    refused(
        &with_sign("[1, 0, 1]"),
        &[
            "sign.toml",
            "command.control_sign = [1, 0, 1]: expected 1 or -1",
        ],
    );
}
