//! The C ABI called as C calls it: the same commands as the Rust controller bit for bit on a
//! 120 s sequence of errors (frozen and online, from errors and from states), the learnt
//! weights written and read back, and every kind of bad input answered with its status and a
//! message, never a crash.

use crate::common;

use std::ffi::{c_char, CString};
use std::path::Path;
use std::ptr;

use dnnctl_ffi::*;
use dnnctl_online::controller::{Measured, Reference};
use dnnctl_online::{Mode, NetController, Settings};

fn c(s: &str) -> CString {
    CString::new(s).unwrap()
}

fn last_error() -> String {
    let mut buf = vec![0u8; 2048];
    let n = unsafe { dnnctl_last_error(buf.as_mut_ptr().cast::<c_char>(), buf.len()) };
    buf.truncate(n.min(buf.len() - 1));
    String::from_utf8(buf).unwrap()
}

fn model_file(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("dnn0.json");
    std::fs::write(&path, common::model_json()).unwrap();
    path
}

fn new(path: &Path, settings: &str) -> *mut DnnctlController {
    let mut h = ptr::null_mut();
    let (p, s) = (c(path.to_str().unwrap()), c(settings));
    let status = unsafe { dnnctl_new(p.as_ptr(), s.as_ptr(), &mut h) };
    assert_eq!(status, DnnctlStatus::Ok, "{}", last_error());
    h
}

#[test]
fn the_abi_commands_what_the_rust_controller_does_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let path = model_file(dir.path());
    let errors = common::errors_120s();
    for (mode, settings) in [
        (Mode::Frozen, r#"{"mode": "frozen"}"#),
        (Mode::Online, r#"{"mode": "online"}"#),
        (
            Mode::Online,
            r#"{"rule": {"rule": "quasi_newton", "window": 10}, "normalize": true}"#,
        ),
    ] {
        let rust_settings = Settings::from_json(settings).unwrap();
        assert_eq!(rust_settings.mode, mode);
        let mut rust = NetController::load(&path, rust_settings).unwrap();
        let h = new(&path, settings);
        let mut saturated = 0;
        for (e, de) in &errors {
            let mut step = DnnctlStep::default();
            let status =
                unsafe { dnnctl_step_errors(h, e.as_ptr(), de.as_ptr(), ptr::null(), &mut step) };
            assert_eq!(status, DnnctlStatus::Ok);
            let want = rust.checked_step_errors(e, de, None).unwrap();
            assert_eq!(
                step.command.map(f64::to_bits),
                want.commands.map(f64::to_bits)
            );
            assert_eq!(step.saturated as u64, want.events.saturated);
            saturated += step.saturated as u64;
        }
        let mut events = DnnctlEvents::default();
        assert_eq!(unsafe { dnnctl_events(h, &mut events) }, DnnctlStatus::Ok);
        assert_eq!(events.saturated, saturated);
        assert_eq!(events.saturated, rust.events().saturated);
        if mode == Mode::Online {
            assert!(
                rust.drift() > 0.0,
                "{settings}: the online DNN learnt nothing"
            );
        }
        // The learnt weights, written and read back.
        let saved = dir.path().join("learned.json");
        let saved_c = c(saved.to_str().unwrap());
        assert_eq!(
            unsafe { dnnctl_save_weights(h, saved_c.as_ptr()) },
            DnnctlStatus::Ok
        );
        let back = dnnctl_nn::model::ModelFile::load(&saved).unwrap();
        assert_eq!(back, rust.learned_model());
        // After a reset, the same as a fresh controller.
        assert_eq!(unsafe { dnnctl_reset(h) }, DnnctlStatus::Ok);
        let mut fresh = NetController::load(&path, rust_settings).unwrap();
        let (e, de) = errors[500];
        let mut step = DnnctlStep::default();
        unsafe { dnnctl_step_errors(h, e.as_ptr(), de.as_ptr(), ptr::null(), &mut step) };
        assert_eq!(step.command, fresh.step_errors(&e, &de).commands);
        unsafe { dnnctl_free(h) };
    }
}

#[test]
fn a_step_from_states_rotates_into_the_heading_like_the_rust_one() {
    let dir = tempfile::tempdir().unwrap();
    let path = model_file(dir.path());
    let mut rust = NetController::load(&path, Settings::default()).unwrap();
    let h = new(&path, "{}");
    let acc = [0.1, 0.2, 0.0];
    for (k, (e, de)) in common::errors_120s().iter().enumerate().take(3000) {
        let yaw = 0.001 * k as f64;
        let measured = Measured {
            position_m: [1.0, -2.0, 1.5],
            velocity_m_s: [0.1, 0.0, -0.1],
            yaw_rad: yaw,
        };
        let reference = Reference {
            position_m: [1.0 + e[0], -2.0 + e[1], 1.5 + e[2]],
            velocity_m_s: [0.1 + de[0], de[1], -0.1 + de[2]],
            acceleration_m_s2: Some(acc),
        };
        let mut step = DnnctlStep::default();
        let m = &measured;
        let r = &reference;
        let status = unsafe {
            dnnctl_step(
                h,
                m.position_m.as_ptr(),
                m.velocity_m_s.as_ptr(),
                yaw,
                r.position_m.as_ptr(),
                r.velocity_m_s.as_ptr(),
                acc.as_ptr(),
                &mut step,
            )
        };
        assert_eq!(status, DnnctlStatus::Ok);
        let want = rust.step(&measured, &reference).unwrap();
        assert_eq!(
            step.command.map(f64::to_bits),
            want.commands.map(f64::to_bits)
        );
    }
    unsafe { dnnctl_free(h) };
}

/// The status and message of making a controller from `model` (a path).
fn new_fails(model: &Path, settings: Option<&str>) -> (DnnctlStatus, String) {
    let mut h = ptr::null_mut();
    let p = c(model.to_str().unwrap());
    let s = settings.map(c);
    let status = unsafe {
        dnnctl_new(
            p.as_ptr(),
            s.as_ref().map_or(ptr::null(), |s| s.as_ptr()),
            &mut h,
        )
    };
    assert!(h.is_null(), "no handle on failure");
    (status, last_error())
}

#[test]
fn bad_models_and_settings_get_their_status_and_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let good = model_file(dir.path());
    let text = std::fs::read_to_string(&good).unwrap();
    let write = |name: &str, body: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, body).unwrap();
        p
    };
    let missing = dir.path().join("missing.json");
    let malformed = write("malformed.json", &text[..text.len() / 2]);
    let other_version = write(
        "v2.json",
        &text.replacen("\"format_version\": 1", "\"format_version\": 2", 1),
    );
    let no_z = {
        let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
        m["axes"].as_array_mut().unwrap().pop();
        write("no_z.json", &m.to_string())
    };
    let cases: [(&Path, Option<&str>, DnnctlStatus, &[&str]); 8] = [
        (&missing, None, DnnctlStatus::Io, &["missing.json"]),
        (
            &malformed,
            None,
            DnnctlStatus::Model,
            &["malformed.json", "line"],
        ),
        (
            &other_version,
            None,
            DnnctlStatus::FormatVersion,
            &["v2.json", "2"],
        ),
        (&no_z, None, DnnctlStatus::Model, &["no_z.json", "axis z"]),
        (&good, Some("{"), DnnctlStatus::Settings, &["settings"]),
        (
            &good,
            Some(r#"{"rate": 1}"#),
            DnnctlStatus::Settings,
            &["unknown key \"rate\"", "learning_rate"],
        ),
        (
            &good,
            Some(r#"{"learning_rate": -1}"#),
            DnnctlStatus::Settings,
            &["learning_rate -1", "0 to 1"],
        ),
        (
            &good,
            Some(r#"{"scales": [1, 1000]}"#),
            DnnctlStatus::Settings,
            &["scales 1000"],
        ),
    ];
    for (model, settings, status, needles) in cases {
        let (got, message) = new_fails(model, settings);
        assert_eq!(got, status, "{model:?} {settings:?}: {message}");
        for n in needles {
            assert!(
                message.contains(n),
                "{model:?} {settings:?}: {message:?} lacks {n:?}"
            );
        }
    }
    // The buffer form: the same checks.
    let mut h = ptr::null_mut();
    let half = &text.as_bytes()[..100];
    let status = unsafe { dnnctl_new_from_buffer(half.as_ptr(), half.len(), ptr::null(), &mut h) };
    assert_eq!(status, DnnctlStatus::Model);
    assert!(last_error().contains("<model buffer>"));
    let status = unsafe { dnnctl_new_from_buffer(text.as_ptr(), text.len(), ptr::null(), &mut h) };
    assert_eq!(status, DnnctlStatus::Ok);
    unsafe { dnnctl_free(h) };
    // A path that is not UTF-8.
    let bad = CString::new(vec![b'm', 0xff, b'.', b'j']).unwrap();
    let status = unsafe { dnnctl_new(bad.as_ptr(), ptr::null(), &mut h) };
    assert_eq!(status, DnnctlStatus::InvalidUtf8);
}

#[test]
fn nan_inputs_are_refused_and_change_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = model_file(dir.path());
    let h = new(&path, "{}");
    let mut fresh = NetController::load(&path, Settings::default()).unwrap();
    let (e, de) = ([0.2, -0.1, 0.05], [0.0, 0.3, 0.0]);
    let mut step = DnnctlStep {
        command: [7.0; 3],
        ..DnnctlStep::default()
    };
    for (bad_e, bad_de, needle) in [
        ([f64::NAN, 0.0, 0.0], de, "error_m[x] is NaN"),
        (e, [0.0, 0.0, f64::INFINITY], "error_rate_m_s[z] is inf"),
    ] {
        let status = unsafe {
            dnnctl_step_errors(h, bad_e.as_ptr(), bad_de.as_ptr(), ptr::null(), &mut step)
        };
        assert_eq!(status, DnnctlStatus::NonFiniteInput);
        assert!(last_error().contains(needle), "{}", last_error());
        assert_eq!(step.command, [7.0; 3], "outputs untouched on failure");
    }
    let acc = [0.0, f64::NAN, 0.0];
    let status = unsafe { dnnctl_step_errors(h, e.as_ptr(), de.as_ptr(), acc.as_ptr(), &mut step) };
    assert_eq!(status, DnnctlStatus::NonFiniteInput);
    let p = [0.0; 3];
    let status = unsafe {
        dnnctl_step(
            h,
            p.as_ptr(),
            p.as_ptr(),
            f64::NAN,
            p.as_ptr(),
            p.as_ptr(),
            ptr::null(),
            &mut step,
        )
    };
    assert_eq!(status, DnnctlStatus::NonFiniteInput);
    assert!(last_error().contains("yaw_rad is NaN"), "{}", last_error());
    // Nothing changed: the first good step is a fresh controller's first step.
    let status = unsafe { dnnctl_step_errors(h, e.as_ptr(), de.as_ptr(), ptr::null(), &mut step) };
    assert_eq!(status, DnnctlStatus::Ok);
    assert_eq!(step.command, fresh.step_errors(&e, &de).commands);
    unsafe { dnnctl_free(h) };
}

#[test]
fn null_pointers_are_refused_by_every_function() {
    let dir = tempfile::tempdir().unwrap();
    let path = model_file(dir.path());
    let null = ptr::null_mut::<DnnctlController>();
    let v = [0.0; 3];
    let mut step = DnnctlStep::default();
    let mut events = DnnctlEvents::default();
    let file = c("out.json");
    let statuses = unsafe {
        [
            dnnctl_step(
                null,
                v.as_ptr(),
                v.as_ptr(),
                0.0,
                v.as_ptr(),
                v.as_ptr(),
                ptr::null(),
                &mut step,
            ),
            dnnctl_step_errors(null, v.as_ptr(), v.as_ptr(), ptr::null(), &mut step),
            dnnctl_events(null, &mut events),
            dnnctl_restart(null),
            dnnctl_reset(null),
            dnnctl_save_weights(null, file.as_ptr()),
            dnnctl_new(ptr::null(), ptr::null(), &mut ptr::null_mut()),
            dnnctl_new_from_buffer(ptr::null(), 0, ptr::null(), &mut ptr::null_mut()),
        ]
    };
    for (i, s) in statuses.iter().enumerate() {
        assert_eq!(*s, DnnctlStatus::NullPointer, "call {i}");
    }
    assert!(last_error().contains("NULL"));
    let h = new(&path, "{}");
    let p = c(path.to_str().unwrap());
    let statuses = unsafe {
        [
            dnnctl_new(p.as_ptr(), ptr::null(), ptr::null_mut()),
            dnnctl_step_errors(h, ptr::null(), v.as_ptr(), ptr::null(), &mut step),
            dnnctl_step_errors(h, v.as_ptr(), v.as_ptr(), ptr::null(), ptr::null_mut()),
            dnnctl_step(
                h,
                v.as_ptr(),
                ptr::null(),
                0.0,
                v.as_ptr(),
                v.as_ptr(),
                ptr::null(),
                &mut step,
            ),
            dnnctl_events(h, ptr::null_mut()),
            dnnctl_save_weights(h, ptr::null()),
        ]
    };
    for (i, s) in statuses.iter().enumerate() {
        assert_eq!(*s, DnnctlStatus::NullPointer, "call {i} on a live handle");
    }
    // Writing weights where no file can be: an I/O status naming the path.
    let dir_as_file = c(dir.path().to_str().unwrap());
    assert_eq!(
        unsafe { dnnctl_save_weights(h, dir_as_file.as_ptr()) },
        DnnctlStatus::Io
    );
    assert!(
        last_error().contains(dir.path().to_str().unwrap()),
        "{}",
        last_error()
    );
    unsafe {
        dnnctl_free(h);
        dnnctl_free(null);
    }
    // A zero-length buffer still reports the message's length.
    assert!(unsafe { dnnctl_last_error(ptr::null_mut(), 0) } > 0);
}

#[test]
fn a_call_rate_other_than_the_model_s_is_refused_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let old = model_file(dir.path());
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&old).unwrap()).unwrap();
    m["control_rate_hz"] = 50.0.into();
    let at_50 = dir.path().join("at_50.json");
    std::fs::write(&at_50, m.to_string()).unwrap();
    // Declared at the model's rate (within 5 %), or not declared: a controller.
    for (model, settings) in [
        (&at_50, r#"{"control_rate_hz": 50}"#),
        (&at_50, r#"{"control_rate_hz": 49.9}"#),
        (&at_50, "{}"),
        (&old, r#"{"control_rate_hz": 100}"#),
    ] {
        unsafe { dnnctl_free(new(model, settings)) };
    }
    // Another rate: refused, the message naming both rates and where the model's comes from.
    let cases: [(&Path, &str, &[&str]); 3] = [
        (
            &at_50,
            r#"{"control_rate_hz": 100}"#,
            &["trained at 50 Hz (its control_rate_hz)", "at 100 Hz"],
        ),
        (
            &old,
            r#"{"control_rate_hz": 50}"#,
            &["100 Hz (the paper's, assumed", "at 50 Hz"],
        ),
        (
            &at_50,
            r#"{"control_rate_hz": 0}"#,
            &["control_rate_hz 0 is out of range"],
        ),
    ];
    for (model, settings, needles) in cases {
        let (status, message) = new_fails(model, Some(settings));
        assert_eq!(status, DnnctlStatus::Settings, "{settings}: {message}");
        for n in needles {
            assert!(message.contains(n), "{settings}: {message:?} lacks {n:?}");
        }
    }
}
