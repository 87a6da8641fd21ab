//! Scan pass: exclusive prefix sum of the cell counts, multi-level over workgroups of
//! [`WG_SIZE`] so that any number of cells works. Mirror of `shaders/scan.wgsl`.

// The loops index by workgroup and lane on purpose: they are the shader's loops.
#![allow(clippy::needless_range_loop)]

use std::sync::atomic::{AtomicU32, Ordering};

pub const WG_SIZE: usize = 256;

/// `start[c]` = sum of `counts[..c]`; `start[counts.len()]` is the total.
pub fn scan(counts: &[AtomicU32], start: &mut [u32]) {
    let n = counts.len();
    let n_wg = n.div_ceil(WG_SIZE);
    if n_wg <= WG_SIZE {
        // two levels suffice (up to 65536 cells): no allocation
        let mut block_sums = [0u32; WG_SIZE];
        for wg in 0..n_wg {
            let mut acc = 0u32;
            for local_ix in 0..WG_SIZE.min(n - wg * WG_SIZE) {
                let ix = wg * WG_SIZE + local_ix;
                start[ix] = acc;
                acc += counts[ix].load(Ordering::Relaxed);
            }
            block_sums[wg] = acc;
        }
        let mut offset = 0u32;
        for wg in 0..n_wg {
            let sum = block_sums[wg];
            for local_ix in 0..WG_SIZE.min(n - wg * WG_SIZE) {
                start[wg * WG_SIZE + local_ix] += offset;
            }
            offset += sum;
        }
        start[n] = offset;
        return;
    }
    let values: Vec<u32> = counts.iter().map(|c| c.load(Ordering::Relaxed)).collect();
    start.copy_from_slice(&exclusive_scan(&values));
}

/// The multi-level scan: scan each block, scan the block totals (recursively), add them back.
pub fn exclusive_scan(values: &[u32]) -> Vec<u32> {
    let n = values.len();
    let n_wg = n.div_ceil(WG_SIZE);
    let mut out = vec![0u32; n + 1];
    let mut block_sums = vec![0u32; n_wg];
    // level 0: one workgroup per block, a local exclusive scan
    for wg in 0..n_wg {
        let mut acc = 0u32;
        for local_ix in 0..WG_SIZE {
            let ix = wg * WG_SIZE + local_ix;
            if ix < n {
                out[ix] = acc;
                acc += values[ix];
            }
        }
        block_sums[wg] = acc;
    }
    // level 1: the block totals, scanned the same way
    let offsets = if n_wg > 1 {
        exclusive_scan(&block_sums)
    } else {
        vec![0, block_sums.first().copied().unwrap_or(0)]
    };
    // level 0 again: add each block's offset
    for wg in 0..n_wg {
        for local_ix in 0..WG_SIZE {
            let ix = wg * WG_SIZE + local_ix;
            if ix < n {
                out[ix] += offsets[wg];
            }
        }
    }
    out[n] = offsets[n_wg.max(1).min(offsets.len() - 1)];
    if n_wg == 0 {
        out[n] = 0;
    }
    out
}
