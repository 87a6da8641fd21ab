//! Every scenario of the paper's cases, run briefly on the CPU backend: it stays physical.

mod common;

use vibrobed::diagnostics::{kinetic_energy, max_overlap};
use vibrobed::scenario::Scenario;
use vibrobed::sim::Simulation;

#[test]
fn every_scenario_runs_briefly_and_stays_physical() {
    let files = common::shipped_scenarios();
    assert!(
        files.len() >= 26,
        "expected the paper's cases and their vacuum twins, found {}",
        files.len()
    );
    for path in files {
        let mut s = Scenario::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        s.settle.max_time = 0.02;
        let model = vibrobed::model::Model::new(&s);
        let mut sim = Simulation::cpu(model.clone(), vibrobed::fill::fill(&model).unwrap());
        sim.settle().unwrap();
        sim.advance((0.02 / model.delta_t) as u64)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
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
            "{}: particles lost",
            path.display()
        );
        for (i, q) in p.iter().enumerate() {
            let c = q.centre();
            let r = q.radius as f64;
            let inside = c[0] > -0.05 * r
                && c[0] < w + 0.05 * r
                && c[1] - base > -0.05 * r
                && c[1] - base < h + 0.05 * r;
            assert!(
                inside,
                "{}: particle {i} at {c:?} is outside the container",
                path.display()
            );
        }
        let overlap = max_overlap(&p) / d_min;
        let ke = kinetic_energy(&model, &p);
        println!(
            "{}: {} particles, max overlap {:.3} % of d, kinetic energy {ke:.3e} J",
            path.file_name().unwrap().to_string_lossy(),
            p.len(),
            100.0 * overlap
        );
        assert!(
            overlap < 0.05,
            "{}: overlap {overlap} d (limit 0.05 d)",
            path.display()
        );
        assert!(ke.is_finite(), "{}: kinetic energy {ke}", path.display());
    }
}
