//! End-to-end tests of the `dnnctl` binary. One test binary; each module one subcommand.

mod util;

mod evaluate;
mod faults_logs;
mod faults_outputs;
mod faults_params;
mod fly;
mod identify;
mod ingest;
mod pretrain;
mod readme;
mod reproduce;
