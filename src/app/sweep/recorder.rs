//! What a sweep member records: its segregation index at each series row and the heavy
//! species' enrichment at each snapshot, at the steps `vibrobed run` writes them.

use super::{as_printed, summarise, Member, MemberResult};
use crate::base::cadence::Cadence;
use crate::base::layout::Force;
use crate::base::layout::Particle;
use crate::base::model::Model;
use crate::measure::diagnostics::enrichment;
use crate::measure::diagnostics::series_row;

/// A member's records, taken at the steps `vibrobed run` writes them ([`Cadence`]).
pub(crate) struct Recorder {
    pub cadence: Cadence,
    deltas: Vec<f64>,
    profiles: Vec<[f64; 3]>,
}

impl Recorder {
    pub fn new(model: &Model) -> Recorder {
        let cadence = Cadence::new(model);
        Recorder {
            cadence,
            deltas: Vec::new(),
            profiles: Vec::new(),
        }
    }

    /// Whether step `step` (after settling) takes a series row, a snapshot.
    pub fn wants(&self, step: u64) -> (bool, bool) {
        self.cadence.wants(step)
    }

    /// The next step after `step` that records something.
    pub fn next(&self, step: u64) -> u64 {
        self.cadence.next(step)
    }

    /// Records step `step`: a series row when `forces` are given, a profile when `snap`.
    pub fn record(
        &mut self,
        model: &Model,
        step: u64,
        particles: &[Particle],
        forces: Option<&[Force]>,
        snap: bool,
    ) {
        let base_z = model.frame(step).base_z as f64;
        if let Some(f) = forces {
            let t = step as f64 * model.delta_t;
            let r = series_row(model, t, base_z, particles, f);
            self.deltas.push(as_printed(r.segregation_index));
        }
        if snap {
            self.profiles.push(enrichment(model, particles, base_z));
        }
    }

    pub fn finish(
        self,
        member: Member,
        settle_time: f64,
        particles: Vec<Particle>,
    ) -> MemberResult {
        summarise(member, settle_time, &self.deltas, &self.profiles, particles)
    }
}
