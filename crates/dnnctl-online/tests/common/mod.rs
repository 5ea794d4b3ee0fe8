//! A small PID-like DNN0 for the tests: a 6-6 net whose weights are set so that it is close
//! to linear (`u ~ kp e0 + kd de0` in a small range), with min-max scaling fitted on a grid.

use dnnctl_nn::net::{Layout, Net};
use dnnctl_nn::scaling::{Scaling, ScalingMethod};
use dnnctl_online::learner::AxisSetup;

pub fn pid_like_net(seed: u64) -> Net {
    let layout = Layout::new(&[6, 6]).unwrap();
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut rand = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.6
    };
    let params: Vec<f64> = (0..layout.n_params()).map(|_| rand()).collect();
    let rows = 2000;
    let input = |r: usize, c: usize| {
        (((r * 31 + c * 17) % 200) as f64 / 100.0 - 1.0) * if c < 3 { 1.0 } else { 2.0 }
    };
    let input_scaling = Scaling::fit(ScalingMethod::MinimumMaximum, rows, 6, input);
    let output_scaling = Scaling::fit(ScalingMethod::MinimumMaximum, rows, 1, |r, _| {
        ((r % 200) as f64 / 100.0 - 1.0) * 0.4
    });
    Net::new(layout, params, input_scaling, output_scaling).unwrap()
}

pub fn setup(sign: f64) -> AxisSetup {
    AxisSetup {
        control_sign: sign,
        command_limit: 0.44,
        error_scale_m: 1.0,
        error_rate_scale_m_s: 0.2,
        error_range_m: None,
        error_rate_range_m_s: None,
        linear_beyond_range: false,
    }
}
