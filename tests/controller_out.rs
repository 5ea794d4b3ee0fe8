//! Issue 14: the learned controller out of dnnctl, as a C library and a Python module, checked
//! against the CLI's shadow mode on the same 120 s log (its `steps.csv` holds the errors fed
//! and the Rust controller's commands, frozen and online): the C example built with the
//! system compiler against the header and the static library commands the same bits (the
//! Python module built with maturin: `tests/interop/controller_out.rs`). Also `evaluate
//! --save-online`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::util::shadow::shadow;
use crate::util::{dnnctl, ok, repo_root};

/// Shadow mode's commands per step: `(dnn0, online)`, each three f64 as bits.
fn shadow_commands(steps: &Path) -> (Vec<[u64; 3]>, Vec<[u64; 3]>) {
    let text = fs::read_to_string(steps).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (d, o) = (col("u_dnn0_x"), col("u_online_x"));
    let mut dnn0 = Vec::new();
    let mut online = Vec::new();
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        dnn0.push([v[d], v[d + 1], v[d + 2]].map(f64::to_bits));
        online.push([v[o], v[o + 1], v[o + 2]].map(f64::to_bits));
    }
    (dnn0, online)
}

/// The static library cargo built beside this test binary.
fn static_library() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    [
        deps.join("libdnnctl_ffi.a"),
        deps.parent().unwrap().join("libdnnctl_ffi.a"),
    ]
    .into_iter()
    .find(|p| p.exists())
    .unwrap_or_else(|| panic!("libdnnctl_ffi.a not found beside {}", deps.display()))
}

#[test]
fn the_c_example_commands_what_shadow_mode_did_bit_for_bit() {
    let f = shadow();
    let exe = f.dir.join("replay");
    let root = repo_root();
    ok(Command::new("cc")
        .args(["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(root.join("crates/dnnctl-ffi/include"))
        .arg(root.join("examples/c/replay.c"))
        .arg(static_library())
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe));
    let (dnn0, online) = shadow_commands(&f.steps);
    assert!(dnn0.len() >= 12_000, "{} steps", dnn0.len());
    let saved = f.dir.join("c-learned.json");
    for (mode, want) in [("frozen", &dnn0), ("online", &online)] {
        let mut cmd = Command::new(&exe);
        cmd.arg(&f.model).arg(&f.steps).arg(mode);
        if mode == "online" {
            cmd.arg(&saved);
        }
        let out = ok(&mut cmd);
        let got: Vec<[u64; 3]> = String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .map(|l| {
                let v: Vec<u64> = l
                    .split(' ')
                    .map(|h| u64::from_str_radix(h, 16).unwrap())
                    .collect();
                [v[0], v[1], v[2]]
            })
            .collect();
        assert_eq!(got.len(), want.len(), "{mode}");
        let first = got.iter().zip(want.iter()).position(|(a, b)| a != b);
        assert_eq!(first, None, "{mode}: first differing step");
    }
    // The weights the C library saved are a model `evaluate --model` flies.
    ok(dnnctl()
        .args([
            "--quiet",
            "evaluate",
            "--open-loop",
            "--name",
            "again",
            "--model",
        ])
        .arg(&saved)
        .arg("--log")
        .arg(&f.log)
        .arg("--reports")
        .arg(f.dir.join("reports")));
}

#[test]
fn evaluate_saves_the_online_weights_of_each_flight_as_loadable_models() {
    let f = shadow();
    let saved = f.dir.join("online-weights");
    ok(dnnctl()
        .args([
            "--quiet",
            "evaluate",
            "--open-loop",
            "--name",
            "saving",
            "--model",
        ])
        .arg(&f.model)
        .arg("--log")
        .arg(&f.log)
        .arg("--reports")
        .arg(f.dir.join("reports"))
        .arg("--save-online")
        .arg(&saved));
    let index: serde_json::Value =
        serde_json::from_slice(&fs::read(saved.join("index.json")).unwrap()).unwrap();
    assert_eq!(index["format"], "dnnctl-online-weights/1");
    let file = saved.join(index["files"][0]["file"].as_str().unwrap());
    // The online DNN learnt: its weights differ from DNN0's; and they fly.
    assert_ne!(fs::read(&file).unwrap(), fs::read(&f.model).unwrap());
    let out = ok(dnnctl()
        .args([
            "--quiet",
            "evaluate",
            "--name",
            "flown",
            "--trajectory",
            "circle",
        ])
        .args(["--duration", "5", "--repetitions", "1", "--json", "--model"])
        .arg(&file)
        .arg("--tune-cache")
        .arg(crate::util::tune_cache())
        .arg("--reports")
        .arg(f.dir.join("reports"))
        .arg("--save-online")
        .arg(f.dir.join("closed-loop-weights")));
    assert!(!out.stdout.is_empty());
    let index: serde_json::Value =
        serde_json::from_slice(&fs::read(f.dir.join("closed-loop-weights/index.json")).unwrap())
            .unwrap();
    assert_eq!(index["files"].as_array().unwrap().len(), 1, "{index}");
    // A --save-online that is not a directory of saved weights is refused before any work.
    let out = crate::util::fails(
        dnnctl()
            .args([
                "--quiet",
                "evaluate",
                "--open-loop",
                "--name",
                "refused",
                "--model",
            ])
            .arg(&f.model)
            .arg("--log")
            .arg(&f.log)
            .arg("--reports")
            .arg(f.dir.join("reports"))
            .arg("--save-online")
            .arg(f.dir.join("reports")),
    );
    let err = crate::util::stderr(&out);
    assert!(err.contains("--save-online directory"), "{err}");
    assert!(!f.dir.join("reports/refused").exists());
}
