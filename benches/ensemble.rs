//! `cargo bench --bench ensemble [-- REPLICAS STEPS]`: an ensemble of REPLICAS (default 64)
//! Mixture A beds of 1000 particles (air on, 30 Hz, Γ 3.5, seeds 1…), each shaken for STEPS
//! steps (default 20000) from its fill, run as one ensemble on the CPU backend (every core a
//! member at a time) against the same members one after another (each on every core). Prints
//! both wall times, their ratio and particle-steps per second. The GPU backend does not batch
//! replicas yet.

use std::time::Instant;
use vibrobed::sweep::{members, run_ensemble, run_member_on};

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let replicas = *args.first().unwrap_or(&64) as u32;
    let steps = *args.get(1).unwrap_or(&20000);
    let mut s = vibrobed::scenario::Scenario::from_toml(vibrobed::bench::MIXTURE_A).unwrap();
    let dt = vibrobed::model::Model::new(&s).delta_t;
    s.time.duration = steps as f64 * dt;
    // no settling: the fill falls while the base shakes (the throughput is what is measured)
    s.settle.max_time = 0.0;
    s.output.series_interval = s.time.duration / 4.0;
    s.output.snapshot_interval = s.time.duration / 4.0;
    let all = members(&s, &[30.0], &[3.5], replicas);
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let n = 1000.0 * replicas as f64 * steps as f64;
    println!("ensemble: {replicas} replicas × 1000 particles × {steps} steps, CPU backend, {cores} cores");

    let t0 = Instant::now();
    let together = run_ensemble(&s, &all, cores, || {});
    let t_ens = t0.elapsed().as_secs_f64();
    assert!(
        together.iter().all(|r| r.is_ok()),
        "an ensemble member failed"
    );

    let t0 = Instant::now();
    for m in &all {
        run_member_on(&s, m, cores).expect("a member runs");
    }
    let t_seq = t0.elapsed().as_secs_f64();
    println!(
        "as one ensemble: {t_ens:.1} s ({:.3e} particle-steps/s); one after another: {t_seq:.1} s ({:.3e}); ensemble {:.2}× faster",
        n / t_ens,
        n / t_seq,
        t_seq / t_ens
    );
}
