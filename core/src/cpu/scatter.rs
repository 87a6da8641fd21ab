//! Scatter pass: each particle claims a place in its cell's run of ids with an atomic
//! cursor; the order within a cell is whatever the threads make of it (sort_cells fixes it).
//! Mirror of `shaders/scatter.wgsl`.

use super::workers::Workers;
use super::{for_each_run, PAR_THRESHOLD};
use std::ops::Range;
use std::sync::atomic::{AtomicU32, Ordering};

/// Particles per run when the serial step splits the pass over threads.
const RUN: usize = 512;

/// `sorted` has one entry per particle; the cursors are zero on entry (sort_cells leaves them so).
pub fn scatter(
    w: &dyn Workers,
    cell_of: &[u32],
    cell_start: &[u32],
    cursor: &[AtomicU32],
    sorted: &mut [u32],
) {
    let n = cell_of.len();
    if n < PAR_THRESHOLD {
        scatter_range(cell_of, cell_start, cursor, 0..n, |at, i| sorted[at] = i);
    } else {
        // the places are claimed in any order: written through atomics, then copied out
        let out: Vec<AtomicU32> = (0..sorted.len()).map(|_| AtomicU32::new(0)).collect();
        for_each_run(w, n, RUN, |range| {
            scatter_range(cell_of, cell_start, cursor, range, |at, i| {
                out[at].store(i, Ordering::Relaxed)
            })
        });
        for (s, o) in sorted.iter_mut().zip(out) {
            *s = o.into_inner();
        }
    }
}

/// The pass's kernel over particles `range`: `put(place, id)` for each, at the place its
/// claim on its cell's cursor gives it (the places of a cell are distinct whichever threads
/// claim them).
#[inline]
pub fn scatter_range(
    cell_of: &[u32],
    cell_start: &[u32],
    cursor: &[AtomicU32],
    range: Range<usize>,
    mut put: impl FnMut(usize, u32),
) {
    for i in range {
        let c = cell_of[i] as usize;
        put(
            (cell_start[c] + cursor[c].fetch_add(1, Ordering::Relaxed)) as usize,
            i as u32,
        );
    }
}
