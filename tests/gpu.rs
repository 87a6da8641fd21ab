//! The shaders against their CPU mirrors on a real adapter (lavapipe in CI). Without an
//! adapter these tests print why and pass, unless VIBROBED_REQUIRE_GPU=1.

mod check;
use check::{
    cell_fields, clone_state, each_pass, field_error, first_disagreeing_pass, read_fields, GAS_REL,
};
use std::sync::atomic::Ordering::Relaxed;
use vibrobed::app::bench::{mixture_a, packed_fill};
use vibrobed::common::passes::{plan, Pass, Step, DEM};
use vibrobed::cpu::engine::{CpuEngine, Engine};
use vibrobed::cpu::CpuState;
use vibrobed::gpu::engine::{GpuEngine, GpuStep};
use vibrobed::host::cpu::NATIVE;
use vibrobed::host::gpu::test_context;
use vibrobed::measure::diagnostics::kinetic_energy;
use vibrobed::sim::Simulation;

/// A shaken Mixture A bed of `n` particles after `steps` CPU steps, at a step that rebuilds
/// the lists (so every pass has work).
fn shaken_state(n: u32, steps: u64) -> (vibrobed::common::model::Model, CpuState) {
    // small beds keep the seed's cell; the extra particles are dropped
    let model = mixture_a(n.max(1000), true);
    let mut particles = packed_fill(&model);
    particles.truncate(n as usize);
    let mut sim = Simulation::new(
        model.clone(),
        Box::new(CpuEngine::new(&model, particles.clone(), &NATIVE)),
    );
    sim.advance(steps).unwrap();
    let mut engine = CpuEngine::new(&model, sim.engine.particles(), &NATIVE);
    engine.state.slots = sim.engine.slots();
    engine.state.frame = sim.frame_at(sim.step);
    // one CPU step builds lists and history consistent with this state
    let frame = engine.state.frame;
    engine.advance(&[frame]).unwrap();
    let mut state = engine.state;
    state.frame = sim.frame_at(sim.step + 1);
    state.max_moved.store(f32::INFINITY.to_bits(), Relaxed);
    (model, state)
}

#[test]
fn every_pass_matches_its_cpu_mirror_on_awkward_sizes() {
    let Some(_) = test_context() else { return };
    // 20 000 particles: 81 000 cells, a scan of two levels (blocks of 4096)
    for n in [0u32, 1, 257, 15071, 20000] {
        let (model, mut cpu) = shaken_state(n, 300);
        let ctx = test_context().unwrap();
        let mut gpu = GpuEngine::new(ctx, &model, &cpu.particles);
        let empty = cpu.cell_count.len()
            - (0..cpu.cell_count.len())
                .filter(|&k| cpu.cell_start[k + 1] > cpu.cell_start[k])
                .count();
        if let Err(e) = each_pass(&mut gpu, &mut cpu, &DEM) {
            panic!("N = {n}: {e}");
        }
        let contacts: usize = cpu
            .slots
            .chunks(vibrobed::common::layout::MAX_SLOTS)
            .map(|s| {
                s.iter()
                    .take_while(|x| x.partner != vibrobed::common::layout::EMPTY)
                    .count()
            })
            .sum();
        println!("N = {n}: every pass agrees ({} cells, {empty} of them empty before the step, {contacts} contacts)", cpu.cell_count.len());
    }
}

#[test]
fn cpu_then_gpu_agrees_at_every_split_of_a_step() {
    let Some(ctx) = test_context() else { return };
    let (model, start) = shaken_state(1000, 2000);
    let mut gpu = GpuEngine::new(ctx, &model, &start.particles);
    if let Some((pass, e)) = first_disagreeing_pass(&mut gpu, &start) {
        panic!("the first pass that disagrees is {}: {e}", pass.name());
    }
}

#[test]
fn shaken_bed_follows_the_cpu_for_500_steps() {
    let Some(ctx) = test_context() else { return };
    let (model, start) = shaken_state(1000, 4000);
    let d = model.d_max();
    let mut cpu = Simulation::new(
        model.clone(),
        Box::new(CpuEngine::from_state(clone_state(&start))),
    );
    let mut engine = GpuEngine::new(ctx, &model, &start.particles);
    engine.upload(&start);
    let mut gpu = Simulation::new(model.clone(), Box::new(engine));
    // both continue from the same step of the vibration
    let step0 = 4001;
    cpu.step = step0;
    gpu.step = step0;
    let (mut worst_ke, mut worst_pos) = (0.0f64, 0.0f64);
    for _ in 0..10 {
        cpu.advance(50).unwrap();
        gpu.advance(50).unwrap();
        let (a, b) = (cpu.engine.particles(), gpu.engine.particles());
        let (ka, kb) = (kinetic_energy(&model, &a), kinetic_energy(&model, &b));
        worst_ke = worst_ke.max((kb - ka).abs() / ka);
        for (p, q) in a.iter().zip(&b) {
            let (x, y) = (p.centre(), q.centre());
            worst_pos = worst_pos.max(((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2)).sqrt() / d);
        }
    }
    println!("500 steps, 1000 particles: largest position difference {worst_pos:.3e} d, kinetic energy {worst_ke:.3e} relative");
    assert!(
        worst_pos < 1e-3,
        "positions differ by {worst_pos} d (tolerance 1e-3 d)"
    );
    assert!(
        worst_ke < 0.01,
        "kinetic energy differs by {worst_ke} (tolerance 1 %)"
    );
}

#[test]
fn slot_overflow_on_the_gpu_stops_the_run_with_the_cpu_message() {
    for step in [GpuStep::Passes, GpuStep::Fused] {
        slot_overflow_stops_the_run_with_the_cpu_message(step);
    }
}

fn slot_overflow_stops_the_run_with_the_cpu_message(step: GpuStep) {
    let Some(ctx) = test_context() else { return };
    let model = mixture_a(1000, false);
    // 14 particles on one spot: 13 contacts each, one more than the slots
    let mut particles = packed_fill(&model);
    for (k, p) in particles.iter_mut().take(14).enumerate() {
        p.pos = [0.0125 + k as f32 * 1e-6, 0.025];
    }
    let mut cpu = Simulation::new(
        model.clone(),
        Box::new(CpuEngine::new(&model, particles.clone(), &NATIVE)),
    );
    let mut engine = GpuEngine::new(ctx, &model, &particles);
    engine.set_step(step).unwrap();
    let mut gpu = Simulation::new(model.clone(), Box::new(engine));
    let (a, b) = (cpu.advance(5).unwrap_err(), gpu.advance(5).unwrap_err());
    println!("cpu: {a}\ngpu ({}): {b}", step.name());
    match (&a, &b) {
        (
            vibrobed::common::error::SimError::SlotOverflow {
                needed: na,
                particle: pa,
                ..
            },
            vibrobed::common::error::SimError::SlotOverflow {
                needed: nb,
                particle: pb,
                ..
            },
        ) => assert_eq!((na, pa), (nb, pb)),
        _ => panic!("expected slot overflows, got {a} and {b}"),
    }
}

/// Mixture A with air after `steps` CPU steps, at a step that updates the gas.
fn airy_state(steps: u64) -> (vibrobed::common::model::Model, CpuState) {
    let mut s = mixture_a(1000, true).scenario;
    s.gas.enabled = true;
    let model = vibrobed::common::model::Model::new(&s);
    let sim = Simulation::new(
        model.clone(),
        Box::new(CpuEngine::new(&model, vec![], &NATIVE)),
    );
    let mut engine = CpuEngine::new(&model, packed_fill(&model), &NATIVE);
    let every = s.gas.every as u64;
    let steps = steps.div_ceil(every) * every;
    let frames: Vec<_> = (0..steps).map(|k| sim.frame_at(k)).collect();
    for chunk in frames.chunks(256) {
        engine.advance(chunk).unwrap();
    }
    let mut state = engine.state;
    state.frame = sim.frame_at(steps);
    (model, state)
}

/// One pass's shader against its CPU kernel: from a shaken bed at a step that rebuilds its
/// lists (15 071 particles: a two-level scan, a last workgroup part full) for the DEM passes,
/// or Mixture A with air at a gas update for the gas passes, the CPU runs the plan's passes
/// before this one, then both run it and their outputs are compared (integers exactly, floats
/// within the stated tolerances of `check`).
fn pass_matches_its_shader(pass: Pass) {
    let Some(ctx) = test_context() else { return };
    let (model, mut cpu) = if pass.is_gas() {
        airy_state(3000)
    } else {
        shaken_state(15071, 300)
    };
    let step = Step {
        rebuild: cpu.lists_stale(),
        gas: cpu.gas.is_some(),
        gas_update: true,
    };
    let before: Vec<Pass> = plan(step).take_while(|&p| p != pass).collect();
    for &p in &before {
        cpu.run(p);
    }
    let mut gpu = GpuEngine::new(ctx, &model, &cpu.particles);
    if let Err(e) = each_pass(&mut gpu, &mut cpu, &[pass]) {
        panic!("{e}");
    }
    // the cell summaries and the particles' reads, field by field: each within GAS_REL of its
    // own largest magnitude (mutation-checked: gas_cells writing ε = 1 fails with "cells.eps[0]:
    // cpu 5.611799e-1 gpu 1e0", gas_drag writing u = 0 with "reads.u[0]: cpu 2.1934707e-2
    // gpu 0e0"; under the one scale of all fields, β's 1.6e4, both had passed)
    let fields = match pass {
        Pass::GasCells | Pass::GasDrag => {
            let mut g = clone_state(&cpu);
            gpu.download(&mut g);
            let (a, b) = (cpu.gas.as_ref().unwrap(), g.gas.as_ref().unwrap());
            if pass == Pass::GasCells {
                cell_fields(a).into_iter().zip(cell_fields(b)).collect()
            } else {
                read_fields(a).into_iter().zip(read_fields(b)).collect()
            }
        }
        _ => Vec::new(),
    };
    for ((field, x), (_, y)) in fields {
        let (err, scale) = field_error(&x, &y);
        println!(
            "{field}: largest |gpu − cpu| {err:.3e} of max |{field}| = {scale:.3e} (tolerance {GAS_REL:e})"
        );
        assert!(scale > 0.0, "{field} is zero everywhere: nothing compared");
        assert!(err <= GAS_REL, "{field}: {err:e} of its largest magnitude");
    }
    println!(
        "{}: the shader agrees with its CPU kernel ({} particles, after {} CPU passes{})",
        pass.name(),
        cpu.particles.len(),
        before.len(),
        cpu.gas.as_ref().map_or(String::new(), |g| format!(
            "; {} cells, {} sweeps, residual {:.3e} 1/s",
            g.eps.len(),
            g.sweeps,
            g.residual
        ))
    );
}

/// One test per pass of the plan, named after it: `cargo test --test gpu gas_rhs` finds the
/// check of core/shaders/gas_rhs.wgsl against core/src/cpu/gas/rhs.rs.
macro_rules! each_pass_has_a_test {
    ($($test:ident: $pass:ident),* $(,)?) => {
        $(
            #[test]
            fn $test() {
                pass_matches_its_shader(Pass::$pass);
            }
        )*

        #[test]
        fn every_pass_of_the_plan_has_a_test() {
            let tested = [$(Pass::$pass),*];
            for (p, _) in vibrobed::common::passes::PLAN {
                assert!(tested.contains(&p), "{} has no test", p.name());
            }
            println!("{} passes, {} tests", vibrobed::common::passes::PLAN.len(), tested.len());
        }
    };
}

each_pass_has_a_test! {
    count_matches_its_shader: Count,
    scan_matches_its_shader: Scan,
    scatter_matches_its_shader: Scatter,
    sort_cells_matches_its_shader: SortCells,
    neighbours_matches_its_shader: Neighbours,
    contacts_matches_its_shader: Contacts,
    gas_deposit_matches_its_shader: GasDeposit,
    gas_fields_matches_its_shader: GasFields,
    gas_beta_matches_its_shader: GasBeta,
    gas_predict_matches_its_shader: GasPredict,
    gas_rhs_matches_its_shader: GasRhs,
    gas_solve_matches_its_shader: GasSolve,
    gas_correct_matches_its_shader: GasCorrect,
    gas_cells_matches_its_shader: GasCells,
    gas_drag_matches_its_shader: GasDrag,
    gas_force_matches_its_shader: GasForce,
    integrate_matches_its_shader: Integrate,
}

#[test]
fn bed_with_air_follows_the_cpu_for_500_steps() {
    let Some(ctx) = test_context() else { return };
    let (model, start) = airy_state(3000);
    let d = model.d_max();
    let steps0 = start.steps;
    let mut cpu = Simulation::new(
        model.clone(),
        Box::new(CpuEngine::from_state(clone_state(&start))),
    );
    let mut engine = GpuEngine::new(ctx, &model, &start.particles);
    engine.upload(&start);
    let mut gpu = Simulation::new(model.clone(), Box::new(engine));
    cpu.step = steps0;
    gpu.step = steps0;
    let (mut worst_pos, mut worst_p) = (0.0f64, 0.0f64);
    for _ in 0..10 {
        cpu.advance(50).unwrap();
        gpu.advance(50).unwrap();
        let (a, b) = (cpu.engine.particles(), gpu.engine.particles());
        for (p, q) in a.iter().zip(&b) {
            let (x, y) = (p.centre(), q.centre());
            worst_pos = worst_pos.max(((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2)).sqrt() / d);
        }
        let (ga, gb) = (
            cpu.engine.gas().unwrap().cells,
            gpu.engine.gas().unwrap().cells,
        );
        let scale = ga.iter().map(|c| c.p.abs() as f64).fold(1e-3, f64::max);
        for (x, y) in ga.iter().zip(&gb) {
            worst_p = worst_p.max((x.p - y.p).abs() as f64 / scale);
        }
    }
    println!("500 steps with air: largest position difference {worst_pos:.3e} d, pressure {worst_p:.3e} of max |p|");
    assert!(
        worst_pos < 1e-3,
        "positions differ by {worst_pos} d (tolerance 1e-3 d)"
    );
    assert!(
        worst_p < 1e-2,
        "pressures differ by {worst_p} of max |p| (tolerance 1 %)"
    );
}

#[test]
fn gpu_and_cpu_frames_differ_by_under_one_percent() {
    let Some(ctx) = test_context() else { return };
    let model = mixture_a(1000, true);
    let mut sim = Simulation::cpu(model.clone(), packed_fill(&model), &NATIVE);
    sim.advance(3000).unwrap();
    let p = sim.engine.particles();
    let snap = vibrobed::io::output::Snapshot {
        t: sim.time(),
        step: sim.step,
        base_z: sim.frame_at(sim.step).base_z as f64,
        particles: p.clone(),
    };
    let trail: Vec<[f64; 2]> = (0..5)
        .map(|k| {
            [
                p[0].centre()[0] + k as f64 * 2e-4,
                p[0].centre()[1] + 1e-4 * k as f64,
            ]
        })
        .collect();
    let sc = vibrobed::io::export::scene(&model, 24_000.0);
    // a gas grid to overlay: made-up fields with structure in both directions
    let mut s = model.scenario.clone();
    s.gas.enabled = true;
    let g = vibrobed::common::model::Model::new(&s).gas.unwrap();
    let cells: Vec<[f32; 4]> = (0..g.n_cells())
        .map(|k| {
            let (i, j) = ((k % g.nx as usize) as f32, (k / g.nx as usize) as f32);
            [
                0.35 + 0.02 * j,
                (i - 6.0) * (j - 12.0),
                0.1 * (j * 0.3).sin(),
                -0.05 * i.cos(),
            ]
        })
        .collect();
    let gf = vibrobed::io::render::GasFrame {
        g: &g,
        cells: &cells,
    };
    use vibrobed::io::render::{Overlay, Scene};
    for (name, overlay, arrows, gas) in [
        ("plain", Overlay::None, false, None),
        ("pressure and arrows", Overlay::Pressure, true, Some(&gf)),
        ("void fraction", Overlay::VoidFraction, false, Some(&gf)),
    ] {
        let sc = Scene {
            overlay,
            arrows,
            ..sc.clone()
        };
        let cpu = sc.frame(&snap, &trail, gas);
        let gpu = vibrobed::io::draw::frame(&ctx, &sc, &snap, &trail, gas);
        assert_eq!((cpu.w, cpu.h), (gpu.w, gpu.h));
        let diff: f64 = cpu
            .px
            .iter()
            .zip(&gpu.px)
            .map(|(a, b)| {
                (0..3)
                    .map(|k| (a[k] as f64 - b[k] as f64).abs())
                    .sum::<f64>()
            })
            .sum::<f64>()
            / (3.0 * 255.0 * cpu.px.len() as f64);
        let differing = cpu.px.iter().zip(&gpu.px).filter(|(a, b)| a != b).count();
        println!(
            "{name}: {} × {} frame, mean pixel difference {:.4} % ({differing} pixels differ)",
            cpu.w,
            cpu.h,
            100.0 * diff
        );
        assert!(
            diff < 0.01,
            "{name}: GPU and CPU frames differ by {:.3} % (tolerance 1 %)",
            100.0 * diff
        );
    }
}

#[test]
fn every_pass_of_an_ensemble_matches_the_cpu_mirror_of_each_replica() {
    use vibrobed::common::passes::{BUILD, GAS};
    let Some(ctx) = test_context() else { return };
    // three beds with air at different instants (their own frames), sharing one step count at
    // a gas update; replicas 0 and 2 rebuild their lists this step, replica 1 does not. 1000
    // particles each: the integrate pass's workgroups straddle the replicas
    let (model, first) = airy_state(3000);
    let mut cpus = vec![first];
    for steps in [3400, 3800] {
        let (_, mut s) = airy_state(steps);
        s.steps = cpus[0].steps;
        cpus.push(s);
    }
    for (r, s) in cpus.iter().enumerate() {
        let moved = if r == 1 { 0.0f32 } else { f32::INFINITY };
        s.max_moved.store(moved.to_bits(), Relaxed);
    }
    assert!(cpus[0].lists_stale() && !cpus[1].lists_stale() && cpus[2].lists_stale());
    let all: Vec<vibrobed::common::layout::Particle> =
        cpus.iter().flat_map(|s| s.particles.clone()).collect();
    let mut gpu = GpuEngine::ensemble(ctx, &model, &all, cpus.len());
    let mut passes: Vec<Pass> = BUILD.to_vec();
    passes.push(Pass::Contacts);
    passes.extend(GAS);
    passes.push(Pass::Integrate);
    if let Err(e) = check::each_pass_replicas(&mut gpu, &mut cpus, &passes) {
        panic!("{e}");
    }
    for (r, s) in cpus.iter().enumerate() {
        let g = s.gas.as_ref().unwrap();
        println!(
            "replica {r}: every pass agrees (base at {:.3e} m, lists {}, {} sweeps, residual {:.3e} 1/s)",
            s.frame.base_z,
            if r == 1 { "kept" } else { "rebuilt" },
            g.sweeps,
            g.residual
        );
    }
}

/// The device counts steps as the host does past 2^32 (about 3 h simulated at Mixture A's
/// Δt): a bed with air started at step 2^32 − 10 and one started at the same step modulo
/// gas.every update the gas at the same steps, so 60 steps later they are bit-identical.
#[test]
fn the_gpu_step_count_goes_on_past_two_to_the_32() {
    let Some(ctx) = test_context() else { return };
    let (model, start) = airy_state(600);
    let every = model.gas.unwrap().every as u64;
    let big = (1u64 << 32) - 10;
    let run = |steps0: u64| {
        let mut s = clone_state(&start);
        s.steps = steps0;
        let mut engine = GpuEngine::new(ctx.clone(), &model, &s.particles);
        engine.upload(&s);
        let mut sim = Simulation::new(model.clone(), Box::new(engine));
        sim.step = start.steps;
        sim.advance(60).unwrap();
        let state = sim.engine.state();
        (
            sim.engine.particles(),
            sim.engine.gas().unwrap().cells,
            state.steps,
        )
    };
    let (a, ga, sa) = run(big);
    let (b, gb, sb) = run(big % every);
    let moved = a
        .iter()
        .zip(&start.particles)
        .filter(|(p, q)| p.pos != q.pos)
        .count();
    let same = a == b && ga == gb;
    println!(
        "from step 2^32 - 10 to {sa} (and from {} to {sb}), gas every {every}: {moved} particles moved, identical: {same}",
        big % every
    );
    assert_eq!(sa, big + 60);
    assert!(moved > 0);
    assert!(a == b, "the particles differ after crossing 2^32 steps");
    assert!(ga == gb, "the gas grids differ after crossing 2^32 steps");
}

/// The browser's read-back (`begin_read`, awaited, then `finish_read`) gives what the blocking
/// ones give — the particles, forces and gas grid, byte for byte — and stops with the same
/// error as `failure()` where a slot overflows, on both executors.
#[test]
fn an_awaited_read_back_gives_what_the_blocking_ones_give() {
    for step in [GpuStep::Passes, GpuStep::Fused] {
        let Some(ctx) = test_context() else { return };
        let (model, start) = airy_state(3000);
        let mut engine = GpuEngine::new(ctx.clone(), &model, &start.particles);
        engine.upload(&start);
        engine.set_step(step).unwrap();
        let frames: Vec<_> = (0..300).map(|k| model.frame(start.steps + k)).collect();
        engine.advance(&frames).unwrap();
        let read = pollster::block_on(engine.begin_read()).unwrap();
        let got = engine.finish_read(read).unwrap();
        let (p, f, g) = (engine.particles(), engine.forces(), engine.gas().unwrap());
        let same = bytemuck::cast_slice::<_, u8>(&got.particles)
            == bytemuck::cast_slice::<_, u8>(&p)
            && bytemuck::cast_slice::<_, u8>(got.forces.as_deref().unwrap_or_default())
                == bytemuck::cast_slice::<_, u8>(&f)
            && bytemuck::cast_slice::<_, u8>(&got.gas.as_ref().unwrap().cells)
                == bytemuck::cast_slice::<_, u8>(&g.cells)
            && got.gas.as_ref().unwrap().residual == g.residual;
        println!(
            "{}: {} particles, {} gas cells, residual {:.3e}: awaited = blocking: {same}",
            step.name(),
            got.particles.len(),
            g.cells.len(),
            g.residual
        );
        assert!(same, "{}: the awaited read-back differs", step.name());
        assert!(engine.failure().is_none());

        // 14 particles on one spot: the awaited read-back says what failure() says
        let model = mixture_a(1000, false);
        let mut particles = packed_fill(&model);
        for (k, p) in particles.iter_mut().take(14).enumerate() {
            p.pos = [0.0125 + k as f32 * 1e-6, 0.025];
        }
        let run = |awaited: bool| {
            let mut e = GpuEngine::new(ctx.clone(), &model, &particles);
            e.set_step(step).unwrap();
            let frames: Vec<_> = (0..5).map(|k| model.frame(k)).collect();
            e.advance(&frames).unwrap();
            if awaited {
                let read = pollster::block_on(e.begin_read()).unwrap();
                e.finish_read(read).err()
            } else {
                e.failure()
            }
        };
        let (a, b) = (run(true), run(false));
        println!("{}: awaited: {a:?}\n  blocking: {b:?}", step.name());
        assert!(
            matches!(
                a,
                Some(vibrobed::common::error::SimError::SlotOverflow { .. })
            ),
            "{a:?}"
        );
        assert_eq!(a, b);
    }
}
