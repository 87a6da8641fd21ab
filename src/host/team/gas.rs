//! The team's gas passes: the updates' grid passes on the lead, and the depositions into the
//! grid through each thread's private accumulators, summed by cell after a barrier.

use super::*;

impl Team<'_> {
    /// Thread `m`'s part of a gas pass, and its barriers: the depositions into private
    /// accumulators summed by cell, the grid's passes on the lead, the particles' reads and
    /// forces by range.
    ///
    /// # Safety
    /// As [`Team::pass`].
    pub(super) unsafe fn gas_pass(&self, m: &mut Member, pass: Pass, frame: &BaseFrame) {
        let (t, mine) = (m.t, m.mine.clone());
        match pass {
            Pass::GasDeposit => {
                m.t_gas = Instant::now();
                let kernel = |g: &GasState, acc: &mut [i32]| {
                    let mine = &self.particles.all()[mine.clone()];
                    gas_deposit_private(&g.g, frame, mine, acc);
                };
                self.deposit(m, 0, 1, kernel, |g| &g.vol[..]);
            }
            Pass::GasFields => {
                if t == 0 {
                    if let Some(g) = self.gas.write().unwrap().as_mut() {
                        gas_start(g);
                    }
                }
                self.wait(m);
            }
            Pass::GasBeta => {
                let kernel = |g: &GasState, acc: &mut [i32]| {
                    let (all, reads) = (self.particles.all(), self.gas_reads.part(mine.clone()));
                    let mine = &all[mine.clone()];
                    gas_beta_private(&g.g, frame, mine, &g.eps, &g.cells, acc, reads);
                };
                self.deposit(m, 1, DRAG_WORDS, kernel, |g| &g.drag[..]);
            }
            // the grid's passes: the lead alone, one after another; the others wait for them
            // at the barrier after the last
            Pass::GasPredict
            | Pass::GasRhs
            | Pass::GasSolve
            | Pass::GasCorrect
            | Pass::GasCells => {
                if t == 0 {
                    if let Some(g) = self.gas.write().unwrap().as_mut() {
                        grid_pass(pass, g, frame);
                    }
                }
                if pass == Pass::GasCells {
                    self.wait(m);
                }
            }
            // no barrier: what a particle reads of the gas is its own thread's until the next
            // update
            Pass::GasDrag => {
                if let Some(g) = self.gas.read().unwrap().as_ref() {
                    let (all, reads) = (self.particles.all(), self.gas_reads.part(mine.clone()));
                    gas_drag_range(&g.g, frame, &all[mine], &g.cells, reads);
                }
                if t == 0 {
                    *self.gas_seconds.lock().unwrap() += m.t_gas.elapsed().as_secs_f64();
                }
            }
            // the tail adds the gas force unless a list was cut short
            Pass::GasForce if !self.cut_short.load(Ordering::Relaxed) => {}
            Pass::GasForce => {
                let (all, reads) = (self.particles.all(), self.gas_reads.all());
                let forces = self.forces.part(mine.clone());
                gas_force_range(frame, &all[mine.clone()], &reads[mine], forces);
            }
            _ => unreachable!("{} is not a gas pass", pass.name()),
        }
    }

    /// A deposition into the gas grid: `kernel(gas, acc)` of this thread's particles into its
    /// own accumulators (`words` per cell, from `at` cells' worth of words in), a barrier,
    /// then this thread's share of the cells summed over every thread's into `dest(gas)`, and
    /// a barrier.
    ///
    /// # Safety
    /// As [`Team::pass`].
    unsafe fn deposit(
        &self,
        m: &mut Member,
        at: usize,
        words: usize,
        kernel: impl FnOnce(&GasState, &mut [i32]),
        dest: impl FnOnce(&GasState) -> &[AtomicI32],
    ) {
        let cells = self.gas_cells;
        if let Some(g) = self.gas.read().unwrap().as_ref() {
            kernel(g, self.private[m.t].part(at * cells..(at + words) * cells));
        }
        self.wait(m);
        if let Some(g) = self.gas.read().unwrap().as_ref() {
            let share = split(cells, self.threads, m.t);
            sum_private(&self.private, at * cells, words, share, dest(g));
        }
        self.wait(m);
    }
}
