//! vibrobed: a DEM simulator of vertically vibrated particle beds (after Habib et al. 2014).
//!
//! The crate reads bottom to top, each layer importing only from those below it (tests/layers.rs
//! keeps it so; docs/architecture.md draws it):
//! [`common`] (the scenario, the model, the record layouts, the step plan, the gas law, the errors,
//! the stop flag) → [`measure`] (what a bed's state says: diagnostics, health) → [`cpu`] (the
//! passes' CPU kernels, the CPU team, and what runs the passes: the engine trait and the CPU
//! engine) → [`gpu`] (the same passes as WGSL through wgpu) → [`sim`] (a simulation:
//! fill, settling, the choice of engine) → [`io`] (files: outputs, checkpoints, pictures,
//! exports) → [`app`] (run, resume, sweep, report, bench, and the driver they share); the binary's
//! command line and the Python package sit on top.
//!
//! The feature `native` (on by default) holds what needs an operating system: [`io`], [`app`],
//! the blocking waits on the GPU. Without it the crate builds for a browser (web/ takes it so):
//! the scenarios, the model, the passes, the fill, settling and the GPU executor, with the
//! GPU's read-backs awaited ([`gpu::engine::PendingRead`]).

#[cfg(feature = "native")]
pub mod app;
pub mod common;
pub mod cpu;
pub mod gpu;
#[cfg(feature = "native")]
pub mod io;
pub mod measure;
pub mod sim;
