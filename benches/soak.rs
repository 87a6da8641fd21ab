//! `cargo bench --bench soak`: 10⁶ steps of Mixture A with air on the CPU backend (about 2.6
//! simulated seconds). Prints, every 10⁴ steps, the kinetic energy, the particles in the
//! container and the resident memory, then the summary: no particle lost, the energy bounded
//! (its largest value against the mean), the memory flat (last sample against the first after
//! the warm-up). `cargo bench --bench soak -- STEPS` runs another length.

fn main() {
    let steps: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(1_000_000);
    println!(
        "soak: {steps} steps of scenarios/mixture-a.toml (air on), CPU backend, {} threads",
        rayon::current_num_threads()
    );
    let samples = match vibrobed::app::bench::soak(steps, 100) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("soak failed: {e}");
            std::process::exit(1);
        }
    };
    println!(
        "{:>8} {:>9} {:>12} {:>9} {:>9} {:>8}",
        "step", "t (s)", "KE (J)", "particles", "RSS (kB)", "wall (s)"
    );
    for s in samples.iter().step_by(10).chain(samples.last()) {
        println!(
            "{:>8} {:>9.4} {:>12.4e} {:>9} {:>9} {:>8.1}",
            s.step, s.t, s.kinetic_energy, s.particles, s.rss_kb, s.wall_seconds
        );
    }
    let n0 = samples[0].particles;
    let lost = samples
        .iter()
        .map(|s| n0 - s.particles.min(n0))
        .max()
        .unwrap_or(0);
    let ke: Vec<f64> = samples.iter().map(|s| s.kinetic_energy).collect();
    let mean = ke.iter().sum::<f64>() / ke.len() as f64;
    let max = ke.iter().cloned().fold(0.0, f64::max);
    let half = ke.len() / 2;
    let first = ke[..half].iter().sum::<f64>() / half as f64;
    let second = ke[half..].iter().sum::<f64>() / (ke.len() - half) as f64;
    let warm = &samples[samples.len().min(5) - 1];
    let last = samples.last().unwrap();
    let last_wall = last.wall_seconds;
    println!(
        "particles lost: {lost}; kinetic energy: mean {mean:.4e} J, max {max:.4e} J ({:.2}× the mean), first half {first:.4e} J, second half {second:.4e} J; \
         memory: {} kB after the warm-up, {} kB at the end ({:+} kB); {} steps in {last_wall:.1} s ({:.3e} particle-steps/s)",
        max / mean,
        warm.rss_kb,
        last.rss_kb,
        last.rss_kb as i64 - warm.rss_kb as i64,
        last.step,
        (last.step as f64 * n0 as f64) / last_wall
    );
    let ok = lost == 0 && ke.iter().all(|e| e.is_finite()) && max < 20.0 * mean;
    if !ok {
        eprintln!(
            "soak: FAILED (a particle lost, a non-finite energy, or an energy above 20× its mean)"
        );
        std::process::exit(1);
    }
}
