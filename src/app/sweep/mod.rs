//! `vibrobed sweep`: a phase diagram over frequency and Γ, each point run by R replicas (seeds
//! `seed`, `seed + 1`, …), classified from the heavy species' profile over the bed's thirds.
//!
//! Each member is a full run of the scenario at its (f, Γ, seed): fill, settle, shake for
//! `time.duration`. It records the segregation index at every `output.series_interval` (as
//! `series.csv` would hold it) and the heavy species' enrichment in the bed's bottom, middle
//! and top thirds at every `output.snapshot_interval` (from the positions a snapshot would
//! hold), so that a member run in-process and the same point run by `vibrobed run` (the
//! `--emit-jobs` route) give the same row to the last digit.
//!
//! Classification ([`classify`]): the bed's height H is twice the mean centre height; a
//! particle's third is z/H in [0, 1/3), [1/3, 2/3) or [2/3, ∞). The enrichment of a third is its
//! heavy fraction over the whole bed's heavy fraction (1 when the third is empty), averaged over
//! the snapshots of the run's second half. The state is *mixed* when every enrichment is within
//! [`ENRICHMENT_TOLERANCE`] of 1; else *sandwich* (light–heavy–light, as Burtally, King & Swift
//! 2002 saw with air) when the middle third is enriched beyond the tolerance and both the bottom
//! and the top are depleted (below 1); else *heavy-on-top* when the top third is richer than the
//! bottom one, and *heavy-at-bottom* otherwise.

use crate::common::layout::Particle;
use crate::common::model::Model;
use crate::common::scenario::Scenario;
use crate::io::output::Snapshot;
use crate::io::render::Rgb;
use crate::measure::diagnostics::enrichment;
use crate::sim::Simulation;
use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

pub mod cache;
mod diagram;
pub mod ensemble;
mod files;
mod recorder;
mod runner;

pub use diagram::{phase_diagram, point_states};
pub use files::{
    collect, columns, continue_from, csv_header, csv_text, emit_jobs, finish, member_from_run,
    parse_csv, read_csv, row, write_csv, Cell, Plan, Print,
};
pub(crate) use recorder::Recorder;

/// Most members of one sweep.
pub const MAX_MEMBERS: usize = 100_000;
pub use runner::{
    members_at_once, run_ensemble, run_member, run_member_gpu, run_member_on, run_members_on,
    run_rest, to_run, validate_members, Outcome,
};

/// An enrichment within this of 1 counts as no enrichment.
pub const ENRICHMENT_TOLERANCE: f64 = 0.2;

/// A segregation state (or a member that failed, which has none).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum State {
    Mixed,
    HeavyOnTop,
    Sandwich,
    HeavyAtBottom,
    /// The member's bed failed (a health check, an overflow): sweep.csv says why.
    Failed,
}

impl State {
    pub fn name(self) -> &'static str {
        match self {
            State::Mixed => "mixed",
            State::HeavyOnTop => "heavy-on-top",
            State::Sandwich => "sandwich",
            State::HeavyAtBottom => "heavy-at-bottom",
            State::Failed => "failed",
        }
    }
    pub fn parse(s: &str) -> Option<State> {
        [
            State::Mixed,
            State::HeavyOnTop,
            State::Sandwich,
            State::HeavyAtBottom,
            State::Failed,
        ]
        .into_iter()
        .find(|x| x.name() == s)
    }
    /// The state's colour in the phase diagram.
    pub fn colour(self) -> Rgb {
        match self {
            State::Mixed => [200, 200, 200],
            State::HeavyOnTop => [210, 60, 40],
            State::Sandwich => [240, 180, 40],
            State::HeavyAtBottom => [50, 90, 200],
            State::Failed => [60, 60, 60],
        }
    }
}

/// The state of a profile: enrichment of the heavy species in the [bottom, middle, top] thirds.
pub fn classify(enrichment: [f64; 3]) -> State {
    let [bottom, middle, top] = enrichment;
    if enrichment
        .iter()
        .all(|e| (e - 1.0).abs() <= ENRICHMENT_TOLERANCE)
    {
        State::Mixed
    } else if middle > 1.0 + ENRICHMENT_TOLERANCE && bottom < 1.0 && top < 1.0 {
        State::Sandwich
    } else if top > bottom {
        State::HeavyOnTop
    } else {
        State::HeavyAtBottom
    }
}

/// An inclusive range `start:stop:step` of values.
pub fn parse_range(flag: &str, text: &str) -> Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(':').collect();
    let num = |s: &str| -> Result<f64> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| anyhow!("{flag} = {text:?}: {s:?} is not a number"))
    };
    let (a, b, step) = match parts.as_slice() {
        [x] => (num(x)?, num(x)?, 1.0),
        [a, b] => bail!(
            "{flag} = {text:?}: give the step too, START:STOP:STEP (e.g. {}:{}:5), or one value",
            a.trim(),
            b.trim()
        ),
        [a, b, s] => (num(a)?, num(b)?, num(s)?),
        _ => bail!("{flag} = {text:?}: give START:STOP:STEP, e.g. 10:60:5, or one value"),
    };
    if a <= 0.0 || b < a {
        bail!("{flag} = {text:?}: need 0 < START <= STOP");
    }
    if step <= 0.0 {
        bail!("{flag} = {text:?}: STEP must be positive");
    }
    let n = ((b - a) / step + 1e-9).floor() as usize + 1;
    if n > 10_000 {
        bail!("{flag} = {text:?}: {n} values; at most 10000");
    }
    Ok((0..n).map(|k| a + k as f64 * step).collect())
}

/// One member of the ensemble: a point and a replica.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Member {
    pub frequency: f64,
    pub gamma: f64,
    pub replica: u32,
    pub seed: u64,
}

impl Member {
    /// A file-name-safe name, e.g. `f30-g3.5-r0`.
    pub fn name(&self) -> String {
        format!("f{}-g{}-r{}", self.frequency, self.gamma, self.replica)
    }
    /// The scenario of this member: the base one at this frequency, Γ and seed.
    pub fn scenario(&self, base: &Scenario) -> Scenario {
        let mut s = base.clone();
        s.vibration.frequency = self.frequency;
        s.vibration.gamma = Some(self.gamma);
        s.vibration.amplitude = None;
        s.seed = self.seed;
        s
    }
}

/// Every (f, Γ) point times every replica, f slowest.
pub fn members(base: &Scenario, freqs: &[f64], gammas: &[f64], replicas: u32) -> Vec<Member> {
    let mut v = Vec::new();
    for &f in freqs {
        for &g in gammas {
            for r in 0..replicas {
                v.push(Member {
                    frequency: f,
                    gamma: g,
                    replica: r,
                    seed: base.seed.wrapping_add(r as u64),
                });
            }
        }
    }
    v
}

/// What one member gave.
#[derive(Debug, Clone, PartialEq)]
pub struct MemberResult {
    pub member: Member,
    /// How long the member settled before the shaking began, s.
    pub settle_time: f64,
    pub final_segregation: f64,
    /// Mean segregation index over the second half of the series.
    pub mean_segregation: f64,
    pub enrichment: [f64; 3],
    pub state: State,
    /// Why the member failed (state `failed`; its figures are NaN).
    pub reason: Option<String>,
    /// The particles at the end (for the equality test against a single run).
    pub particles: Vec<Particle>,
}

impl MemberResult {
    /// A member that failed, for `reason`: no figures, state `failed`.
    pub fn failed(member: Member, reason: String) -> MemberResult {
        MemberResult {
            member,
            settle_time: f64::NAN,
            final_segregation: f64::NAN,
            mean_segregation: f64::NAN,
            enrichment: [f64::NAN; 3],
            state: State::Failed,
            reason: Some(reason),
            particles: Vec::new(),
        }
    }
}

/// The Δ as `series.csv` prints it.
pub(crate) fn as_printed(x: f64) -> f64 {
    format!("{x:.7e}").parse().unwrap_or(f64::NAN)
}

/// The summary of a member's run from its records.
pub(crate) fn summarise(
    member: Member,
    settle_time: f64,
    deltas: &[f64],
    profiles: &[[f64; 3]],
    particles: Vec<Particle>,
) -> MemberResult {
    let half = &deltas[deltas.len() / 2..];
    let mean_segregation = half.iter().sum::<f64>() / half.len().max(1) as f64;
    let second = &profiles[profiles.len() / 2..];
    let mut e = [0.0; 3];
    for p in second {
        for k in 0..3 {
            e[k] += p[k] / second.len() as f64;
        }
    }
    if second.is_empty() {
        e = [1.0; 3];
    }
    MemberResult {
        member,
        settle_time,
        final_segregation: *deltas.last().unwrap_or(&f64::NAN),
        mean_segregation,
        enrichment: e,
        state: classify(e),
        reason: None,
        particles,
    }
}
