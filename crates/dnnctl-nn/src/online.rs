//! The online learner (the paper's Algorithm 2) and its frozen counterpart, DNN0.
//!
//! Every control step and per axis: the error history `x = [e0, e1, e2, de0, de1, de2]`
//! comes in; the net gives the command `u`; the fuzzy mapping gives the correction
//! `du` ([`crate::fuzzy`]); the net is updated towards `u + du` on that input; the command
//! sent is `u` clamped to the axis's limit. The update works in scaled-output units on the
//! loss `(y_s - t_s)^2 / 2` of the one new sample.
//!
//! Update rules ([`UpdateRule`]):
//! - `Gradient { steps }`: plain gradient steps on the new sample (the authors' code: up to
//!   10). Each step moves the output by about `lr |dy/dw|^2 du`.
//! - `QuasiNewton`: online L-BFGS (Schraudolph, Yu & Guenter, AISTATS 2007): curvature
//!   pairs `(s, y)` kept across steps, `y` measured on the same sample before and after the
//!   step, damped by `lambda s` so that flat directions cannot blow the step up; the step is
//!   `eta H g` (the first steps, with no pairs yet, are gradient steps of size `lr`).
//!
//! Why a leak and a bound: the rule only ever raises the gains (the prototype found the
//! weights on the error inputs grow like `e^2` while any error remains, and the flight
//! eventually diverges). Each step therefore pulls the weights back towards DNN0's,
//! `w <- w - leak (w - w0)`, and bounds every weight to `w0 +- weight_bound`.
//!
//! Guards, each counted in [`Events`]: a non-finite input holds the last command and skips
//! the update; a non-finite net output (or weights) resets the axis to DNN0 and uses DNN0's
//! command; a saturated command is clamped, and the update is skipped when the correction
//! would push further into the limit (anti-windup).
//!
//! Real-time: [`OnlineController::step`] allocates nothing and runs a bounded amount of
//! arithmetic (a test counts allocations with a counting global allocator).

use serde::Serialize;

use crate::error::NnError;
use crate::fuzzy::FuzzyCorrection;
use crate::model::ModelFile;
use crate::net::{Net, Workspace, INPUTS};

/// How the net is updated on each new sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UpdateRule {
    /// `steps` plain gradient steps of size `lr` (1 to 10).
    Gradient { steps: usize },
    /// Online L-BFGS with `memory` pairs, step size `eta`, curvature damping `lambda`.
    QuasiNewton {
        memory: usize,
        eta: f64,
        lambda: f64,
    },
}

/// Options of the online learner. The defaults come from the prototype's measurements
/// (`lr * alpha` about 7.5e-7, leak 3e-4, scales 1 m and 0.2 m/s); `dnnctl evaluate`
/// is where they are measured again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineConfig {
    /// Correction size as a fraction of the command limit.
    pub alpha: f64,
    /// Gradient step size (scaled-output units).
    pub learning_rate: f64,
    pub rule: UpdateRule,
    /// Pull towards DNN0's weights per step (0 = none).
    pub leak: f64,
    /// Largest allowed `|w - w0|` per weight (infinite = none).
    pub weight_bound: f64,
    /// Override of the fuzzy scales in the model file (E in m, Ed in m/s).
    pub fuzzy_scales: Option<(f64, f64)>,
}

impl Default for OnlineConfig {
    fn default() -> Self {
        OnlineConfig {
            alpha: 0.01,
            learning_rate: 7.5e-5,
            rule: UpdateRule::Gradient { steps: 1 },
            leak: 3e-4,
            weight_bound: 5.0,
            fuzzy_scales: None,
        }
    }
}

impl OnlineConfig {
    fn check(&self) -> Result<(), NnError> {
        let bad = |m: &str| Err(NnError::InvalidConfig(m.to_string()));
        if !(self.alpha >= 0.0 && self.alpha.is_finite()) {
            return bad("alpha must be finite and >= 0");
        }
        if !(self.learning_rate >= 0.0 && self.learning_rate.is_finite()) {
            return bad("learning rate must be finite and >= 0");
        }
        if !(0.0..=1.0).contains(&self.leak) {
            return bad("leak must be in [0, 1]");
        }
        if self.weight_bound.is_nan() || self.weight_bound <= 0.0 {
            return bad("weight bound must be > 0 (infinite for none)");
        }
        match self.rule {
            UpdateRule::Gradient { steps } if !(1..=10).contains(&steps) => {
                bad("gradient steps per control step must be 1 to 10")
            }
            UpdateRule::QuasiNewton {
                memory,
                eta,
                lambda,
            } if memory == 0
                || memory > 64
                || eta.is_nan()
                || eta < 0.0
                || lambda.is_nan()
                || lambda < 0.0 =>
            {
                bad("quasi-Newton: memory 1 to 64, eta and lambda >= 0")
            }
            _ => Ok(()),
        }
    }
}

/// What the guards did, per axis.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Events {
    pub steps: u64,
    /// Updates made.
    pub updates: u64,
    /// Non-finite inputs: last command held, no update.
    pub non_finite_inputs: u64,
    /// Non-finite output or weights: reset to DNN0.
    pub resets: u64,
    /// Commands clamped to the limit.
    pub saturated: u64,
    /// Updates skipped because the correction pushed into the limit.
    pub anti_windup: u64,
    /// Steps where at least one weight hit its bound.
    pub bounded: u64,
    /// Quasi-Newton curvature pairs rejected (`s . y <= 0`).
    pub rejected_pairs: u64,
}

/// The frozen DNN0 controller: the pretrained nets, commands clamped to the limits.
#[derive(Debug, Clone)]
pub struct FrozenController {
    nets: Vec<Net>,
    ws: Vec<Workspace>,
    limits: [f64; 3],
}

/// Looks up axes x, y, z of a model file.
fn three_axes(model: &ModelFile) -> Result<[&crate::model::AxisModel; 3], NnError> {
    let get = |n: &str| {
        model.axis(n).ok_or_else(|| NnError::Shape {
            path: Default::default(),
            message: format!("model has no axis {n}"),
        })
    };
    Ok([get("x")?, get("y")?, get("z")?])
}

impl FrozenController {
    pub fn new(model: &ModelFile) -> Result<FrozenController, NnError> {
        let axes = three_axes(model)?;
        let mut nets = Vec::with_capacity(3);
        for a in axes {
            nets.push(a.to_net(std::path::Path::new(""))?);
        }
        let ws = nets.iter().map(|n| n.workspace()).collect();
        Ok(FrozenController {
            nets,
            ws,
            limits: axes.map(|a| a.control.command_limit),
        })
    }

    /// The commands `[pitch, roll, vertical velocity]` for one control step. No allocation.
    pub fn step(&mut self, inputs: [[f64; INPUTS]; 3]) -> [f64; 3] {
        let mut u = [0.0; 3];
        for a in 0..3 {
            let v = self.nets[a].predict(&inputs[a], &mut self.ws[a]);
            u[a] = if v.is_finite() {
                v.clamp(-self.limits[a], self.limits[a])
            } else {
                0.0
            };
        }
        u
    }
}

/// One axis of the online learner. All buffers are allocated in [`AxisLearner::new`].
#[derive(Debug, Clone)]
pub struct AxisLearner {
    net: Net,
    w: Vec<f64>,
    w0: Vec<f64>,
    grad: Vec<f64>,
    grad2: Vec<f64>,
    dir: Vec<f64>,
    ws: Workspace,
    fuzzy: FuzzyCorrection,
    limit: f64,
    config: OnlineConfig,
    last_command: f64,
    // L-BFGS ring buffer: pairs s_k, y_k (rows of `memory * n`), 1 / (s.y), and the
    // two-loop coefficients.
    s_mem: Vec<f64>,
    y_mem: Vec<f64>,
    rho: Vec<f64>,
    alpha_buf: Vec<f64>,
    pairs: usize,
    head: usize,
    events: Events,
}

impl AxisLearner {
    /// A learner starting from `net` (DNN0).
    pub fn new(
        net: Net,
        fuzzy: FuzzyCorrection,
        command_limit: f64,
        config: OnlineConfig,
    ) -> Result<AxisLearner, NnError> {
        config.check()?;
        let n = net.layout().n_params();
        let memory = match config.rule {
            UpdateRule::QuasiNewton { memory, .. } => memory,
            UpdateRule::Gradient { .. } => 0,
        };
        Ok(AxisLearner {
            w: net.params().to_vec(),
            w0: net.params().to_vec(),
            grad: vec![0.0; n],
            grad2: vec![0.0; n],
            dir: vec![0.0; n],
            ws: net.workspace(),
            net,
            fuzzy,
            limit: command_limit,
            config,
            last_command: 0.0,
            s_mem: vec![0.0; memory * n],
            y_mem: vec![0.0; memory * n],
            rho: vec![0.0; memory],
            alpha_buf: vec![0.0; memory],
            pairs: 0,
            head: 0,
            events: Events::default(),
        })
    }

    pub fn events(&self) -> Events {
        self.events
    }
    /// The current weights.
    pub fn params(&self) -> &[f64] {
        &self.w
    }
    /// Back to DNN0 (weights and curvature memory).
    pub fn reset(&mut self) {
        self.w.copy_from_slice(&self.w0);
        self.pairs = 0;
        self.head = 0;
    }

    /// One control step on this axis: returns the command. No allocation.
    pub fn step(&mut self, x: &[f64; INPUTS]) -> f64 {
        self.events.steps += 1;
        if x.iter().any(|v| !v.is_finite()) {
            self.events.non_finite_inputs += 1;
            return self.last_command;
        }
        let xs = self.net.scale_input(x);
        let mut ys = self.net.layout().forward(&self.w, &xs, &mut self.ws);
        let mut u = self.net.unscale_output(ys);
        if !u.is_finite() {
            self.events.resets += 1;
            self.reset();
            ys = self.net.layout().forward(&self.w, &xs, &mut self.ws);
            u = self.net.unscale_output(ys);
            if !u.is_finite() {
                return self.last_command;
            }
        }
        let command = u.clamp(-self.limit, self.limit);
        let du = self.fuzzy.du(x[0], x[3]);
        let saturated = command != u;
        if saturated {
            self.events.saturated += 1;
        }
        // Anti-windup: no learning that pushes a saturated command further out.
        if saturated && du * u > 0.0 {
            self.events.anti_windup += 1;
        } else if du != 0.0 {
            let ts = self.net.scale_output(u + du);
            self.update(&xs, ys, ts);
        }
        self.after_update();
        self.last_command = command;
        command
    }

    fn update(&mut self, xs: &[f64; INPUTS], ys: f64, ts: f64) {
        self.events.updates += 1;
        let layout = self.net.layout();
        let lr = self.config.learning_rate;
        match self.config.rule {
            UpdateRule::Gradient { steps } => {
                let mut y = ys;
                for k in 0..steps {
                    if k > 0 {
                        y = layout.forward(&self.w, xs, &mut self.ws);
                    }
                    layout.backward(&self.w, &mut self.ws, y - ts, &mut self.grad);
                    for (w, g) in self.w.iter_mut().zip(&self.grad) {
                        *w -= lr * g;
                    }
                }
            }
            UpdateRule::QuasiNewton { eta, lambda, .. } => {
                layout.backward(&self.w, &mut self.ws, ys - ts, &mut self.grad);
                let step = if self.pairs == 0 { lr } else { eta };
                lbfgs_direction(
                    &mut self.dir,
                    &self.grad,
                    &self.s_mem,
                    &self.y_mem,
                    &self.rho,
                    &mut self.alpha_buf,
                    self.pairs,
                    self.head,
                );
                for (w, d) in self.w.iter_mut().zip(&self.dir) {
                    *w -= step * d;
                }
                // Curvature on the same sample: y = g(w_new) - g(w_old) + lambda s.
                let y1 = layout.forward(&self.w, xs, &mut self.ws);
                layout.backward(&self.w, &mut self.ws, y1 - ts, &mut self.grad2);
                let n = self.w.len();
                let m = self.rho.len();
                let row = self.head * n;
                let (mut sy, mut yy) = (0.0, 0.0);
                for i in 0..n {
                    let s = -step * self.dir[i];
                    let yv = self.grad2[i] - self.grad[i] + lambda * s;
                    self.s_mem[row + i] = s;
                    self.y_mem[row + i] = yv;
                    sy += s * yv;
                    yy += yv * yv;
                }
                if sy > 1e-12 * yy.max(f64::MIN_POSITIVE) && sy.is_finite() {
                    self.rho[self.head] = 1.0 / sy;
                    self.head = (self.head + 1) % m;
                    self.pairs = (self.pairs + 1).min(m);
                } else {
                    self.events.rejected_pairs += 1;
                }
            }
        }
    }

    /// Leak towards DNN0, the weight bound, and the non-finite check.
    fn after_update(&mut self) {
        let (leak, bound) = (self.config.leak, self.config.weight_bound);
        let mut hit = false;
        let mut finite = true;
        for (w, w0) in self.w.iter_mut().zip(&self.w0) {
            let mut d = (*w - w0) * (1.0 - leak);
            if d > bound {
                d = bound;
                hit = true;
            } else if d < -bound {
                d = -bound;
                hit = true;
            }
            *w = w0 + d;
            finite &= w.is_finite();
        }
        if hit {
            self.events.bounded += 1;
        }
        if !finite {
            self.events.resets += 1;
            self.reset();
        }
    }
}

/// `dir = H g` by the L-BFGS two-loop recursion over the `pairs` newest stored pairs (ring
/// buffer rows, newest at `head - 1`), the initial matrix the identity scaled by
/// `s.y / y.y` of the newest pair; plain `g` with no pairs.
#[allow(clippy::too_many_arguments)]
fn lbfgs_direction(
    dir: &mut [f64],
    grad: &[f64],
    s_mem: &[f64],
    y_mem: &[f64],
    rho: &[f64],
    alpha_buf: &mut [f64],
    pairs: usize,
    head: usize,
) {
    let n = dir.len();
    let m = rho.len();
    dir.copy_from_slice(grad);
    if pairs == 0 {
        return;
    }
    let idx = |k: usize| (head + m - 1 - k) % m; // k = 0: newest
    for k in 0..pairs {
        let j = idx(k);
        let a = rho[j] * dot(&s_mem[j * n..(j + 1) * n], dir);
        alpha_buf[j] = a;
        for (d, yv) in dir.iter_mut().zip(&y_mem[j * n..(j + 1) * n]) {
            *d -= a * yv;
        }
    }
    let newest = idx(0);
    let yn = &y_mem[newest * n..(newest + 1) * n];
    let gamma = 1.0 / (rho[newest] * dot(yn, yn));
    for d in dir.iter_mut() {
        *d *= gamma;
    }
    for k in (0..pairs).rev() {
        let j = idx(k);
        let b = rho[j] * dot(&y_mem[j * n..(j + 1) * n], dir);
        let c = alpha_buf[j] - b;
        for (d, sv) in dir.iter_mut().zip(&s_mem[j * n..(j + 1) * n]) {
            *d += c * sv;
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The online DNN for the three axes, starting from DNN0.
#[derive(Debug, Clone)]
pub struct OnlineController {
    axes: [AxisLearner; 3],
}

impl OnlineController {
    /// From a model file (axes x, y, z, each with its sign, limit and fuzzy scales).
    pub fn new(model: &ModelFile, config: &OnlineConfig) -> Result<OnlineController, NnError> {
        let axes = three_axes(model)?;
        let mk = |a: &crate::model::AxisModel| -> Result<AxisLearner, NnError> {
            let net = a.to_net(std::path::Path::new(""))?;
            let (e, ed) = config
                .fuzzy_scales
                .unwrap_or((a.control.fuzzy_e_scale, a.control.fuzzy_edot_scale));
            if !(e > 0.0 && ed > 0.0) {
                return Err(NnError::InvalidConfig("fuzzy scales must be > 0".into()));
            }
            let fuzzy = FuzzyCorrection {
                e_scale: e,
                edot_scale: ed,
                sign: a.control.sign,
                command_limit: a.control.command_limit,
                alpha: config.alpha,
            };
            AxisLearner::new(net, fuzzy, a.control.command_limit, *config)
        };
        Ok(OnlineController {
            axes: [mk(axes[0])?, mk(axes[1])?, mk(axes[2])?],
        })
    }

    /// One 10 ms control step: per axis the inputs `[e0, e1, e2, de0, de1, de2]` in, the
    /// commands `[pitch, roll, vertical velocity]` out. No allocation.
    pub fn step(&mut self, axis_inputs: [[f64; INPUTS]; 3]) -> [f64; 3] {
        [
            self.axes[0].step(&axis_inputs[0]),
            self.axes[1].step(&axis_inputs[1]),
            self.axes[2].step(&axis_inputs[2]),
        ]
    }

    pub fn events(&self) -> [Events; 3] {
        [
            self.axes[0].events(),
            self.axes[1].events(),
            self.axes[2].events(),
        ]
    }

    pub fn axis(&self, i: usize) -> Option<&AxisLearner> {
        self.axes.get(i)
    }

    /// All axes back to DNN0.
    pub fn reset(&mut self) {
        self.axes.iter_mut().for_each(|a| a.reset());
    }
}
