//! Trust, round four, for the records `analyze` reads: a damaged series.csv or strobe
//! snapshot is refused by file and line (never a hang, a panic or a figure quietly wrong),
//! one SIGINT stops the analysis with exit 130 and no analysis.json, and the minor defects of
//! the records (issue 45, items 2, 9, 11 and 13).

use common::{bounded, vibrobed};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

mod common;

const C200: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/scenarios/mixture-c-200-45hz-g2.25-vacuum.toml"
);

/// Far above the second an analysis of these runs takes: past it the command hangs.
const HANG: Duration = Duration::from_secs(120);

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn ok(args: &[&str]) -> String {
    let (code, out, err) = vibrobed(args);
    assert_eq!(code, 0, "vibrobed {args:?}: {code}\n{out}\n{err}");
    err
}

/// One run for the whole file: Mixture C of 200 in vacuum, 0.1 s (4.5 base cycles: strobes
/// 0 to 4), one CPU thread.
fn base_run() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        // under target/ (the next test run replaces it)
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("trust-records-base");
        let _ = std::fs::remove_dir_all(&dir);
        ok(&[
            "run",
            C200,
            "--duration",
            "0.1",
            "--threads",
            "1",
            "--backend",
            "cpu",
            "--quiet",
            "--out",
            s(&dir),
        ]);
        dir
    })
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).unwrap();
        }
    }
}

/// A copy of the base run damaged by `edit`, analysed: the refusal (exit 1, neither a panic
/// nor a hang), printed.
fn refused_after(name: &str, edit: impl FnOnce(&Path)) -> String {
    let d = common::Scratch::new(&format!("trust-records-{name}"));
    let dir = d.join("run");
    copy_dir(base_run(), &dir);
    edit(&dir);
    let (code, err) =
        bounded(&["analyze", s(&dir)], HANG).unwrap_or_else(|| panic!("{name}: analyze hangs"));
    println!("{name}: exit {code}: {}", err.trim());
    assert_eq!(code, 1, "{name}: the damaged record must be refused\n{err}");
    assert!(
        !dir.join("analysis.json").exists(),
        "{name}: no analysis.json"
    );
    err
}

/// Rewrites `file` with `f` applied to its lines.
fn edit_lines(file: &Path, f: impl FnOnce(&mut Vec<String>)) {
    let text = std::fs::read_to_string(file).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    f(&mut lines);
    std::fs::write(file, lines.join("\n") + "\n").unwrap();
}

/// Sets field `col` of `line` (1-based, as an editor counts) of a CSV file.
fn set_field(file: &Path, line: usize, col: usize, value: &str) {
    edit_lines(file, |l| {
        let mut f: Vec<String> = l[line - 1].split(',').map(String::from).collect();
        f[col] = value.into();
        l[line - 1] = f.join(",");
    });
}

#[test]
fn the_base_run_analyses() {
    let d = common::Scratch::new("trust-records-whole");
    let dir = d.join("run");
    copy_dir(base_run(), &dir);
    let (code, err) = bounded(&["analyze", s(&dir)], HANG).expect("analyze hangs");
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_damaged_series_is_refused_by_line_and_column() {
    // t is column 0, segregation_index column 6 (series.csv's header)
    let nan_t_middle = refused_after("nan-t-middle", |d| {
        set_field(&d.join("series.csv"), 51, 0, "NaN")
    });
    assert!(
        nan_t_middle.contains("series.csv") && nan_t_middle.contains("line 51"),
        "{nan_t_middle}"
    );
    assert!(nan_t_middle.contains("t = NaN"), "{nan_t_middle}");
    let nan_t_first = refused_after("nan-t-first", |d| {
        set_field(&d.join("series.csv"), 2, 0, "NaN")
    });
    assert!(
        nan_t_first.contains("series.csv") && nan_t_first.contains("line 2"),
        "{nan_t_first}"
    );
    let inf = refused_after("inf-energy", |d| {
        set_field(&d.join("series.csv"), 30, 2, "inf")
    });
    assert!(
        inf.contains("line 30") && inf.contains("kinetic_energy = inf"),
        "{inf}"
    );
    let nan_delta = refused_after("nan-delta", |d| {
        set_field(&d.join("series.csv"), 12, 6, "NaN")
    });
    assert!(
        nan_delta.contains("line 12") && nan_delta.contains("segregation_index = NaN"),
        "{nan_delta}"
    );
    let reversed = refused_after("reversed", |d| {
        edit_lines(&d.join("series.csv"), |l| l[1..].reverse())
    });
    assert!(
        reversed.contains("series.csv") && reversed.contains("line 3"),
        "{reversed}"
    );
    assert!(reversed.contains("does not follow"), "{reversed}");
    let repeated = refused_after("repeated", |d| {
        edit_lines(&d.join("series.csv"), |l| {
            let row = l[20].clone();
            l.insert(21, row)
        })
    });
    assert!(repeated.contains("line 22"), "{repeated}");
}

#[test]
fn a_damaged_strobe_snapshot_is_refused_by_file_and_line() {
    let strobe = |d: &Path| d.join("strobe/strobe-000002.csv");
    // particle 5 is on line 9 (its magic line, its header, its column names, then one a line);
    // x is column 2, z column 3
    let z_inf = refused_after("z-inf", |d| set_field(&strobe(d), 9, 3, "inf"));
    assert!(
        z_inf.contains("strobe-000002.csv") && z_inf.contains("line 9"),
        "{z_inf}"
    );
    let z_huge = refused_after("z-huge", |d| set_field(&strobe(d), 9, 3, "1e30"));
    assert!(
        z_huge.contains("strobe-000002.csv") && z_huge.contains("outside"),
        "{z_huge}"
    );
    let x_nan = refused_after("x-nan", |d| set_field(&strobe(d), 9, 2, "NaN"));
    assert!(
        x_nan.contains("strobe-000002.csv") && x_nan.contains("line 9"),
        "{x_nan}"
    );
    let x_far = refused_after("x-far", |d| set_field(&strobe(d), 9, 2, "-5"));
    assert!(
        x_far.contains("strobe-000002.csv") && x_far.contains("particle 5"),
        "{x_far}"
    );
    let t_nan = refused_after("t-nan", |d| {
        edit_lines(&strobe(d), |l| {
            l[1] = l[1].replacen(&l[1].split(' ').nth(1).unwrap().to_string(), "t=NaN", 1)
        })
    });
    assert!(
        t_nan.contains("strobe-000002.csv") && t_nan.contains("line 2: t=NaN"),
        "{t_nan}"
    );
    let copied = refused_after("copied", |d| {
        std::fs::copy(strobe(d), d.join("strobe/strobe-000009.csv")).unwrap();
    });
    assert!(
        copied.contains("strobe-000002.csv") && copied.contains("strobe-000009.csv"),
        "{copied}"
    );
}

/// SIGINT while analyze waits in the middle of its records (a strobe snapshot that is a FIFO,
/// written only once the signal has arrived): it stops there, exit 130, no analysis.json.
#[cfg(target_os = "linux")]
#[test]
fn one_sigint_stops_analyze_with_exit_130_and_no_analysis() {
    use std::io::{BufRead, Write};
    use std::os::unix::fs::OpenOptionsExt;
    let d = common::Scratch::new("trust-records-sigint");
    let dir = d.join("run");
    copy_dir(base_run(), &dir);
    let held = dir.join("strobe/strobe-000001.csv");
    let content = std::fs::read(&held).unwrap();
    std::fs::remove_file(&held).unwrap();
    assert!(std::process::Command::new("mkfifo")
        .arg(&held)
        .status()
        .unwrap()
        .success());
    let mut child = common::command()
        .args(["analyze", s(&dir)])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            let _ = tx.send(line);
        }
    });
    // the FIFO opens for writing once analyze has opened it for reading
    let mut waited = Duration::ZERO;
    let mut fifo = loop {
        match std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(&held)
        {
            Ok(f) => break f,
            Err(_) => {
                assert!(
                    child.try_wait().unwrap().is_none(),
                    "analyze ended before the FIFO"
                );
                assert!(waited < HANG, "analyze never opened the FIFO");
                std::thread::sleep(Duration::from_millis(10));
                waited += Duration::from_millis(10);
            }
        }
    };
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let said = rx
        .recv_timeout(HANG)
        .expect("analyze said nothing on SIGINT");
    println!("analyze on SIGINT: {said}");
    assert!(said.contains("signal: stopping"), "{said}");
    // the record it waits for arrives after the signal: it must stop, not go on to the end
    let _ = fifo.write_all(&content);
    drop(fifo);
    let (code, _) = (|| {
        let mut waited = Duration::ZERO;
        loop {
            if let Some(st) = child.try_wait().unwrap() {
                return (st.code().unwrap_or(-1), ());
            }
            if waited > HANG {
                let _ = child.kill();
                panic!("analyze did not stop after SIGINT");
            }
            std::thread::sleep(Duration::from_millis(10));
            waited += Duration::from_millis(10);
        }
    })();
    let rest: Vec<String> = rx.try_iter().collect();
    println!("then: {rest:?}; exit {code}");
    assert_eq!(code, 130, "analyze after one SIGINT: {rest:?}");
    assert!(
        !dir.join("analysis.json").exists(),
        "no partial analysis.json"
    );
}

/// A one-species bed has no Δ: docs/analysis.md says null, as for every figure that cannot be
/// formed.
#[test]
fn a_one_species_run_has_no_segregation_figure() {
    let d = common::Scratch::new("trust-records-one-species");
    let text = std::fs::read_to_string(C200).unwrap();
    // Mixture C with its bronze left out and all of it glass
    let (head, bronze) = text.split_once("[[species]]\nname = \"bronze\"").unwrap();
    let rest = &bronze[bronze.find("\n\n").unwrap()..];
    let one = format!("{head}{rest}")
        .replace("fraction = 0.7", "fraction = 1.0")
        .replace("species = \"bronze\"", "species = \"glass\"");
    let file = d.join("glass.toml");
    std::fs::write(&file, one).unwrap();
    let dir = d.join("run");
    ok(&[
        "run",
        s(&file),
        "--duration",
        "0.1",
        "--threads",
        "1",
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        s(&dir),
    ]);
    ok(&["analyze", s(&dir)]);
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("analysis.json")).unwrap()).unwrap();
    let seg = &a["segregation"];
    println!("one species: mean {} final {}", seg["mean"], seg["final"]);
    for key in ["mean", "mean_second_half", "final"] {
        assert!(seg[key].is_null(), "{key} = {}", seg[key]);
    }
}

/// A run stopped and resumed writes the run.json a run straight through writes: the settled
/// bed's figures too, to the last digit (they went through the checkpoint's JSON).
#[test]
fn a_resumed_run_records_the_settled_bed_to_the_last_digit() {
    let d = common::Scratch::new("trust-records-settled");
    let (whole, parts) = (d.join("whole"), d.join("parts"));
    let run = |dir: &Path, extra: &[&str]| {
        ok(&[
            &[
                "run",
                C200,
                "--duration",
                "0.1",
                "--threads",
                "1",
                "--backend",
                "cpu",
                "--quiet",
            ][..],
            &["--out", s(dir)],
            extra,
        ]
        .concat())
    };
    run(&whole, &[]);
    run(&parts, &["--stop-at", "0.05"]);
    ok(&["resume", s(&parts), "--threads", "1", "--quiet"]);
    let settled = |dir: &Path| {
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
        j["settled"].to_string()
    };
    println!("whole {}\nparts {}", settled(&whole), settled(&parts));
    assert_eq!(settled(&whole), settled(&parts));
}

/// Where the duration is a whole number of snapshot intervals, the last snapshot is the run's
/// end, one interval after the one before (the interval's rounding to whole steps put a regular
/// snapshot 5 steps before the end at 0.005 s over 0.05 s).
#[test]
fn the_last_two_snapshots_are_an_interval_apart() {
    let d = common::Scratch::new("trust-records-last-snapshots");
    let text = std::fs::read_to_string(C200).unwrap();
    let file = d.join("c200.toml");
    std::fs::write(
        &file,
        text.replace("snapshot_interval = 1e-2", "snapshot_interval = 5e-3"),
    )
    .unwrap();
    let dir = d.join("run");
    ok(&[
        "run",
        s(&file),
        "--duration",
        "0.05",
        "--threads",
        "1",
        "--backend",
        "cpu",
        "--quiet",
        "--out",
        s(&dir),
    ]);
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("snapshots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_str()
                .unwrap()
                .starts_with("snapshot-")
        })
        .collect();
    files.sort();
    let steps: Vec<u64> = files
        .iter()
        .map(|p| vibrobed::io::output::Snapshot::read_step(p).unwrap())
        .collect();
    let gaps: Vec<u64> = steps.windows(2).map(|w| w[1] - w[0]).collect();
    println!("snapshot steps {steps:?}");
    let regular = gaps[0];
    assert_eq!(steps.len(), 11, "0.05 s / 0.005 s + 1 snapshots");
    for g in &gaps {
        assert!(
            g * 10 >= regular * 9 && g * 10 <= regular * 11,
            "a gap of {g} steps beside {regular}: {gaps:?}"
        );
    }
}
