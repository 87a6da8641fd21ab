//! `vibrobed bench`: particle-steps per second for the settled and the shaken Mixture A bed
//! (no gas) at several sizes. A bed of N particles is Mixture A in a container N/1000 times
//! as wide, so its depth and physics stay those of the paper's case.

use crate::app::drive::{self, Bed, Failure, Now, Records, WallTimes};
use crate::app::sweep::ensemble::run_members;
use crate::common::layout::Particle;
use crate::common::model::Model;
use crate::common::rng::Rng;
use crate::common::scenario::Scenario;
use crate::cpu::engine::CpuEngine;
use crate::cpu::engine::Engine;
use crate::gpu::describe;
use crate::gpu::engine::GpuEngine;
use crate::gpu::engine::BATCH;
use crate::gpu::fused::GpuStep;
use crate::gpu::fused::StepOptions;
use crate::gpu::GpuContext;
use crate::host::cpu::NATIVE;
use crate::host::gpu::open;
use crate::host::threads::logical_cpus;
use crate::measure::diagnostics;
use crate::measure::health::inside;
use crate::say;
use crate::sim::backend::GpuChoice;
use crate::sim::backend::GpuStepArg;
use crate::sim::driver::Driver;
use crate::sim::fill::fill;
use crate::sim::Simulation;
use std::time::Instant;

pub const MIXTURE_A: &str = include_str!("../../scenarios/mixture-a.toml");

#[derive(Debug, Clone)]
pub struct BenchResult {
    pub backend: &'static str,
    /// The GPU executor ("fused" or "passes"); empty on the CPU.
    pub executor: &'static str,
    /// GPU dispatches per step (on average over the timed steps); none on the CPU.
    pub dispatches_per_step: Option<f64>,
    pub n: u32,
    pub shaken: bool,
    pub steps: u64,
    /// Timed repetitions.
    pub repeats: usize,
    /// Best of the repetitions, s.
    pub seconds: f64,
    /// Median of the repetitions, s.
    pub median_seconds: f64,
    /// From the best repetition.
    pub particle_steps_per_second: f64,
}

impl BenchResult {
    /// Particle-steps per second from the median repetition.
    pub fn median_rate(&self) -> f64 {
        self.particle_steps_per_second * self.seconds / self.median_seconds
    }
}

/// The smallest bed the bench times: Mixture A's cell scaled to 50 particles is 1.25 mm wide.
pub const MIN_SIZE: u32 = 50;

/// Mixture A scaled to `n` particles, gas off.
pub fn mixture_a(n: u32, shaken: bool) -> Model {
    let mut s = Scenario::from_toml(MIXTURE_A).expect("the bundled scenario parses");
    s.container.width *= n as f64 / s.particles.count as f64;
    s.particles.count = n;
    s.gas.enabled = false;
    if !shaken {
        s.vibration.gamma = Some(0.0);
        s.vibration.amplitude = None;
    }
    s.validate().expect("the scaled bundled scenario is valid");
    Model::new(&s)
}

/// A packed start: rows of a triangular lattice from the base up with a 2 % gap, species in
/// random order, so that a bed of any size needs only a short settling.
pub fn packed_fill(model: &Model) -> Vec<Particle> {
    let s = &model.scenario;
    let d = model.d_max() * 1.02;
    let w = s.container.width;
    let per_row = ((w - d) / d).floor() as usize;
    let mut species: Vec<u32> = Vec::new();
    for (k, &c) in model.counts.iter().enumerate() {
        species.extend(std::iter::repeat_n(k as u32, c as usize));
    }
    Rng::new(s.seed).shuffle(&mut species);
    species
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            let (row, col) = (i / per_row, i % per_row);
            let x = d / 2.0 + col as f64 * d + if row % 2 == 1 { d / 2.0 } else { 0.0 };
            let z = d / 2.0 + row as f64 * d * 0.866;
            Particle {
                pos: [x as f32, z as f32],
                radius: (s.species[k as usize].diameter / 2.0) as f32,
                species: k,
                ..Default::default()
            }
        })
        .collect()
}

/// Timed repetitions per bed: the machine is shared, so the best of a few is the figure of
/// the code and the spread says how noisy the machine was.
pub const REPEATS: usize = 3;

/// Times one bed on the CPU backend: warm up, then measure [`REPEATS`] times.
pub fn bench_cpu(n: u32, shaken: bool, budget: f64) -> BenchResult {
    let model = mixture_a(n, shaken);
    let particles = packed_fill(&model);
    let engine = Box::new(CpuEngine::new(&model, particles, &NATIVE));
    bench_engine(model, engine, n, shaken, budget)
}

/// Times one bed on a GPU adapter.
/// Repetitions of each GPU executor when they are timed side by side, alternating.
pub const GPU_REPEATS: usize = 5;

/// Times one bed on a GPU adapter with each executor of `steps`, side by side: the engines
/// advance the same bed (bit for bit the same states), and their repetitions alternate, so a
/// shared machine's slow minutes fall on both. An executor the bed does not fit gets the
/// reason (as does every one without an adapter).
pub fn bench_gpu(
    adapter: Option<&str>,
    n: u32,
    shaken: bool,
    budget: f64,
    steps: &[GpuStep],
    workgroup: Option<u32>,
) -> Vec<Result<BenchResult, String>> {
    let model = mixture_a(n, shaken);
    let particles = packed_fill(&model);
    let opts = StepOptions::with_workgroup(workgroup);
    gpu_engines(adapter, &model, &particles, steps, opts, shaken, budget)
}

/// [`bench_gpu`] of `particles` of `model`.
fn gpu_engines(
    adapter: Option<&str>,
    model: &Model,
    particles: &[Particle],
    steps: &[GpuStep],
    opts: StepOptions,
    shaken: bool,
    budget: f64,
) -> Vec<Result<BenchResult, String>> {
    let n = particles.len() as u32;
    let timed_steps = ((budget / n as f64) as u64).max(20);
    let mut out: Vec<Result<BenchResult, String>> = Vec::new();
    let mut engines: Vec<Timed> = Vec::new();
    let mut slot = Vec::new();
    for &step in steps {
        let made = open(adapter).map_err(|e| e.to_string()).and_then(|ctx| {
            let mut e = GpuEngine::new(ctx, model, particles);
            e.set_step_with(step, opts)?;
            Ok(e)
        });
        match made {
            Ok(e) => {
                let batch = timed_steps.min(BATCH as u64) as usize;
                let d = e.dispatches_per_step(batch);
                slot.push(out.len());
                out.push(Err(String::new()));
                engines.push((Box::new(e), step.name(), Some(d)));
            }
            Err(e) => out.push(Err(e)),
        }
    }
    let results = time_engines(model, engines, n, shaken, budget, GPU_REPEATS);
    for (k, r) in slot.into_iter().zip(results) {
        out[k] = Ok(r);
    }
    out
}

/// An engine to time: the engine, its GPU executor's name ("" on the CPU) and its
/// dispatches per step.
type Timed = (Box<dyn Engine>, &'static str, Option<f64>);

fn bench_engine(
    model: Model,
    engine: Box<dyn Engine>,
    n: u32,
    shaken: bool,
    budget: f64,
) -> BenchResult {
    let mut r = time_engines(&model, vec![(engine, "", None)], n, shaken, budget, REPEATS);
    r.remove(0)
}

/// Warms each engine up on its own copy of the bed, then times `repeats` repetitions of each,
/// alternating between the engines.
fn time_engines(
    model: &Model,
    engines: Vec<Timed>,
    n: u32,
    shaken: bool,
    budget: f64,
    repeats: usize,
) -> Vec<BenchResult> {
    let warm = ((budget / n as f64) as u64).max(200);
    let steps = ((budget / n as f64) as u64).max(20);
    let mut sims: Vec<(Simulation, &'static str, Option<f64>)> = engines
        .into_iter()
        .map(|(e, x, d)| {
            let mut sim = Simulation::new(model.clone(), e);
            sim.advance(warm).expect("the bench bed runs");
            sim.engine.sync();
            (sim, x, d)
        })
        .collect();
    let mut times = vec![Vec::new(); sims.len()];
    for _ in 0..repeats {
        for (k, (sim, _, _)) in sims.iter_mut().enumerate() {
            let t0 = Instant::now();
            sim.advance(steps).expect("the bench bed runs");
            sim.engine.sync();
            times[k].push(t0.elapsed().as_secs_f64());
        }
    }
    sims.iter()
        .zip(times)
        .map(|((sim, executor, dispatches), mut t)| {
            t.sort_by(f64::total_cmp);
            BenchResult {
                backend: sim.engine.backend(),
                executor,
                dispatches_per_step: *dispatches,
                n,
                shaken,
                steps,
                repeats,
                seconds: t[0],
                median_seconds: t[t.len() / 2],
                particle_steps_per_second: (n as u64 * steps) as f64 / t[0],
            }
        })
        .collect()
}

/// Mixture A of 1000 particles with air against the same bed in vacuum on one backend:
/// (with air, vacuum) and the share of a step the gas takes, 1 − t_vacuum/t_air.
pub fn bench_air(
    gpu: &[GpuStep],
    adapter: Option<&str>,
    steps: u64,
    workgroup: Option<u32>,
) -> Vec<Result<(BenchResult, BenchResult, f64), String>> {
    let n = 1000;
    let budget = (steps * n as u64) as f64;
    let run = |air: bool| -> Vec<Result<BenchResult, String>> {
        let mut model = mixture_a(n, true);
        model.scenario.gas.enabled = air;
        let model = Model::new(&model.scenario);
        let particles = packed_fill(&model);
        if gpu.is_empty() {
            let engine = Box::new(CpuEngine::new(&model, particles, &NATIVE));
            vec![Ok(bench_engine(model, engine, n, true, budget))]
        } else {
            let opts = StepOptions::with_workgroup(workgroup);
            gpu_engines(adapter, &model, &particles, gpu, opts, true, budget)
        }
    };
    run(true)
        .into_iter()
        .zip(run(false))
        .map(|(air, vacuum)| {
            let (air, vacuum) = (air?, vacuum?);
            let share = 1.0 - vacuum.median_seconds / air.median_seconds;
            Ok((air, vacuum, share))
        })
        .collect()
}

pub fn format_result(r: &BenchResult) -> String {
    format!(
        "{:<11} N = {:>7}  {:<8} {:>7} steps in {:>7.3} s (median of {} {:>7.3} s)  {:>10.3e} particle-steps/s{}",
        if r.executor.is_empty() {
            r.backend.to_string()
        } else {
            format!("{} {}", r.backend, r.executor)
        },
        r.n,
        if r.shaken { "shaken" } else { "settled" },
        r.steps,
        r.seconds,
        r.repeats,
        r.median_seconds,
        r.particle_steps_per_second,
        r.dispatches_per_step
            .map_or(String::new(), |d| format!("  {d:.3} dispatches/step"))
    )
}

/// One sample of a soak run.
#[derive(Debug, Clone)]
pub struct SoakSample {
    pub step: u64,
    /// Simulated time since the end of settling, s.
    pub t: f64,
    pub kinetic_energy: f64,
    /// Particles whose centre is inside the container.
    pub particles: usize,
    /// Resident memory of the process, kB (Linux; 0 elsewhere).
    pub rss_kb: u64,
    pub wall_seconds: f64,
}

/// Resident memory of this process, kB (0 where /proc is absent).
pub fn rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// The soak's samples, taken as the driver's series rows (after the health check of each).
struct Soak {
    start: Instant,
    samples: Vec<SoakSample>,
}

impl Records for Soak {
    fn settled(&mut self, _bed: &mut dyn Bed, _settle_time: f64) -> anyhow::Result<()> {
        self.start = Instant::now(); // the wall time is the shaking's
        Ok(())
    }
    fn row(&mut self, bed: &mut dyn Bed, now: &Now) -> anyhow::Result<()> {
        if bed.step() == 0 {
            return Ok(()); // the first sample is a chunk into the shaking
        }
        let model = bed.model();
        self.samples.push(SoakSample {
            step: bed.step(),
            t: bed.time(),
            kinetic_energy: diagnostics::kinetic_energy(model, now.particles),
            particles: (now.particles.iter())
                .filter(|q| inside(model, now.base_z, q))
                .count(),
            rss_kb: rss_kb(),
            wall_seconds: self.start.elapsed().as_secs_f64(),
        });
        Ok(())
    }
    fn snapshot(&mut self, _bed: &mut dyn Bed, _now: &Now) -> anyhow::Result<()> {
        Ok(())
    }
    fn reads_forces(&self) -> bool {
        false
    }
}

/// The soak: `steps` steps of the shipped Mixture A (air on) on the CPU backend after its
/// settling, sampled `samples` times; the health checks run at every sample (the driver's
/// records) and a fault ends the soak with an error.
pub fn soak(steps: u64, samples: u64) -> Result<Vec<SoakSample>, String> {
    let mut s = Scenario::from_toml(MIXTURE_A).expect("the bundled scenario parses");
    s.output.snapshots = false;
    let model = Model::new(&s);
    let particles = fill(&model).map_err(|e| e.to_string())?;
    let mut driver = Driver::new(&model, &particles);
    let mut sim = Simulation::cpu(model, particles, &NATIVE);
    let chunk = (steps / samples.max(1)).max(1);
    driver.cadence.total = steps;
    driver.cadence.series_every = chunk;
    driver.cadence.strobe = None;
    let mut soak = Soak {
        start: Instant::now(),
        samples: Vec::new(),
    };
    let walls = &mut WallTimes::default();
    drive::run(
        &mut driver,
        &mut sim,
        &mut soak,
        &|| false,
        &mut || false,
        walls,
    )
    .map_err(|e| match e {
        Failure::Health { fault, step, .. } => format!("step {step}: {fault}"),
        e => e.to_string(),
    })?;
    Ok(soak.samples)
}

/// The ensemble benchmark's scenario: Mixture A with air at 30 Hz, Γ 3.5, `steps` steps of
/// shaking from the fill (no settling: the fill falls while the base shakes; the throughput
/// is what is measured), four records.
pub fn ensemble_scenario(steps: u64) -> Scenario {
    let mut s = Scenario::from_toml(MIXTURE_A).expect("the shipped scenario");
    let dt = Model::new(&s).delta_t;
    s.time.duration = steps as f64 * dt;
    s.settle.max_time = 0.0;
    s.output.series_interval = s.time.duration / 4.0;
    s.output.snapshot_interval = s.time.duration / 4.0;
    s
}

/// `replicas` Mixture A beds (seeds 1, 2, …) as one ensemble against the same beds one after
/// another: on the GPU `ctx` when given (`gpu_steps` each: the ensemble advances every replica
/// in the same dispatches, one after another each is a GPU run of its own), then on the CPU
/// backend (`steps` each, none when 0: the ensemble runs a member per core, one after another
/// each member uses every core). Prints a line per backend.
pub fn ensemble(
    ctx: Option<&GpuContext>,
    replicas: u32,
    steps: u64,
    gpu_steps: u64,
    executors: &[GpuStep],
    workgroup: Option<u32>,
) {
    use crate::app::sweep::{members, run_ensemble, run_member_gpu, run_member_on};
    let report = |what: &str, steps: u64, together: f64, apart: f64| {
        let n = 1000.0 * replicas as f64 * steps as f64;
        say!(
            "{what}: as one ensemble {together:.1} s ({:.3e} particle-steps/s); one after another {apart:.1} s ({:.3e}); ensemble {:.2}× faster",
            n / together,
            n / apart,
            apart / together
        );
    };
    for (ctx, &step) in ctx
        .iter()
        .flat_map(|c| executors.iter().map(move |s| (c, s)))
    {
        let choice = GpuChoice {
            step: match step {
                GpuStep::Fused => GpuStepArg::Fused,
                GpuStep::Passes => GpuStepArg::Passes,
            },
            workgroup,
        };
        let s = ensemble_scenario(gpu_steps);
        let ms = members(&s, &[30.0], &[3.5], replicas);
        say!(
            "ensemble on the GPU ({}), {} step: {replicas} replicas × 1000 particles × {gpu_steps} steps",
            describe(&ctx.info),
            step.name()
        );
        let t0 = Instant::now();
        let together = run_members(ctx, &s, &ms, choice, |_| {});
        let t_ens = t0.elapsed().as_secs_f64();
        if let Some(Err(e)) = together.iter().find(|r| r.is_err()) {
            say!("  not run: {e}");
            continue;
        }
        let t0 = Instant::now();
        for m in &ms {
            run_member_gpu(ctx, &s, m, choice).expect("a member runs");
        }
        let t_seq = t0.elapsed().as_secs_f64();
        report(&format!("GPU {}", step.name()), gpu_steps, t_ens, t_seq);
    }
    if steps == 0 {
        return;
    }
    let cores = logical_cpus();
    let s = ensemble_scenario(steps);
    let ms = members(&s, &[30.0], &[3.5], replicas);
    say!(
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
    report("CPU", steps, t_ens, t_seq);
}
