//! The DNN0 model file (`models/dnn0.json`): everything needed to run the three nets and
//! the online learner, in plain JSON that any program can read.
//!
//! Layout (format version 1):
//! ```json
//! { "format": "dnnctl-dnn0", "format_version": 1, "dataset_sha256": "...", "seed": 0,
//!   "control_rate_hz": 100.0, "z_command": "vertical_velocity",
//!   "axes": [ { "axis": "x", "inputs": ["e0","e1","e2","de0","de1","de2"],
//!               "hidden": [6, 6], "activation": "tanh",
//!               "input_scaling": { "method": "minimum_maximum", "minimum": [..], "maximum": [..] },
//!               "output_scaling": { "method": "minimum_maximum", "minimum": [..], "maximum": [..] },
//!               "layers": [ { "weights": [[..6..] x6], "biases": [..6..] }, .., { "weights": [[..6..]], "biases": [b] } ],
//!               "control": { "sign": 1.0, "command_limit": 0.35, "e_range": [lo, hi], ... },
//!               "training": { ... },
//!               "learned": { "feedforward_weights": [w_a, w_v], "bias": b } } ] }
//! ```
//! `learned` (optional, absent from DNN0 files) is what an online learner learnt beside the
//! net's weights, written when its weights are saved: the feed-forward weights and the
//! adaptive bias of the learner beyond the paper, each only when the learner has it. A
//! learner with that term starts from it; a frozen DNN0 and a learner without it ignore it.
//! `weights[j][i]` connects input `i` of the layer to its neuron `j`; the net computes
//! `scale -> tanh(W1 x + b1) -> ... -> W_out h + b_out -> unscale`, the scaling layers as
//! in [`crate::scaling`].
//!
//! The file holds no wall-clock time, so the same seed and data give the same bytes
//! (`serde_json` prints floats shortest-round-trip, deterministically). It is written to a
//! temporary file in the target folder and renamed over the target: a reader never sees
//! half a file. Loading checks the format version first (a clear error names it), then
//! every shape.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::NnError;
use crate::net::{Layout, Net, INPUTS, INPUT_NAMES};
use crate::scaling::Scaling;
use crate::train::TrainingRecord;

/// The `format` string of a DNN0 model file.
pub const FORMAT: &str = "dnnctl-dnn0";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// What the controller needs to know about an axis beyond the net: from the dataset
/// manifest (sign, ranges, command limit) and the fuzzy scales.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControlMeta {
    /// +1 when raising the command lowers the error (x/pitch, z), -1 otherwise (y/roll).
    pub sign: f64,
    /// Largest command magnitude the vehicle accepts (rad or m/s); the online learner's
    /// `alpha` is a fraction of it and commands are clamped to it.
    pub command_limit: f64,
    /// Ranges seen in the training data: error, error rate, command.
    pub e_range: [f64; 2],
    pub edot_range: [f64; 2],
    pub u_range: [f64; 2],
    /// Fuzzy-mapping normalization: `s1 = clip(e / e_scale)`, `s2 = clip(edot / edot_scale)`.
    pub fuzzy_e_scale: f64,
    pub fuzzy_edot_scale: f64,
}

impl ControlMeta {
    /// Default fuzzy scales: `E = 0.5 m`, `Ed = 1 m/s`, measured in closed loop with
    /// `dnnctl evaluate` (README, "How the learner's defaults were chosen"): the prototype's
    /// `Ed = 0.2 m/s` saturates the error-rate input at the square's corners and makes the
    /// online DNN worse than the PID there.
    pub const DEFAULT_E_SCALE: f64 = 0.5;
    pub const DEFAULT_EDOT_SCALE: f64 = 1.0;

    /// Control metadata read off the data itself, for when no dataset manifest gives it:
    /// the sign of the regression of `u` on `e0`, the ranges of `e0`, `de0` and `u`, and
    /// `command_limit` (or the largest `|u|` seen).
    pub fn from_data(
        inputs: &[[f64; INPUTS]],
        targets: &[f64],
        command_limit: Option<f64>,
    ) -> ControlMeta {
        let n = targets.len().max(1) as f64;
        let me = inputs.iter().map(|x| x[0]).sum::<f64>() / n;
        let mu = targets.iter().sum::<f64>() / n;
        let cov: f64 = inputs
            .iter()
            .zip(targets)
            .map(|(x, u)| (x[0] - me) * (u - mu))
            .sum();
        let range = |it: &mut dyn Iterator<Item = f64>| {
            let (lo, hi) = it.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
            if lo <= hi {
                [lo, hi]
            } else {
                [0.0, 0.0]
            }
        };
        let u_range = range(&mut targets.iter().copied());
        let umax = u_range[0].abs().max(u_range[1].abs());
        ControlMeta {
            sign: if cov < 0.0 { -1.0 } else { 1.0 },
            command_limit: command_limit.unwrap_or(if umax > 0.0 { umax } else { 1.0 }),
            e_range: range(&mut inputs.iter().map(|x| x[0])),
            edot_range: range(&mut inputs.iter().map(|x| x[3])),
            u_range,
            fuzzy_e_scale: Self::DEFAULT_E_SCALE,
            fuzzy_edot_scale: Self::DEFAULT_EDOT_SCALE,
        }
    }
}

/// One dense layer's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerParams {
    /// `weights[j][i]`: from input `i` to neuron `j`.
    pub weights: Vec<Vec<f64>>,
    pub biases: Vec<f64>,
}

/// One axis in the model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisModel {
    /// `x` (pitch), `y` (roll) or `z` (vertical velocity).
    pub axis: String,
    pub inputs: Vec<String>,
    pub hidden: Vec<usize>,
    pub activation: String,
    pub input_scaling: Scaling,
    pub output_scaling: Scaling,
    pub layers: Vec<LayerParams>,
    pub control: ControlMeta,
    pub training: TrainingRecord,
    /// What an online learner learnt beside the net (see the module docs); `None` in a
    /// file `pretrain` wrote.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learned: Option<LearnedTerms>,
}

/// Largest magnitude of a learnt term accepted on load (command units per feature unit,
/// or command units); the learner's own bounds are far smaller and clip it on start.
pub const MAX_LEARNED_TERM: f64 = 1000.0;

/// The terms of the learner beyond the paper, per axis, at the moment the weights were
/// saved.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnedTerms {
    /// The feed-forward weights `[acceleration, velocity]` (command units per `a / g`, per
    /// m/s), when the learner has the feed-forward.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feedforward_weights: Option<[f64; 2]>,
    /// The adaptive bias, command units (rad or m/s), when the learner has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias: Option<f64>,
}

impl LearnedTerms {
    /// Each value finite and within [`MAX_LEARNED_TERM`], or the message naming it.
    fn check(&self) -> Result<(), String> {
        let ff = self.feedforward_weights.unwrap_or_default();
        let named = [
            ("feedforward_weights[0]", ff[0]),
            ("feedforward_weights[1]", ff[1]),
            ("bias", self.bias.unwrap_or_default()),
        ];
        match named
            .iter()
            .find(|(_, v)| !(v.is_finite() && v.abs() <= MAX_LEARNED_TERM))
        {
            Some((name, v)) => Err(format!(
                "learned.{name} is {v:e}: expected a finite number within +-{MAX_LEARNED_TERM}"
            )),
            None => Ok(()),
        }
    }
}

/// A whole model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    pub format: String,
    pub format_version: u32,
    /// SHA-256 of the dataset the nets were trained on (hex), when known.
    pub dataset_sha256: Option<String>,
    pub seed: u64,
    /// The control rate the nets were trained at, Hz (the dataset's, [`crate::rate`]);
    /// absent in files written before models stored it, which are the paper's 100 Hz
    /// ([`ModelFile::control_rate`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control_rate_hz: Option<f64>,
    /// What the z net commands (the dataset's, [`crate::zcommand`]); absent in files
    /// written before models stored it, whose kind is inferred ([`crate::zcommand::of_model`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z_command: Option<crate::zcommand::ZCommand>,
    pub axes: Vec<AxisModel>,
}

impl AxisModel {
    /// The model entry of a trained net.
    pub fn new(axis: &str, net: &Net, control: ControlMeta, training: TrainingRecord) -> Self {
        let p = net.params();
        let layers = net
            .layout()
            .layers()
            .iter()
            .map(|ll| LayerParams {
                weights: (0..ll.n_out)
                    .map(|j| p[ll.w_off + j * ll.n_in..ll.w_off + (j + 1) * ll.n_in].to_vec())
                    .collect(),
                biases: p[ll.b_off..ll.b_off + ll.n_out].to_vec(),
            })
            .collect();
        AxisModel {
            axis: axis.to_string(),
            inputs: INPUT_NAMES.iter().map(|s| s.to_string()).collect(),
            hidden: net.layout().hidden().to_vec(),
            activation: "tanh".into(),
            input_scaling: net.input_scaling().clone(),
            output_scaling: net.output_scaling().clone(),
            layers,
            control,
            training,
            learned: None,
        }
    }

    /// The same axis with other parameters, in the net's order (each layer's weight rows,
    /// then its biases), e.g. the online learner's at the end of a flight.
    pub fn with_params(&self, params: &[f64]) -> Result<AxisModel, NnError> {
        let expected: usize = self
            .layers
            .iter()
            .map(|l| l.weights.iter().map(Vec::len).sum::<usize>() + l.biases.len())
            .sum();
        if params.len() != expected {
            return Err(NnError::ParamLength {
                expected,
                found: params.len(),
            });
        }
        let mut rest = params.iter().copied();
        let layers = self
            .layers
            .iter()
            .map(|l| LayerParams {
                weights: l
                    .weights
                    .iter()
                    .map(|row| rest.by_ref().take(row.len()).collect())
                    .collect(),
                biases: rest.by_ref().take(l.biases.len()).collect(),
            })
            .collect();
        Ok(AxisModel {
            layers,
            ..self.clone()
        })
    }

    /// Rebuilds the net, checking every shape. `path` is only for error messages.
    pub fn to_net(&self, path: &Path) -> Result<Net, NnError> {
        let shape = |message: String| NnError::Shape {
            path: path.to_path_buf(),
            message: format!("axis {}: {message}", self.axis),
        };
        if self.inputs != INPUT_NAMES {
            return Err(shape(format!(
                "inputs {:?}, expected {:?}",
                self.inputs, INPUT_NAMES
            )));
        }
        if self.activation != "tanh" {
            return Err(shape(format!(
                "activation {:?}, only \"tanh\" is supported",
                self.activation
            )));
        }
        let layout = Layout::new(&self.hidden).map_err(|e| shape(e.to_string()))?;
        if self.layers.len() != layout.layers().len() {
            return Err(shape(format!(
                "{} layers for hidden sizes {:?} (expected {})",
                self.layers.len(),
                self.hidden,
                layout.layers().len()
            )));
        }
        let mut params = Vec::with_capacity(layout.n_params());
        for (l, (lp, ll)) in self.layers.iter().zip(layout.layers()).enumerate() {
            if lp.weights.len() != ll.n_out || lp.biases.len() != ll.n_out {
                return Err(shape(format!(
                    "layer {l}: {} weight rows and {} biases, expected {}",
                    lp.weights.len(),
                    lp.biases.len(),
                    ll.n_out
                )));
            }
            for (j, row) in lp.weights.iter().enumerate() {
                if row.len() != ll.n_in {
                    return Err(shape(format!(
                        "layer {l}, neuron {j}: {} weights, expected {}",
                        row.len(),
                        ll.n_in
                    )));
                }
                params.extend_from_slice(row);
            }
            params.extend_from_slice(&lp.biases);
        }
        self.check_parameters(path)?;
        if self.input_scaling.columns() != Some(INPUTS) || !self.input_scaling.is_valid() {
            return Err(shape(format!(
                "input scaling needs {INPUTS} finite columns"
            )));
        }
        if self.output_scaling.columns() != Some(1) || !self.output_scaling.is_valid() {
            return Err(shape("output scaling needs 1 finite column".into()));
        }
        let c = &self.control;
        if !(c.sign == 1.0 || c.sign == -1.0) {
            return Err(shape(format!("control sign {} must be +1 or -1", c.sign)));
        }
        if !(c.command_limit > 0.0 && c.command_limit.is_finite()) {
            return Err(shape(format!(
                "command limit {} must be > 0",
                c.command_limit
            )));
        }
        if !(c.fuzzy_e_scale > 0.0 && c.fuzzy_edot_scale > 0.0) {
            return Err(shape("fuzzy scales must be > 0".into()));
        }
        self.check_plausible(path)?;
        Net::new(
            layout,
            params,
            self.input_scaling.clone(),
            self.output_scaling.clone(),
        )
        .map_err(|e| shape(e.to_string()))
    }
}

impl ModelFile {
    pub fn new(dataset_sha256: Option<String>, seed: u64, axes: Vec<AxisModel>) -> ModelFile {
        ModelFile {
            format: FORMAT.into(),
            format_version: FORMAT_VERSION,
            dataset_sha256,
            seed,
            control_rate_hz: None,
            z_command: None,
            axes,
        }
    }

    /// The same model, stating that its z net commands `kind`.
    pub fn with_z_command(self, kind: crate::zcommand::ZCommand) -> ModelFile {
        ModelFile {
            z_command: Some(kind),
            ..self
        }
    }

    /// The same model, stating that it was trained at `rate_hz`.
    pub fn at_rate(self, rate_hz: f64) -> ModelFile {
        ModelFile {
            control_rate_hz: Some(rate_hz),
            ..self
        }
    }

    /// The control rate the nets were trained at, and whether the file states it.
    pub fn control_rate(&self) -> crate::rate::RateOf {
        match self.control_rate_hz {
            Some(hz) => crate::rate::RateOf::Stated(hz),
            None => crate::rate::RateOf::Assumed,
        }
    }

    /// The JSON text (pretty, deterministic, newline-terminated).
    pub fn to_json(&self) -> Result<String, NnError> {
        let mut s = serde_json::to_string_pretty(self).map_err(|e| NnError::Parse {
            path: PathBuf::new(),
            source: e,
        })?;
        s.push('\n');
        Ok(s)
    }

    /// Writes the file atomically (temporary file in the same folder, then rename),
    /// creating the folder if needed.
    pub fn save(&self, path: &Path) -> Result<(), NnError> {
        // What would not load is not written: the same checks as on load.
        ModelFile::from_slice(self.to_json()?.as_bytes(), path)?;
        let text = self.to_json()?;
        Ok(dnnctl_io::write_file(path, text.as_bytes())?)
    }

    /// Reads and checks a model file: format name and version first, then every axis's
    /// shapes. Use [`ModelFile::nets`] to get the nets.
    pub fn load(path: &Path) -> Result<ModelFile, NnError> {
        let io = |source| NnError::Io {
            path: path.to_path_buf(),
            source,
        };
        let bytes = std::fs::read(path).map_err(io)?;
        ModelFile::from_slice(&bytes, path)
    }

    /// As [`ModelFile::load`], from bytes (`path` for messages).
    pub fn from_slice(bytes: &[u8], path: &Path) -> Result<ModelFile, NnError> {
        let parse = |source| NnError::Parse {
            path: path.to_path_buf(),
            source,
        };
        // The header first, so that a file of another version gets a version error and not
        // a confusing shape error.
        #[derive(Deserialize)]
        struct Header {
            format: Option<String>,
            format_version: Option<u32>,
        }
        let header: Header = serde_json::from_slice(bytes).map_err(parse)?;
        if header.format.as_deref() != Some(FORMAT) {
            let found = match &header.format {
                Some(f) => format!("format {f:?}"),
                None => "no \"format\" key".to_string(),
            };
            return Err(NnError::Shape {
                path: path.to_path_buf(),
                message: format!(
                    "{found}, expected \"format\": {FORMAT:?} (a DNN0 model file written by \
                     `dnnctl pretrain`)"
                ),
            });
        }
        let found = header.format_version.unwrap_or(0);
        if found != FORMAT_VERSION {
            return Err(NnError::FormatVersion {
                path: path.to_path_buf(),
                found,
                expected: FORMAT_VERSION,
            });
        }
        let m: ModelFile = serde_json::from_slice(bytes).map_err(parse)?;
        if m.axes.is_empty() {
            return Err(NnError::Shape {
                path: path.to_path_buf(),
                message: "no axes".into(),
            });
        }
        let names: Vec<&str> = m.axes.iter().map(|a| a.axis.as_str()).collect();
        crate::plausible::check_axis_names(&names, path)?;
        crate::plausible::check_control_rate(m.control_rate_hz, path)?;
        for a in &m.axes {
            a.to_net(path)?;
            if let Some(Err(message)) = a.learned.map(|l| l.check()) {
                return Err(NnError::Shape {
                    path: path.to_path_buf(),
                    message: format!("axis {}: {message}", a.axis),
                });
            }
        }
        Ok(m)
    }

    /// The nets, in file order (checked on load; `path` for messages).
    pub fn nets(&self, path: &Path) -> Result<Vec<Net>, NnError> {
        self.axes.iter().map(|a| a.to_net(path)).collect()
    }

    /// The entry of axis `name`.
    pub fn axis(&self, name: &str) -> Option<&AxisModel> {
        self.axes.iter().find(|a| a.axis == name)
    }
}
