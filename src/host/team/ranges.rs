//! How a pass splits among the team's threads: particle ranges and pairs by each thread's
//! share of the work, the shares moved batch by batch toward the threads' measured speeds, even
//! shares of the grid's cells (the cell sort and the deposits' sums, whose cost follows the
//! cells, not the particles), and the sum of the threads' private accumulators.

use crate::cpu::shared::Shared;
use std::ops::Range;
use std::sync::atomic::{AtomicI32, Ordering};

/// Thread `t`'s share of `n` items split among `threads`.
pub(super) fn split(n: usize, threads: usize, t: usize) -> Range<usize> {
    (n * t / threads)..(n * (t + 1) / threads)
}

/// Thread `t`'s share of `n` items cut by `shares` (each thread's fraction, summing to 1):
/// the cuts at the running sums of the shares, rounded.
pub(super) fn cut(n: usize, shares: &[f64], t: usize) -> Range<usize> {
    let at = |k: usize| -> usize {
        if k >= shares.len() {
            n
        } else {
            let f: f64 = shares[..k].iter().sum();
            ((n as f64 * f).round() as usize).min(n)
        }
    };
    at(t)..at(t + 1).max(at(t))
}

/// Particle ranges of `shares` of the work (each thread's fraction, summing to 1): a particle
/// costs a fixed part plus one per entry of its neighbour list (as the lists stand at the
/// batch's start). The fill gives ids in spatial order, so the bottom of the bed, densely
/// packed and on the base, holds more work per id than its surface. Any cut gives the same
/// bits: every pass is a gather per particle.
pub(super) fn balanced(list_count: &[u32], shares: &[f64]) -> Vec<Range<usize>> {
    const FIXED: u64 = 3;
    let threads = shares.len();
    let n = list_count.len();
    let total: u64 = list_count.iter().map(|&c| FIXED + c as u64).sum();
    let mut bounds = Vec::with_capacity(threads);
    let mut f = 0.0;
    for w in &shares[..threads - 1] {
        f += w;
        bounds.push((total as f64 * f) as u64);
    }
    let mut cuts = vec![0usize];
    let mut acc = 0u64;
    let mut t = 1;
    for (i, &c) in list_count.iter().enumerate() {
        while t < threads && acc >= bounds[t - 1] {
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

/// Even shares for `threads` threads.
pub(super) fn even(threads: usize) -> Vec<f64> {
    vec![1.0 / threads as f64; threads]
}

/// `shares` for a batch on `threads` threads: as they are when there is one for each thread
/// and each is finite and above 0 (scaled to sum to 1), else even. The cuts of shares that
/// are not would overlap.
pub(super) fn usable(shares: &[f64], threads: usize) -> Vec<f64> {
    let fine = shares.len() == threads && shares.iter().all(|&w| w.is_finite() && w > 0.0);
    if !fine {
        return even(threads);
    }
    let sum: f64 = shares.iter().sum();
    shares.iter().map(|w| w / sum).collect()
}

/// Batches shorter than this many steps leave the shares as they are (too short to say).
const MIN_STEPS: usize = 64;
/// How far the shares move toward those the last batch measured: half-way, so that one
/// disturbed batch moves them by half its error.
const GAIN: f64 = 0.5;
/// The least share a thread keeps, as a fraction of an even share, before the shares are
/// scaled to sum to 1 (so a share may end a little below it).
const FLOOR: f64 = 0.2;

/// The shares for the next batch, from this batch's `shares` and each thread's `busy`
/// seconds in it (the batch less its waits at the barriers) over `steps` steps.
///
/// A thread's speed is its share over its busy time; the shares that would have kept every
/// thread busy for as long are the speeds normalised, and the shares move [`GAIN`] of the way
/// toward them. The two vCPUs of a virtual machine are often not equally fast (one ran
/// 1.6–1.9 times the other's speed for half a second at a time, docs/performance-log.md), and
/// an even split waits for the slower at every barrier. The lead's passes of its own (the
/// scan, the pairs' layout, the gas grid) count in its busy time, so it is given less of the
/// shared ones. Shares of the wrong length (another number of threads) start even (a
/// safeguard: the team passes [`usable`] shares).
pub(super) fn rebalance(shares: &[f64], busy: &[f64], steps: usize) -> Vec<f64> {
    let threads = busy.len();
    if shares.len() != threads {
        return even(threads);
    }
    if steps < MIN_STEPS || busy.iter().any(|&b| !(b > 0.0 && b.is_finite())) {
        return shares.to_vec();
    }
    let speed: Vec<f64> = shares.iter().zip(busy).map(|(w, b)| w / b).collect();
    let total: f64 = speed.iter().sum();
    let floor = FLOOR / threads as f64;
    let mut out: Vec<f64> = shares
        .iter()
        .zip(&speed)
        .map(|(w, s)| (w + GAIN * (s / total - w)).max(floor))
        .collect();
    let sum: f64 = out.iter().sum();
    for w in &mut out {
        *w /= sum;
    }
    out
}

/// Sums the threads' private accumulators into `dest` for `cells` (`words` i32 per cell, from
/// `at` in each thread's buffer) and clears them. Integer sums: the same in any order.
///
/// # Safety
/// No other thread touches these cells' words of any buffer meanwhile.
pub(super) unsafe fn sum_private(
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

#[cfg(test)]
mod tests {
    use super::{balanced, cut, even, rebalance};

    /// Known answers: equal busy times keep the shares; a thread twice as slow moves half-way
    /// from 1/2 toward 1/3; a short batch, a batch with no time, or another number of threads
    /// leave them or start even; no thread falls below the floor. Mutation-checked: with the
    /// move taken whole (GAIN 1), the half-way answer fails.
    #[test]
    fn the_shares_move_half_way_toward_the_measured_speeds() {
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        let kept = rebalance(&[0.5, 0.5], &[0.01, 0.01], 400);
        println!("equal busy times: {kept:?}");
        assert!(close(&kept, &[0.5, 0.5]));
        // thread 1 took twice as long for the same share: the measured shares are 2/3, 1/3
        let moved = rebalance(&[0.5, 0.5], &[0.01, 0.02], 400);
        println!("thread 1 twice as slow: {moved:?}");
        assert!(close(
            &moved,
            &[0.5 + 0.5 * (2.0 / 3.0 - 0.5), 0.5 - 0.5 * (0.5 - 1.0 / 3.0)]
        ));
        assert!(close(
            &rebalance(&[0.3, 0.7], &[0.01, 0.02], 63),
            &[0.3, 0.7]
        ));
        assert!(close(
            &rebalance(&[0.3, 0.7], &[0.0, 0.02], 400),
            &[0.3, 0.7]
        ));
        assert!(close(
            &rebalance(&[0.5, 0.5], &[0.01, 0.01, 0.01], 400),
            &even(3)
        ));
        // a thread a thousand times as slow, batch after batch, keeps about the floor (a fifth
        // of an even share, a tenth of the work, before the shares are scaled to sum to 1)
        let mut floored = vec![0.5, 0.5];
        for _ in 0..40 {
            floored = rebalance(&floored, &[0.001, 1.0], 400);
        }
        println!("thread 1 a thousand times as slow, 40 batches: {floored:?}");
        assert!(floored[1] >= 0.1 / 1.1 - 1e-12 && floored[1] < 0.1);
        assert!((floored.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    /// The cuts by shares cover every item once, in order, and follow the shares; the
    /// particle ranges likewise, by the work of their lists.
    #[test]
    fn cuts_by_shares_cover_every_item_once() {
        for shares in [vec![0.5, 0.5], vec![0.2, 0.8], vec![0.1, 0.3, 0.6], even(6)] {
            let cuts: Vec<_> = (0..shares.len()).map(|t| cut(1000, &shares, t)).collect();
            println!("{shares:?}: {cuts:?}");
            assert_eq!(cuts[0].start, 0);
            assert_eq!(cuts[cuts.len() - 1].end, 1000);
            for (w, c) in cuts.windows(2).zip(&shares) {
                assert_eq!(w[0].end, w[1].start);
                assert!((w[0].len() as f64 - 1000.0 * c).abs() <= 1.0);
            }
            // 1000 particles with lists of 0..9 entries: each range's work near its share
            let counts: Vec<u32> = (0..1000).map(|i| (i % 10) as u32).collect();
            let ranges = balanced(&counts, &shares);
            let work = |r: &std::ops::Range<usize>| -> u64 {
                counts[r.clone()].iter().map(|&c| 3 + c as u64).sum()
            };
            let total: u64 = work(&(0..1000));
            assert_eq!(ranges[0].start, 0);
            assert_eq!(ranges[ranges.len() - 1].end, 1000);
            for (k, r) in ranges.iter().enumerate() {
                if k + 1 < ranges.len() {
                    assert_eq!(r.end, ranges[k + 1].start);
                }
                let f = work(r) as f64 / total as f64;
                assert!((f - shares[k]).abs() < 0.01, "range {k}: {f} of the work");
            }
        }
    }
}
