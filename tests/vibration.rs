//! One particle on the shaken base (SPEC §8): with Γ > 1 it leaves at sin φ = 1/Γ; with Γ < 1 never.

mod common;
use common::*;

/// Gap between the particle and the base at each step for `periods` periods; returns the
/// phase ωt (mod 2π) of the first step with a gap, and the smallest overlap seen before it.
fn shake(gamma: f64, periods: f64) -> (Option<f64>, f64) {
    let mut s = scenario();
    s.vibration.gamma = Some(gamma);
    s.vibration.frequency = 30.0;
    let m = model(&s);
    let r = m.scenario.species[0].diameter / 2.0;
    let z_eq = r - m.masses[0] * 9.8 / 250.0;
    // riding the base: at t = 0 the base already moves up at Aω (z = A sin ωt)
    let ps = vec![particle(
        0.0125,
        z_eq as f32,
        0.0,
        (m.amplitude * m.omega) as f32,
        &m,
    )];
    let (omega, dt) = (m.omega, m.delta_t);
    let steps = (periods * 2.0 * std::f64::consts::PI / omega / dt) as u64;
    let mut sim = sim(m, ps, true);
    let mut min_overlap = f64::INFINITY;
    for k in 0..steps {
        sim.advance(1).unwrap();
        let p = sim.engine.particles()[0];
        let base = sim.frame_at(k + 1).base_z as f64;
        let overlap = r - (p.pos[1] as f64 - base);
        if overlap <= 0.0 {
            let phase = (omega * (k + 1) as f64 * dt) % (2.0 * std::f64::consts::PI);
            return (Some(phase), min_overlap);
        }
        min_overlap = min_overlap.min(overlap);
    }
    (None, min_overlap)
}

#[test]
fn liftoff_phase_is_arcsin_inverse_gamma() {
    let gamma = 2.0;
    let (phase, _) = shake(gamma, 3.0);
    let phase = phase.expect("with Γ = 2 the particle leaves the base");
    let expected = (1.0 / gamma).asin();
    let err_periods = (phase - expected).abs() / (2.0 * std::f64::consts::PI);
    println!("Γ = {gamma}: leaves at phase {phase:.4} rad, arcsin(1/Γ) = {expected:.4} rad, error {err_periods:.4} periods");
    assert!(
        err_periods < 0.005,
        "liftoff phase {phase} vs {expected}: {err_periods} periods off (tolerance 0.005)"
    );
}

#[test]
fn particle_never_leaves_base_below_gamma_one() {
    let (phase, min_overlap) = shake(0.8, 5.0);
    println!("Γ = 0.8: smallest overlap over 5 periods {min_overlap:.3e} m");
    assert!(
        phase.is_none(),
        "with Γ = 0.8 the particle left the base at phase {phase:?}"
    );
    assert!(min_overlap > 0.0);
}
