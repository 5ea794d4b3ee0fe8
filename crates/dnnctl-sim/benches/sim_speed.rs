//! Simulation speed: simulated seconds per wall second for a PID flight with everything on
//! (1 kHz RK4, inner loop, 240 Hz motion capture with noise, latency, drag, wind and gusts,
//! mass mismatch). Target: at least 1000 times faster than real time.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dnnctl_sim::pid::{Pid, PidGains};
use dnnctl_sim::sim::{simulate, SimConfig};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape};
use dnnctl_sim::wind::Disturbances;

fn bench(c: &mut Criterion) {
    let duration_s = 60.0;
    let config = SimConfig {
        duration_s,
        disturbances: Disturbances {
            drag_n_s_per_m: 0.2,
            wind_mean_m_s: [0.3, 0.2, 0.0],
            gust_std_m_s: 0.15,
            gust_time_constant_s: 5.0,
            mass_factor: 1.15,
            payload: Some((30.0, 0.05)),
            payload_drop_s: None,
        },
        ..SimConfig::default()
    };
    let circle = BuiltIn::new(
        Shape::Circle {
            radius_m: 1.0,
            speed_m_s: 1.0,
        },
        Plane::Xy,
        [0.0, 0.0, 2.0],
        5.0,
    )
    .unwrap();
    let mut group = c.benchmark_group("simulate");
    group.throughput(Throughput::Elements(duration_s as u64));
    group.sample_size(20);
    group.bench_function("pid_circle_60s_all_on", |b| {
        b.iter(|| {
            let mut pid = Pid::new(PidGains::default(), &config.vehicle, 0.01);
            let flight = simulate(&config, &circle, &mut pid, &mut |_| {}).unwrap();
            assert_eq!(flight.steps.len(), 6000);
            flight
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
