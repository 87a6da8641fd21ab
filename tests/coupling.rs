//! Momentum between the phases: the drag the gas feels is minus the sum of the drags on the
//! particles in it (each particle deposits its own drag coefficient, the one it feels), on
//! both backends; and a face's solid velocity is not halved by an empty neighbour, in the
//! drag term and in the predictor's flux.

mod check;
mod common;
use common::*;
use vibrobed::common::layout::BaseFrame;
use vibrobed::common::model::Model;
use vibrobed::common::passes::{Pass, GAS};
use vibrobed::cpu::engine::{CpuEngine, Engine};
use vibrobed::cpu::gas::{drag_on_gas, drag_on_particles, face_drag, GasState};
use vibrobed::cpu::CpuState;
use vibrobed::host::cpu::NATIVE;

/// A bed of 250 µm and 500 µm glass with air flowing in through the base, after a few gas
/// updates (the gas moving, the particles moving through it), at a step that updates the gas.
fn two_size_bed() -> (Model, CpuState) {
    let mut s = scenario();
    s.species[0].fraction = 0.5;
    let mut small = s.species[0].clone();
    small.name = "small".into();
    small.diameter = 250e-6;
    s.species.push(small);
    s.particles.count = 600;
    s.container.lid = false;
    s.gas.enabled = true;
    s.gas.inflow = 0.3;
    let m = model(&s);
    let mut particles = vibrobed::sim::fill::fill(&m).unwrap();
    // every particle moving: the drags do not cancel
    for (k, p) in particles.iter_mut().enumerate() {
        p.vel = [0.05 * ((k % 7) as f32 - 3.0), -0.1 + 0.02 * (k % 5) as f32];
    }
    let mut engine = CpuEngine::new(&m, particles, &NATIVE);
    let every = s.gas.every as usize;
    engine
        .advance(&vec![BaseFrame::default(); 5 * every])
        .unwrap();
    (m, engine.state)
}

/// (drag on the gas, sum of the drags on the particles), N, from a state after a gas update.
fn sums(s: &CpuState) -> ([f64; 2], [f64; 2]) {
    let g = s.gas.as_ref().unwrap();
    (
        drag_on_gas(g),
        drag_on_particles(&s.frame, &s.particles, &g.at_particles),
    )
}

fn check(backend: &str, gas: [f64; 2], particles: [f64; 2]) {
    let norm = |v: [f64; 2]| (v[0] * v[0] + v[1] * v[1]).sqrt();
    let miss = norm([gas[0] + particles[0], gas[1] + particles[1]]);
    let rel = miss / norm(particles).min(norm(gas));
    println!(
        "{backend}: drag on the gas ({:+.6e}, {:+.6e}) N, on the particles ({:+.6e}, {:+.6e}) N: |sum| = {miss:.3e} N = {rel:.2e} of either",
        gas[0], gas[1], particles[0], particles[1]
    );
    assert!(
        norm(particles) > 1e-7,
        "the drag on the particles is not small"
    );
    assert!(
        rel <= 1e-6,
        "{backend}: the gas feels {gas:?} N, the particles {particles:?} N (within 1e-6 of either)"
    );
}

/// The gas update's passes, then the sums.
const UPDATE: usize = 9;

#[test]
fn drag_on_the_gas_is_minus_the_drag_on_the_particles_on_the_cpu() {
    let (_, mut s) = two_size_bed();
    assert_eq!(GAS[UPDATE], Pass::GasForce);
    assert!(s
        .steps
        .is_multiple_of(s.gas.as_ref().unwrap().g.every as u64));
    for &pass in &GAS[..UPDATE] {
        s.run(pass);
    }
    let (gas, particles) = sums(&s);
    check("cpu", gas, particles);
}

#[test]
fn drag_on_the_gas_is_minus_the_drag_on_the_particles_on_the_gpu() {
    let Some(ctx) = vibrobed::host::gpu::test_context() else {
        return;
    };
    let (m, s) = two_size_bed();
    let mut gpu = vibrobed::gpu::engine::GpuEngine::new(ctx, &m, &s.particles);
    gpu.upload_begun(&s);
    gpu.run_passes(&GAS[..UPDATE]);
    let mut g = check::clone_state(&s);
    gpu.download(&mut g);
    let (gas, particles) = sums(&g);
    check("gpu", gas, particles);
}

/// The drag-weighted particle velocity on the face between a cell of a moving bed and an
/// empty cell above it is the bed's velocity (the plain mean of the two cells' velocities
/// would halve it), and the predictor moves the gas on that face with it: from rest, its flux
/// is ε_f û with ρ_g ε_f (û − 0)/Δt_g = β_f (0.1 m/s − û) − ε_f ρ_g g, β_f the face's drag
/// coefficient (half the bed cell's), asserted to 1e-5 on every face of the row. There the
/// drag's push, β_f × 0.1 m/s = 16.1 N/m³, beats the gas's weight, 11.0 N/m³ (û = +2.3e-4 m/s);
/// with v̄ halved it would not (û = −1.3e-4 m/s). Mutation-checked: gas_predict taking the
/// z-faces' drag term along x (`face_drag(d(b), Some(d(t)), 0)`) fails with "predicted flux
/// -4.65e-4 m/s, ε_f û with the bed's 0.1 m/s = 2.18e-4 m/s"; the face_drag check alone
/// passed it.
#[test]
fn an_empty_neighbour_does_not_halve_the_face_solid_velocity() {
    use vibrobed::cpu::gas::update_pass;
    let mut s = scenario();
    s.container.width = 0.004;
    s.container.height = 0.008;
    s.particles.count = 16;
    s.gas.enabled = true;
    s.gas.cell_size = Some(0.002);
    let m = model(&s);
    let g = m.gas.unwrap();
    // one row of particles across the bottom cells, rising at 0.1 m/s
    let v_bed = 0.1;
    let particles: Vec<_> = (0..8)
        .map(|k| particle(0.00025 + 0.0005 * k as f32, 0.0005, 0.0, v_bed as f32, &m))
        .collect();
    // the update's passes up to the predictor, from rest
    let mut gas = GasState::new(g);
    let frame = BaseFrame::default();
    for &pass in &GAS[..4] {
        update_pass(&NATIVE, pass, &mut gas, &frame, &particles);
    }
    assert_eq!(GAS[3], Pass::GasPredict);
    let nx = g.nx as usize;
    let d = |c: usize| gas.cell_drag(c);
    // the bed sits in row 0 of cells; row 1 is empty
    let (below, above) = (d(0), d(nx));
    assert!(
        below[0] > 0.0 && above[0] == 0.0,
        "row 0 holds the bed, row 1 is empty"
    );
    let (beta, beta_v) = face_drag(below, Some(above), 1);
    let v_face = beta_v / beta;
    let plain = 0.5 * (below[2] / below[0] + 0.0);
    println!(
        "face between the bed's cell and the empty one above: solid velocity {v_face:.6} m/s (the bed's 0.1 m/s; a plain mean of the cells would give {plain:.3})"
    );
    assert!(
        rel(v_face as f64, v_bed) < 1e-5,
        "face solid velocity {v_face} m/s, the bed moves at 0.1 m/s"
    );
    let (rho, dt_g, grav) = (g.density as f64, g.delta_t as f64, g.gravity as f64);
    for i in 0..nx {
        let (b, t) = (i, nx + i);
        let eps_f = 0.5 * (gas.eps[b] as f64 + gas.eps[t] as f64);
        let beta_f = 0.5 * (d(b)[0] as f64 + d(t)[0] as f64);
        let uhat = (beta_f * v_bed - eps_f * rho * grav) / (rho * eps_f / dt_g + beta_f);
        let expected = eps_f * uhat;
        let flux = gas.fz[nx + i] as f64;
        println!(
            "face {i} above the bed: predicted flux {flux:.6e} m/s, ε_f û = {expected:.6e} m/s (û = {uhat:.4e} m/s, β_f = {beta_f:.4e} kg/(m³·s), ρ_g ε_f/Δt_g = {:.4e}; tolerance 1e-5)",
            rho * eps_f / dt_g
        );
        assert!(
            rel(flux, expected) < 1e-5,
            "face {i} above the bed: predicted flux {flux:e} m/s, ε_f û with the bed's 0.1 m/s = {expected:e} m/s"
        );
    }
}
