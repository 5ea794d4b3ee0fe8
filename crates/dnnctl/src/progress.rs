//! Progress bars (indicatif) that `--quiet` turns off, and the library's stages drawn as them.

use std::sync::Arc;

use dnnctl_lab::{Bar, Progress, SharedFlights, Stage};
use indicatif::{ProgressBar, ProgressStyle};

use crate::Global;

/// A bar of `len` units with a message, hidden when quiet or when stderr is not a terminal.
pub fn bar(global: &Global, len: u64, message: &str) -> ProgressBar {
    if global.quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg:32} [{bar:30}] {pos}/{len} s ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(message.to_string());
    bar
}

/// The library's stages as bars on stderr (none with `--quiet`), and the run's shared
/// flights.
pub struct Bars {
    pub quiet: bool,
    shared: Option<Arc<SharedFlights>>,
}

impl Bars {
    pub fn new(global: &Global) -> Bars {
        Bars {
            quiet: global.quiet,
            shared: global.shared.clone(),
        }
    }

    /// One thread per core, progress drawn here, the run's flights shared.
    pub fn runner(&self) -> dnnctl_lab::Runner<'_> {
        dnnctl_lab::Runner {
            threads: 0,
            progress: self,
            shared: self.shared.as_deref(),
        }
    }
}

impl Progress for Bars {
    fn start(&self, stage: Stage, len: u64) -> Box<dyn Bar + '_> {
        let global = Global {
            quiet: self.quiet,
            shared: None,
        };
        let (message, units) = match stage {
            Stage::TunePid => ("tune PID (grid)", Some("{pos}/{len} gain pairs")),
            Stage::TuneFeedForward => (
                "tune PID tuned+FF (grid)",
                Some("{pos}/{len} feed-forward settings"),
            ),
            Stage::EvaluateFlights => ("evaluate (flights)", Some("{pos}/{len} flights ({eta})")),
            Stage::SeedFlights => ("seed study (flights)", None),
            Stage::ReadLogs => ("identify (reading logs)", None),
        };
        let b = bar(&global, len, message);
        if let Some(units) = units {
            b.set_style(
                ProgressStyle::with_template(&format!("{{msg:32}} [{{bar:30}}] {units}"))
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
        }
        Box::new(Drawn(b))
    }
}

struct Drawn(ProgressBar);

impl Bar for Drawn {
    fn set_position(&self, done: u64) {
        self.0.set_position(done);
    }
    fn inc(&self, n: u64) {
        self.0.inc(n);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}
