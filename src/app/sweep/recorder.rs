//! What a sweep member records: its segregation index at each series row and the heavy
//! species' enrichment at each snapshot, at the steps `vibrobed run` writes them.

use super::{as_printed, summarise, Member, MemberResult};
use crate::app::drive::{Bed, Now, Records};
use crate::common::layout::Particle;
use crate::measure::diagnostics::enrichment;
use crate::measure::diagnostics::series_row;

/// A member's records, taken at the steps `vibrobed run` writes them: the
/// driver's [`Records`] of a sweep member.
#[derive(Default)]
pub(crate) struct Recorder {
    deltas: Vec<f64>,
    profiles: Vec<[f64; 3]>,
}

impl Recorder {
    pub fn finish(
        self,
        member: Member,
        settle_time: f64,
        particles: Vec<Particle>,
    ) -> MemberResult {
        summarise(member, settle_time, &self.deltas, &self.profiles, particles)
    }
}

impl Records for Recorder {
    fn row(&mut self, bed: &mut dyn Bed, now: &Now) -> anyhow::Result<()> {
        // Δ depends on the positions alone: the forces are not read back
        let r = series_row(bed.model(), bed.time(), now.base_z, now.particles, &[]);
        self.deltas.push(as_printed(r.segregation_index));
        Ok(())
    }

    fn snapshot(&mut self, bed: &mut dyn Bed, now: &Now) -> anyhow::Result<()> {
        self.profiles
            .push(enrichment(bed.model(), now.particles, now.base_z));
        Ok(())
    }

    fn reads_forces(&self) -> bool {
        false
    }
}
