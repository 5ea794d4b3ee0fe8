//! End-to-end tests of the `dnnctl` binary. One test binary; each module one subcommand. None
//! needs Python: the tests against third-party writers and readers are the `interop` binary
//! (`tests/interop/main.rs`, feature `interop`), which `scripts/test.sh` runs too.

mod util;

mod control_rate;
mod controller_out;
mod csv_layouts;
mod evaluate;
mod evaluate_rows;
mod faults_data;
mod faults_flags;
mod faults_logs;
mod faults_outputs;
mod faults_params;
mod faults_paths;
mod fly;
mod identify;
mod identify_crazyflie;
mod identify_gates;
mod identify_ned;
mod identify_open_loop;
mod ingest;
mod ingest_tilt;
mod layout;
mod long_flight;
mod pretrain;
mod readme;
mod reproduce;
mod seeds;
mod thrust;
mod thrust_50hz;
mod z_command;
