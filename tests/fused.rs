//! The fused GPU executor (one workgroup a bed, many steps a dispatch) against the passes
//! executor (a dispatch a pass): the same beds advanced by both must be bit-identical —
//! particles, forces, history slots and the gas — over steps with list rebuilds, in vacuum
//! and with air, for one bed and for ensembles of awkward sizes, at every workgroup size and
//! with the invocations' items permuted; and every dispatch must prove it finished. On a real
//! adapter (lavapipe in CI); without one these tests print why and pass, unless
//! VIBROBED_REQUIRE_GPU=1.
//!
//! On a software adapter the fused step's dispatches are cut to its loop budget
//! (vibrobed::gpu::budget); the tests run at the lengths the executor chooses, so they check
//! the cut too. Before the cut, a 4000-particle bed with air differed from the passes within
//! its first 256-step dispatch (llvmpipe ended its loops early without a word).

use vibrobed::app::bench::{mixture_a, packed_fill};
use vibrobed::common::error::SimError;
use vibrobed::common::layout::Particle;
use vibrobed::common::model::Model;
use vibrobed::cpu::engine::Engine;
use vibrobed::cpu::CpuState;
use vibrobed::gpu::engine::{GpuEngine, GpuStep, Mapping, StepOptions};
use vibrobed::host::cpu::NATIVE;
use vibrobed::host::gpu::test_context;
use vibrobed::sim::Simulation;

/// Mixture A shaken, `n` particles a bed (the seed's cell, its extra particles dropped; for
/// more than 1000 a cell as many times wider), with or without air.
fn model(n: u32, air: bool) -> Model {
    let mut s = mixture_a(n.max(1000), true).scenario;
    s.gas.enabled = air;
    Model::new(&s)
}

/// The end of a run of one executor: each replica's state, how many chunks rebuilt some
/// bed's lists, the longest dispatch it chose, and the completion check's verdict.
struct Ran {
    states: Vec<CpuState>,
    rebuilds: usize,
    longest: usize,
    failure: Option<SimError>,
}

/// `replicas` beds of `fill` advanced `steps` steps by `kind` with `opts`, in chunks of
/// `chunk` steps (the completion checked after each, as a run checks at each record);
/// replica r runs 37·r steps ahead in the vibration's phase. Stops at the first failure.
fn advance(
    m: &Model,
    fill: &[Particle],
    replicas: usize,
    kind: GpuStep,
    opts: StepOptions,
    steps: u64,
    chunk: u64,
) -> Option<Ran> {
    let ctx = test_context()?;
    let all: Vec<Particle> = (0..replicas).flat_map(|_| fill.to_vec()).collect();
    let mut gpu = GpuEngine::ensemble(ctx, m, &all, replicas);
    if let Err(e) = gpu.set_step_with(kind, opts) {
        panic!("{kind:?} {opts:?}: {e}");
    }
    let clock = Simulation::new(
        m.clone(),
        Box::new(vibrobed::cpu::engine::CpuEngine::new(m, vec![], &NATIVE)),
    );
    let (mut rebuilds, mut longest) = (0, 0);
    let mut built = Vec::new();
    let mut failure = None;
    let mut k = 0;
    while k < steps && failure.is_none() {
        if kind == GpuStep::Fused {
            longest = longest.max(gpu.fused_dispatch_steps().unwrap());
        }
        let m_steps = chunk.min(steps - k);
        let frames: Vec<_> = (k..k + m_steps)
            .flat_map(|s| (0..replicas).map(move |r| (s, r)))
            .map(|(s, r)| clock.frame_at(s + 37 * r as u64))
            .collect();
        gpu.advance(&frames).unwrap();
        failure = gpu.failure();
        let now: Vec<[f32; 2]> = gpu.read(&gpu.built_at, all.len());
        if now != built {
            rebuilds += 1;
            built = now;
        }
        k += m_steps;
    }
    let mut states: Vec<CpuState> = (0..replicas)
        .map(|_| {
            let mut s = CpuState::new(gpu.params, Vec::new(), Vec::new());
            s.gas = gpu
                .gas
                .as_ref()
                .map(|g| vibrobed::cpu::gas::GasState::new(g.g));
            s
        })
        .collect();
    gpu.download_replicas(&mut states);
    Some(Ran {
        states,
        rebuilds,
        longest,
        failure,
    })
}

/// Bit-identity of two executors' end states, replica by replica; names the first field
/// and index that differ. The gas is compared whenever either side has one.
fn same(a: &[CpuState], b: &[CpuState]) -> Result<(), String> {
    for (r, (x, y)) in a.iter().zip(b).enumerate() {
        let bits = |v: &[u8], w: &[u8], what: &str| -> Result<(), String> {
            match v.iter().zip(w).position(|(p, q)| p != q) {
                None if v.len() == w.len() => Ok(()),
                None => Err(format!("replica {r}: {what}: lengths differ")),
                Some(k) => Err(format!("replica {r}: {what} differ from byte {k}")),
            }
        };
        bits(
            bytemuck::cast_slice(&x.particles),
            bytemuck::cast_slice(&y.particles),
            "particles",
        )?;
        bits(
            bytemuck::cast_slice(&x.forces),
            bytemuck::cast_slice(&y.forces),
            "forces",
        )?;
        bits(
            bytemuck::cast_slice(&x.slots),
            bytemuck::cast_slice(&y.slots),
            "history slots",
        )?;
        match (&x.gas, &y.gas) {
            (None, None) => {}
            (Some(g), Some(h)) => {
                bits(
                    bytemuck::cast_slice(&g.cells),
                    bytemuck::cast_slice(&h.cells),
                    "gas cells",
                )?;
                bits(
                    bytemuck::cast_slice(&g.p),
                    bytemuck::cast_slice(&h.p),
                    "pressure",
                )?;
                bits(
                    bytemuck::cast_slice(&g.at_particles),
                    bytemuck::cast_slice(&h.at_particles),
                    "what particles read of the gas",
                )?;
            }
            _ => return Err(format!("replica {r}: one side has a gas, the other not")),
        }
    }
    Ok(())
}

/// The largest distance a particle of replica 0 has moved from `fill`, in diameters.
fn moved(end: &CpuState, fill: &[Particle]) -> f64 {
    end.particles
        .iter()
        .zip(fill)
        .map(|(p, q)| {
            let (a, b) = (p.centre(), q.centre());
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() / (2.0 * q.radius as f64)
        })
        .fold(0.0, f64::max)
}

/// The passes executor (batches of 256 steps) as the reference for one set of beds.
struct Reference {
    m: Model,
    fill: Vec<Particle>,
    replicas: usize,
    steps: u64,
    passes: Ran,
    what: String,
}

impl Reference {
    fn new(m: Model, fill: Vec<Particle>, replicas: usize, steps: u64) -> Option<Reference> {
        let passes = advance(
            &m,
            &fill,
            replicas,
            GpuStep::Passes,
            StepOptions::default(),
            steps,
            256,
        )?;
        if let Some(e) = &passes.failure {
            panic!("the passes executor failed: {e}");
        }
        // the run must do what it is meant to check: rebuild its lists and move the bed
        let far = moved(&passes.states[0], &fill);
        assert!(passes.rebuilds > 1, "the run must rebuild its lists");
        assert!(far > 0.05, "the bed must move: {far:.3} diameters at most");
        let what = format!(
            "{replicas} × {} particles, air {}",
            fill.len(),
            m.gas.is_some()
        );
        Some(Reference {
            m,
            fill,
            replicas,
            steps,
            passes,
            what,
        })
    }

    fn of(n: u32, replicas: usize, air: bool, steps: u64) -> Option<Reference> {
        let m = model(n, air);
        let mut fill = packed_fill(&m);
        fill.truncate(n as usize);
        Reference::new(m, fill, replicas, steps)
    }

    /// The fused executor with `opts`, in chunks of 391 steps (a series row of Mixture A), must
    /// finish every dispatch and end bit-identical to the passes.
    fn check(&self, opts: StepOptions) {
        let fused = advance(
            &self.m,
            &self.fill,
            self.replicas,
            GpuStep::Fused,
            opts,
            self.steps,
            391,
        )
        .unwrap();
        let what = format!(
            "{}, workgroups of {}, {:?}",
            self.what, opts.workgroup, opts.mapping
        );
        if let Some(e) = &fused.failure {
            panic!("{what}: the fused step failed its completion check: {e}");
        }
        if let Err(e) = same(&self.passes.states, &fused.states) {
            panic!(
                "{what}: fused and passes differ after {} steps: {e}",
                self.steps
            );
        }
        let kinetic: f64 = fused.states[0]
            .particles
            .iter()
            .map(|p| (p.vel[0] as f64).powi(2) + (p.vel[1] as f64).powi(2))
            .sum();
        println!(
            "{what}: bit-identical after {} steps, every dispatch whole (at most {} steps a dispatch; \
             {} of {} chunks rebuilt lists; Σv² of bed 0 {kinetic:.4e} m²/s², moved up to {:.3} d)",
            self.steps,
            fused.longest,
            self.passes.rebuilds,
            self.steps.div_ceil(256),
            moved(&fused.states[0], &self.fill)
        );
        assert!(kinetic > 0.0, "{what}: the bed must move");
    }
}

fn opts(workgroup: u32, mapping: Mapping) -> StepOptions {
    StepOptions {
        workgroup,
        mapping,
        ..StepOptions::default()
    }
}

const WORKGROUPS: [u32; 4] = [32, 64, 128, 256];
const MAPPINGS: [Mapping; 3] = [Mapping::Identity, Mapping::Reversed, Mapping::Rotated];

/// Workgroup sizes with mappings of invocations to items on one bed of 1000: the results do
/// not depend on how the items are spread over the invocations, and each size's dispatches stay
/// within the budget (a smaller workgroup gives an invocation more items).
fn workgroups_and_mappings(air: bool, configs: &[(u32, Mapping)]) {
    let Some(r) = Reference::of(1000, 1, air, 3000) else {
        return;
    };
    for &(wg, mapping) in configs {
        r.check(opts(wg, mapping));
    }
}

/// Every workgroup size, each with two mappings between vacuum and air, and every mapping at
/// two sizes or more: 8 of the 12 pairs. The whole matrix, both ways, is the ignored test below
/// (scripts/gpu-check.sh runs it).
const VACUUM_CONFIGS: [(u32, Mapping); 4] = [
    (32, Mapping::Identity),
    (64, Mapping::Reversed),
    (128, Mapping::Rotated),
    (256, Mapping::Identity),
];
const AIR_CONFIGS: [(u32, Mapping); 4] = [
    (32, Mapping::Rotated),
    (64, Mapping::Identity),
    (128, Mapping::Reversed),
    (256, Mapping::Reversed),
];

#[test]
fn fused_equals_passes_at_every_workgroup_for_one_bed_in_vacuum() {
    workgroups_and_mappings(false, &VACUUM_CONFIGS);
}

#[test]
fn fused_equals_passes_at_every_workgroup_for_one_bed_with_air() {
    workgroups_and_mappings(true, &AIR_CONFIGS);
}

#[test]
#[ignore = "the whole matrix on one bed, in vacuum and with air: about 4 minutes on lavapipe (scripts/gpu-check.sh runs it)"]
fn fused_equals_passes_at_every_workgroup_and_mapping_for_one_bed() {
    let all: Vec<(u32, Mapping)> = WORKGROUPS
        .iter()
        .flat_map(|&wg| MAPPINGS.iter().map(move |&m| (wg, m)))
        .collect();
    for air in [false, true] {
        workgroups_and_mappings(air, &all);
    }
}

/// Seven beds of 997 over 2000 steps (an ensemble, its beds out of phase) at the smallest
/// workgroup with air and one in between in vacuum (the default workgroup is the one-bed
/// tests' and the others'); the whole matrix is the ignored test below (scripts/gpu-check.sh
/// runs it).
#[test]
fn fused_equals_passes_for_seven_beds_of_997() {
    let Some(r) = Reference::of(997, 7, true, 2000) else {
        return;
    };
    r.check(opts(32, Mapping::Reversed));
    let r = Reference::of(997, 7, false, 2000).unwrap();
    r.check(opts(64, Mapping::Rotated));
}

#[test]
#[ignore = "the whole matrix on seven beds: about 10 minutes on lavapipe (scripts/gpu-check.sh runs it)"]
fn fused_equals_passes_for_seven_beds_of_997_at_every_workgroup_and_mapping() {
    for air in [false, true] {
        let Some(r) = Reference::of(997, 7, air, 3000) else {
            return;
        };
        for wg in WORKGROUPS {
            for mapping in MAPPINGS {
                r.check(opts(wg, mapping));
            }
        }
    }
}

/// Beds of `n` with air over `steps` steps (20 000: about 0.05 s of shaking) at the dispatch
/// lengths the executor chooses.
fn long_horizon(n: u32, steps: u64) {
    if let Some(r) = Reference::of(n, 1, true, steps) {
        r.check(StepOptions::default());
    }
}

#[test]
fn fused_equals_passes_over_10000_steps_of_2000_particles_with_air() {
    long_horizon(2000, 10_000);
}

#[test]
#[ignore = "about 6 minutes on lavapipe (scripts/gpu-check.sh runs it)"]
fn fused_equals_passes_over_20000_steps_of_8192_particles_with_air() {
    long_horizon(8192, 20_000);
}

#[test]
#[ignore = "about 12 minutes on lavapipe (scripts/gpu-check.sh runs it)"]
fn fused_equals_passes_over_20000_steps_of_16384_particles_with_air() {
    long_horizon(16384, 20_000);
}

#[test]
fn fused_equals_passes_for_three_beds_smaller_than_a_workgroup() {
    if let Some(r) = Reference::of(100, 3, false, 3000) {
        r.check(StepOptions::default());
    }
}

#[test]
fn fused_equals_passes_in_the_partition_cell_under_its_lid() {
    for file in [
        "scenarios/partition-cell-45hz-g2.25.toml",
        "scenarios/partition-cell-45hz-g2.25-vacuum.toml",
    ] {
        let s = vibrobed::host::scenario::load(std::path::Path::new(file)).unwrap();
        assert!(s.container.lid, "the partition cell has a lid");
        let m = Model::new(&s);
        let fill = vibrobed::sim::fill::fill(&m).unwrap();
        let walls = m.walls.len();
        let Some(mut r) = Reference::new(m, fill, 1, 3000) else {
            return;
        };
        r.what = format!("{file} ({walls} walls)");
        r.check(StepOptions::default());
    }
}

/// A 4000-particle Mixture A bed with air in a 100 mm wide cell, at the dispatch lengths the
/// executor chooses: the bed that went wrong in its first 256-step dispatch before the cut.
#[test]
fn a_4000_particle_bed_with_air_at_the_default_dispatch_length_equals_the_passes() {
    let Some(r) = Reference::of(4000, 1, true, 800) else {
        return;
    };
    assert!(
        (r.m.scenario.container.width - 0.1).abs() < 1e-9,
        "a 100 mm wide cell"
    );
    r.check(StepOptions::default());
}

/// The mutation the completion check guards against: with the budget's cut removed, a
/// software adapter's 256-step dispatches of the 4000-particle bed with air stop short, and
/// the run stops with the completion error, naming the bed, the dispatch and the adapter —
/// never a silent difference.
#[test]
fn without_the_budget_cut_a_short_dispatch_stops_the_run_by_name() {
    let Some(ctx) = test_context() else { return };
    let software = ctx.info.device_type == wgpu::DeviceType::Cpu;
    let m = model(4000, true);
    let fill = packed_fill(&m);
    let uncut = StepOptions {
        budget: false,
        ..StepOptions::default()
    };
    let ran = advance(&m, &fill, 1, GpuStep::Fused, uncut, 256, 256).unwrap();
    println!(
        "{}: 4000 particles with air, one dispatch of {} steps uncut: {:?}",
        ctx.info.name,
        ran.longest,
        ran.failure.as_ref().map(|e| e.to_string())
    );
    if !software {
        // a hardware GPU has no such budget: the dispatch finishes
        assert!(ran.failure.is_none(), "{:?}", ran.failure);
        return;
    }
    assert_eq!(ran.longest, 256, "the dispatch is not cut");
    fused_step_stopped_short(ran.failure, &["256 steps", &ctx.info.name]);
}

/// The completion error of the fused step for bed 0, its message naming `parts` too.
fn fused_step_stopped_short(failure: Option<SimError>, parts: &[&str]) {
    match failure {
        Some(SimError::Incomplete {
            message, particle, ..
        }) => {
            assert_eq!(particle, 0, "bed 0, the first short");
            for part in ["fused step stopped short", "bed 0"].iter().chain(parts) {
                assert!(message.contains(part), "{part:?} missing from: {message}");
            }
        }
        other => panic!("expected the completion error, got {other:?}"),
    }
}

/// The completion check on any adapter, hardware included (where no loop budget runs out):
/// the test knob `StepOptions::cut` (VIBROBED_TEST_FUSED_CUT) stops each dispatch of the
/// fused kernel after 10 steps, as a spent budget would, and the run stops with the
/// completion error naming the bed, the dispatch and the knob. A cut longer than every
/// dispatch changes nothing: the same bytes as without it.
#[test]
fn a_dispatch_cut_short_by_the_test_knob_stops_the_run_on_any_adapter() {
    let Some(ctx) = test_context() else { return };
    let m = model(1000, false);
    let fill = packed_fill(&m);
    let cut = |c: u32| StepOptions {
        cut: Some(c),
        ..StepOptions::default()
    };
    let ran = advance(&m, &fill, 2, GpuStep::Fused, cut(10), 64, 64).unwrap();
    println!(
        "{}: 2 beds of 1000, dispatches of up to {} steps cut at 10: {:?}",
        ctx.info.name,
        ran.longest,
        ran.failure.as_ref().map(|e| e.to_string())
    );
    assert!(ran.longest > 10, "the dispatch is longer than the cut");
    fused_step_stopped_short(
        ran.failure,
        &["VIBROBED_TEST_FUSED_CUT = 10", &ctx.info.name],
    );
    let long = advance(&m, &fill, 2, GpuStep::Fused, cut(100_000), 64, 64).unwrap();
    let plain = advance(&m, &fill, 2, GpuStep::Fused, StepOptions::default(), 64, 64).unwrap();
    assert!(long.failure.is_none(), "{:?}", long.failure);
    same(&long.states, &plain.states).unwrap();
}

/// The gas solve of the passes executor proves itself too: a grid whose first solve cannot
/// fit one dispatch on a software adapter is refused by name; run anyway (the budget check
/// off), the solve stops short and the completion check says so.
#[test]
fn a_gas_solve_too_long_for_one_dispatch_is_refused_and_if_run_stops_the_run() {
    let Some(ctx) = test_context() else { return };
    if ctx.info.device_type != wgpu::DeviceType::Cpu {
        println!("{}: a hardware adapter has no loop budget", ctx.info.name);
        return;
    }
    // sweeps that never converge (a tolerance of zero): every update takes the most
    let mut s = model(1000, true).scenario;
    s.gas.sweeps = 5000;
    s.gas.tolerance = 0.0;
    let m = Model::new(&s);
    let fill = packed_fill(&m);
    let mut gpu = GpuEngine::new(ctx.clone(), &m, &fill);
    let e = gpu.set_step(GpuStep::Passes).unwrap_err();
    println!("passes, 5000 sweeps: {e}");
    assert!(
        e.contains("first gas solve") && e.contains("325 cells"),
        "{e}"
    );
    let uncut = StepOptions {
        budget: false,
        ..StepOptions::default()
    };
    let ran = advance(&m, &fill, 1, GpuStep::Passes, uncut, 20, 20).unwrap();
    println!(
        "run anyway: {:?}",
        ran.failure.as_ref().map(|e| e.to_string())
    );
    match ran.failure {
        Some(SimError::Incomplete { message, .. }) => {
            assert!(message.contains("gas solve stopped short"), "{message}");
            assert!(message.contains("bed 0"), "{message}");
        }
        other => panic!("expected the completion error, got {other:?}"),
    }
}

/// A bed larger than a fused workgroup takes is refused by name, and `auto` takes the passes.
#[test]
fn a_bed_too_large_for_the_fused_step_is_refused_and_auto_takes_the_passes() {
    let Some(ctx) = test_context() else { return };
    let n = vibrobed::gpu::fused::FUSED_MAX_PARTICLES as u32 + 1;
    let m = mixture_a(n, true);
    let fill = packed_fill(&m);
    let mut gpu = GpuEngine::new(ctx, &m, &fill);
    let e = gpu.set_step(GpuStep::Fused).unwrap_err();
    println!("fused, {n} particles: {e}");
    assert!(e.contains(&n.to_string()) && e.contains("16384"), "{e}");
    let how =
        vibrobed::sim::backend::choose_step(&mut gpu, vibrobed::sim::backend::GpuChoice::default())
            .unwrap();
    println!("auto: {how}");
    assert_eq!(gpu.step_kind(), GpuStep::Passes);
}
