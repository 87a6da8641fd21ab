//! Scatter pass: each particle claims a place in its cell's run of ids with an atomic
//! cursor; the order within a cell is whatever the threads make of it (sort_cells fixes it).
//! Mirror of `shaders/scatter.wgsl`.

use super::{for_each_index, PAR_THRESHOLD};
use std::sync::atomic::{AtomicU32, Ordering};

/// `sorted` has one entry per particle; the cursors are zero on entry (sort_cells leaves them so).
pub fn scatter(cell_of: &[u32], cell_start: &[u32], cursor: &[AtomicU32], sorted: &mut [u32]) {
    let claim = |i: usize| {
        let c = cell_of[i] as usize;
        (cell_start[c] + cursor[c].fetch_add(1, Ordering::Relaxed)) as usize
    };
    if cell_of.len() < PAR_THRESHOLD {
        for i in 0..cell_of.len() {
            sorted[claim(i)] = i as u32;
        }
    } else {
        let out: Vec<AtomicU32> = (0..sorted.len()).map(|_| AtomicU32::new(0)).collect();
        for_each_index(cell_of.len(), |i| {
            out[claim(i)].store(i as u32, Ordering::Relaxed)
        });
        for (s, o) in sorted.iter_mut().zip(out) {
            *s = o.into_inner();
        }
    }
}
