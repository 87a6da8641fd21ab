//! Time spent in each pass of the CPU step for the shaken Mixture A bed.
use std::time::Instant;
use vibrobed::bench::{mixture_a, packed_fill};
use vibrobed::passes::STEP;
use vibrobed::sim::{CpuEngine, Engine};

fn main() {
    let n: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    let model = mixture_a(n, true);
    let mut sim = vibrobed::sim::Simulation::cpu(model.clone(), packed_fill(&model));
    sim.advance(20_000_000 / n as u64).unwrap();
    let mut eng = CpuEngine::new(&model, sim.engine.particles());
    eng.state.slots = sim.engine.slots();
    let steps = 20_000_000 / n as u64;
    let frames: Vec<_> = (0..steps).map(|s| sim.frame_at(sim.step + s)).collect();
    let mut t = [0f64; 6];
    rayon::scope(|_| {
        for s in 0..steps {
            eng.state.frame = frames[s as usize];
            for (k, pass) in STEP.iter().enumerate() {
                let t0 = Instant::now();
                eng.state.run(*pass);
                t[k] += t0.elapsed().as_secs_f64();
            }
        }
    });
    let total: f64 = t.iter().sum();
    for (k, pass) in STEP.iter().enumerate() {
        println!(
            "{:<11} {:>8.3} µs/step {:>5.1} %",
            pass.name(),
            t[k] / steps as f64 * 1e6,
            100.0 * t[k] / total
        );
    }
    println!(
        "total {:.3} µs/step, {:.3e} particle-steps/s",
        total / steps as f64 * 1e6,
        (n as u64 * steps) as f64 / total
    );
    let _ = eng.backend();
}
