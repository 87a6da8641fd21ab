//! `vibrobed bench --profile`: where a CPU step's time goes (time per pass per step on the
//! settled and the shaken bed, in vacuum and with air), and where a whole run's goes
//! (settling, stepping, records and output).

use crate::app::bench::MIXTURE_A;
use crate::app::bench::{mixture_a, packed_fill};
use crate::common::model::Model;
use crate::common::scenario::Scenario;
use crate::cpu::engine::{CpuEngine, Engine};
use crate::cpu::profile::Profile;
use crate::host::cpu::NATIVE;
use crate::sim::fill::fill;
use crate::sim::Simulation;
use std::time::Instant;

/// One bed of the profile.
pub struct BedProfile {
    /// "settled", "shaken" or "shaken, air".
    pub bed: &'static str,
    pub n: u32,
    pub profile: Profile,
    /// Wall time of the profiled steps, s.
    pub seconds: f64,
    /// At the end: list entries, pairs and touching pairs per particle.
    pub lists: [f64; 3],
}

/// Steps `engine` from step `from` through `steps` more, in the batches a run uses.
fn step(engine: &mut CpuEngine, model: &Model, from: u64, steps: u64) {
    let batch = 256;
    let mut k = from;
    while k < from + steps {
        let m = batch.min(from + steps - k);
        let frames: Vec<_> = (k..k + m).map(|s| model.frame(s)).collect();
        engine.advance(&frames).expect("the bench bed runs");
        k += m;
    }
}

/// `steps` steps of `engine` from step `from`, timed pass by pass, as the profile of `bed`.
fn profiled(
    mut engine: CpuEngine,
    model: &Model,
    from: u64,
    steps: u64,
    bed: &'static str,
) -> BedProfile {
    engine.state.profile = Some(Box::default());
    let t0 = Instant::now();
    step(&mut engine, model, from, steps);
    let seconds = t0.elapsed().as_secs_f64();
    let s = &mut engine.state;
    let n = s.particles.len() as u32;
    let per = |k: usize| k as f64 / n as f64;
    let entries: u32 = s.neighbour_count.iter().sum();
    BedProfile {
        lists: [
            per(entries as usize),
            per(s.pairs.ij.len()),
            per(s.pairs.touching()),
        ],
        bed,
        n,
        profile: *s.profile.take().expect("profiled"),
        seconds,
    }
}

/// Mixture A of `n` particles on the CPU backend (this process's rayon threads), warmed up,
/// then `steps` steps timed pass by pass.
pub fn profile_bed(n: u32, shaken: bool, air: bool, steps: u64) -> BedProfile {
    let mut model = mixture_a(n, shaken);
    if air {
        model.scenario.gas.enabled = true;
        model = Model::new(&model.scenario);
    }
    let mut engine = CpuEngine::new(&model, packed_fill(&model), &NATIVE);
    let warm = steps.max(200);
    step(&mut engine, &model, 0, warm);
    let bed = match (shaken, air) {
        (false, _) => "settled",
        (true, false) => "shaken",
        (true, true) => "shaken, air",
    };
    profiled(engine, &model, warm, steps, bed)
}

/// The shipped Mixture A with air as `vibrobed run` has it: filled and settled as a run does,
/// shaken `shaken_for` s, then `steps` steps timed pass by pass.
pub fn profile_run_bed(shaken_for: f64, steps: u64) -> Result<BedProfile, String> {
    let s = Scenario::from_toml(MIXTURE_A).map_err(|e| e.to_string())?;
    let model = Model::new(&s);
    let particles = fill(&model).map_err(|e| e.to_string())?;
    let mut sim = Simulation::new(
        model.clone(),
        Box::new(CpuEngine::new(&model, particles, &NATIVE)),
    );
    sim.settle().map_err(|e| e.to_string())?;
    let warm = (shaken_for / model.delta_t).round() as u64;
    sim.advance(warm).map_err(|e| e.to_string())?;
    let mut engine = CpuEngine::new(&model, Vec::new(), &NATIVE);
    engine.restore(&sim.engine.state());
    Ok(profiled(
        engine,
        &model,
        warm,
        steps,
        "as a run has it, air",
    ))
}

/// The table `bench --profile` prints for one bed: a line per pass that ran.
pub fn format_profile(b: &BedProfile) -> String {
    let p = &b.profile;
    let per_step = 1e6 * b.seconds / p.steps.max(1) as f64;
    let mut out = format!(
        "cpu N = {} {}: {:.2} µs a step ({:.3e} particle-steps/s), {} steps\n",
        b.n,
        b.bed,
        per_step,
        (b.n as u64 * p.steps) as f64 / b.seconds,
        p.steps
    );
    out.push_str(&format!(
        "  per particle: {:.2} list entries, {:.2} pairs, {:.2} touching\n",
        b.lists[0], b.lists[1], b.lists[2]
    ));
    let team = p.others > 0;
    out.push_str("  pass            µs/step   share   runs/step");
    out.push_str(if team {
        "   waits µs/step: lead, others\n"
    } else {
        "\n"
    });
    for r in p.rows() {
        out.push_str(&format!(
            "  {:<14} {:>8.3} {:>6.1} % {:>9.4}",
            r.pass.name(),
            r.us,
            100.0 * r.share,
            r.runs
        ));
        if team {
            out.push_str(&format!(
                "   {:>8.3} {:>8.3}",
                r.lead_wait_us, r.other_wait_us
            ));
        }
        out.push('\n');
    }
    let outside = b.seconds - p.total();
    out.push_str(&format!(
        "  {:<14} {:>8.3} (between the passes: batching, frames)\n",
        "other",
        1e6 * outside / p.steps.max(1) as f64
    ));
    out
}
