//! What the native host lends the core's CPU engine: the engine keeps the workers it was made
//! with through a restore (a resume puts a checkpoint's state in place, and a state read from
//! a file has no workers lent: it would otherwise go on alone, as fast as one thread), and the
//! workers change how fast a bed goes, never where it goes.

use std::sync::atomic::{AtomicUsize, Ordering};
use vibrobed::common::layout::{BaseFrame, Particle};
use vibrobed::common::model::Model;
use vibrobed::cpu::engine::{CpuEngine, Engine};
use vibrobed::cpu::workers::{Alone, Workers};
use vibrobed::cpu::CpuState;
use vibrobed::host::cpu::NATIVE;
use vibrobed::sim::fill::fill;

/// The host's pool for a pass's runs, counted; one thread as far as the engine asks (so that
/// it runs the serial step, whose passes split a large bed into runs), no team.
struct Counted {
    runs: AtomicUsize,
}

impl Workers for Counted {
    fn threads(&self) -> usize {
        1
    }
    fn each(&self, runs: usize, f: &(dyn Fn(usize) + Sync)) {
        self.runs.fetch_add(runs, Ordering::Relaxed);
        NATIVE.each(runs, f);
    }
    fn team(&self, _: &mut CpuState, _: &[BaseFrame]) -> Option<Option<usize>> {
        None
    }
    fn now(&self) -> Option<f64> {
        NATIVE.now()
    }
}

/// Mixture A with air, widened to 4000 particles: above the size from which a pass splits into
/// runs.
fn bed() -> (Model, Vec<Particle>) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/mixture-a.toml");
    let mut s = vibrobed::host::scenario::load(&path).unwrap();
    s.container.width *= 4.0;
    s.particles.count *= 4;
    let model = Model::new(&s);
    let particles = fill(&model).unwrap();
    (model, particles)
}

#[test]
fn a_cpu_engine_keeps_its_workers_through_a_restore_and_they_change_no_byte() {
    let (model, particles) = bed();
    let frames: Vec<BaseFrame> = (0..40).map(|k| model.frame(k)).collect();
    let counted: &'static Counted = Box::leak(Box::new(Counted {
        runs: AtomicUsize::new(0),
    }));
    let mut engine = CpuEngine::new(&model, particles.clone(), counted);
    // the engine's state as a checkpoint gives it back: io/checkpoint.rs builds it with
    // CpuState::new, which lends it no workers
    let mut read = engine.state();
    read.workers = CpuState::new(model.params, Vec::new(), Vec::new()).workers;
    assert_eq!(read.workers.threads(), 1);
    assert!(read.workers.now().is_none());
    engine.restore(&read);
    engine.advance(&frames).unwrap();
    let runs = counted.runs.load(Ordering::Relaxed);
    println!(
        "{} particles, {} steps after a restore: {runs} runs on the engine's workers",
        particles.len(),
        frames.len()
    );
    assert!(
        runs > 0,
        "after a restore the engine ran on no workers of its own"
    );
    // the same steps on the calling thread alone: the same bytes
    let mut alone = CpuEngine::new(&model, particles, &Alone);
    alone.advance(&frames).unwrap();
    let (a, b) = (engine.particles(), alone.particles());
    assert!(
        bytemuck::cast_slice::<Particle, u8>(&a) == bytemuck::cast_slice::<Particle, u8>(&b),
        "the workers changed the bed"
    );
}
