//! Loading DNN0 (`models/dnn0.json`) for flying: the three nets in axis order and what the
//! online learner needs of each axis.

use std::path::Path;

use anyhow::{bail, Result};
use dnnctl_nn::model::ModelFile;
use dnnctl_nn::net::Net;
use dnnctl_online::learner::AxisSetup;

pub struct LoadedModel {
    pub nets: [Net; 3],
    pub setups: [AxisSetup; 3],
    pub description: serde_json::Value,
}

pub fn load_model(path: &Path) -> Result<LoadedModel> {
    let file = ModelFile::load(path)?;
    let mut nets = Vec::new();
    let mut setups = Vec::new();
    for axis in ["x", "y", "z"] {
        let Some(m) = file.axis(axis) else {
            bail!(
                "{}: the model has no net for axis {axis} (it has: {})",
                path.display(),
                file.axes
                    .iter()
                    .map(|a| a.axis.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        };
        let c = &m.control;
        for (name, v) in [
            ("command_limit", c.command_limit),
            ("fuzzy_e_scale", c.fuzzy_e_scale),
            ("fuzzy_edot_scale", c.fuzzy_edot_scale),
        ] {
            if !(v.is_finite() && v > 0.0) {
                bail!(
                    "{}: axis {axis}: {name} must be a positive number, got {v}",
                    path.display()
                );
            }
        }
        if c.sign != 1.0 && c.sign != -1.0 {
            bail!(
                "{}: axis {axis}: control sign must be 1 or -1, got {}",
                path.display(),
                c.sign
            );
        }
        nets.push(m.to_net(path)?);
        setups.push(AxisSetup {
            control_sign: c.sign,
            command_limit: c.command_limit,
            error_scale_m: c.fuzzy_e_scale,
            error_rate_scale_m_s: c.fuzzy_edot_scale,
            error_range_m: Some(c.e_range),
            error_rate_range_m_s: Some(c.edot_range),
        });
    }
    let description = serde_json::json!({
        "path": path.display().to_string(),
        "format_version": file.format_version,
        "dataset_sha256": file.dataset_sha256,
        "seed": file.seed,
        "hidden": file.axes.iter().map(|a| a.hidden.clone()).collect::<Vec<_>>(),
        "validation_nse": file.axes.iter().map(|a| serde_json::to_value(&a.training).unwrap_or_default()).collect::<Vec<_>>(),
    });
    let nets: [Net; 3] = nets.try_into().map_err(|_| anyhow::anyhow!("three nets"))?;
    let setups: [AxisSetup; 3] = setups
        .try_into()
        .map_err(|_| anyhow::anyhow!("three setups"))?;
    Ok(LoadedModel {
        nets,
        setups,
        description,
    })
}
