//! Count pass: the cell of each particle, and how many particles each cell holds.
//! Mirror of `shaders/count.wgsl`.

use super::for_each_run_mut;
use super::workers::Workers;
use crate::common::layout::{BaseFrame, Params, Particle};
use std::sync::atomic::{AtomicU32, Ordering};

/// Cell of a lab-frame position in the grid fixed to the container; positions outside the
/// grid fall into its edge cells.
#[inline]
pub fn cell_coords(p: &Params, frame: &BaseFrame, pos: [f32; 2]) -> (u32, u32) {
    let cx = (pos[0] / p.cell[0]).floor();
    let cz = ((pos[1] - frame.base_z) / p.cell[1]).floor();
    let cx = cx.clamp(0.0, (p.grid_nx - 1) as f32) as u32;
    let cz = cz.clamp(0.0, (p.grid_nz - 1) as f32) as u32;
    (cx, cz)
}

/// Particles per run when the serial step splits the pass over threads.
const RUN: usize = 512;

/// Counts are zero on entry: sort_cells leaves them so for the next build.
pub fn count(
    w: &dyn Workers,
    p: &Params,
    frame: &BaseFrame,
    particles: &[Particle],
    cell_of: &mut [u32],
    cell_count: &[AtomicU32],
) {
    for_each_run_mut(w, cell_of, RUN, |first, run| {
        count_range(p, frame, particles, first, run, cell_count)
    });
}

/// The pass's kernel over particles `first..first + cell_of.len()`: each one's cell into
/// `cell_of`, and one more in that cell's count (an atomic: any split of the particles gives
/// the same counts).
#[inline]
pub fn count_range(
    p: &Params,
    frame: &BaseFrame,
    particles: &[Particle],
    first: usize,
    cell_of: &mut [u32],
    cell_count: &[AtomicU32],
) {
    for (q, cell) in particles[first..].iter().zip(cell_of) {
        let (cx, cz) = cell_coords(p, frame, q.pos);
        *cell = cz * p.grid_nx + cx;
        cell_count[*cell as usize].fetch_add(1, Ordering::Relaxed);
    }
}
