//! Chunks of a pass that a thread of the team takes from the others when it finishes its own
//! share first. A thread claims its own share's chunks in order, then what is left of the
//! other shares', each claim one atomic step of the share's cursor. On a quiet machine each
//! thread takes just its own chunks (its particles stay in its core's cache); when one
//! thread is held up (an interrupt, another process on its core), the others take over the
//! rest of its share instead of waiting at the barrier for it. Every chunk's work writes only
//! that chunk's items (a pair's result, a particle's force, slots and state) and the passes'
//! reductions (the largest displacement, the overflow flags) are maxima, so whoever computes
//! a chunk the bytes are the same.

use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A share's cursor: the next chunk to claim, alone on its cache line (a claim writes it).
#[repr(align(128))]
struct Cursor(AtomicUsize);

/// The cursors of one pass, one per thread's share.
pub(super) struct Claims {
    cursors: Vec<Cursor>,
}

impl Claims {
    pub fn new(threads: usize) -> Claims {
        Claims {
            cursors: (0..threads).map(|_| Cursor(AtomicUsize::new(0))).collect(),
        }
    }

    /// Thread `t`'s part of a pass whose shares are `share(u)` for each thread `u`, in chunks
    /// of `chunk` items: `f` over each chunk it claims, its own share's first.
    ///
    /// Thread `t` must call [`Claims::reset`] after the barrier that ends the pass and before
    /// the barrier that precedes the pass's next run, and the shares must be the same for
    /// every thread within a run.
    pub fn share_out(
        &self,
        t: usize,
        share: impl Fn(usize) -> Range<usize>,
        chunk: usize,
        mut f: impl FnMut(Range<usize>),
    ) {
        let threads = self.cursors.len();
        for k in 0..threads {
            let u = (t + k) % threads;
            let items = share(u);
            let chunks = items.len().div_ceil(chunk);
            let cursor = &self.cursors[u].0;
            // a look first: a share already taken costs no write to another core's line
            while cursor.load(Ordering::Relaxed) < chunks {
                let c = cursor.fetch_add(1, Ordering::Relaxed);
                if c >= chunks {
                    break;
                }
                let start = items.start + c * chunk;
                f(start..(start + chunk).min(items.end));
            }
        }
    }

    /// Thread `t`'s share ready for the pass's next run. Between the barrier that ends a run
    /// and the one before the next, no thread claims: every cursor is then past its share's
    /// last chunk, and its owner sets it back.
    pub fn reset(&self, t: usize) {
        self.cursors[t].0.store(0, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::Claims;
    use std::sync::atomic::{AtomicU32, Ordering};
    use std::sync::Barrier;

    /// Three threads over shares of uneven lengths, many rounds. In the even rounds all three
    /// claim at once; in the odd ones thread 1 comes only after the others have finished (a
    /// thread held up): every item is claimed exactly once a round, and in the odd rounds the
    /// others take all of thread 1's share.
    #[test]
    fn each_item_once_and_a_late_share_taken_over() {
        let threads = 3;
        let n = 1000;
        let share = |u: usize| [0..100, 100..700, 700..n][u].clone();
        let claims = Claims::new(threads);
        let hits: Vec<AtomicU32> = (0..n).map(|_| AtomicU32::new(0)).collect();
        let late_claimed = AtomicU32::new(0);
        let barrier = Barrier::new(threads);
        let rounds = 200;
        std::thread::scope(|s| {
            for t in 0..threads {
                let (claims, hits, barrier, late) = (&claims, &hits, &barrier, &late_claimed);
                s.spawn(move || {
                    for round in 0..rounds {
                        let held_up = t == 1 && round % 2 == 1;
                        if held_up {
                            barrier.wait();
                        }
                        claims.share_out(t, share, 16, |r| {
                            if held_up {
                                late.fetch_add(1, Ordering::Relaxed);
                            }
                            for i in r {
                                hits[i].fetch_add(1, Ordering::Relaxed);
                            }
                        });
                        if round % 2 == 1 && t != 1 {
                            barrier.wait();
                        }
                        barrier.wait();
                        claims.reset(t);
                        barrier.wait();
                    }
                });
            }
        });
        let wrong: Vec<_> = (0..n)
            .map(|i| hits[i].load(Ordering::Relaxed))
            .enumerate()
            .filter(|&(_, h)| h != rounds)
            .collect();
        assert!(
            wrong.is_empty(),
            "(item, claims) not once a round: {wrong:?}"
        );
        let late = late_claimed.load(Ordering::Relaxed);
        println!("chunks the held-up thread still found in its rounds: {late}");
        assert_eq!(late, 0, "the others left chunks to the held-up thread");
    }
}
