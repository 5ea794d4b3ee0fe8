//! MCAP decoding speed and whole-ingest speed.
//!
//! `cargo bench -p dnnctl-logs --bench ingest`. With `DNNCTL_BENCH_MCAP=FILE` the decoding
//! bench also runs on that file (e.g. one written by the Python peer
//! `bench/peers/write_ros2.py`, to compare with `bench/peers/decode_mcap.py` on the same
//! bytes; `bench/run-peers.sh` runs the pair);
//! with `DNNCTL_BENCH_LOGS=DIR` the whole-ingest bench also runs on that directory (e.g. the
//! output of `dnnctl fly --training-set`).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dnnctl_ingest::extract::read_mcap_bytes;
use dnnctl_ingest::{ingest, IngestOptions, Mapping};
use dnnctl_logs::flight::{CommandSample, ControlStep, OdomSample, PoseSample};
use dnnctl_logs::Ros2McapWriter;

/// A flight of `seconds` in dnnctl fly's layout: 240 Hz poses, four topics at 100 Hz.
fn write_flight(path: &std::path::Path, seconds: f64) -> u64 {
    let mut w = Ros2McapWriter::create(path, &BTreeMap::new()).unwrap();
    let q = |yaw: f64| [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()];
    let mut n = 0;
    let steps = (seconds * 100.0) as usize;
    let mut pose_i = 0usize;
    for k in 0..steps {
        let t = k as f64 / 100.0;
        while (pose_i as f64) / 240.0 <= t {
            let tp = pose_i as f64 / 240.0;
            w.pose(&PoseSample {
                t_s: tp,
                position_m: [tp.cos(), tp.sin(), 1.0],
                orientation_xyzw: q(0.1 * tp),
            })
            .unwrap();
            pose_i += 1;
            n += 1;
        }
        let o = |ph: f64| OdomSample {
            t_s: t,
            position_m: [(t - ph).cos(), (t - ph).sin(), 1.0],
            orientation_xyzw: q(0.1 * t),
            velocity_world_m_s: [-(t - ph).sin(), (t - ph).cos(), 0.0],
            angular_velocity_body_rad_s: [0.0, 0.0, 0.1],
        };
        w.control_step(&ControlStep {
            estimate: o(0.1),
            reference: o(0.0),
            command: CommandSample {
                t_s: t,
                pitch_rad: 0.1 * t.sin(),
                roll_rad: -0.1 * t.cos(),
                vertical_velocity_m_s: 0.0,
                yaw_rate_rad_s: 0.0,
            },
            truth: o(0.09),
        })
        .unwrap();
        n += 4;
    }
    w.finish().unwrap();
    n
}

fn bench_decode(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let mut files: Vec<(String, PathBuf, u64)> = Vec::new();
    let f = dir.path().join("fly.mcap");
    let n = write_flight(&f, 180.0);
    files.push(("fly_180s".into(), f, n));
    if let Some(p) = std::env::var_os("DNNCTL_BENCH_MCAP") {
        let p = PathBuf::from(p);
        let bytes = std::fs::read(&p).unwrap();
        let (_, reps) = read_mcap_bytes(
            "x",
            &[(p.clone(), bytes)],
            &Mapping::default(),
            false,
            &mut |_| {},
        )
        .unwrap();
        files.push(("given_file".into(), p, reps[0].messages));
    }
    let mut g = c.benchmark_group("decode_mcap");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    for (name, path, n) in &files {
        let bytes = std::fs::read(path).unwrap();
        g.throughput(Throughput::Elements(*n));
        g.bench_function(name.as_str(), |b| {
            b.iter(|| {
                read_mcap_bytes(
                    "x",
                    &[(path.clone(), bytes.clone())],
                    &Mapping::default(),
                    false,
                    &mut |_| {},
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

fn bench_ingest(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let logs = dir.path().join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    let mut n = 0;
    for i in 0..6 {
        n += write_flight(&logs.join(format!("f{i}.mcap")), 180.0);
    }
    let mut sets = vec![("six_flights_180s".to_string(), logs, n)];
    if let Some(d) = std::env::var_os("DNNCTL_BENCH_LOGS") {
        sets.push(("given_dir".into(), PathBuf::from(d), 0));
    }
    let mut g = c.benchmark_group("ingest");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for (name, dir, n) in sets {
        if n > 0 {
            g.throughput(Throughput::Elements(n));
        }
        let opts = IngestOptions {
            inputs: vec![dir],
            mapping: Mapping::default(),
            samples_per_axis: 100_000,
            strict: false,
            command_line: vec![],
            dnnctl_version: "bench".into(),
            tilt_limit: Default::default(),
            provenance_hash: Default::default(),
        };
        g.bench_function(name.as_str(), |b| {
            b.iter(|| ingest(&opts, &|_, _| {}).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench_decode, bench_ingest);
criterion_main!(benches);
