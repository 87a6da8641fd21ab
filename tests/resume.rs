//! Checkpoints and interruption, through the binary: a resumed run is bit-identical to an
//! uninterrupted one (CPU; GPU on the same adapter), Ctrl-C writes a checkpoint, a run killed
//! with SIGKILL leaves readable outputs and resumes from its last checkpoint.

use common::vibrobed;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

const MIXTURE_A: &str = "scenarios/mixture-a.toml";
const SMALL: &str = "scenarios/mixture-c-200-45hz-g2.25.toml";

fn ok(args: &[&str]) -> String {
    let (code, out, err) = vibrobed(args);
    assert_eq!(
        code, 0,
        "vibrobed {args:?} exited with {code}\n{out}\n{err}"
    );
    out
}

fn scratch(name: &str) -> common::Scratch {
    common::Scratch::path(&format!("resume-{name}"))
}

/// Every output of run `b` equals run `a`'s, byte for byte (run.json aside: it holds the
/// wall time). Returns how many files were compared.
fn same_outputs(a: &Path, b: &Path) -> usize {
    let sa = std::fs::read(a.join("series.csv")).unwrap();
    let sb = std::fs::read(b.join("series.csv")).unwrap();
    assert!(
        sa == sb,
        "series.csv differs: {} vs {} bytes; first difference at byte {:?}",
        sa.len(),
        sb.len(),
        sa.iter().zip(&sb).position(|(x, y)| x != y)
    );
    let mut names: Vec<_> = std::fs::read_dir(a.join("snapshots"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    for name in &names {
        let fa = std::fs::read(a.join("snapshots").join(name)).unwrap();
        let fb = std::fs::read(b.join("snapshots").join(name))
            .unwrap_or_else(|_| panic!("{name:?} missing from the resumed run"));
        assert!(fa == fb, "snapshots/{name:?} differs after the resume");
    }
    let nb = std::fs::read_dir(b.join("snapshots")).unwrap().count();
    assert_eq!(names.len(), nb, "the resumed run has other snapshots");
    names.len() + 1
}

#[test]
fn a_resumed_run_is_bit_identical_to_an_uninterrupted_one_on_the_cpu() {
    // Mixture A with air, 1000 particles: the threaded path and the gas both cross the stop
    let (full, part) = (scratch("cpu-full"), scratch("cpu-part"));
    let common = ["--duration", "0.02", "--quiet", "--backend", "cpu"];
    let f = full.to_str().unwrap();
    let p = part.to_str().unwrap();
    ok(&[&["run", MIXTURE_A, "--out", f], &common[..]].concat());
    let out = ok(&[
        &["run", MIXTURE_A, "--out", p, "--stop-at", "0.0123"],
        &common[..],
    ]
    .concat());
    assert!(out.contains("stopped at t = 0.0123"), "{out}");
    let ck = std::fs::read(part.join("checkpoint.bin")).unwrap();
    ok(&["resume", p, "--quiet"]);
    let n = same_outputs(&full, &part);
    println!(
        "{n} files equal byte for byte after a stop at 0.0123 s and a resume (checkpoint {} kB)",
        ck.len() / 1000
    );
    let json = std::fs::read_to_string(part.join("run.json")).unwrap();
    assert!(json.contains("\"status\": \"finished\""), "{json}");
    // a run that has finished can be lengthened
    let out = ok(&["resume", p, "--quiet", "--duration", "0.021"]);
    assert!(out.contains("outputs in"), "{out}");
}

/// On both GPU executors, Mixture C of 200 with air; its settling cut to 4 ms (from the 32 ms
/// its rule takes: a software adapter's fused step runs it on one thread), the stop and resume
/// fall in the shaking as before. Mutation-checked: the GPU's upload of a state dropping the
/// particles' spin fails it with "series.csv differs … first difference at byte Some(947)".
#[test]
fn a_resumed_gpu_run_is_bit_identical_on_the_same_adapter() {
    if vibrobed::host::gpu::test_context().is_none() {
        return;
    }
    for step in ["fused", "passes"] {
        resumed_gpu_run_is_bit_identical(step);
    }
}

fn resumed_gpu_run_is_bit_identical(step: &str) {
    let (full, part) = (
        scratch(&format!("gpu-full-{step}")),
        scratch(&format!("gpu-part-{step}")),
    );
    let common = [
        "--gpu-step",
        step,
        "--duration",
        "0.008",
        "--quiet",
        "--backend",
        "gpu",
        "--checkpoint-every",
        "0.003",
    ];
    let mut s = vibrobed::host::scenario::load(Path::new(SMALL)).unwrap();
    s.settle.max_time = 0.004;
    let dir = common::Scratch::new(&format!("resume-gpu-{step}-scenario"));
    let file = dir.join("small.toml");
    std::fs::write(&file, s.to_toml()).unwrap();
    let small = file.to_str().unwrap();
    let f = full.to_str().unwrap();
    let p = part.to_str().unwrap();
    ok(&[&["run", small, "--out", f], &common[..]].concat());
    ok(&[
        &["run", small, "--out", p, "--stop-at", "0.0047"],
        &common[..],
    ]
    .concat());
    ok(&["resume", p, "--quiet", "--gpu-step", step]);
    let n = same_outputs(&full, &part);
    let json = std::fs::read_to_string(part.join("run.json")).unwrap();
    assert!(
        json.contains(&format!("\"gpu_step\": \"{step}\"")),
        "run.json names the executor: {json}"
    );
    println!(
        "GPU, {step} step: {n} files equal byte for byte after a stop at 0.0047 s and a resume"
    );
}

/// Starts a 200-particle run into `dir` and waits until `ready(dir)` holds.
fn start_and_wait(
    dir: &Path,
    extra: &[&str],
    ready: impl Fn(&Path) -> bool,
) -> std::process::Child {
    let d = dir.to_str().unwrap();
    let mut child = common::command()
        .args([
            "run",
            SMALL,
            "--out",
            d,
            "--duration",
            "0.4",
            "--quiet",
            "--backend",
            "cpu",
        ])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !ready(dir) {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the run ended ({status}) before it could be interrupted");
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the run never got going"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

fn series_rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("series.csv"))
        .map(|s| s.lines().count())
        .unwrap_or(0)
}

fn interrupted_by(signal: &str) {
    let (full, part) = (
        scratch(&format!("{signal}-full")),
        scratch(&format!("{signal}-part")),
    );
    let common = ["--duration", "0.4", "--quiet", "--backend", "cpu"];
    ok(&[
        &["run", SMALL, "--out", full.to_str().unwrap()],
        &common[..],
    ]
    .concat());
    let child = start_and_wait(&part, &[], |d| series_rows(d) > 30);
    let sent = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(130),
        "exit after SIG{signal}\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("interrupted at t = "), "{stdout}");
    assert!(part.join("checkpoint.bin").exists());
    let json = std::fs::read_to_string(part.join("run.json")).unwrap();
    assert!(json.contains("\"status\": \"interrupted\""), "{json}");
    let rows = series_rows(&part);
    ok(&["resume", part.to_str().unwrap(), "--quiet"]);
    let n = same_outputs(&full, &part);
    println!("SIG{signal} after {rows} series rows ({stdout}); {n} files equal after the resume");
}

#[test]
fn ctrl_c_writes_a_checkpoint_and_the_resumed_run_matches() {
    interrupted_by("INT");
}

#[test]
fn sigterm_writes_a_checkpoint_and_the_resumed_run_matches() {
    interrupted_by("TERM");
}

#[test]
fn a_run_killed_with_sigkill_leaves_readable_outputs_and_resumes_from_its_last_checkpoint() {
    let (full, part) = (scratch("kill-full"), scratch("kill-part"));
    let extra = ["--checkpoint-every", "0.05"];
    let common = ["--duration", "0.4", "--quiet", "--backend", "cpu"];
    ok(&[
        &["run", SMALL, "--out", full.to_str().unwrap()],
        &common[..],
        &extra[..],
    ]
    .concat());
    // past the first checkpoint and a little more, so the kill falls between two
    let mut child = start_and_wait(&part, &extra, |d| {
        d.join("checkpoint.bin").exists() && series_rows(d) > 80
    });
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "{status}");
    // every file readable: series rows whole, snapshots parse
    let text = std::fs::read_to_string(part.join("series.csv")).unwrap();
    assert!(text.ends_with('\n'), "series.csv ends inside a row");
    let columns = text.lines().next().unwrap().split(',').count();
    for (k, line) in text.lines().enumerate() {
        assert_eq!(
            line.split(',').count(),
            columns,
            "series.csv row {k}: {line}"
        );
    }
    let mut snaps = 0;
    for e in std::fs::read_dir(part.join("snapshots")).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("snapshot-") && name.ends_with(".csv") {
            vibrobed::io::output::Snapshot::read(&path)
                .unwrap_or_else(|e| panic!("{name} unreadable after SIGKILL: {e}"));
            snaps += 1;
        }
    }
    let rows = text.lines().count() - 1;
    ok(&["resume", part.to_str().unwrap(), "--quiet"]);
    let n = same_outputs(&full, &part);
    println!(
        "SIGKILL after {rows} series rows and {snaps} snapshots, all readable; {n} files equal after the resume"
    );
}

#[test]
fn a_damaged_or_missing_checkpoint_is_refused_with_a_message() {
    let dir = scratch("damaged");
    let d = dir.to_str().unwrap();
    let (code, _, err) = vibrobed(&["resume", d]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no such folder"), "{err}");
    std::fs::create_dir_all(&dir).unwrap();
    let (code, _, err) = vibrobed(&["resume", d]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no checkpoint"), "{err}");
    ok(&[
        "run",
        SMALL,
        "--out",
        d,
        "--duration",
        "0.01",
        "--stop-at",
        "0.005",
        "--quiet",
        "--backend",
        "cpu",
    ]);
    let path = dir.join("checkpoint.bin");
    let good = std::fs::read(&path).unwrap();
    let mut flipped = good.clone();
    let k = flipped.len() / 2;
    flipped[k] ^= 0x10;
    let cases: [(&str, Vec<u8>, &str); 3] = [
        ("a flipped bit", flipped, "checksum does not match"),
        (
            "cut short",
            good[..good.len() - 100].to_vec(),
            "checksum does not match",
        ),
        (
            "not a checkpoint",
            b"t,base_z\n".to_vec(),
            "not a vibrobed checkpoint",
        ),
    ];
    for (what, bytes, expect) in cases {
        std::fs::write(&path, bytes).unwrap();
        let (code, _, err) = vibrobed(&["resume", d, "--quiet"]);
        assert_eq!(code, 1, "{what}: exit {code}\n{err}");
        assert!(
            err.contains(expect) && err.contains("checkpoint.bin"),
            "{what}: {err}"
        );
        assert!(!err.contains("panicked"), "{what}: {err}");
        println!("{what}: {}", err.trim());
    }
}
