//! vibrobed: a DEM simulator of vertically vibrated particle beds (after Habib et al. 2014).
//!
//! The step is a list of passes ([`passes::PLAN`]); the CPU reference path ([`cpu`]) runs
//! each pass in the shape its WGSL shader takes.

pub mod backend;
pub mod bench;
pub mod bench_profile;
pub mod cadence;
pub mod checkpoint;
pub mod cpu;
pub mod diagnostics;
pub mod engine;
pub mod ensemble;
pub mod error;
pub mod export;
pub mod fill;
pub mod gas;
pub mod gpu;
pub mod health;
pub mod layout;
pub mod model;
pub mod output;
pub mod passes;
pub mod render;
pub mod report;
pub mod rng;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod stop;
pub mod sweep;
pub mod text;
