//! Time spent in each pass of the CPU step for the shaken Mixture A bed:
//! `cargo run --release --example pass_times -- [N]`.
use std::time::Instant;
use vibrobed::bench::{mixture_a, packed_fill};
use vibrobed::passes::{Pass, ALL, BUILD, STEP};
use vibrobed::sim::{CpuEngine, Simulation};

fn main() {
    let n: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    let model = mixture_a(n, true);
    let steps = 20_000_000 / n as u64;
    let sim = Simulation::cpu(model.clone(), packed_fill(&model));
    let frames: Vec<_> = (0..2 * steps).map(|s| sim.frame_at(s)).collect();
    let mut eng = CpuEngine::new(&model, packed_fill(&model));
    let mut t = [0f64; ALL.len()];
    let mut builds = 0u64;
    let index = |p: Pass| ALL.iter().position(|&q| q == p).unwrap();
    for (s, frame) in frames.iter().enumerate() {
        eng.state.frame = *frame;
        let measure = s as u64 >= steps;
        let mut run = |p: Pass, eng: &mut CpuEngine| {
            let t0 = Instant::now();
            eng.state.run(p);
            if measure {
                t[index(p)] += t0.elapsed().as_secs_f64();
            }
        };
        if eng.state.lists_stale() {
            builds += measure as u64;
            for p in BUILD {
                run(p, &mut eng);
            }
        }
        for p in STEP {
            run(p, &mut eng);
        }
    }
    let total: f64 = t.iter().sum();
    println!(
        "N = {n}: lists rebuilt every {:.1} steps",
        steps as f64 / builds.max(1) as f64
    );
    for (k, pass) in ALL.iter().enumerate() {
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
}
