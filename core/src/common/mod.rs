//! The base layer: what every other layer stands on and which stands on nothing of the crate —
//! the scenario and its validation, the model derived from it, the records the passes share
//! with the shaders, the step plan, the gas law, the random numbers, the errors a run stops
//! with and the stop flag a signal sets.

pub mod cadence;
pub mod error;
pub mod gas;
pub mod layout;
pub mod model;
pub mod motion;
pub mod passes;
pub mod reading;
pub mod rng;
pub mod scenario;
pub mod stop;
