//! Signals: the flag SIGINT and SIGTERM set, what a stopped command has kept, and how often
//! the work looks at the flag.

use std::sync::atomic::{AtomicBool, Ordering};

/// Set by the SIGINT/SIGTERM handler (`vibrobed run` installs it): the run writes a
/// checkpoint at its next record and stops.
pub static INTERRUPT: AtomicBool = AtomicBool::new(false);

/// What an interrupted command has kept so far, in words (the second signal prints it).
pub static KEPT: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

/// Says what the command has kept so far (for [`KEPT`]).
pub fn kept(what: impl Into<String>) {
    if let Ok(mut k) = KEPT.lock() {
        *k = what.into();
    }
}

/// [`KEPT`] as a message says it (without waiting: the signal handler asks while the
/// command may hold it).
pub fn kept_text() -> String {
    match KEPT.try_lock() {
        Ok(k) if !k.is_empty() => k.clone(),
        _ => "nothing written yet".into(),
    }
}

/// Whether SIGINT or SIGTERM has arrived.
pub fn interrupted() -> bool {
    INTERRUPT.load(Ordering::Relaxed)
}

/// The error of work stopped by a signal (a sweep's unfinished members).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted by a signal")
    }
}

impl std::error::Error for Interrupted {}

/// Whether an error is (or was caused by) [`Interrupted`].
pub fn is_interrupted(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.is::<Interrupted>())
}

/// Steps between two looks at [`INTERRUPT`] for a bed of `n` particles: about 10⁶
/// particle-steps (0.05 s of wall time at the CPU's 2·10⁷ particle-steps/s), 1 to 4096.
pub fn piece(n: u64) -> u64 {
    (1_000_000 / n.max(1)).clamp(1, 4096)
}
