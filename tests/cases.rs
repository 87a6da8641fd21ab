//! Every scenario of the paper's cases, run briefly on the CPU backend: it stays physical.

mod common;

use vibrobed::host::cpu::NATIVE;
use vibrobed::measure::diagnostics::{kinetic_energy, max_overlap};
use vibrobed::measure::health::segment_distance;
use vibrobed::sim::Simulation;

/// Each shipped scenario, after a short settling (0.02 s), shaken for one base period (at
/// least 0.02 s): no particle lost, every centre inside the container, no particle into a wall
/// (base, sides, lid, partitions) by 0.05 of its diameter (r − its distance to each wall
/// segment; sound runs stay near 1–2 %), no pair overlapping by 0.05 d_min, and the kinetic
/// energy (translation and spin) below what the bed had as the shaking started, plus what it
/// lost in height, plus ½ M (2Aω)², the whole bed moving at twice the base's peak speed
/// (sound runs: 0.03–0.52 of that bound). Mutation-checked: the wall contact seen only within
/// 0.85 of the radius (`let r = me.radius * 0.85` in for_each_wall_contact) fails with
/// "particle 0 ... overlaps wall 0 by 7.7 % of its diameter" (the old 0.05 r margin on the
/// centres, and the health check's 10 %, let it pass); velocities gaining 1e-4 a step in the
/// integrator fail with "kinetic energy 1.97e-5 J = 1.626 of the bound".
#[test]
fn every_scenario_runs_briefly_and_stays_physical() {
    let files = common::shipped_scenarios();
    assert!(
        files.len() >= 26,
        "expected the paper's cases and their vacuum twins, found {}",
        files.len()
    );
    for path in files {
        let mut s = vibrobed::host::scenario::load(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        s.settle.max_time = 0.02;
        let model = vibrobed::common::model::Model::new(&s);
        let mut sim = Simulation::cpu(
            model.clone(),
            vibrobed::sim::fill::fill(&model).unwrap(),
            &NATIVE,
        );
        sim.settle().unwrap();
        // the bed's energy as the shaking starts: kinetic and potential (above the base)
        let energy = |sim: &mut Simulation| {
            let p = sim.engine.particles();
            let base = sim.frame_at(sim.step).base_z as f64;
            let potential: f64 = p
                .iter()
                .map(|q| model.masses[q.species as usize] * 9.8 * (q.centre()[1] - base))
                .sum();
            (kinetic_energy(&model, &p), potential)
        };
        let (ke0, pe0) = energy(&mut sim);
        let shaken = (1.0 / s.vibration.frequency).max(0.02);
        sim.advance((shaken / model.delta_t).ceil() as u64)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let p = sim.engine.particles();
        let base = sim.frame_at(sim.step).base_z as f64;
        let (w, h) = (s.container.width, s.container.height);
        let d_min = s
            .species
            .iter()
            .map(|x| x.diameter)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(
            p.len(),
            s.particles.count as usize,
            "{name}: particles lost"
        );
        let mut wall_overlap = 0.0f64;
        for (i, q) in p.iter().enumerate() {
            let c = q.centre();
            let r = q.radius as f64;
            let at = [c[0], c[1] - base];
            let inside = (0.0..=w).contains(&at[0]) && (0.0..=h).contains(&at[1]);
            assert!(
                inside,
                "{name}: particle {i} at {c:?} is outside the container"
            );
            for (k, wall) in model.walls.iter().enumerate() {
                let overlap = (r - segment_distance(at, wall.a, wall.b)) / (2.0 * r);
                wall_overlap = wall_overlap.max(overlap);
                assert!(
                    overlap < 0.05,
                    "{name}: particle {i} at {at:?} overlaps wall {k} by {:.1} % of its diameter (limit 5 %)",
                    100.0 * overlap
                );
            }
        }
        let overlap = max_overlap(&p) / d_min;
        let (ke, pe) = energy(&mut sim);
        // what it brought from settling and gained falling, and a base period's driving: the
        // whole bed moving at twice the base's peak speed
        let mass: f64 = p.iter().map(|q| model.masses[q.species as usize]).sum();
        let drive = 0.5 * mass * (2.0 * model.amplitude * model.omega).powi(2);
        let bound = ke0 + (pe0 - pe).max(0.0) + drive;
        println!(
            "{name}: {} particles, {:.3} s shaken, max overlap {:.3} % of d, into a wall {:.3} % of d (limits 5 %), \
             kinetic energy {ke:.3e} J = {:.3} of the bound {bound:.3e} J ({ke0:.2e} + {:.2e} fallen + {drive:.2e} driven)",
            p.len(),
            shaken,
            100.0 * overlap,
            100.0 * wall_overlap,
            ke / bound,
            (pe0 - pe).max(0.0)
        );
        assert!(overlap < 0.05, "{name}: overlap {overlap} d (limit 0.05 d)");
        assert!(
            ke.is_finite() && ke < bound,
            "{name}: kinetic energy {ke:e} J = {:.3} of the bound {bound:e} J",
            ke / bound
        );
    }
}
