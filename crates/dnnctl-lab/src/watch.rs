//! A flight of the online DNN watched at every control step: its MAE per minute, the
//! guards' counts, and the largest excursion of each learnt term against its bound (the
//! net's weights from DNN0's, the adaptive bias, the feed-forward weights).
//!
//! Why: "a long flight stays bounded" (issue 22) is a claim about the whole flight, not its
//! end. A report keeps the guards' counts and `--save-online` the weights at the end; a
//! drift that peaks mid-flight and comes back, or a bias pinned at its bound (the
//! projection holding it, the disturbance not compensated), shows only here. The flight is
//! the one [`crate::flying::fly`] flies (the same controller, the same simulator), so its
//! MAE is the report's.

use dnnctl_online::learner::Events;
use dnnctl_sim::controller::{Controller, Observation};
use dnnctl_sim::sim::{simulate, Flight, StopReason};
use dnnctl_sim::trajectory::Trajectory;
use serde::Serialize;

use crate::error::Result;
use crate::nets::{NetController, NetControllers};

/// The length of the windows [`Watched::minute_mae_m`] is over, s.
pub const MINUTE_S: f64 = 60.0;

/// What a watched flight did.
#[derive(Debug, Clone, Serialize)]
pub struct Watched {
    /// MAE of each whole minute after the hover, m (a last part minute is left out).
    pub minute_mae_m: Vec<f64>,
    /// The guards' counts over the flight.
    pub events: Events,
    /// Why the flight ended (`finished`, or out of the box, crashed, diverged).
    pub stop: String,
    /// Largest distance of any weight from DNN0's at any step, and its bound (the learner's
    /// `weight_bound`: an update beyond it is rolled back).
    pub peak_drift: f64,
    pub weight_bound: f64,
    /// Per axis, the largest `|bias|` at any step over its bound (`bound * command limit`):
    /// 1 means it was pinned at the bound; `None`: the axis has no bias.
    pub peak_bias_fraction: [Option<f64>; 3],
    /// The bias at the end of the flight, command units (rad, rad, m/s).
    pub final_bias: [Option<f64>; 3],
    /// Per axis, the largest feed-forward weight magnitude at any step over its bound;
    /// `None`: no feed-forward.
    pub peak_ff_fraction: [Option<f64>; 3],
}

impl Watched {
    /// Whether the flight flew its whole duration.
    pub fn finished(&self) -> bool {
        self.stop == StopReason::Finished.to_string()
    }
}

/// The online DNN with the peaks of its learnt terms recorded after every step.
struct Watcher<'t> {
    net: NetController<'t>,
    bias_bounds: [f64; 3],
    ff_bound: f64,
    peak_drift: f64,
    peak_bias: [Option<f64>; 3],
    peak_ff: [Option<f64>; 3],
}

/// The larger of `peak` and `value` where `value` is known.
fn raise(peak: Option<f64>, value: Option<f64>) -> Option<f64> {
    match (peak, value) {
        (Some(p), Some(v)) => Some(p.max(v)),
        (p, v) => p.or(v),
    }
}

impl Watcher<'_> {
    fn record(&mut self) {
        self.peak_drift = self.peak_drift.max(self.net.drift());
        let terms = self.net.learned_terms();
        for (axis, t) in terms.iter().enumerate() {
            let bias = t.and_then(|t| t.bias);
            let bias = bias.map(|b| b.abs() / self.bias_bounds[axis]);
            self.peak_bias[axis] = raise(self.peak_bias[axis], bias);
            let ff = t.and_then(|t| t.feedforward_weights);
            let ff = ff.map(|[a, v]| a.abs().max(v.abs()) / self.ff_bound);
            self.peak_ff[axis] = raise(self.peak_ff[axis], ff);
        }
    }
}

impl Controller for Watcher<'_> {
    fn command(&mut self, obs: &Observation) -> [f64; 3] {
        let u = self.net.command(obs);
        self.record();
        u
    }
}

/// The MAE of each whole minute after `hover_s` (the report's error: the distance between
/// the reference and the true position).
pub fn minute_mae_m(flight: &Flight, hover_s: f64) -> Vec<f64> {
    let mut sums: Vec<(f64, usize)> = Vec::new();
    for s in &flight.steps {
        let t = s.t_s - hover_s;
        if t < 0.0 {
            continue;
        }
        let minute = (t / MINUTE_S).floor() as usize;
        if sums.len() <= minute {
            sums.resize(minute + 1, (0.0, 0));
        }
        let d: f64 = (0..3)
            .map(|i| (s.truth.position_m[i] - s.reference.position_m[i]).powi(2))
            .sum();
        sums[minute].0 += d.sqrt();
        sums[minute].1 += 1;
    }
    // The last step stands for the control period after it.
    let period_s = match flight.steps.as_slice() {
        [a, b, ..] => b.t_s - a.t_s,
        _ => 0.0,
    };
    let flown_s = flight
        .steps
        .last()
        .map_or(0.0, |s| s.t_s + period_s - hover_s);
    let whole = (flown_s / MINUTE_S + 1e-6).floor() as usize;
    sums.truncate(whole);
    sums.iter().map(|(sum, n)| sum / *n as f64).collect()
}

/// Flies `trajectory` (scored after `hover_s`) with the online DNN of `nets` under `config`,
/// watching it at every control step.
pub fn fly_watched(
    config: &dnnctl_sim::sim::SimConfig,
    hover_s: f64,
    trajectory: &dyn Trajectory,
    nets: &NetControllers,
) -> Result<Watched> {
    let net = nets.online(trajectory);
    let learner = net.settings().learner;
    let bias_bound = learner.bias.map_or(f64::INFINITY, |b| b.bound);
    let limits = nets.command_limits();
    let mut watcher = Watcher {
        net,
        bias_bounds: limits.map(|l| bias_bound * l),
        ff_bound: learner
            .feedforward
            .map_or(f64::INFINITY, |f| f.weight_bound),
        peak_drift: 0.0,
        peak_bias: [None; 3],
        peak_ff: [None; 3],
    };
    watcher.record();
    let flight = simulate(config, trajectory, &mut watcher, &mut |_| {})?;
    Ok(Watched {
        minute_mae_m: minute_mae_m(&flight, hover_s),
        events: watcher.net.guard_counts(),
        stop: flight.stop.to_string(),
        peak_drift: watcher.peak_drift,
        weight_bound: learner.weight_bound,
        peak_bias_fraction: watcher.peak_bias,
        final_bias: watcher.net.learned_terms().map(|t| t.and_then(|t| t.bias)),
        peak_ff_fraction: watcher.peak_ff,
    })
}
