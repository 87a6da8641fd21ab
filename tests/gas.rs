//! The gas (SPEC §4) against Ergun, Schiller–Naumann and continuity; the pressure under a
//! bed in flight; vacuum unchanged.

mod common;
use common::*;
use vibrobed::common::gas::terminal_velocity;
use vibrobed::common::layout::{BaseFrame, Particle};
use vibrobed::cpu::engine::{CpuEngine, Engine};
use vibrobed::cpu::gas::{gas_update, GasState};
use vibrobed::host::cpu::NATIVE;
use vibrobed::measure::diagnostics::pressure_under_bed;
use vibrobed::sim::Simulation;

/// A square lattice of 500 µm glass, `rows` rows from the base, in a 10 mm wide cell.
fn lattice(m: &vibrobed::common::model::Model, rows: usize) -> Vec<Particle> {
    let d = m.scenario.species[0].diameter as f32;
    let per_row = (m.scenario.container.width as f32 / d).round() as usize;
    (0..rows * per_row)
        .map(|k| {
            particle(
                (k % per_row) as f32 * d + d / 2.0,
                (k / per_row) as f32 * d + d / 2.0,
                0.0,
                0.0,
                m,
            )
        })
        .collect()
}

/// Air forced up through a square lattice of 500 µm glass at rest: −dp/dz in the bed is
/// Ergun's at the lattice's own void fraction 1 − π/6 (a sphere in a cube of its diameter,
/// the slab one diameter thick), plus the gas's weight ρ_g g = 11.76 Pa/m, which is all there
/// is in still air. The void fraction the grid deposits must be 1 − π/6 to 1e-3 (1 % in
/// Ergun, whose slope d ln(Δp)/dε is about −10 here): Ergun is taken from the lattice, not from
/// the grid, so a deposition error shows in full (against the grid's own ε most of it cancels:
/// a volume 3 % short, ε 0.476 → 0.492, showed only as the 3.1 % the particles' own volumes
/// put back into the drag they deposit). The still-air case checks the weight
/// term on its own (without it −dp/dz would be 0, and at U = 0.02 m/s the weight is only 2.1 %
/// of Ergun). Mutation-checked: the deposited volume 3 % short (`frac * 0.97` in the CPU
/// deposition) fails with "ε = 0.49210935831069946 in the bed, the lattice's 0.4764..."; the
/// predictor's body force dropped fails at U = 0 with "pressure drop 0 Pa/m vs ... 11.76".
#[test]
fn packed_bed_pressure_drop_matches_ergun() {
    let mut s = scenario();
    s.container.width = 0.01;
    s.container.height = 0.04;
    s.container.lid = false;
    s.particles.count = 800;
    s.gas.enabled = true;
    s.gas.cell_size = Some(0.002);
    s.gas.sweeps = 400;
    s.gas.tolerance = 1e-4;
    let (mu, rho, d) = (1.8e-5f64, 1.2f64, 500e-6f64);
    let lattice_eps = 1.0 - std::f64::consts::PI / 6.0;
    for inflow in [0.0, 0.02, 0.1, 0.3] {
        s.gas.inflow = inflow;
        let m = model(&s);
        let g = m.gas.unwrap();
        let particles = lattice(&m, 40); // 20 mm of bed: 10 rows of gas cells
        let mut gas = GasState::new(g);
        for _ in 0..200 {
            gas_update(
                &NATIVE,
                &mut gas,
                &BaseFrame::default(),
                &particles,
                s.gas.sweeps,
                s.gas.tolerance as f32,
            );
        }
        let nx = g.nx as usize;
        let row_p = |j: usize| (0..nx).map(|i| gas.p[j * nx + i] as f64).sum::<f64>() / nx as f64;
        // every cell of rows 1..9 lies wholly in the bed (row 0 meets the base, row 9 the top)
        let eps_worst = (nx..9 * nx)
            .map(|c| gas.eps[c] as f64)
            .max_by(|a, b| (a - lattice_eps).abs().total_cmp(&(b - lattice_eps).abs()))
            .unwrap();
        let measured = (row_p(2) - row_p(7)) / (5.0 * g.h[1] as f64);
        let weight = rho * g.gravity as f64;
        let ergun = 150.0 * mu * (1.0 - lattice_eps).powi(2) * inflow
            / (lattice_eps.powi(3) * d * d)
            + 1.75 * rho * (1.0 - lattice_eps) * inflow * inflow / (lattice_eps.powi(3) * d);
        let expected = ergun + weight;
        println!(
            "U = {inflow} m/s: ε − (1 − π/6) = {:+.2e} in the farthest cell (tolerance 1e-3), \
             −dp/dz = {measured:.5e} Pa/m, Ergun + ρ_g g = {ergun:.5e} + {weight:.3} Pa/m ({:+.3} %, tolerance 1 %)",
            eps_worst - lattice_eps,
            100.0 * (measured / expected - 1.0)
        );
        assert!(
            (eps_worst - lattice_eps).abs() < 1e-3,
            "ε = {eps_worst} in the bed, the lattice's {lattice_eps} (tolerance 1e-3)"
        );
        assert!(
            rel(measured, expected) < 0.01,
            "pressure drop {measured} Pa/m vs Ergun + ρ_g g = {expected} Pa/m (tolerance 1 %)"
        );
    }
}

#[test]
fn falling_particle_reaches_schiller_naumann_terminal_velocity() {
    let mut s = scenario();
    s.species[0].diameter = 100e-6;
    s.container.width = 0.01;
    s.container.height = 0.3;
    s.gas.enabled = true;
    // a big cell and a thick slab: much still air around one particle
    s.gas.cell_size = Some(0.005);
    s.gas.slab_thickness = Some(0.01);
    s.gas.every = 20;
    // no contact happens in free fall: soft springs allow a longer step
    s.contact.particle.k_n = 2.5;
    s.contact.particle.k_t = 2.5;
    s.contact.wall.k_n = 2.5;
    s.contact.wall.k_t = 2.5;
    let m = model(&s);
    let g = m.gas.unwrap();
    let v_t = terminal_velocity(100e-6, 2500.0, &g);
    let mut sim = Simulation::new(
        m.clone(),
        Box::new(CpuEngine::new(
            &m,
            vec![particle(0.005, 0.29, 0.0, 0.0, &m)],
            &NATIVE,
        )),
    );
    let steps = (0.35 / m.delta_t) as u64;
    sim.advance(steps).unwrap();
    let p = sim.engine.particles()[0];
    let cells = sim.engine.gas().unwrap().cells;
    let (idx, w) = vibrobed::cpu::gas::stencil(&g, p.pos[0], p.pos[1]);
    let u_gas: f64 = (0..4)
        .map(|k| w[k] as f64 * cells[idx[k]].u[1] as f64)
        .sum();
    let slip = u_gas - p.vel[1] as f64;
    println!(
        "after 0.35 s: v = {:.5} m/s, gas there {u_gas:+.5} m/s, slip {slip:.5} m/s; Schiller–Naumann {v_t:.5} m/s ({:+.2} %)",
        -p.vel[1],
        100.0 * (slip / v_t - 1.0)
    );
    assert!(
        (0.54..0.57).contains(&v_t),
        "terminal velocity of 100 µm glass {v_t} (SPEC: 0.553 m/s)"
    );
    assert!(
        rel(slip, v_t) < 0.03,
        "slip {slip} m/s vs terminal velocity {v_t} m/s (tolerance 3 %)"
    );
}

#[test]
fn every_gas_update_leaves_continuity_within_tolerance() {
    let mut m = vibrobed::app::bench::mixture_a(1000, true);
    m.scenario.gas.enabled = true;
    let m = model(&m.scenario);
    let tol = m.scenario.gas.tolerance as f32;
    let mut engine = CpuEngine::new(&m, vibrobed::app::bench::packed_fill(&m), &NATIVE);
    let sim = Simulation::new(m.clone(), Box::new(CpuEngine::new(&m, vec![], &NATIVE)));
    let (mut worst, mut worst_flux, mut updates) = (0.0f32, 0.0f32, 0);
    for k in 0..6000u64 {
        engine.advance(&[sim.frame_at(k)]).unwrap();
        if k % m.scenario.gas.every as u64 == 0 {
            let g = engine.state.gas.as_ref().unwrap();
            worst = worst.max(g.residual);
            worst_flux = worst_flux.max(g.flux_residual);
            updates += 1;
        }
    }
    println!("{updates} gas updates: largest residual {worst:.3e} 1/s (flux form {worst_flux:.3e} 1/s), tolerance {tol:e} 1/s");
    assert!(
        worst < tol,
        "continuity residual {worst} 1/s above the tolerance {tol}"
    );
    assert!(
        worst_flux < 2.0 * tol,
        "flux-form residual {worst_flux} 1/s disagrees with the solver's"
    );
}

/// Mixture A with air (30 Hz, Γ = 3.5): while the bed flies, the gap under it grows and the
/// air drawn in through the bed leaves the pressure under it below ambient. Darcy's estimate:
/// Δp ≈ 150 μ_g (1 − ε)²/(ε³ d²) · H · v_gap = 4.1e4 Pa·s/m² × 9 mm × ~0.1 m/s (about Aω/2,
/// Aω = 0.18 m/s) ≈ 37 Pa, a fifth of the bed's weight per area W/A = 194 Pa. Most flights are
/// long (0.75–0.8 period); now and then one is a short hop (0.35 period, its gap opening slower).
/// Asserted: the longest flight's dip below −0.1 W/A, half the estimate, and every flight's
/// below −0.05 W/A. A drag 10× too weak leaves a tenth of the dip. Mutation-checked: β × 0.1
/// (beta_over_solid) fails with "flight 0: pressure under the bed -3.70 Pa" (all four flights
/// −3.7 to −4.9 Pa, where the sound drag gives −21.5 to −46.3 Pa).
#[test]
fn pressure_under_the_bed_falls_below_ambient_in_each_flight() {
    let s = vibrobed::host::scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/mixture-a.toml"
    )))
    .unwrap();
    assert!(s.gas.enabled, "mixture-a.toml has the air on");
    let m = model(&s);
    let g = m.gas.unwrap();
    let nx = g.nx as usize;
    let mut sim = Simulation::cpu(m.clone(), vibrobed::sim::fill::fill(&m).unwrap(), &NATIVE);
    sim.settle().unwrap();
    let weight: f64 = sim
        .engine
        .particles()
        .iter()
        .map(|p| m.masses[p.species as usize] * g.gravity as f64)
        .sum();
    let w_area = weight / (s.container.width * g.slab as f64);
    let (longest_below, each_below) = (-0.1 * w_area, -0.05 * w_area);
    let period = 1.0 / s.vibration.frequency;
    let per_sample = ((period / 40.0) / m.delta_t) as u64;
    // four periods after two to get going, sampled 40 times a period: each flight's lowest
    // pressure under the bed (those under way at the first sample or the last left out)
    sim.advance((2.0 * period / m.delta_t) as u64).unwrap();
    let (rho, hz, nz) = (g.density as f64, g.h[1] as f64, g.nz as f64);
    let mut flights = Vec::new();
    let mut flight: Option<(usize, f64)> = None;
    for k in 0..160 {
        sim.advance(per_sample).unwrap();
        let on_base: f64 = sim.engine.forces().iter().map(|f| f.base_fz as f64).sum();
        // the air column alone: ρ_g (g + a) Δz between the bottom and the top row
        let a = sim.frame_at(sim.step).base_az as f64;
        let column = rho * (g.gravity as f64 + a) * (nz - 1.0) * hz;
        let p = pressure_under_bed(&sim.engine.gas().unwrap().cells, nx) - column;
        flight = match (flight, on_base == 0.0) {
            (None, true) => Some((if k == 0 { usize::MAX } else { 0 }, p)),
            (Some((n, low)), true) => Some((n.saturating_add(1), low.min(p))),
            (Some((n, low)), false) => {
                if n != usize::MAX {
                    flights.push((n + 1, low));
                }
                None
            }
            (None, false) => None,
        };
    }
    for (k, &(samples, lowest)) in flights.iter().enumerate() {
        println!(
            "flight {k}: {samples} samples ({:.2} periods), lowest pressure under the bed {lowest:.2} Pa beside the air \
             column's ({:.3} W/A, W/A = {w_area:.1} Pa; asserted below {each_below:.1} Pa = -0.05 W/A, and the longest \
             flight's below {longest_below:.1} Pa = -0.1 W/A)",
            samples as f64 / 40.0,
            lowest / w_area
        );
    }
    assert!(
        flights.len() >= 2,
        "{} flights in four periods",
        flights.len()
    );
    for (k, &(_, lowest)) in flights.iter().enumerate() {
        assert!(
            lowest < each_below,
            "flight {k}: pressure under the bed {lowest:.2} Pa beside the air column's (expected below -0.05 W/A = {each_below:.1} Pa)"
        );
    }
    let (samples, lowest) = flights.iter().copied().max_by_key(|f| f.0).unwrap();
    assert!(
        lowest < longest_below,
        "the longest flight ({samples} samples): pressure under the bed {lowest:.2} Pa (expected below -0.1 W/A = {longest_below:.1} Pa)"
    );
}

#[test]
fn a_gas_of_vanishing_viscosity_and_density_moves_the_bed_exactly_as_vacuum() {
    let load = |f: &str| {
        vibrobed::host::scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(f))
            .unwrap()
    };
    let (mut air_off, vacuum) = (
        load("scenarios/mixture-a.toml"),
        load("scenarios/mixture-a-vacuum.toml"),
    );
    // the gas on, every gas pass running, but its forces far below an f32 ulp of the rest
    assert!(air_off.gas.enabled);
    air_off.gas.viscosity = 1e-15;
    air_off.gas.density = 1e-15;
    let run = |s: &vibrobed::common::scenario::Scenario| {
        let m = model(s);
        let mut sim = Simulation::cpu(m.clone(), vibrobed::app::bench::packed_fill(&m), &NATIVE);
        sim.advance(3000).unwrap();
        let gas = sim.engine.gas().map(|g| {
            g.cells
                .iter()
                .map(|c| (c.eps as f64, c.p.abs() as f64))
                .fold((1.0f64, 0.0f64), |a, b| (a.0.min(b.0), a.1.max(b.1)))
        });
        (
            bytemuck::cast_slice::<Particle, u8>(&sim.engine.particles()).to_vec(),
            gas,
        )
    };
    let ((air, gas), (vac, none)) = (run(&air_off), run(&vacuum));
    let (eps_min, p_max) = gas.expect("the gas grid runs");
    println!(
        "the gas ran: smallest ε {eps_min:.3}, largest |p| {p_max:.3e} Pa; particles identical: {}",
        air == vac
    );
    assert!(none.is_none(), "no gas grid in vacuum");
    assert!(eps_min < 0.6, "the gas saw the bed (smallest ε {eps_min})");
    assert!(air == vac, "a vanishing gas changed the bed");
}

/// Ergun's superficial velocity at which the drag carries the buoyant weight of a bed of void
/// fraction `eps`, m/s.
fn minimum_fluidisation(eps: f64, d: f64, rho_s: f64) -> f64 {
    let (mu, rho, g) = (1.8e-5, 1.2, 9.8);
    let (a, b) = (
        150.0 * mu * (1.0 - eps).powi(2) / (eps.powi(3) * d * d),
        1.75 * rho * (1.0 - eps) / (eps.powi(3) * d),
    );
    let weight = (1.0 - eps) * (rho_s - rho) * g;
    (-a + (a * a + 4.0 * b * weight).sqrt()) / (2.0 * b)
}

/// Air forced up through a settled bed of 400 glass particles. Ergun at the bed's mean void
/// fraction puts minimum fluidisation at U_mf,E; the bed's own U_mf lies above it (its loose
/// surface layer weighs on the bed but feels little drag, and the wall columns are looser), so
/// it is found from the bed itself: the gas's pressure drop across the fixed bed at 0.5 U_mf,E,
/// scaled by Ergun's form in U, reaches the bed's buoyant weight per area W/A at U_mf. The
/// drag itself is held to Ergun in the fixed bed's interior (cells wholly in the bed, each
/// row pair at its own ε) within 10 %, the spread its columns' ε (0.41–0.47) allows: Darcy
/// through the columns side by side is 11 % below Ergun at their mean. At 0.9 U_mf the bed
/// stays put (height within 0.5 %; just above U_mf it expands ~2 %), the base carrying what
/// the gas does not (Ergun: ≈ 11 % of W; asserted > 5 %), the two together its weight within
/// 2 % of W (a drag on the particles 10 % off leaves 9 % over or missing); at 1.1 U_mf it
/// lifts, rising by > 5 % in 0.05 s. Mutation-checked: the gas's force on the particles ×1.4
/// (gas_force_one) fails with "at 0.9 U_mf the bed height changed 3.11 %"; ×0.6 with "at 1.1
/// U_mf the bed rose only -0.07 %"; ×1.1 with "0.969 in all"; ×0.9 with "1.041 in all"; β ×1.4
/// (beta_over_solid) with "the fixed bed's pressure drop 52.2 Pa against Ergun's 38.3 Pa".
#[test]
fn bed_lifts_above_minimum_fluidisation_and_stays_below() {
    let mut s = scenario();
    s.container.width = 0.01;
    s.container.height = 0.06;
    s.container.lid = false;
    s.particles.count = 400;
    s.gas.enabled = true;
    s.gas.cell_size = Some(0.002);
    let m = model(&s);
    let clock = Simulation::new(m.clone(), Box::new(CpuEngine::new(&m, vec![], &NATIVE)));
    let mut settle = Simulation::cpu(m.clone(), vibrobed::sim::fill::fill(&m).unwrap(), &NATIVE);
    settle.settle().unwrap();
    let start = settle.engine.particles();
    let height =
        |p: &[Particle]| 2.0 * p.iter().map(|q| q.pos[1] as f64).sum::<f64>() / p.len() as f64;
    let h0 = height(&start);
    let (rho_s, rho, g_acc, d) = (2500.0, 1.2, 9.8, 500e-6);
    // the buoyant weight per area of the slab
    let volume: f64 = start
        .iter()
        .map(|q| 4.0 / 3.0 * std::f64::consts::PI * (q.radius as f64).powi(3))
        .sum();
    let gp = m.gas.unwrap();
    let (nx, nz, hz) = (gp.nx as usize, gp.nz as usize, gp.h[1] as f64);
    let weight = volume * (rho_s - rho) * g_acc;
    let w_area = weight / (s.container.width * gp.slab as f64);
    // rows of cells wholly inside the bed (below its top layer)
    let rows = ((h0 - d) / hz) as usize;
    // Ergun's −dp/dz at void fraction e and superficial speed u, Pa/m
    let ergun = |e: f64, u: f64| {
        150.0 * 1.8e-5 * (1.0 - e).powi(2) * u / (e.powi(3) * d * d)
            + 1.75 * rho * (1.0 - e) * u * u / (e.powi(3) * d)
    };
    // runs at superficial speed u for t seconds: (the engine at the end, the base's force
    // over W and the pressure drop across the bed over W/A, each averaged over the second half)
    let run = |u: f64, t: f64| {
        let mut engine = CpuEngine::new(&m, start.clone(), &NATIVE);
        engine.state.gas.as_mut().unwrap().g.inflow = u as f32;
        let steps = (t / m.delta_t) as u64;
        let frames: Vec<BaseFrame> = (0..steps).map(|k| clock.frame_at(k)).collect();
        let chunks = frames.len().div_ceil(256);
        let (mut base, mut dp, mut n) = (0.0, 0.0, 0);
        for (k, chunk) in frames.chunks(256).enumerate() {
            engine.advance(chunk).unwrap();
            if 2 * k >= chunks {
                let g = engine.state.gas.as_ref().unwrap();
                let row =
                    |j: usize| (0..nx).map(|i| g.p[j * nx + i] as f64).sum::<f64>() / nx as f64;
                // the base's pressure from the bottom two rows; the top row's less the air
                // column between them
                let column = rho * g_acc * (nz - 1) as f64 * hz;
                dp += (1.5 * row(0) - 0.5 * row(1) - row(nz - 1) - column) / w_area;
                base += engine
                    .state
                    .forces
                    .iter()
                    .map(|f| f.base_fz as f64)
                    .sum::<f64>()
                    / weight;
                n += 1;
            }
        }
        (engine, base / n as f64, dp / n as f64)
    };
    // the fixed bed at half Ergun's minimum fluidisation
    let mut probe = CpuEngine::new(&m, start.clone(), &NATIVE);
    probe.advance(&[BaseFrame::default()]).unwrap();
    let g = probe.state.gas.as_ref().unwrap();
    let eps: f64 = (0..rows * nx).map(|c| g.eps[c] as f64).sum::<f64>() / (rows * nx) as f64;
    let u_e = minimum_fluidisation(eps, d, rho_s);
    let u_a = 0.5 * u_e;
    let (fixed, _, dp_a) = run(u_a, 0.01);
    let g = fixed.state.gas.as_ref().unwrap();
    let row_p = |j: usize| (0..nx).map(|i| g.p[j * nx + i] as f64).sum::<f64>() / nx as f64;
    let row_eps = |j: usize| (0..nx).map(|i| g.eps[j * nx + i] as f64).sum::<f64>() / nx as f64;
    let measured = row_p(0) - row_p(rows - 1);
    let expected: f64 = (0..rows - 1)
        .map(|j| (ergun(0.5 * (row_eps(j) + row_eps(j + 1)), u_a) + rho * g_acc) * hz)
        .sum();
    println!(
        "ε = {eps:.3} in rows 0..{rows}, U_mf,E = {u_e:.4} m/s; fixed bed at {u_a:.4} m/s: \
         Δp over rows 0..{} {measured:.3} Pa, Ergun at their ε {expected:.3} Pa ({:+.2} %, tolerance 10 %)",
        rows - 1,
        100.0 * (measured / expected - 1.0)
    );
    assert!(
        rel(measured, expected) < 0.10,
        "the fixed bed's pressure drop {measured} Pa against Ergun's {expected} Pa (tolerance 10 %)"
    );
    // the bed's own minimum fluidisation: Ergun's form a U + b U² scaled to the bed's Δp
    let (a, b) = (
        150.0 * 1.8e-5 * (1.0 - eps).powi(2) / (eps.powi(3) * d * d),
        1.75 * rho * (1.0 - eps) / (eps.powi(3) * d),
    );
    let target = (a * u_a + b * u_a * u_a) / dp_a;
    let u_mf = (-a + (a * a + 4.0 * b * target).sqrt()) / (2.0 * b);
    println!(
        "the fixed bed's Δp at {u_a:.4} m/s is {dp_a:.3} of W/A = {w_area:.1} Pa: the bed's U_mf = {u_mf:.4} m/s ({:.3} U_mf,E)",
        u_mf / u_e
    );
    for factor in [0.9, 1.1] {
        let (engine, base, dp) = run(factor * u_mf, 0.05);
        let h = height(&engine.state.particles);
        let rise = h / h0 - 1.0;
        println!(
            "at {factor} U_mf: the bed's height {h0:.5e} → {h:.5e} m ({:+.2} %), the base carries {base:.3} of W, \
             the gas's Δp {dp:.3} of W/A ({:.3} in all)",
            100.0 * rise,
            base + dp
        );
        if factor < 1.0 {
            assert!(
                rise.abs() < 0.005,
                "at {factor} U_mf the bed height changed {:.2} % (tolerance 0.5 %)",
                100.0 * rise
            );
            assert!(
                base > 0.05,
                "at {factor} U_mf the base carries {base:.3} of W (Ergun: about 0.11, asserted > 0.05)"
            );
            // the bed at rest: what the gas loses to it and the base carry its weight
            assert!(
                (base + dp - 1.0).abs() < 0.02,
                "at {factor} U_mf the base carries {base:.3} of W and the gas {dp:.3}: {:.3} in all (tolerance 0.02)",
                base + dp
            );
        } else {
            assert!(
                rise > 0.05,
                "at {factor} U_mf the bed rose only {:.2} % (asserted > 5 %)",
                100.0 * rise
            );
        }
    }
}

/// The drag shares' twelve-lane split (one AVX-512 vector where the build has it) gives the
/// scalar split's bits for every kind of value: random bit patterns (NaN, infinities,
/// subnormals, any magnitude), exact halves and their neighbours, zeros, and values beyond the
/// clamp.
#[test]
fn the_twelve_lane_fixed_point_split_is_the_scalar_one_lane_by_lane() {
    use vibrobed::common::gas::{split_fixed, split_fixed_12, DRAG_SPLIT};
    let mut rng = vibrobed::common::rng::Rng::new(7);
    let mut next = || (rng.next_u64() >> 32) as u32;
    let scales = [1.0f32, 3.0e7, 1.0e-3, DRAG_SPLIT];
    let mut values = vec![
        0.0f32,
        -0.0,
        f32::NAN,
        f32::INFINITY,
        -f32::INFINITY,
        1.0e30,
        -1.0e30,
    ];
    for k in -20_000..20_000 {
        // exact halves of the low word and the floats either side of them
        let h = k as f32 * 0.5;
        values.extend([
            h,
            f32::from_bits(h.to_bits() + 1),
            f32::from_bits(h.to_bits().max(1) - 1),
        ]);
        values.push(k as f32 * DRAG_SPLIT + 0.5);
    }
    for _ in 0..200_000 {
        values.push(f32::from_bits(next()));
        values.push((next() as f32 / u32::MAX as f32 - 0.5) * 1.0e7);
    }
    let (mut lanes, mut differ) = (0usize, 0usize);
    for &scale in &scales {
        for chunk in values.chunks(12) {
            let mut x = [0.0f32; 12];
            x[..chunk.len()].copy_from_slice(chunk);
            let (hi, lo) = split_fixed_12(&x, scale);
            for m in 0..12 {
                lanes += 1;
                if (hi[m], lo[m]) != split_fixed(x[m], scale) {
                    differ += 1;
                    if differ < 5 {
                        eprintln!(
                            "x = {:e} (scale {scale:e}): {:?} against {:?}",
                            x[m],
                            (hi[m], lo[m]),
                            split_fixed(x[m], scale)
                        );
                    }
                }
            }
        }
    }
    println!("{lanes} lanes compared, {differ} differ (tolerance: none)");
    assert_eq!(differ, 0);
}

/// The pressure sweeps and residuals on the grid split by colour (vectors of cells) give the
/// reference sweeps' bits, cell by cell and sweep by sweep: grids odd and even in width, one
/// cell wide or high, coefficients of any size (nonzero and infinite ones where a neighbour is
/// missing, which must not count), cells with a zero, negative or NaN diagonal (never swept),
/// and a NaN or infinite pressure.
#[test]
fn the_colour_split_sweeps_are_the_reference_sweeps_bit_for_bit() {
    use vibrobed::common::gas::{GasParams, OMEGA_SOR};
    use vibrobed::cpu::gas::{gas_residual, gas_sweep, ColourGrid};
    let mut rng = vibrobed::common::rng::Rng::new(11);
    let mut uniform = || rng.uniform() as f32;
    let shapes = [
        (13, 25),
        (12, 7),
        (1, 5),
        (6, 1),
        (17, 9),
        (50, 100),
        (2, 2),
    ];
    let (mut cells, mut differ, mut residuals) = (0usize, 0usize, 0usize);
    for (trial, &(nx, nz)) in shapes.iter().cycle().take(3 * shapes.len()).enumerate() {
        let g = GasParams {
            nx,
            nz,
            omega_sor: OMEGA_SOR,
            ..Default::default()
        };
        let mut reference = GasState::new(g);
        for c in 0..g.n_cells() {
            let mut a: [f32; 4] = std::array::from_fn(|_| (uniform() * 3.0).exp2() * 1.0e6);
            // now and then an infinite one: where the neighbour is missing it must not count
            a[(c + trial) % 4] *= if (c * 13 + trial) % 29 == 0 {
                f32::INFINITY
            } else {
                1.0
            };
            let extra = uniform() * 1.0e6;
            let diag = match (c * 7 + trial) % 23 {
                0 => 0.0,
                1 => -a[0],
                2 if trial % 3 == 2 => f32::NAN,
                _ => a.iter().sum::<f32>() + extra,
            };
            reference.coef[c] = [a[0], a[1], a[2], a[3], diag];
            reference.rhs[c] = (uniform() - 0.5) * 1.0e3;
            reference.p[c] = (uniform() - 0.5) * 10.0;
        }
        if trial % 3 == 1 {
            reference.p[g.n_cells() / 2] = f32::NAN;
            reference.p[0] = f32::INFINITY;
        }
        let mut split = ColourGrid::default();
        // the split grid's pressures, unpacked after each half-sweep (every cell written)
        let mut fast = GasState::new(g);
        split.pack(&g, &reference);
        for sweep in 0..24 {
            gas_sweep(&g, &mut reference, sweep % 2);
            split.half_sweep(sweep % 2, g.omega_sor);
            split.unpack(&mut fast);
            for (c, (a, b)) in reference.p.iter().zip(&fast.p).enumerate() {
                cells += 1;
                if a.to_bits() != b.to_bits() {
                    differ += 1;
                    if differ < 5 {
                        eprintln!("{nx} x {nz}, sweep {sweep}, cell {c}: {a:e} against {b:e}");
                    }
                }
            }
            let (r, s) = (gas_residual(&g, &reference), split.residual());
            residuals += 1;
            if r.to_bits() != s.to_bits() {
                differ += 1;
                eprintln!("{nx} x {nz}, sweep {sweep}: residual {r:e} against {s:e}");
            }
        }
    }
    println!(
        "{cells} cell updates and {residuals} residuals compared, {differ} differ (tolerance: none)"
    );
    assert_eq!(differ, 0);
}
