//! Whether a batch of steps runs on the host's team ([`super::workers::Workers::team`]) or on
//! the serial step ([`super::CpuState::step`], whose passes go to the host's threads from
//! [`super::PAR_THRESHOLD`] items on). Both give the same bytes, so the choice may change
//! from batch to batch; it follows their measured speed. On a quiet machine the team is the
//! faster; when another process holds a core, a team's threads wait for each other at every
//! barrier and one thread is faster. So the engine runs the faster of the two by their
//! latest seconds per step, and now and then runs one batch on the other to see whether
//! that has changed: after a look that confirms the choice the next look comes twice as late
//! (up to [`LOOK_MAX`] batches), and the choice's estimate rising past the other's last look
//! calls one at once (a machine that became busy, or a look that was lucky). A look is the
//! first [`LOOK_STEPS`] steps of a batch, so that looking at a slow team costs little.

/// Who runs a batch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Executor {
    /// The serial step (its passes on the host's threads when large).
    Step,
    /// The team of threads.
    Team,
}

/// Batches between two looks at the other executor, at first and after a change.
pub const LOOK_MIN: u32 = 8;
/// The most batches between two looks.
pub const LOOK_MAX: u32 = 128;
/// The choice's estimate this much above the other's last look calls a look.
const SLOWER: f64 = 1.1;
/// Batches shorter than this are run on the choice and not timed (too short to say).
pub const MIN_STEPS: usize = 32;
/// The steps of a look: a batch's first this many run on the other executor, the rest on the
/// choice (the engine, where a batch has room for both).
pub const LOOK_STEPS: usize = 64;

/// The choice between the two executors, and the figures it rests on.
#[derive(Clone, Debug)]
pub struct Adapt {
    /// Seconds per step of each (Step, Team): the choice's an average of its latest batches,
    /// the other's its last look.
    estimate: [Option<f64>; 2],
    choice: Executor,
    /// Batches on the choice since the last look, and how many until the next.
    since: u32,
    every: u32,
    /// Batches on the choice since it became the choice.
    held: u32,
    /// The choice before, and its interval between looks then.
    left: Option<(Executor, u32)>,
}

impl Default for Adapt {
    fn default() -> Adapt {
        Adapt {
            estimate: [None, None],
            choice: Executor::Team,
            since: 0,
            every: LOOK_MIN,
            held: 0,
            left: None,
        }
    }
}

fn slot(e: Executor) -> usize {
    match e {
        Executor::Step => 0,
        Executor::Team => 1,
    }
}

fn other(e: Executor) -> Executor {
    match e {
        Executor::Step => Executor::Team,
        Executor::Team => Executor::Step,
    }
}

impl Adapt {
    /// Who runs the next batch: the choice, or the other one when it is time to look.
    pub fn next(&self) -> Executor {
        let look = other(self.choice);
        if self.estimate[slot(look)].is_none() && self.estimate[slot(self.choice)].is_some() {
            return look;
        }
        if self.since >= self.every {
            look
        } else {
            self.choice
        }
    }

    /// The current choice (what runs between looks).
    pub fn choice(&self) -> Executor {
        self.choice
    }

    /// A batch of `steps` steps ran on `e` in `seconds`.
    pub fn record(&mut self, e: Executor, steps: usize, seconds: f64) {
        if steps < MIN_STEPS {
            return;
        }
        let per_step = seconds / steps as f64;
        let est = &mut self.estimate[slot(e)];
        let before = *est;
        // the choice's estimate averages its batches; a look's stands alone (the one before
        // it is old)
        *est = Some(match before {
            Some(b) if e == self.choice => 0.5 * (b + per_step),
            _ => per_step,
        });
        if e == self.choice {
            self.since += 1;
            self.held += 1;
            let now = self.estimate[slot(e)].unwrap_or(0.0);
            if self.estimate[slot(other(e))].is_some_and(|o| now > SLOWER * o) {
                self.since = self.every;
            }
            return;
        }
        // a look: keep the faster
        self.since = 0;
        let [step, team] = self.estimate.map(|s| s.unwrap_or(f64::INFINITY));
        let faster = if step < team {
            Executor::Step
        } else {
            Executor::Team
        };
        if faster == self.choice {
            self.every = (2 * self.every).min(LOOK_MAX);
            return;
        }
        // back to the one just left within a few batches: that change was a lucky look, and
        // the old choice goes on as if the look had confirmed it
        let was = self.every;
        self.every = match self.left {
            Some((back, every)) if back == faster && self.held < LOOK_MIN => {
                (2 * every).min(LOOK_MAX)
            }
            _ => LOOK_MIN,
        };
        self.left = Some((self.choice, was));
        self.choice = faster;
        self.held = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::{Adapt, Executor, LOOK_MAX};

    /// Runs `batches` batches of 100 steps on a machine where a step takes `step` s on the
    /// serial step and `team` s on the team; returns how many ran on the team.
    fn drive(a: &mut Adapt, batches: usize, step: f64, team: f64) -> usize {
        let mut on_team = 0;
        for _ in 0..batches {
            let e = a.next();
            let per = if e == Executor::Team { team } else { step };
            on_team += (e == Executor::Team) as usize;
            a.record(e, 100, 100.0 * per);
        }
        on_team
    }

    #[test]
    fn a_quiet_machine_keeps_the_team_and_looks_ever_less_often() {
        let mut a = Adapt::default();
        let on_team = drive(&mut a, 1000, 1.2e-5, 1.0e-5);
        assert_eq!(a.choice(), Executor::Team);
        // the looks at the step: one at the start, then ever rarer
        assert!(
            1000 - on_team <= 15,
            "{} batches on the step",
            1000 - on_team
        );
    }

    #[test]
    fn a_busy_machine_moves_to_the_step_and_back_when_quiet_again() {
        let mut a = Adapt::default();
        drive(&mut a, 300, 1.2e-5, 1.0e-5);
        // another process takes a core: the team becomes 3 times slower than the step
        let on_team = drive(&mut a, 300, 1.2e-5, 3.6e-5);
        assert_eq!(a.choice(), Executor::Step);
        assert!(on_team <= 15, "{on_team} of 300 busy batches on the team");
        // quiet again: back to the team within the longest interval between looks
        let on_team = drive(&mut a, 2 * LOOK_MAX as usize, 1.2e-5, 1.0e-5);
        assert_eq!(a.choice(), Executor::Team);
        assert!(
            on_team >= LOOK_MAX as usize,
            "{on_team} quiet batches on the team"
        );
    }

    /// On a busy machine the team's batches vary: now and then one runs fast. A look that
    /// happens on such a batch must not keep the team for long.
    #[test]
    fn a_lucky_look_at_the_team_is_undone_within_a_few_batches() {
        let mut a = Adapt::default();
        let mut on_team = 0;
        let mut team_batches = 0;
        for _ in 0..2000 {
            let e = a.next();
            let per = if e == Executor::Team {
                team_batches += 1;
                if team_batches % 3 == 0 {
                    0.9e-5
                } else {
                    3.6e-5
                }
            } else {
                1.2e-5
            };
            on_team += (e == Executor::Team) as usize;
            a.record(e, 100, 100.0 * per);
        }
        assert!(on_team <= 100, "{on_team} of 2000 busy batches on the team");
    }

    #[test]
    fn short_batches_are_not_timed() {
        let mut a = Adapt::default();
        a.record(Executor::Team, 3, 1.0);
        a.record(Executor::Step, 3, 1e-9);
        assert_eq!(a.next(), Executor::Team);
        assert_eq!(a.choice(), Executor::Team);
    }
}
