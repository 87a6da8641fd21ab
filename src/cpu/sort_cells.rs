//! Sort-cells pass: ids within each cell in ascending order (insertion sort; a cell holds a
//! handful). After it the binning is a pure function of the positions, whatever order the
//! scatter's atomics took. It also zeroes each cell's count and cursor, ready for the next
//! build. Mirror of `shaders/sort_cells.wgsl`.

use super::PAR_THRESHOLD;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

pub fn sort_cells(
    cell_start: &[u32],
    sorted: &mut [u32],
    cell_count: &[AtomicU32],
    cursor: &[AtomicU32],
) {
    for (c, k) in cell_count.iter().zip(cursor) {
        c.store(0, Ordering::Relaxed);
        k.store(0, Ordering::Relaxed);
    }
    if sorted.len() < PAR_THRESHOLD {
        for w in cell_start.windows(2) {
            insertion_sort(&mut sorted[w[0] as usize..w[1] as usize]);
        }
        return;
    }
    let mut runs = Vec::with_capacity(cell_start.len() - 1);
    let mut rest = sorted;
    for w in cell_start.windows(2) {
        let (head, tail) = rest.split_at_mut((w[1] - w[0]) as usize);
        runs.push(head);
        rest = tail;
    }
    runs.par_iter_mut()
        .with_min_len(256)
        .for_each(|run| insertion_sort(run));
}

pub fn insertion_sort(run: &mut [u32]) {
    for k in 1..run.len() {
        let x = run[k];
        let mut m = k;
        while m > 0 && run[m - 1] > x {
            run[m] = run[m - 1];
            m -= 1;
        }
        run[m] = x;
    }
}
