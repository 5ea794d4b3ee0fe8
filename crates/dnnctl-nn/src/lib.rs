//! Per-axis feed-forward nets for dnnctl: the DNN0 of Sarabakha & Kayacan (ICRA 2019) and
//! what trains and runs it.
//!
//! - [`inputs`]: the nets' six inputs `[e_k, e_k-1, e_k-2, edot_k, edot_k-1, edot_k-2]`,
//!   built in one place for ingest, the controllers and the figures.
//! - [`net`]: the net (6 inputs, scaling, hidden tanh layers, linear output, unscaling) and
//!   its allocation-free single-sample forward and backward passes.
//! - [`batch`]: the batch loss and gradient, the hot loop of pretraining (blocked
//!   structure-of-arrays, SIMD with run-time CPU dispatch, a fast accurate [`tanh`]).
//! - [`train`]: pretraining, as the paper (via OpenNN) does it: normalized squared error,
//!   random-search initialization, BFGS with a More-Thuente line search (argmin),
//!   validation on held-out segments; three axes in parallel.
//! - [`model`]: the JSON model file, written atomically, checked on load ([`param_check`]:
//!   no parameter non-finite or absurdly large; [`plausible`]: the command limit, ranges,
//!   scaling and fuzzy scales inside what `pretrain` writes, one entry per axis).
//! - [`rate`]: the control rate a model was trained at (stored in the file, 100 Hz when
//!   not) and the check that a log or caller steps it at that rate.
//! - [`zcommand`]: what the z net commands (a vertical velocity or a thrust; stored in the
//!   file, inferred from the training z range when not).
//! - [`scaling`]: OpenNN's scaling layers.
//! - [`robust`]: the outliers of a command series (robust quantile fences and a plausible
//!   bound), which `ingest` drops and `pretrain` leaves out of training and limits.
//!
//! The online learner (Algorithm 2) and the fuzzy rule base live in `dnnctl-online`, which
//! builds on this crate's single-sample passes.
//!
//! The crate takes plain data (slices of rows), not files: the dataset reader lives in
//! `dnnctl-logs`, and the CLI joins the two. Everything random is seeded (ChaCha8), so the
//! same seed and data give the same model file, byte for byte.
//!
//! ```
//! use dnnctl_nn::train::{train_axis, AxisData, TrainConfig};
//! // A PID-like target: u = 2 e0 + 0.6 de0.
//! let inputs: Vec<[f64; 6]> = (0..400)
//!     .map(|i| {
//!         let t = i as f64 * 0.05;
//!         [t.sin(), (t - 0.05).sin(), (t - 0.1).sin(), t.cos(), (t - 0.05).cos(), (t - 0.1).cos()]
//!     })
//!     .collect();
//! let targets: Vec<f64> = inputs.iter().map(|x| 2.0 * x[0] + 0.6 * x[3]).collect();
//! let segments: Vec<u32> = (0..400).map(|i| i / 100).collect();
//! let data = AxisData { name: "x", inputs: &inputs, targets: &targets, segments: &segments };
//! let config = TrainConfig { max_iterations: 200, ..TrainConfig::default() };
//! let trained = train_axis(&data, &config, 0, None).unwrap();
//! assert!(trained.record.train_nse < 1e-3);
//! let mut ws = trained.net.workspace();
//! let u = trained.net.predict(&inputs[10], &mut ws);
//! assert!((u - targets[10]).abs() < 0.1);
//! ```

pub mod batch;
pub mod error;
pub mod inputs;
pub mod model;
pub mod net;
pub mod param_check;
pub mod plausible;
pub mod rate;
pub mod robust;
pub mod scaling;
pub mod tanh;
pub mod train;
pub mod zcommand;

pub use error::NnError;
pub use model::{AxisModel, ControlMeta, ModelFile};
pub use net::{Layout, Net, Workspace, INPUTS, INPUT_NAMES};
pub use scaling::{Scaling, ScalingMethod};
pub use tanh::tanh;
pub use train::{
    train_axes, train_axis, AxisData, AxisTraining, InputOutlierRecord, Optimizer, OutlierRecord,
    Progress, ProgressFn, Termination, TrainConfig, TrainingRecord,
};
