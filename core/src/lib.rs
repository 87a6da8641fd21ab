//! vibrobed's core: a DEM simulator of vertically vibrated particle beds (after Habib et al.
//! 2014) with no operating system beneath it.
//!
//! It reads bottom to top, each layer importing only from those below it (tests/layers.rs
//! keeps it so; docs/architecture.md draws it): [`common`] (the scenario, the model, the record
//! layouts, the step plan, the gas law, the errors, the stop flag) → [`measure`] (what a bed's
//! state says: diagnostics, health) → [`cpu`] (the passes' CPU kernels, and what runs the
//! passes: the engine trait and the CPU engine) → [`gpu`] (the same passes as WGSL through
//! wgpu) → [`sim`] (a simulation: fill, settling, the sans-IO driver, the choice of engine).
//!
//! It uses no files, threads, signals, clocks or environment (tests/layers.rs checks the
//! source; .ci/run builds it for wasm32-unknown-unknown): the host lends what needs them. The
//! native crate (the repository's root) lends threads, a team of them and a clock to the CPU
//! engine ([`cpu::workers::Workers`]), a clock to the GPU's context, the scenario's text, and
//! blocks where the core awaits; a browser (web/) awaits the GPU's read-backs
//! ([`gpu::engine::PendingRead`]), and a CPU engine that nobody lends threads runs on the
//! calling thread ([`cpu::workers::Alone`]). The blocking read-backs of the GPU engine compile only where a
//! thread may block (not for wasm32).

pub mod common;
pub mod cpu;
pub mod gpu;
pub mod measure;
pub mod sim;
