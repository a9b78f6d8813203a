//! Observers of a run: progress reporting and cancellation. The engine calls the recorder at
//! most a few hundred times per run (never per contact), so a `dyn` call is fine here.

/// Receives progress and may ask the run to stop.
pub trait Recorder {
    /// Fraction of the run done, 0..1, with the current grip displacement (mm) and force (N).
    fn progress(&mut self, _fraction: f64, _displacement_mm: f64, _force_n: f64) {}
    /// Return true to cancel the run; the engine then returns `EngineError::Cancelled`.
    fn cancelled(&self) -> bool {
        false
    }
}

/// A recorder that ignores everything (tests, benchmarks, fitting loops).
pub struct Silent;

impl Recorder for Silent {}
