//! Files: a run's outputs (series, snapshots, gas grids), its checkpoint, the pictures
//! (frames on the CPU or a GPU, plots, maps) and the exports for ParaView and OVITO.

pub mod checkpoint;
pub mod draw;
pub mod export;
pub mod output;
pub mod render;
pub mod text;
