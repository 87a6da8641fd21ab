//! The barrier between the passes of a CPU team ([`super::team`]): it spins (then yields)
//! instead of sleeping, since a pass of a small bed lasts microseconds.

use std::sync::atomic::{AtomicUsize, Ordering};

/// A barrier for `n` threads that spins (then yields) instead of sleeping.
pub struct SpinBarrier {
    waiting: AtomicUsize,
    generation: AtomicUsize,
    n: usize,
}

impl SpinBarrier {
    pub fn new(n: usize) -> SpinBarrier {
        SpinBarrier {
            waiting: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            n,
        }
    }

    /// Waits until all `n` threads have arrived.
    pub fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.waiting.fetch_add(1, Ordering::AcqRel) + 1 == self.n {
            self.waiting.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
        } else {
            let mut spins = 0u32;
            while self.generation.load(Ordering::Acquire) == generation {
                spins += 1;
                if spins < 4096 {
                    std::hint::spin_loop();
                } else {
                    std::thread::yield_now();
                }
            }
        }
    }

    /// [`SpinBarrier::wait`], adding the seconds waited to `waited` when there is one (the
    /// profile's clock).
    pub fn wait_timed(&self, waited: Option<&mut f64>) {
        match waited {
            Some(w) => {
                let t0 = std::time::Instant::now();
                self.wait();
                *w += t0.elapsed().as_secs_f64();
            }
            None => self.wait(),
        }
    }
}
