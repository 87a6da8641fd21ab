//! One particle on the shaken base (SPEC §8): with Γ > 1 it leaves at sin φ = 1/Γ; with Γ < 1 never.

mod common;
use common::*;

/// Gap between the particle and the base at each step for `periods` periods; returns the
/// phase ωt (mod 2π) of the first step with a gap, and the smallest and largest overlap seen
/// before it (from the centre's two parts and the base's).
fn shake(gamma: f64, periods: f64) -> (Option<f64>, f64, f64) {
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
    let (mut min_overlap, mut max_overlap) = (f64::INFINITY, 0.0f64);
    for k in 0..steps {
        sim.advance(1).unwrap();
        let p = sim.engine.particles()[0];
        let f = sim.frame_at(k + 1);
        let base = f.base_z as f64 + f.base_z_lo as f64;
        let overlap = r - (p.centre()[1] - base);
        if overlap <= 0.0 {
            let phase = (omega * (k + 1) as f64 * dt) % (2.0 * std::f64::consts::PI);
            return (Some(phase), min_overlap, max_overlap);
        }
        // after the first period (the start's ringing damped out)
        if (k + 1) as f64 * dt * omega > 2.0 * std::f64::consts::PI {
            min_overlap = min_overlap.min(overlap);
            max_overlap = max_overlap.max(overlap);
        }
    }
    (None, min_overlap, max_overlap)
}

#[test]
fn liftoff_phase_is_arcsin_inverse_gamma() {
    let gamma = 2.0;
    let (phase, _, _) = shake(gamma, 3.0);
    let phase = phase.expect("with Γ = 2 the particle leaves the base");
    let expected = (1.0 / gamma).asin();
    let err_periods = (phase - expected).abs() / (2.0 * std::f64::consts::PI);
    println!("Γ = {gamma}: leaves at phase {phase:.4} rad, arcsin(1/Γ) = {expected:.4} rad, error {err_periods:.4} periods");
    assert!(
        err_periods < 0.005,
        "liftoff phase {phase} vs {expected}: {err_periods} periods off (tolerance 0.005)"
    );
}

/// With Γ = 0.8 the particle rides the base: quasi-static (the contact's ω₀ = √(k/m) is 200
/// times the drive's ω), its overlap follows m g (1 − Γ sin ωt)/k, from m g (1 − Γ)/k at the
/// base's top (1.28 nm) to m g (1 + Γ)/k at its bottom (11.5 nm). Asserted within 5 % of the
/// resting overlap m g/k (6.41 nm): the semi-implicit Euler step leaves the particle's velocity
/// half a step behind the base's, a relative speed Γ g Δt/2 that the wall's damping turns into
/// γ Γ ω₀Δt = 2.4 % of m g/k (measured +2.2 % at the top, −2.4 % at the bottom); the shaking
/// off would leave both at m g/k, 80 % away. Mutation-checked: the shaking switched off (the
/// amplitude from Γ zeroed in Model::new) fails with "smallest overlap 6.4042e-9 m, m g (1 − Γ)/k
/// = 1.2828e-9 m" (the old test, that the particle never left the base, passed it).
#[test]
fn particle_never_leaves_base_below_gamma_one() {
    let gamma = 0.8;
    let (phase, min_overlap, max_overlap) = shake(gamma, 5.0);
    let m = model(&scenario());
    let rest = m.masses[0] * 9.8 / 250.0;
    let (low, high) = (rest * (1.0 - gamma), rest * (1.0 + gamma));
    println!(
        "Γ = {gamma}: over periods 1–5 the overlap ranges {min_overlap:.4e} to {max_overlap:.4e} m; \
         m g (1 ∓ Γ)/k = {low:.4e} and {high:.4e} m ({:+.2} % and {:+.2} % of m g/k = {rest:.4e} m; tolerance 5 %)",
        100.0 * (min_overlap - low) / rest,
        100.0 * (max_overlap - high) / rest
    );
    assert!(
        phase.is_none(),
        "with Γ = 0.8 the particle left the base at phase {phase:?}"
    );
    assert!(
        (min_overlap - low).abs() < 0.05 * rest,
        "smallest overlap {min_overlap:.4e} m, m g (1 − Γ)/k = {low:.4e} m (tolerance 5 % of m g/k)"
    );
    assert!(
        (max_overlap - high).abs() < 0.05 * rest,
        "largest overlap {max_overlap:.4e} m, m g (1 + Γ)/k = {high:.4e} m (tolerance 5 % of m g/k)"
    );
}
