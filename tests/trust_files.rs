//! What a user trips over with files and folders: a lock file that is a link or a FIFO,
//! `--overwrite` leaving an earlier run's pictures, errors that do not name their path,
//! a damaged gas grid, checkpoint and stop options that cannot do what they say, a run
//! without snapshots given to render and export (issue 45, items 6, 8, 10, 12 and 13).

use common::vibrobed;
use std::path::Path;
use std::time::{Duration, Instant};

mod common;

const VACUUM: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/scenarios/mixture-c-200-45hz-g2.25-vacuum.toml"
);
const AIR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/scenarios/mixture-c-200-45hz-g2.25.toml"
);

/// A tiny run: 0.05 s of shaking (2.25 base cycles at 45 Hz), one thread, the CPU.
const TINY: [&str; 7] = [
    "--duration",
    "0.05",
    "--threads",
    "1",
    "--backend",
    "cpu",
    "--quiet",
];

/// A fresh empty folder for one test, removed when it passes.
fn scratch(name: &str) -> common::Scratch {
    common::Scratch::new(&format!("trust-files-{name}"))
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `vibrobed args`, which must succeed: its stdout.
fn ok(args: &[&str]) -> String {
    let (code, out, err) = vibrobed(args);
    assert_eq!(
        code, 0,
        "vibrobed {args:?} exited with {code}\n{out}\n{err}"
    );
    out
}

/// `vibrobed args`, which must fail with exit code 1: its stderr (printed).
fn refused(args: &[&str]) -> String {
    let (code, out, err) = vibrobed(args);
    println!("vibrobed {}: exit {code}\n{}", args.join(" "), err.trim());
    assert_eq!(code, 1, "vibrobed {args:?} must be refused\n{out}\n{err}");
    err
}

/// A tiny run of `scenario` into `out`, with `extra` options.
fn tiny_run(scenario: &str, out: &Path, extra: &[&str]) {
    ok(&[&["run", scenario, "--out", s(out)], &TINY[..], extra].concat());
}

/// `vibrobed args` with a time limit: (exit code, stderr), or None when it had to be killed.
fn within(args: &[&str], limit: Duration) -> Option<(i32, String)> {
    use std::io::Read;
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
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return Some((status.code().unwrap_or(-1), err));
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The names in a folder, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[cfg(unix)]
#[test]
fn a_lock_file_that_is_a_symbolic_link_is_refused_and_what_it_points_at_is_kept() {
    let d = scratch("lock-link");
    let precious = d.join("precious.txt");
    std::fs::write(&precious, "precious\n").unwrap();
    let run = d.join("run");
    std::fs::create_dir(&run).unwrap();
    std::os::unix::fs::symlink("../precious.txt", run.join(".lock")).unwrap();
    let err = refused(&[&["run", VACUUM, "--out", s(&run)], &TINY[..]].concat());
    let kept = std::fs::read_to_string(&precious).unwrap();
    println!("precious.txt after the run: {kept:?}");
    assert_eq!(
        kept, "precious\n",
        "the lock must not write through the link"
    );
    assert!(
        err.contains(&run.join(".lock").display().to_string())
            && err.contains("symbolic link")
            && err.contains("../precious.txt"),
        "{err}"
    );
    assert!(
        !run.join("run.json").exists(),
        "a refused run writes nothing"
    );
    // a resume takes the same lock
    let err = refused(&["resume", s(&run), "--quiet"]);
    assert!(err.contains("symbolic link"), "{err}");
    assert_eq!(std::fs::read_to_string(&precious).unwrap(), "precious\n");
}

#[cfg(unix)]
#[test]
fn a_lock_file_that_is_a_fifo_is_refused_at_once() {
    let d = scratch("lock-fifo");
    let run = d.join("run");
    std::fs::create_dir(&run).unwrap();
    let fifo = run.join(".lock");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success(), "mkfifo {}", fifo.display());
    let args = [&["run", VACUUM, "--out", s(&run)], &TINY[..]].concat();
    let start = Instant::now();
    let Some((code, err)) = within(&args, Duration::from_secs(60)) else {
        panic!("vibrobed run with a FIFO as its lock file still runs after 60 s: it hangs");
    };
    println!(
        "run with a FIFO .lock: exit {code} after {:.2} s\n{}",
        start.elapsed().as_secs_f64(),
        err.trim()
    );
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&fifo.display().to_string()) && err.contains("FIFO"),
        "{err}"
    );
    // a folder where the lock file should be is refused too, as what it is
    let run2 = d.join("run2");
    std::fs::create_dir_all(run2.join(".lock")).unwrap();
    let err = refused(&[&["run", VACUUM, "--out", s(&run2)], &TINY[..]].concat());
    assert!(err.contains(".lock is a folder"), "{err}");
}

#[test]
fn overwrite_clears_everything_render_export_and_analyze_wrote() {
    let d = scratch("overwrite");
    let (old, fresh) = (d.join("old"), d.join("fresh"));
    tiny_run(VACUUM, &old, &[]);
    ok(&["render", s(&old), "--backend", "cpu"]);
    ok(&["export", s(&old)]);
    ok(&["analyze", s(&old)]);
    println!("before --overwrite: {:?}", names(&old));
    assert!(old.join("series.svg").exists(), "render writes series.svg");
    tiny_run(VACUUM, &old, &["--overwrite"]);
    tiny_run(VACUUM, &fresh, &[]);
    let (after, want) = (names(&old), names(&fresh));
    println!("after --overwrite: {after:?}\na fresh run: {want:?}");
    assert_eq!(
        after, want,
        "--overwrite leaves what the earlier run's render, export and analyze wrote"
    );
    for name in vibrobed::app::run::OUTPUTS {
        assert!(
            !name.contains('/') && !name.is_empty(),
            "OUTPUTS names files of the folder: {name}"
        );
    }
}

#[test]
fn render_and_export_name_the_path_they_cannot_write() {
    // the tests run as root, which chmod does not stop: a file where a folder must be (and a
    // folder where a file must be) makes the writes fail instead
    let d = scratch("unwritable");
    let run = d.join("run");
    tiny_run(VACUUM, &run, &[]);
    std::fs::write(run.join("frames"), "a file where render makes a folder").unwrap();
    let err = refused(&["render", s(&run), "--backend", "cpu"]);
    assert!(
        err.contains(&run.join("frames").display().to_string()),
        "the error names frames/: {err}"
    );
    std::fs::remove_file(run.join("frames")).unwrap();
    let frame = run.join("frames/frame-000000.png");
    std::fs::create_dir_all(&frame).unwrap();
    let err = refused(&["render", s(&run), "--backend", "cpu"]);
    assert!(
        err.contains(&frame.display().to_string()),
        "the error names the frame: {err}"
    );
    std::fs::write(run.join("vtk"), "a file where export makes a folder").unwrap();
    let err = refused(&["export", s(&run)]);
    assert!(
        err.contains(&run.join("vtk").display().to_string()),
        "the error names vtk/: {err}"
    );
    std::fs::remove_file(run.join("vtk")).unwrap();
    let dump = run.join("dump.lammpstrj");
    std::fs::create_dir_all(&dump).unwrap();
    let err = refused(&["export", s(&run)]);
    assert!(
        err.contains(&dump.display().to_string()),
        "the error names the dump: {err}"
    );
}

#[test]
fn report_checks_its_arguments_before_it_creates_or_analyses_anything() {
    let d = scratch("report");
    // no cases folder: named, and nothing made for the report
    let missing = d.join("no-such-cases");
    let out = d.join("doc/results.md");
    let err = refused(&["report", s(&missing), "--out", s(&out)]);
    assert!(
        err.contains(&missing.display().to_string()) && err.contains("no such folder"),
        "{err}"
    );
    assert!(
        !d.join("doc").exists(),
        "a refused report creates nothing: {:?}",
        names(&d)
    );
    // a case to judge, which a report would analyse (writing its analysis.json)
    let cases = d.join("cases");
    let case = cases.join("mixture-c-200-45hz-g2.25");
    tiny_run(AIR, &case, &[]);
    let folder = d.join("a-folder");
    std::fs::create_dir(&folder).unwrap();
    let err = refused(&["report", s(&cases), "--out", s(&folder)]);
    assert!(
        err.contains(&folder.display().to_string()) && err.contains("is a folder"),
        "{err}"
    );
    // an --out without an extension would be its own pictures folder
    let bare = d.join("results");
    let err = refused(&["report", s(&cases), "--out", s(&bare)]);
    assert!(
        err.contains(&bare.display().to_string()) && err.contains("extension"),
        "{err}"
    );
    assert!(!bare.exists(), "nothing made for a refused --out");
    // a file for the cases folder
    let err = refused(&["report", s(&case.join("run.json")), "--out", s(&out)]);
    assert!(err.contains("is a file, not a folder"), "{err}");
    assert!(
        !case.join("analysis.json").exists(),
        "the arguments are checked before any case is analysed"
    );
}

#[test]
fn a_cut_gas_grid_is_refused_naming_its_file() {
    let d = scratch("gas-grid");
    let run = d.join("run");
    tiny_run(AIR, &run, &[]);
    let grid = run.join("snapshots/gas-000003.csv");
    let text = std::fs::read_to_string(&grid).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // row j = 0 holds nx cells
    let nx = lines[2..]
        .iter()
        .take_while(|l| l.split(',').nth(1) == Some("0"))
        .count();
    println!(
        "{}: {} lines, {nx} cells a row",
        grid.display(),
        lines.len()
    );
    let name = grid.display().to_string();
    let cut = |n: usize| {
        std::fs::write(&grid, lines[..n].join("\n") + "\n").unwrap();
    };
    // cut inside a row of cells: every reader names the file
    cut(2 + 2 * nx + 5);
    for args in [
        vec!["analyze", s(&run)],
        vec!["export", s(&run)],
        vec!["render", s(&run), "--backend", "cpu", "--overlay", "eps"],
    ] {
        let err = refused(&args);
        assert!(err.contains(&name), "{args:?}: {err}");
    }
    // cut between two rows of cells: the count against the run's grid
    cut(2 + 2 * nx);
    for args in [
        vec!["export", s(&run)],
        vec!["render", s(&run), "--backend", "cpu", "--overlay", "eps"],
    ] {
        let err = refused(&args);
        assert!(
            err.contains(&name) && err.contains("cells"),
            "{args:?}: {err}"
        );
    }
    // cut inside the last field of the last row (no line end)
    std::fs::write(&grid, &text[..text.len() - 3]).unwrap();
    let err = refused(&["analyze", s(&run)]);
    assert!(err.contains(&name) && err.contains("line end"), "{err}");
}

#[test]
fn two_strobe_snapshots_are_reported_as_two_of_the_three_needed() {
    let d = scratch("strobes");
    let run = d.join("run");
    tiny_run(VACUUM, &run, &[]);
    let strobe = run.join("strobe");
    let mut files = names(&strobe);
    println!("strobe/: {files:?}");
    assert!(files.len() >= 2, "{files:?}");
    for f in files.split_off(2) {
        std::fs::remove_file(strobe.join(f)).unwrap();
    }
    let err = refused(&["analyze", s(&run)]);
    assert!(
        err.contains(&strobe.display().to_string())
            && err.contains("2 strobe snapshots found")
            && err.contains("at least 3")
            && !err.contains("no strobe snapshots"),
        "{err}"
    );
}

#[test]
fn render_export_and_analyze_of_a_file_say_it_is_a_file() {
    for command in ["analyze", "render", "export"] {
        let err = refused(&[command, AIR]);
        assert!(
            err.contains("is a file, not a folder")
                && err.contains("run's output folder")
                && err.contains("vibrobed run")
                && !err.contains("no such folder"),
            "{command}: {err}"
        );
    }
}

#[test]
fn a_checkpoint_every_step_is_refused_before_the_run_and_the_resume() {
    let d = scratch("checkpoint-every");
    let out = d.join("run");
    let start = Instant::now();
    let err = refused(
        &[
            &[
                "run",
                VACUUM,
                "--out",
                s(&out),
                "--checkpoint-every",
                "1e-9",
            ],
            &TINY[..],
        ]
        .concat(),
    );
    println!("refused in {:.2} s", start.elapsed().as_secs_f64());
    assert!(
        err.contains("--checkpoint-every = 0.000000001")
            && err.contains("output.series_interval = 0.001"),
        "{err}"
    );
    assert!(!out.exists(), "refused before the folder is made");
    // the series interval itself is taken
    tiny_run(
        VACUUM,
        &out,
        &["--checkpoint-every", "0.001", "--stop-at", "0.02"],
    );
    let err = refused(&["resume", s(&out), "--quiet", "--checkpoint-every", "1e-4"]);
    assert!(err.contains("output.series_interval"), "{err}");
    // the refusal leaves the checkpoint to go on from
    ok(&["resume", s(&out), "--quiet"]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    println!(
        "resumed: {} at {} s",
        json["status"], json["simulated_seconds"]
    );
    assert_eq!(json["status"], "finished");
}

#[test]
fn a_stop_at_or_past_the_end_is_refused_before_the_run() {
    let d = scratch("stop-at");
    let out = d.join("run");
    let err = refused(
        &[
            &["run", VACUUM, "--out", s(&out), "--stop-at", "0.06"],
            &TINY[..],
        ]
        .concat(),
    );
    assert!(
        err.contains("--stop-at = 0.06")
            && err.contains("t = 0.05 s")
            && err.contains("no checkpoint"),
        "{err}"
    );
    assert!(!out.exists(), "refused before the folder is made");
    // a resume that would end before its stop
    tiny_run(VACUUM, &out, &["--stop-at", "0.02"]);
    let err = refused(&["resume", s(&out), "--quiet", "--stop-at", "1"]);
    assert!(err.contains("--stop-at = 1 s"), "{err}");
    ok(&["resume", s(&out), "--quiet", "--stop-at", "0.03"]);
    assert!(out.join("checkpoint.bin").exists());
}

#[test]
fn render_and_export_refuse_a_run_without_snapshots() {
    let d = scratch("no-snapshots");
    let text = std::fs::read_to_string(VACUUM)
        .unwrap()
        .replace("[output]\n", "[output]\nsnapshots = false\n");
    assert!(text.contains("snapshots = false"));
    let scenario = d.join("no-snapshots.toml");
    std::fs::write(&scenario, text).unwrap();
    let run = d.join("run");
    tiny_run(s(&scenario), &run, &[]);
    println!("the run wrote {:?}", names(&run));
    let snaps = run.join("snapshots").display().to_string();
    let err = refused(&["render", s(&run), "--backend", "cpu"]);
    assert!(
        err.contains(&format!("no snapshots in {snaps}"))
            && err.contains("output.snapshots = false"),
        "{err}"
    );
    assert!(
        !run.join("animation.gif").exists() && !run.join("frames").exists(),
        "nothing drawn: {:?}",
        names(&run)
    );
    let err = refused(&["export", s(&run)]);
    assert!(err.contains(&format!("no snapshots in {snaps}")), "{err}");
    assert!(
        !run.join("dump.lammpstrj").exists() && !run.join("vtk").exists(),
        "nothing exported: {:?}",
        names(&run)
    );
}
