//! The binary: each bad input gives a message naming the field and a non-zero exit.

use common::vibrobed;
use std::path::PathBuf;

mod common;

const GOOD: &str = include_str!("../scenarios/mixture-a.toml");

fn write(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vibrobed-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// `check` on the good scenario with `from` replaced by `to` must fail and print every `expect`.
fn rejects(case: &str, from: &str, to: &str, expect: &[&str]) {
    assert!(GOOD.contains(from), "{case}: {from:?} not in the scenario");
    let path = write(&format!("{case}.toml"), &GOOD.replacen(from, to, 1));
    for cmd in ["check", "run"] {
        let p = path.to_str().unwrap();
        let args: Vec<&str> = if cmd == "run" {
            vec![cmd, p, "--out", "/dev/null/never", "--quiet"]
        } else {
            vec![cmd, p]
        };
        let (code, _, err) = vibrobed(&args);
        assert!(
            code != 0 && code != 101,
            "{case}: `{cmd}` exited with {code} (want a clean non-zero exit)\n{err}"
        );
        for e in expect {
            assert!(
                err.contains(e),
                "{case}: `{cmd}` message lacks {e:?}:\n{err}"
            );
        }
        assert!(
            !err.contains("panicked"),
            "{case}: `{cmd}` panicked:\n{err}"
        );
    }
}

#[test]
fn good_scenario_checks_and_prints_derived_quantities() {
    let (code, out, err) = vibrobed(&[
        "check",
        concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/mixture-a.toml"),
    ]);
    assert_eq!(code, 0, "{err}");
    for key in [
        "amplitude A",
        "Γ = Aω²/g",
        "m_ij glass–bronze",
        "contact time",
        "time step Δt",
        "steps per simulated second",
        "cell grid",
    ] {
        assert!(out.contains(key), "check output lacks {key:?}:\n{out}");
    }
}

#[test]
fn non_positive_sizes_and_densities_are_rejected() {
    rejects(
        "width",
        "width = 0.025",
        "width = 0.0",
        &["container.width = 0", "must be positive"],
    );
    rejects(
        "diameter",
        "diameter = 500e-6   # m",
        "diameter = -5e-4",
        &["species[0].diameter = -0.0005", "must be positive"],
    );
    rejects(
        "density",
        "density = 8900.0",
        "density = 0.0",
        &["species[1].density = 0", "must be positive"],
    );
}

#[test]
fn fractions_must_sum_to_one() {
    rejects(
        "fractions",
        "fraction = 0.2",
        "fraction = 0.3",
        &["species[].fraction", "sum to 1"],
    );
}

#[test]
fn too_many_particles_for_the_container_are_rejected() {
    rejects(
        "count",
        "count = 1000",
        "count = 5000000",
        &["particles.count = 5000000", "loose packing"],
    );
}

#[test]
fn time_step_above_the_stability_limit_prints_the_limit() {
    rejects(
        "dt",
        "c = 0.1",
        "delta_t = 0.001",
        &["time.delta_t = 0.001", "stability limit 7.6750e-6 s"],
    );
    rejects(
        "c",
        "c = 0.1",
        "c = 0.5",
        &["time.c = 0.5", "stability limit"],
    );
}

#[test]
fn restitution_outside_unit_interval_is_rejected() {
    rejects(
        "e",
        "damping_ratio = 0.3\nfriction",
        "restitution = 1.5\nfriction",
        &["contact.particle.restitution = 1.5", "(0, 1]"],
    );
    rejects(
        "e0",
        "damping_ratio = 0.3\nfriction",
        "restitution = 0.0\nfriction",
        &["contact.particle.restitution = 0", "(0, 1]"],
    );
}

#[test]
fn restitution_and_damping_ratio_together_are_rejected() {
    rejects(
        "both",
        "damping_ratio = 0.3\nfriction",
        "damping_ratio = 0.3\nrestitution = 0.5\nfriction",
        &[
            "contact.particle.restitution",
            "exactly one of restitution and damping_ratio",
        ],
    );
}

#[test]
fn unknown_keys_are_rejected_with_the_valid_ones() {
    rejects(
        "unknown",
        "lid = true",
        "lid = true\nwidht = 3",
        &["unknown field `widht`", "width", "height", "segments"],
    );
}

#[test]
fn non_positive_frequency_is_rejected() {
    rejects(
        "freq",
        "frequency = 30.0",
        "frequency = -30.0",
        &["vibration.frequency = -30", "must be positive"],
    );
}

#[test]
fn walls_outside_the_container_are_rejected() {
    rejects(
        "wall",
        "lid = true",
        "lid = true\n[[container.segments]]\nx0 = 0.0125\nz0 = 0.0\nx1 = 0.0125\nz1 = 0.08",
        &["container.segments[0].z1 = 0.08", "outside the container"],
    );
}

#[test]
fn inflow_into_a_closed_cell_is_rejected() {
    rejects(
        "inflow",
        "enabled = true",
        "enabled = true\ninflow = 0.1",
        &["gas.inflow = 0.1", "open top"],
    );
}

#[test]
fn missing_file_is_a_clean_error() {
    let (code, _, err) = vibrobed(&["check", "/nonexistent/scenario.toml"]);
    assert!(code == 1, "exit {code}: {err}");
    assert!(err.contains("cannot read scenario"), "{err}");
}

#[test]
fn run_writes_run_json_series_and_snapshots() {
    let path = write(
        "short.toml",
        &GOOD.replace("max_time = 0.5", "max_time = 0.01"),
    );
    let out = std::env::temp_dir().join(format!("vibrobed-cli-run-{}", std::process::id()));
    let (code, stdout, err) = vibrobed(&[
        "run",
        path.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "0.003",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("particle-steps/s"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(json["backend"], "cpu");
    assert!(json["particle_steps_per_second"].as_f64().unwrap() > 0.0);
    // which engine's results these are: the fingerprint of scripts/identity.md5
    assert_eq!(json["vibrobed_results"], vibrobed::app::RESULTS);
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let header = series.lines().next().unwrap();
    assert_eq!(header, "t,base_z,kinetic_energy,bed_height,z_mean_glass,z_mean_bronze,segregation_index,base_force,tracer_x,tracer_z,pressure_under_bed,gas_residual");
    assert!(
        series.lines().count() >= 4,
        "series has {} lines",
        series.lines().count()
    );
    let snap =
        vibrobed::io::output::Snapshot::read(&out.join("snapshots/snapshot-000000.csv")).unwrap();
    assert_eq!(snap.particles.len(), 1000);
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn gpu_backend_without_an_adapter_says_what_to_install() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/mixture-a.toml");
    // no adapter on a backend this platform lacks; the failed run leaves run.json (failed)
    let never = std::env::temp_dir().join(format!("vibrobed-never-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&never);
    let out = common::command()
        .args([
            "run",
            path,
            "--backend",
            "gpu",
            "--out",
            never.to_str().unwrap(),
            "--quiet",
        ])
        .env("WGPU_BACKEND", "metal")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no GPU adapter") && err.contains("mesa-vulkan-drivers"),
        "{err}"
    );
    let info = std::fs::read_to_string(never.join("run.json")).unwrap();
    assert!(
        info.contains("\"failed\"") && info.contains("no GPU adapter"),
        "{info}"
    );
    let _ = std::fs::remove_dir_all(&never);
    // and auto falls back to the CPU with a one-line notice (into a fresh folder of this
    // test's own: a fixed name would hold an earlier crashed run and refuse this one)
    let auto = common::Scratch::new("cli-auto-cpu");
    let auto_out = auto.join("run");
    let out = common::command()
        .args([
            "run",
            path,
            "--backend",
            "auto",
            "--duration",
            "0.0005",
            "--out",
            auto_out.to_str().unwrap(),
            "--quiet",
        ])
        .env("WGPU_BACKEND", "metal")
        .output()
        .unwrap();
    let (stdout, err) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("note: running on the CPU backend"), "{err}");
    assert!(stdout.contains("on CPU"), "{stdout}");
}

#[test]
fn steps_too_small_or_too_many_and_grids_too_large_are_rejected() {
    // found by the scenario fuzzer: a tiny c made Δt underflow to zero
    rejects(
        "tiny_c",
        "c = 0.1",
        "c = 2.2e-308",
        &["time.c = 2.2e-308", "f32"],
    );
    rejects(
        "long_run",
        "duration = 1.0",
        "duration = 1e9",
        &["time.duration", "at most"],
    );
    rejects(
        "huge_box",
        "width = 0.025",
        "width = 1e5",
        &["container.width", "diameters"],
    );
}

/// A closed or full standard output is no panic: `check F | head -1` ends quietly (status 0),
/// `check F > /dev/full` with a message and status 1; `bench --sizes 0` is refused by name.
#[test]
fn closed_or_full_stdout_and_empty_bench_beds_are_no_panic() {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = common::command()
        .args(["check", "scenarios/mixture-a.toml"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // close the pipe before it writes, as a reader that has all it wants would
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    println!("check into a closed pipe: {status}, stderr {err:?}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(status.code(), Some(0), "{err}");
    if std::path::Path::new("/dev/full").exists() {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = common::command()
            .args(["check", "scenarios/mixture-a.toml"])
            .stdout(full)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        println!("check into /dev/full: {}, {}", out.status, err.trim());
        assert_eq!(out.status.code(), Some(1));
        assert!(
            err.contains("cannot write to standard output") && !err.contains("panicked"),
            "{err}"
        );
    }
    let (code, _, err) = vibrobed(&["bench", "--backend", "cpu", "--sizes", "0"]);
    println!("bench --sizes 0: {code}, {}", err.trim());
    assert_eq!(code, 1);
    assert!(
        err.contains("--sizes: 0 particles") && !err.contains("panicked"),
        "{err}"
    );
}

/// Values the engine cannot hold are refused by name: inputs beyond f32, a step too coarse
/// for the base's period, a snapshot per step, a grid far beyond the particles, a gas
/// tolerance f32 cannot resolve, an unbounded settling.
#[test]
fn values_the_engine_cannot_hold_are_refused() {
    let glass = "density = 2500.0    # kg/m³";
    rejects(
        "dense",
        glass,
        "density = 1e300",
        &["species[0].density = 1e300", "f32"],
    );
    rejects(
        "light",
        glass,
        "density = 1e-25",
        &["species[0].density", "particle mass"],
    );
    rejects(
        "sticky",
        "friction = 0.3\n",
        "friction = 0.3\ncohesion = 1e300\n",
        &["contact.particle.cohesion = 1e300", "f32"],
    );
    rejects(
        "rolling",
        "rolling_friction = 0.0005",
        "rolling_friction = 1e300",
        &["contact.particle.rolling_friction = 1e300"],
    );
    rejects(
        "viscous",
        "[gas]\nenabled = true",
        "[gas]\nenabled = true\nviscosity = 1e300",
        &["gas.viscosity = 1e300"],
    );
    rejects(
        "heavy_gas",
        "[gas]\nenabled = true",
        "[gas]\nenabled = true\ndensity = 1e300",
        &["gas.density = 1e300"],
    );
    rejects(
        "f_huge",
        "frequency = 30.0",
        "frequency = 1e300",
        &["vibration.frequency = 1e300"],
    );
    rejects(
        "f_fast",
        "frequency = 30.0",
        "frequency = 1e5",
        &[
            "vibration.frequency = 100000",
            "3.9",
            "at least 50 steps per period",
            "f ≤",
        ],
    );
    rejects(
        "snap_per_step",
        "snapshot_interval = 1e-2",
        "snapshot_interval = 1e-9",
        &["output.snapshot_interval", "shorter than 10 steps"],
    );
    rejects(
        "tolerance",
        "[gas]\nenabled = true",
        "[gas]\nenabled = true\ntolerance = 1e-30",
        &["gas.tolerance = 1e-30", "f32"],
    );
    rejects(
        "big_box",
        "width = 0.025    # m\nheight = 0.05    # m",
        "width = 2.5\nheight = 5.0",
        &["container.width = 2.5 m (height 5 m)", "budget"],
    );
    rejects(
        "k_t",
        "k_t = 250.0             # N/m",
        "k_t = 1e300",
        &["contact.particle.k_t = 1e300"],
    );
    rejects(
        "k_t_stiff",
        "k_t = 250.0             # N/m",
        "k_t = 1e29",
        &[
            "contact.particle.k_t = 1e29",
            "K_max = 1e29 N/m from contact.particle.k_t",
        ],
    );
    rejects(
        "settle",
        "max_time = 0.5",
        "max_time = 1000",
        &["settle.max_time = 1000", "at most 10"],
    );
    rejects(
        "max_overlap",
        "[output]",
        "[health]\nmax_overlap = 0.0\n[output]",
        &["health.max_overlap = 0", "above 0 and at most 0.5"],
    );
    // the message quotes a long line in part, not whole
    let long = format!("description = \"{}", "x".repeat(5_000_000));
    let path = write("long.toml", &long);
    let (code, _, err) = vibrobed(&["check", path.to_str().unwrap()]);
    println!("a 5 MB line: exit {code}, {} bytes of message", err.len());
    assert_eq!(code, 1);
    assert!(
        err.len() < 2000 && err.contains("characters in all"),
        "{}",
        &err[..err.len().min(3000)]
    );
}

/// `check` says how much a run will write and warns above 10 GB.
#[test]
fn check_prints_the_projected_output_and_warns_when_it_is_large() {
    let (code, out, err) = vibrobed(&["check", "scenarios/mixture-a.toml"]);
    assert_eq!(code, 0, "{err}");
    let line = out
        .lines()
        .find(|l| l.starts_with("projected output"))
        .unwrap_or("");
    println!("{line}");
    // 1 s: 101 snapshots of 1000 particles (about 140 B each) with 325 gas cells, 1001 rows
    assert!(
        line.contains("MB") && line.contains("101 snapshots") && line.contains("1001 series rows"),
        "{line}"
    );
    assert!(!err.contains("warning"), "{err}");
    let path = write(
        "long-run.toml",
        &GOOD.replace("duration = 1.0", "duration = 2000.0"),
    );
    let (code, out, err) = vibrobed(&["check", path.to_str().unwrap()]);
    println!("{}\n{}", out.lines().last().unwrap_or(""), err.trim());
    assert_eq!(code, 0);
    assert!(
        err.contains("warning: the outputs would take about") && err.contains("GB"),
        "{err}"
    );
}

/// The minor ones: each bad argument is refused by name with a non-zero exit, no panic.
#[test]
fn bad_arguments_are_refused_by_name() {
    let vacuum = "scenarios/mixture-a-vacuum.toml";
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "sweep",
                vacuum,
                "--frequency",
                "30",
                "--gamma",
                "3",
                "--threads",
                "0",
            ],
            "--threads = 0",
        ),
        (
            vec!["sweep", vacuum, "--frequency", "10:20", "--gamma", "3"],
            "give the step too",
        ),
        (
            vec![
                "sweep",
                vacuum,
                "--frequency",
                "30",
                "--gamma",
                "3",
                "--replicas",
                "100000000",
                "--emit-jobs",
                "/dev/null/never",
            ],
            "at most 100000 in one sweep",
        ),
        (
            vec![
                "run",
                vacuum,
                "--duration",
                "-1",
                "--out",
                "/dev/null/never",
            ],
            "--duration = -1",
        ),
        (vec!["resume", "/nonexistent/run"], "no such folder"),
        (vec!["render", "/nonexistent/run"], "no such folder"),
        (vec!["render", "docs", "--scale", "-5"], "--scale = -5"),
        (vec!["bench", "--budget", "0"], "--budget = 0"),
    ];
    for (args, want) in cases {
        let t = std::time::Instant::now();
        let (code, _, err) = vibrobed(&args);
        println!(
            "{args:?}: exit {code} in {:.2} s, {}",
            t.elapsed().as_secs_f64(),
            err.trim()
        );
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(
            err.contains(want) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

/// A run of Mixture A in vacuum for 2 ms on the CPU, in its own folder `vibrobed-NAME-PID`.
fn vacuum_run(name: &str) -> common::Scratch {
    let dir = common::Scratch::path(name);
    let d = dir.to_str().unwrap();
    let (code, _, err) = vibrobed(&[
        "run",
        "scenarios/mixture-a-vacuum.toml",
        "--out",
        d,
        "--duration",
        "0.002",
        "--quiet",
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, 0, "{err}");
    dir
}

/// `render --overlay eps` or `--arrows` on a run without gas is refused, not ignored.
#[test]
fn gas_overlays_on_a_vacuum_run_are_refused() {
    let dir = vacuum_run("cli-vacuum");
    let d = dir.to_str().unwrap();
    for flag in [vec!["--overlay", "eps"], vec!["--arrows"]] {
        let args = [&["render", d, "--backend", "cpu"][..], &flag[..]].concat();
        let (code, _, err) = vibrobed(&args);
        println!("{flag:?}: exit {code}, {}", err.trim());
        assert_eq!(code, 1);
        assert!(err.contains("has no gas"), "{err}");
    }
    // a scale whose frames no GPU could draw is refused, saying the largest that fits
    let (code, _, err) = vibrobed(&["render", d, "--scale", "1000", "--backend", "cpu"]);
    println!("--scale 1000: exit {code}, {}", err.trim());
    assert_eq!(code, 1);
    assert!(
        err.contains("--scale = 1000 px/mm draws") && err.contains("give at most"),
        "{err}"
    );
    // and every command with its standard output closed ends without a panic
    for args in [
        vec!["check", "scenarios/mixture-a-vacuum.toml"],
        vec!["adapters"],
        vec!["export", d],
        vec!["render", d, "--backend", "cpu"],
        vec![
            "run",
            "scenarios/mixture-a-vacuum.toml",
            "--out",
            d,
            "--overwrite",
            "--duration",
            "0.002",
            "--quiet",
            "--backend",
            "cpu",
        ],
        vec!["bench", "--sizes", "0"],
    ] {
        let mut child = common::command()
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        println!("{args:?} into a closed pipe: {}", out.status);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(matches!(out.status.code(), Some(0 | 1)), "{args:?}: {err}");
    }
}

/// A first run on a headless machine with no XDG_RUNTIME_DIR prints no `error:` line: the
/// binary gives the Vulkan loader and Mesa a private runtime folder before they look for one
/// (mutation-checked: without gpu::give_loader_a_runtime_dir lavapipe prints "error:
/// XDG_RUNTIME_DIR is invalid or not set in the environment." twice, and this fails).
#[test]
fn a_successful_first_run_without_a_runtime_dir_prints_no_error_line() {
    let out = std::env::temp_dir().join(format!("vibrobed-cli-clean-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    for args in [
        vec!["adapters"],
        vec![
            "run",
            "scenarios/mixture-c-200-45hz-g2.25-vacuum.toml",
            "--duration",
            "0.001",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
    ] {
        let o = common::command()
            .env_remove("XDG_RUNTIME_DIR")
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        println!(
            "vibrobed {}: exit {:?}\n{err}",
            args.join(" "),
            o.status.code()
        );
        assert!(o.status.success(), "{err}");
        assert!(
            !err.lines().any(|l| l.starts_with("error")),
            "an error line on a successful run: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// `--threads N` runs `run` and `resume` on N CPU threads and run.json records it; the series
/// and snapshots are the same bytes on 1 and 2 threads (Mixture A's 1000 particles run on the
/// team with 2); 0 threads is refused by name. Mutation-checked: `run` ignoring opts.threads
/// records the process's count (2 on a 2-CPU machine, whatever RAYON_NUM_THREADS says) for
/// `--threads 1`.
#[test]
fn threads_runs_on_that_many_cpu_threads_and_records_them() {
    let path = write(
        "threads.toml",
        &GOOD.replace("max_time = 0.5", "max_time = 0.01"),
    );
    let dir = std::env::temp_dir().join(format!("vibrobed-cli-threads-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut outs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.join(format!("t{threads}"));
        let (code, _, err) = vibrobed(&[
            "run",
            path.to_str().unwrap(),
            "--backend",
            "cpu",
            "--out",
            out.to_str().unwrap(),
            "--duration",
            "0.002",
            "--stop-at",
            "0.001",
            "--threads",
            threads,
            "--quiet",
        ]);
        assert_eq!(code, 0, "{err}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
        println!(
            "run --threads {threads}: run.json threads {}",
            json["threads"]
        );
        assert_eq!(json["threads"].to_string(), threads);
        let (code, _, err) = vibrobed(&[
            "resume",
            out.to_str().unwrap(),
            "--threads",
            threads,
            "--quiet",
        ]);
        assert_eq!(code, 0, "{err}");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
        println!(
            "resume --threads {threads}: run.json threads {}, device {}",
            json["threads"], json["device"]
        );
        assert_eq!(json["threads"].to_string(), threads);
        let plural = if threads == "1" { "" } else { "s" };
        assert_eq!(json["device"], format!("CPU, {threads} thread{plural}"));
        outs.push(out);
    }
    let read = |out: &PathBuf, f: &str| std::fs::read(out.join(f)).unwrap();
    assert_eq!(read(&outs[0], "series.csv"), read(&outs[1], "series.csv"));
    let mut snaps: Vec<_> = std::fs::read_dir(outs[0].join("snapshots"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    snaps.sort();
    assert!(!snaps.is_empty());
    for f in &snaps {
        let f = std::path::Path::new("snapshots").join(f);
        let f = f.to_str().unwrap();
        assert_eq!(read(&outs[0], f), read(&outs[1], f), "{f}");
    }
    println!(
        "series.csv and {} snapshots identical on 1 and 2 threads",
        snaps.len()
    );
    for bad in ["0", "5000"] {
        let (code, _, err) = vibrobed(&[
            "run",
            path.to_str().unwrap(),
            "--backend",
            "cpu",
            "--out",
            dir.join("bad").to_str().unwrap(),
            "--threads",
            bad,
            "--quiet",
        ]);
        println!("--threads {bad}: {err}");
        assert_ne!(code, 0);
        assert!(
            err.contains(&format!("--threads = {bad}: give a whole number from 1")),
            "{err}"
        );
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// A resumed run's closing line gives the whole run's steps and wall time and says so, with
/// this session's time beside them; a run of one session says nothing of sessions.
#[test]
fn a_resumed_runs_closing_line_says_its_time_is_every_sessions() {
    let d = common::Scratch::new("cli-sessions");
    let out = d.join("run");
    let o = out.to_str().unwrap();
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/mixture-c-200-45hz-g2.25-vacuum.toml"
    );
    let args = [
        "run",
        scenario,
        "--duration",
        "0.004",
        "--backend",
        "cpu",
        "--out",
        o,
    ];
    let (code, stdout, err) = vibrobed(&[&args[..], &["--stop-at", "0.002"]].concat());
    assert_eq!(code, 0, "{err}");
    let (code, resumed, err2) = vibrobed(&["resume", o]);
    assert_eq!(code, 0, "{err2}");
    let (code, whole, err3) = vibrobed(&[&args[..], &["--overwrite"]].concat());
    assert_eq!(code, 0, "{err3}");
    let closing = |text: &str, err: &str| -> String {
        format!("{text}{err}")
            .lines()
            .find(|l| l.contains("steps in"))
            .unwrap_or_default()
            .to_string()
    };
    let (r, w) = (closing(&resumed, &err2), closing(&whole, &err3));
    println!(
        "stopped: {}\nresumed: {r}\none session: {w}",
        (stdout + &err).trim()
    );
    assert!(r.contains("(every session of the run; this one "), "{r}");
    assert!(!w.contains("every session"), "{w}");
}

/// A finished run that keeps a checkpoint keeps it at its end: after a stop at 2 ms and a
/// resume to 4 ms the checkpoint stands at 4 ms (it stood at 2 ms), and lengthening the run
/// from it gives the bytes of a run straight to 6 ms.
#[test]
fn a_finished_resume_leaves_its_checkpoint_at_its_end() {
    use vibrobed::io::checkpoint::{path, Checkpoint};
    let d = common::Scratch::new("cli-final-checkpoint");
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/mixture-c-200-45hz-g2.25-vacuum.toml"
    );
    let (part, whole) = (d.join("part"), d.join("whole"));
    let (p, w) = (part.to_str().unwrap(), whole.to_str().unwrap());
    let common = ["--backend", "cpu", "--quiet"];
    let ok = |args: &[&str]| {
        let (code, _, err) = vibrobed(&[args, &common[..]].concat());
        assert_eq!(code, 0, "{args:?}: {err}");
    };
    ok(&[
        "run",
        scenario,
        "--duration",
        "0.004",
        "--stop-at",
        "0.002",
        "--out",
        p,
    ]);
    let at = |dir: &std::path::Path| Checkpoint::read(&path(dir)).unwrap().0.run.t;
    let stopped = at(&part);
    ok(&["resume", p]);
    let finished = at(&part);
    println!("checkpoint at t = {stopped:.6} s after the stop, {finished:.6} s after the resume");
    assert!((stopped - 0.002).abs() < 1e-5, "{stopped}");
    assert!(
        (finished - 0.004).abs() < 1e-5,
        "the checkpoint stayed at {finished} s"
    );
    ok(&["resume", p, "--duration", "0.006"]);
    ok(&["run", scenario, "--duration", "0.006", "--out", w]);
    let (a, b) = (
        std::fs::read(part.join("series.csv")).unwrap(),
        std::fs::read(whole.join("series.csv")).unwrap(),
    );
    assert!(
        a == b,
        "lengthened from the final checkpoint, series.csv differs"
    );
}

/// `render --backend gpu` where no adapter opens fails naming why, as `run --backend gpu` does
/// (it drew on the CPU instead, saying nothing); `--backend auto` there draws on the CPU.
#[test]
fn render_on_the_gpu_without_an_adapter_fails_and_auto_draws_on_the_cpu() {
    let dir = vacuum_run("cli-render-gpu");
    let d = dir.to_str().unwrap();
    // no adapter on a backend this platform lacks
    let render = |backend: &str| {
        let out = common::command()
            .args(["render", d, "--backend", backend])
            .env("WGPU_BACKEND", "metal")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        println!(
            "render --backend {backend}: exit {:?}, {}",
            out.status.code(),
            err.trim()
        );
        (out.status.code(), err)
    };
    let (code, err) = render("gpu");
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("render --backend gpu") && err.contains("no GPU adapter"),
        "{err}"
    );
    let (code, err) = render("auto");
    assert_eq!(code, Some(0), "{err}");
    assert!(dir.join("animation.gif").is_file());
}

/// `--version` names the fingerprint of the engine's results beside the version (what
/// run.json records as vibrobed_results), so that a user can say which engine a figure is from.
#[test]
fn version_names_the_results_fingerprint() {
    let (code, stdout, err) = vibrobed(&["--version"]);
    assert_eq!(code, 0, "{err}");
    println!("{}", stdout.trim());
    assert_eq!(
        stdout.trim(),
        format!(
            "vibrobed {} (results {})",
            env!("CARGO_PKG_VERSION"),
            vibrobed::app::RESULTS
        )
    );
}
