//! `evaluate --save-online DIR`: the online DNN's weights at the end of each flight, each a
//! model file of DNN0's format (loadable by `evaluate --model`, the C library and the Python
//! module), so that what a flight learnt can be kept and inspected. The directory is checked
//! before any work and written whole (staged, then swapped into place), with an `index.json`
//! naming each file's flight.

use std::path::Path;

use crate::error::Result;
use dnnctl_nn::model::ModelFile;
use serde_json::json;

/// What a `--save-online` directory is: an `index.json` of this format.
pub const ONLINE_DIR: dnnctl_io::DirKind = dnnctl_io::DirKind {
    description:
        "a dnnctl --save-online directory (an index.json of format dnnctl-online-weights/N)",
    marker: "index.json",
    format_prefix: "dnnctl-online-weights/",
};

const FORMAT: &str = "dnnctl-online-weights/1";

/// Checks, before any work, that `dir` can be written (none of `inputs` inside it).
pub fn check(dir: &Path, inputs: &[&Path]) -> Result<()> {
    Ok(dnnctl_io::check_output_dir(dir, &ONLINE_DIR, inputs)?)
}

/// Writes `<dir>/<name>.json` for each flight and the index.
pub fn write(dir: &Path, models: &[(String, ModelFile)]) -> Result<()> {
    let staged = dnnctl_io::StagedDir::create(dir, ONLINE_DIR)?;
    let mut files = Vec::new();
    for (name, model) in models {
        let file = format!("{name}.json");
        staged.write(&file, model.to_json()?.as_bytes())?;
        files.push(json!({ "flight": name, "file": file }));
    }
    let index = json!({
        "format": FORMAT,
        "description": "the online DNN's weights at the end of each flight, as DNN0 model files",
        "files": files,
    });
    staged.write(
        "index.json",
        (serde_json::to_string_pretty(&index)? + "\n").as_bytes(),
    )?;
    staged.commit()?;
    Ok(())
}
