//! `dnnctl ingest` (not built yet).

use crate::Global;

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args, _global: &Global) -> anyhow::Result<()> {
    anyhow::bail!("`dnnctl ingest` is not built yet")
}
