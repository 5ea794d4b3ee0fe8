//! The settings that let a correction persist ([`Bounding`] and the adaptive bias): each
//! keeps the weights within their bound over a long hostile run, and the bias cancels a
//! constant disturbance and keeps it cancelled where the paper's leak gives it back.

use crate::common;

use common::{pid_like_net, setup};
use dnnctl_online::learner::{AxisLearner, LearnerConfig};
use dnnctl_online::{BiasConfig, Bounding};

const BOUNDINGS: [Bounding; 4] = [
    Bounding::Sigma,
    Bounding::DeadZone { radius: 0.2 },
    Bounding::EModification,
    Bounding::Projection,
];

/// A hostile teacher: large errors whose sign and size change every few hundred steps, so
/// the rule keeps raising the gains and moving the bias.
fn hostile(k: usize) -> [f64; 6] {
    let e = [3.0, -0.4, 1.2, -2.5, 0.05][(k / 317) % 5];
    let ed = [0.8, 2.0, -1.5, 0.0][(k / 211) % 4];
    [e, e, e, ed, ed, ed]
}

#[test]
fn every_bounding_keeps_the_weights_and_the_bias_within_their_bounds() {
    let limit = setup(1.0).command_limit;
    for bounding in BOUNDINGS {
        let cfg = LearnerConfig {
            learning_rate: 0.05,
            leak: 1e-4,
            weight_bound: 0.5,
            normalize: false,
            bounding,
            bias: Some(BiasConfig {
                rate: 1.0,
                bound: 0.3,
                ..BiasConfig::default()
            }),
            ..LearnerConfig::default()
        };
        let mut l = AxisLearner::new(pid_like_net(11), setup(1.0), cfg);
        let mut largest_drift = 0.0f64;
        for k in 0..200_000 {
            let u = l.step(&hostile(k));
            assert!(
                u.is_finite() && u.abs() <= limit,
                "{bounding:?} step {k}: {u}"
            );
            largest_drift = largest_drift.max(l.drift());
            let b = l.bias().unwrap();
            assert!(b.abs() <= 0.3 * limit + 1e-15, "{bounding:?} step {k}: {b}");
        }
        assert!(
            largest_drift <= 0.5 + 1e-12,
            "{bounding:?}: {largest_drift}"
        );
        assert!(largest_drift > 0.1, "{bounding:?} learnt: {largest_drift}");
        assert!(l.params().iter().all(|w| w.is_finite()), "{bounding:?}");
        if bounding == Bounding::Projection {
            assert_eq!(
                l.events.rollback, 0,
                "projection clips, it does not roll back"
            );
        }
    }
}

/// A plant whose error is the command's shortfall from a constant `need`, through a lag:
/// `e <- 0.9 e + 0.1 (need - u)`. The flight's last `window` steps' largest |e|.
fn residual_error(cfg: LearnerConfig, need: f64, steps: usize, window: usize) -> f64 {
    let mut l = AxisLearner::new(pid_like_net(12), setup(1.0), cfg);
    let (mut e, mut e1, mut e2) = (0.0, 0.0, 0.0);
    let mut worst = 0.0f64;
    for k in 0..steps {
        let u = l.step(&[e, e1, e2, 0.0, 0.0, 0.0]);
        (e2, e1) = (e1, e);
        e = 0.9 * e + 0.1 * (need - u);
        if k >= steps - window {
            worst = worst.max(e.abs());
        }
    }
    worst
}

#[test]
fn the_bias_cancels_a_constant_disturbance_and_keeps_it_cancelled() {
    let need = 0.2;
    let paper = residual_error(LearnerConfig::default(), need, 60_000, 30_000);
    for bounding in BOUNDINGS {
        let cfg = LearnerConfig {
            bounding,
            bias: Some(BiasConfig::default()),
            ..LearnerConfig::default()
        };
        // Cancelled by the first half, and still in the second (30,000 steps = 5 minutes at
        // 100 Hz).
        let first = residual_error(cfg, need, 30_000, 1_000);
        let later = residual_error(cfg, need, 60_000, 30_000);
        assert!(
            first < 1e-3 && later < 1e-3,
            "{bounding:?}: {first} {later}"
        );
        assert!(
            paper > 100.0 * later,
            "{bounding:?}: paper {paper} vs {later}"
        );
    }
}

#[test]
fn the_dead_zone_and_the_e_modification_keep_a_correction_the_leak_gives_back() {
    let drift_kept = |bounding| {
        let cfg = LearnerConfig {
            learning_rate: 1e-2,
            bounding,
            ..LearnerConfig::default()
        };
        let mut l = AxisLearner::new(pid_like_net(13), setup(1.0), cfg);
        for _ in 0..2_000 {
            l.step(&[0.3, 0.3, 0.3, 0.0, 0.0, 0.0]);
        }
        let learnt = l.drift();
        // No error: no correction, nothing more to learn; only the leak acts.
        for _ in 0..20_000 {
            l.step(&[0.0; 6]);
        }
        (learnt, l.drift())
    };
    let (learnt, kept) = drift_kept(Bounding::DeadZone { radius: 10.0 });
    assert!(
        learnt > 0.01 && (kept - learnt).abs() < 1e-6 * learnt,
        "{learnt} {kept}"
    );
    let (learnt, kept) = drift_kept(Bounding::EModification);
    assert!(
        learnt > 0.01 && (kept - learnt).abs() < 1e-6 * learnt,
        "{learnt} {kept}"
    );
    let (learnt, kept) = drift_kept(Bounding::Sigma);
    assert!(
        kept < 0.01 * learnt,
        "the sigma leak gives it back: {learnt} {kept}"
    );
}

/// The ff learner's default bias is on every axis, the tilt axes at a 25th of z's rate: a
/// steady wind needs a persistent tilt as a heavier vehicle needs a persistent thrust.
#[test]
fn the_default_bias_is_on_every_axis_the_tilt_ones_slower() {
    use dnnctl_online::bias::{DEFAULT_TILT_RATE, DEFAULT_Z_RATE};
    use dnnctl_online::Controllers;
    let nets = [pid_like_net(14), pid_like_net(14), pid_like_net(14)];
    let setups = [setup(1.0), setup(-1.0), setup(1.0)];
    let mut c = Controllers::online(nets, &setups, LearnerConfig::beyond_paper());
    for _ in 0..200 {
        c.step(&[[0.05, 0.05, 0.05, 0.0, 0.0, 0.0]; 3]);
    }
    let Controllers::Online(axes) = &c else {
        panic!("an online controller")
    };
    let [x, y, z] = [0, 1, 2].map(|i| axes[i].bias().unwrap_or(f64::NAN));
    assert!(z > 0.0 && x > 0.0 && y < 0.0, "{x} {y} {z}");
    let ratio = DEFAULT_TILT_RATE / DEFAULT_Z_RATE;
    assert_eq!(ratio, 0.04, "the documented ratio");
    assert!((x / z - ratio).abs() < 1e-9, "x {x} against z {z}");
}
