//! The local executor: tasks on a pool of `threads` worker threads of this process.

use super::{Control, Event, Hooks, Task};
use crate::engine::packing::cache::DEFAULT_CAPACITY;
use crate::engine::{self, EngineError, PackingCache, Recorder, RunResult};
use rayon::prelude::*;

/// A task's recorder: progress to the hooks, cancellation from them.
struct Rec<'a, 'h> {
    task: usize,
    hooks: &'a Hooks<'h>,
}

impl Recorder for Rec<'_, '_> {
    fn progress(&mut self, fraction: f64, displacement_mm: f64, force_n: f64) {
        (self.hooks.on_event)(Event::Progress {
            task: self.task,
            fraction,
            displacement_mm,
            force_n,
        });
    }
    fn cancelled(&self) -> bool {
        (self.hooks.control)() != Control::Continue
    }
}

/// Run every task on `threads` threads; outcomes in task order. The tasks share PVB packings
/// (one per crack layout and seed, e.g. a sweep's adhesion or material variants: the same
/// results bit for bit, `packing/cache.rs`), kept for this call only.
pub fn run_plans(tasks: &[Task], threads: usize, hooks: &Hooks) -> Vec<Result<RunResult, String>> {
    let packings = PackingCache::new(tasks.len().min(DEFAULT_CAPACITY));
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            let msg = format!("cannot start {threads} worker threads: {e}");
            return tasks.iter().map(|_| Err(msg.clone())).collect();
        }
    };
    pool.install(|| {
        tasks
            .par_iter()
            .enumerate()
            .map(|(k, t)| {
                let outcome = if (hooks.control)() != Control::Continue {
                    Err("cancelled".to_string())
                } else {
                    engine::run_with(&t.plan, &mut Rec { task: k, hooks }, &packings).map_err(|e| {
                        match e {
                            EngineError::Cancelled => "cancelled".to_string(),
                            e => e.to_string(),
                        }
                    })
                };
                (hooks.on_event)(Event::Finished {
                    task: k,
                    outcome: &outcome,
                    reused: false,
                });
                outcome
            })
            .collect()
    })
}
