//! The barrier between the passes of a CPU team ([`super`]). A pass of a small bed
//! lasts microseconds, so a thread that arrives first spins for a while (the others are
//! usually microseconds behind); past that it yields a few times, then sleeps on a condition
//! variable until the last thread arrives and wakes it. On a quiet machine the spin almost
//! always suffices; on a busy one (another process holding a core) a thread whose partner
//! was descheduled stops burning the core that partner needs, instead of spinning through
//! its whole time slice.

use std::sync::atomic::{AtomicBool, AtomicU32, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

/// How long a thread spins at the barrier before it yields: several times a quiet machine's
/// usual wait, well under a time slice.
const SPIN: Duration = Duration::from_micros(20);
/// Spins between two looks at the clock.
const SPINS_PER_LOOK: u32 = 64;
/// Yields after the spin, before sleeping.
const YIELDS: u32 = 8;

/// A barrier for `n` threads that spins, then yields, then sleeps.
pub struct SpinBarrier {
    waiting: AtomicUsize,
    generation: AtomicU32,
    /// Threads asleep (or about to sleep) on `wake`: the last arrival takes the lock and
    /// wakes them only when there are some.
    sleepers: AtomicUsize,
    lock: Mutex<()>,
    wake: Condvar,
    n: usize,
    /// A thread of the team panicked: it will not arrive, and every wait panics in turn
    /// (instead of waiting for it for ever).
    poisoned: AtomicBool,
}

impl SpinBarrier {
    pub fn new(n: usize) -> SpinBarrier {
        SpinBarrier {
            waiting: AtomicUsize::new(0),
            generation: AtomicU32::new(0),
            sleepers: AtomicUsize::new(0),
            lock: Mutex::new(()),
            wake: Condvar::new(),
            n,
            poisoned: AtomicBool::new(false),
        }
    }

    /// Marks the barrier as one that a thread will never reach again (it panicked): the
    /// threads waiting at it, and any that arrive later, panic.
    pub fn poison(&self) {
        self.poisoned.store(true, Ordering::SeqCst);
        let _held = self.lock.lock().unwrap_or_else(|e| e.into_inner());
        self.wake.notify_all();
    }

    fn check_poison(&self) {
        if self.poisoned.load(Ordering::SeqCst) {
            panic!("another thread of the team panicked");
        }
    }

    /// Waits until all `n` threads have arrived. Returns the seconds this thread waited
    /// (0 for the last to arrive, which reads no clock).
    pub fn wait(&self) -> f64 {
        self.check_poison();
        let generation = self.generation.load(Ordering::Acquire);
        if self.waiting.fetch_add(1, Ordering::AcqRel) + 1 == self.n {
            self.waiting.store(0, Ordering::Relaxed);
            // SeqCst with the sleepers' count: either this load sees a sleeper, or that
            // sleeper's look at the generation (after its count) sees the new one
            self.generation.fetch_add(1, Ordering::SeqCst);
            if self.sleepers.load(Ordering::SeqCst) > 0 {
                let _held = self.lock.lock().unwrap_or_else(|e| e.into_inner());
                self.wake.notify_all();
            }
            return 0.0;
        }
        let passed = || self.generation.load(Ordering::Acquire) != generation;
        let start = Instant::now();
        'spin: loop {
            for _ in 0..SPINS_PER_LOOK {
                if passed() {
                    return start.elapsed().as_secs_f64();
                }
                std::hint::spin_loop();
            }
            self.check_poison();
            if start.elapsed() >= SPIN {
                break 'spin;
            }
        }
        for _ in 0..YIELDS {
            if passed() {
                return start.elapsed().as_secs_f64();
            }
            self.check_poison();
            std::thread::yield_now();
        }
        let mut held = self.lock.lock().unwrap_or_else(|e| e.into_inner());
        self.sleepers.fetch_add(1, Ordering::SeqCst);
        // the last arrival wakes the sleepers holding the lock, so none is missed between
        // this look and the wait (which gives the lock up as it starts sleeping)
        while self.generation.load(Ordering::SeqCst) == generation
            && !self.poisoned.load(Ordering::SeqCst)
        {
            held = self.wake.wait(held).unwrap_or_else(|e| e.into_inner());
        }
        self.sleepers.fetch_sub(1, Ordering::SeqCst);
        drop(held);
        if self.generation.load(Ordering::SeqCst) == generation {
            self.check_poison();
        }
        start.elapsed().as_secs_f64()
    }

    /// [`SpinBarrier::wait`], adding the seconds waited to `waited` when there is one (the
    /// profile's clock, read on both sides of the wait). Returns the seconds waited.
    pub fn wait_timed(&self, waited: Option<&mut f64>) -> f64 {
        match waited {
            Some(w) => {
                let t0 = std::time::Instant::now();
                self.wait();
                let s = t0.elapsed().as_secs_f64();
                *w += s;
                s
            }
            None => self.wait(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::SpinBarrier;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A barrier poisoned while two of its three threads wait (spinning or asleep) makes
    /// both panic instead of waiting for the third for ever, and a thread arriving after
    /// panics too. A waiter still waiting 20 s after the poison fails the test.
    /// Mutation-checked: the poison without its wake-up leaves the sleepers waiting.
    #[test]
    fn a_poisoned_barrier_wakes_its_waiters_with_a_panic() {
        let barrier = SpinBarrier::new(3);
        let left = AtomicUsize::new(0);
        std::thread::scope(|s| {
            for _ in 0..2 {
                s.spawn(|| {
                    let r = std::panic::catch_unwind(|| barrier.wait());
                    assert!(r.is_err(), "a waiter left without a panic");
                    left.fetch_add(1, Ordering::SeqCst);
                });
            }
            // let them reach the barrier and, most likely, fall asleep at it
            std::thread::sleep(std::time::Duration::from_millis(50));
            barrier.poison();
            let t0 = std::time::Instant::now();
            while left.load(Ordering::SeqCst) < 2 {
                if t0.elapsed() > std::time::Duration::from_secs(20) {
                    // wake them by hand, so that the failure ends
                    let _held = barrier.lock.lock().unwrap();
                    barrier.wake.notify_all();
                    panic!("a waiter was still waiting 20 s after the poison");
                }
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        });
        assert!(std::panic::catch_unwind(|| barrier.wait()).is_err());
    }

    /// Rounds through the barrier where one thread always arrives late (past the spin, so the
    /// others sleep): no thread may leave a round before every thread has entered it.
    #[test]
    fn no_thread_passes_before_all_arrive_even_when_they_sleep() {
        let threads = 4;
        let rounds = 200;
        let barrier = SpinBarrier::new(threads);
        let arrived = AtomicUsize::new(0);
        std::thread::scope(|s| {
            for t in 0..threads {
                let (barrier, arrived) = (&barrier, &arrived);
                s.spawn(move || {
                    for r in 0..rounds {
                        if t == r % threads && r % 10 == 0 {
                            std::thread::sleep(std::time::Duration::from_millis(1));
                        }
                        arrived.fetch_add(1, Ordering::SeqCst);
                        barrier.wait();
                        let seen = arrived.load(Ordering::SeqCst);
                        assert!(
                            seen >= (r + 1) * threads,
                            "round {r}: thread {t} left after {seen} arrivals"
                        );
                        barrier.wait();
                    }
                });
            }
        });
        assert_eq!(arrived.load(Ordering::SeqCst), rounds * threads);
    }
}
