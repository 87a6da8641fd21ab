//! The fused GPU executor (one workgroup a bed, many steps a dispatch) against the passes
//! executor (a dispatch a pass): the same beds advanced by both must be bit-identical —
//! particles, forces, history slots and the gas — over steps with list rebuilds, in vacuum
//! and with air, for one bed and for ensembles of awkward sizes. On a real adapter (lavapipe
//! in CI); without one these tests print why and pass, unless VIBROBED_REQUIRE_GPU=1.

use vibrobed::bench::{mixture_a, packed_fill};
use vibrobed::cpu::CpuState;
use vibrobed::gpu::engine::{GpuEngine, GpuStep};
use vibrobed::gpu::test_context;
use vibrobed::layout::Particle;
use vibrobed::model::Model;
use vibrobed::sim::{Engine, Simulation};

/// Mixture A shaken, `n` particles a bed (the seed's cell, its extra particles dropped),
/// with or without air.
fn model(n: u32, air: bool) -> Model {
    let mut s = mixture_a(n.max(1000), true).scenario;
    s.gas.enabled = air;
    Model::new(&s)
}

/// `replicas` beds of `fill` advanced `steps` steps by `kind`, in chunks of `chunk`
/// steps; replica r runs 37·r steps ahead in the vibration's phase. Returns each replica's
/// state at the end and how many chunks rebuilt some bed's lists.
fn advance(
    m: &Model,
    fill: &[Particle],
    replicas: usize,
    kind: GpuStep,
    steps: u64,
    chunk: u64,
) -> Option<(Vec<CpuState>, usize)> {
    let ctx = test_context()?;
    let all: Vec<Particle> = (0..replicas).flat_map(|_| fill.to_vec()).collect();
    let mut gpu = GpuEngine::ensemble(ctx, m, &all, replicas);
    if let Err(e) = gpu.set_step(kind) {
        panic!("{kind:?}: {e}");
    }
    let clock = Simulation::new(
        m.clone(),
        Box::new(vibrobed::sim::CpuEngine::new(m, vec![])),
    );
    let mut rebuilds = 0;
    let mut built = Vec::new();
    let mut k = 0;
    while k < steps {
        let m_steps = chunk.min(steps - k);
        let frames: Vec<_> = (k..k + m_steps)
            .flat_map(|s| (0..replicas).map(move |r| (s, r)))
            .map(|(s, r)| clock.frame_at(s + 37 * r as u64))
            .collect();
        gpu.advance(&frames).unwrap();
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
    Some((states, rebuilds))
}

/// Bit-identity of two executors' end states, replica by replica; names the first field
/// and index that differ.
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
        if let (Some(g), Some(h)) = (&x.gas, &y.gas) {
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
    }
    Ok(())
}

fn check(n: u32, replicas: usize, air: bool, steps: u64) {
    let m = model(n, air);
    let mut fill = packed_fill(&m);
    fill.truncate(n as usize);
    check_beds(
        &m,
        &fill,
        replicas,
        steps,
        &format!("{replicas} × {n} particles, air {air}"),
    );
}

/// The passes executor in batches of 256 steps against the fused one in chunks of 100 (its
/// dispatches then hold fewer steps than its most).
fn check_beds(m: &Model, fill: &[Particle], replicas: usize, steps: u64, what: &str) {
    let Some((passes, rebuilds)) = advance(m, fill, replicas, GpuStep::Passes, steps, 256) else {
        return;
    };
    let (fused, _) = advance(m, fill, replicas, GpuStep::Fused, steps, 100).unwrap();
    if let Err(e) = same(&passes, &fused) {
        panic!("{what}: fused and passes differ after {steps} steps: {e}");
    }
    let kinetic: f64 = fused[0]
        .particles
        .iter()
        .map(|p| (p.vel[0] as f64).powi(2) + (p.vel[1] as f64).powi(2))
        .sum();
    println!(
        "{what}: bit-identical after {steps} steps ({rebuilds} of {} batches rebuilt lists; Σv² of bed 0 {kinetic:.4e} m²/s²)",
        steps.div_ceil(256)
    );
    assert!(rebuilds > 1, "the run must rebuild its lists");
}

#[test]
fn fused_equals_passes_for_one_bed_in_vacuum() {
    check(1000, 1, false, 3000);
}

#[test]
fn fused_equals_passes_for_one_bed_with_air() {
    check(1000, 1, true, 3000);
}

#[test]
fn fused_equals_passes_for_seven_beds_of_997_with_air() {
    check(997, 7, true, 3000);
}

#[test]
fn fused_equals_passes_for_three_beds_smaller_than_a_workgroup() {
    check(100, 3, false, 3000);
}

#[test]
fn fused_equals_passes_in_the_partition_cell_under_its_lid() {
    for file in [
        "scenarios/partition-cell-45hz-g2.25.toml",
        "scenarios/partition-cell-45hz-g2.25-vacuum.toml",
    ] {
        let s = vibrobed::scenario::Scenario::load(std::path::Path::new(file)).unwrap();
        assert!(s.container.lid, "the partition cell has a lid");
        let m = Model::new(&s);
        let fill = vibrobed::fill::fill(&m).unwrap();
        check_beds(
            &m,
            &fill,
            1,
            3000,
            &format!("{file} ({} walls)", m.walls.len()),
        );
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
        vibrobed::backend::choose_step(&mut gpu, vibrobed::backend::GpuStepArg::Auto).unwrap();
    println!("auto: {how}");
    assert_eq!(gpu.step_kind(), GpuStep::Passes);
}
