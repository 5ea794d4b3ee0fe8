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

/// The C steps themselves allocate nothing either: `dnnctl_step_errors` (the default
/// learner) and `dnnctl_step_ahead` (`"learner": "ff"`, the reference ahead), called from a
/// warmed-up handle over the 120 s errors sequence, the ff learner with states built from
/// it (measured and reference ahead in the world frame). Their input names are fixed
/// strings, formatted only into an error message.
#[test]
fn the_c_steps_allocate_nothing() {
    use dnnctl_ffi::{
        dnnctl_free, dnnctl_new_from_buffer, dnnctl_step_ahead, dnnctl_step_errors, DnnctlStatus,
        DnnctlStep,
    };
    use std::ffi::CString;
    use std::ptr::{null, null_mut};

    let model = common::model_json();
    let errors = common::errors_120s();
    let handle = |settings: Option<&CString>| {
        let mut h = null_mut();
        let s = settings.map_or(null(), |s| s.as_ptr());
        let status = unsafe { dnnctl_new_from_buffer(model.as_ptr(), model.len(), s, &mut h) };
        assert_eq!(status, DnnctlStatus::Ok);
        h
    };
    let online = handle(None);
    let ff = handle(Some(&CString::new(r#"{"learner": "ff"}"#).unwrap()));
    let step = |k: usize| {
        let (e, de) = &errors[k % errors.len()];
        let mut out = DnnctlStep::default();
        let zero = [0.0; 3];
        let reference = [1.0, 2.0, 3.0];
        let position = [
            reference[0] - e[0],
            reference[1] - e[1],
            reference[2] - e[2],
        ];
        let velocity = [-de[0], -de[1], -de[2]];
        unsafe {
            let s = dnnctl_step_errors(online, e.as_ptr(), de.as_ptr(), null(), &mut out);
            assert_eq!(s, DnnctlStatus::Ok);
            let s = dnnctl_step_ahead(
                ff,
                position.as_ptr(),
                velocity.as_ptr(),
                0.0,
                reference.as_ptr(),
                zero.as_ptr(),
                zero.as_ptr(),
                zero.as_ptr(),
                &mut out,
            );
            assert_eq!(s, DnnctlStatus::Ok);
        }
    };
    for k in 0..WARM_UP_STEPS {
        step(k);
    }
    let allocations = counting::counted(|| {
        for k in WARM_UP_STEPS..WARM_UP_STEPS + COUNTED_STEPS {
            step(std::hint::black_box(k));
        }
    });
    unsafe {
        dnnctl_free(online);
        dnnctl_free(ff);
    }
    assert_eq!(allocations, 0, "allocations in {COUNTED_STEPS} C steps");
    assert!(counting::counter_works());
}
