//! The initial fill: an even, well-mixed start. Over seeds of the seed's Mixture A (with air
//! and in vacuum) the settled segregation index Δ(0) is near zero and every third of the bed
//! holds the heavy species' fraction; the `random` mix leans neither way on average.
//!
//! `cargo test --release --test fill -- --ignored` runs seeds 1–16 of both scenarios (the
//! figures of docs/validation.md) and prints them.

mod common;
use vibrobed::common::model::Model;
use vibrobed::common::scenario::{Mix, Packing, Scenario};
use vibrobed::host::cpu::NATIVE;
use vibrobed::measure::diagnostics::Settled;
use vibrobed::sim::fill::fill;
use vibrobed::sim::Simulation;

fn scenario(file: &str) -> Scenario {
    let path = format!("{}/scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Fills and settles seed `seed` of `s`: (settled figures, settling time s, fill top m).
fn settled(s: &Scenario, seed: u64) -> (Settled, f64, f64) {
    let mut s = s.clone();
    s.seed = seed;
    let m = common::model(&s);
    let particles = fill(&m).unwrap();
    let top = particles
        .iter()
        .map(|p| p.pos[1] as f64 + p.radius as f64)
        .fold(0.0, f64::max);
    let mut sim = Simulation::cpu(m.clone(), particles, &NATIVE);
    let t = sim.settle().unwrap();
    (Settled::of(&m, &sim.engine.particles(), 0.0), t, top)
}

struct Figures {
    deltas: Vec<f64>,
    enrichment: [f64; 3],
}

fn figures(file: &str, mix: Mix, seeds: std::ops::RangeInclusive<u64>) -> Figures {
    let mut s = scenario(file);
    s.fill.mix = mix;
    let (mut deltas, mut e) = (Vec::new(), [0.0; 3]);
    for seed in seeds {
        let (f, t, top) = settled(&s, seed);
        println!(
            "{file} {mix:?} seed {seed:2}: Δ(0) = {:+.4}, enrichment bottom/middle/top {:.3} {:.3} {:.3}, settled in {t:.3} s from a fill {:.2} mm high",
            f.segregation_index, f.enrichment[0], f.enrichment[1], f.enrichment[2], top * 1e3
        );
        deltas.push(f.segregation_index);
        for (x, y) in e.iter_mut().zip(f.enrichment) {
            *x += y;
        }
    }
    let n = deltas.len() as f64;
    Figures {
        deltas,
        enrichment: e.map(|x| x / n),
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn sd(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
}

/// The acceptance figures: every |Δ(0)| ≤ 0.01, their mean within ±0.003, each third's mean
/// enrichment within 1 ± 0.05.
fn check_layered(file: &str, f: &Figures) {
    let (m, worst) = (
        mean(&f.deltas),
        f.deltas.iter().map(|d| d.abs()).fold(0.0, f64::max),
    );
    println!(
        "{file} layered: mean Δ(0) = {m:+.4} (sd {:.4}), largest |Δ(0)| {worst:.4}, mean enrichment {:.3} {:.3} {:.3}",
        sd(&f.deltas),
        f.enrichment[0],
        f.enrichment[1],
        f.enrichment[2]
    );
    assert!(
        worst <= 0.01,
        "{file}: largest |Δ(0)| {worst} (at most 0.01)"
    );
    assert!(m.abs() <= 0.003, "{file}: mean Δ(0) {m} (within ±0.003)");
    for (k, e) in f.enrichment.iter().enumerate() {
        assert!(
            (e - 1.0).abs() <= 0.05,
            "{file}: mean enrichment of third {k} is {e} (within 1 ± 0.05)"
        );
    }
}

#[test]
fn layered_fill_starts_mixed_in_air_and_in_vacuum() {
    for file in ["mixture-a.toml", "mixture-a-vacuum.toml"] {
        let f = figures(file, Mix::Layered, 1..=3);
        check_layered(file, &f);
    }
}

#[test]
#[ignore = "seeds 1–16 of both scenarios: about two minutes; run with --ignored"]
fn layered_and_random_fills_over_sixteen_seeds() {
    for file in ["mixture-a.toml", "mixture-a-vacuum.toml"] {
        let f = figures(file, Mix::Layered, 1..=16);
        check_layered(file, &f);
        let r = figures(file, Mix::Random, 1..=16);
        let m = mean(&r.deltas);
        println!(
            "{file} random: mean Δ(0) = {m:+.4} ± {:.4} (sd {:.4})",
            sd(&r.deltas) / 4.0,
            sd(&r.deltas)
        );
        assert!(
            m.abs() <= 0.01,
            "{file} random: mean Δ(0) {m} (within ±0.01)"
        );
    }
}

/// The dense fill places no particle overlapping another or a wall, keeps the tracer at its
/// place on the base, and gives each species its count; for every shipped scenario.
#[test]
fn dense_fill_is_valid_for_every_shipped_scenario() {
    for path in common::shipped_scenarios() {
        let s = Scenario::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let m: Model = common::model(&s);
        let p = fill(&m).unwrap();
        assert_eq!(p.len(), s.particles.count as usize);
        let overlap = vibrobed::measure::diagnostics::max_overlap(&p) / (2.0 * m.d_max() / 2.0);
        let mut counts = vec![0u32; s.species.len()];
        for q in &p {
            counts[q.species as usize] += 1;
        }
        let area: f64 = p
            .iter()
            .map(|q| std::f64::consts::PI * (q.radius as f64).powi(2))
            .sum();
        let top = p
            .iter()
            .map(|q| q.pos[1] as f64 + q.radius as f64)
            .fold(0.0, f64::max);
        let w = s.container.width * (s.particles.x_max - s.particles.x_min);
        println!(
            "{}: {} particles, largest overlap {overlap:.2e} of a diameter, fill {:.2} mm high, area fraction below its top {:.3}",
            path.file_name().unwrap().to_string_lossy(),
            p.len(),
            top * 1e3,
            area / (w * top)
        );
        assert!(
            overlap <= 0.0,
            "{}: particles overlap by {overlap}",
            path.display()
        );
        assert_eq!(counts, m.counts, "{}: species counts", path.display());
        for q in &p {
            for wall in &m.walls {
                let c = vibrobed::cpu::law::closest_on_segment(q.pos, wall.a, wall.b);
                let d = ((q.pos[0] - c[0]).powi(2) + (q.pos[1] - c[1]).powi(2)).sqrt();
                assert!(
                    d >= q.radius,
                    "{}: a particle crosses a wall",
                    path.display()
                );
            }
        }
        if let Some(tr) = &s.tracer {
            let q = p[0];
            assert_eq!(q.species as usize, s.tracer_species(tr));
            assert!((q.pos[0] as f64 - tr.x * s.container.width).abs() < q.radius as f64);
            assert!((q.pos[1] - q.radius) < 1e-5, "the tracer rests on the base");
        }
        // dense: the bed's area fraction below its top is close to a settled packing's
        assert_eq!(s.fill.packing, Packing::Dense);
        assert!(
            area / (w * top) > 0.55,
            "{}: loose dense fill",
            path.display()
        );
    }
}

/// Fills `s` and checks what the shipped scenarios' test checks: every particle placed, no
/// two overlapping, none into a wall, each species its count. (placed, seconds).
fn valid_dense_fill(s: &Scenario, what: &str) -> (usize, f64) {
    let m = common::model(s);
    let t = std::time::Instant::now();
    let p = match fill(&m) {
        Ok(p) => p,
        Err(e) => panic!("{what}: check accepts it, the fill fails: {e}"),
    };
    let seconds = t.elapsed().as_secs_f64();
    assert_eq!(p.len(), s.particles.count as usize, "{what}");
    let overlap = vibrobed::measure::diagnostics::max_overlap(&p);
    assert!(overlap <= 0.0, "{what}: particles overlap by {overlap:e} m");
    let mut counts = vec![0u32; s.species.len()];
    for q in &p {
        counts[q.species as usize] += 1;
        for wall in &m.walls {
            let c = vibrobed::cpu::law::closest_on_segment(q.pos, wall.a, wall.b);
            let d = ((q.pos[0] - c[0]).powi(2) + (q.pos[1] - c[1]).powi(2)).sqrt();
            assert!(d >= q.radius, "{what}: a particle crosses a wall");
        }
    }
    assert_eq!(counts, m.counts, "{what}: species counts");
    (p.len(), seconds)
}

/// The dense fill places every particle whenever `check` accepts the bed. Mixture A's 100 000
/// particles in containers 0.65, 1.15, 1.16 and 1.3 m wide failed ("placed 4590 of 100000 …
/// no free place left" at 1.15 m) while 0.6, 0.7 and 1.2 m worked: the rows are marched in f64
/// up to the container's width, the walls are f32, and where the width rounds down in f32
/// (1.15 m is 1.1499999762 as f32) a row ending within a rounding of the wall left its last
/// particle no place at any height. Here: those widths and their neighbours at 1 000 to 100 000
/// particles, each at the smallest height `check` accepts and twice that, and the widths from
/// 0.5 to 1.5 m by 0.01 m with six rows; Mixture A and Mixture A with 250 µm glass.
#[test]
fn the_dense_fill_places_every_particle_check_accepts() {
    let accepted_height = |s: &mut Scenario| {
        // the loose-packing bound of check, with 1 % to spare, then what check says
        let area: f64 = s
            .species_counts()
            .iter()
            .zip(&s.species)
            .map(|(&n, sp)| n as f64 * std::f64::consts::PI * sp.diameter.powi(2) / 4.0)
            .sum();
        let w = s.container.width * (s.particles.x_max - s.particles.x_min);
        s.container.height = (area / (0.55 * w) * 1.01).max(0.01);
        s.validate()
            .unwrap_or_else(|e| panic!("check refuses the bed: {e}"));
        s.container.height
    };
    let start = std::time::Instant::now();
    let mut fills = 0;
    // Mixture A, and Mixture A with 250 µm glass (two sizes)
    for glass in [500e-6, 250e-6] {
        let file = format!("mixture-a.toml with {:.0} µm glass", glass * 1e6);
        let mixture = || {
            let mut s = scenario("mixture-a.toml");
            s.species[0].diameter = glass;
            s
        };
        for width in [0.6, 0.65, 0.7, 1.15, 1.16, 1.2, 1.3] {
            for count in [1_000, 10_000, 100_000] {
                for stretch in [1.0, 2.0] {
                    let mut s = mixture();
                    s.container.width = width;
                    s.particles.count = count;
                    let h = accepted_height(&mut s) * stretch;
                    s.container.height = h;
                    let what = format!("{file} {width} m × {h:.4} m, {count} particles");
                    let (n, t) = valid_dense_fill(&s, &what);
                    if count == 100_000 {
                        println!("{what}: placed {n} in {t:.2} s");
                    }
                    fills += 1;
                }
            }
        }
        // every centimetre from 0.5 to 1.5 m, six rows' worth of particles
        for cm in 50..=150 {
            let mut s = mixture();
            s.container.width = cm as f64 / 100.0;
            s.particles.count = (6.0 * s.container.width / 500e-6) as u32;
            let h = accepted_height(&mut s);
            let what = format!(
                "{file} {} m × {h:.4} m, {} particles",
                s.container.width, s.particles.count
            );
            valid_dense_fill(&s, &what);
            fills += 1;
        }
    }
    println!(
        "{fills} fills, every particle placed, in {:.1} s",
        start.elapsed().as_secs_f64()
    );
}
