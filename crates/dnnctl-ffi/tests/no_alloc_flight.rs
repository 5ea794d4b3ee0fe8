//! A closed-loop control step allocates nothing: the simulator (`dnnctl_sim::sim::Stepper`,
//! the loop `simulate` runs, with wind, gusts and latency on) and the online controller of
//! three axes (`dnnctl_online::NetController`, the default learner), stepped for many
//! control steps after a warm-up, under the counting global allocator of this crate's
//! test binary (`tests/tests.rs`). Only this thread's allocations are counted (the test
//! harness's threads, and the other tests of the binary, allocate at any time).

use crate::common;
use crate::counting;

use std::path::Path;

use dnnctl_online::{NetController, Settings};
use dnnctl_sim::sim::{SimConfig, Stepper};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape};
use dnnctl_sim::wind::Disturbances;

/// Control steps before counting (the command queue fills to the latency's length), and
/// counted.
const WARM_UP_STEPS: usize = 100;
const COUNTED_STEPS: usize = 2_000;

#[test]
fn the_simulator_and_the_online_controller_step_without_allocating() {
    let config = SimConfig {
        duration_s: 30.0,
        disturbances: Disturbances {
            drag_n_s_per_m: 0.2,
            wind_mean_m_s: [0.3, 0.2, 0.0],
            gust_std_m_s: 0.15,
            gust_time_constant_s: 5.0,
            ..Disturbances::default()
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
        2.0,
    )
    .unwrap();
    let model = common::model_json();
    let mut controller =
        NetController::from_slice(model.as_bytes(), Path::new("<test>"), Settings::default())
            .unwrap();
    let mut run = Stepper::new(&config, &circle).unwrap();
    let mut step = |run: &mut Stepper| {
        let obs = run.observe(&circle).expect("the flight is still on");
        let command = controller.step_errors(&obs.error_m, &obs.error_rate_m_s);
        run.send(&obs, command.commands, 0.0);
        run.advance(&mut |_| {});
    };
    for _ in 0..WARM_UP_STEPS {
        step(&mut run);
    }
    let allocations = counting::counted(|| {
        for _ in 0..COUNTED_STEPS {
            step(std::hint::black_box(&mut run));
        }
    });
    assert_eq!(
        allocations, 0,
        "allocations in {COUNTED_STEPS} control steps"
    );
    assert_eq!(run.flight().steps.len(), WARM_UP_STEPS + COUNTED_STEPS);
    assert!(counting::counter_works());
}
