//! Sweeps: the classifier on hand-made profiles, a 2×2-point, 2-replica sweep through the
//! binary on each backend, and a member of an ensemble against a single run of its point: on
//! the CPU bit for bit, on the GPU bit for bit against its point run alone on the GPU (also
//! when the replicas settle for different times) and within the cross-check's 1e-3 d of the
//! CPU run over a short horizon.

use vibrobed::app::sweep::{classify, State};
use vibrobed::common::layout::Particle;
use vibrobed::common::scenario::Scenario;
use vibrobed::host::cpu::NATIVE;
use vibrobed::measure::diagnostics::enrichment;

mod common;

const SMALL: &str = "scenarios/mixture-c-200-45hz-g2.25.toml";

fn scratch(name: &str) -> common::Scratch {
    common::Scratch::path(&format!("sweep-{name}"))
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
    let s = vibrobed::host::scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(SMALL),
    )
    .unwrap();
    let model = vibrobed::common::model::Model::new(&s);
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

/// Runs a 2 × 2-point, 2-replica sweep of `file` through the binary with `extra` arguments and
/// checks its rows; returns its stdout.
fn two_by_two(dir: &std::path::Path, file: &std::path::Path, extra: &[&str]) -> String {
    let mut args = vec![
        "sweep",
        file.to_str().unwrap(),
        "--frequency",
        "30:45:15",
        "--gamma",
        "2:3:1",
        "--replicas",
        "2",
        "--out",
        "grid",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let out = vibrobed(&args, dir);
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
        assert_eq!(r.len(), 11, "{r:?}");
        seen.push((r[0], r[1], r[2]));
        assert_eq!(
            r[3],
            if r[2] == "0" { "1" } else { "2" },
            "seed of replica {}",
            r[2]
        );
        for k in 4..10 {
            assert!(r[k].parse::<f64>().unwrap().is_finite(), "{r:?}");
        }
        assert!(State::parse(r[10]).is_some(), "state {:?}", r[10]);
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
    assert_ne!(rows[0][5], rows[1][5], "replicas 0 and 1 gave the same Δ");
    phase_diagram_is_drawn(&dir.join("grid"));
    out
}

/// The phase diagram: its stated size, a square in each point's majority colour, and in its
/// SVG twin the axes' labels, the legend and each point's replica count.
fn phase_diagram_is_drawn(dir: &std::path::Path) {
    let png = image::open(dir.join("phase-diagram.png"))
        .unwrap()
        .to_rgb8();
    assert_eq!(
        (png.width(), png.height()),
        vibrobed::io::export::plots::MAP_SIZE
    );
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let svg = std::fs::read_to_string(dir.join("phase-diagram.svg")).unwrap();
    // the title names the scenario and the shaking; the legend its rule for a tie
    for label in [
        "frequency f, Hz",
        "Γ",
        "mixed",
        "heavy-at-bottom",
        "/2",
        "phase diagram of ",
        " s each",
        "(a tie: the first listed)",
    ] {
        assert!(svg.contains(label), "phase-diagram.svg lacks {label:?}");
    }
    for state in csv.lines().skip(1).filter_map(|l| l.rsplit(',').next()) {
        let colour = State::parse(state).unwrap().colour();
        let n = png.pixels().filter(|p| p.0 == colour).count();
        // a square of 0.9 grid steps on a side is some thousands of pixels
        assert!(
            n > 2000,
            "{state}: {n} px of its colour in phase-diagram.png"
        );
    }
    println!("phase-diagram.png {}×{} px", png.width(), png.height());
}

#[test]
fn a_two_by_two_sweep_with_two_replicas_gives_one_row_per_member() {
    let dir = scratch("grid");
    std::fs::create_dir_all(&dir).unwrap();
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(SMALL);
    let out = two_by_two(&dir, &file, &["--duration", "0.03", "--backend", "cpu"]);
    assert!(out.contains("CPU threads"), "{out}");
}

#[test]
fn a_two_by_two_sweep_on_the_gpu_runs_as_one_ensemble() {
    if vibrobed::host::gpu::test_context().is_none() {
        return;
    }
    let dir = scratch("grid-gpu");
    std::fs::create_dir_all(&dir).unwrap();
    // settling cut to 0.004 s and 600 steps of shaking, to suit a software adapter
    let s = short(0.004, 600);
    let file = dir.join("small.toml");
    std::fs::write(&file, s.to_toml()).unwrap();
    let out = two_by_two(&dir, &file, &["--backend", "gpu"]);
    assert!(out.contains("as 1 ensemble of up to"), "{out}");
}

#[test]
fn a_member_of_an_ensemble_equals_a_single_run_of_its_point() {
    use vibrobed::app::sweep::{emit_jobs, member_from_run, members, run_ensemble};
    let dir = scratch("member");
    let mut s = vibrobed::host::scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(SMALL),
    )
    .unwrap();
    s.time.duration = 0.03;
    let all = members(&s, &[40.0], &[2.0, 3.0], 2);
    // the ensemble: four members, two at a time
    let results = run_ensemble(&s, &all, 2, || {});
    // member 3 (Γ 3, replica 1) as a single `vibrobed run` of its emitted point
    emit_jobs(&dir, &s, &all, "cpu").unwrap();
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
    let model = vibrobed::common::model::Model::new(&m.scenario(&s));
    let single = member_from_run(&dir.join("runs").join(&name), m, &model).unwrap();
    let ens = results[3].as_ref().unwrap();
    assert_eq!(ens.member, *m);
    assert!(
        ens.particles == single.particles,
        "the ensemble's member ends in another state than the single run"
    );
    assert_eq!(ens.final_segregation, single.final_segregation);
    assert_eq!(ens.mean_segregation, single.mean_segregation);
    assert_eq!(ens.enrichment, single.enrichment);
    println!(
        "member {name}: {} particles bit-identical to the single run; Δ {:+.6}, enrichment {:?}, {}",
        ens.particles.len(),
        ens.final_segregation,
        ens.enrichment,
        ens.state.name()
    );
}

/// The small scenario cut to a GPU test's length: `settle` s of settling at most, then
/// `steps` steps, a series row every 100 steps and a snapshot every 200.
fn short(settle: f64, steps: u64) -> Scenario {
    let mut s = vibrobed::host::scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(SMALL),
    )
    .unwrap();
    let dt = vibrobed::common::model::Model::new(&s).delta_t;
    s.settle.max_time = settle;
    s.time.duration = steps as f64 * dt;
    s.output.series_interval = 100.0 * dt;
    s.output.snapshot_interval = 200.0 * dt;
    s
}

/// Largest distance between the same particle in two beds, in diameters.
fn worst_distance(a: &[Particle], b: &[Particle], d: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            let (x, y) = (p.centre(), q.centre());
            ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2)).sqrt() / d
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_replica_of_a_gpu_ensemble_equals_its_point_run_alone_on_the_gpu() {
    use vibrobed::app::sweep::{members, run_member_gpu};
    let Some(ctx) = vibrobed::host::gpu::test_context() else {
        return;
    };
    // settling (to its 0.004 s limit: 2 checks), then 800 steps of shaking, with air; two
    // points and two seeds in one ensemble
    let s = short(0.004, 800);
    let all = members(&s, &[30.0, 45.0], &[2.0, 3.0], 2);
    let ens = vibrobed::app::sweep::ensemble::run_members(
        &ctx,
        &s,
        &all,
        vibrobed::sim::backend::GpuChoice::default(),
        |_| {},
    );
    assert_eq!(ens.len(), all.len());
    for (m, e) in all.iter().zip(&ens) {
        let e = e.as_ref().unwrap();
        let single =
            run_member_gpu(&ctx, &s, m, vibrobed::sim::backend::GpuChoice::default()).unwrap();
        let worst = worst_distance(&e.particles, &single.particles, 5e-4);
        let identical = e.particles == single.particles;
        println!(
            "{}: ensemble vs alone on the GPU: {} (largest distance {worst:.3e} d); Δ {:+.6} vs {:+.6}",
            m.name(),
            if identical { "bit-identical" } else { "differs" },
            e.final_segregation,
            single.final_segregation
        );
        assert!(
            identical,
            "{}: the replica differs from its point run alone by up to {worst:.3e} d (expected bit-identical: the same passes on the same data)",
            m.name()
        );
        assert_eq!(e.final_segregation, single.final_segregation);
        assert_eq!(e.enrichment, single.enrichment);
    }
}

#[test]
fn a_replica_of_a_gpu_ensemble_follows_the_cpu_run_of_its_point() {
    use vibrobed::app::sweep::{members, run_member};
    let Some(ctx) = vibrobed::host::gpu::test_context() else {
        return;
    };
    // no settling: the fill falls on the shaken base for 500 steps (a chaotic trajectory,
    // compared over a short horizon, with the cross-check's tolerance of 1e-3 d)
    let s = short(0.0, 500);
    let all = members(&s, &[30.0, 45.0], &[2.0, 3.0], 1);
    let ens = vibrobed::app::sweep::ensemble::run_members(
        &ctx,
        &s,
        &all,
        vibrobed::sim::backend::GpuChoice::default(),
        |_| {},
    );
    for (m, e) in all.iter().zip(&ens) {
        let e = e.as_ref().unwrap();
        let cpu = run_member(&s, m).unwrap();
        let worst = worst_distance(&e.particles, &cpu.particles, 5e-4);
        println!(
            "{}: GPU ensemble vs CPU: largest distance {worst:.3e} d (tolerance 1e-3 d); Δ {:+.6} vs {:+.6}",
            m.name(),
            e.final_segregation,
            cpu.final_segregation
        );
        assert!(
            worst < 1e-3,
            "{}: the GPU replica is {worst:.3e} d from the CPU run (tolerance 1e-3 d)",
            m.name()
        );
        assert!(
            (e.final_segregation - cpu.final_segregation).abs() < 1e-3,
            "{}: Δ {} on the GPU, {} on the CPU (tolerance 1e-3)",
            m.name(),
            e.final_segregation,
            cpu.final_segregation
        );
    }
}

#[test]
fn replicas_that_settle_at_different_times_each_equal_their_point_run_alone() {
    use vibrobed::app::sweep::{members, run_member_gpu};
    let Some(ctx) = vibrobed::host::gpu::test_context() else {
        return;
    };
    // the scenario's own settling rule (rms speed below 1e-3 m/s after the free-fall time):
    // each seed settles on its own step, so the replicas shake and record on shifted clocks
    let mut s = short(0.5, 600);
    s.settle = vibrobed::host::scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(SMALL),
    )
    .unwrap()
    .settle;
    let all = members(&s, &[45.0], &[2.5], 3);
    let ens = vibrobed::app::sweep::ensemble::run_members(
        &ctx,
        &s,
        &all,
        vibrobed::sim::backend::GpuChoice::default(),
        |_| {},
    );
    let mut times: Vec<f64> = ens
        .iter()
        .map(|e| e.as_ref().unwrap().settle_time)
        .collect();
    times.dedup();
    assert!(
        times.len() > 1,
        "every replica settled in {times:?} s: the test needs shifted clocks"
    );
    for (m, e) in all.iter().zip(&ens) {
        let e = e.as_ref().unwrap();
        let single =
            run_member_gpu(&ctx, &s, m, vibrobed::sim::backend::GpuChoice::default()).unwrap();
        println!(
            "{}: settled {:.4} s in the ensemble, {:.4} s alone; bit-identical: {}",
            m.name(),
            e.settle_time,
            single.settle_time,
            e.particles == single.particles
        );
        assert_eq!(e.settle_time, single.settle_time);
        assert!(e.particles == single.particles, "{}", m.name());
    }
}

/// Each checked bed's rebuild steps over `steps`, on the CPU: its fill, its frames (no
/// settling: it shakes from step 0), the lists rebuilt when the step begins stale.
fn cpu_rebuild_steps(s: &Scenario, m: &vibrobed::app::sweep::Member, steps: u64) -> Vec<u64> {
    use vibrobed::cpu::engine::Engine;
    let model = vibrobed::common::model::Model::new(&m.scenario(s));
    let mut engine = vibrobed::cpu::engine::CpuEngine::new(
        &model,
        vibrobed::sim::fill::fill(&model).unwrap(),
        &NATIVE,
    );
    let mut rebuilds = Vec::new();
    for k in 0..steps {
        if engine.state.lists_stale() {
            rebuilds.push(k);
        }
        engine.advance(&[model.frame(k)]).unwrap();
    }
    rebuilds
}

/// The premise is asserted: each checked bed rebuilds its lists several times (26–32 after its
/// first step), beds 0–3 on steps of their own (111 steps on which some do and some do not).
/// Mutation-checked: the neighbour-list skin ×100 (SKIN = 10 in model.rs: no bed moves half a
/// skin) fails with "f40-g2.5-r0 rebuilds its lists 0 times after its first step". The
/// ensemble and the runs alone take the passes, the executor whose workgroups span beds (auto
/// would take the fused step, one workgroup a bed, which never runs integrate.wgsl): the
/// displacement record of a workgroup's third replica dropped (the `else` of integrate.wgsl's
/// main) fails it: replica r2 of the ensemble, its lists never rebuilt, stops at step 700 with
/// "particles 2 and 3 overlap by 12.2 % of a diameter".
#[test]
fn seventy_beds_of_twenty_particles_each_equal_their_runs_alone() {
    use vibrobed::app::sweep::{members, run_member_gpu};
    let Some(ctx) = vibrobed::host::gpu::test_context() else {
        return;
    };
    // more replicas than a begin-step workgroup has threads, and beds so small that one
    // integrate workgroup spans four of them (the displacement record of all but its first
    // two goes straight to the replica's own): 20 particles in a cell 5 diameters wide, in
    // contact in four layers; no settling, 3000 steps, in which each bed rebuilds its lists
    // several times, on its own steps
    let mut s = short(0.0, 3000);
    s.particles.count = 20;
    s.container.width = 2.5e-3;
    let all = members(&s, &[40.0], &[2.5], 70);
    let passes =
        vibrobed::sim::backend::GpuChoice::from(vibrobed::sim::backend::GpuStepArg::Passes);
    let checked = [0usize, 1, 2, 3, 4, 33, 69];
    // the premise, on the CPU runs of the same beds (the GPU's follow them within the
    // cross-check's tolerance over such horizons): at least 3 rebuilds each after the first
    // step, and beds 0–3, one integrate workgroup, not rebuilding in step with each other
    let rebuilds: Vec<Vec<u64>> = checked
        .iter()
        .map(|&k| cpu_rebuild_steps(&s, &all[k], 3000))
        .collect();
    for (&k, r) in checked.iter().zip(&rebuilds) {
        let later: Vec<u64> = r.iter().copied().filter(|&t| t > 0).collect();
        println!(
            "{}: rebuilds its lists {} times after its first step (asserted ≥ 3), first at steps {:?}",
            all[k].name(),
            later.len(),
            &later[..later.len().min(5)]
        );
        assert!(
            later.len() >= 3,
            "{} rebuilds its lists {} times after its first step",
            all[k].name(),
            later.len()
        );
    }
    let own: usize = (1..3000u64)
        .filter(|t| {
            let n = rebuilds[..4].iter().filter(|r| r.contains(t)).count();
            n > 0 && n < 4
        })
        .count();
    println!("steps on which some of beds 0–3 rebuild and others do not: {own} (asserted > 0)");
    assert!(own > 0, "beds 0–3 rebuild on the same steps");
    let ens = vibrobed::app::sweep::ensemble::run_members(&ctx, &s, &all, passes, |_| {});
    for k in checked {
        let e = ens[k].as_ref().unwrap();
        let single = run_member_gpu(&ctx, &s, &all[k], passes).unwrap();
        assert!(
            e.particles == single.particles,
            "{}: the replica differs from its run alone by up to {:.3e} d",
            all[k].name(),
            worst_distance(&e.particles, &single.particles, 5e-4)
        );
    }
    println!("replicas 0, 1, 2, 3, 4, 33 and 69 of 70: bit-identical to their runs alone");
}

/// Mixture C's 200 particles in vacuum on springs of 6 N/m (not 250): shaken at Γ = 1 the bed
/// stays healthy, at Γ = 9 the base drives particles into it by 22 % of a diameter within the
/// first millisecond of shaking, above the health check's 10 %.
fn soft_bed() -> Scenario {
    let mut s = vibrobed::host::scenario::load(std::path::Path::new(
        "scenarios/mixture-c-200-45hz-g2.25-vacuum.toml",
    ))
    .unwrap();
    for law in [&mut s.contact.particle, &mut s.contact.wall] {
        law.k_n = 6.0;
        law.k_t = 6.0;
    }
    s.time.duration = 0.05;
    s.validate().unwrap();
    s
}

/// A member whose bed fails a health check while it shakes is reported as failed, with the
/// reason, and never recorded as a result; the member beside it has its result. On CPU
/// threads (through the command, sweep.csv and its exit status) and in a GPU ensemble.
/// Mutation-checked: the driver's health check at records taken out (the driver's look returning
/// the bed as it is) gives the Γ = 9 member a result ("mixed" with finite figures) and fails
/// this test.
#[test]
fn a_member_whose_bed_fails_its_health_check_is_reported_as_failed_with_the_reason() {
    let d = scratch("failing");
    std::fs::create_dir_all(&d).unwrap();
    let file = d.join("soft.toml");
    std::fs::write(&file, soft_bed().to_toml()).unwrap();
    let out = d.join("out");
    let (code, _, err) = common::vibrobed(&[
        "sweep",
        file.to_str().unwrap(),
        "--frequency",
        "30",
        "--gamma",
        "1:9:8",
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    println!("exit {code}\n{err}\n{csv}");
    assert_eq!(code, 1, "a sweep with a failed member exits 1: {err}");
    assert!(err.contains("1 of 2 members failed"), "{err}");
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    assert!(
        rows[0].starts_with("30,1,0,") && rows[0].ends_with(",mixed") && !rows[0].contains("nan"),
        "the healthy member has its result: {}",
        rows[0]
    );
    assert!(
        rows[1].starts_with(
            "30,9,0,1,nan,nan,nan,nan,nan,nan,\"failed: f30-g9-r0: health check failed at t = "
        ) && rows[1].contains("overlaps wall"),
        "the failed member says why: {}",
        rows[1]
    );
    let back = vibrobed::app::sweep::read_csv(&out.join("sweep.csv")).unwrap();
    assert_eq!(back[1].state, State::Failed);
    assert!(back[1]
        .reason
        .as_ref()
        .unwrap()
        .contains("health check failed"));

    // the same two members as one GPU ensemble
    let Some(ctx) = vibrobed::host::gpu::test_context() else {
        return;
    };
    let base = soft_bed();
    let members = vibrobed::app::sweep::members(&base, &[30.0], &[1.0, 9.0], 1);
    let got = vibrobed::app::sweep::ensemble::run_members(
        &ctx,
        &base,
        &members,
        vibrobed::sim::backend::GpuChoice::default(),
        |_| {},
    );
    let ok = got[0].as_ref().expect("the Γ = 1 member runs");
    let e = got[1].as_ref().expect_err("the Γ = 9 member fails");
    println!("GPU ensemble: Γ = 1 {:?}; Γ = 9: {e:#}", ok.state);
    assert!(
        format!("{e:#}").contains("f30-g9-r0: health check failed at t = "),
        "{e:#}"
    );
}

/// How a CPU sweep shares its threads out: one member a thread on the serial step where there
/// are at least as many members as threads, else the threads shared out among the members
/// (each on its team), never more threads in all than asked for.
#[test]
fn a_cpu_sweep_runs_one_member_a_thread_or_shares_the_threads_out() {
    use vibrobed::app::sweep::members_at_once;
    for (threads, members, want) in [
        (2, 8, (2, 1)),
        (2, 2, (2, 1)),
        (2, 1, (1, 2)),
        (4, 3, (3, 1)),
        (8, 2, (2, 4)),
        (1, 5, (1, 1)),
        (0, 3, (1, 1)),
    ] {
        let got = members_at_once(threads, members);
        println!(
            "{threads} threads, {members} members: {} at once on {} threads each",
            got.0, got.1
        );
        assert_eq!(got, want, "{threads} threads, {members} members");
        assert!(got.0 * got.1 <= threads.max(1));
    }
}
