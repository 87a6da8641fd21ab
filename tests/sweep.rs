//! Sweeps: the classifier on hand-made profiles, a 2×2-point, 2-replica sweep through the
//! binary, and a member of an ensemble against a single run of its point.

use vibrobed::layout::Particle;
use vibrobed::scenario::Scenario;
use vibrobed::sweep::{classify, enrichment, State};

mod common;

const SMALL: &str = "scenarios/mixture-c-200-45hz-g2.25.toml";

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("vibrobed-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs the binary in `dir`; it must succeed. Returns its stdout.
fn vibrobed(args: &[&str], dir: &std::path::Path) -> String {
    let (code, o, e) = common::vibrobed_in(Some(dir), args);
    assert_eq!(code, 0, "vibrobed {args:?}: {o}\n{e}");
    o
}

#[test]
fn the_classifier_names_hand_made_profiles() {
    let cases = [
        ([1.0, 1.0, 1.0], State::Mixed),
        ([1.15, 0.9, 0.85], State::Mixed),
        ([1.5, 0.9, 0.6], State::HeavyAtBottom),
        ([0.6, 0.9, 1.5], State::HeavyOnTop),
        ([0.7, 1.6, 0.7], State::Sandwich),
        ([0.0, 0.5, 2.5], State::HeavyOnTop),
        ([1.3, 0.4, 1.25], State::HeavyAtBottom),
        // heavy in the lower two thirds, light on top: not a sandwich (the bottom is rich)
        ([1.32, 1.33, 0.17], State::HeavyAtBottom),
        ([0.8, 1.3, 0.9], State::Sandwich),
    ];
    for (e, want) in cases {
        assert_eq!(classify(e), want, "profile {e:?}");
    }
}

#[test]
fn the_enrichment_of_hand_made_beds_gives_their_state() {
    let s = Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(SMALL)).unwrap();
    let model = vibrobed::model::Model::new(&s);
    let heavy = s.densest_species() as u32;
    let light = s.lightest_species() as u32;
    // 30 columns × 9 rows; the heavy species fills the rows `rows`
    let bed = |rows: &[usize]| -> Vec<Particle> {
        let mut v = Vec::new();
        for j in 0..9 {
            for i in 0..30 {
                v.push(Particle {
                    pos: [i as f32 * 5e-4 + 2.5e-4, j as f32 * 5e-4 + 2.5e-4],
                    radius: 2.5e-4,
                    species: if rows.contains(&j) { heavy } else { light },
                    ..Default::default()
                });
            }
        }
        v
    };
    for (rows, want) in [
        (&[0usize, 1, 2][..], State::HeavyAtBottom),
        (&[3, 4, 5][..], State::Sandwich),
        (&[6, 7, 8][..], State::HeavyOnTop),
        (&[0, 4, 8][..], State::Mixed),
    ] {
        let e = enrichment(&model, &bed(rows), 0.0);
        assert_eq!(classify(e), want, "heavy rows {rows:?}: enrichment {e:?}");
    }
}

#[test]
fn a_two_by_two_sweep_with_two_replicas_gives_one_row_per_member() {
    let dir = scratch("grid");
    std::fs::create_dir_all(&dir).unwrap();
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(SMALL);
    let out = vibrobed(
        &[
            "sweep",
            file.to_str().unwrap(),
            "--frequency",
            "30:45:15",
            "--gamma",
            "2:3:1",
            "--replicas",
            "2",
            "--duration",
            "0.03",
            "--out",
            "grid",
            "--quiet",
        ],
        &dir,
    );
    println!("{out}");
    let csv = std::fs::read_to_string(dir.join("grid/sweep.csv")).unwrap();
    print!("{csv}");
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 8, "2 × 2 points × 2 replicas");
    let mut seen = Vec::new();
    for r in &rows {
        assert_eq!(r.len(), 10, "{r:?}");
        seen.push((r[0], r[1], r[2]));
        assert_eq!(
            r[3],
            if r[2] == "0" { "1" } else { "2" },
            "seed of replica {}",
            r[2]
        );
        for k in 4..9 {
            assert!(r[k].parse::<f64>().unwrap().is_finite(), "{r:?}");
        }
        assert!(State::parse(r[9]).is_some(), "state {:?}", r[9]);
    }
    for f in ["30", "45"] {
        for g in ["2", "3"] {
            for rep in ["0", "1"] {
                assert!(
                    seen.contains(&(f, g, rep)),
                    "no row for f {f}, Γ {g}, replica {rep}"
                );
            }
        }
    }
    // the replicas are different beds
    assert_ne!(rows[0][4], rows[1][4], "replicas 0 and 1 gave the same Δ");
    assert!(dir.join("grid/phase-diagram.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_member_of_an_ensemble_equals_a_single_run_of_its_point() {
    use vibrobed::sweep::{emit_jobs, member_from_run, members, run_ensemble};
    let dir = scratch("member");
    let mut s =
        Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(SMALL)).unwrap();
    s.time.duration = 0.03;
    let all = members(&s, &[40.0], &[2.0, 3.0], 2);
    // the ensemble: four members, two at a time
    let results = run_ensemble(&s, &all, 2, || {});
    // member 3 (Γ 3, replica 1) as a single `vibrobed run` of its emitted point
    emit_jobs(&dir, &s, &all).unwrap();
    let m = &all[3];
    let name = m.name();
    vibrobed(
        &[
            "run",
            &format!("points/{name}.toml"),
            "--out",
            &format!("runs/{name}"),
            "--backend",
            "cpu",
            "--quiet",
        ],
        &dir,
    );
    let model = vibrobed::model::Model::new(&m.scenario(&s));
    let single = member_from_run(&dir.join("runs").join(&name), m, &model).unwrap();
    let ens = results[3].as_ref().unwrap();
    assert_eq!(ens.member, *m);
    assert!(
        ens.particles == single.particles,
        "the ensemble's member ends in another state than the single run"
    );
    assert_eq!(ens.final_delta, single.final_delta);
    assert_eq!(ens.mean_delta, single.mean_delta);
    assert_eq!(ens.enrichment, single.enrichment);
    println!(
        "member {name}: {} particles bit-identical to the single run; Δ {:+.6}, enrichment {:?}, {}",
        ens.particles.len(),
        ens.final_delta,
        ens.enrichment,
        ens.state.name()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
