//! A bed as its host read it back: what the driver judges and the records are written from.

use crate::common::gas::GasReading;
use crate::common::layout::{Force, Particle};

/// A bed as read back (all at one step).
#[derive(Debug, Clone, Default)]
pub struct Reading {
    pub particles: Vec<Particle>,
    /// The forces, where they were read (the driver asks for them where a series row is due).
    pub forces: Option<Vec<Force>>,
    /// The gas cells and the last solve's residual, with air.
    pub gas: Option<GasReading>,
}
