//! Process-wide counts of physics events (objects that fell off the table while a scene
//! settled or after an action), so that a command that builds thousands of scenes can report
//! one summary line instead of a log line per event. Each event is also logged at debug level
//! where it happens.

use std::sync::atomic::{AtomicU64, Ordering};

static FELL_OFF: AtomicU64 = AtomicU64::new(0);

/// What happened since the process started (or since the last [`take`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PhysicsEvents {
    /// Objects that fell off the table.
    pub fell_off: u64,
}

pub(crate) fn count_fell_off(n: usize) {
    FELL_OFF.fetch_add(n as u64, Ordering::Relaxed);
}

/// The counts so far, reset to zero.
pub fn take() -> PhysicsEvents {
    PhysicsEvents {
        fell_off: FELL_OFF.swap(0, Ordering::Relaxed),
    }
}

impl PhysicsEvents {
    /// One line for a summary, or `None` when nothing happened.
    pub fn summary(&self) -> Option<String> {
        (self.fell_off > 0).then(|| {
            format!(
                "{} simulated object{} fell off the table while scenes settled (-v lists them)",
                self.fell_off,
                if self.fell_off == 1 { "" } else { "s" }
            )
        })
    }
}
