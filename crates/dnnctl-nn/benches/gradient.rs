//! Batch loss + gradient on 100,000 samples of the paper's 6-6-6-1 net, per kernel variant,
//! the forward-only loss (what random search and the line search's cost-only calls use), and
//! the best kernel with its shards on two threads.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dnnctl_nn::batch::{sse, sse_grad, Batch, Kernel, Scratch};
use dnnctl_nn::net::{Layout, INPUTS};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N: usize = 100_000;

fn data() -> Batch {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    Batch::new((0..N).map(|_| {
        let mut x = [0.0f64; INPUTS];
        x.iter_mut().for_each(|v| *v = rng.random_range(-1.0..1.0));
        let t: f64 = (0.8 * x[0] + 0.3 * x[3] + 0.1 * x[1]).tanh();
        (x, t)
    }))
}

fn bench(c: &mut Criterion) {
    let batch = data();
    let mut group = c.benchmark_group("gradient_100k");
    group.throughput(Throughput::Elements(N as u64));
    group.sample_size(30);
    for hidden in [vec![6, 6], vec![64, 64]] {
        let layout = Layout::new(&hidden).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let p: Vec<f64> = (0..layout.n_params())
            .map(|_| rng.random_range(-1.0..1.0) / (hidden[0] as f64).sqrt())
            .collect();
        let mut g = vec![0.0; layout.n_params()];
        let tag = format!("{}x{}", hidden[0], hidden[1]);
        for kernel in [Kernel::Portable, Kernel::Avx2Fma, Kernel::Avx512] {
            if !kernel.available() || (hidden[0] > 6 && kernel != Kernel::detect()) {
                continue;
            }
            let mut s = Scratch::with_kernel(&layout, kernel);
            group.bench_function(format!("loss_grad/{tag}/{kernel:?}"), |b| {
                b.iter(|| sse_grad(&layout, &p, &batch, &mut s, &mut g))
            });
            if hidden[0] == 6 {
                group.bench_function(format!("loss_only/{tag}/{kernel:?}"), |b| {
                    b.iter(|| sse(&layout, &p, &batch, &mut s))
                });
            }
            if kernel == Kernel::detect() {
                let mut s = Scratch::with_kernel(&layout, kernel).with_threads(2);
                group.bench_function(format!("loss_grad/{tag}/{kernel:?}/2_threads"), |b| {
                    b.iter(|| sse_grad(&layout, &p, &batch, &mut s, &mut g))
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
