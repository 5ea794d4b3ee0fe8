//! End-to-end tests of the `dnnctl` binary. One test binary; each module one subcommand.

mod util;

mod controller_out;
mod evaluate;
mod faults_bags;
mod faults_logs;
mod faults_outputs;
mod faults_params;
mod fly;
mod identify;
mod ingest;
mod ingest_bags;
mod ingest_exports;
mod ingest_ulog;
mod old_readers;
mod pretrain;
mod readme;
mod reproduce;
mod seeds;
