//! Loading DNN0 (`models/dnn0.json`) for flying: the model file, checked by the online crate
//! (three nets in axis order, usable control facts), and what the report shows of it.

use std::path::Path;

use anyhow::Result;
use dnnctl_nn::model::ModelFile;

pub struct LoadedModel {
    pub file: ModelFile,
    pub description: serde_json::Value,
}

pub fn load_model(path: &Path) -> Result<LoadedModel> {
    let file = ModelFile::load(path)?;
    dnnctl_online::settings::axis_setups(&file, path)?;
    let description = serde_json::json!({
        "path": path.display().to_string(),
        "format_version": file.format_version,
        "dataset_sha256": file.dataset_sha256,
        "seed": file.seed,
        "hidden": file.axes.iter().map(|a| a.hidden.clone()).collect::<Vec<_>>(),
        "validation_nse": file.axes.iter().map(|a| serde_json::to_value(&a.training).unwrap_or_default()).collect::<Vec<_>>(),
    });
    Ok(LoadedModel { file, description })
}
