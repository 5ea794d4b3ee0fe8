//! Independent jobs (flights, gain pairs) on a bounded number of threads, their results in job
//! order, so that an experiment's output does not depend on scheduling or on the machine.

use rayon::prelude::*;

use crate::error::{LabError, Result};
use crate::progress::{Progress, Silent, Stage};

/// How a run uses the machine, and where it reports its progress.
#[derive(Clone, Copy)]
pub struct Runner<'a> {
    /// Threads for the jobs of a stage; 0: one per core.
    pub threads: usize,
    pub progress: &'a dyn Progress,
    /// Flights shared with the other studies of the run (none: every flight is flown).
    pub shared: Option<&'a crate::shared_flights::SharedFlights>,
}

impl Runner<'static> {
    /// One thread per core, no progress shown.
    pub fn silent() -> Runner<'static> {
        Runner {
            threads: 0,
            progress: &Silent,
            shared: None,
        }
    }
}

impl Runner<'_> {
    /// `jobs.iter().map(f).collect()`, the jobs spread over a pool of [`Runner::threads`]
    /// threads (never more than there are jobs), a bar of `stage` moved once per job. Every
    /// job runs; the error of the first failed job in job order is returned.
    pub fn map<J: Sync, R: Send>(
        &self,
        stage: Stage,
        jobs: &[J],
        f: impl Fn(&J) -> Result<R> + Sync,
    ) -> Result<Vec<R>> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let threads = if self.threads == 0 {
            cores
        } else {
            self.threads
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.min(jobs.len().max(1)))
            .build()?;
        let bar = self.progress.start(stage, jobs.len() as u64);
        let results: Vec<Result<R>> = pool.install(|| {
            jobs.par_iter()
                .map(|job| {
                    let r = f(job);
                    bar.inc(1);
                    r
                })
                .collect()
        });
        let all = results.into_iter().collect::<Result<Vec<R>, LabError>>()?;
        bar.finish();
        Ok(all)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_in_job_order_and_the_first_error_wins() {
        let jobs: Vec<u64> = (0..200).collect();
        for threads in [0, 1, 3] {
            let runner = Runner {
                threads,
                ..Runner::silent()
            };
            let squares = runner
                .map(Stage::EvaluateFlights, &jobs, |&j| Ok(j * j))
                .unwrap();
            assert_eq!(squares, jobs.iter().map(|j| j * j).collect::<Vec<_>>());
            let err = runner
                .map(Stage::EvaluateFlights, &jobs, |&j| {
                    if j % 50 == 7 {
                        Err(LabError::ManyLogs {
                            path: "x".into(),
                            count: j as usize,
                        })
                    } else {
                        Ok(j)
                    }
                })
                .unwrap_err();
            assert!(matches!(err, LabError::ManyLogs { count: 7, .. }));
        }
    }

    #[test]
    fn the_pool_holds_at_most_the_threads_asked() {
        let jobs: Vec<u32> = (0..64).collect();
        let runner = Runner {
            threads: 2,
            ..Runner::silent()
        };
        let seen = runner
            .map(Stage::TunePid, &jobs, |_| Ok(rayon::current_num_threads()))
            .unwrap();
        assert!(seen.iter().all(|&n| n == 2));
    }
}
