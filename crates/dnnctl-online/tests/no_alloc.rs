//! The control step allocates nothing: the counting global allocator of `counting/`, in
//! this test binary, counting only on the thread that asks.

use crate::common;
use crate::counting;

use common::{pid_like_net, setup};
use dnnctl_online::learner::{LearnerConfig, UpdateRule};
use dnnctl_online::Controllers;

#[test]
fn a_control_step_of_three_axes_allocates_nothing() {
    let setups = [setup(1.0), setup(-1.0), setup(1.0)];
    for (rule, feedforward) in [
        (UpdateRule::Gradient { steps: 10 }, None),
        (UpdateRule::QuasiNewton { window: 10 }, None),
        (
            UpdateRule::Gradient { steps: 1 },
            Some(dnnctl_online::FeedForwardConfig::default()),
        ),
    ] {
        let nets = [pid_like_net(1), pid_like_net(2), pid_like_net(3)];
        let mut online = Controllers::online(
            nets,
            &setups,
            LearnerConfig {
                rule,
                feedforward,
                ..LearnerConfig::default()
            },
        );
        let mut frozen =
            Controllers::frozen([pid_like_net(1), pid_like_net(2), pid_like_net(3)], &setups);
        let inputs = [
            [0.1, 0.1, 0.1, 0.2, 0.2, 0.2],
            [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2],
            [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0],
        ];
        online.step(&inputs);
        let with_reference = inputs.map(|errors| dnnctl_online::learner::StepInput {
            errors,
            reference_acceleration_m_s2: 3.0,
            reference_velocity_m_s: 1.0,
        });
        let allocations = counting::counted(|| {
            for _ in 0..1000 {
                std::hint::black_box(online.step(std::hint::black_box(&inputs)));
                std::hint::black_box(online.step_with(std::hint::black_box(&with_reference)));
                std::hint::black_box(frozen.step(std::hint::black_box(&inputs)));
            }
        });
        assert_eq!(allocations, 0, "{rule:?}");
        assert!(counting::counter_works());
    }
}
