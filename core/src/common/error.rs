//! Why a run stops: the errors the passes flag and the host finds.

use crate::common::layout::{MAX_NEIGHBOURS, MAX_SLOTS};
use std::fmt;

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// More simultaneous contacts than history slots: a contact would have been dropped.
    SlotOverflow { needed: u32, particle: u32, t: f64 },
    /// More particles within the skin than a neighbour list holds.
    NeighbourOverflow { needed: u32, particle: u32, t: f64 },
    /// A GPU dispatch did not finish what it was given (the message says which bed, what it
    /// finished, the dispatch and the adapter); `particle` is the bed's first.
    Incomplete {
        message: String,
        particle: u32,
        t: f64,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::SlotOverflow { needed, particle, t } => write!(
                f,
                "contact history overflow at t = {t:.6} s: particle {particle} had {needed} simultaneous contacts \
                 but there are {MAX_SLOTS} history slots per particle; the run stops rather than drop a contact \
                 (such a pile-up usually means overlapping particles: check Δt and the stiffness)"
            ),
            SimError::NeighbourOverflow { needed, particle, t } => write!(
                f,
                "neighbour list overflow at t = {t:.6} s: particle {particle} had {needed} particles within the \
                 contact distance plus the skin but a list holds {MAX_NEIGHBOURS}; the run stops rather than miss a \
                 contact (a species much smaller than the largest can crowd a list)"
            ),
            SimError::Incomplete { message, t, .. } => {
                write!(f, "at t = {t:.6} s (the last check's step or later): {message}")
            }
        }
    }
}

impl std::error::Error for SimError {}

impl SimError {
    /// The particle that overflowed.
    pub fn particle(&self) -> u32 {
        match self {
            SimError::SlotOverflow { particle, .. }
            | SimError::NeighbourOverflow { particle, .. }
            | SimError::Incomplete { particle, .. } => *particle,
        }
    }

    /// The time of the error, s.
    pub fn t(&self) -> f64 {
        match self {
            SimError::SlotOverflow { t, .. }
            | SimError::NeighbourOverflow { t, .. }
            | SimError::Incomplete { t, .. } => *t,
        }
    }

    /// The same error at time `t`, s.
    pub fn at(self, t: f64) -> SimError {
        match self {
            SimError::SlotOverflow {
                needed, particle, ..
            } => SimError::SlotOverflow {
                needed,
                particle,
                t,
            },
            SimError::NeighbourOverflow {
                needed, particle, ..
            } => SimError::NeighbourOverflow {
                needed,
                particle,
                t,
            },
            SimError::Incomplete {
                message, particle, ..
            } => SimError::Incomplete {
                message,
                particle,
                t,
            },
        }
    }
}
