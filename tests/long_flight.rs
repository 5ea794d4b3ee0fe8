//! The learner beyond the paper over 300 s in the harshest disturbance scenario (issue 22:
//! "300 s flights in every scenario bounded"): the fast circle in 6 m/s of wind, where the
//! pitch sits at its limit much of each lap, watched at every control step
//! ([`dnnctl_lab::watch`]). One flight (under a second of CPU) on the suite's DNN0.
//!
//! The limits, against what was measured (`docs/experiments.md`, issue 22, 300 s): no
//! rollback or fallback fired in any of 270 flights of 300 s (10 DNN0s, 9 scenarios, 3
//! trajectories); the largest weight drift was 0.07 (this flight 0.02) against the bound of
//! 10, 0.99 with 100 times the learning rate; the tilt bias peaked at 0.85 of its bound
//! (this flight 0.79); the last minute here is 0.27 of the second (the tilt bias still
//! building up), never above 1.37 of it elsewhere. Run with other settings (once, by hand)
//! it fails with 100 times the learning rate (drift 1.49) and with a tilt bias rate of 0.1
//! (the x bias pinned at its bound), and passes with no leak (drift 0.07) and with no tilt
//! bias (bounded, though 3.7 m off the circle): it guards boundedness, not the error. (Those
//! numbers are of the tilt bias at 0.002 with the bound 0.8; at the default since 2026-12-22,
//! 0.02 with the bound 1, 20 DNN0s' 540 flights of 300 s fired no guard, drifted at most 0.004
//! and held the tilt bias at most at 0.77 of its bound, `docs/experiments.md`, issue 22, the
//! tilt bias beside the window.)

use dnnctl_lab::watch::fly_watched;
use dnnctl_lab::{NetControllers, Scenario};
use dnnctl_online::settings::Learner;
use dnnctl_sim::sim::SimConfig;

use crate::util::model;

const HOVER_S: f64 = 5.0;

#[test]
fn the_ff_learner_stays_bounded_for_300_s_in_6_m_s_of_wind() {
    let nets = NetControllers::load(&model(), Learner::Ff.defaults()).unwrap();
    let base = SimConfig {
        duration_s: HOVER_S + 300.0,
        ..SimConfig::default()
    };
    let config = Scenario::Wind(6).apply(&base, HOVER_S);
    let test_set = dnnctl_lab::flying::paper_test_set(HOVER_S).unwrap();
    let (_, fast_circle) = &test_set[1];
    let w = fly_watched(&config, HOVER_S, fast_circle.as_ref(), &nets).unwrap();
    let seen = format!("{w:?}");
    assert!(w.finished(), "{seen}");
    assert_eq!(w.minute_mae_m.len(), 5, "{seen}");
    let guards = w.events.rollback + w.events.nan_fallback;
    assert!(guards <= 10, "guards fired {guards} times: {seen}");
    // Seven times the largest drift of any 300 s flight measured; 100 times the learning
    // rate crosses it.
    assert!(w.peak_drift < 0.5, "weights drift from DNN0: {seen}");
    for (axis, peak) in w.peak_bias_fraction.iter().enumerate() {
        let peak = peak.unwrap_or_else(|| panic!("axis {axis} has no bias: {seen}"));
        assert!(peak < 0.95, "axis {axis}'s bias at its bound: {seen}");
    }
    let (second, last) = (w.minute_mae_m[1], w.minute_mae_m[4]);
    assert!(
        last <= 1.5 * second,
        "last minute {last} m, second {second} m: {seen}"
    );
}
