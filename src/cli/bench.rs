//! `vibrobed bench`: particle-steps per second of the CPU and the GPU, side by side.

use anyhow::Result;
use vibrobed::app::bench;
use vibrobed::gpu::fused::GpuStep;
use vibrobed::sim::backend::{Backend, GpuStepArg};

/// Times the settled and the shaken Mixture A bed at each size (or an ensemble), as
/// `vibrobed bench` prints it.
/// One bed size at rest and shaken: each GPU executor of `steps` (unless the backend is the
/// CPU), side by side, then the CPU (when `cpu`).
fn bed_sizes(
    n: u32,
    backend: Backend,
    cpu: bool,
    steps: &[GpuStep],
    adapter: Option<&str>,
    (budget, workgroup): (f64, Option<u32>),
) {
    for shaken in [false, true] {
        if backend != Backend::Cpu {
            let results = bench::bench_gpu(adapter, n, shaken, budget, steps, workgroup);
            for (r, step) in results.iter().zip(steps) {
                match r {
                    Ok(r) => vibrobed::say!("{}", bench::format_result(r)),
                    Err(e) => {
                        vibrobed::say!("gpu {:<7} N = {n:>7}: not run: {e}", step.name())
                    }
                }
            }
            say_ratio(&results);
        }
        if cpu {
            vibrobed::say!(
                "{}",
                bench::format_result(&bench::bench_cpu(n, shaken, budget))
            );
        }
    }
}

/// Mixture A of 1000, shaken, with air against vacuum: on the GPU executors `steps` (unless
/// the backend is the CPU) and on the CPU (when `cpu`).
fn air_against_vacuum(
    backend: Backend,
    cpu: bool,
    steps: &[GpuStep],
    adapter: Option<&str>,
    workgroup: Option<u32>,
) {
    vibrobed::say!("Mixture A, 1000 particles, shaken, with air against vacuum:");
    let mut on: Vec<Vec<GpuStep>> = if cpu { vec![Vec::new()] } else { Vec::new() };
    if backend != Backend::Cpu {
        on.insert(0, steps.to_vec());
    }
    for gpu in on {
        let n_steps = if gpu.is_empty() { 20_000 } else { 2000 };
        let results = bench::bench_air(&gpu, adapter, n_steps, workgroup);
        for r in &results {
            match r {
                Ok((air, vacuum, share)) => vibrobed::say!(
                    "{:<11} with air {:.3e} particle-steps/s (median {:.3e}), vacuum {:.3e} (median {:.3e}): the gas takes {:.0} % of a step (medians){}",
                    format!("{} {}", air.backend, air.executor).trim_end(),
                    air.particle_steps_per_second,
                    air.median_rate(),
                    vacuum.particle_steps_per_second,
                    vacuum.median_rate(),
                    100.0 * share,
                    air.dispatches_per_step
                        .map_or(String::new(), |d| format!("; {d:.3} dispatches/step with air"))
                ),
                Err(e) => vibrobed::say!("not run: {e}"),
            }
        }
        let air: Vec<Result<bench::BenchResult, String>> = results
            .into_iter()
            .map(|r| r.map(|(air, _, _)| air))
            .collect();
        say_ratio(&air);
    }
}

pub fn bench(args: &super::BenchArgs) -> Result<()> {
    let (backend, adapter, budget, workgroup) = (
        Backend::from(args.backend),
        &args.gpu.adapter,
        args.budget,
        args.gpu.gpu_workgroup,
    );
    let sizes = args.sizes.clone();
    // the GPU executors to time: both side by side unless one is named
    let steps: Vec<GpuStep> = match GpuStepArg::from(args.gpu.gpu_step) {
        GpuStepArg::Auto => vec![GpuStep::Fused, GpuStep::Passes],
        GpuStepArg::Fused => vec![GpuStep::Fused],
        GpuStepArg::Passes => vec![GpuStep::Passes],
    };
    let gpu = match backend {
        Backend::Cpu => None,
        Backend::Gpu => Some(vibrobed::host::gpu::open(adapter.as_deref())?),
        Backend::Auto => vibrobed::host::gpu::open(adapter.as_deref()).ok(),
    };
    if args.gpu_only && gpu.is_none() {
        anyhow::bail!("--gpu-only: no GPU to time (--backend gpu, and see `vibrobed adapters`)");
    }
    let cpu = !args.gpu_only;
    if let Some(replicas) = args.ensemble {
        if replicas == 0 {
            anyhow::bail!("--ensemble = 0: must be at least 1");
        }
        if args.ensemble_steps == 0 {
            anyhow::bail!("--ensemble-steps = 0: must be at least 1");
        }
        let cpu_steps = if cpu { 20_000 } else { 0 };
        bench::ensemble(
            gpu.as_ref(),
            replicas,
            cpu_steps,
            args.ensemble_steps,
            &steps,
            workgroup,
        );
        return Ok(());
    }
    check_beds(&sizes, budget)?;
    let sizes = if !sizes.is_empty() {
        sizes
    } else if gpu.is_some() {
        vec![1000, 10_000, 100_000, 1_000_000]
    } else {
        vec![1000, 10_000, 100_000]
    };
    say_machine();
    if let Some(ctx) = &gpu {
        vibrobed::say!("gpu: {}", vibrobed::gpu::describe(&ctx.info));
    }
    drop(gpu);
    for &n in &sizes {
        bed_sizes(
            n,
            backend,
            cpu,
            &steps,
            adapter.as_deref(),
            (budget, workgroup),
        );
    }
    if args.no_air {
        return Ok(());
    }
    air_against_vacuum(backend, cpu, &steps, adapter.as_deref(), workgroup);
    Ok(())
}

/// The fused executor against the passes, when both ran side by side: ratios of the best and
/// of the median repetitions.
fn say_ratio(results: &[Result<bench::BenchResult, String>]) {
    let find = |x: &str| results.iter().flatten().find(|r| r.executor == x);
    if let (Some(f), Some(p)) = (find("fused"), find("passes")) {
        vibrobed::say!(
            "            fused / passes: {:.2}× (best), {:.2}× (median of {} alternating repetitions each)",
            p.seconds / f.seconds,
            p.median_seconds / f.median_seconds,
            f.repeats
        );
    }
}

/// The bench's beds: `--budget` at least 1e4 particle-steps, each of `--sizes` at least
/// [`bench::MIN_SIZE`] particles.
fn check_beds(sizes: &[u32], budget: f64) -> Result<()> {
    if !(budget.is_finite() && budget >= 1e4) {
        anyhow::bail!(
            "--budget = {budget}: give at least 1e4 particle-steps per bed and repetition"
        );
    }
    if let Some(&n) = sizes.iter().find(|&&n| n < bench::MIN_SIZE) {
        anyhow::bail!(
            "--sizes: {n} particles: each bed must hold at least {} (the bench scales \
             Mixture A's 25 mm cell by N/1000, and below that the cell is a few particles wide)",
            bench::MIN_SIZE
        );
    }
    Ok(())
}

/// The machine line every bench starts with.
fn say_machine() {
    vibrobed::say!(
        "machine: {} logical CPUs, rayon threads {}",
        vibrobed::host::threads::logical_cpus(),
        rayon::current_num_threads()
    );
}

/// `vibrobed bench --profile`: time per pass on the CPU, then a short run's split.
pub fn profile(backend: Backend, sizes: Vec<u32>, budget: f64) -> Result<()> {
    if backend != Backend::Cpu {
        anyhow::bail!("--profile times the CPU's passes: use it with --backend cpu");
    }
    check_beds(&sizes, budget)?;
    let sizes = if sizes.is_empty() { vec![1000] } else { sizes };
    say_machine();
    use vibrobed::app::bench_profile::{format_profile, profile_bed};
    for &n in &sizes {
        let steps = ((budget / n as f64) as u64).max(20);
        for (shaken, air) in [(false, false), (true, false), (true, true)] {
            vibrobed::say!("{}", format_profile(&profile_bed(n, shaken, air, steps)));
        }
    }
    // the bed a run shakes (settled, then 0.1 s of shaking), at the cadence of a run
    match vibrobed::app::bench_profile::profile_run_bed(0.1, 20_000) {
        Ok(b) => vibrobed::say!("{}", format_profile(&b)),
        Err(e) => vibrobed::say!("the bed as a run has it: not run: {e}"),
    }
    // a whole run: where the wall time goes besides the steps
    let dir = std::env::temp_dir().join(format!("vibrobed-profile-{}", std::process::id()));
    let mut scenario = vibrobed::common::scenario::Scenario::from_toml(bench::MIXTURE_A)?;
    scenario.time.duration = 0.05;
    scenario.validate()?;
    let model = vibrobed::common::model::Model::new(&scenario);
    let mut opts = vibrobed::app::run::RunOptions::new(&dir);
    opts.backend = Backend::Cpu;
    let summary = vibrobed::app::run::run(model, &opts);
    let _ = std::fs::remove_dir_all(&dir);
    let s = summary?;
    let stepping = s.shake_wall_seconds - s.records_seconds;
    vibrobed::say!(
        "run of scenarios/mixture-a.toml for 0.05 s (series every 1 ms, snapshots every 10 ms): \
         {:.2} s wall: settling {:.2} s ({:.0} %), shaking {:.2} s of which stepping {:.2} s \
         ({:.3e} particle-steps/s) and records {:.3} s ({:.1} % of the shaking); the rest \
         (fill, run.json) {:.2} s",
        s.wall_seconds,
        s.settle_wall_seconds,
        100.0 * s.settle_wall_seconds / s.wall_seconds,
        s.shake_wall_seconds,
        stepping,
        (s.particles * s.steps) as f64 / stepping.max(1e-9),
        s.records_seconds,
        100.0 * s.records_seconds / s.shake_wall_seconds.max(1e-9),
        s.wall_seconds - s.settle_wall_seconds - s.shake_wall_seconds
    );
    Ok(())
}
