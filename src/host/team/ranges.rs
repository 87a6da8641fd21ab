//! How a pass splits among the team's threads: even shares, particle ranges of equal work,
//! and the sum of the threads' private accumulators.

use crate::cpu::shared::Shared;
use std::ops::Range;
use std::sync::atomic::{AtomicI32, Ordering};

/// Thread `t`'s share of `n` items split among `threads`.
pub(super) fn split(n: usize, threads: usize, t: usize) -> Range<usize> {
    (n * t / threads)..(n * (t + 1) / threads)
}

/// Particle ranges of equal work: a particle costs a fixed part plus one per entry of its
/// neighbour list (as the lists stand at the batch's start). The fill gives ids in spatial
/// order, so the bottom of the bed, densely packed and on the base, holds more work per id
/// than its surface. Any cut gives the same bits: every pass is a gather per particle.
pub(super) fn balanced(list_count: &[u32], threads: usize) -> Vec<Range<usize>> {
    const FIXED: u64 = 3;
    let n = list_count.len();
    let total: u64 = list_count.iter().map(|&c| FIXED + c as u64).sum();
    let mut cuts = vec![0usize];
    let mut acc = 0u64;
    let mut t = 1;
    for (i, &c) in list_count.iter().enumerate() {
        while t < threads && acc >= total * t as u64 / threads as u64 {
            cuts.push(i);
            t += 1;
        }
        acc += FIXED + c as u64;
    }
    while cuts.len() < threads {
        cuts.push(n);
    }
    cuts.push(n);
    (0..threads).map(|t| cuts[t]..cuts[t + 1]).collect()
}

/// Sums the threads' private accumulators into `dest` for `cells` (`words` i32 per cell, from
/// `at` in each thread's buffer) and clears them. Integer sums: the same in any order.
///
/// # Safety
/// No other thread touches these cells' words of any buffer meanwhile.
pub(super) unsafe fn sum_shares(
    private: &[Shared<i32>],
    at: usize,
    words: usize,
    cells: Range<usize>,
    dest: &[AtomicI32],
) {
    let words = words * cells.start..words * cells.end;
    for (w, out) in words.clone().zip(&dest[words]) {
        let mut sum = 0i32;
        for acc in private {
            let a = &mut acc.part(at + w..at + w + 1)[0];
            sum = sum.wrapping_add(*a);
            *a = 0;
        }
        out.store(sum, Ordering::Relaxed);
    }
}
