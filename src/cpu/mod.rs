//! The CPU reference path: one module per pass, each a loop over particles or cells in the
//! shape its shader takes (gather, no shared mutable state but integer atomics), run in
//! parallel with rayon. Every pass gives the same bytes for any thread count.

pub mod contacts;
pub mod count;
pub mod integrate;
pub mod scan;
pub mod scatter;
pub mod sort_cells;

use crate::layout::{Force, Frame, Params, Particle, Slot, Wall, MAX_SLOTS};
use crate::passes::Pass;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

/// Below this many items a pass runs on the calling thread: the work is smaller than the
/// cost of waking the pool.
pub const PAR_THRESHOLD: usize = 2048;
const MIN_CHUNK: usize = 512;

/// Applies `f(i, &mut out[i])` for every index, in parallel when it pays.
pub fn for_each_mut<T: Send>(out: &mut [T], f: impl Fn(usize, &mut T) + Sync + Send) {
    if out.len() < PAR_THRESHOLD {
        out.iter_mut().enumerate().for_each(|(i, x)| f(i, x));
    } else {
        out.par_iter_mut()
            .with_min_len(MIN_CHUNK)
            .enumerate()
            .for_each(|(i, x)| f(i, x));
    }
}

/// Calls `f(i)` for every index in 0..n, in parallel when it pays.
pub fn for_each_index(n: usize, f: impl Fn(usize) + Sync + Send) {
    if n < PAR_THRESHOLD {
        (0..n).for_each(f);
    } else {
        (0..n).into_par_iter().with_min_len(MIN_CHUNK).for_each(f);
    }
}

/// The buffers of one bed, as the GPU holds them.
pub struct CpuState {
    pub params: Params,
    pub walls: Vec<Wall>,
    pub frame: Frame,
    pub particles: Vec<Particle>,
    pub forces: Vec<Force>,
    /// Cell index of each particle (count pass).
    pub cell_of: Vec<u32>,
    /// Particles per cell (count pass).
    pub cell_count: Vec<AtomicU32>,
    /// Exclusive prefix sum of `cell_count`, one more entry than cells (scan pass).
    pub cell_start: Vec<u32>,
    /// Fill cursor per cell (scatter pass).
    pub cell_cursor: Vec<AtomicU32>,
    /// Particle ids ordered by cell (scatter, then sort_cells).
    pub sorted: Vec<u32>,
    /// Tangential history read by the contact pass.
    pub slots: Vec<Slot>,
    /// Tangential history written by the contact pass; swapped with `slots` after it.
    pub slots_next: Vec<Slot>,
    /// [most contacts any particle needed, 1 + id of the highest overflowing particle].
    pub overflow: [AtomicU32; 2],
}

impl CpuState {
    pub fn new(params: Params, walls: Vec<Wall>, particles: Vec<Particle>) -> CpuState {
        let n = particles.len();
        let n_cells = params.n_cells();
        CpuState {
            params,
            walls,
            frame: Frame::default(),
            forces: vec![Force::default(); n],
            cell_of: vec![0; n],
            cell_count: (0..n_cells).map(|_| AtomicU32::new(0)).collect(),
            cell_start: vec![0; n_cells + 1],
            cell_cursor: (0..n_cells).map(|_| AtomicU32::new(0)).collect(),
            sorted: vec![0; n],
            slots: vec![Slot::default(); n * MAX_SLOTS],
            slots_next: vec![Slot::default(); n * MAX_SLOTS],
            overflow: [AtomicU32::new(0), AtomicU32::new(0)],
            particles,
        }
    }

    /// Runs one pass on these buffers.
    pub fn run(&mut self, pass: Pass) {
        match pass {
            Pass::Count => count::count(
                &self.params,
                &self.frame,
                &self.particles,
                &mut self.cell_of,
                &self.cell_count,
            ),
            Pass::Scan => scan::scan(&self.cell_count, &mut self.cell_start),
            Pass::Scatter => scatter::scatter(
                &self.cell_of,
                &self.cell_start,
                &self.cell_cursor,
                &mut self.sorted,
            ),
            Pass::SortCells => sort_cells::sort_cells(&self.cell_start, &mut self.sorted),
            Pass::Contacts => {
                contacts::contacts(
                    &self.params,
                    &self.frame,
                    &self.walls,
                    &self.particles,
                    &self.cell_start,
                    &self.sorted,
                    &self.slots,
                    &mut self.slots_next,
                    &mut self.forces,
                    &self.overflow,
                );
                std::mem::swap(&mut self.slots, &mut self.slots_next);
            }
            Pass::Integrate => {
                integrate::integrate(&self.params, &self.forces, &mut self.particles)
            }
        }
    }

    /// (most contacts a particle needed, id of an overflowing particle) when the slots overflowed.
    pub fn overflow(&self) -> Option<(u32, u32)> {
        let id = self.overflow[1].load(Ordering::Relaxed);
        (id > 0).then(|| (self.overflow[0].load(Ordering::Relaxed), id - 1))
    }
}
