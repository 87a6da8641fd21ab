//! Runtime health checks, each provoked: a good run is stopped at a checkpoint, the checkpoint
//! is spoiled in one way, and `vibrobed resume` must stop with a message naming the particle or
//! cell, where and when, exit non-zero, and leave the (last good) checkpoint as it was.

use common::vibrobed;
use std::path::{Path, PathBuf};
use vibrobed::io::checkpoint::Checkpoint;

mod common;

const SMALL: &str = "scenarios/mixture-c-200-45hz-g2.25.toml";

/// A run of the 200-particle Mixture C stopped at 5 ms, on `backend`.
fn stopped_run(name: &str, backend: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vibrobed-health-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let (code, out, err) = vibrobed(&[
        "run",
        SMALL,
        "--out",
        d,
        "--duration",
        "0.02",
        "--stop-at",
        "0.005",
        "--quiet",
        "--backend",
        backend,
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    dir
}

/// Spoils the checkpoint with `edit`, resumes, and returns the error message after checking
/// the exit code and that the checkpoint was left alone.
fn provoke(dir: &Path, backend: &str, edit: impl FnOnce(&mut Checkpoint)) -> String {
    let path = dir.join("checkpoint.bin");
    let (mut ck, model) = Checkpoint::read(&path).unwrap();
    // a record (and so a health check) after every step
    ck.run.scenario.output.series_interval = model.delta_t;
    edit(&mut ck);
    ck.write(&path).unwrap();
    let before = std::fs::read(&path).unwrap();
    let (code, out, err) = vibrobed(&[
        "resume",
        dir.to_str().unwrap(),
        "--quiet",
        "--backend",
        backend,
    ]);
    assert_eq!(code, 1, "want exit 1\n{out}\n{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        std::fs::read(&path).unwrap() == before,
        "the last good checkpoint was overwritten"
    );
    assert!(
        err.contains("last good checkpoint, at t = 0.00") && err.contains("checkpoint.bin"),
        "the message must say where the last good checkpoint is:\n{err}"
    );
    assert!(
        err.contains("--set KEY=VALUE") && err.contains("edit the scenario and run again"),
        "the message must say how to change a parameter and go on:\n{err}"
    );
    println!("{}", err.trim());
    err
}

/// The particle highest above the base.
fn top_particle(ck: &Checkpoint) -> usize {
    let ps = &ck.state.particles;
    (0..ps.len())
        .max_by(|&a, &b| ps[a].pos[1].total_cmp(&ps[b].pos[1]))
        .unwrap()
}

fn has(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "message lacks {p:?}:\n{err}");
    }
}

fn nan_velocity(backend: &str) {
    let dir = stopped_run(&format!("nan-{backend}"), backend);
    let err = provoke(&dir, backend, |ck| ck.state.particles[57].vel[1] = f32::NAN);
    has(
        &err,
        &[
            "health check failed at t = 0.005",
            "particle 57",
            "non-finite",
        ],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_nan_velocity_stops_the_run_naming_the_particle() {
    nan_velocity("cpu");
}

#[test]
fn a_nan_on_the_gpu_stops_the_run_the_same_way() {
    if vibrobed::host::gpu::test_context().is_some() {
        nan_velocity("gpu");
    }
}

#[test]
fn a_particle_outside_the_container_stops_the_run() {
    let dir = stopped_run("outside", "cpu");
    let err = provoke(&dir, "cpu", |ck| {
        ck.state.particles[12].pos[0] = -0.004;
        ck.state.particles[12].pos_lo[0] = 0.0;
    });
    has(&err, &["particle 12 is outside the container", "x = -"]);
    // where it was put, less what it moved in the few steps to the next record
    let x: f64 = err
        .split("x = ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (x + 0.004).abs() < 1e-5,
        "the message gives x = {x} m, the particle is near -0.004 m"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_overlap_above_a_tenth_of_a_diameter_stops_the_run() {
    let dir = stopped_run("overlap", "cpu");
    let mut pair = String::new();
    let err = provoke(&dir, "cpu", |ck| {
        // particle 3 put 0.7 d above the bed's top particle (an overlap of 0.3 d)
        let top = top_particle(ck);
        let p = ck.state.particles[top];
        let q = &mut ck.state.particles[3];
        q.pos = [p.pos[0], p.pos[1] + 1.4 * p.radius];
        q.pos_lo = p.pos_lo;
        q.radius = p.radius;
        q.vel = p.vel;
        pair = format!("particles {} and {} overlap by", top.min(3), top.max(3));
    });
    has(&err, &[&pair, "% of a diameter"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_contact_slot_overflow_stops_the_run_and_keeps_the_checkpoint() {
    let dir = stopped_run("slots", "cpu");
    let err = provoke(&dir, "cpu", |ck| {
        // 14 particles piled on one spot above the bed: 13 contacts each, one more than the
        // 12 slots
        let top = ck.state.particles[top_particle(ck)];
        let spot = [top.pos[0], top.pos[1] + 6.0 * top.radius];
        for k in 0..14 {
            let q = &mut ck.state.particles[100 + k];
            q.pos = [spot[0] + k as f32 * 1e-6, spot[1]];
            q.pos_lo = [0.0; 2];
            q.radius = top.radius;
        }
        // the lists are rebuilt on the first step
        ck.state.max_moved.store(
            f32::INFINITY.to_bits(),
            std::sync::atomic::Ordering::Relaxed,
        );
    });
    has(
        &err,
        &[
            "contact history overflow at t = 0.00",
            "13 simultaneous contacts",
        ],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_diverging_gas_solve_stops_the_run_naming_the_cell() {
    let dir = stopped_run("gas", "cpu");
    let err = provoke(&dir, "cpu", |ck| {
        let g = ck.state.gas.as_mut().expect("the scenario has air");
        // a void fraction with no value in one cell: its ∂ε/∂t, then its pressure, then
        // the whole solve go non-finite at the next gas update
        let k = g.eps_old.len() / 2;
        g.eps_old[k] = f32::NAN;
    });
    has(&err, &["the gas solve diverged: cell (", "Pa", "residual"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_checks_pass_a_sound_bed_and_flag_each_fault_directly() {
    use vibrobed::measure::health::{check, Fault};
    let dir = stopped_run("direct", "cpu");
    let (ck, model) = Checkpoint::read(&dir.join("checkpoint.bin")).unwrap();
    let base_z = model.base(ck.run.t).0;
    let ps = ck.state.particles.clone();
    assert_eq!(
        check(&model, base_z, &ps, None),
        None,
        "a sound bed is flagged"
    );
    let mut bad = ps.clone();
    bad[9].omega = f32::INFINITY;
    assert!(
        matches!(
            check(&model, base_z, &bad, None),
            Some(Fault::NonFinite { particle: 9, .. })
        ),
        "{:?}",
        check(&model, base_z, &bad, None)
    );
    let mut bad = ps.clone();
    bad[9].pos[1] = (base_z + model.scenario.container.height + 0.001) as f32;
    assert!(matches!(
        check(&model, base_z, &bad, None),
        Some(Fault::Outside { particle: 9, .. })
    ));
    let mut bad = ps.clone();
    // into the left wall by 0.3 d
    bad[9].pos[0] = 0.2 * 2.0 * bad[9].radius;
    bad[9].pos_lo[0] = 0.0;
    let f = check(&model, base_z, &bad, None);
    assert!(
        matches!(f, Some(Fault::WallOverlap { particle: 9, overlap, .. }) if (overlap - 0.3).abs() < 1e-3),
        "{f:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The overlap limit is a tenth of a diameter, no more and no less: 0.09 d passes and 0.11 d
/// is flagged, between two particles (particle 3 put on top of the bed's top particle) and
/// against a wall (particle 9 put into the left wall, wall 1, above the bed); and a gas residual
/// above 10³ times the tolerance is a divergence although every field is finite: 2·10³ × the
/// tolerance is flagged (the cell of largest |p| named), 0.5·10³ × passes. The limits are the
/// documented ones, written out, not read from the constants.
/// Mutation-checked: MAX_OVERLAP = 0.25 fails with "0.11 d between particles 3 and 197: None";
/// RESIDUAL_FACTOR = 1e4 fails with "a residual of 2e3 × the tolerance: None".
#[test]
fn the_limits_lie_where_they_say_a_tenth_of_a_diameter_and_a_thousand_tolerances() {
    use vibrobed::measure::health::{check, Fault};
    let dir = stopped_run("limits", "cpu");
    let (ck, model) = Checkpoint::read(&dir.join("checkpoint.bin")).unwrap();
    let base_z = model.base(ck.run.t).0;
    let ps = ck.state.particles.clone();
    let top = top_particle(&ck);
    let p = ps[top];
    // particle 3 put on top of the bed's top particle, overlapping it by x d
    let pair_at = |x: f64| {
        let mut bad = ps.clone();
        let q = &mut bad[3];
        q.pos = [p.pos[0], p.pos[1] + (2.0 - 2.0 * x as f32) * p.radius];
        q.pos_lo = p.pos_lo;
        q.radius = p.radius;
        bad
    };
    for x in [0.09, 0.11] {
        let f = check(&model, base_z, &pair_at(x), None);
        println!("{x} d between particles 3 and {top} (limit 0.1 d): {f:?}");
        if x < 0.1 {
            assert_eq!(f, None, "{x} d between particles 3 and {top}");
        } else {
            assert!(
                matches!(f, Some(Fault::Overlap { overlap, .. }) if (overlap - x).abs() < 1e-4),
                "{x} d between particles 3 and {top}: {f:?}"
            );
        }
        // particle 9 into the left wall by x d, above the bed
        let mut bad = ps.clone();
        let r = bad[9].radius;
        bad[9].pos = [r * (1.0 - 2.0 * x as f32), p.pos[1] + 6.0 * r];
        bad[9].pos_lo = [0.0; 2];
        let f = check(&model, base_z, &bad, None);
        println!("{x} d into the left wall (limit 0.1 d): {f:?}");
        if x < 0.1 {
            assert_eq!(f, None, "{x} d into the left wall");
        } else {
            assert!(
                matches!(f, Some(Fault::WallOverlap { particle: 9, wall: 1, overlap, .. }) if (overlap - x).abs() < 1e-4),
                "{x} d into the left wall: {f:?}"
            );
        }
    }
    // the scenario's health.max_overlap moves the limit: at 0.15 the 0.11 d pair passes, and
    // the fault names the limit (mutation-checked: check_pairs given MAX_OVERLAP instead of
    // the scenario's limit fails here)
    let mut wide = model.clone();
    wide.scenario.health.max_overlap = 0.15;
    for (x, flagged) in [(0.11, false), (0.16, true)] {
        let f = check(&wide, base_z, &pair_at(x), None);
        println!("{x} d between particles 3 and {top} (limit 0.15 d): {f:?}");
        assert_eq!(f.is_some(), flagged, "{x} d at a limit of 0.15 d: {f:?}");
        if let Some(f) = f {
            assert!(
                f.to_string().contains("(limit 15 %, health.max_overlap)"),
                "{f}"
            );
        }
    }
    let g = ck.state.gas.as_ref().expect("the scenario has air");
    let tolerance = g.g.tolerance as f64;
    for factor in [0.5e3, 2e3] {
        let residual = (factor * tolerance) as f32;
        let f = check(&model, base_z, &ps, Some((&g.cells, residual)));
        println!(
            "a residual of {factor:e} × the tolerance ({residual:e} 1/s; limit 1e3 ×): {}",
            f.as_ref().map_or("no fault".into(), |f| f.to_string())
        );
        if factor < 1e3 {
            assert_eq!(f, None, "a residual of {factor:e} × the tolerance");
        } else {
            let largest = (0..g.cells.len())
                .max_by(|&a, &b| g.cells[a].p.abs().total_cmp(&g.cells[b].p.abs()))
                .unwrap();
            let nx = g.g.nx as usize;
            assert!(
                matches!(&f, Some(Fault::GasDiverged { cell, field: "pressure p, Pa", residual: r, .. })
                    if *cell == [largest % nx, largest / nx] && *r == residual as f64),
                "a residual of {factor:e} × the tolerance: {f:?}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A diverged gas cell is reported with the field that went bad (not the pressure alone).
#[test]
fn a_diverged_gas_cell_names_its_bad_field() {
    use vibrobed::measure::health::{check, Fault};
    let dir = stopped_run("gas-field", "cpu");
    let (ck, model) = Checkpoint::read(&dir.join("checkpoint.bin")).unwrap();
    let base_z = model.base(ck.run.t).0;
    let g = ck.state.gas.as_ref().expect("the scenario has air");
    let k = g.cells.len() / 3;
    for (field, spoil) in [
        ("gas velocity u, m/s", 0),
        ("pressure gradient ∇p, Pa/m", 1),
        ("void fraction ε", 2),
    ] {
        let mut cells = g.cells.clone();
        match spoil {
            0 => cells[k].u[1] = f32::NAN,
            1 => cells[k].grad_p[0] = f32::INFINITY,
            _ => cells[k].eps = f32::NAN,
        }
        let f = check(
            &model,
            base_z,
            &ck.state.particles,
            Some((&cells, g.residual)),
        );
        let text = f.as_ref().map(|f| f.to_string()).unwrap_or_default();
        println!("{text}");
        assert!(
            matches!(&f, Some(Fault::GasDiverged { field: got, .. }) if *got == field),
            "{f:?}"
        );
        assert!(text.contains(&format!("has {field} = ")), "{text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// What [`check`](vibrobed::measure::health::check) reports of a finite bed inside its
/// container, found the long way: every particle against every wall in order (the first
/// overlap above the limit), then every pair (the largest overlap above it).
fn exhaustive(
    model: &vibrobed::common::model::Model,
    ps: &[vibrobed::common::layout::Particle],
) -> Option<vibrobed::measure::health::Fault> {
    use vibrobed::measure::health::{segment_distance, Fault};
    let limit = model.scenario.health.max_overlap;
    for (i, p) in ps.iter().enumerate() {
        let q = p.centre();
        let r = p.radius as f64;
        for (k, w) in model.walls.iter().enumerate() {
            let overlap = (r - segment_distance(q, w.a, w.b)) / (2.0 * r);
            if overlap > limit {
                return Some(Fault::WallOverlap {
                    particle: i,
                    wall: k,
                    at: q,
                    overlap,
                    limit,
                });
            }
        }
    }
    let mut worst = None;
    let mut worst_overlap = limit;
    for i in 0..ps.len() {
        for j in i + 1..ps.len() {
            let (a, b) = (ps[i].centre(), ps[j].centre());
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            let (ri, rj) = (ps[i].radius, ps[j].radius);
            let overlap = (ri as f64 + rj as f64 - d) / (2.0 * ri.min(rj) as f64);
            if overlap > worst_overlap {
                worst_overlap = overlap;
                worst = Some(Fault::Overlap {
                    a: i,
                    b: j,
                    at: [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])],
                    overlap,
                    limit,
                });
            }
        }
    }
    worst
}

/// The checks' screens (each wall's bounding box, each pair's squared distance) and their
/// grid change no verdict: on 600 beds of 2 to 120 particles of two sizes, crowded low in the
/// container (from far apart to deep in each other), one in twenty placed anywhere and one in
/// twenty within 0.5–1.2 radii of the left wall, at limits from 0.001 to 0.5, `check` reports what the exhaustive search
/// reports, field for field; the counts of each verdict are printed and each kind occurs.
/// Mutation-checked: the pair screen at 0.9 r_sum² (a touching pair skipped) fails, and the
/// wall screen at 0.9 r.
#[test]
fn the_checks_screens_change_no_verdict() {
    use vibrobed::common::layout::Particle;
    use vibrobed::measure::health::{check, Fault};
    let mut s =
        vibrobed::common::scenario::Scenario::from_toml(&std::fs::read_to_string(SMALL).unwrap())
            .unwrap();
    let (w, h) = (s.container.width as f32, s.container.height as f32);
    let mut x = 7u64;
    let mut u = move || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 40) as f32 / (1u64 << 24) as f32
    };
    let (mut sound, mut walls, mut pairs) = (0, 0, 0);
    for case in 0..600 {
        let n = 2 + (u() * 118.0) as usize;
        s.health.max_overlap = 0.001 + (u() as f64) * 0.499;
        let model = vibrobed::common::model::Model::new(&s);
        let ps: Vec<Particle> = (0..n)
            .map(|i| {
                let r = if i % 3 == 0 { 4e-4 } else { 2.5e-4 };
                let pos = if u() < 0.05 {
                    [u() * w, u() * h]
                } else if u() < 0.05 {
                    // within 0.5–1.2 radii of the left wall
                    [r * (0.5 + 0.7 * u()), r + u() * 0.1 * h]
                } else {
                    [r + u() * (w - 2.0 * r), r + u() * 0.1 * h]
                };
                Particle {
                    pos,
                    pos_lo: [u() * 1e-9, 0.0],
                    radius: r,
                    ..Default::default()
                }
            })
            .collect();
        let got = check(&model, 0.0, &ps, None);
        let want = exhaustive(&model, &ps);
        assert_eq!(got, want, "bed {case}: {n} particles");
        match got {
            None => sound += 1,
            Some(Fault::WallOverlap { .. }) => walls += 1,
            Some(Fault::Overlap { .. }) => pairs += 1,
            Some(f) => panic!("bed {case}: {f}"),
        }
    }
    println!("600 beds: {sound} sound, {walls} with a wall overlap, {pairs} with a pair overlap");
    assert!(sound > 0 && walls > 0 && pairs > 0);
}
