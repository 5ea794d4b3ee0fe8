//! The learner beyond the paper (`"learner": "ff"`, `evaluate --learner ff`) through the C
//! ABI (issue 22 item 4): a closed-loop flight stepped through the ABI as a ROS node would
//! (the motion-capture samples into the velocity estimator, the trajectory sampled at t and
//! at t + `dnnctl_preview_s`, `dnnctl_step_ahead`, the command back into the simulator)
//! commands what `evaluate`'s controller (`dnnctl_lab::NetControllers`) commands in
//! `simulate`, bit for bit, frozen and online; the learnt feed-forward weights and bias are
//! saved with the net's and a controller made from the file starts from them; bad settings
//! and bad reference inputs are answered with a status and a message.

use crate::common;
use crate::node_loop;

use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::ptr::{null, null_mut};

use dnnctl_ffi::*;
use dnnctl_lab::NetControllers;
use dnnctl_online::feedforward::mean_acceleration;
use dnnctl_online::Settings;
use dnnctl_sim::controller::{Controller, Observation};
use dnnctl_sim::paper::CENTRE_M;
use dnnctl_sim::sim::{mean_position_error_m, simulate, SimConfig};
use dnnctl_sim::trajectory::{BuiltIn, Plane, Shape};

/// The paper's slow circle after a 2 s hover, in the ABI's trajectory JSON.
const CIRCLE: &str = r#"{"trajectory": "circle", "radius_m": 1, "speed_m_s": 1, "hover_s": 2}"#;
const HOVER_S: f64 = 2.0;
const DURATION_S: f64 = 12.0;
const SEED: u64 = 3;
const FF: &str = r#"{"learner": "ff"}"#;

fn message() -> String {
    let mut buf = vec![0u8; 1024];
    let n = unsafe { dnnctl_last_error(buf.as_mut_ptr().cast(), buf.len()) };
    String::from_utf8_lossy(&buf[..n.min(1023)]).into_owned()
}

fn model(dir: &Path) -> PathBuf {
    let path = dir.join("dnn0.json");
    std::fs::write(&path, common::model_json()).unwrap();
    path
}

fn c(s: &str) -> CString {
    CString::new(s).unwrap()
}

fn controller(model: &Path, settings: &str) -> *mut DnnctlController {
    let (path, settings) = (c(model.to_str().unwrap()), c(settings));
    let mut h = null_mut();
    let s = unsafe { dnnctl_new(path.as_ptr(), settings.as_ptr(), &mut h) };
    assert_eq!(s, DnnctlStatus::Ok, "{}", message());
    h
}

/// What a flight through the ABI commanded, its MAE and the controller's events.
struct AbiFlight {
    commands: Vec<[f64; 3]>,
    mae_m: f64,
    events: DnnctlEvents,
}

/// Flies the circle with `ctl` through the ABI as a node does (see the module docs).
fn fly_through_the_abi(ctl: *mut DnnctlController) -> AbiFlight {
    unsafe {
        let (mut preview_s, mut window_s) = (f64::NAN, f64::NAN);
        assert_eq!(dnnctl_preview_s(ctl, &mut preview_s), DnnctlStatus::Ok);
        assert_eq!(
            dnnctl_acceleration_window_s(ctl, &mut window_s),
            DnnctlStatus::Ok
        );
        let mut flight = node_loop::fly_as_a_node(CIRCLE, DURATION_S, SEED, |tick| {
            let now = node_loop::sample(tick.trajectory, tick.t_s);
            let mut ahead = node_loop::sample(tick.trajectory, tick.t_s + preview_s);
            if window_s > 0.0 {
                // The mean acceleration over the window, from the velocities at its ends.
                let t_s = tick.t_s + preview_s;
                let early = node_loop::sample(tick.trajectory, t_s - window_s / 2.0);
                let late = node_loop::sample(tick.trajectory, t_s + window_s / 2.0);
                ahead.acceleration_m_s2 =
                    mean_acceleration(early.velocity_m_s, late.velocity_m_s, window_s);
            }
            let mut out = DnnctlStep::default();
            let s = dnnctl_step_ahead(
                ctl,
                tick.latest.position_m.as_ptr(),
                tick.velocity_m_s.as_ptr(),
                tick.latest.euler_rad[2],
                now.position_m.as_ptr(),
                now.velocity_m_s.as_ptr(),
                ahead.velocity_m_s.as_ptr(),
                ahead.acceleration_m_s2.as_ptr(),
                &mut out,
            );
            assert_eq!(s, DnnctlStatus::Ok, "{}", message());
            out.command
        });
        let mut events = DnnctlEvents::default();
        assert_eq!(dnnctl_events(ctl, &mut events), DnnctlStatus::Ok);
        AbiFlight {
            commands: std::mem::take(&mut flight.commands),
            mae_m: flight.mae_m,
            events,
        }
    }
}

/// A controller that keeps the commands of the one it wraps.
struct Recording<C> {
    inner: C,
    commands: Vec<[f64; 3]>,
}

impl<C: Controller> Controller for Recording<C> {
    fn command(&mut self, obs: &Observation) -> [f64; 3] {
        let u = self.inner.command(obs);
        self.commands.push(u);
        u
    }
}

/// The same flight as `evaluate` flies it: `NetControllers` with the settings of
/// `settings_json` (the CLI's `--learner ff` are the same, `dnnctl` unit tests), `simulate`.
fn fly_as_evaluate(
    model: &Path,
    settings_json: &str,
    online: bool,
) -> (Vec<[f64; 3]>, f64, [u64; 3]) {
    let settings = Settings::from_json(settings_json).unwrap();
    let nets = NetControllers::load(model, settings).unwrap();
    let shape = Shape::Circle {
        radius_m: 1.0,
        speed_m_s: 1.0,
    };
    let trajectory = BuiltIn::new(shape, Plane::Xy, CENTRE_M, HOVER_S).unwrap();
    let config = SimConfig {
        duration_s: HOVER_S + DURATION_S,
        seed: SEED,
        ..SimConfig::default()
    };
    let inner = if online {
        nets.online(&trajectory)
    } else {
        nets.frozen()
    };
    let mut ctl = Recording {
        inner,
        commands: Vec::new(),
    };
    let flight = simulate(&config, &trajectory, &mut ctl, &mut |_| {}).unwrap();
    let mae = mean_position_error_m(&flight, HOVER_S).unwrap();
    let e = ctl.inner.events();
    let events = ["nan_fallback", "rollback", "saturated"].map(|k| e[k]);
    (ctl.commands, mae, events)
}

fn assert_same_flight(model: &Path, settings: &str, online: bool) -> *mut DnnctlController {
    let ctl = controller(model, settings);
    let abi = fly_through_the_abi(ctl);
    let (want, mae, events) = fly_as_evaluate(model, settings, online);
    assert_eq!(abi.commands.len(), want.len());
    assert!(want.len() > 1000, "{} steps", want.len());
    for (k, (a, b)) in abi.commands.iter().zip(&want).enumerate() {
        assert_eq!(
            a.map(f64::to_bits),
            b.map(f64::to_bits),
            "step {k}: {a:?} vs {b:?}"
        );
    }
    assert_eq!(abi.mae_m.to_bits(), mae.to_bits(), "{} vs {mae}", abi.mae_m);
    let e = abi.events;
    assert_eq!([e.nan_fallback, e.rollback, e.saturated], events);
    ctl
}

fn learned_terms(path: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(path).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["axes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["learned"].clone())
        .collect()
}

#[test]
fn the_ff_learner_through_the_abi_flies_evaluates_flight_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let model = model(dir.path());
    let frozen = assert_same_flight(&model, r#"{"learner": "ff", "mode": "frozen"}"#, false);
    let online = assert_same_flight(&model, FF, true);
    // Not a flight that ignored the reference ahead: the feed-forward learnt on x and y.
    let saved = dir.path().join("learned.json");
    let p = c(saved.to_str().unwrap());
    unsafe {
        assert_eq!(dnnctl_save_weights(online, p.as_ptr()), DnnctlStatus::Ok);
        dnnctl_free(frozen);
        dnnctl_free(online);
    }
    let terms = learned_terms(&saved);
    for (axis, t) in terms.iter().take(2).enumerate() {
        let w = t["feedforward_weights"][0].as_f64().unwrap();
        assert!(w.abs() > 1e-3, "axis {axis}: {t}");
    }
    // The default bias is on every axis (on x and y at a 25th of z's rate, issue 22 wind).
    for t in &terms {
        assert!(t["bias"].is_f64(), "a bias on every axis: {t}");
    }
    // Saved, loaded (as `evaluate --model` loads it), saved again: the same terms, so the
    // learner starts from them.
    let again = controller(&saved, FF);
    let resaved = dir.path().join("again.json");
    let p = c(resaved.to_str().unwrap());
    unsafe {
        assert_eq!(dnnctl_save_weights(again, p.as_ptr()), DnnctlStatus::Ok);
        dnnctl_free(again);
    }
    assert_eq!(learned_terms(&resaved), terms);
    NetControllers::load(&saved, Settings::from_json(FF).unwrap()).unwrap();
}

/// The paper's learner and DNN0 take `dnnctl_step_ahead` too (they ignore the reference
/// ahead): its commands are `dnnctl_step`'s.
#[test]
fn every_learner_takes_the_step_ahead() {
    let dir = tempfile::tempdir().unwrap();
    let model = model(dir.path());
    for settings in ["{}", r#"{"mode": "frozen"}"#] {
        let (a, b) = (controller(&model, settings), controller(&model, settings));
        let mut preview_s = f64::NAN;
        unsafe {
            assert_eq!(dnnctl_preview_s(a, &mut preview_s), DnnctlStatus::Ok);
            assert_eq!(preview_s, 0.0);
            let mut window_s = f64::NAN;
            assert_eq!(
                dnnctl_acceleration_window_s(a, &mut window_s),
                DnnctlStatus::Ok
            );
            assert_eq!(window_s, 0.0);
            for (k, (e, de)) in common::errors_120s().iter().take(500).enumerate() {
                let (p, v, zero) = ([0.0; 3], [0.0; 3], [0.0; 3]);
                let r = [e[0], e[1], e[2]];
                let rv = [de[0], de[1], de[2]];
                let (mut x, mut y) = (DnnctlStep::default(), DnnctlStep::default());
                let ahead = [1.0, -2.0, 0.5];
                let s = dnnctl_step_ahead(
                    a,
                    p.as_ptr(),
                    v.as_ptr(),
                    0.3,
                    r.as_ptr(),
                    rv.as_ptr(),
                    ahead.as_ptr(),
                    ahead.as_ptr(),
                    &mut x,
                );
                assert_eq!(s, DnnctlStatus::Ok);
                let s = dnnctl_step(
                    b,
                    p.as_ptr(),
                    v.as_ptr(),
                    0.3,
                    r.as_ptr(),
                    rv.as_ptr(),
                    zero.as_ptr(),
                    &mut y,
                );
                assert_eq!(s, DnnctlStatus::Ok);
                assert_eq!(x, y, "{settings} step {k}");
            }
            dnnctl_free(a);
            dnnctl_free(b);
        }
    }
}

#[test]
fn bad_ff_settings_are_refused_with_a_status_and_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let model = model(dir.path());
    let path = c(model.to_str().unwrap());
    let cases = [
        (
            r#"{"learner": "ff", "feedforward": {"preview_s": 5}}"#,
            "feedforward.preview_s 5",
        ),
        (
            r#"{"learner": "ff", "feedforward": {"rate": 1}}"#,
            "unknown field `rate`",
        ),
        (r#"{"feedforward": {}}"#, "give \"learner\": \"ff\""),
        (r#"{"learner": "ff", "bias": {"rate": 3}}"#, "bias.rate 3"),
        (r#"{"learner": 1}"#, "learner:"),
    ];
    for (settings, needle) in cases {
        let s = c(settings);
        let mut h = null_mut();
        let status = unsafe { dnnctl_new(path.as_ptr(), s.as_ptr(), &mut h) };
        assert_eq!(status, DnnctlStatus::Settings, "{settings}");
        assert!(h.is_null());
        assert!(message().contains(needle), "{settings}: {}", message());
    }
}

#[test]
fn bad_reference_inputs_are_refused_and_change_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let model = model(dir.path());
    let (ctl, fresh) = (controller(&model, FF), controller(&model, FF));
    let (p, v, r, rv) = ([0.1; 3], [0.0; 3], [0.3, -0.2, 0.1], [0.5; 3]);
    let (av, aa) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    let nan = [0.0, f64::NAN, 0.0];
    let mut out = DnnctlStep::default();
    unsafe {
        let step = |h, av: *const f64, aa: *const f64, out: *mut DnnctlStep| {
            dnnctl_step_ahead(
                h,
                p.as_ptr(),
                v.as_ptr(),
                0.0,
                r.as_ptr(),
                rv.as_ptr(),
                av,
                aa,
                out,
            )
        };
        let s = step(ctl, null(), aa.as_ptr(), &mut out);
        assert_eq!(s, DnnctlStatus::NullPointer);
        assert!(message().contains("ahead_velocity_m_s (world frame) is NULL"));
        let s = step(ctl, av.as_ptr(), nan.as_ptr(), &mut out);
        assert_eq!(s, DnnctlStatus::NonFiniteInput);
        assert!(
            message().contains("ahead_acceleration_m_s2[y] is NaN"),
            "{}",
            message()
        );
        let s = step(ctl, av.as_ptr(), aa.as_ptr(), null_mut());
        assert_eq!(s, DnnctlStatus::NullPointer);
        let s = step(null_mut(), av.as_ptr(), aa.as_ptr(), &mut out);
        assert_eq!(s, DnnctlStatus::NullPointer);
        let s = dnnctl_step_errors_ahead(
            ctl,
            nan.as_ptr(),
            rv.as_ptr(),
            av.as_ptr(),
            aa.as_ptr(),
            &mut out,
        );
        assert_eq!(s, DnnctlStatus::NonFiniteInput);
        assert!(message().contains("error_m[y] is NaN"), "{}", message());
        // The steps without the reference ahead would learn from a reference at rest.
        let s = dnnctl_step(
            ctl,
            p.as_ptr(),
            v.as_ptr(),
            0.0,
            r.as_ptr(),
            rv.as_ptr(),
            null(),
            &mut out,
        );
        assert_eq!(s, DnnctlStatus::InvalidInput);
        assert!(
            message().contains("call dnnctl_step_ahead"),
            "{}",
            message()
        );
        let s = dnnctl_step_errors(ctl, r.as_ptr(), rv.as_ptr(), null(), &mut out);
        assert_eq!(s, DnnctlStatus::InvalidInput);
        assert!(
            message().contains("call dnnctl_step_errors_ahead"),
            "{}",
            message()
        );
        assert_eq!(dnnctl_preview_s(ctl, null_mut()), DnnctlStatus::NullPointer);
        let mut preview_s = 0.0;
        assert_eq!(
            dnnctl_preview_s(null_mut(), &mut preview_s),
            DnnctlStatus::NullPointer
        );
        assert_eq!(
            dnnctl_acceleration_window_s(ctl, null_mut()),
            DnnctlStatus::NullPointer
        );
        assert_eq!(
            dnnctl_acceleration_window_s(null_mut(), &mut preview_s),
            DnnctlStatus::NullPointer
        );
        // Nothing changed: the next good step is a fresh controller's first.
        let (mut a, mut b) = (DnnctlStep::default(), DnnctlStep::default());
        assert_eq!(
            step(ctl, av.as_ptr(), aa.as_ptr(), &mut a),
            DnnctlStatus::Ok
        );
        assert_eq!(
            step(fresh, av.as_ptr(), aa.as_ptr(), &mut b),
            DnnctlStatus::Ok
        );
        assert_eq!(a, b);
        let mut events = DnnctlEvents::default();
        assert_eq!(dnnctl_events(ctl, &mut events), DnnctlStatus::Ok);
        dnnctl_free(ctl);
        dnnctl_free(fresh);
    }
}

#[test]
fn a_model_with_unusable_learned_terms_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&common::model_json()).unwrap();
    v["axes"][1]["learned"] = serde_json::json!({"bias": 1e300});
    let path = dir.path().join("bad.json");
    std::fs::write(&path, v.to_string()).unwrap();
    let (p, s) = (c(path.to_str().unwrap()), c(FF));
    let mut h = null_mut();
    let status = unsafe { dnnctl_new(p.as_ptr(), s.as_ptr(), &mut h) };
    assert_eq!(status, DnnctlStatus::Model);
    assert!(
        message().contains("axis y: learned.bias is 1e300"),
        "{}",
        message()
    );
}
