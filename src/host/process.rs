//! What belongs to one process. A child forked from this process (Python's multiprocessing,
//! `ProcessPoolExecutor` on Linux) inherits its memory but none of its threads: a pool whose
//! threads are the parent's never runs the child's work, and a lock that another thread held
//! at the fork stays held for ever. What the host keeps for its threads is kept per process.

use std::marker::PhantomData;
use std::sync::atomic::{AtomicPtr, Ordering};

/// A value made by each process that asks for it: a child forked from the process makes one of
/// its own and never touches its parent's (which stays in the child's memory, unused).
pub struct PerProcess<T> {
    at: AtomicPtr<Owned<T>>,
    /// Sent and shared as a `T` is.
    _value: PhantomData<T>,
}

/// A value and the process that made it.
struct Owned<T> {
    pid: u32,
    value: T,
}

impl<T: Send + Sync> PerProcess<T> {
    /// None made yet.
    pub const fn new() -> PerProcess<T> {
        PerProcess {
            at: AtomicPtr::new(std::ptr::null_mut()),
            _value: PhantomData,
        }
    }

    /// One made already, by this process.
    pub fn with(value: T) -> PerProcess<T> {
        let made = PerProcess::new();
        let owned = Box::new(Owned {
            pid: std::process::id(),
            value,
        });
        made.at.store(Box::into_raw(owned), Ordering::Release);
        made
    }

    /// This process's value, made by `make` on its first call in the process (two threads of
    /// one process that race to make it keep the first one published).
    pub fn get(&self, make: impl Fn() -> T) -> &T {
        let pid = std::process::id();
        loop {
            let at = self.at.load(Ordering::Acquire);
            // SAFETY: a value once published is freed only by the drop of `self`, in the
            // process that made it (a parent's stays in its child, unused)
            if let Some(owned) = unsafe { at.as_ref() } {
                if owned.pid == pid {
                    return &owned.value;
                }
            }
            let mine = Box::into_raw(Box::new(Owned { pid, value: make() }));
            match self
                .at
                .compare_exchange(at, mine, Ordering::AcqRel, Ordering::Acquire)
            {
                // SAFETY: published, so freed only with `self`. A parent's value that this
                // replaced is left as it is: its threads, its locks are not this process's
                Ok(_) => return unsafe { &(*mine).value },
                // another thread of this process published one first: take it
                // SAFETY: `mine` was never published
                Err(_) => drop(unsafe { Box::from_raw(mine) }),
            }
        }
    }
}

impl<T: Send + Sync> Default for PerProcess<T> {
    fn default() -> PerProcess<T> {
        PerProcess::new()
    }
}

impl<T> Drop for PerProcess<T> {
    /// Frees the value when this process made it; a parent's, inherited by a fork, is left
    /// (dropping a pool whose threads are not here would wait for them).
    fn drop(&mut self) {
        let at = *self.at.get_mut();
        // SAFETY: `&mut self`: nothing borrows the value any more
        if let Some(owned) = unsafe { at.as_ref() } {
            if owned.pid == std::process::id() {
                drop(unsafe { Box::from_raw(at) });
            }
        }
    }
}

/// Forks: the child runs `child` under an alarm of 20 s and exits with status 0 when it
/// returns true, 1 when false (a child that hangs is ended by the alarm); the parent runs
/// `after_fork`, then waits for the child, says how it ended and checks that it exited with 0.
/// `child` must not unwind: the child exits without returning to the test harness.
#[cfg(test)]
pub fn forked_child_succeeds(child: impl FnOnce() -> bool, after_fork: impl FnOnce()) {
    // SAFETY: the child runs `child` and exits without unwinding
    match unsafe { libc::fork() } {
        0 => {
            unsafe { libc::alarm(20) };
            let ok = child();
            unsafe { libc::_exit(if ok { 0 } else { 1 }) }
        }
        pid => {
            after_fork();
            assert!(pid > 0, "fork failed");
            let mut status = 0;
            unsafe { libc::waitpid(pid, &mut status, 0) };
            let signal = if libc::WIFSIGNALED(status) {
                libc::WTERMSIG(status)
            } else {
                0
            };
            println!(
                "the child exited: {}, status {}, signal {signal}",
                libc::WIFEXITED(status),
                libc::WEXITSTATUS(status)
            );
            assert!(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0);
        }
    }
}

/// Whether this process is the one test `name` (its path in the crate, as `cargo test` lists
/// it) runs in alone. Called first in a test that forks: where other tests run beside it, it
/// runs the test again in a process of its own (this test binary, the test alone) and checks
/// that it passed there, and says false (the test is done); in that process, true (go on). A
/// fork beside other tests' threads copies whatever state they are in at that instant (a
/// lock held, a pool half made) into the child, which is not what the test is about.
#[cfg(test)]
pub fn alone(name: &str) -> bool {
    const MARK: &str = "VIBROBED_TEST_ALONE";
    if std::env::var_os(MARK).is_some_and(|v| v == name) {
        return true;
    }
    let exe = std::env::current_exe().expect("the test binary's path");
    let out = std::process::Command::new(exe)
        .args([name, "--exact", "--test-threads", "1", "--nocapture"])
        .env(MARK, name)
        .output()
        .expect("the test binary runs again");
    print!("{}", String::from_utf8_lossy(&out.stdout));
    eprint!("{}", String::from_utf8_lossy(&out.stderr));
    let ran = String::from_utf8_lossy(&out.stdout).contains("1 passed");
    assert!(
        out.status.success() && ran,
        "{name} alone in a process of its own: {}",
        out.status
    );
    false
}
