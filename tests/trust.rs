//! What a user trips over: runs written over, signals in every phase, a bed failing while it
//! settles, writes that fail, a CPU team stopping on an overflow between rebuilds.

use common::{command, vibrobed, vibrobed_in};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

mod common;

const VACUUM: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/scenarios/mixture-a-vacuum.toml"
);

/// A fresh empty folder for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrobed-trust-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run_ok(args: &[&str]) -> String {
    let (code, out, err) = vibrobed(args);
    assert_eq!(
        code, 0,
        "vibrobed {args:?} exited with {code}\n{out}\n{err}"
    );
    out
}

/// Mixture A without air, settling for `settle` s (its speed threshold out of reach), in
/// `dir`.
fn long_settling(dir: &Path, settle: f64) -> PathBuf {
    let text = std::fs::read_to_string(VACUUM)
        .unwrap()
        .replace("max_time = 0.5", &format!("max_time = {settle}"))
        .replace("speed = 1e-3", "speed = 1e-12");
    let p = dir.join("long-settling.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Sends `signals` (space-separated, e.g. "-TERM -INT") to a child process from one shell,
/// so that several arrive microseconds apart: two signals sent by two `kill` processes
/// arrive milliseconds apart, time enough for a fast run to stop on the first alone.
fn signal(pid: u32, signals: &str) {
    let script: String = signals
        .split_whitespace()
        .map(|s| format!("kill {s} {pid} && "))
        .collect();
    let ok = std::process::Command::new("sh")
        .args(["-c", &format!("{script}true")])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {signals} {pid}");
}

/// Starts `vibrobed args`, sends `signals` (name, delay after the start) and waits: (exit
/// code, stderr, wall seconds from the last signal to the exit).
fn interrupted(args: &[&str], signals: &[(&str, f64)]) -> (i32, String, f64) {
    use std::io::Read;
    let mut child = command()
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    for (name, at) in signals {
        let wait = Duration::from_secs_f64(*at).saturating_sub(start.elapsed());
        std::thread::sleep(wait);
        signal(child.id(), name);
    }
    let sent = Instant::now();
    let status = child.wait().unwrap();
    let latency = sent.elapsed().as_secs_f64();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (status.code().unwrap_or(-1), err, latency)
}

#[test]
fn a_folder_holding_a_run_is_refused_unless_overwrite_and_no_out_makes_a_new_folder() {
    let d = scratch("out");
    let out = d.join("a");
    let o = out.to_str().unwrap();
    let common = ["--duration", "0.004", "--quiet", "--backend", "cpu"];
    run_ok(&[&["run", VACUUM, "--out", o], &common[..]].concat());
    // a stale snapshot past the new run's count, as an earlier longer run leaves
    let stale = out.join("snapshots/snapshot-000099.csv");
    std::fs::write(&stale, "stale").unwrap();
    let (code, _, err) = vibrobed(&[&["run", VACUUM, "--out", o], &common[..]].concat());
    println!("second run into {o}: {code}, {}", err.trim());
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("holds a run")
            && err.contains("run.json (finished")
            && err.contains("--overwrite"),
        "{err}"
    );
    assert!(err.contains(&format!("vibrobed resume {o}")), "{err}");
    assert!(
        out.join("run.json").exists() && stale.exists(),
        "a refused run touches nothing"
    );
    run_ok(&[&["run", VACUUM, "--out", o, "--overwrite"], &common[..]].concat());
    assert!(!stale.exists(), "--overwrite clears the old snapshots");
    let snaps = std::fs::read_dir(out.join("snapshots")).unwrap().count();
    println!("after --overwrite: {snaps} files in snapshots/");
    assert_eq!(
        snaps, 2,
        "0.004 s with snapshots every 0.01 s: the first and the last"
    );

    // no --out: runs/STEM-N, one per run, with runs/latest pointing at the newest
    for k in 1..=2 {
        let (code, out, err) = vibrobed_in(Some(&d), &[&["run", VACUUM], &common[..]].concat());
        assert_eq!(code, 0, "{err}");
        let want = format!("runs/mixture-a-vacuum-{k}");
        assert!(out.contains(&want), "run {k} went elsewhere: {out}");
        assert!(d.join(&want).join("run.json").exists());
        let link = std::fs::read_link(d.join("runs/latest")).unwrap();
        println!("run {k}: {want}, runs/latest -> {}", link.display());
        assert_eq!(link, PathBuf::from(format!("mixture-a-vacuum-{k}")));
    }
}

/// SIGINT while the bed settles writes a checkpoint within a second; resuming it gives the
/// uninterrupted run bit for bit. A second signal ends the run at once, saying what it kept.
#[test]
fn a_run_interrupted_while_settling_resumes_bit_identical() {
    let d = scratch("settle");
    let scenario = long_settling(&d, 0.15);
    let s = scenario.to_str().unwrap();
    let (full, part) = (d.join("full"), d.join("part"));
    let common = ["--duration", "0.004", "--quiet", "--backend", "cpu"];
    run_ok(&[&["run", s, "--out", full.to_str().unwrap()], &common[..]].concat());
    let args = [&["run", s, "--out", part.to_str().unwrap()], &common[..]].concat();
    let (code, err, latency) = interrupted(&args, &[("-INT", 1.5)]);
    println!("interrupted while settling: exit {code} {latency:.3} s after the signal\n{err}");
    assert_eq!(code, 130, "{err}");
    assert!(
        latency < 1.0,
        "the run took {latency} s to stop (limit 1 s)"
    );
    assert!(err.contains("signal: stopping at the next record"), "{err}");
    assert!(part.join("checkpoint.bin").exists() && !part.join("series.csv").exists());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(part.join("run.json")).unwrap()).unwrap();
    println!(
        "run.json: status {}, stopped after {} s of settling",
        json["status"], json["stopped_while_settling_s"]
    );
    assert_eq!(json["status"], "interrupted");
    assert!(json["stopped_while_settling_s"].as_f64().unwrap() < 0.15);
    run_ok(&["resume", part.to_str().unwrap(), "--quiet"]);
    for f in [
        "series.csv",
        "snapshots/snapshot-000000.csv",
        "snapshots/snapshot-000001.csv",
    ] {
        let (a, b) = (
            std::fs::read(full.join(f)).unwrap(),
            std::fs::read(part.join(f)).unwrap(),
        );
        println!("{f}: {} bytes, identical: {}", a.len(), a == b);
        assert!(a == b, "{f} differs from the uninterrupted run's");
    }

    // two signals microseconds apart (two kinds, which the kernel never merges): the
    // second ends the run before the next record
    let again = d.join("again");
    let args = [&["run", s, "--out", again.to_str().unwrap()], &common[..]].concat();
    let (code, err, latency) = interrupted(&args, &[("-TERM -INT", 1.0)]);
    println!("two signals: exit {code} {latency:.3} s after the second\n{err}");
    assert_eq!(code, 130, "{err}");
    assert!(
        err.contains("second signal: stopping at once; kept: nothing yet"),
        "{err}"
    );
}

/// A bed that fails while it settles is caught by the health checks within a chunk and said
/// to fail while settling; its run.json says so, and render and export read what it wrote.
#[test]
fn health_checks_run_while_settling_and_a_failed_run_writes_run_json() {
    let d = scratch("soft");
    // springs a thousand times softer than the seed's: the bed sinks into the base
    let text = std::fs::read_to_string(VACUUM)
        .unwrap()
        .replace("k_n = 250.0", "k_n = 0.2")
        .replace("k_t = 250.0", "k_t = 0.2");
    let scenario = d.join("soft.toml");
    std::fs::write(&scenario, text).unwrap();
    let out = d.join("run");
    let o = out.to_str().unwrap();
    let (code, _, err) = vibrobed(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        o,
        "--quiet",
        "--backend",
        "cpu",
    ]);
    println!("soft bed: exit {code}\n{err}");
    assert_eq!(code, 1);
    assert!(
        err.contains("health check failed while settling, t = ") && err.contains("overlaps"),
        "{err}"
    );
    assert!(err.contains("edit the scenario and run again"), "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    println!(
        "run.json status {} reason {}",
        json["status"], json["reason"]
    );
    assert_eq!(json["status"], "failed");
    assert!(json["reason"].as_str().unwrap().contains("while settling"));
    for cmd in [vec!["render", o, "--backend", "cpu"], vec!["export", o]] {
        let (code, _, err) = vibrobed(&cmd);
        println!("{}: exit {code}, {}", cmd[0], err.trim());
        assert_eq!(code, 0, "{err}");
        assert!(
            err.contains("failed after"),
            "{} gives no note: {err}",
            cmd[0]
        );
    }
}

/// `resume --set` changes a parameter the health advice names and goes on; a change of the
/// bed or of Δt is refused by name.
#[test]
fn resume_set_changes_a_parameter_and_refuses_what_a_run_cannot_change() {
    let d = scratch("set");
    let out = d.join("run");
    let o = out.to_str().unwrap();
    let air = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/mixture-a.toml");
    run_ok(&[
        "run",
        air,
        "--out",
        o,
        "--duration",
        "0.004",
        "--stop-at",
        "0.002",
        "--quiet",
        "--backend",
        "cpu",
    ]);
    for (set, want) in [
        ("particles.count=5", "keeps its bed"),
        ("time.c=0.05", "Δt"),
        ("gas.sweeps=0", "gas.sweeps"),
        ("gas.sweeps", "KEY=VALUE"),
    ] {
        let (code, _, err) = vibrobed(&["resume", o, "--set", set, "--quiet"]);
        println!("--set {set}: exit {code}, {}", err.trim());
        assert_eq!(code, 1, "{err}");
        assert!(err.contains(want), "--set {set}: {err}");
    }
    // the engine itself takes the change: the checkpoint's last gas update took more sweeps
    // than 22 (48: it stops on the residual); resumed with at most 22, to a checkpoint at 3 ms,
    // the last update took exactly 22 (mutation-checked: CpuEngine::restore keeping the
    // checkpoint's gas parameters fails with "the engine's last gas update took 56 sweeps (the
    // scenario says 22)"; run.json alone had shown 300 with it)
    let ck = out.join("checkpoint.bin");
    let sweeps = |ck: &Path| {
        let (c, _) = vibrobed::io::checkpoint::Checkpoint::read(ck).unwrap();
        (
            c.state.gas.as_ref().expect("the run has air").sweeps,
            c.run.scenario.gas.sweeps,
            c.run.t,
        )
    };
    let (before, _, t0) = sweeps(&ck);
    run_ok(&[
        "resume",
        o,
        "--set",
        "gas.sweeps=22",
        "--stop-at",
        "0.003",
        "--quiet",
    ]);
    let (after, scenario, t1) = sweeps(&ck);
    println!(
        "the last gas update took {before} sweeps at t = {t0} s; resumed with gas.sweeps=22, {after} at t = {t1} s (the scenario's gas.sweeps {scenario})"
    );
    assert!(before > 22, "the run's own updates take {before} sweeps");
    assert!(t1 > t0, "the resumed run wrote a checkpoint at {t1} s");
    assert_eq!(
        (after, scenario),
        (22, 22),
        "the engine's last gas update took {after} sweeps (the scenario says {scenario})"
    );
    run_ok(&["resume", o, "--set", "gas.sweeps=300", "--quiet"]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    println!(
        "after --set: status {}, gas.sweeps {}",
        json["status"], json["scenario"]["gas"]["sweeps"]
    );
    assert_eq!(json["status"], "finished");
    assert_eq!(json["scenario"]["gas"]["sweeps"], 300);
}

/// A sweep stopped by a signal writes its finished members to sweep.csv; the same command
/// goes on with the others, and the result is the uninterrupted sweep's, row for row.
#[test]
fn an_interrupted_sweep_keeps_its_finished_members_and_goes_on() {
    let d = scratch("sweep");
    let args = |out: &Path| -> Vec<String> {
        [
            "sweep",
            VACUUM,
            "--frequency",
            "30",
            "--gamma",
            "3.5",
            "--replicas",
            "2",
            "--duration",
            "0.004",
            "--threads",
            "1",
            "--backend",
            "cpu",
            "--quiet",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([out.to_str().unwrap().to_string()])
        .collect()
    };
    let whole = d.join("whole");
    let a: Vec<String> = args(&whole);
    let t0 = Instant::now();
    run_ok(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    let per_member = t0.elapsed().as_secs_f64() / 2.0;
    let part = d.join("part");
    let a: Vec<String> = args(&part);
    let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
    // the signal lands while the second member runs
    let (code, err, latency) = interrupted(&a, &[("-INT", 1.5 * per_member)]);
    println!(
        "sweep interrupted after {:.2} s: exit {code}, {latency:.3} s later\n{err}",
        1.5 * per_member
    );
    assert_eq!(code, 130, "{err}");
    assert!(latency < 1.0, "the sweep took {latency} s to stop");
    assert!(err.contains("1 of 2 members in"), "{err}");
    let rows = std::fs::read_to_string(part.join("sweep.csv")).unwrap();
    assert_eq!(
        rows.lines().count(),
        2,
        "a header and the finished member:\n{rows}"
    );
    let (code, _, err) = vibrobed(&a);
    println!("going on: exit {code}, {}", err.trim());
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("1 of 2 members are already"), "{err}");
    let (x, y) = (
        std::fs::read_to_string(whole.join("sweep.csv")).unwrap(),
        std::fs::read_to_string(part.join("sweep.csv")).unwrap(),
    );
    println!("{y}");
    assert_eq!(
        x, y,
        "the continued sweep differs from the uninterrupted one"
    );
    // another sweep into the same folder is refused
    let other: Vec<&str> = a
        .iter()
        .map(|s| if *s == "3.5" { "3.0" } else { s })
        .collect();
    let (code, _, err) = vibrobed(&other);
    println!("another sweep: exit {code}, {}", err.trim());
    assert_eq!(code, 1);
    assert!(err.contains("holds another sweep"), "{err}");
}

/// A write that fails leaves no temporary file behind.
#[test]
fn a_failed_write_leaves_no_temporary_file() {
    let d = scratch("tmp");
    let path = d.join("out.csv");
    let r = vibrobed::io::output::atomic(&path, |out| {
        use std::io::Write;
        out.write_all(b"half a file")?;
        Err(std::io::Error::other("the disk is full"))
    });
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    println!("failed write: {r:?}; left in the folder: {left:?}");
    assert!(r.is_err());
    assert!(left.is_empty(), "left behind: {left:?}");
    vibrobed::io::output::write_atomic(&path, "whole").unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "whole");
}

/// Thirteen particles close in on one between list rebuilds: the slot overflow comes on a
/// step that does not rebuild the lists. Every thread of the team must stop on it (a thread
/// that read the flags after the end-of-step barrier could see the next step's and leave the
/// others waiting). Many threads on few cores, many times, each under a watchdog.
#[test]
fn the_cpu_team_stops_together_on_an_overflow_between_rebuilds() {
    use vibrobed::app::bench::{mixture_a, packed_fill};
    let model = mixture_a(1000, false);
    let d = model.d_max() as f32;
    let dt = model.delta_t as f32;
    let mut particles = packed_fill(&model);
    let centre = [0.0125f32, 0.04];
    particles[0].pos = centre;
    particles[0].vel = [0.0, 0.0];
    let gap = 1e-6f32;
    // 8 µm in the first step, less the ring's own push outward (its members overlap each
    // other): the gap closes within it, and far short of the half skin (25 µm) that rebuilds
    let speed = 8.0 * gap / dt;
    for (k, p) in particles.iter_mut().enumerate().take(14).skip(1) {
        let a = std::f32::consts::TAU * k as f32 / 13.0;
        let (c, s) = (a.cos(), a.sin());
        p.pos = [centre[0] + (d + gap) * c, centre[1] + (d + gap) * s];
        p.vel = [-speed * c, -speed * s];
    }
    let (tx, rx) = std::sync::mpsc::channel();
    let state0 = vibrobed::engine::CpuEngine::new(&model, particles).state;
    let trials = 300;
    std::thread::spawn(move || {
        for _ in 0..trials {
            let mut state = state0.duplicate();
            let frames = vec![vibrobed::base::layout::Frame::default(); 4];
            let stopped = vibrobed::cpu::team::advance(&mut state, &frames, 8);
            if tx.send((stopped, state.failure())).is_err() {
                return;
            }
        }
    });
    for trial in 0..trials {
        let (stopped, failure) = rx
            .recv_timeout(Duration::from_secs(60))
            .unwrap_or_else(|_| panic!("trial {trial}: the team hangs (no answer in 60 s)"));
        if trial == 0 {
            println!("stopped at step {stopped:?}: {failure:?}");
        }
        assert_eq!(
            stopped,
            Some(1),
            "the overflow is on the second step, which does not rebuild"
        );
        assert!(
            matches!(
                failure,
                Some(vibrobed::base::error::SimError::SlotOverflow {
                    needed: 13,
                    particle: 0,
                    ..
                })
            ),
            "{failure:?}"
        );
    }
    println!("{trials} trials with 8 threads: every one stopped at step 1");
}

/// `render` and `export` stop within a second of a signal, saying what they wrote.
#[test]
fn render_and_export_stop_on_a_signal() {
    let d = scratch("render");
    let out = d.join("run");
    let o = out.to_str().unwrap();
    run_ok(&[
        "run",
        VACUUM,
        "--out",
        o,
        "--duration",
        "0.002",
        "--quiet",
        "--backend",
        "cpu",
    ]);
    // 3000 snapshots (copies of the first): more than either command gets through in the
    // second before the signal, however fast the machine
    let first = out.join("snapshots/snapshot-000000.csv");
    for k in 2..3000 {
        std::fs::copy(&first, out.join(format!("snapshots/snapshot-{k:06}.csv"))).unwrap();
    }
    for (cmd, kept) in [
        (vec!["render", o, "--backend", "cpu"], "frames in"),
        (vec!["export", o], "snapshots in"),
    ] {
        let (code, err, latency) = interrupted(&cmd, &[("-INT", 1.0)]);
        println!(
            "{}: exit {code} {latency:.3} s after the signal; {}",
            cmd[0],
            err.trim()
        );
        assert_eq!(code, 130, "{err}");
        assert!(latency < 1.0, "{} took {latency} s to stop", cmd[0]);
        assert!(
            err.contains("interrupted; kept: ") && err.contains(kept),
            "{err}"
        );
    }
}

/// A resume whose series.csv is gone names the file.
#[test]
fn a_resume_missing_its_series_names_the_file() {
    let d = scratch("series");
    let out = d.join("run");
    let o = out.to_str().unwrap();
    run_ok(&[
        "run",
        VACUUM,
        "--out",
        o,
        "--duration",
        "0.004",
        "--stop-at",
        "0.002",
        "--quiet",
        "--backend",
        "cpu",
    ]);
    std::fs::remove_file(out.join("series.csv")).unwrap();
    let (code, _, err) = vibrobed(&["resume", o, "--quiet"]);
    println!("resume without series.csv: exit {code}, {}", err.trim());
    assert_eq!(code, 1);
    assert!(err.contains(&format!("{o}/series.csv")), "{err}");
}
