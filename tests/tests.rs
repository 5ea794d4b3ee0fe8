//! End-to-end tests of the `dnnctl` binary. One test binary; each module one subcommand.

mod util;

mod evaluate;
mod faults_logs;
mod fly;
mod ingest;
mod pretrain;
