//! How long work reports how far it got, without this crate drawing anything: the binary shows
//! `indicatif` bars, tests and other callers pass [`Quiet`].

/// Receives the stages of long work (capturing views, calibration folds, sorting episodes).
pub trait Progress: Sync {
    /// A stage of `len` steps called `what` begins; it ends when the returned [`Stage`] drops.
    fn stage(&self, len: u64, what: &str) -> Box<dyn Stage + '_>;

    /// A line of result the user reads as the work goes (a stage's outcome, where the output
    /// went); shown between stages, never over a bar. Nothing by default.
    fn say(&self, line: &str) {
        let _ = line;
    }
}

/// One stage under way. Steps may be counted from several threads (episodes run in parallel).
pub trait Stage: Sync {
    /// One more step is done.
    fn step(&self);
}

/// Reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct Quiet;

impl Progress for Quiet {
    fn stage(&self, _len: u64, _what: &str) -> Box<dyn Stage + '_> {
        Box::new(Quiet)
    }
}

impl Stage for Quiet {
    fn step(&self) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicU64, Ordering};

    /// Records stages and steps, as a bar would draw them.
    #[derive(Default)]
    struct Log {
        stages: Mutex<Vec<(String, u64)>>,
        steps: AtomicU64,
    }

    impl Progress for Log {
        fn stage(&self, len: u64, what: &str) -> Box<dyn Stage + '_> {
            self.stages.lock().unwrap().push((what.to_string(), len));
            Box::new(Counter(&self.steps))
        }
    }

    struct Counter<'a>(&'a AtomicU64);

    impl Stage for Counter<'_> {
        fn step(&self) {
            self.0.fetch_add(1, Ordering::Relaxed);
        }
    }

    #[test]
    fn steps_from_many_threads_are_all_counted() {
        let log = Log::default();
        {
            let stage = log.stage(64, "episodes");
            std::thread::scope(|s| {
                for _ in 0..4 {
                    s.spawn(|| (0..16).for_each(|_| stage.step()));
                }
            });
        }
        assert_eq!(*log.stages.lock().unwrap(), [("episodes".to_string(), 64)]);
        assert_eq!(log.steps.load(Ordering::Relaxed), 64);
        Quiet.stage(3, "nothing").step();
    }
}
