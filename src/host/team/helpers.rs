//! The team's helper threads, kept from batch to batch. A run advances its bed in batches of a
//! few hundred steps (those between two records), and a thread started for each batch cost
//! 75–120 µs from its start to its join on the 2-core machine, a thirtieth of a 1000-particle
//! batch's work, and a new thread can start on its parent's core and share it for a while.
//! A helper kept between batches sleeps until its next part is posted; helpers are taken from
//! one idle list, so that teams running at once (a sweep's members sharing the threads) each
//! get their own.

use crate::host::process::PerProcess;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// A batch's part: `part(t)` is helper t's (t from 1).
type Part = dyn Fn(usize) + Sync;

/// How long the lead spins for its helpers to finish before it sleeps: they reach the batch's
/// last barrier with it, so they are usually a few microseconds behind.
const SPIN: Duration = Duration::from_micros(20);

/// One helper's share of a batch, its part's lifetime erased: [`scope`] does not return (nor
/// unwind) before every helper has counted `latch` down, and no helper reads `part` after.
struct Task {
    part: *const Part,
    t: usize,
    latch: Arc<Latch>,
}

// SAFETY: `part` is Sync and outlives the task (see Task)
unsafe impl Send for Task {}

/// The helpers of a batch still running their parts.
struct Latch {
    left: AtomicUsize,
    panicked: AtomicBool,
    lock: Mutex<()>,
    done: Condvar,
}

impl Latch {
    fn count_down(&self) {
        if self.left.fetch_sub(1, Ordering::AcqRel) == 1 {
            let _held = lock(&self.lock);
            self.done.notify_all();
        }
    }

    /// Returns once every helper has counted down.
    fn wait(&self) {
        let finished = || self.left.load(Ordering::Acquire) == 0;
        let start = Instant::now();
        while start.elapsed() < SPIN {
            for _ in 0..64 {
                if finished() {
                    return;
                }
                std::hint::spin_loop();
            }
        }
        let mut held = lock(&self.lock);
        while !finished() {
            held = self.done.wait(held).unwrap_or_else(|e| e.into_inner());
        }
    }
}

/// A helper thread: the task posted to it, if any.
struct Helper {
    task: Mutex<Option<Task>>,
    posted: Condvar,
}

/// The idle list, made by the first batch of each process. A child forked from this process
/// (Python's multiprocessing) inherits the list but not its threads, and its lock held if
/// another thread held it at the fork (that thread is not in the child, so the lock would
/// stay held): the child makes a list of its own and never touches its parent's.
static IDLE: PerProcess<Mutex<Vec<Arc<Helper>>>> = PerProcess::new();

/// This process's idle list.
fn idle() -> &'static Mutex<Vec<Arc<Helper>>> {
    IDLE.get(|| Mutex::new(Vec::new()))
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A new helper thread, asleep until a task is posted to it.
fn spawn() -> Arc<Helper> {
    let helper = Arc::new(Helper {
        task: Mutex::new(None),
        posted: Condvar::new(),
    });
    let me = helper.clone();
    std::thread::Builder::new()
        .name("vibrobed-team".into())
        .spawn(move || loop {
            let task = {
                let mut held = lock(&me.task);
                loop {
                    if let Some(task) = held.take() {
                        break task;
                    }
                    held = me.posted.wait(held).unwrap_or_else(|e| e.into_inner());
                }
            };
            // SAFETY: the batch that posted the task waits for its count-down (Task)
            let part = unsafe { &*task.part };
            if catch_unwind(AssertUnwindSafe(|| part(task.t))).is_err() {
                task.latch.panicked.store(true, Ordering::Release);
            }
            task.latch.count_down();
        })
        .expect("a team thread could not be started");
    helper
}

/// Runs `part(t)` for each t in 1..=`helpers` on helper threads and `lead()` on this thread,
/// all at once, and returns `lead()`'s value once every part has returned. A part that
/// panicked panics here, as a scoped thread's join would. (In a team a member that panics
/// poisons the team's barrier, so that the others panic out of their waits and their parts
/// return.) When `lead()` unwinds, this still waits for the parts and gives the helpers back.
pub fn scope<R>(helpers: usize, part: &(dyn Fn(usize) + Sync), lead: impl FnOnce() -> R) -> R {
    let latch = Arc::new(Latch {
        left: AtomicUsize::new(helpers),
        panicked: AtomicBool::new(false),
        lock: Mutex::new(()),
        done: Condvar::new(),
    });
    let held: Vec<Arc<Helper>> = {
        let mut idle = lock(idle());
        let from = idle.len().saturating_sub(helpers);
        idle.drain(from..).collect()
    };
    let held: Vec<Arc<Helper>> = held
        .into_iter()
        .chain(std::iter::repeat_with(spawn))
        .take(helpers)
        .collect();
    // SAFETY: only the lifetime changes; the guard below waits for every helper to be done
    // with `part` before this function returns or unwinds
    let erased: *const Part = unsafe { std::mem::transmute(part as *const (dyn Fn(usize) + Sync)) };
    for (k, h) in held.iter().enumerate() {
        *lock(&h.task) = Some(Task {
            part: erased,
            t: k + 1,
            latch: latch.clone(),
        });
        h.posted.notify_one();
    }
    // waits for every helper, then gives them back to the idle list, also when `lead()`
    // unwinds
    struct Joined<'a> {
        latch: &'a Latch,
        held: Vec<Arc<Helper>>,
    }
    impl Drop for Joined<'_> {
        fn drop(&mut self) {
            self.latch.wait();
            lock(idle()).append(&mut self.held);
        }
    }
    let value = {
        let _joined = Joined {
            latch: &latch,
            held,
        };
        lead()
    };
    if latch.panicked.load(Ordering::Acquire) {
        panic!("a team thread panicked");
    }
    value
}

#[cfg(test)]
mod tests {
    use super::scope;
    use crate::host::process::{alone, forked_child_succeeds};
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;

    /// The tests one at a time (they share the idle list).
    static ONE: Mutex<()> = Mutex::new(());

    /// Every part runs once, at the same time as the lead (each part and the lead wait for
    /// all to have started), batch after batch on the kept helpers, from two threads at once.
    /// Mutation-checked: parts numbered from 0 fails, and so does a lead that does not wait for
    /// its helpers.
    #[test]
    fn every_part_runs_once_alongside_the_lead_batch_after_batch() {
        let _one = ONE.lock().unwrap_or_else(|e| e.into_inner());
        std::thread::scope(|s| {
            for _ in 0..2 {
                s.spawn(|| {
                    for batch in 0..200 {
                        let helpers = 1 + batch % 3;
                        let started = AtomicUsize::new(0);
                        let ran = AtomicUsize::new(0);
                        let meet = || {
                            started.fetch_add(1, Ordering::AcqRel);
                            while started.load(Ordering::Acquire) < helpers + 1 {
                                std::hint::spin_loop();
                            }
                        };
                        let part = |t: usize| {
                            meet();
                            ran.fetch_add(t, Ordering::AcqRel);
                        };
                        let lead = scope(helpers, &part, || {
                            meet();
                            7
                        });
                        assert_eq!(lead, 7);
                        assert_eq!(ran.load(Ordering::Acquire), helpers * (helpers + 1) / 2);
                    }
                });
            }
        });
    }

    /// A part's panic comes back to the caller once the other parts are done.
    #[test]
    fn a_parts_panic_panics_the_batch() {
        let _one = ONE.lock().unwrap_or_else(|e| e.into_inner());
        let done = AtomicUsize::new(0);
        let part = |t: usize| {
            if t == 2 {
                panic!("part 2");
            }
            done.fetch_add(1, Ordering::AcqRel);
        };
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| scope(3, &part, || ())));
        assert!(r.is_err());
        assert_eq!(done.load(Ordering::Acquire), 2);
        // the helpers go on serving
        assert_eq!(scope(3, &|_| (), || 1), 1);
    }

    /// A lead that panics still waits for its helpers and gives them back to the idle list.
    /// Mutation-checked: the helpers given back after `lead()` returns (skipped by its unwind)
    /// fails.
    #[test]
    fn a_leads_panic_gives_its_helpers_back() {
        let _one = ONE.lock().unwrap_or_else(|e| e.into_inner());
        scope(3, &|_| (), || ());
        let idle = super::lock(super::idle()).len();
        let done = AtomicUsize::new(0);
        let part = |_| {
            done.fetch_add(1, Ordering::AcqRel);
        };
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            scope(3, &part, || panic!("the lead"))
        }));
        assert!(r.is_err());
        assert_eq!(
            done.load(Ordering::Acquire),
            3,
            "the parts ran to their end"
        );
        assert_eq!(
            super::lock(super::idle()).len(),
            idle,
            "the helpers are idle again"
        );
    }

    /// A child forked after a batch (as Python's multiprocessing forks) has the idle list but
    /// not its threads: its batches start helpers of its own and finish (a child that hangs is
    /// ended by an alarm after 20 s, and the test fails). Mutation-checked: without the
    /// process check the child hangs.
    #[test]
    fn a_forked_child_runs_its_batches_on_helpers_of_its_own() {
        if !alone(
            "host::team::helpers::tests::a_forked_child_runs_its_batches_on_helpers_of_its_own",
        ) {
            return;
        }
        let _one = ONE.lock().unwrap_or_else(|e| e.into_inner());
        assert_eq!(scope(2, &|_| (), || 1), 1);
        forked_child_runs_a_batch(|| ());
    }

    /// A child forked while another thread of its parent holds the idle list's lock (a
    /// sweep's team taking its helpers as Python forks) inherits the lock held, by a thread it
    /// does not have: its batches still start and finish. Mutation-checked: a child that takes
    /// its parent's list's lock before it looks at the list's process hangs until its alarm
    /// (and the test before this one still passes).
    #[test]
    fn a_child_forked_while_the_idle_list_is_locked_runs_its_batches() {
        if !alone("host::team::helpers::tests::a_child_forked_while_the_idle_list_is_locked_runs_its_batches") {
            return;
        }
        let _one = ONE.lock().unwrap_or_else(|e| e.into_inner());
        assert_eq!(scope(2, &|_| (), || 1), 1);
        let held = super::lock(super::idle());
        forked_child_runs_a_batch(|| drop(held));
    }

    /// Forks: the child runs a batch of two helpers (status 0 when it ran); the parent runs
    /// `after_fork`, then waits for the child and checks that it exited with 0.
    fn forked_child_runs_a_batch(after_fork: impl FnOnce()) {
        let batch = || {
            let ran = AtomicUsize::new(0);
            let part = |_| {
                ran.fetch_add(1, Ordering::AcqRel);
            };
            scope(2, &part, || 2) == 2 && ran.load(Ordering::Acquire) == 2
        };
        forked_child_succeeds(batch, after_fork);
    }
}
