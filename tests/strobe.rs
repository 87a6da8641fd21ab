//! Cycle-locked records (`output.strobe`): the strobe snapshots land at the stated phase of
//! the base cycle to within one step, a resumed run writes the same strobe files as an
//! uninterrupted one, and the CPU and a GPU write the same bytes for the same state.

use common::vibrobed;
use std::path::{Path, PathBuf};
use vibrobed::app::drive::{self, Bed, Now, Records, WallTimes};
use vibrobed::host::cpu::NATIVE;
use vibrobed::io::output::{write_strobe, Snapshot};
use vibrobed::sim::driver::{Driver, Flow};

mod common;

const SMALL: &str = "scenarios/mixture-c-200-45hz-g2.25.toml";

fn scratch(name: &str) -> common::Scratch {
    common::Scratch::new(&format!("strobe-{name}"))
}

/// The small shipped scenario with the strobe on at `phase`, written into `dir`.
fn strobed(dir: &Path, phase: f64) -> PathBuf {
    let mut s =
        vibrobed::host::scenario::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(SMALL).as_path())
            .unwrap();
    s.output.strobe = true;
    s.output.strobe_phase = phase;
    s.output.snapshots = false;
    let p = dir.join("strobed.toml");
    std::fs::write(&p, toml::to_string(&s).unwrap()).unwrap();
    p
}

fn ok(args: &[&str]) -> String {
    let (code, out, err) = vibrobed(args);
    assert_eq!(
        code, 0,
        "vibrobed {args:?} exited with {code}\n{out}\n{err}"
    );
    out
}

/// The strobe files of a run, by name.
fn strobe_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("strobe"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

#[test]
fn strobe_snapshots_land_at_the_stated_phase_within_one_step() {
    let dir = scratch("phase");
    let phase = 0.3;
    let file = strobed(&dir, phase);
    let out = dir.join("run");
    let duration = 0.1;
    ok(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration",
        &duration.to_string(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    let model = vibrobed::io::export::run_model(&out).unwrap();
    let (f, dt, a) = (
        model.scenario.vibration.frequency,
        model.delta_t,
        model.amplitude,
    );
    let files = strobe_files(&out);
    // cycles k = 0, 1, … whose phase point t = (k + φ)/f lies within the run
    let want = ((duration * f - phase).floor() + 1.0) as usize;
    assert_eq!(
        files.len(),
        want,
        "one strobe snapshot a cycle over {duration} s at {f} Hz"
    );
    let mut worst = 0.0f64;
    for (k, p) in files.iter().enumerate() {
        let s = Snapshot::read_for(p, &model).unwrap();
        assert_eq!(
            s.step as f64 * dt,
            s.t,
            "{}: t is the step's time",
            p.display()
        );
        // the phase error in steps, from the cycle's own phase point
        let err = (s.t - (k as f64 + phase) / f).abs() / dt;
        worst = worst.max(err);
        let z = a * (2.0 * std::f64::consts::PI * phase).sin();
        assert!(
            (s.base_z - z).abs() <= a * 2.0 * std::f64::consts::PI * f * dt,
            "{}: base at {:e} m, at phase {phase} it is at {z:e} m",
            p.display(),
            s.base_z
        );
    }
    println!(
        "{} strobe snapshots at phase {phase}: largest distance from the phase point {worst:.3} steps (Δt = {dt:e} s)",
        files.len()
    );
    assert!(
        worst <= 1.0,
        "a strobe snapshot {worst} steps from its phase"
    );
    let json = std::fs::read_to_string(out.join("run.json")).unwrap();
    assert!(json.contains(&format!("\"strobes\": {want}")), "{json}");
}

#[test]
fn a_resumed_run_writes_the_strobe_files_of_an_uninterrupted_one() {
    let dir = scratch("resume");
    let file = strobed(&dir, 0.75);
    let (full, part) = (dir.join("full"), dir.join("part"));
    let common = ["--duration", "0.08", "--quiet", "--backend", "cpu"];
    let f = file.to_str().unwrap();
    ok(&[&["run", f, "--out", full.to_str().unwrap()], &common[..]].concat());
    ok(&[
        &[
            "run",
            f,
            "--out",
            part.to_str().unwrap(),
            "--stop-at",
            "0.0431",
        ],
        &common[..],
    ]
    .concat());
    let before = strobe_files(&part).len();
    ok(&["resume", part.to_str().unwrap(), "--quiet"]);
    let (a, b) = (strobe_files(&full), strobe_files(&part));
    assert_eq!(
        a.iter().map(|p| p.file_name()).collect::<Vec<_>>(),
        b.iter().map(|p| p.file_name()).collect::<Vec<_>>(),
        "the same strobe files"
    );
    for (x, y) in a.iter().zip(&b) {
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{} differs after the resume",
            y.display()
        );
    }
    let json = std::fs::read_to_string(part.join("run.json")).unwrap();
    assert!(
        json.contains(&format!("\"strobes\": {}", a.len())),
        "{json}"
    );
    println!(
        "{} strobe files equal byte for byte, {before} written before the stop at 0.0431 s",
        a.len()
    );
}

/// Strobe snapshots written through the driver into a folder, as a run writes them.
struct Strobes(PathBuf, Vec<u64>);

impl Records for Strobes {
    fn row(&mut self, _: &mut dyn Bed, _: &Now) -> anyhow::Result<()> {
        Ok(())
    }
    fn snapshot(&mut self, _: &mut dyn Bed, _: &Now) -> anyhow::Result<()> {
        Ok(())
    }
    fn strobe(&mut self, bed: &mut dyn Bed, now: &Now, cycle: u64) -> anyhow::Result<()> {
        let s = Snapshot {
            t: bed.time(),
            step: bed.step(),
            base_z: now.base_z,
            particles: now.particles.to_vec(),
        };
        write_strobe(&self.0, cycle, &s)?;
        self.1.push(cycle);
        Ok(())
    }
}

#[test]
fn the_cpu_and_a_gpu_write_the_same_strobe_bytes_for_the_same_state() {
    // Mutation-checked: the CPU not given the GPU's state (the restore taken out) writes other
    // bytes and this fails.
    let Some(ctx) = vibrobed::host::gpu::test_context() else {
        return;
    };
    let mut model = vibrobed::app::bench::mixture_a(1000, true);
    model.scenario.output.strobe = true;
    model.scenario.output.strobe_phase = 0.5;
    model.scenario.settle.max_time = 0.0;
    let fill = vibrobed::app::bench::packed_fill(&model);
    let mut cpu = vibrobed::sim::Simulation::cpu(model.clone(), fill.clone(), &NATIVE);
    cpu.advance(300).unwrap();
    let state = cpu.engine.state();
    let mut engine = vibrobed::gpu::engine::GpuEngine::new(ctx, &model, &state.particles);
    engine.upload(&state);
    let mut gpu = vibrobed::sim::Simulation::new(model.clone(), Box::new(engine));
    // the GPU steps on from there with its own passes (issue 44: an engine that never stepped
    // only proved the upload and the read-back); the CPU then takes the state the GPU reached,
    // so both write one state
    gpu.advance(50).unwrap();
    let reached = gpu.engine.state();
    cpu.engine.restore(&reached);
    let dir = scratch("cpu-gpu");
    let strobe = Driver::new(&model, &fill).cadence.strobe.unwrap();
    let step = strobe.step(2);
    let mut seen = Vec::new();
    for (name, sim) in [("cpu", &mut cpu), ("gpu", &mut gpu)] {
        sim.step = step;
        let mut rec = Strobes(dir.join(name), Vec::new());
        // the records at this step, then the driver's turn back
        let mut drive = Driver::shaking_at(&model, step);
        drive.pause_at = Some(step);
        let walls = &mut WallTimes::default();
        let flow = drive::run(&mut drive, sim, &mut rec, &|| false, &mut || false, walls);
        assert_eq!(flow.unwrap(), Flow::Paused);
        assert_eq!(
            rec.1,
            vec![2],
            "{name}: the strobe of cycle 2 at step {step}"
        );
        seen.push(std::fs::read(dir.join(name).join("strobe-000002.csv")).unwrap());
    }
    assert!(
        seen[0] == seen[1],
        "the CPU's and the GPU's strobe bytes differ"
    );
    println!(
        "cycle 2 at step {step}: {} bytes, the same on the CPU and the GPU",
        seen[0].len()
    );
}
