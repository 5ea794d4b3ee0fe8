//! The batch loss and gradient allocate nothing once their scratch is made (issue 23: no
//! allocation per optimizer iteration in the kernel), on the calling thread and with the
//! shards on a pool, measured with the counting global allocator of `dnnctl-online`'s
//! allocation tests (included by path: it counts only the thread that asks).

use crate::counting;

use dnnctl_nn::batch::{sse, sse_grad, Batch, Scratch};
use dnnctl_nn::net::{Layout, INPUTS};

fn batch(rows: usize) -> Batch {
    Batch::new((0..rows).map(|r| {
        let mut x = [0.0; INPUTS];
        for (i, v) in x.iter_mut().enumerate() {
            *v = ((r * 31 + i * 17) % 101) as f64 / 50.0 - 1.0;
        }
        (x, (0.7 * x[0] - 0.4 * x[3]).tanh())
    }))
}

/// 20 evaluations of the loss and its gradient (and of the loss alone) after a first one:
/// no allocation on one thread, where the kernel and the shard reduction run on the calling
/// thread. On a rayon pool the shards run on the pool's threads (not counted here) and the
/// calling thread hands the job over through a queue that allocates a block now and then
/// (crossbeam's injector: one block per 63 jobs), so there at most one is allowed.
#[test]
fn the_batch_gradient_allocates_nothing_per_evaluation() {
    assert!(counting::counter_works());
    let layout = Layout::new(&[6, 6]).unwrap();
    let data = batch(5000);
    let p: Vec<f64> = (0..layout.n_params())
        .map(|i| ((i * 7919 % 113) as f64 / 113.0 - 0.5) * 1.2)
        .collect();
    let mut g = vec![0.0; layout.n_params()];
    for (threads, allowed) in [(1, 0), (2, 1)] {
        let mut s = Scratch::new(&layout).with_threads(threads);
        let first = sse_grad(&layout, &p, &data, &mut s, &mut g);
        let mut again = 0.0;
        let n = counting::counted(|| {
            for _ in 0..20 {
                again = sse_grad(&layout, &p, &data, &mut s, &mut g);
                again += sse(&layout, &p, &data, &mut s) - first;
            }
        });
        assert_eq!(again.to_bits(), first.to_bits());
        assert!(
            n <= allowed,
            "{threads} threads: {n} allocations in 40 evaluations"
        );
    }
}
