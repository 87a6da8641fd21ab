//! The team's list build: each thread its particles' lists and pairs, the lead the pairs'
//! layout between them.

use super::*;

impl Team<'_> {
    /// The list build: each thread builds its particles' lists and counts their pairs; the
    /// lead lays the pairs out; each fills its particles' pairs and links ([`Pairs::build`],
    /// range by range).
    ///
    /// # Safety
    /// As [`Team::pass`].
    pub(super) unsafe fn neighbours(&self, m: &mut Member, frame: &BaseFrame) {
        let mine = m.mine.clone();
        let inputs = ListInputs {
            p: &self.p,
            frame,
            particles: self.particles.all(),
            cell_start: self.cell_start.all(),
            sorted: self.sorted.all(),
            overflow: self.list_overflow,
        };
        let lists = self
            .lists
            .part(mine.start * MAX_NEIGHBOURS..mine.end * MAX_NEIGHBOURS);
        let (counts, built_at) = (
            self.list_count.part(mine.clone()),
            self.built_at.part(mine.clone()),
        );
        neighbours_range(&inputs, mine.start, lists, counts, built_at);
        upper_range(lists, counts, mine.start, self.upper.part(mine.clone()));
        self.wait(m);
        if m.t == 0 {
            self.max_moved.store(0, Ordering::Relaxed);
            let pairs = &mut self.pairs.part(0..1)[0];
            self.fill_to.part(0..1)[0] =
                pairs.lay_out(&self.p, self.upper.all(), self.list_count.all());
            self.cut_short.store(false, Ordering::Relaxed);
        }
        self.wait(m);
        let (all, lists, counts) = (
            self.particles.all(),
            self.lists.all(),
            self.list_count.all(),
        );
        if self.pairs.all()[0].fill(self.fill_to.all()[0], all, lists, counts, mine) {
            self.cut_short.store(true, Ordering::Relaxed);
        }
        self.wait(m);
    }
}
