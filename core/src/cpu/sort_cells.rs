//! Sort-cells pass: ids within each cell in ascending order (insertion sort; a cell holds a
//! handful). After it the binning is a pure function of the positions, whatever order the
//! scatter's atomics took. It also zeroes each cell's count and cursor, ready for the next
//! build. Mirror of `shaders/sort_cells.wgsl`.

use super::shared::Shared;
use super::workers::Workers;
use super::PAR_THRESHOLD;
use std::ops::Range;
use std::sync::atomic::{AtomicU32, Ordering};

/// Cells per run when the serial step splits the pass over threads.
const RUN: usize = 256;

pub fn sort_cells(
    w: &dyn Workers,
    cell_start: &[u32],
    sorted: &mut [u32],
    cell_count: &[AtomicU32],
    cursor: &[AtomicU32],
) {
    let n_cells = cell_count.len();
    if sorted.len() < PAR_THRESHOLD {
        sort_cells_range(cell_start, 0..n_cells, sorted, cell_count, cursor);
        return;
    }
    // runs of cells, each with its particles' ids (cells hold their ids side by side)
    let ids = Shared::new(sorted);
    let from = |c: usize| (cell_start[c] - cell_start[0]) as usize;
    w.each(n_cells.div_ceil(RUN), &|r| {
        let cells = r * RUN..((r + 1) * RUN).min(n_cells);
        // SAFETY: the runs' cells, and so their ids, are disjoint
        let run = unsafe { ids.part(from(cells.start)..from(cells.end)) };
        sort_cells_range(cell_start, cells, run, cell_count, cursor)
    });
}

/// The pass's kernel over `cells`, whose ids are `ids` (`sorted` from the first cell's start
/// to the end of the last): each cell's ids sorted, its count and cursor zeroed.
#[inline]
pub fn sort_cells_range(
    cell_start: &[u32],
    cells: Range<usize>,
    ids: &mut [u32],
    cell_count: &[AtomicU32],
    cursor: &[AtomicU32],
) {
    let base = cell_start[cells.start];
    for c in cells {
        let run = (cell_start[c] - base) as usize..(cell_start[c + 1] - base) as usize;
        insertion_sort(&mut ids[run]);
        cell_count[c].store(0, Ordering::Relaxed);
        cursor[c].store(0, Ordering::Relaxed);
    }
}

fn insertion_sort(run: &mut [u32]) {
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
