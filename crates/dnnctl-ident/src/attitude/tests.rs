//! The attitude fit's unit tests: the loops of `simulate` recovered by the scan and the
//! refinement, with and without the known rate limit.

use super::*;

/// A 30 s segment at 100 Hz whose attitude is `truth`'s response (on SO(3)) to two
/// multi-sine tilt commands of up to 0.4 rad, yaw 0.
fn segment(truth: &Loops) -> Segment {
    let period = 0.01;
    let n = 3000;
    let t_s: Vec<f64> = (0..n).map(|k| k as f64 * period).collect();
    let command = t_s
        .iter()
        .map(|t| {
            [
                0.3 * (1.1 * t).sin() + 0.1 * (3.7 * t).sin(),
                0.25 * (0.8 * t + 1.0).sin() + 0.1 * (2.9 * t).sin(),
                0.0,
            ]
        })
        .collect();
    let mut s = Segment {
        t_s,
        position_m: vec![[0.0; 3]; n],
        attitude_rad: vec![[0.0; 3]; n],
        command,
        reference_m: Vec::new(),
    };
    let sim = simulate(&s, truth, period);
    s.attitude_rad = sim.iter().map(|a| [a[0], a[1], 0.0]).collect();
    s
}

fn truth() -> Loops {
    Loops {
        latency_s: 0.03,
        known: Known {
            tau_s: 0.02,
            max_rate_rad_s: f64::INFINITY,
        },
        wn: [4.0, 4.5],
        zeta: [0.5, 0.6],
    }
}

#[test]
fn the_attitude_error_is_the_angle_difference_for_small_angles() {
    let r = rotation_from_euler(0.01, -0.02, 0.3);
    let rd = rotation_from_euler(0.0, 0.0, 0.3);
    let e = attitude_error(&rd, &r);
    assert!((e[0] - 0.01).abs() < 1e-3 && (e[1] + 0.02).abs() < 1e-3 && e[2].abs() < 1e-3);
}

#[test]
fn the_refinement_recovers_a_loop_from_two_steps_off() {
    let t = truth();
    let s = segment(&t);
    let start = Loops {
        latency_s: 0.05,
        wn: [4.2, 4.3],
        zeta: [0.55, 0.55],
        ..t.clone()
    };
    let (m, e, iterations) = refine(std::slice::from_ref(&s), &start, 0.01);
    assert!(e < 1e-6 && iterations > 1, "error {e} after {iterations}");
    assert!((m.latency_s - t.latency_s).abs() < 1e-3, "{m:?}");
    for i in 0..2 {
        assert!((m.wn[i] / t.wn[i] - 1.0).abs() < 1e-2, "{m:?}");
        assert!((m.zeta[i] / t.zeta[i] - 1.0).abs() < 1e-2, "{m:?}");
    }
}

/// A loop that hits its body-rate limit at two command steps (0.4 rad for 2 s, as at the
/// end of a hover; the multi-sine alone stays below it) is recovered with the limit known,
/// and fitted low without it (as the Crazyflie file's was, docs/vehicles.md).
#[test]
fn the_known_rate_limit_is_in_the_model() {
    let mut t = truth();
    t.known.max_rate_rad_s = 0.8;
    let mut s = segment(&t);
    for (k, c) in s.command.iter_mut().enumerate() {
        if (1000..1200).contains(&k) || (2000..2200).contains(&k) {
            c[0] += 0.4;
        }
    }
    let sim = simulate(&s, &t, 0.01);
    s.attitude_rad = sim.iter().map(|a| [a[0], a[1], 0.0]).collect();
    let worst = |known: Known| {
        let f = fit(std::slice::from_ref(&s), 0.01, known).unwrap();
        f.axes
            .iter()
            .zip([1, 0])
            .map(|(a, i)| (a.natural_frequency_rad_s / t.wn[i] - 1.0).abs())
            .fold(0.0, f64::max)
    };
    let with = worst(t.known);
    assert!(with < 0.02, "with the limit: wn off by {with}");
    let without = worst(Known {
        max_rate_rad_s: f64::INFINITY,
        ..t.known
    });
    assert!(
        without > 0.05,
        "without the limit: wn off by only {without}"
    );
}

#[test]
fn fit_finds_the_latency_and_loops_of_a_tilting_vehicle() {
    let t = truth();
    let f = fit(&[segment(&t)], 0.01, t.known).unwrap();
    assert!((f.latency_s - t.latency_s).abs() < 2e-3, "{}", f.latency_s);
    // AXES order: pitch (body y), roll (body x).
    for (a, i) in f.axes.iter().zip([1, 0]) {
        assert!(
            (a.natural_frequency_rad_s / t.wn[i] - 1.0).abs() < 0.02,
            "{a:?}"
        );
        assert!((a.damping_ratio / t.zeta[i] - 1.0).abs() < 0.02, "{a:?}");
    }
}
