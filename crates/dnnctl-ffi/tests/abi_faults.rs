//! Issue 20's C ABI findings, called as C calls them: a model whose training range is upside
//! down is refused at load (it panicked in the first step), an error near `f64::MAX`
//! saturates the command like any large error (it gave 0 with no event), a frozen
//! controller counts its commands at the limit, and the settings JSON refuses an unknown key
//! inside `"rule"` and a key given twice; a NULL `out` is a NULL pointer whatever the model.

use crate::common;

use std::ffi::{c_char, CString};
use std::ptr;

use dnnctl_ffi::*;

fn last_error() -> String {
    let mut buf = vec![0u8; 4096];
    let n = unsafe { dnnctl_last_error(buf.as_mut_ptr().cast::<c_char>(), buf.len()) };
    buf.truncate(n.min(buf.len() - 1));
    String::from_utf8(buf).unwrap()
}

/// `dnnctl_new_from_buffer(model, settings)`: the status, the handle (NULL on failure) and
/// the last error.
fn from_buffer(model: &str, settings: &str) -> (DnnctlStatus, *mut DnnctlController, String) {
    let mut h = ptr::null_mut();
    let s = CString::new(settings).unwrap();
    let status = unsafe { dnnctl_new_from_buffer(model.as_ptr(), model.len(), s.as_ptr(), &mut h) };
    (status, h, last_error())
}

/// A change to a model file's JSON.
type Edit = dyn Fn(&mut serde_json::Value);

/// The test model with `edit` applied to its JSON.
fn edited(edit: impl Fn(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(&common::model_json()).unwrap();
    edit(&mut v);
    v.to_string()
}

#[test]
fn implausible_model_files_are_refused_naming_the_field_and_range() {
    let cases: [(&str, Box<Edit>, &[&str]); 7] = [
        (
            "control rate 0",
            Box::new(|v| v["control_rate_hz"] = serde_json::json!(0.0)),
            &["control_rate_hz is 0", "(0, 1000] Hz"],
        ),
        (
            "control rate 1e9",
            Box::new(|v| v["control_rate_hz"] = serde_json::json!(1e9)),
            &["control_rate_hz is 1e9", "(0, 1000] Hz"],
        ),
        (
            "e_range upside down",
            Box::new(|v| v["axes"][0]["control"]["e_range"] = serde_json::json!([1.0, -1.0])),
            &["axis x", "control.e_range", "[1, -1]", "min < max"],
        ),
        (
            "command limit 1e300",
            Box::new(|v| v["axes"][1]["control"]["command_limit"] = serde_json::json!(1e300)),
            &[
                "axis y",
                "control.command_limit",
                "1e300",
                "(0, 1.0472] rad",
            ],
        ),
        (
            "output scaling 1e308",
            Box::new(|v| v["axes"][2]["output_scaling"]["maximum"] = serde_json::json!([1e308])),
            &["axis z", "output_scaling.maximum[0]", "1e308"],
        ),
        (
            "output scaling min equal to max",
            Box::new(|v| {
                let min = v["axes"][0]["output_scaling"]["minimum"].clone();
                v["axes"][0]["output_scaling"]["maximum"] = min;
            }),
            &["axis x", "output_scaling", "minimum < maximum"],
        ),
        (
            "a fourth axis",
            Box::new(|v| {
                let x = v["axes"][0].clone();
                v["axes"].as_array_mut().unwrap().push(x);
            }),
            &["axes[3].axis", "each axis at most once"],
        ),
    ];
    for (what, edit, needles) in cases {
        let (status, h, err) = from_buffer(&edited(edit), "{}");
        assert_eq!(status, DnnctlStatus::Model, "{what}: {err}");
        assert!(h.is_null(), "{what}");
        assert!(err.contains("<model buffer>"), "{what}: {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: expected {n:?} in {err}");
        }
        assert!(!err.contains("panic"), "{what}: {err}");
    }
}

/// One step of `h` on the error `e` on every axis (rates 0).
fn step(h: *mut DnnctlController, e: f64) -> DnnctlStep {
    let mut out = DnnctlStep::default();
    let (err, rate) = ([e; 3], [0.0; 3]);
    let status =
        unsafe { dnnctl_step_errors(h, err.as_ptr(), rate.as_ptr(), ptr::null(), &mut out) };
    assert_eq!(status, DnnctlStatus::Ok, "{}", last_error());
    out
}

#[test]
fn huge_errors_saturate_and_are_counted_in_both_modes() {
    let model = common::model_json();
    for settings in [r#"{"mode": "frozen"}"#, r#"{"mode": "online"}"#] {
        for e in [1e307, 1.7e308, -1.7e308, f64::MAX] {
            let (status, h, err) = from_buffer(&model, settings);
            assert_eq!(status, DnnctlStatus::Ok, "{err}");
            let s = step(h, e);
            for (axis, u) in s.command.iter().enumerate() {
                assert_eq!(
                    u.abs(),
                    0.35,
                    "{settings}, error {e:e}: axis {axis} commanded {u}, expected the limit"
                );
            }
            assert_eq!(s.saturated, 3, "{settings}, error {e:e}: {s:?}");
            assert_eq!(s.nan_fallback, 0, "{settings}, error {e:e}: {s:?}");
            let mut events = DnnctlEvents::default();
            assert_eq!(unsafe { dnnctl_events(h, &mut events) }, DnnctlStatus::Ok);
            assert_eq!(events.saturated, 3, "{settings}");
            // and it flies on: finite commands within the limit afterwards
            for (err, rate) in common::errors_120s().iter().take(200) {
                let mut out = DnnctlStep::default();
                let status = unsafe {
                    dnnctl_step_errors(h, err.as_ptr(), rate.as_ptr(), ptr::null(), &mut out)
                };
                assert_eq!(status, DnnctlStatus::Ok, "{}", last_error());
                assert!(out.command.iter().all(|u| u.is_finite() && u.abs() <= 0.35));
            }
            unsafe { dnnctl_free(h) };
        }
    }
}

#[test]
fn settings_with_unknown_rule_keys_or_a_key_twice_are_refused() {
    let model = common::model_json();
    for (settings, needle) in [
        (
            r#"{"rule": {"rule": "gradient", "steps": 1, "window": 3}}"#,
            "window",
        ),
        (
            r#"{"rule": {"rule": "quasi_newton", "window": 5, "stepz": 2}}"#,
            "stepz",
        ),
        (
            r#"{"mode": "frozen", "mode": "online"}"#,
            "\"mode\" is given twice",
        ),
        (
            r#"{"rule": {"rule": "gradient", "steps": 1, "steps": 2}}"#,
            "\"steps\" is given twice",
        ),
    ] {
        let (status, h, err) = from_buffer(&model, settings);
        assert_eq!(status, DnnctlStatus::Settings, "{settings}: {err}");
        assert!(h.is_null());
        assert!(
            err.contains(needle),
            "{settings}: expected {needle:?} in {err}"
        );
    }
    let (status, h, err) = from_buffer(&model, r#"{"rule": {"rule": "gradient", "steps": 2}}"#);
    assert_eq!(status, DnnctlStatus::Ok, "{err}");
    unsafe { dnnctl_free(h) };
}

#[test]
fn a_null_out_is_a_null_pointer_before_the_model_is_read() {
    for model in ["{}", "not json", ""] {
        let status = unsafe {
            dnnctl_new_from_buffer(model.as_ptr(), model.len(), ptr::null(), ptr::null_mut())
        };
        assert_eq!(
            status,
            DnnctlStatus::NullPointer,
            "{model:?}: {}",
            last_error()
        );
        assert!(last_error().contains("out is NULL"));
    }
    let path = CString::new("/nonexistent/model.json").unwrap();
    let status = unsafe { dnnctl_new(path.as_ptr(), ptr::null(), ptr::null_mut()) };
    assert_eq!(status, DnnctlStatus::NullPointer);
}
