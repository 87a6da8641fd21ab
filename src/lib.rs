//! vibrobed: a DEM simulator of vertically vibrated particle beds (after Habib et al. 2014).
//!
//! Two crates, each reading bottom to top, each layer importing only from those below it
//! (tests/layers.rs keeps it so; docs/architecture.md draws it). The core (`vibrobed-core`,
//! core/), re-exported here as it is, has no operating system beneath it and builds for a
//! browser: [`common`] (the scenario, the model, the record layouts, the step plan, the gas
//! law, the errors, the stop flag) → [`measure`] (what a bed's state says: diagnostics,
//! health) → [`cpu`] (the passes' CPU kernels and the CPU engine) → [`gpu`] (the same passes as
//! WGSL through wgpu) → [`sim`] (a simulation: fill, settling, the driver, the choice of
//! engine). This crate puts an operating system under it: [`host`] (threads, the team, the
//! clock, blocking waits on the GPU, the host's memory, scenario files) → [`io`] (files:
//! outputs, checkpoints, pictures, exports) → [`app`] (run, resume, sweep, report, bench, and
//! the driver's native host); the binary's command line and the Python package sit on top.

pub use vibrobed_core::{common, cpu, gpu, measure, sim};

pub mod app;
pub mod host;
pub mod io;
