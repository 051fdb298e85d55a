//! What watches a long computation (a calibration's grid, an ensemble, a design's confirming
//! runs): a tick per finished DEM run, and a stop asked for between steps. A closure `Fn()` is
//! a watch that only ticks, so `&|| bar.inc()` is one; [`Stoppable`] adds a stop flag (Ctrl-C).

use std::sync::atomic::{AtomicBool, Ordering};

/// A long computation's observer: progress and cancellation.
pub trait Watch: Sync {
    /// One DEM run finished.
    fn tick(&self);
    /// Whether to stop: the runs under way end with `Error::Interrupted` at their next check
    /// (every [`CHECK_EVERY_STEPS`] steps), and no new one starts.
    fn stopped(&self) -> bool {
        false
    }
}

impl<F: Fn() + Sync> Watch for F {
    fn tick(&self) {
        self()
    }
}

/// Steps between two looks at [`Watch::stopped`] (a few milliseconds of a 200-particle bed).
pub const CHECK_EVERY_STEPS: u64 = 256;

/// A watch that ticks `progress` and stops when `stop` turns true.
#[derive(Clone, Copy)]
pub struct Stoppable<'a> {
    /// Ticked once per finished run.
    pub progress: &'a dyn Watch,
    /// Raised to stop (a Ctrl-C handler's).
    pub stop: &'a AtomicBool,
}

impl<'a> Stoppable<'a> {
    /// The watch of a computation's optional progress and stop flag (a builder's
    /// `.on_progress(…)` and `.stop_flag(…)`): no ticks and never a stop where not given.
    pub fn of(progress: Option<&'a dyn Watch>, stop: Option<&'a AtomicBool>) -> Self {
        static NEVER: AtomicBool = AtomicBool::new(false);
        Self {
            progress: progress.unwrap_or(none()),
            stop: stop.unwrap_or(&NEVER),
        }
    }
}

impl Watch for Stoppable<'_> {
    fn tick(&self) {
        self.progress.tick()
    }
    fn stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst) || self.progress.stopped()
    }
}

/// A long computation's optional observers, as its builder holds them ([`Observed`]).
#[derive(Clone, Copy, Default)]
pub struct Observers<'a> {
    progress: Option<&'a dyn Watch>,
    stop: Option<&'a AtomicBool>,
}

impl<'a> Observers<'a> {
    /// The watch they make: no ticks and never a stop where not given ([`Stoppable::of`]).
    pub fn watch(&self) -> Stoppable<'a> {
        Stoppable::of(self.progress, self.stop)
    }
}

/// A builder of a long computation (a calibration, a validation, a design's confirmation or
/// report): `.on_progress(…)` and `.stop_flag(…)`, written once for all of them.
pub trait Observed<'a>: Sized {
    /// The builder's observers.
    fn observers(&mut self) -> &mut Observers<'a>;

    /// Ticked once per finished DEM run (a progress bar's: `&|| bar.inc()`).
    fn on_progress(mut self, f: &'a dyn Watch) -> Self {
        self.observers().progress = Some(f);
        self
    }

    /// Stops the computation when `flag` turns true (Ctrl-C): the runs under way end at their
    /// next check, none starts, and its `run` returns the interruption (nothing is made of
    /// part of its runs).
    fn stop_flag(mut self, flag: &'a AtomicBool) -> Self {
        self.observers().stop = Some(flag);
        self
    }
}

/// `0`'s stop without its ticks: for the runs inside one unit of a caller's progress.
#[derive(Clone, Copy)]
pub struct StopOnly<'a>(pub &'a dyn Watch);

impl Watch for StopOnly<'_> {
    fn tick(&self) {}
    fn stopped(&self) -> bool {
        self.0.stopped()
    }
}

/// The watch that does nothing.
pub fn none() -> &'static dyn Watch {
    &|| {}
}
