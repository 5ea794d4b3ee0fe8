//! The experiment engine of dnnctl: what the paper's experiments do, as functions of typed
//! settings, with no command line in them.
//!
//! - [`evaluate`]: PID, DNN0, the online DNN and three reference rows (the PID tuned to the
//!   limit by [`tune_pid`], the PID with feed-forward, and the tuned PID with feed-forward of
//!   the reference ahead, [`preview_pid`]) flown on the same trajectories with the
//!   same noise seeds, and the report ([`Evaluation`], set up by an [`EvaluateConfig`]).
//! - [`seeds`]: the pretrain-seed study, several DNN0s with both learners, flown as evaluate
//!   flies ([`flying`]), with its table.
//! - [`robustness`]: the seed study's controllers in every disturbance [`scenario`] (wind,
//!   gusts, mass, a payload step), tabulated per minute, with the return times after a
//!   change.
//! - [`shadow`]: shadow mode, a real log's recorded errors fed through DNN0 and the online
//!   learner, open loop; and a log's reference as a trajectory to fly again.
//! - [`zcommand`]: the refusal of a model whose z net commands another kind (vertical
//!   velocity, thrust) than the vehicle flown or the log replayed.
//! - [`identify`]: the vehicle fitted from flight logs (by `dnnctl-ident`), validated in the
//!   simulator, with its report.
//! - Beside them: DNN0 loaded for flying ([`NetControllers`]), the command limits a model
//!   stores ([`limits`]), a reference trajectory from CSV ([`reference`]), the online weights
//!   saved ([`save_online`]), a simulated flight as a log ([`flight_log`]), a long flight of
//!   the online DNN watched step by step, its learnt terms against their bounds ([`watch`]).
//!
//! It is a library, not part of the `dnnctl` binary, so that the experiments can be tested
//! on their own and run by other front ends (the C ABI and the Python module fly the same
//! controllers) without clap. The binary parses options into these settings, checks output
//! paths before any work, draws the progress bars (through [`Progress`]) and prints; every
//! error here is a [`LabError`].
//!
//! Jobs (flights, PID gain pairs) run in parallel on at most [`Runner::threads`] threads;
//! their results are kept in job order, so every output is the same on any machine. A run of
//! several studies (`dnnctl reproduce`) flies each flight they have in common once
//! ([`shared_flights`]).
//!
//! ```no_run
//! use dnnctl_lab::{EvaluateConfig, Evaluation, Route, Runner};
//! use dnnctl_online::{Mode, Settings};
//! use dnnctl_sim::pid::PidGains;
//! use dnnctl_sim::sim::SimConfig;
//!
//! # fn main() -> Result<(), dnnctl_lab::LabError> {
//! let config = EvaluateConfig {
//!     name: "paper".into(),
//!     reports: "reports".into(),
//!     model: "models/dnn0.json".into(),
//!     route: Route::PaperTestSet,
//!     repetitions: 5,
//!     hover_s: 5.0,
//!     scored_s: 60.0,
//!     sim: SimConfig::default(),
//!     vehicle: "the built-in vehicle".into(),
//!     control_rate_given: false,
//!     pid: PidGains::default(),
//!     learner: Settings { mode: Mode::Online, ..Settings::default() },
//!     learner_options: serde_json::json!({}),
//!     mcap: false,
//!     save_online: None,
//!     scenario: None,
//!     tune_cache: None,
//! };
//! let runner = Runner::silent();
//! let evaluation = Evaluation::prepare(config)?;
//! let tuned = evaluation.tune(runner)?;
//! let flights = evaluation.fly(tuned, runner)?;
//! let written = evaluation.write(flights)?;
//! print!("{}", written.table);
//! # Ok(())
//! # }
//! ```

pub mod error;
pub mod evaluate;
pub mod flight_log;
pub mod flying;
pub mod identify;
pub mod limits;
pub mod nets;
pub mod parallel;
pub mod preview_pid;
pub mod progress;
/// The reference CSV reader, in dnnctl-sim since the C library reads the same files.
pub use dnnctl_sim::reference_csv as reference;
pub mod robustness;
pub mod save_online;
pub mod scenario;
pub mod seeds;
pub mod shadow;
pub mod shared_flights;
pub mod tune_cache;
pub mod watch;
pub mod zcommand;

pub use error::{LabError, Result};
pub use evaluate::{EvaluateConfig, Evaluation, Route};
pub use flying::{tune_pid, Column};
pub use nets::NetControllers;
pub use parallel::Runner;
pub use preview_pid::Tuned;
pub use progress::{Bar, Progress, Silent, Stage};
pub use scenario::Scenario;
pub use shared_flights::{ScopedShares, SharedFlights};
pub use tune_cache::TuneCache;
