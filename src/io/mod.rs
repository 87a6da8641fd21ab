//! Files: a run's outputs and their analysis (series, snapshots, gas grids), its checkpoint, the pictures
//! (frames on the CPU or a GPU, plots, maps) and the exports for ParaView and OVITO.

pub mod analysis;
pub mod checkpoint;
pub mod draw;
pub mod export;
pub mod output;
pub mod render;
pub mod text;
