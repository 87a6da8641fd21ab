//! Trust, round four, for `resume`: it keeps the limits `run` enforces, a change of the
//! base's motion continues the base where it is and numbers the strobe by cycle, and a
//! resume never ends a run before the records it has.

use common::vibrobed;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use vibrobed::io::checkpoint::Checkpoint;

mod common;

const C200: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/scenarios/mixture-c-200-45hz-g2.25-vacuum.toml"
);

fn scratch(name: &str) -> common::Scratch {
    common::Scratch::new(&format!("trust-resume-{name}"))
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// `vibrobed args` that must end (a hang fails the test after a minute): (code, stderr).
fn bounded(args: &[&str]) -> (i32, String) {
    let mut child = common::command()
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code().unwrap_or(-1), err);
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("vibrobed {args:?} did not end within a minute");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn ok(args: &[&str]) -> String {
    let (code, out, err) = vibrobed(args);
    assert_eq!(code, 0, "vibrobed {args:?}: {code}\n{out}\n{err}");
    err
}

/// A run of Mixture C of 200 in vacuum, on one CPU thread, into `dir`, stopped at `stop`
/// s (a checkpoint) when given.
fn short_run(dir: &Path, duration: f64, stop: Option<f64>, extra: &[&str]) {
    let d = duration.to_string();
    let out = s(dir);
    let mut args = vec![
        "run",
        C200,
        "--duration",
        &d,
        "--out",
        &out,
        "--backend",
        "cpu",
        "--threads",
        "1",
    ];
    let st = stop.map(|x| x.to_string());
    if let Some(st) = &st {
        args.extend(["--stop-at", st]);
    }
    args.extend(extra);
    ok(&args);
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// Rewrites the run's checkpoint with `time.duration` = `d` (what a resume before the fix
/// could leave: a duration no run may have).
fn damage_duration(dir: &Path, d: f64) {
    let path = dir.join("checkpoint.bin");
    let bytes = std::fs::read(&path).unwrap();
    let run = Checkpoint::run_point(&bytes).unwrap();
    let model = vibrobed::common::model::Model::new(&run.scenario);
    let mut ck = Checkpoint::from_bytes(&bytes, &model).unwrap();
    ck.run.scenario.time.duration = d;
    ck.write(&path).unwrap();
}

#[test]
fn resume_duration_keeps_the_limits_of_run_and_mends_a_checkpoint_that_broke_them() {
    let dir = scratch("duration");
    short_run(&dir, 0.1, Some(0.02), &[]);
    for huge in ["1e300", "1e20"] {
        let (code, err) = bounded(&["resume", &s(&dir), "--duration", huge, "--threads", "1"]);
        println!("resume --duration {huge}: exit {code}: {}", err.trim());
        assert_ne!(code, 0, "resume --duration {huge} was taken");
        assert!(err.contains(&format!("--duration = {huge}")), "{err}");
        assert!(err.contains("time.duration"), "{err}");
    }
    // the checkpoint is as it was: a sane duration goes on
    let ck = Checkpoint::read(&dir.join("checkpoint.bin")).unwrap();
    assert_eq!(ck.0.run.scenario.time.duration, 0.1);

    // a checkpoint that holds a duration no run may have: the resume says how to go on, and
    // --duration or --set time.duration mends it
    damage_duration(&dir, 1e300);
    let (code, err) = bounded(&["resume", &s(&dir), "--threads", "1"]);
    println!(
        "resume of a damaged checkpoint: exit {code}: {}",
        err.trim()
    );
    assert_ne!(code, 0);
    assert!(err.contains("--duration"), "no way out named: {err}");
    let copy = scratch("duration-copy");
    for e in std::fs::read_dir(&*dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, copy.join(p.file_name().unwrap())).unwrap();
        }
    }
    let (code, err) = bounded(&["resume", &s(&dir), "--duration", "0.04", "--threads", "1"]);
    assert_eq!(
        code, 0,
        "resume --duration 0.04 of the damaged checkpoint: {err}"
    );
    let j = json(&dir.join("run.json"));
    println!(
        "mended with --duration: {} at {} s",
        j["status"], j["simulated_seconds"]
    );
    assert_eq!(j["status"], "finished");
    assert!((j["simulated_seconds"].as_f64().unwrap() - 0.04).abs() < 1e-5);
    let (code, err) = bounded(&[
        "resume",
        &s(&copy),
        "--set",
        "time.duration=0.03",
        "--threads",
        "1",
    ]);
    assert_eq!(code, 0, "resume --set time.duration=0.03: {err}");
    let j = json(&copy.join("run.json"));
    println!(
        "mended with --set: {} at {} s",
        j["status"], j["simulated_seconds"]
    );
    assert!((j["simulated_seconds"].as_f64().unwrap() - 0.03).abs() < 1e-5);
}

/// series.csv's column `name`.
fn column(dir: &Path, name: &str) -> Vec<f64> {
    let t = vibrobed::io::output::SeriesTable::read(dir).unwrap();
    t.column(name).unwrap()
}

fn strobe_cycles(dir: &Path) -> Vec<u64> {
    let mut k: Vec<u64> = std::fs::read_dir(dir.join("strobe"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter_map(|n| {
            n.strip_prefix("strobe-")?
                .strip_suffix(".csv")?
                .parse()
                .ok()
        })
        .collect();
    k.sort();
    k
}

#[test]
fn a_changed_frequency_continues_the_base_and_the_strobe_and_is_analysed_per_motion() {
    let dir = scratch("frequency");
    short_run(&dir, 0.2, Some(0.101), &[]);
    let err = ok(&[
        "resume",
        &s(&dir),
        "--set",
        "vibration.frequency=33",
        "--threads",
        "1",
    ]);
    println!("{}", err.trim());
    let j = json(&dir.join("run.json"));
    assert_eq!(j["status"], "finished", "{j}");
    // the base: no jump between rows, where the resume changed its motion or anywhere
    let (t, z) = (column(&dir, "t"), column(&dir, "base_z"));
    let g = 9.8;
    let a_omega = |f: f64| 2.25 * g / (2.0 * std::f64::consts::PI * f);
    let dt_row = t[1] - t[0];
    let limit = 1.05 * a_omega(33.0).max(a_omega(45.0)) * dt_row;
    let (worst, at) = z
        .windows(2)
        .zip(&t)
        .map(|(w, &t)| ((w[1] - w[0]).abs(), t))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
    println!(
        "largest change of base_z between rows: {worst:.3e} m at t = {at:.4} s (limit Aω·Δt = {limit:.3e} m)"
    );
    assert!(worst <= limit, "the base jumps {worst:e} m at t = {at}");
    // the motion it left, in run.json: 45 Hz to the end of its cycle after t = 0.101 s
    let m = &j["earlier_motions"][0];
    println!("earlier motion: {m}");
    assert_eq!(m["frequency_hz"], 45.0);
    let until = m["until_s"].as_f64().unwrap();
    assert!((until - 5.0 / 45.0).abs() < 1e-12, "until {until}");
    assert_eq!(j["scenario"]["vibration"]["start"].as_f64(), Some(until));
    // the strobe: one file a cycle, numbered on (45 Hz cycles 0-4, then 33 Hz cycles 5-7)
    let k = strobe_cycles(&dir);
    println!("strobe cycles {k:?}, run.json strobes {}", j["strobes"]);
    assert_eq!(k, (0..k.len() as u64).collect::<Vec<_>>());
    assert_eq!(k.len() as u64, j["strobes"].as_u64().unwrap());
    assert_eq!(k.len(), 5 + 3);
    // the analysis: cycles of each motion with its own frequency, numbered on
    ok(&["analyze", &s(&dir)]);
    let a = json(&dir.join("analysis.json"));
    let list = &a["motions"]["list"];
    println!(
        "analysis motions {list}; flight cycles {}",
        a["flight"]["cycle"]
    );
    assert_eq!(list[1]["frequency_hz"], 33.0);
    assert_eq!(list[1]["first_cycle"], 5);
    let cycles: Vec<u64> = a["flight"]["cycle"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap())
        .collect();
    // 45 Hz: cycles 0-4 end by 0.1111 s; 33 Hz: 5 from 0.1111 s, 6, and 7 from 0.1717 s,
    // whole enough at 0.2 s (93 % of it, past the 90 % a cycle needs)
    assert_eq!(cycles, (0..=7).collect::<Vec<u64>>());
}

#[test]
fn a_moved_start_is_refused_once_the_base_moves() {
    let dir = scratch("start");
    short_run(&dir, 0.1, Some(0.03), &[]);
    let (code, err) = bounded(&["resume", &s(&dir), "--set", "vibration.start=0.05"]);
    println!("exit {code}: {}", err.trim());
    assert_ne!(code, 0);
    assert!(err.contains("vibration.start"), "{err}");
}

fn files_under(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for sub in ["", "snapshots", "strobe"] {
        let d = dir.join(sub);
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_resume_that_would_end_before_the_records_is_refused_and_changes_nothing() {
    let dir = scratch("shorter");
    // checkpoints at 0.05 and 0.1 s, the run's end at 0.11 s
    short_run(&dir, 0.11, None, &["--checkpoint-every", "0.05"]);
    let before = files_under(&dir);
    let (code, err) = bounded(&["resume", &s(&dir), "--duration", "0.105", "--threads", "1"]);
    println!("exit {code}: {}", err.trim());
    assert_ne!(code, 0, "a shorter resume of a finished run was taken");
    assert!(err.contains("0.11"), "{err}");
    assert!(
        files_under(&dir) == before,
        "the refused resume changed the folder"
    );
    // lengthening goes on
    let (code, err) = bounded(&["resume", &s(&dir), "--duration", "0.12", "--threads", "1"]);
    assert_eq!(code, 0, "{err}");
    let j = json(&dir.join("run.json"));
    println!(
        "lengthened: {} at {} s",
        j["status"], j["simulated_seconds"]
    );
    assert!((j["simulated_seconds"].as_f64().unwrap() - 0.12).abs() < 1e-5);
}

/// A checkpoint names the fingerprint of the results of the engine that wrote it. A resume by
/// an engine whose results differ (the fingerprint rewritten here, as a build that changed a
/// result would have it) goes on with a note naming both; a resume by the same engine says
/// nothing of it. Mutation-checked: the note compared with the wrong fingerprint fails.
#[test]
fn a_checkpoint_of_an_engine_whose_results_differ_is_resumed_with_a_note() {
    let ours = vibrobed::app::RESULTS;
    let other = "0123456789abcdef";
    let mut notes = Vec::new();
    for (name, theirs) in [("same-engine", ours), ("other-engine", other)] {
        let dir = scratch(name);
        short_run(&dir, 0.02, Some(0.01), &[]);
        let path = dir.join("checkpoint.bin");
        let bytes = std::fs::read(&path).unwrap();
        let run = Checkpoint::run_point(&bytes).unwrap();
        assert_eq!(
            run.results.as_deref(),
            Some(ours),
            "the checkpoint's fingerprint"
        );
        let model = vibrobed::common::model::Model::new(&run.scenario);
        let mut ck = Checkpoint::from_bytes(&bytes, &model).unwrap();
        ck.run.results = Some(theirs.to_string());
        ck.write(&path).unwrap();
        let (code, err) = bounded(&["resume", &s(&dir), "--threads", "1"]);
        println!(
            "resume of a checkpoint of results {theirs}: exit {code}: {}",
            err.trim()
        );
        assert_eq!(code, 0, "{err}");
        assert_eq!(json(&dir.join("run.json"))["status"], "finished");
        notes.push(err.contains("another engine's"));
        if theirs == other {
            assert!(err.contains(other) && err.contains(ours), "{err}");
        }
    }
    assert_eq!(
        notes,
        [false, true],
        "a note only for the other engine's checkpoint"
    );
}
