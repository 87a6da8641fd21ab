//! The contact law against the analytic figures of SPEC §8.

mod common;
use common::*;
use vibrobed::common::scenario::damping_ratio_from_restitution;

struct Collision {
    restitution: f64,
    contact_time: f64,
    max_overlap: f64,
}

/// Runs a head-on collision; `overlap(particles)` gives δ_N, `approach(particles)` the
/// normal approach speed. Contact start and end are found by linear interpolation of δ_N.
fn collide(
    mut sim: vibrobed::sim::Simulation,
    overlap: impl Fn(&[vibrobed::common::layout::Particle]) -> f64,
    approach: impl Fn(&[vibrobed::common::layout::Particle]) -> f64,
) -> Collision {
    let dt = sim.model.delta_t;
    let v0 = approach(&sim.engine.particles());
    let mut prev = overlap(&sim.engine.particles());
    assert!(prev < 0.0, "particles must start apart");
    let (mut t_in, mut t_out, mut max_d) = (None, None, 0.0f64);
    for k in 0..200_000u64 {
        sim.advance(1).unwrap();
        let d = overlap(&sim.engine.particles());
        max_d = max_d.max(d);
        let t = (k + 1) as f64 * dt;
        if prev <= 0.0 && d > 0.0 && t_in.is_none() {
            t_in = Some(t - dt * d / (d - prev));
        }
        if prev > 0.0 && d <= 0.0 && t_in.is_some() {
            t_out = Some(t - dt * d / (d - prev));
            break;
        }
        prev = d;
    }
    sim.advance(10).unwrap();
    let v1 = approach(&sim.engine.particles());
    Collision {
        restitution: -v1 / v0,
        contact_time: t_out.expect("contact ended") - t_in.expect("contact began"),
        max_overlap: max_d,
    }
}

fn analytic(e: f64, k: f64, m_ij: f64, v0: f64) -> (f64, f64) {
    let g = damping_ratio_from_restitution(e);
    let w0 = (k / m_ij).sqrt();
    let t_c = std::f64::consts::PI / (w0 * (1.0 - g * g).sqrt());
    let d_max = v0 / w0 * (-g * g.acos() / (1.0 - g * g).sqrt()).exp();
    (t_c, d_max)
}

fn check(name: &str, e: f64, c: Collision, t_c: f64, d_max: f64) {
    println!(
        "{name} e = {e}: measured e = {:.5}, t_c = {:.5e} (analytic {:.5e}), δ_max = {:.5e} (analytic {:.5e})",
        c.restitution, c.contact_time, t_c, c.max_overlap, d_max
    );
    assert!(
        rel(c.restitution, e) < 0.01,
        "{name}: restitution {} vs {e} (tolerance 1 %)",
        c.restitution
    );
    assert!(
        rel(c.contact_time, t_c) < 0.02,
        "{name}: contact time {} vs {t_c} (tolerance 2 %)",
        c.contact_time
    );
    assert!(
        rel(c.max_overlap, d_max) < 0.02,
        "{name}: max overlap {} vs {d_max} (tolerance 2 %)",
        c.max_overlap
    );
}

#[test]
fn restitution_contact_time_and_overlap_match_analytic_particle_particle() {
    for e in [0.3, 0.5, 0.9] {
        let mut s = scenario();
        s.particles.count = 2;
        s.contact.particle.damping_ratio = None;
        s.contact.particle.restitution = Some(e);
        s.time.c = Some(0.02);
        let m = model(&s);
        let r = m.scenario.species[0].diameter as f32 / 2.0;
        let v = 0.1f32;
        let (xc, zc) = (0.0125f32, 0.025f32);
        let ps = vec![
            particle(xc - r - 2e-6, zc, v / 2.0, 0.0, &m),
            particle(xc + r + 2e-6, zc, -v / 2.0, 0.0, &m),
        ];
        let m_ij = m.masses[0] / 2.0;
        let (t_c, d_max) = analytic(e, 250.0, m_ij, v as f64);
        let c = collide(
            sim(m, ps, false),
            |p| 2.0 * r as f64 - (p[1].pos[0] as f64 - p[0].pos[0] as f64),
            |p| p[0].vel[0] as f64 - p[1].vel[0] as f64,
        );
        check("particle–particle", e, c, t_c, d_max);
    }
}

/// A glass–bronze collision (500 µm each, 2500 and 8900 kg/m³): the damping of a mixed pair
/// is looked up for the pair, C = 2γ√(m_ij K) with m_ij = m₁m₂/(m₁ + m₂) = 0.78 m_glass, and
/// gives e, t_c and δ_max of that reduced mass. A lookup of one particle's species twice
/// gives C of m_glass/2 (0.80 of the pair's) or m_bronze/2 (1.51 of it): at e = 0.3 that is
/// e ≈ 0.39 or ≈ 0.17, far beyond the 1 % tolerance (the equal-species tests measure e to
/// 0.5 %). Mutation-checked: `sp * MAX_SPECIES + sp` in the CPU pair law fails with
/// "measured e = 0.39189" (e = 0.3).
#[test]
fn a_glass_bronze_collision_has_the_restitution_and_contact_time_of_its_reduced_mass() {
    for e in [0.3, 0.5, 0.9] {
        let mut s = scenario();
        s.species[0].fraction = 0.5;
        let mut bronze = s.species[0].clone();
        bronze.name = "bronze".into();
        bronze.density = 8900.0;
        s.species.push(bronze);
        s.particles.count = 2;
        s.contact.particle.damping_ratio = None;
        s.contact.particle.restitution = Some(e);
        s.time.c = Some(0.02);
        let m = model(&s);
        let r = m.scenario.species[0].diameter as f32 / 2.0;
        // the masses from the densities, not from the model
        let volume = std::f64::consts::PI / 6.0 * m.scenario.species[0].diameter.powi(3);
        let (m1, m2) = (2500.0 * volume, 8900.0 * volume);
        assert!(rel(m.masses[1], m2) < 1e-12 && rel(m.masses[0], m1) < 1e-12);
        let m_ij = m1 * m2 / (m1 + m2);
        // equal and opposite momenta: the centre of mass at rest
        let v = 0.1f32;
        let (v1, v2) = (v * (m2 / (m1 + m2)) as f32, -v * (m1 / (m1 + m2)) as f32);
        let (xc, zc) = (0.0125f32, 0.025f32);
        let mut heavy = particle(xc + r + 2e-6, zc, v2, 0.0, &m);
        heavy.species = 1;
        let ps = vec![particle(xc - r - 2e-6, zc, v1, 0.0, &m), heavy];
        let (t_c, d_max) = analytic(e, 250.0, m_ij, (v1 - v2) as f64);
        let c = collide(
            sim(m, ps, false),
            |p| 2.0 * r as f64 - (p[1].pos[0] as f64 - p[0].pos[0] as f64),
            |p| p[0].vel[0] as f64 - p[1].vel[0] as f64,
        );
        check("glass–bronze", e, c, t_c, d_max);
    }
}

#[test]
fn restitution_contact_time_and_overlap_match_analytic_particle_wall() {
    for e in [0.3, 0.5, 0.9] {
        let mut s = scenario();
        s.contact.wall.damping_ratio = None;
        s.contact.wall.restitution = Some(e);
        s.time.c = Some(0.02);
        let m = model(&s);
        let r = m.scenario.species[0].diameter as f32 / 2.0;
        let v = 0.1f32;
        let ps = vec![particle(0.0125, r + 2e-6, 0.0, -v, &m)];
        let (t_c, d_max) = analytic(e, 250.0, m.masses[0], v as f64);
        let c = collide(
            sim(m, ps, false),
            |p| r as f64 - p[0].pos[1] as f64,
            |p| -(p[0].vel[1] as f64),
        );
        check("particle–wall", e, c, t_c, d_max);
    }
}

#[test]
fn sliding_sphere_rolls_at_five_sevenths_after_two_sevenths_u0_over_mu_g() {
    let mut s = scenario();
    s.contact.wall.rolling_friction = 0.0;
    let m = model(&s);
    let r = m.scenario.species[0].diameter / 2.0;
    let (mu, g, u0) = (0.3, 9.8, 0.1);
    let z_eq = r - m.masses[0] * g / 250.0;
    let ps = vec![particle(0.002, z_eq as f32, u0 as f32, 0.0, &m)];
    let dt = m.delta_t;
    let mut sim = sim(m, ps, true);
    let mut t_roll = None;
    for k in 0..40_000u64 {
        sim.advance(1).unwrap();
        let p = sim.engine.particles()[0];
        let slip = p.vel[0] as f64 - r * p.omega as f64;
        if slip <= 0.0 {
            t_roll = Some((k + 1) as f64 * dt);
            break;
        }
    }
    let t_roll = t_roll.expect("the sphere starts rolling");
    // the tangential spring rings after sticking; average the speed over 5 ms
    let n = (5e-3 / dt) as u64;
    let mut v = 0.0;
    for _ in 0..n {
        sim.advance(1).unwrap();
        v += sim.engine.particles()[0].vel[0] as f64;
    }
    let v = v / n as f64;
    let (t_exp, v_exp) = (2.0 * u0 / (7.0 * mu * g), 5.0 / 7.0 * u0);
    println!("rolls at t = {t_roll:.5e} s (analytic {t_exp:.5e}), speed {v:.6} m/s (analytic {v_exp:.6})");
    assert!(
        rel(t_roll, t_exp) < 0.03,
        "roll time {t_roll} vs {t_exp} (tolerance 3 %)"
    );
    assert!(
        rel(v, v_exp) < 0.01,
        "rolling speed {v} vs {v_exp} (tolerance 1 %)"
    );
}

/// One impact on the base without gravity: (V_t', ω') after the contact.
fn oblique(v_n: f32, v_t: f32, omega0: f32) -> (f64, f64, f64, f64) {
    let mut s = scenario();
    s.contact.wall.rolling_friction = 0.0;
    s.time.c = Some(0.02);
    let m = model(&s);
    let r = m.scenario.species[0].diameter as f32 / 2.0;
    let mut p = particle(0.0125, r + 1e-6, v_t, -v_n, &m);
    p.omega = omega0;
    let e = vibrobed::common::scenario::restitution_from_damping_ratio(0.3);
    let mut sim = sim(m, vec![p], false);
    for _ in 0..200_000 {
        sim.advance(1).unwrap();
        let q = sim.engine.particles()[0];
        if q.pos[1] > r + 2e-6 && q.vel[1] > 0.0 {
            return (q.vel[0] as f64, q.omega as f64, r as f64, e);
        }
    }
    panic!("no rebound");
}

#[test]
fn oblique_impact_in_gross_sliding_follows_rigid_body_formulas() {
    let mu = 0.3;
    // Chung & Ooi test 4: no spin, tangential/normal speed ratios all in gross sliding
    for ratio in [2.0f32, 4.0, 8.0] {
        let v_n = 0.1f32;
        let v_t = ratio * v_n;
        let (vt1, w1, r, e) = oblique(v_n, v_t, 0.0);
        assert!(
            ratio as f64 > 3.5 * mu * (1.0 + e),
            "case must be in gross sliding"
        );
        let vt_exp = v_t as f64 - mu * (1.0 + e) * v_n as f64;
        let rw_exp = 2.5 * mu * (1.0 + e) * v_n as f64;
        println!("test 4, V_t/V_n = {ratio}: V_t' = {vt1:.6} (rigid body {vt_exp:.6}), R|ω'| = {:.6} ({rw_exp:.6})", r * w1.abs());
        assert!(
            rel(vt1, vt_exp) < 0.02,
            "V_t' {vt1} vs {vt_exp} (tolerance 2 %)"
        );
        assert!(
            rel(r * w1.abs(), rw_exp) < 0.02,
            "R|ω'| {} vs {rw_exp} (tolerance 2 %)",
            r * w1.abs()
        );
    }
    // Chung & Ooi test 6 style: a spinning sphere, slip from spin alone, still sliding throughout
    for spin_ratio in [3.0f32, 6.0] {
        let v_n = 0.1f32;
        let r = 250e-6f32;
        let omega0 = spin_ratio * v_n / r;
        let (vt1, w1, r, e) = oblique(v_n, 0.0, omega0);
        let impulse = mu * (1.0 + e) * v_n as f64;
        let (vt_exp, rw_exp) = (impulse, r * omega0 as f64 - 2.5 * impulse);
        println!("spin, Rω₀/V_n = {spin_ratio}: V_t' = {vt1:.6} (rigid body {vt_exp:.6}), Rω' = {:.6} ({rw_exp:.6})", r * w1);
        assert!(
            rel(vt1, vt_exp) < 0.02,
            "V_t' {vt1} vs {vt_exp} (tolerance 2 %)"
        );
        assert!(
            rel(r * w1, rw_exp) < 0.02,
            "Rω' {} vs {rw_exp} (tolerance 2 %)",
            r * w1
        );
    }
}
