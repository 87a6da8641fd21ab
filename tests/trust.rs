//! What a user trips over: runs written over, signals in every phase, a bed failing while it
//! settles, writes that fail, a CPU team stopping on an overflow between rebuilds.

use common::{command, vibrobed, vibrobed_in};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use vibrobed::host::cpu::NATIVE;

mod common;

const VACUUM: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/scenarios/mixture-a-vacuum.toml"
);

/// A fresh empty folder for one test, removed when it passes.
fn scratch(name: &str) -> common::Scratch {
    common::Scratch::new(&format!("trust-{name}"))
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

/// Starts `vibrobed args`, waits for `ready` (an event the program shows: a run.json written,
/// a first frame, a line of its stderr so far), sends `signals` and waits for the exit: (exit code, stderr, wall
/// seconds from the signals to the exit, printed, not judged: what a stop kept is the test).
/// A program that exits before it is ready is not signalled; one that has not exited five
/// minutes after the signals is killed and fails the test (a hang, not a slow machine).
fn interrupted(args: &[&str], signals: &str, ready: &dyn Fn(&str) -> bool) -> (i32, String, f64) {
    use std::io::Read;
    use std::sync::{Arc, Mutex};
    let mut child = command()
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // stderr is read beside the wait, so that a full pipe cannot stall the child
    let mut pipe = child.stderr.take().unwrap();
    let so_far = Arc::new(Mutex::new(String::new()));
    let reader = {
        let so_far = so_far.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(n @ 1..) = pipe.read(&mut buf) {
                so_far
                    .lock()
                    .unwrap()
                    .push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        })
    };
    let mut exited = None;
    while exited.is_none() && !ready(&so_far.lock().unwrap()) {
        exited = child.try_wait().unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    let sent = Instant::now();
    if exited.is_none() {
        signal(child.id(), signals);
    }
    let status = loop {
        if let Some(s) = exited.or_else(|| child.try_wait().unwrap()) {
            break s;
        }
        if sent.elapsed() > Duration::from_secs(300) {
            let _ = child.kill();
            panic!("vibrobed {args:?} did not stop within 300 s of {signals}");
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let latency = sent.elapsed().as_secs_f64();
    reader.join().unwrap();
    let err = so_far.lock().unwrap().clone();
    (status.code().unwrap_or(-1), err, latency)
}

/// Whether `dir` holds at least one entry.
fn holds_any(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some())
}

/// The number a stop's "kept: N …" line starts with.
fn kept_count(err: &str) -> Option<usize> {
    let after = &err[err.find("kept: ")? + "kept: ".len()..];
    after.split_whitespace().next()?.parse().ok()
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
    // the command to go on in the form the user started this one: cargo sets CARGO for
    // what it runs (as for these tests), a binary started by hand has none
    assert!(
        err.contains("`cargo run") && err.contains(&format!("-- resume {o}`")),
        "{err}"
    );
    let by_hand = common::command()
        .env_remove("CARGO")
        .args([&["run", VACUUM, "--out", o], &common[..]].concat())
        .output()
        .unwrap();
    let by_hand = String::from_utf8_lossy(&by_hand.stderr);
    println!("started by hand: {}", by_hand.trim());
    assert!(
        by_hand.contains(&format!("`vibrobed resume {o}`")),
        "{by_hand}"
    );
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

/// SIGINT while the bed settles (sent once run.json says the run has begun: the settling is
/// 0.15 s of simulated time, seconds of wall time, and has no series yet) writes a checkpoint
/// of the settling; resuming it gives the uninterrupted run bit for bit. A second signal ends
/// the run at once, saying what it kept.
#[test]
fn a_run_interrupted_while_settling_resumes_bit_identical() {
    let d = scratch("settle");
    let scenario = long_settling(&d, 0.15);
    let s = scenario.to_str().unwrap();
    let full = d.join("full");
    let common = ["--duration", "0.004", "--quiet", "--backend", "cpu"];
    run_ok(&[&["run", s, "--out", full.to_str().unwrap()], &common[..]].concat());
    let begun = |dir: PathBuf| move |_: &str| dir.join("run.json").exists();
    // the signal goes once run.json is written, which is before the fill: on a loaded
    // machine it may land in the fill (nothing to resume, and the run says so), so the run
    // is tried again in a new folder until a signal lands in the settling
    let mut tries = 0;
    let (part, code, err) = loop {
        tries += 1;
        let part = d.join(format!("part-{tries}"));
        let args = [&["run", s, "--out", part.to_str().unwrap()], &common[..]].concat();
        let (code, err, latency) = interrupted(&args, "-INT", &begun(part.clone()));
        println!("try {tries}: exit {code} {latency:.3} s after the signal\n{err}");
        if !err.contains("(the run was filling its container)") || tries == 20 {
            break (part, code, err);
        }
        assert_eq!(code, 130, "{err}");
        assert!(!part.join("checkpoint.bin").exists(), "{err}");
    };
    println!("interrupted while settling on try {tries}");
    assert_eq!(code, 130, "{err}");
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
    // second ends the run at once
    let again = d.join("again");
    let args = [&["run", s, "--out", again.to_str().unwrap()], &common[..]].concat();
    let (code, err, latency) = interrupted(&args, "-TERM -INT", &begun(again.clone()));
    println!("two signals: exit {code} {latency:.3} s after the second\n{err}");
    assert_eq!(code, 130, "{err}");
    // sent once run.json is written, the signals land in the fill or in the settling: either
    // way nothing but run.json has been kept, and the line says which
    assert!(
        err.contains("second signal: stopping at once; kept: nothing yet")
            || err.contains("second signal: stopping at once; kept: only run.json"),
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
        // it failed before its first snapshot: the note says so, and there is nothing to
        // render or export (refused, not an empty animation or dump: issue 45, item 13)
        let (code, _, err) = vibrobed(&cmd);
        println!("{}: exit {code}, {}", cmd[0], err.trim());
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains("failed after"),
            "{} gives no note: {err}",
            cmd[0]
        );
        assert!(err.contains("no snapshots in"), "{err}");
    }
    // a run that fails before its bed settles (here: no such adapter) leaves run.json too,
    // failed with the reason (mutation-checked: without that write it says "running")
    let early = d.join("early");
    let e = early.to_str().unwrap();
    let (code, _, err) = vibrobed(&[
        "run",
        VACUUM,
        "--out",
        e,
        "--quiet",
        "--backend",
        "gpu",
        "--adapter",
        "no-such-adapter-anywhere",
    ]);
    println!("no such adapter: exit {code}, {}", err.trim());
    assert_eq!(code, 1, "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(early.join("run.json")).unwrap()).unwrap();
    println!(
        "its run.json: status {} reason {}",
        json["status"], json["reason"]
    );
    assert_eq!(json["status"], "failed");
    assert!(
        json["reason"].as_str().unwrap().contains("no GPU adapter"),
        "{json}"
    );
    assert!(json["scenario"].is_object());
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
    run_ok(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    let part = d.join("part");
    let a: Vec<String> = args(&part);
    // without --quiet, where stderr is no terminal, a sweep writes a line as a member ends
    let a: Vec<&str> = a
        .iter()
        .map(|s| s.as_str())
        .filter(|s| *s != "--quiet")
        .collect();
    // the signal lands while the second member runs (it settles for a second or more here):
    // sent once the sweep says the first member is shaken
    let first_done = |err: &str| err.contains("1 of 2 members shaken");
    let (code, err, latency) = interrupted(&a, "-INT", &first_done);
    println!("sweep interrupted in its second member: exit {code}, {latency:.3} s later\n{err}");
    assert_eq!(code, 130, "{err}");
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
    let state0 = vibrobed::cpu::engine::CpuEngine::new(&model, particles, &NATIVE).state;
    let trials = 300;
    std::thread::spawn(move || {
        for _ in 0..trials {
            let mut state = state0.duplicate();
            let frames = vec![vibrobed::common::layout::BaseFrame::default(); 4];
            let stopped = vibrobed::host::team::advance(&mut state, &frames, 8);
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
                Some(vibrobed::common::error::SimError::SlotOverflow {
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

/// `render` and `export` stop on a signal sent once they have written their first file, before
/// the 3000 snapshots are through, saying what they wrote.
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
    // 3000 snapshots (copies of the first)
    let first = out.join("snapshots/snapshot-000000.csv");
    for k in 2..3000 {
        std::fs::copy(&first, out.join(format!("snapshots/snapshot-{k:06}.csv"))).unwrap();
    }
    for (cmd, kept, written) in [
        (vec!["render", o, "--backend", "cpu"], "frames in", "frames"),
        (vec!["export", o], "snapshots in", "vtk"),
    ] {
        let first_file = |_: &str| holds_any(&out.join(written));
        let (code, err, latency) = interrupted(&cmd, "-INT", &first_file);
        println!(
            "{}: exit {code} {latency:.3} s after the signal; {}",
            cmd[0],
            err.trim()
        );
        assert_eq!(code, 130, "{err}");
        assert!(
            err.contains("interrupted; kept: ") && err.contains(kept),
            "{err}"
        );
        let n = kept_count(&err).unwrap_or(usize::MAX);
        assert!(
            n < 3000,
            "{} kept {n} of 3000: the signal was not looked at",
            cmd[0]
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

/// Mixture A in vacuum cut to 100 particles and one settling chunk (2 ms), in `dir`: a bed
/// whose runs take a fraction of a second.
fn small_bed(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(VACUUM)
        .unwrap()
        .replace("count = 1000", "count = 100")
        .replace("max_time = 0.5", "max_time = 0.002");
    let p = dir.join("small.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs `args` expecting a refusal: exit 1, no panic, and every one of `wants` in stderr.
fn refused(what: &str, args: &[&str], wants: &[&str]) {
    let (code, out, err) = vibrobed(args);
    println!("{what}: exit {code}, out {} err {}", out.trim(), err.trim());
    assert_eq!(code, 1, "{what}: {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    for w in wants {
        assert!(err.contains(w), "{what}: no {w:?} in {err}");
    }
}

/// `sweep --collect` merges only the runs that belong to the plan in sweep.json, each
/// refusal naming the member's folder and what is wrong: another point's run copied in, a
/// run of another scenario (air in a vacuum sweep), of another seed, stopped early, failed, or
/// shorter than planned; a member listed twice, no members; sweep.json and run.json that are
/// not JSON name their files. History-checked: before, every one of these merged with exit 0
/// (the copied run gave the (30, 2) row (40, 2)'s numbers; the twice-listed member two rows;
/// the empty list "0 members merged"), and a sweep.json not JSON said only "expected value at
/// line 1 column 1".
#[test]
fn sweep_collect_merges_only_what_belongs_to_its_plan() {
    let d = scratch("collect");
    let file = small_bed(&d);
    let jobs = d.join("jobs");
    let j = jobs.to_str().unwrap();
    run_ok(&[
        "sweep",
        file.to_str().unwrap(),
        "--frequency",
        "30:40:10",
        "--gamma",
        "2",
        "--duration",
        "0.002",
        "--emit-jobs",
        j,
    ]);
    let member = |name: &str, extra: &[&str]| {
        let (point, out) = (format!("points/{name}.toml"), format!("runs/{name}"));
        let mut args = vec![
            "run",
            &point,
            "--out",
            &out,
            "--backend",
            "cpu",
            "--quiet",
            "--overwrite",
        ];
        args.extend(extra);
        let (code, _, err) = vibrobed_in(Some(&jobs), &args);
        assert_eq!(code, 0, "{args:?}: {err}");
    };
    let (a, b) = ("f30-g2-r0", "f40-g2-r0");
    member(a, &[]);
    member(b, &[]);
    let collect = ["sweep", "--collect", j];
    let out = run_ok(&collect);
    println!("the plan's own runs: {}", out.trim());
    assert!(out.contains("2 members merged"), "{out}");
    let folder = format!("{j}/runs/{a}");
    let run_json = jobs.join("runs").join(a).join("run.json");
    let edit_json = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&run_json).unwrap()).unwrap();
        edit(&mut v);
        std::fs::write(&run_json, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    };

    // another point's run copied into this member's folder
    let copy = |from: &Path, to: &Path| {
        let _ = std::fs::remove_dir_all(to);
        let ok = std::process::Command::new("cp")
            .arg("-r")
            .arg(from)
            .arg(to)
            .status()
            .unwrap()
            .success();
        assert!(ok);
    };
    copy(&jobs.join("runs").join(b), &jobs.join("runs").join(a));
    refused(
        "another point's run",
        &collect,
        &[
            &folder,
            "f = 40 Hz, Γ = 2",
            "this member's f = 30 Hz, Γ = 2",
        ],
    );
    // a run of another scenario at the same point: the member's file with air
    let point = jobs.join("points").join(format!("{a}.toml"));
    let vacuum_point = std::fs::read_to_string(&point).unwrap();
    std::fs::write(
        &point,
        vacuum_point.replace("enabled = false", "enabled = true"),
    )
    .unwrap();
    member(a, &[]);
    std::fs::write(&point, &vacuum_point).unwrap();
    refused(
        "a run with air in a vacuum sweep",
        &collect,
        &[
            &folder,
            "another scenario than the plan's (hash",
            "gas.enabled = true (the plan's false)",
        ],
    );
    // stopped early, failed, shorter than planned, another seed, other steps
    member(a, &["--stop-at", "0.001"]);
    refused(
        "a run stopped early",
        &collect,
        &[&folder, "status \"stopped\""],
    );
    member(a, &["--duration", "0.001"]);
    refused(
        "a run shorter than planned",
        &collect,
        &[&folder, "time.duration = 0.001 s, not the planned 0.002 s"],
    );
    member(a, &[]);
    run_ok(&collect);
    edit_json(&|v| {
        v["status"] = "failed".into();
        v["reason"] = "a health check failed: particle 7 left the container".into();
    });
    refused(
        "a failed run",
        &collect,
        &[
            &folder,
            "status \"failed\", not \"finished\" (a health check failed",
        ],
    );
    member(a, &[]);
    edit_json(&|v| v["scenario"]["seed"] = 99.into());
    refused(
        "a run of another seed",
        &collect,
        &[&folder, "seed 99, not this member's seed 1"],
    );
    member(a, &[]);
    edit_json(&|v| v["steps"] = 100.into());
    refused(
        "a run of fewer steps",
        &collect,
        &[
            &folder,
            "100 steps of shaking, the plan's duration takes 782",
        ],
    );
    std::fs::write(&run_json, "{\"status\": \"fin").unwrap();
    refused(
        "a run.json cut short",
        &collect,
        &[&format!("{folder}/run.json is not JSON")],
    );
    member(a, &[]);
    run_ok(&collect);

    // the plan: a member twice, none, not JSON
    let plan_path = jobs.join("sweep.json");
    let plan_text = std::fs::read_to_string(&plan_path).unwrap();
    let mut plan: serde_json::Value = serde_json::from_str(&plan_text).unwrap();
    let first = plan["members"][0].clone();
    plan["members"].as_array_mut().unwrap().push(first);
    std::fs::write(&plan_path, plan.to_string()).unwrap();
    let sweep_json = format!("{j}/sweep.json");
    refused(
        "a member listed twice",
        &collect,
        &[&sweep_json, "members 0 and 2 are both f30-g2-r0"],
    );
    plan["members"] = serde_json::json!([]);
    std::fs::write(&plan_path, plan.to_string()).unwrap();
    refused("no members", &collect, &[&sweep_json, "lists no members"]);
    std::fs::write(&plan_path, &plan_text[..plan_text.len() / 2]).unwrap();
    refused(
        "a sweep.json cut short",
        &collect,
        &[&format!("{sweep_json} is not a sweep plan")],
    );
    std::fs::write(&plan_path, &plan_text).unwrap();
    run_ok(&collect);
}

/// A small run in `dir/name` (see [`small_bed`]), `duration` s long with a snapshot every
/// `every` s.
fn small_run(dir: &Path, name: &str, duration: &str, every: &str) -> PathBuf {
    let file = small_bed(dir);
    let text = std::fs::read_to_string(&file).unwrap().replace(
        "snapshot_interval = 1e-2",
        &format!("snapshot_interval = {every}"),
    );
    std::fs::write(&file, text).unwrap();
    let out = dir.join(name);
    run_ok(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration",
        duration,
        "--quiet",
        "--backend",
        "cpu",
    ]);
    out
}

/// series.csv is read whole or refused: a row with a field too few, a number that does not
/// parse (garbage, a repeated header) is an error naming the file and the line; an empty
/// file is refused; a last row cut short (no line end: the run was writing it) is left out
/// with a note, where it was read as numbers (`…,7.` became gas_residual 7.0). Checked by the
/// library's reader and by `render` (its series plot). History-checked: before, the torn row
/// was read, the bad rows became NaN rows and the empty file an empty table, all without
/// error.
#[test]
fn a_series_that_is_not_whole_is_refused_or_its_torn_last_row_left_out() {
    use vibrobed::io::output::SeriesTable;
    let d = scratch("series-whole");
    let run = small_run(&d, "run", "0.004", "1e-3");
    let path = run.join("series.csv");
    let whole = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = whole.lines().collect();
    let good = SeriesTable::read(&run).unwrap();
    assert_eq!(good.rows.len(), lines.len() - 1);
    assert_eq!(good.torn, None);
    // the last row cut inside its last field
    let cut = whole.trim_end().len() - 6;
    std::fs::write(&path, &whole[..cut]).unwrap();
    let torn = SeriesTable::read(&run).unwrap();
    println!(
        "torn last row {:?}: {} rows read of {}, line {:?} left out",
        &whole[cut - 12..cut],
        torn.rows.len(),
        good.rows.len(),
        torn.torn
    );
    assert_eq!(torn.rows, good.rows[..good.rows.len() - 1]);
    assert_eq!(torn.torn, Some(lines.len()));
    let name = path.to_str().unwrap().to_string();
    let bad_rows = [
        (
            "a field too few",
            format!("{}\n", lines[2].rsplit_once(',').unwrap().0),
            format!("{name} line 3: 11 fields, the header has 12"),
        ),
        (
            "a garbage number",
            lines[2].replacen("e-", "x-", 1) + "\n",
            format!("{name} line 3: "),
        ),
        (
            "the header repeated",
            format!("{}\n", lines[0]),
            format!("{name} line 3: t = \"t\" is not a number"),
        ),
    ];
    for (what, row, want) in &bad_rows {
        let mut text: Vec<String> = lines.iter().map(|l| format!("{l}\n")).collect();
        text[2] = row.clone();
        std::fs::write(&path, text.concat()).unwrap();
        let e = SeriesTable::read(&run).unwrap_err().to_string();
        println!("{what}: {e}");
        assert!(e.contains(want.as_str()), "{what}: {e}");
        if *what == "a garbage number" {
            assert!(e.contains("is not a number"), "{e}");
            // render draws series.png from it, and stops on it
            refused(
                "render of a garbage row",
                &["render", run.to_str().unwrap(), "--backend", "cpu"],
                &[want],
            );
        }
    }
    std::fs::write(&path, "").unwrap();
    let e = SeriesTable::read(&run).unwrap_err().to_string();
    println!("empty: {e}");
    assert!(e.contains(&format!("{name} is empty")), "{e}");
}

/// A snapshot is read whole or refused, naming the file and the line: a row missing or one
/// too many, a species beyond the run's, a radius negative or NaN (render, export and the
/// sweep's collect all read snapshots through the one check; export shown here). History-
/// checked: before, export wrote each of these out (205 rows, species 9, radius −1e9).
#[test]
fn a_snapshot_that_is_not_whole_is_refused_by_name() {
    let d = scratch("snapshot-whole");
    let run = small_run(&d, "run", "0.002", "1e-3");
    let snap = run.join("snapshots/snapshot-000001.csv");
    let whole = std::fs::read_to_string(&snap).unwrap();
    let lines: Vec<String> = whole.lines().map(|l| format!("{l}\n")).collect();
    let name = snap.to_str().unwrap().to_string();
    let set_field = |line: &str, k: usize, v: &str| {
        let mut f: Vec<&str> = line.trim_end().split(',').collect();
        f[k] = v;
        f.join(",") + "\n"
    };
    let cases: Vec<(&str, String, String)> = vec![
        (
            "a row missing",
            lines[..lines.len() - 1].concat(),
            format!("{name}: 99 particle rows, the run has 100 particles"),
        ),
        (
            "a row too many",
            lines.concat() + &set_field(&lines[lines.len() - 1], 0, "100"),
            format!("{name}: 101 particle rows, the run has 100 particles"),
        ),
        (
            "species 9",
            [&lines[..10], &[set_field(&lines[10], 1, "9")], &lines[11..]]
                .concat()
                .concat(),
            format!("{name}: line 11: particle 7 is of species 9, the run has 2"),
        ),
        (
            "radius -1e9",
            [
                &lines[..10],
                &[set_field(&lines[10], 8, "-1e9")],
                &lines[11..],
            ]
            .concat()
            .concat(),
            format!("{name}: line 11: particle 7 has radius -1e9"),
        ),
        (
            "radius NaN",
            [
                &lines[..10],
                &[set_field(&lines[10], 8, "NaN")],
                &lines[11..],
            ]
            .concat()
            .concat(),
            format!("{name}: line 11: radius = NaN: not a finite number"),
        ),
    ];
    for (what, text, want) in &cases {
        std::fs::write(&snap, text).unwrap();
        refused(what, &["export", run.to_str().unwrap()], &[want]);
    }
    std::fs::write(&snap, &whole).unwrap();
    run_ok(&["export", run.to_str().unwrap()]);
}

/// Snapshots are taken in the order of their steps, not of their names: numbered past
/// 999 999 (seven digits) they sorted 1000000, 1000001, 999998, 999999, and export wrote the
/// dump's timesteps 782, 1173, 0, 391 and the .pvd likewise. History-checked: before, the
/// dump's timesteps came out in that order.
#[test]
fn snapshots_are_read_in_the_order_of_their_steps() {
    let d = scratch("snapshot-order");
    let run = small_run(&d, "run", "0.003", "1e-3");
    let snaps = run.join("snapshots");
    for (k, n) in [999_998, 999_999, 1_000_000, 1_000_001]
        .into_iter()
        .enumerate()
    {
        std::fs::rename(
            snaps.join(format!("snapshot-{k:06}.csv")),
            snaps.join(format!("snapshot-{n}.csv")),
        )
        .unwrap();
    }
    let files = vibrobed::io::export::snapshot_files(&run).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|(p, _)| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    println!("in order: {names:?}");
    assert_eq!(
        names,
        [
            "snapshot-999998.csv",
            "snapshot-999999.csv",
            "snapshot-1000000.csv",
            "snapshot-1000001.csv"
        ]
    );
    run_ok(&["export", run.to_str().unwrap()]);
    let dump = std::fs::read_to_string(run.join("dump.lammpstrj")).unwrap();
    let steps: Vec<u64> = dump
        .lines()
        .zip(dump.lines().skip(1))
        .filter(|(a, _)| *a == "ITEM: TIMESTEP")
        .map(|(_, b)| b.trim().parse().unwrap())
        .collect();
    let pvd = std::fs::read_to_string(run.join("vtk/particles.pvd")).unwrap();
    let times: Vec<f64> = pvd
        .split("timestep=\"")
        .skip(1)
        .map(|t| t.split('"').next().unwrap().parse().unwrap())
        .collect();
    println!("dump timesteps {steps:?}, pvd times {times:?}");
    assert_eq!(steps, [0, 391, 782, 1173]);
    assert_eq!(times.len(), 4);
    assert!(times.windows(2).all(|w| w[0] < w[1]), "{times:?}");
}

/// A run.json that is not JSON stops render and export with an error naming it (Python's
/// read_run likewise: python/tests). Already so before; kept here beside the other readers.
#[test]
fn a_corrupt_run_json_is_named() {
    let d = scratch("run-json");
    let run = small_run(&d, "run", "0.002", "1e-3");
    let json = run.join("run.json");
    let text = std::fs::read_to_string(&json).unwrap();
    std::fs::write(&json, &text[..text.len() / 2]).unwrap();
    let want = format!("{} is not JSON", json.display());
    let r = run.to_str().unwrap();
    refused(
        "render of a run.json cut short",
        &["render", r, "--backend", "cpu"],
        &[&want],
    );
    refused("export of a run.json cut short", &["export", r], &[&want]);
}

/// Scenarios that were accepted and then misbehaved are refused by `check`, naming the field,
/// the value and the limit: two identical partitions (they added an empty chamber and
/// renumbered the real ones), two overlapping at one x, two shelves along one line that
/// overlap (one wall counted twice); a gas cell larger than a quarter of the container
/// (0.1 m became one 25 × 50 mm cell whose pressure was always 0); a settling shorter than
/// its 2 ms chunk (0.0005 s settled for 0.002 s). What lies beside each is accepted. History-
/// checked: before, check accepted every one.
#[test]
fn scenarios_that_would_misbehave_are_refused_by_check() {
    let d = scratch("scenario-limits");
    let air = std::fs::read_to_string(VACUUM.replace("-vacuum", "")).unwrap();
    let segment = |x0: f64, z0: f64, x1: f64, z1: f64| {
        format!("\n[[container.segments]]\nx0 = {x0}\nz0 = {z0}\nx1 = {x1}\nz1 = {z1}\n")
    };
    let with_segments = |segs: &[String]| {
        air.replacen("lid = true\n", &format!("lid = true\n{}", segs.concat()), 1)
    };
    let refuse: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "two identical partitions",
            with_segments(&[
                segment(0.0125, 0.001, 0.0125, 0.03),
                segment(0.0125, 0.001, 0.0125, 0.03),
            ]),
            vec![
                "container.segments[1] = (0.0125, 0.001) to (0.0125, 0.03) m",
                "a second partition at x = 0.0125 m (container.segments[0] is one)",
            ],
        ),
        (
            "two partitions overlapping at one x",
            with_segments(&[
                segment(0.0125, 0.001, 0.0125, 0.03),
                segment(0.0125, 0.02, 0.0125, 0.04),
            ]),
            vec![
                "container.segments[1]",
                "a second partition at x = 0.0125 m",
            ],
        ),
        (
            "two shelves overlapping along one line",
            with_segments(&[
                segment(0.0, 0.03, 0.015, 0.03),
                segment(0.01, 0.03, 0.025, 0.03),
            ]),
            vec![
                "container.segments[1] = (0.01, 0.03) to (0.025, 0.03) m",
                "lies along container.segments[0] and overlaps it",
            ],
        ),
        (
            "a gas cell of 0.1 m",
            air.replace("[gas]\n", "[gas]\ncell_size = 0.1\n"),
            vec![
                "gas.cell_size = 0.1",
                "larger than a quarter of the container",
                "1 × 1 cells",
                "at most 1.7678e-2 m",
            ],
        ),
        (
            "a settling of 0.0005 s",
            air.replace("max_time = 0.5", "max_time = 0.0005"),
            vec![
                "settle.max_time = 0.0005",
                "below the settling's chunk of 0.002 s",
            ],
        ),
    ];
    let accept: Vec<(&str, String)> = vec![
        (
            "two partitions at distinct x",
            with_segments(&[
                segment(0.008, 0.001, 0.008, 0.03),
                segment(0.016, 0.001, 0.016, 0.03),
            ]),
        ),
        (
            "two shelves meeting end to end",
            with_segments(&[
                segment(0.0, 0.03, 0.01, 0.03),
                segment(0.01, 0.03, 0.025, 0.03),
            ]),
        ),
        (
            "a gas cell of 0.0125 m",
            air.replace("[gas]\n", "[gas]\ncell_size = 0.0125\n"),
        ),
        (
            "a settling of 0.002 s",
            air.replace("max_time = 0.5", "max_time = 0.002"),
        ),
        ("no settling", air.replace("max_time = 0.5", "max_time = 0")),
    ];
    let file = d.join("edited.toml");
    let f = file.to_str().unwrap();
    for (what, text, wants) in &refuse {
        std::fs::write(&file, text).unwrap();
        refused(what, &["check", f], wants);
    }
    for (what, text) in &accept {
        std::fs::write(&file, text).unwrap();
        let (code, _, err) = vibrobed(&["check", f]);
        println!("{what}: exit {code}");
        assert_eq!(code, 0, "{what}: {err}");
    }
}

/// Runs the binary with `env` set, killed after `limit` s: (exit code, stdout, stderr); one
/// killed says so in its stderr, with code -1.
fn vibrobed_env(env: &[(&str, &str)], args: &[&str], limit: f64) -> (i32, String, String) {
    use std::io::Read;
    let child = command()
        .envs(env.iter().copied())
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut child = Writer(child);
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.0.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed().as_secs_f64() > limit {
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let text = |r: Option<&mut dyn Read>| {
        let mut t = String::new();
        if let Some(r) = r {
            let _ = r.read_to_string(&mut t);
        }
        t
    };
    match status {
        Some(s) => {
            let out = text(child.0.stdout.as_mut().map(|r| r as &mut dyn Read));
            let err = text(child.0.stderr.as_mut().map(|r| r as &mut dyn Read));
            (s.code().unwrap_or(-1), out, err)
        }
        None => (
            -1,
            String::new(),
            format!("killed after {limit} s: {args:?}"),
        ),
    }
}

/// A child process that is killed (SIGKILL) and waited for when dropped, so that a test that
/// fails leaves no process behind.
struct Writer(std::process::Child);

impl Drop for Writer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `vibrobed args` (one CPU thread, output discarded) and waits until it holds the
/// lock of `dir` (its pid in `dir/.lock`).
fn writer(args: &[&str], dir: &Path) -> Writer {
    let child = command()
        .env("RAYON_NUM_THREADS", "1")
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let child = Writer(child);
    let want = format!("pid {}\n", child.0.id());
    let start = Instant::now();
    while !std::fs::read_to_string(dir.join(".lock")).is_ok_and(|t| t.starts_with(&want)) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "{args:?} took no lock on {} within 60 s",
            dir.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    child
}

/// Kills `child` with SIGKILL and waits for it (no zombie is left).
fn kill_hard(mut child: Writer) {
    signal(child.0.id(), "-KILL");
    child.0.wait().unwrap();
}

/// A second writer of a run folder is refused at once, naming the first's pid and command:
/// `run --out SAME --overwrite` and `resume SAME` while a run goes on. Readers do not take the
/// lock: `export` reads the folder meanwhile. The run killed by SIGKILL leaves a run.json that
/// parses and says "running" (written before the fill), which `export` and `render` read with
/// a note; the next run takes over the lock the dead one left, saying so, and empties the lock
/// file when it ends. Before (the issue's probes), the second run and the resume both exited 0
/// into the same folder, and a run killed before its end left no run.json. Mutation-checked:
/// with a held lock taken as free, `run --overwrite` is accepted (exit 0) while the first
/// runs; without the run.json written at the start, `export` cannot read the folder while the
/// run writes.
#[test]
fn a_second_writer_of_a_run_folder_is_refused_and_a_dead_writers_lock_taken_over() {
    let d = scratch("one-writer");
    let file = small_bed(&d);
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("snapshot_interval = 1e-2", "snapshot_interval = 0.2");
    std::fs::write(&file, text).unwrap();
    let (f, out) = (file.to_str().unwrap(), d.join("run"));
    let o = out.to_str().unwrap();
    let long = [
        "run",
        f,
        "--out",
        o,
        "--duration",
        "1000",
        "--quiet",
        "--backend",
        "cpu",
    ];
    let child = writer(&long, &out);
    let pid = child.0.id();
    let holder = format!("is being written by pid {pid} (`");
    let cases: [(&str, Vec<&str>); 2] = [
        (
            "run --overwrite",
            vec![
                "run",
                f,
                "--out",
                o,
                "--overwrite",
                "--quiet",
                "--backend",
                "cpu",
            ],
        ),
        ("resume", vec!["resume", o, "--quiet"]),
    ];
    for (what, args) in &cases {
        let t0 = Instant::now();
        let (code, _, err) = vibrobed(args);
        println!(
            "{what} while pid {pid} runs: exit {code} in {:.2} s: {}",
            t0.elapsed().as_secs_f64(),
            err.trim()
        );
        assert_eq!(code, 1, "{what}: {err}");
        assert!(err.contains(&holder), "{what}: {err}");
        assert!(
            err.contains("--duration 1000"),
            "{what} names no command: {err}"
        );
        assert!(err.contains("one writer per folder"), "{what}: {err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
    }
    // a reader goes on while the run writes, once the run has a snapshot
    let start = Instant::now();
    while std::fs::read_dir(out.join("snapshots")).map_or(0, |d| d.count()) == 0 {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no snapshot in 60 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let (code, _, err) = vibrobed(&["export", o]);
    println!("export while the run writes: exit {code}, {}", err.trim());
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("is running, or was killed"), "{err}");
    kill_hard(child);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    println!("killed run's run.json: status {}", json["status"]);
    assert_eq!(json["status"], "running");
    assert!(json["scenario"].is_object());
    for args in [vec!["export", o], vec!["render", o, "--backend", "cpu"]] {
        let (code, _, err) = vibrobed(&args);
        println!("{} after the kill: exit {code}, {}", args[0], err.trim());
        assert_eq!(code, 0, "{err}");
        assert!(err.contains("is running, or was killed"), "{err}");
    }
    let lock = std::fs::read_to_string(out.join(".lock")).unwrap();
    assert!(lock.starts_with(&format!("pid {pid}\n")), "{lock}");
    let (code, _, err) = vibrobed(&[
        "run",
        f,
        "--out",
        o,
        "--overwrite",
        "--duration",
        "0.01",
        "--quiet",
        "--backend",
        "cpu",
    ]);
    println!("the next run: exit {code}, {}", err.trim());
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains(&format!("took over the lock on {o} left by pid {pid}"))
            && err.contains("no longer running"),
        "{err}"
    );
    let left = std::fs::read_to_string(out.join(".lock")).unwrap();
    println!("lock file after the run ended: {} bytes", left.len());
    assert!(left.is_empty(), "{left}");
}

/// A sweep folder has one writer too: while `sweep --out DIR` runs, another sweep into DIR,
/// `--emit-jobs DIR` and `--collect DIR` are refused naming its pid and command; once it is
/// killed, `--collect` takes over its lock with a note (and then says the members have not
/// run). Before (the issue's probes), two sweeps into one folder both exited 0, the second's
/// points missing. Mutation-checked: with a held lock taken as free, the second sweep runs
/// (exit 0); with the take-over note silenced, `--collect` after the kill does not say it.
#[test]
fn a_second_writer_of_a_sweep_folder_is_refused_naming_the_first() {
    let d = scratch("one-sweeper");
    let file = small_bed(&d);
    let (f, dir) = (file.to_str().unwrap(), d.join("sweep"));
    let s = dir.to_str().unwrap();
    let (code, _, err) = vibrobed(&[
        "sweep",
        f,
        "--frequency",
        "30",
        "--gamma",
        "2:3:1",
        "--duration",
        "0.01",
        "--emit-jobs",
        s,
    ]);
    assert_eq!(code, 0, "{err}");
    let sweep = |dur: &'static str| {
        vec![
            "sweep",
            f,
            "--frequency",
            "30",
            "--gamma",
            "2:3:1",
            "--duration",
            dur,
            "--out",
            s,
            "--threads",
            "1",
            "--quiet",
            "--backend",
            "cpu",
        ]
    };
    let child = writer(&sweep("1000"), &dir);
    let pid = child.0.id();
    let holder = format!("is being written by pid {pid} (`");
    let emit = [
        "sweep",
        f,
        "--frequency",
        "30",
        "--gamma",
        "2:3:1",
        "--duration",
        "0.01",
        "--emit-jobs",
        s,
    ];
    let cases: [(&str, Vec<&str>); 3] = [
        ("another sweep", {
            let mut v = sweep("0.01");
            v.push("--overwrite");
            v
        }),
        ("--emit-jobs", emit.to_vec()),
        ("--collect", vec!["sweep", "--collect", s]),
    ];
    for (what, args) in &cases {
        let (code, _, err) = vibrobed(args);
        println!("{what} while pid {pid} sweeps: exit {code}: {}", err.trim());
        assert_eq!(code, 1, "{what}: {err}");
        assert!(err.contains(&holder), "{what}: {err}");
        assert!(err.contains("--duration 1000"), "{what}: {err}");
    }
    kill_hard(child);
    let (code, _, err) = vibrobed(&["sweep", "--collect", s]);
    println!("--collect after the kill: exit {code}: {}", err.trim());
    assert!(
        err.contains(&format!("took over the lock on {s} left by pid {pid}")),
        "{err}"
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("have not finished"), "{err}");
}

/// `settle.max_time = 0` skips the settling and writes the series as any run: a row every
/// `output.series_interval` from t = 0 to the end, and run.json says it settled for 0 s.
/// Before (the issue's probes), such a run wrote no series.csv. Mutation-checked: with the
/// driver's unsettled start (`Driver::new`) turned off, series.csv is missing.
#[test]
fn no_settling_writes_the_series_at_its_cadence() {
    let d = scratch("no-settling");
    let file = small_bed(&d);
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("max_time = 0.002", "max_time = 0");
    std::fs::write(&file, text).unwrap();
    let out = d.join("run");
    run_ok(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "0.02",
        "--quiet",
        "--backend",
        "cpu",
    ]);
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let t: Vec<f64> = series
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    println!(
        "no settling: {} series rows, t from {} to {}",
        t.len(),
        t[0],
        t[t.len() - 1]
    );
    assert_eq!(t.len(), 21, "rows every 1 ms over 0.02 s, both ends");
    for (k, &x) in t.iter().enumerate() {
        assert!((x - k as f64 * 1e-3).abs() < 1e-5, "row {k} at t = {x}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    println!("settle_time_s {}", json["settle_time_s"]);
    assert_eq!(json["settle_time_s"].as_f64(), Some(0.0));
    assert_eq!(json["status"], "finished");
}

/// A bed the machine cannot hold is refused before the fill, naming the figure and the limit:
/// on the CPU backend its host memory against the available (here the limit of
/// `VIBROBED_HOST_MEMORY_LIMIT_MIB`), on a GPU its largest buffer against the adapter's
/// `max_storage_buffer_binding_size`; each leaves run.json with status failed and the reason,
/// and `check` prints the memory the bed needs. The device figure is checked against a count
/// by hand of the per-particle buffers (364 bytes a particle). Before (the issue's probes), such a
/// bed filled for seconds and then panicked inside wgpu (exit 101) or aborted on the CPU
/// (exit 134), leaving no run.json. Mutation-checked: with the host check never refusing, the
/// CPU run goes on into its fill (killed by the test after 60 s).
#[test]
fn a_bed_too_large_for_the_machine_is_refused_before_the_fill_by_name() {
    let d = scratch("too-large");
    let n = 1_500_000u64;
    let text = std::fs::read_to_string(VACUUM)
        .unwrap()
        .replace("count = 1000", &format!("count = {n}"))
        .replace("width = 0.025 ", "width = 0.6 ")
        .replace("height = 0.05 ", "height = 1.2 ");
    let file = d.join("large.toml");
    std::fs::write(&file, text).unwrap();
    let f = file.to_str().unwrap();
    let (code, out, err) = vibrobed(&["check", f]);
    println!("check: exit {code}\n{out}");
    assert_eq!(code, 0, "{err}");
    let figure = |label: &str| -> f64 {
        let line = out
            .lines()
            .find(|l| l.starts_with(label))
            .unwrap_or_else(|| panic!("no line {label:?} in {out}"));
        let after = line.split("about ").nth(1).unwrap();
        after.split(" MiB").next().unwrap().parse().unwrap()
    };
    let (host, device) = (
        figure("memory on the CPU backend"),
        figure("memory on a GPU"),
    );
    // 364 bytes a particle (position and velocity 40, force 16, cell 4, sorted id 4, list
    // 24 × 4, its count 4, where it was built 8, two slot arrays of 12 × 8) and 12 bytes a
    // neighbour cell (count, start, cursor)
    let grid: Vec<u64> = out
        .lines()
        .find(|l| l.starts_with("cell grid"))
        .unwrap()
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    let cells = grid[0] * grid[1];
    let by_hand =
        (n * (40 + 16 + 4 + 4 + 24 * 4 + 4 + 8 + 2 * 12 * 8) + cells * 12) as f64 / 1048576.0;
    println!("device {device} MiB, by hand {by_hand:.2} MiB ({cells} cells); host {host} MiB");
    assert!(
        (device / by_hand - 1.0).abs() < 0.05,
        "{device} vs {by_hand}"
    );
    assert!(host > device, "the CPU holds the same arrays and its pairs");
    let limit = [("VIBROBED_HOST_MEMORY_LIMIT_MIB", "64")];
    // the slots buffer, 96 bytes a particle, passes llvmpipe's binding limit (128 MiB); an
    // adapter with larger limits takes it, and the bed's host share (the fill and a record's
    // copies) is refused instead
    let binding = vibrobed::host::gpu::open(None).ok().map(|c| {
        let l = c.device.limits();
        l.max_storage_buffer_binding_size.min(l.max_buffer_size)
    });
    let gpu_wants = match binding {
        Some(b) if b >= 144_000_000 => vec![
            "needs about",
            "MiB of host memory (the fill and a record's copies)",
            "more than the 64.0 MiB available",
        ],
        _ => vec![
            "needs a storage buffer of 144000000 bytes",
            "its slots_b buffer",
            "max_storage_buffer_binding_size of",
        ],
    };
    println!("the adapter's binding limit: {binding:?} bytes");
    let refusals = [
        (
            "cpu",
            vec![
                "needs about",
                "MiB of host memory",
                "more than the 64.0 MiB available (VIBROBED_HOST_MEMORY_LIMIT_MIB)",
            ],
        ),
        ("gpu", gpu_wants),
    ];
    for (backend, wants) in &refusals {
        let out = d.join(backend);
        let o = out.to_str().unwrap();
        let t0 = Instant::now();
        let (code, _, err) = vibrobed_env(
            &limit,
            &["run", f, "--out", o, "--backend", backend, "--quiet"],
            60.0,
        );
        println!(
            "run --backend {backend}: exit {code} in {:.2} s: {}",
            t0.elapsed().as_secs_f64(),
            err.trim()
        );
        if *backend == "gpu" && err.contains("no GPU adapter") {
            assert!(
                std::env::var("VIBROBED_REQUIRE_GPU").as_deref() != Ok("1"),
                "VIBROBED_REQUIRE_GPU=1 but {err}"
            );
            println!("skipping the GPU refusal: {err}");
            continue;
        }
        assert_eq!(code, 1, "{err}");
        assert!(!err.contains("panicked"), "{err}");
        for w in wants {
            assert!(err.contains(w), "{backend}: no {w:?} in {err}");
        }
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
        assert_eq!(json["status"], "failed");
        assert!(
            json["reason"].as_str().unwrap().contains(wants[0]),
            "{json}"
        );
        let snaps = std::fs::read_dir(out.join("snapshots")).unwrap().count();
        assert_eq!(snaps, 0);
    }
    let (code, _, err) = vibrobed_env(
        &[("VIBROBED_HOST_MEMORY_LIMIT_MIB", "lots")],
        &[
            "run",
            f,
            "--out",
            d.join("bad").to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
        ],
        60.0,
    );
    println!("a limit that is no number: exit {code}: {}", err.trim());
    assert_eq!(code, 1);
    assert!(
        err.contains("VIBROBED_HOST_MEMORY_LIMIT_MIB = \"lots\""),
        "{err}"
    );
}

/// An error the device raises while it takes a bed (here a binding past the
/// `max_storage_buffer_binding_size` of a device held to 128 MiB, the limit check passed by)
/// comes back as an error naming the adapter, not as wgpu's panic. Mutation-checked: without the error scopes in
/// `engine_on` the test panics inside wgpu.
#[test]
fn a_device_error_while_taking_a_bed_is_an_error_not_a_panic() {
    use vibrobed::common::layout::Particle;
    use vibrobed::common::model::Model;
    use vibrobed::common::scenario::Scenario;
    use vibrobed::host::engine::engine_on;
    use vibrobed::sim::backend::{Backend, GpuChoice};
    // a device held to a binding limit of 128 MiB, whatever the adapter allows
    let max = 128 << 20;
    let opened = vibrobed::host::gpu::open_with(None, |l| wgpu::Limits {
        max_storage_buffer_binding_size: max,
        ..l
    });
    let ctx = match opened {
        Ok(ctx) => ctx,
        Err(e) => {
            assert!(
                std::env::var("VIBROBED_REQUIRE_GPU").as_deref() != Ok("1"),
                "VIBROBED_REQUIRE_GPU=1 but {e}"
            );
            println!("skipping: {e}");
            return;
        }
    };
    // a bed whose slot buffers (96 bytes a particle) pass the binding limit
    let n = (max / 96 + 1024) as usize;
    let text = std::fs::read_to_string(VACUUM)
        .unwrap()
        .replace("count = 1000", &format!("count = {n}"));
    let model = Model::new(&Scenario::from_toml(&text).unwrap());
    let particles = vec![Particle::default(); n];
    let name = ctx.info.name.clone();
    let r = engine_on(
        Some(ctx),
        &model,
        particles,
        Backend::Gpu,
        GpuChoice::default(),
    );
    let err = r.err().map(|e| e.to_string()).unwrap_or_default();
    println!("{n} particles, binding limit {max} bytes: {err}");
    assert!(
        err.contains(&format!("{name} could not take the bed of {n} particles")),
        "{err}"
    );
}
