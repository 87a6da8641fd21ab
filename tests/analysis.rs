//! The analysis of a run's records against known answers (docs/analysis.md): rolls of a
//! rigid rotation and of two counter-rotating halves, the slope of a tilted flat surface, the
//! angle of a triangular heap, the sandwich detector, the intensity of segregation of a
//! checkerboard and of its random relabelling; and `vibrobed analyze` on short shipped runs.

use common::vibrobed;
use vibrobed::common::rng::Rng;
use vibrobed::measure::analysis::convection::{drift, rolls};
use vibrobed::measure::analysis::segregation::{intensity, relabelled_intensity, sandwich};
use vibrobed::measure::analysis::surface::{heap, profile, tilt};
use vibrobed::measure::analysis::{Frame, Grain};

mod common;

/// Diameter of the test grains, m.
const D: f64 = 5e-4;
/// The test cell's width, m.
const W: f64 = 0.02;

fn grain(x: f64, z: f64, species: u32) -> Grain {
    Grain {
        x,
        z,
        r: D / 2.0,
        species,
    }
}

/// A square lattice of grains (spacing D) over `[x0, x1) × [0, h)`.
fn block(x0: f64, x1: f64, h: f64) -> Vec<Grain> {
    let mut v = Vec::new();
    let (nx, nz) = (((x1 - x0) / D).round() as usize, (h / D).round() as usize);
    for j in 0..nz {
        for i in 0..nx {
            v.push(grain(x0 + (i as f64 + 0.5) * D, (j as f64 + 0.5) * D, 0));
        }
    }
    v
}

/// `grains` rotated by `angle` rad (counterclockwise) about (cx, cz).
fn rotated(grains: &[Grain], angle: f64, c: (f64, f64)) -> Vec<Grain> {
    let (s, k) = angle.sin_cos();
    grains
        .iter()
        .map(|g| {
            let (dx, dz) = (g.x - c.0, g.z - c.1);
            grain(c.0 + k * dx - s * dz, c.1 + s * dx + k * dz, g.species)
        })
        .collect()
}

/// Frames `period` s apart, each the last turned by `turn(frame)`.
fn frames(
    start: Vec<Grain>,
    n: usize,
    period: f64,
    turn: impl Fn(&[Grain]) -> Vec<Grain>,
) -> Vec<Frame> {
    let mut out = vec![Frame {
        t: 0.0,
        grains: start,
    }];
    for k in 1..n {
        let g = turn(&out[k - 1].grains);
        out.push(Frame {
            t: k as f64 * period,
            grains: g,
        });
    }
    out
}

#[test]
fn a_rigid_rotation_gives_one_roll_of_its_sense_and_speed() {
    let (h, period, angle) = (0.01, 1.0 / 30.0, 0.01);
    let c = (W / 2.0, h / 2.0);
    let bed = block(0.0, W, h);
    let omega = angle / period;
    // the RMS speed Ω r of the grains about the centre
    let want = (bed
        .iter()
        .map(|g| ((g.x - c.0).powi(2) + (g.z - c.1).powi(2)) * omega * omega)
        .sum::<f64>()
        / bed.len() as f64)
        .sqrt();
    let f = frames(bed, 5, period, |g| rotated(g, angle, c));
    let d = drift(&f, W, 2.0 * D).unwrap();
    let r = rolls(&d);
    println!(
        "rigid rotation Ω = {omega:.3} rad/s counterclockwise: {} roll(s) {:?}, speed {:.4} mm/s (Ω r RMS {:.4} mm/s)",
        r.rolls.len(),
        r.rolls.iter().map(|x| x.sense).collect::<Vec<_>>(),
        r.speed * 1e3,
        want * 1e3
    );
    assert_eq!(r.rolls.len(), 1, "one roll");
    assert_eq!(r.rolls[0].sense, "counterclockwise");
    assert!(
        (r.rolls[0].x - c.0).abs() <= 2.0 * D,
        "the roll at {} m, the centre at {} m",
        r.rolls[0].x,
        c.0
    );
    assert!(
        (r.speed / want - 1.0).abs() < 0.05,
        "speed {} against {want} m/s (5 %)",
        r.speed
    );
}

#[test]
fn a_rotation_in_a_bed_that_rises_and_falls_as_a_whole_still_gives_one_roll() {
    // the rigid rotation's bed, and at each strobe the whole bed up to ±2 d higher or lower
    // than at the last (its flight varies from cycle to cycle): every column moves alike, which
    // is no convection, and would swamp the rotation's drift in the cycles' spread
    let (h, period, angle) = (0.01, 1.0 / 30.0, 0.01);
    let c = (W / 2.0, h / 2.0);
    let mut rng = Rng::new(21);
    let offsets: Vec<f64> = (0..30).map(|_| 4.0 * D * (rng.uniform() - 0.5)).collect();
    let mut f = frames(block(0.0, W, h), 30, period, |g| rotated(g, angle, c));
    for (k, fr) in f.iter_mut().enumerate() {
        for g in fr.grains.iter_mut() {
            g.z += offsets[k];
        }
    }
    let r = rolls(&drift(&f, W, 2.0 * D).unwrap());
    println!(
        "rotation in a breathing bed: {} roll(s) {:?}",
        r.rolls.len(),
        r.rolls.iter().map(|x| x.sense).collect::<Vec<_>>()
    );
    assert_eq!(r.rolls.len(), 1, "one roll");
    assert_eq!(r.rolls[0].sense, "counterclockwise");
}

/// Grains thrown above the bed (the splash layer: touching no other) are no part of its
/// circulation: the rigid rotation's bed (counterclockwise: down on the left, up on the right),
/// with three isolated grains above each side climbing 16 d a cycle on the left and falling 16 d
/// a cycle on the right, against the rotation and faster, still gives its one counterclockwise
/// roll.
/// Mutation-checked: the drift keeping every displacement (the touch filter dropped) finds 7
/// rolls and this fails.
#[test]
fn grains_thrown_above_the_bed_do_not_make_or_turn_a_roll() {
    let (h, period, angle) = (0.01, 1.0 / 30.0, 0.01);
    let c = (W / 2.0, h / 2.0);
    let n = 30;
    let mut f = frames(block(0.0, W, h), n, period, |g| rotated(g, angle, c));
    for (k, fr) in f.iter_mut().enumerate() {
        for s in 0..3 {
            let x = (1.5 + 3.0 * s as f64) * D;
            fr.grains.push(grain(x, h + (6.0 + 16.0 * k as f64) * D, 0));
            fr.grains
                .push(grain(W - x, h + (6.0 + 16.0 * (n - k) as f64) * D, 0));
        }
    }
    let r = rolls(&drift(&f, W, 2.0 * D).unwrap());
    println!(
        "rotation under a splash layer: {} roll(s) {:?}",
        r.rolls.len(),
        r.rolls.iter().map(|x| x.sense).collect::<Vec<_>>()
    );
    assert_eq!(r.rolls.len(), 1, "one roll");
    assert_eq!(r.rolls[0].sense, "counterclockwise");
}

#[test]
fn two_counter_rotating_halves_give_two_rolls() {
    let (h, period, angle) = (0.01, 1.0 / 30.0, 0.01);
    let (left, right) = (block(0.0, W / 2.0, h), block(W / 2.0, W, h));
    let n = left.len();
    let bed: Vec<Grain> = left.into_iter().chain(right).collect();
    // the left half clockwise about its centre, the right half counterclockwise
    let f = frames(bed, 5, period, |g| {
        let mut a = rotated(&g[..n], -angle, (W / 4.0, h / 2.0));
        a.extend(rotated(&g[n..], angle, (3.0 * W / 4.0, h / 2.0)));
        a
    });
    let r = rolls(&drift(&f, W, 2.0 * D).unwrap());
    let senses: Vec<_> = r.rolls.iter().map(|x| x.sense).collect();
    println!(
        "two halves: {} rolls {senses:?}, {}",
        r.rolls.len(),
        r.walls
    );
    assert_eq!(r.rolls.len(), 2, "two rolls");
    assert_eq!(senses, ["clockwise", "counterclockwise"]);
    assert_eq!(r.walls, "up at the walls");
}

/// Strobe frames of a bed at rest but for noise: each frame every grain sits at its place in
/// `bed` moved by `jitter(cycle, grain)` (m, across and up); nothing drifts.
fn noisy(
    bed: &[Grain],
    n: usize,
    period: f64,
    mut jitter: impl FnMut(usize, &Grain) -> (f64, f64),
) -> Vec<Frame> {
    (0..n)
        .map(|k| Frame {
            t: k as f64 * period,
            grains: bed
                .iter()
                .map(|g| {
                    let (dx, dz) = jitter(k, g);
                    Grain {
                        x: g.x + dx,
                        z: g.z + dz,
                        ..*g
                    }
                })
                .collect(),
        })
        .collect()
}

#[test]
fn a_noise_field_gives_no_roll() {
    // every grain jittered by up to ±0.2 d each cycle, independently: no drift anywhere
    let bed = block(0.0, W, 0.01);
    let mut rng = Rng::new(11);
    let f = noisy(&bed, 30, 1.0 / 30.0, |_, _| {
        (
            0.4 * D * (rng.uniform() - 0.5),
            0.4 * D * (rng.uniform() - 0.5),
        )
    });
    let r = rolls(&drift(&f, W, 2.0 * D).unwrap());
    println!(
        "noise: {} rolls, {}, speed {:.3} mm/s",
        r.rolls.len(),
        r.walls,
        r.speed * 1e3
    );
    assert_eq!(r.rolls.len(), 0, "noise makes no roll");
}

#[test]
fn noise_shared_by_a_cycle_s_displacements_gives_no_roll() {
    // each cycle each column of 2 d moves up or down as one by up to ±0.2 d (the bed breathes
    // unevenly), and every grain by ±0.02 d more: the displacements of one cycle are not
    // independent, and a spread taken over them as if they were sees bands that are not there
    let bed = block(0.0, W, 0.01);
    let mut rng = Rng::new(5);
    let columns = (W / (2.0 * D)).round() as usize;
    let shared: Vec<Vec<f64>> = (0..30)
        .map(|_| {
            (0..columns)
                .map(|_| 0.4 * D * (rng.uniform() - 0.5))
                .collect()
        })
        .collect();
    let f = noisy(&bed, 30, 1.0 / 30.0, |k, g| {
        let c = ((g.x / (2.0 * D)) as usize).min(columns - 1);
        (0.0, shared[k][c] + 0.04 * D * (rng.uniform() - 0.5))
    });
    let r = rolls(&drift(&f, W, 2.0 * D).unwrap());
    println!("shared noise: {} rolls, {}", r.rolls.len(), r.walls);
    assert_eq!(
        r.rolls.len(),
        0,
        "noise shared within a cycle makes no roll"
    );
}

/// A bed whose top follows `surface(x)`: columns of grains one diameter apart, the top one
/// touching the surface, jittered by ±0.05 D (seeded), and one grain in flight above.
fn surfaced(surface: impl Fn(f64) -> f64) -> Vec<Grain> {
    let mut rng = Rng::new(3);
    let mut v = Vec::new();
    let n = (W / D).round() as usize;
    for i in 0..n {
        let x = (i as f64 + 0.5) * D;
        let mut z = surface(x) - D / 2.0;
        let mut first = true;
        while z >= D / 2.0 {
            let jx = if first {
                0.0
            } else {
                (rng.uniform() - 0.5) * 0.1 * D
            };
            v.push(grain(x + jx, z, 0));
            z -= D;
            first = false;
        }
    }
    v.push(grain(W / 3.0, surface(W / 3.0) + 6.0 * D, 0));
    v
}

#[test]
fn a_tilted_flat_surface_gives_its_slope_to_half_a_degree() {
    let theta: f64 = 10.0;
    let g = surfaced(|x| 0.004 + x * theta.to_radians().tan());
    let h = profile(&g, W, (W / D).round() as usize);
    let got = tilt(&h, W).unwrap();
    println!("tilted surface at {theta}°: tilt {got:.3}°");
    assert!((got - theta).abs() < 0.5, "tilt {got}° against {theta}°");
}

#[test]
fn a_particle_in_flight_does_not_move_a_level_surface_s_tilt() {
    // a level bed (every column's top at 4 mm exactly) with one grain in flight 6 d above
    // the column at W/3: it touches nothing, so the surface and its tilt are the bed's, 0°
    // (counted, it would raise one column of 40 by 3 mm)
    let g = surfaced(|_| 0.004);
    let h = profile(&g, W, (W / D).round() as usize);
    let got = tilt(&h, W).unwrap();
    let top = h.iter().flatten().fold(0.0f64, |a, &b| a.max(b));
    println!("level surface with a grain in flight: tilt {got:.2e}°, highest column {top:.6} m");
    assert!(got.abs() < 1e-6, "tilt {got}°");
    assert!(
        (top - 0.004).abs() < 1e-12,
        "the grain in flight is not the surface: {top}"
    );
}

#[test]
fn a_triangular_heap_gives_its_angle_to_one_degree() {
    let theta: f64 = 25.0;
    let g = surfaced(|x| 0.008 - (x - 0.55 * W).abs() * theta.to_radians().tan());
    let h = profile(&g, W, (W / D).round() as usize);
    let got = heap(&h, W).unwrap();
    let level = tilt(&h, W).unwrap();
    println!(
        "heap at {theta}°, peak at {:.2} mm: angle {:.3}°, peak {:.2} mm (tilt {level:.2}°)",
        0.55 * W * 1e3,
        got.angle,
        got.peak * 1e3
    );
    assert!(
        (got.angle - theta).abs() < 1.0,
        "heap angle {}° against {theta}°",
        got.angle
    );
    assert!((got.peak - 0.55 * W).abs() <= D, "peak at {} m", got.peak);
}

/// A bed of 40 × 20 grains whose layer j (from the base) is heavy when `heavy(j)`.
fn layered(heavy: impl Fn(usize) -> bool) -> Vec<Grain> {
    let mut v = block(0.0, 40.0 * D, 20.0 * D);
    for g in &mut v {
        let j = (g.z / D).floor() as usize;
        g.species = heavy(j) as u32;
    }
    v
}

#[test]
fn a_sandwich_profile_is_detected_and_a_uniform_or_top_heavy_one_is_not() {
    let sw = layered(|j| !(5..15).contains(&j));
    let top = layered(|j| j >= 10);
    let mut rng = Rng::new(11);
    let mut uniform = layered(|_| false);
    for g in &mut uniform {
        g.species = (rng.uniform() < 0.5) as u32;
    }
    for (what, bed, want) in [
        ("sandwich", &sw, true),
        ("uniform", &uniform, false),
        ("heavy on top", &top, false),
    ] {
        let s = sandwich(&[bed.as_slice()], 1).unwrap();
        println!(
            "{what}: heavy fraction bottom {:.3}, middle {:.3}, top {:.3} (threshold {:.3}): detected {}",
            s.bottom, s.middle, s.top, s.threshold, s.detected
        );
        assert_eq!(s.detected, want, "{what}");
    }
}

/// 36 × 18 grains in pure 3 × 3 clusters, heavy and light as a checkerboard.
fn checkerboard() -> Vec<Grain> {
    let mut v = block(0.0, 36.0 * D, 18.0 * D);
    for g in &mut v {
        let (i, j) = (
            (g.x / (3.0 * D)).floor() as usize,
            (g.z / (3.0 * D)).floor() as usize,
        );
        g.species = ((i + j) % 2) as u32;
    }
    v
}

#[test]
fn a_checkerboard_of_pure_clusters_has_an_intensity_near_one() {
    let i = intensity(&checkerboard(), 1, 3.0 * D).unwrap();
    println!("checkerboard of 3 × 3 clusters, cells of 3 D: intensity {i:.4}");
    assert!((i - 1.0).abs() < 0.01, "intensity {i} (1 within 0.01)");
}

#[test]
fn a_random_relabelling_lies_near_the_binomial_baseline() {
    let g = checkerboard();
    let n = g.len() as f64;
    // cells of 9: the variance of a cell's fraction drawn without replacement over c̄(1 − c̄)
    let want = (n - 9.0) / (n - 1.0) / 9.0;
    let got = relabelled_intensity(&g, 1, 3.0 * D, 50, 1).unwrap();
    println!("random relabelling, 50 draws: intensity {got:.4}, binomial {want:.4}");
    assert!(
        (got - want).abs() < 0.2 * want,
        "relabelled {got} against {want} (20 %)"
    );
}

fn scratch(name: &str) -> common::Scratch {
    common::Scratch::path(&format!("analysis-{name}"))
}

/// Runs `scenario` for `duration` s on the CPU into a fresh folder and analyses it.
fn analysed(scenario: &str, duration: &str, name: &str) -> (common::Scratch, serde_json::Value) {
    let out = scratch(name);
    let o = out.to_str().unwrap();
    let (code, so, se) = vibrobed(&[
        "run",
        scenario,
        "--out",
        o,
        "--duration",
        duration,
        "--backend",
        "cpu",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{so}\n{se}");
    let (code, so, se) = vibrobed(&["analyze", o]);
    assert_eq!(code, 0, "{so}\n{se}");
    println!("{}", so.trim());
    let text = std::fs::read_to_string(out.join("analysis.json")).unwrap();
    let bad = common::non_finite_words(&text);
    assert!(
        bad.is_empty(),
        "a non-finite number in analysis.json: {bad:?}"
    );
    (out, serde_json::from_str(&text).unwrap())
}

/// The figures at `paths` (a/b/c) are finite numbers.
fn finite(json: &serde_json::Value, paths: &[&str]) {
    for p in paths {
        let v = p.split('/').fold(json, |v, k| &v[k]);
        let x = v
            .as_f64()
            .unwrap_or_else(|| panic!("{p} = {v}: not a number"));
        assert!(x.is_finite(), "{p} = {x}");
        println!("{p} = {x}");
    }
}

const HEADLINES: [&str; 12] = [
    "segregation/mean",
    "intensity_of_segregation/mean",
    "intensity_of_segregation/baseline_mean",
    "profile/sandwich/middle_half",
    "convection/rolls",
    "convection/speed_over_a_omega",
    "surface/tilt_mean_deg",
    "surface/heap_mean_deg",
    "flight/cycles",
    "flight/duration_mean_s",
    "flight/height_mean_m",
    "flight/void_layers/frames_with_void",
];

#[test]
fn analyze_writes_every_key_with_finite_values_on_a_short_shipped_run() {
    let (out, json) = analysed("scenarios/mixture-a.toml", "0.1", "mixture-a");
    for key in [
        "segregation",
        "intensity_of_segregation",
        "profile",
        "convection",
        "surface",
        "flight",
        "gas",
    ] {
        assert!(json[key].is_object(), "analysis.json has no {key}");
    }
    assert!(
        json.get("chambers").is_none(),
        "no chambers without partitions"
    );
    finite(&json, &HEADLINES);
    finite(
        &json,
        &["gas/speed_inside_m_per_s", "gas/speed_above_m_per_s"],
    );
    for p in ["convection.png", "convection.svg", "gas.png", "surface.png"] {
        assert!(out.join("analysis").join(p).exists(), "analysis/{p}");
    }
    // each picture reads on its own: its colour bar or band named with its unit and sign,
    // the samples it averages counted, the longest arrow to three significant digits
    let svg = |name: &str| std::fs::read_to_string(out.join("analysis").join(name)).unwrap();
    // the strobe snapshots the figures read (all of them where no choice was applied)
    let strobes = if json["strobe"]["applied"].as_bool().unwrap() {
        json["strobe"]["used"].as_u64().unwrap()
    } else {
        json["analysed"]["strobe_snapshots"].as_u64().unwrap()
    };
    for (name, labels) in [
        (
            "convection.svg",
            vec![
                "stream function ψ, mm²/s".to_string(),
                "red anticlockwise, blue clockwise".into(),
                format!("{} intervals of whole cycles", strobes - 1),
                "grey arrows: &lt; 10 displacements".into(),
            ],
        ),
        (
            "gas.svg",
            vec!["solid fraction 1 − ε".to_string(), "grids averaged".into()],
        ),
        (
            "surface.svg",
            vec![
                format!("mean of {strobes} snapshots"),
                "± 1 s.d.".into(),
                "h above the base, mm".into(),
            ],
        ),
    ] {
        let text = svg(name);
        for l in labels {
            assert!(text.contains(&l), "{name} lacks {l:?}");
        }
        println!("{name}: its labels and counts are there");
    }
    for name in ["convection.svg", "gas.svg"] {
        let text = svg(name);
        let at = text
            .find("longest arrow ")
            .expect("the longest arrow's speed")
            + 14;
        let figure: String = text[at..].chars().take_while(|c| *c != ' ').collect();
        let digits = figure.trim_start_matches(['0', '.']).replace('.', "");
        println!("{name}: longest arrow {figure} mm/s");
        assert!(
            digits.len() <= 3,
            "{name}: longest arrow {figure}: over 3 digits"
        );
    }
    // the colour bar's panel right of the field holds both ends of ψ's map
    let png = image::open(out.join("analysis/convection.png"))
        .unwrap()
        .to_rgb8();
    let (pw, ph) = png.dimensions();
    let side: Vec<[u8; 3]> = (pw - 110..pw)
        .flat_map(|x| (0..ph).map(move |y| (x, y)))
        .map(|(x, y)| png.get_pixel(x, y).0)
        .collect();
    let red = side
        .iter()
        .filter(|p| p[0] > 240 && p[1] < 110 && p[2] < 110)
        .count();
    let blue = side
        .iter()
        .filter(|p| p[2] > 240 && p[0] < 110 && p[1] < 110)
        .count();
    println!("convection.png {pw} × {ph} px: its bar has {red} red and {blue} blue px");
    assert!(
        red > 100 && blue > 100,
        "no colour bar right of the drift field"
    );
    // a missing record is named
    std::fs::remove_dir_all(out.join("strobe")).unwrap();
    let (code, _, err) = vibrobed(&["analyze", out.to_str().unwrap()]);
    println!("without strobe/: {}", err.trim());
    assert_eq!(code, 1);
    assert!(
        err.contains("strobe") && err.contains("output.strobe = true"),
        "{err}"
    );
}

#[test]
fn analyze_gives_the_chambers_of_the_partition_cell() {
    // settling cut to 0.05 s (its 0.5 s took minutes): the shares need no settled bed
    let file = std::env::temp_dir().join(format!(
        "vibrobed-analysis-{}-partition.toml",
        std::process::id()
    ));
    let text = std::fs::read_to_string("scenarios/partition-cell-45hz-g2.25-vacuum.toml").unwrap();
    assert!(text.contains("max_time = 0.5 "));
    std::fs::write(&file, text.replace("max_time = 0.5 ", "max_time = 0.05 ")).unwrap();
    let (_out, json) = analysed(file.to_str().unwrap(), "0.07", "partition");
    let _ = std::fs::remove_file(&file);
    finite(
        &json,
        &["chambers/chambers", "segregation/mean", "convection/rolls"],
    );
    let per = json["chambers"]["per_chamber"].as_array().unwrap();
    assert_eq!(
        per.len() as u64,
        json["chambers"]["chambers"].as_u64().unwrap()
    );
    for c in per {
        for (name, share) in c["final"].as_object().unwrap() {
            let s = share.as_f64().unwrap();
            assert!((0.0..=1.0).contains(&s), "{name}: share {s}");
        }
    }
    assert!(json.get("gas").is_none(), "no gas in vacuum");
}
