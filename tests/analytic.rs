//! Closed-form cases: rolling resistance, the explicit Euler integrator's first-order error,
//! β across the Ergun/Wen–Yu switch, the gas under a lid, and a contact with a partition.

mod common;
use common::*;
use vibrobed::common::gas::beta_over_solid;
use vibrobed::common::layout::BaseFrame;
use vibrobed::common::scenario::{damping_ratio_from_restitution, Integrator, Segment};
use vibrobed::cpu::gas::{gas_update, GasState};
use vibrobed::host::cpu::NATIVE;

/// A sphere rolling on the base with rolling friction μ_r decelerates at (5/7) μ_r g
/// (the torque μ_r R F_N slows the rolling of a body with I = (2/5) m R²) and stops after
/// v₀²/(2 (5/7) μ_r g).
#[test]
fn rolling_sphere_stops_where_the_rolling_torque_says() {
    let mut s = scenario();
    let mu_r = 0.05;
    s.contact.wall.rolling_friction = mu_r;
    let m = model(&s);
    let r = m.scenario.species[0].diameter / 2.0;
    let (g, v0) = (9.8, 0.02);
    let z_eq = r - m.masses[0] * g / 250.0;
    let mut p = particle(0.002, z_eq as f32, v0 as f32, 0.0, &m);
    p.omega = (v0 / r) as f32;
    let dt = m.delta_t;
    let x0 = p.pos[0] as f64;
    let mut sim = sim(m, vec![p], true);
    let a = 5.0 / 7.0 * mu_r * g;
    let (t_stop, d_stop) = (v0 / a, v0 * v0 / (2.0 * a));
    // the speed at half the stopping time, averaged over 2 ms (the tangential spring rings)
    let half = (0.5 * t_stop / dt) as u64;
    sim.advance(half - (1e-3 / dt) as u64).unwrap();
    let n = (2e-3 / dt) as u64;
    let mut v = 0.0;
    for _ in 0..n {
        sim.advance(1).unwrap();
        v += sim.engine.particles()[0].vel[0] as f64;
    }
    let v = v / n as f64;
    let decel = (v0 - v) / (half as f64 * dt);
    // run on until it stops
    let mut stopped = None;
    for k in 0..(t_stop / dt) as u64 {
        sim.advance(1).unwrap();
        if sim.engine.particles()[0].vel[0] <= 0.0 {
            stopped = Some(k);
            break;
        }
    }
    assert!(stopped.is_some(), "the sphere never stopped");
    let d = sim.engine.particles()[0].pos[0] as f64 - x0;
    println!(
        "μ_r = {mu_r}: deceleration {decel:.5} m/s² (analytic {a:.5}, {:+.2} %), stopped after {:.4} mm (analytic {:.4} mm, {:+.2} %)",
        100.0 * (decel / a - 1.0),
        d * 1e3,
        d_stop * 1e3,
        100.0 * (d / d_stop - 1.0)
    );
    assert!(
        rel(decel, a) < 0.02,
        "deceleration {decel} vs {a} (tolerance 2 %)"
    );
    assert!(
        rel(d, d_stop) < 0.02,
        "stopping distance {d} vs {d_stop} (tolerance 2 %)"
    );
}

/// Explicit Euler in free fall: z_n = z₀ + v₀t − g t²/2 + g t Δt/2 exactly (its first-order
/// error); halving Δt halves the error. Symplectic Euler's error is the same, of the
/// opposite sign.
#[test]
fn explicit_euler_has_its_first_order_error_in_free_fall() {
    let fall = |integrator: Integrator, c: f64| {
        let mut s = scenario();
        s.time.integrator = integrator;
        s.time.c = Some(c);
        s.container.height = 0.2;
        // soft springs (no contact happens): a long step, so that the integrator's error
        // stands far above the f32 rounding of the velocity
        s.contact.particle.k_n = 0.025;
        s.contact.particle.k_t = 0.025;
        s.contact.wall.k_n = 0.025;
        s.contact.wall.k_t = 0.025;
        let m = model(&s);
        let dt = m.delta_t;
        let steps = (0.1 / dt).round() as u64;
        let t = steps as f64 * dt;
        let z0 = 0.19;
        let mut sim = sim(
            m,
            vec![particle(0.0125, z0 as f32, 0.0, 0.0, &scenario_model())],
            true,
        );
        sim.advance(steps).unwrap();
        let z = sim.engine.particles()[0].centre()[1];
        let exact = z0 - 0.5 * 9.8 * t * t;
        (z - exact, 0.5 * 9.8 * t * dt)
    };
    let (e1, pred1) = fall(Integrator::ExplicitEuler, 0.2);
    let (e2, pred2) = fall(Integrator::ExplicitEuler, 0.1);
    let (es, _) = fall(Integrator::SymplecticEuler, 0.2);
    println!(
        "explicit Euler after 0.1 s: error {e1:.6e} m at c = 0.2 (g t Δt/2 = {pred1:.6e}), {e2:.6e} m at c = 0.1 ({pred2:.6e}); ratio {:.4} (Δt ratio {:.4}); symplectic {es:.6e} m",
        e1 / e2,
        pred1 / pred2
    );
    assert!(
        rel(e1, pred1) < 1e-3,
        "explicit Euler error {e1} vs g t Δt/2 = {pred1}"
    );
    assert!(
        rel(e2, pred2) < 1e-3,
        "explicit Euler error {e2} vs g t Δt/2 = {pred2}"
    );
    assert!(
        rel(e1 / e2, pred1 / pred2) < 1e-3,
        "first order: the error goes as Δt ({} against {})",
        e1 / e2,
        pred1 / pred2
    );
    assert!(
        rel(es, -pred1) < 1e-3,
        "symplectic Euler error {es} vs −g t Δt/2"
    );
}

fn scenario_model() -> vibrobed::common::model::Model {
    model(&scenario())
}

/// β/(1 − ε) on each side of ε = 0.8 at vanishing slip: Ergun's 150 (1 − ε) μ/(ε d²) below,
/// Wen–Yu's 18 μ ε^−2.65/d² above (Stokes drag, C_D = 24/Re). The switch is a jump: at ε = 0.8
/// Wen–Yu gives 0.867 of Ergun.
#[test]
fn beta_jumps_as_stated_across_the_ergun_wen_yu_switch() {
    let m = {
        let mut s = scenario();
        s.gas.enabled = true;
        model(&s)
    };
    let g = m.gas.unwrap();
    let (mu, d) = (g.viscosity as f64, 500e-6f64);
    let below = beta_over_solid(0.8 - 1e-6, 0.0, d as f32, &g) as f64;
    let above = beta_over_solid(0.8, 0.0, d as f32, &g) as f64;
    let ergun = 150.0 * 0.2 * mu / (0.8 * d * d);
    let wen_yu = 18.0 * mu * 0.8f64.powf(g.wen_yu_exponent as f64) / (d * d);
    println!(
        "ε → 0.8: Ergun {below:.2} kg/(m³·s) (closed form {ergun:.2}), Wen–Yu {above:.2} ({wen_yu:.2}): jump to {:.4} of Ergun",
        above / below
    );
    assert!(rel(below, ergun) < 1e-4);
    assert!(rel(above, wen_yu) < 1e-4);
    assert!(
        (above / below - 0.8668).abs() < 1e-3,
        "the jump {}",
        above / below
    );
    // at finite slip both add their inertial parts: Ergun 1.75 ρ w/d, Wen–Yu from C_D(Re)
    let w = 0.5f32;
    let (b, a) = (
        beta_over_solid(0.8 - 1e-6, w, d as f32, &g) as f64,
        beta_over_solid(0.8, w, d as f32, &g) as f64,
    );
    let re = 0.8 * g.density as f64 * w as f64 * d / mu;
    let wy = 0.75 * 24.0 / re
        * (1.0 + 0.15 * re.powf(0.687))
        * w as f64
        * 0.8
        * g.density as f64
        * 0.8f64.powf(g.wen_yu_exponent as f64)
        / d;
    let er = ergun + 1.75 * g.density as f64 * w as f64 / d;
    println!("w = {w} m/s (Re = {re:.2}): Ergun {b:.2} ({er:.2}), Wen–Yu {a:.2} ({wy:.2})");
    assert!(rel(b, er) < 1e-4 && rel(a, wy) < 1e-4);
}

/// Still air under a lid in a container accelerating at a: the pressure is hydrostatic,
/// p(z) = −ρ_g (g + a)(z − z̄), defined up to a constant that makes its mean zero.
#[test]
fn lidded_gas_is_hydrostatic_with_zero_mean() {
    let mut s = scenario();
    s.gas.enabled = true;
    s.gas.tolerance = 1e-5;
    s.gas.sweeps = 2000;
    let m = model(&s);
    let g = m.gas.unwrap();
    assert_eq!(g.lid, 1);
    for a in [0.0f32, -24.5, 20.0] {
        let frame = BaseFrame {
            base_az: a,
            ..Default::default()
        };
        let mut gas = GasState::new(g);
        for _ in 0..5 {
            gas_update(&NATIVE, &mut gas, &frame, &[], g.max_sweeps, g.tolerance);
        }
        let (nx, nz) = (g.nx as usize, g.nz as usize);
        let zbar = 0.5 * nz as f64 * g.h[1] as f64;
        let mean = gas.p.iter().map(|&p| p as f64).sum::<f64>() / gas.p.len() as f64;
        let mut worst = 0.0f64;
        let scale = g.density as f64 * (9.8 + a as f64).abs() * zbar;
        for j in 0..nz {
            let z = (j as f64 + 0.5) * g.h[1] as f64;
            let expect = -(g.density as f64) * (9.8 + a as f64) * (z - zbar);
            for i in 0..nx {
                worst = worst.max((gas.p[j * nx + i] as f64 - expect).abs());
            }
        }
        println!(
            "a = {a} m/s²: mean pressure {mean:.2e} Pa, largest miss from −ρ(g + a)(z − z̄) {worst:.3e} Pa (of {scale:.3} Pa)"
        );
        assert!(mean.abs() < 1e-6 * scale.max(1.0), "mean pressure {mean}");
        assert!(
            worst <= 1e-3 * scale.max(1e-3),
            "hydrostatic miss {worst} Pa"
        );
    }
}

/// A head-on impact on a partition segment (x0 = x1 inside the cell) rebounds with the wall
/// law's restitution, and one on the partition's free end (a point) does too.
#[test]
fn impact_on_a_partition_rebounds_with_the_wall_restitution() {
    for (label, z, e) in [("face", 0.010f32, 0.5), ("end", 0.02, 0.9)] {
        let mut s = scenario();
        s.container.segments = vec![Segment {
            x0: 0.0125,
            z0: 0.0,
            x1: 0.0125,
            z1: 0.02,
        }];
        s.contact.wall.damping_ratio = None;
        s.contact.wall.restitution = Some(e);
        s.time.c = Some(0.02);
        let m = model(&s);
        let r = m.scenario.species[0].diameter as f32 / 2.0;
        let v = 0.1f32;
        // from the left, level with the face, or straight above the end, moving down
        let p = if label == "face" {
            particle(0.0125 - r - 2e-6, z, v, 0.0, &m)
        } else {
            particle(0.0125, z + r + 2e-6, 0.0, -v, &m)
        };
        let mut sim = sim(m, vec![p], false);
        for _ in 0..20_000 {
            sim.advance(1).unwrap();
        }
        let q = sim.engine.particles()[0];
        let out = if label == "face" { -q.vel[0] } else { q.vel[1] } as f64;
        let measured = out / v as f64;
        println!(
            "partition {label}: rebound {measured:.5} of the impact speed (restitution {e}, damping ratio {:.4})",
            damping_ratio_from_restitution(e)
        );
        assert!(
            rel(measured, e) < 0.01,
            "restitution {measured} vs {e} (tolerance 1 %)"
        );
    }
}
