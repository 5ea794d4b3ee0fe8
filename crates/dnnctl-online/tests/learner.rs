//! The online learner's behaviour: it moves the command the way the rule base says, the leak
//! and the bound keep it from drifting away, the guards catch garbage, and the quasi-Newton
//! variant lowers the window loss.

use crate::common;

use common::{pid_like_net, setup};
use dnnctl_online::learner::{AxisLearner, FrozenAxis, LearnerConfig, UpdateRule};

fn persistent_error() -> [f64; 6] {
    [0.3, 0.3, 0.3, 0.1, 0.1, 0.1]
}

#[test]
fn the_command_moves_towards_the_fuzzy_correction() {
    for sign in [1.0, -1.0] {
        let cfg = LearnerConfig {
            learning_rate: 1e-3,
            leak: 0.0,
            ..LearnerConfig::default()
        };
        let mut l = AxisLearner::new(pid_like_net(1), setup(sign), cfg);
        let x = persistent_error();
        let du = l.correction(&x);
        assert!(
            du * sign > 0.0,
            "positive error and rate: increase along the control sign"
        );
        let first = l.step(&x);
        let mut last = first;
        for _ in 0..200 {
            last = l.step(&x);
        }
        assert!(
            (last - first) * sign > 0.0,
            "sign {sign}: {first} -> {last}"
        );
    }
}

#[test]
fn leak_keeps_the_weights_bounded_where_plain_updates_drift() {
    let x = persistent_error();
    let drift_after = |leak: f64| {
        let cfg = LearnerConfig {
            learning_rate: 1e-3,
            leak,
            weight_bound: f64::INFINITY,
            ..LearnerConfig::default()
        };
        let mut l = AxisLearner::new(pid_like_net(2), setup(1.0), cfg);
        let mut drifts = vec![];
        for k in 0..30_000 {
            l.step(&x);
            if k % 10_000 == 9_999 {
                drifts.push(l.drift());
            }
        }
        drifts
    };
    let free = drift_after(0.0);
    let leaky = drift_after(3e-3);
    assert!(
        free[2] > free[0] * 1.5,
        "without a leak the drift keeps growing: {free:?}"
    );
    assert!(
        (leaky[2] - leaky[1]).abs() < 0.05 * leaky[1].max(1e-9),
        "with a leak it settles: {leaky:?}"
    );
    assert!(leaky[2] < free[2] / 2.0, "{leaky:?} vs {free:?}");
}

#[test]
fn the_bound_rolls_updates_back() {
    let cfg = LearnerConfig {
        learning_rate: 1e-1,
        leak: 0.0,
        weight_bound: 0.01,
        ..LearnerConfig::default()
    };
    let mut l = AxisLearner::new(pid_like_net(3), setup(1.0), cfg);
    for _ in 0..1000 {
        l.step(&persistent_error());
    }
    assert!(l.drift() <= 0.01 + 1e-15);
    assert!(l.events.rollback > 0);
}

#[test]
fn non_finite_input_falls_back_and_is_counted() {
    let mut l = AxisLearner::new(pid_like_net(4), setup(1.0), LearnerConfig::default());
    let u = l.step(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(u.is_finite());
    assert_eq!(l.events.nan_fallback, 1);
    assert!(l.params().iter().all(|w| w.is_finite()));
}

#[test]
fn commands_are_clamped_to_the_limit() {
    let cfg = LearnerConfig {
        learning_rate: 1e-2,
        leak: 0.0,
        weight_bound: f64::INFINITY,
        normalize: false,
        ..LearnerConfig::default()
    };
    let mut l = AxisLearner::new(pid_like_net(5), setup(1.0), cfg);
    let x = [5.0, 5.0, 5.0, 3.0, 3.0, 3.0];
    for _ in 0..5000 {
        assert!(l.step(&x).abs() <= 0.44);
    }
    assert!(l.events.saturated > 0);
}

#[test]
fn quasi_newton_lowers_the_window_loss_faster_than_one_gradient_step() {
    let x = persistent_error();
    let run = |rule| {
        let cfg = LearnerConfig {
            learning_rate: 1e-3,
            leak: 0.0,
            rule,
            ..LearnerConfig::default()
        };
        let mut l = AxisLearner::new(pid_like_net(6), setup(1.0), cfg);
        let u0 = l.step(&x);
        let mut u = u0;
        for _ in 0..50 {
            u = l.step(&x);
        }
        u - u0
    };
    let gradient = run(UpdateRule::Gradient { steps: 1 });
    let qn = run(UpdateRule::QuasiNewton { window: 10 });
    assert!(
        gradient > 0.0 && qn > gradient,
        "command change: gradient {gradient}, quasi-Newton {qn}"
    );
}

#[test]
fn same_inputs_same_weights() {
    let run = || {
        let mut l = AxisLearner::new(pid_like_net(7), setup(-1.0), LearnerConfig::default());
        for k in 0..1000 {
            let e = (k as f64 * 0.01).sin();
            l.step(&[e, e, e, 0.1 * e, 0.1 * e, 0.1 * e]);
        }
        l.params().to_vec()
    };
    assert_eq!(run(), run());
}

/// With the training ranges set, the nets see clamped errors (DNN0 never extrapolates) while
/// the fuzzy correction still sees the true error.
#[test]
fn clamped_inputs_stop_extrapolation_not_the_correction() {
    let mut clamped = setup(1.0);
    clamped.error_range_m = Some([-0.1, 0.1]);
    clamped.error_rate_range_m_s = Some([-0.2, 0.2]);
    let big = [0.25, 0.25, 0.25, 0.4, 0.4, 0.4];
    let edge = [0.1, 0.1, 0.1, 0.2, 0.2, 0.2];
    // The fuzzy rate input (scale 0.2 m/s) is not saturated at 0.1 m/s.
    let (big_slow, edge_slow) = (
        [0.25, 0.25, 0.25, 0.1, 0.1, 0.1],
        [0.1, 0.1, 0.1, 0.1, 0.1, 0.1],
    );
    assert_eq!(clamped.net_inputs(&big), edge);
    let mut frozen = FrozenAxis::new(pid_like_net(3), &clamped);
    let mut frozen_free = FrozenAxis::new(pid_like_net(3), &setup(1.0));
    assert_eq!(frozen.command(&big), frozen_free.command(&edge));
    let (fb, fe) = (frozen_free.command(&big), frozen_free.command(&edge));
    assert_ne!(fb, fe, "{fb} {fe}");
    let l = AxisLearner::new(pid_like_net(3), clamped, LearnerConfig::default());
    assert!(l.correction(&big_slow) > l.correction(&edge_slow));
}

/// With `linear_beyond_range`, inside the ranges the net is as it is; beyond them it is its
/// output at the edge plus its slope there times the excess: affine in the excess (no tanh
/// saturation out there), and the online learner's first command is DNN0's.
#[test]
fn linear_beyond_range_extends_the_net_from_the_edge() {
    let mut lin = setup(1.0);
    lin.error_range_m = Some([-0.1, 0.1]);
    lin.error_rate_range_m_s = Some([-0.2, 0.2]);
    lin.linear_beyond_range = true;
    let mut f_lin = FrozenAxis::new(pid_like_net(3), &lin);
    let mut f_raw = FrozenAxis::new(pid_like_net(3), &setup(1.0));
    let inside = [0.05, 0.04, 0.03, 0.1, -0.1, 0.0];
    assert_eq!(f_lin.command(&inside), f_raw.command(&inside));
    // From the edge of the error range outwards, the rates at the edge of theirs.
    let at = |s: f64| [0.1 + s, 0.1 + s, 0.1 + s, 0.2, 0.2, 0.2];
    let (u0, u1, u2) = (
        f_lin.command(&at(0.0)),
        f_lin.command(&at(0.2)),
        f_lin.command(&at(0.4)),
    );
    assert_eq!(u0, f_raw.command(&at(0.0)));
    assert!(((u2 - u1) - (u1 - u0)).abs() < 1e-12, "{u0} {u1} {u2}");
    let h = 1e-6;
    let slope_inside = (f_raw.command(&at(0.0)) - f_raw.command(&at(-h))) / h;
    let slope = (u1 - u0) / 0.2;
    assert!(slope.abs() > 1e-3, "a slope of {slope} tests nothing");
    assert!(
        (slope - slope_inside).abs() < 1e-5,
        "{slope} vs {slope_inside}"
    );
    assert!(
        (u2 - f_raw.command(&at(0.4))).abs() > 1e-6,
        "the net extrapolates the same"
    );
    let mut l = AxisLearner::new(pid_like_net(3), lin, LearnerConfig::default());
    assert_eq!(l.step(&at(0.4)), u2);
    assert!(l.drift() > 0.0);
}

/// `normalize` leaves the update alone inside the training range (scaled inputs within
/// [-1, 1]) and shrinks it beyond, by the largest scaled input squared.
#[test]
fn normalize_changes_nothing_in_range_and_shrinks_steps_beyond() {
    let drift_after = |x: [f64; 6], normalize: bool| {
        let cfg = LearnerConfig {
            normalize,
            leak: 0.0,
            ..LearnerConfig::default()
        };
        let mut l = AxisLearner::new(pid_like_net(5), setup(1.0), cfg);
        l.step(&x);
        l.params().to_vec()
    };
    let inside = [0.3, 0.3, 0.3, 0.5, 0.5, 0.5];
    assert_eq!(drift_after(inside, true), drift_after(inside, false));
    let beyond = [3.0, 3.0, 3.0, 0.5, 0.5, 0.5];
    let w0 = pid_like_net(5).params().to_vec();
    let moved = |w: Vec<f64>| w.iter().zip(&w0).map(|(a, b)| (a - b).abs()).sum::<f64>();
    let (plain, normalized) = (
        moved(drift_after(beyond, false)),
        moved(drift_after(beyond, true)),
    );
    assert!(
        normalized > 0.0 && normalized < 0.5 * plain,
        "{normalized} vs {plain}"
    );
}

/// The learner beyond the paper: its first command is DNN0's exactly (the feed-forward
/// weights start at zero), and where the error follows the reference's acceleration (a lag
/// the feedback leaves) the acceleration weight grows along the control sign, so the
/// command leads; a zero rate and the paper's learner learn nothing there.
#[test]
fn feedforward_starts_as_dnn0_and_learns_along_the_control_sign() {
    use dnnctl_online::learner::StepInput;
    use dnnctl_online::FeedForwardConfig;
    for sign in [1.0, -1.0] {
        let ff = LearnerConfig {
            feedforward: Some(FeedForwardConfig::default()),
            ..LearnerConfig::default()
        };
        let mut frozen = FrozenAxis::new(pid_like_net(9), &setup(sign));
        let mut l = AxisLearner::new(pid_like_net(9), setup(sign), ff);
        let mut paper = AxisLearner::new(pid_like_net(9), setup(sign), LearnerConfig::default());
        let input = |k: usize| {
            let a = 4.0 * (k as f64 * 0.03).sin();
            let e = 0.05 * a;
            StepInput {
                errors: [e, e, e, 0.0, 0.0, 0.0],
                reference_acceleration_m_s2: a,
                reference_velocity_m_s: 0.0,
            }
        };
        assert_eq!(l.feedforward_weights(), Some([0.0, 0.0]));
        assert_eq!(l.step_with(&input(10)), frozen.command(&input(10).errors));
        for k in 0..3000 {
            l.step_with(&input(k));
            paper.step_with(&input(k));
        }
        let [w_a, w_v] = l.feedforward_weights().unwrap();
        assert!(w_a * sign > 0.05, "sign {sign}: acceleration weight {w_a}");
        assert!(w_a.abs() <= FeedForwardConfig::default().weight_bound);
        assert_eq!(w_v, 0.0, "the velocity rate is 0 by default");
        assert_eq!(paper.feedforward_weights(), None);
    }
}
