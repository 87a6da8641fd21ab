//! Files: a run's outputs (series, snapshots, strobe snapshots, gas grids) and their
//! analysis, its checkpoint, the pictures (frames on the CPU or a GPU, plots, maps), the exports
//! for ParaView and OVITO, and the lock that keeps one writer per folder.

pub mod analyze;
pub mod checkpoint;
pub mod draw;
pub mod export;
pub mod files;
pub mod lock;
pub mod output;
pub mod render;
pub mod shades;
pub mod snapshot;
pub mod text;
