//! `cargo bench --bench ensemble [-- REPLICAS STEPS GPU_STEPS]`: an ensemble of REPLICAS
//! (default 64) Mixture A beds of 1000 particles (air on, 30 Hz, Γ 3.5, seeds 1…), each shaken
//! from its fill, run as one ensemble against the same members one after another, on the CPU
//! backend (STEPS steps each, default 20000; the ensemble runs a member per core, one after
//! another each member uses every core) and on the GPU when there is an adapter (GPU_STEPS
//! each, default 2000; the ensemble advances every replica in the same dispatches, one after
//! another each member is a GPU run of its own). Prints the wall times, their ratio and
//! particle-steps per second, with the device.

use std::time::Instant;
use vibrobed::scenario::Scenario;
use vibrobed::sweep::{members, run_ensemble, run_member_gpu, run_member_on, Member};

/// The benchmark's scenario: `steps` steps of shaking from the fill (no settling: the fill
/// falls while the base shakes; the throughput is what is measured), four records.
fn scenario(steps: u64) -> Scenario {
    let mut s = Scenario::from_toml(vibrobed::bench::MIXTURE_A).unwrap();
    let dt = vibrobed::model::Model::new(&s).delta_t;
    s.time.duration = steps as f64 * dt;
    s.settle.max_time = 0.0;
    s.output.series_interval = s.time.duration / 4.0;
    s.output.snapshot_interval = s.time.duration / 4.0;
    s
}

fn report(what: &str, replicas: u32, steps: u64, together: f64, apart: f64) {
    let n = 1000.0 * replicas as f64 * steps as f64;
    println!(
        "{what}: as one ensemble {together:.1} s ({:.3e} particle-steps/s); one after another {apart:.1} s ({:.3e}); ensemble {:.2}× faster",
        n / together,
        n / apart,
        apart / together
    );
}

fn all(s: &Scenario, replicas: u32) -> Vec<Member> {
    members(s, &[30.0], &[3.5], replicas)
}

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let replicas = *args.first().unwrap_or(&64) as u32;
    let steps = *args.get(1).unwrap_or(&20000);
    let gpu_steps = *args.get(2).unwrap_or(&2000);
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);

    match vibrobed::gpu::GpuContext::open(None) {
        Ok(ctx) => {
            let s = scenario(gpu_steps);
            let ms = all(&s, replicas);
            println!(
                "ensemble on the GPU ({}): {replicas} replicas × 1000 particles × {gpu_steps} steps",
                vibrobed::gpu::describe(&ctx.info)
            );
            let t0 = Instant::now();
            let together = vibrobed::ensemble::run_members(&ctx, &s, &ms, || {});
            let t_ens = t0.elapsed().as_secs_f64();
            assert!(together.iter().all(|r| r.is_ok()), "a replica failed");
            let t0 = Instant::now();
            for m in &ms {
                run_member_gpu(&ctx, &s, m).expect("a member runs");
            }
            let t_seq = t0.elapsed().as_secs_f64();
            report("GPU", replicas, gpu_steps, t_ens, t_seq);
            // what each separate run pays before its first step: its pipelines and buffers
            let model = vibrobed::model::Model::new(&ms[0].scenario(&s));
            let fill = vibrobed::fill::fill(&model).unwrap();
            let t0 = Instant::now();
            let mut e = vibrobed::gpu::engine::GpuEngine::new(ctx.clone(), &model, &fill);
            vibrobed::sim::Engine::sync(&mut e);
            let t_new = t0.elapsed().as_secs_f64();
            println!(
                "  of which setting up each separate run (pipelines, buffers): {t_new:.2} s, {:.1} s in all",
                t_new * replicas as f64
            );
        }
        Err(e) => println!("no GPU ensemble: {e}"),
    }

    let s = scenario(steps);
    let ms = all(&s, replicas);
    println!(
        "ensemble on the CPU backend ({cores} cores): {replicas} replicas × 1000 particles × {steps} steps"
    );
    let t0 = Instant::now();
    let together = run_ensemble(&s, &ms, cores, || {});
    let t_ens = t0.elapsed().as_secs_f64();
    assert!(together.iter().all(|r| r.is_ok()), "a member failed");
    let t0 = Instant::now();
    for m in &ms {
        run_member_on(&s, m, cores).expect("a member runs");
    }
    let t_seq = t0.elapsed().as_secs_f64();
    report("CPU", replicas, steps, t_ens, t_seq);
}
