//! Whole beds: the settled Mixture A bed, energy bookkeeping, determinism.

mod common;
use common::*;
use vibrobed::app::bench::{mixture_a, packed_fill};
use vibrobed::common::layout::{Particle, Slot, EMPTY, MAX_SLOTS, WALL_ID};
use vibrobed::common::model::Model;
use vibrobed::common::rng::Rng;
use vibrobed::host::cpu::NATIVE;
use vibrobed::measure::diagnostics::{area_fraction, kinetic_energy, max_overlap, series_row};
use vibrobed::sim::fill::fill;
use vibrobed::sim::Simulation;

/// Settles `model`'s bed and averages the base force over 20 ms, sampled every step.
fn settled(model: &Model) -> (Simulation, f64, f64) {
    let mut sim = Simulation::cpu(model.clone(), fill(model).unwrap(), &NATIVE);
    let settle = sim.settle().unwrap();
    let steps = (0.02 / model.delta_t) as u64;
    let mut sum = 0.0;
    for _ in 0..steps {
        sim.advance(1).unwrap();
        sum += sim
            .engine
            .forces()
            .iter()
            .map(|f| f.base_fz as f64)
            .sum::<f64>();
    }
    (sim, settle, sum / steps as f64)
}

#[test]
fn settled_bed_base_carries_weight_and_packs_at_area_fraction() {
    let model = mixture_a(1000, false);
    let d = model.d_max();
    let weight = model.total_mass() * 9.8;
    let (mut sim, settle, base) = settled(&model);
    let p = sim.engine.particles();
    let row = series_row(&model, 0.0, 0.0, &p, &sim.engine.forces());
    let w = model.scenario.container.width;
    let phi = area_fraction(
        &p,
        3.0 * d,
        w - 3.0 * d,
        3.0 * d,
        row.bed_height - 3.0 * d,
        20,
    );
    let overlap = max_overlap(&p) / d;
    println!(
        "Mixture A settled in {settle:.3} s; base force {base:.5e} N vs weight {weight:.5e} N ({:+.3} %, \
         the rest hangs on the frictional side walls); interior area fraction {phi:.4}; bed height {:.4e} m; \
         max overlap {:.4} % of d",
        100.0 * (base / weight - 1.0),
        row.bed_height,
        100.0 * overlap
    );
    // frictional side walls hold a small share (Janssen): 1.4 % for the dense fill
    assert!(
        rel(base, weight) < 0.02,
        "base carries {base} N of a {weight} N bed (tolerance 2 %)"
    );
    // the dense fill settles close to the hexagonal packing (0.907)
    assert!(
        (0.78..=0.90).contains(&phi),
        "interior area fraction {phi} outside 0.78–0.90"
    );
    assert!(overlap < 0.01, "max overlap {overlap} d (limit 0.01 d)");

    // without tangential forces at the side walls nothing but the base can hold the bed up
    let mut s = model.scenario.clone();
    s.contact.wall.friction = 0.0;
    s.contact.wall.delta_r = Some(0.0);
    let (_, _, base) = settled(&common::model(&s));
    println!(
        "frictionless side walls: base force {base:.6e} N vs weight {weight:.6e} N ({:+.2e})",
        base / weight - 1.0
    );
    assert!(
        rel(base, weight) < 1e-3,
        "base carries {base} N of a {weight} N bed (tolerance 0.1 %)"
    );
}

/// Elastic energy of the normal and tangential springs: pairs are seen from both sides.
fn elastic_energy(m: &Model, p: &[Particle], slots: &[Slot]) -> f64 {
    let (kp, kw) = (m.params.particle, m.params.wall);
    let mut e = 0.0;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let d = ((p[i].pos[0] - p[j].pos[0]) as f64).hypot((p[i].pos[1] - p[j].pos[1]) as f64);
            let o = (p[i].radius + p[j].radius) as f64 - d;
            if o > 0.0 {
                e += 0.5 * kp.k_n as f64 * o * o;
            }
        }
        for w in &m.walls {
            let q = vibrobed::cpu::law::closest_on_segment(p[i].pos, w.a, w.b);
            let o = p[i].radius as f64
                - ((p[i].pos[0] - q[0]) as f64).hypot((p[i].pos[1] - q[1]) as f64);
            if o > 0.0 {
                e += 0.5 * kw.k_n as f64 * o * o;
            }
        }
        for s in &slots[i * MAX_SLOTS..(i + 1) * MAX_SLOTS] {
            if s.partner == EMPTY {
                break;
            }
            let (k, share) = if s.partner >= WALL_ID {
                (kw.k_t, 1.0)
            } else {
                (kp.k_t, 0.5)
            };
            e += share * 0.5 * k as f64 * (s.delta_t as f64).powi(2);
        }
    }
    e
}

/// A granular gas in the closed cell without gravity: `n` particles, random velocities.
fn gas(n: usize, damped: bool) -> Simulation {
    let mut s = scenario();
    s.particles.count = n as u32;
    for law in [&mut s.contact.particle, &mut s.contact.wall] {
        law.damping_ratio = Some(if damped { 0.3 } else { 0.0 });
        law.friction = if damped { 0.3 } else { 0.0 };
        law.delta_r = Some(if damped { 0.36 } else { 0.0 });
        law.rolling_friction = if damped { 0.0005 } else { 0.0 };
    }
    let m = model(&s);
    let mut ps = fill(&m).unwrap();
    let mut rng = Rng::new(3);
    for p in &mut ps {
        p.vel = [
            (rng.uniform() - 0.5) as f32 * 0.4,
            (rng.uniform() - 0.5) as f32 * 0.4,
        ];
        p.omega = if damped {
            (rng.uniform() - 0.5) as f32 * 400.0
        } else {
            0.0
        };
    }
    sim(m, ps, false)
}

/// Total energy at each step: springs at x_n, kinetic with the synchronised velocity
/// (v_{n−½} + v_{n+½})/2 of the leapfrog.
fn energies(mut sim: Simulation, steps: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(steps);
    let m = sim.model.clone();
    let mut prev = sim.engine.particles();
    let mut slots = sim.engine.slots();
    for _ in 0..steps {
        sim.advance(1).unwrap();
        let now = sim.engine.particles();
        let sync: Vec<Particle> = prev
            .iter()
            .zip(&now)
            .map(|(a, b)| Particle {
                vel: [(a.vel[0] + b.vel[0]) / 2.0, (a.vel[1] + b.vel[1]) / 2.0],
                omega: (a.omega + b.omega) / 2.0,
                ..*a
            })
            .collect();
        out.push(kinetic_energy(&m, &sync) + elastic_energy(&m, &prev, &slots));
        slots = sim.engine.slots();
        prev = now;
    }
    out
}

#[test]
fn energy_is_conserved_without_damping_or_friction() {
    let e = energies(gas(200, false), 10_000);
    let e0 = e[0];
    let worst = e.iter().map(|x| (x - e0).abs() / e0).fold(0.0, f64::max);
    println!(
        "undamped gas of 200: E0 = {e0:.6e} J, worst relative drift over 10^4 steps {worst:.3e}"
    );
    assert!(worst < 0.005, "energy drifted by {worst} (tolerance 0.5 %)");
}

#[test]
fn energy_never_rises_with_damping() {
    let e = energies(gas(200, true), 10_000);
    // sampled every 50 steps (about two contact times): the discrete energy of the
    // leapfrog wobbles within a contact by O((ω₀Δt)²) of that contact's energy, which
    // says nothing about dissipation; over a window the damping must win
    let sampled: Vec<f64> = e.iter().step_by(50).copied().collect();
    let worst_rise = sampled
        .windows(2)
        .map(|w| (w[1] - w[0]) / e[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let step_rise = e
        .windows(2)
        .map(|w| (w[1] - w[0]) / e[0])
        .fold(f64::NEG_INFINITY, f64::max);
    println!("largest one-step rise {step_rise:.3e} of E0 (the integrator's wobble)");
    println!(
        "damped gas of 200: E from {:.4e} J to {:.4e} J; largest rise between samples 50 steps apart {worst_rise:.3e} of E0",
        e[0],
        e[e.len() - 1]
    );
    assert!(
        e[e.len() - 1] < 0.9 * e[0],
        "the damped gas lost too little energy"
    );
    assert!(
        worst_rise <= 0.0,
        "energy rose by {worst_rise} of E0 between samples 50 steps apart"
    );
}

fn bytes(p: &[Particle]) -> Vec<u8> {
    bytemuck::cast_slice(p).to_vec()
}

#[test]
fn same_seed_gives_bit_identical_state_on_one_and_two_threads() {
    // 4000 particles: above the size at which the passes go parallel
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let model = mixture_a(4000, true);
            let mut sim = Simulation::cpu(model.clone(), packed_fill(&model), &NATIVE);
            sim.advance(400).unwrap();
            (
                bytes(&sim.engine.particles()),
                bytemuck::cast_slice::<Slot, u8>(&sim.engine.slots()).to_vec(),
            )
        })
    };
    let (p1, s1) = run(1);
    let (p2, s2) = run(2);
    assert!(p1 == p2, "particle states differ between 1 and 2 threads");
    assert!(s1 == s2, "history slots differ between 1 and 2 threads");
}

/// `f` of Mixture A with air, prepared for 0.004 s of shaking, on a pool of `threads` threads.
fn mixture_a_on<R: Send>(threads: usize, f: impl FnOnce(Model) -> R + Send) -> R {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/mixture-a.toml");
        f(vibrobed::app::run::prepare(&path, Some(0.004)).unwrap())
    })
}

/// The CPU engine may move a run between the team and the serial step from one batch to the
/// next (cpu/adapt.rs): batches alternating between them, on two threads, give the bytes of
/// the serial step on one thread.
#[test]
fn batches_alternating_between_the_team_and_the_step_give_the_same_bytes() {
    let run = |threads: usize| {
        mixture_a_on(threads, |model| {
            assert!(model.gas.is_some());
            let frames = Simulation::cpu(model.clone(), vec![], &NATIVE);
            let mut state =
                vibrobed::cpu::engine::CpuEngine::new(&model, packed_fill(&model), &NATIVE).state;
            let (mut step, mut batches) = (0u64, 0);
            // batches of uneven lengths (odd ones swap the slots), past several list rebuilds
            // and gas updates
            for len in [37u64, 50, 1, 64, 101, 7, 90, 50] {
                let batch: Vec<_> = (step..step + len).map(|s| frames.frame_at(s)).collect();
                if threads > 1 && batches % 2 == 0 {
                    assert!(vibrobed::host::team::advance(&mut state, &batch, threads).is_none());
                } else {
                    for f in &batch {
                        state.frame = *f;
                        state.step();
                    }
                }
                step += len;
                batches += 1;
            }
            assert!(state.failure().is_none());
            (
                bytes(&state.particles),
                bytemuck::cast_slice::<Slot, u8>(&state.slots).to_vec(),
            )
        })
    };
    let (p1, s1) = run(1);
    let (p2, s2) = run(2);
    assert!(
        p1 == p2,
        "particle states differ when the executors alternate"
    );
    assert!(
        s1 == s2,
        "history slots differ when the executors alternate"
    );
}

/// The team cuts its pairs and particles by each thread's share of the work, and moves the
/// shares batch by batch toward its threads' measured speeds (src/host/team/ranges.rs): any
/// shares give the bytes of the serial step. Team batches with skewed shares set before each
/// (on 2 and 3 threads, a thread down to a tenth of the work), past list rebuilds and gas
/// updates, against the serial step. Mutation-checked: with each thread's pair cut ending one
/// pair short, the particle states differ.
#[test]
fn team_batches_with_uneven_shares_give_the_bytes_of_the_serial_step() {
    let run = |shares: &[&[f64]]| {
        mixture_a_on(shares[0].len(), |model| {
            let frames = Simulation::cpu(model.clone(), vec![], &NATIVE);
            let mut state =
                vibrobed::cpu::engine::CpuEngine::new(&model, packed_fill(&model), &NATIVE).state;
            let mut step = 0u64;
            for (k, len) in [64u64, 101, 80, 37, 90, 128].into_iter().enumerate() {
                let batch: Vec<_> = (step..step + len).map(|s| frames.frame_at(s)).collect();
                let threads = shares[0].len();
                if threads > 1 {
                    let set = shares[k % shares.len()];
                    state.team_shares = set.to_vec();
                    assert!(vibrobed::host::team::advance(&mut state, &batch, threads).is_none());
                    println!(
                        "{threads} threads, batch {k} on shares {set:?}: the next {:?}",
                        state.team_shares
                    );
                    // the batch leaves shares of its own for the next
                    let next = &state.team_shares;
                    assert_eq!(next.len(), threads);
                    assert!((next.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                    assert!(next.iter().all(|&w| w > 0.0));
                    if len >= 64 {
                        assert!(next[..] != set[..]);
                    }
                } else {
                    for f in &batch {
                        state.frame = *f;
                        state.step();
                    }
                }
                step += len;
            }
            assert!(state.failure().is_none());
            (
                bytes(&state.particles),
                bytemuck::cast_slice::<Slot, u8>(&state.slots).to_vec(),
            )
        })
    };
    let serial = run(&[&[1.0]]);
    let two = run(&[&[0.1, 0.9], &[0.8, 0.2], &[0.35, 0.65]]);
    let three = run(&[&[0.1, 0.3, 0.6], &[0.6, 0.1, 0.3]]);
    assert!(serial.0 == two.0, "particle states differ on 2 threads");
    assert!(serial.1 == two.1, "history slots differ on 2 threads");
    assert!(serial.0 == three.0, "particle states differ on 3 threads");
    assert!(serial.1 == three.1, "history slots differ on 3 threads");
}

/// The engine's own batches on two threads, where a look at the other executor runs a
/// batch's first steps and the choice the rest (cpu/adapt.rs, engine.rs), give the bytes of
/// one thread.
#[test]
fn engine_batches_with_split_looks_give_the_bytes_of_one_thread() {
    use vibrobed::cpu::engine::Engine;
    let run = |threads: usize| {
        mixture_a_on(threads, |model| {
            let frames = Simulation::cpu(model.clone(), vec![], &NATIVE);
            let mut engine =
                vibrobed::cpu::engine::CpuEngine::new(&model, packed_fill(&model), &NATIVE);
            // batches long enough to split (64 + 32 steps at least), and one that is not
            let mut step = 0u64;
            for len in [200u64, 200, 97, 200, 95, 200, 200, 200] {
                let batch: Vec<_> = (step..step + len).map(|s| frames.frame_at(s)).collect();
                engine.advance(&batch).unwrap();
                step += len;
            }
            (
                bytes(&engine.particles()),
                bytemuck::cast_slice::<Slot, u8>(&engine.slots()).to_vec(),
            )
        })
    };
    let (p1, s1) = run(1);
    let (p2, s2) = run(2);
    assert!(p1 == p2, "particle states differ between 1 and 2 threads");
    assert!(s1 == s2, "history slots differ between 1 and 2 threads");
}

#[test]
fn same_seed_gives_bit_identical_snapshots() {
    let dir = std::env::temp_dir().join(format!("vibrobed-det-{}", std::process::id()));
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/mixture-a.toml");
    let mut files = Vec::new();
    for (k, threads) in [1usize, 2].into_iter().enumerate() {
        let out = dir.join(format!("run{k}"));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut model = vibrobed::app::run::prepare(&path, Some(0.004)).unwrap();
            model.scenario.settle.max_time = 0.02;
            model.scenario.output.snapshot_interval = 1e-3;
            let opts = vibrobed::app::run::RunOptions {
                backend: vibrobed::sim::backend::Backend::Cpu,
                ..vibrobed::app::run::RunOptions::new(out.clone())
            };
            vibrobed::app::run::run(model, &opts).unwrap();
        });
        let mut snaps: Vec<_> = std::fs::read_dir(out.join("snapshots"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        snaps.sort();
        files.push(
            snaps
                .iter()
                .map(|p| std::fs::read(p).unwrap())
                .collect::<Vec<_>>(),
        );
    }
    assert!(
        files[0].len() >= 5,
        "expected at least 5 snapshots, found {}",
        files[0].len()
    );
    assert_eq!(files[0].len(), files[1].len());
    for (k, (a, b)) in files[0].iter().zip(&files[1]).enumerate() {
        assert!(
            a == b,
            "snapshot {k} differs between two runs of the same seed"
        );
    }
    let back =
        vibrobed::io::output::Snapshot::read(&dir.join("run0/snapshots/snapshot-000001.csv"))
            .unwrap();
    assert_eq!(back.particles.len(), 1000);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn slot_overflow_stops_the_run_and_says_how_many_were_needed() {
    // 14 particles piled on one spot: each touches 13 others, one more than the 12 slots
    let mut s = scenario();
    s.particles.count = 14;
    let m = model(&s);
    let ps: Vec<Particle> = (0..14)
        .map(|k| particle(0.0125 + k as f32 * 1e-6, 0.025, 0.0, 0.0, &m))
        .collect();
    let mut sim = sim(m, ps, false);
    let err = sim.advance(10).unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    match err {
        vibrobed::common::error::SimError::SlotOverflow { needed, .. } => {
            assert_eq!(needed, 13, "{msg}")
        }
        other => panic!("expected a slot overflow, got {other}"),
    }
    assert!(
        msg.contains("13 simultaneous contacts") && msg.contains("12 history slots"),
        "{msg}"
    );
    assert_eq!(sim.step, 0, "the run must stop at the step that overflowed");
}

#[test]
fn neighbour_list_overflow_stops_the_run_and_says_how_many() {
    // 26 particles piled on one spot: each has 25 neighbours, one more than a list holds
    let mut s = scenario();
    s.particles.count = 26;
    let m = model(&s);
    let ps: Vec<Particle> = (0..26)
        .map(|k| particle(0.0125 + k as f32 * 1e-6, 0.025, 0.0, 0.0, &m))
        .collect();
    let mut sim = sim(m, ps, false);
    let err = sim.advance(10).unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    match err {
        vibrobed::common::error::SimError::NeighbourOverflow { needed, .. } => {
            assert_eq!(needed, 25, "{msg}")
        }
        other => panic!("expected a neighbour-list overflow, got {other}"),
    }
    assert!(
        msg.contains("25 particles") && msg.contains("holds 24"),
        "{msg}"
    );
}
