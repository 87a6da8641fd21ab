//! Wall time of the gas updates against the whole step, for Mixture A with air:
//! `cargo run --release --example gas_split`.
use std::time::Instant;
use vibrobed::sim::{CpuEngine, Engine, Simulation};

fn main() {
    let mut m = vibrobed::bench::mixture_a(1000, true);
    m.scenario.gas.enabled = true;
    let m = vibrobed::model::Model::new(&m.scenario);
    let mut engine = CpuEngine::new(&m, vibrobed::bench::packed_fill(&m));
    let sim = Simulation::new(m.clone(), Box::new(CpuEngine::new(&m, vec![])));
    let frames: Vec<_> = (0..40_000).map(|k| sim.frame_at(k)).collect();
    engine.advance(&frames[..20_000]).unwrap();
    let g0 = engine.state.gas.as_ref().unwrap().seconds;
    let t0 = Instant::now();
    for chunk in frames[20_000..].chunks(256) {
        engine.advance(chunk).unwrap();
    }
    let total = t0.elapsed().as_secs_f64();
    let g = engine.state.gas.as_ref().unwrap();
    let gas = g.seconds - g0;
    println!(
        "20000 steps: {total:.3} s, gas updates {gas:.3} s ({:.1} %), {:.3e} particle-steps/s; last update {} sweeps",
        100.0 * gas / total,
        2e7 / total,
        g.sweeps
    );
}
