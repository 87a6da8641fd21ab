//! What `vibrobed report` judges, and what it leaves out (issue 45, items 5 and 7): only runs
//! that are the case's scenario with the seed their name states, finished, of this vibrobed,
//! with numbers for figures; every other run listed by name with the reason; huge figures
//! written with an exponent, a spread that overflows as undefined; an analysis.json that no
//! longer describes its run (a resumed, lengthened run) analysed again.
//!
//! Every run is a copy of Mixture C of 200 (or its vacuum twin, or Mixture A) run for 0.05 s
//! on one CPU thread: three strobe snapshots at 45 Hz, the least the analysis needs.

use common::{vibrobed, Scratch};
use serde_json::Value;
use std::path::{Path, PathBuf};

mod common;

/// The case the tests judge.
const CASE: &str = "mixture-c-200-45hz-g2.25";

/// A fresh folder for one test, removed when it passes.
fn scratch(name: &str) -> Scratch {
    Scratch::new(&format!("trust-report-{name}"))
}

/// A shipped scenario, `scenarios/<name>.toml`.
fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml"))
}

/// Scenario `name` with `seed = k`, written into `dir`.
fn with_seed(dir: &Path, name: &str, k: u64) -> PathBuf {
    let text = std::fs::read_to_string(shipped(name)).unwrap();
    assert!(text.contains("\nseed = 1\n"), "{name} has seed = 1");
    let p = dir.join(format!("{name}.seed{k}.toml"));
    std::fs::write(&p, text.replace("\nseed = 1\n", &format!("\nseed = {k}\n"))).unwrap();
    p
}

/// Runs `scenario` into `out` for 0.05 s on one CPU thread (`extra` options added).
fn run(scenario: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "run",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "0.05",
        "--threads",
        "1",
        "--backend",
        "cpu",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let (code, o, e) = vibrobed(&args);
    assert_eq!(code, 0, "vibrobed {args:?}\n{o}\n{e}");
}

/// The cases folder `d/cases` with the case's run (seed 1) and, for each of `seeds`, its run
/// with that seed (`<case>.seedK`).
fn cases_with(d: &Path, seeds: &[u64]) -> PathBuf {
    let cases = d.join("cases");
    run(&shipped(CASE), &cases.join(CASE), &[]);
    for &k in seeds {
        run(
            &with_seed(d, CASE, k),
            &cases.join(format!("{CASE}.seed{k}")),
            &[],
        );
    }
    cases
}

/// `vibrobed report cases --out d/doc/results.md`: (its terminal output, the Markdown).
fn report(d: &Path, cases: &Path) -> (String, String) {
    let out = d.join("doc/results.md");
    let (code, o, e) = vibrobed(&[
        "report",
        cases.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "report\n{o}\n{e}");
    let md = std::fs::read_to_string(&out).unwrap();
    (format!("{o}{e}"), md)
}

/// The case's row of the report's table.
fn row(md: &str) -> String {
    md.lines()
        .find(|l| l.starts_with(&format!("| [{CASE}]")))
        .unwrap_or_else(|| panic!("no row of {CASE}:\n{md}"))
        .to_string()
}

/// The seeds the row counts, "air, vacuum".
fn seeds(row: &str) -> String {
    row.split(" | ").nth(1).unwrap().to_string()
}

/// The report's line of the run left out as `run` (Markdown list), if any.
fn left_out<'a>(md: &'a str, run: &str) -> Option<&'a str> {
    md.lines().find(|l| l.starts_with(&format!("- `{run}`: ")))
}

/// Asserts the run `run` is listed left out, in the Markdown and on the terminal, with a
/// reason holding each of `why`; prints the line.
fn assert_left_out(terminal: &str, md: &str, run: &str, why: &[&str]) {
    let line = left_out(md, run).unwrap_or_else(|| panic!("{run} not listed as left out:\n{md}"));
    println!("{line}");
    for w in why {
        assert!(line.contains(w), "{run}: {w:?} not in {line:?}");
    }
    assert!(
        terminal.contains(&format!("left out {run}: ")),
        "{run} not named on the terminal:\n{terminal}"
    );
}

/// Edits the JSON file `path` in place.
fn edit(path: &Path, f: impl FnOnce(&mut Value)) {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

/// The record the report keeps of run `run` (`d/doc/results/runs/<run>.json`).
fn kept(d: &Path, run: &str) -> PathBuf {
    d.join(format!("doc/results/runs/{run}.json"))
}

/// Run `run`'s folder removed, so the next report takes it from the record the last one kept,
/// and that record edited by `f`.
fn kept_only(d: &Path, cases: &Path, run: &str, f: impl FnOnce(&mut Value)) {
    std::fs::remove_dir_all(cases.join(run)).unwrap();
    edit(&kept(d, run), f);
}

fn read(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_copy_of_seed_1_placed_as_seed_2_is_left_out_by_name() {
    let d = scratch("copy");
    let cases = cases_with(&d, &[]);
    let copy = cases.join(format!("{CASE}.seed2"));
    let ok = std::process::Command::new("cp")
        .arg("-r")
        .arg(cases.join(CASE))
        .arg(&copy)
        .status()
        .unwrap()
        .success();
    assert!(ok);
    let (terminal, md) = report(&d, &cases);
    let r = row(&md);
    println!("{r}");
    assert_eq!(seeds(&r), "1, 0", "the copy is not a second seed: {r}");
    assert!(r.contains("(1 seed)"), "{r}");
    assert_left_out(
        &terminal,
        &md,
        &format!("{CASE}.seed2"),
        &["its seed is 1, not 2"],
    );
}

#[test]
fn a_vacuum_run_placed_as_a_seed_is_left_out_and_the_vacuum_twin_judged() {
    let d = scratch("vacuum");
    let cases = cases_with(&d, &[]);
    let vacuum = format!("{CASE}-vacuum");
    // the vacuum twin in its place, and one with seed 2 in the place of the air's seed 2
    run(&shipped(&vacuum), &cases.join(&vacuum), &[]);
    run(
        &with_seed(&d, &vacuum, 2),
        &cases.join(format!("{CASE}.seed2")),
        &[],
    );
    let (terminal, md) = report(&d, &cases);
    let r = row(&md);
    println!("{r}");
    assert_eq!(seeds(&r), "1, 1", "{r}");
    assert_left_out(
        &terminal,
        &md,
        &format!("{CASE}.seed2"),
        &["gas.enabled = false", "not a run of"],
    );
    assert!(
        left_out(&md, &vacuum).is_none(),
        "the twin is judged:\n{md}"
    );
}

#[test]
fn a_mixture_a_run_placed_as_a_seed_is_left_out() {
    let d = scratch("mixture-a");
    let cases = cases_with(&d, &[2]);
    run(
        &with_seed(&d, "mixture-a", 3),
        &cases.join(format!("{CASE}.seed3")),
        &[],
    );
    let (terminal, md) = report(&d, &cases);
    let r = row(&md);
    println!("{r}");
    assert_eq!(seeds(&r), "2, 0", "seeds 1 and 2 only: {r}");
    assert!(r.contains("(2) |"), "{r}");
    assert_left_out(
        &terminal,
        &md,
        &format!("{CASE}.seed3"),
        &[
            "its scenario is not",
            "particles.count = 1000 (the case's 200)",
        ],
    );
}

#[test]
fn a_failed_rerun_is_left_out_and_its_old_kept_record_not_used_in_its_place() {
    let d = scratch("rerun");
    let cases = cases_with(&d, &[2]);
    let (_, md) = report(&d, &cases);
    assert_eq!(seeds(&row(&md)), "2, 0");
    let seed2 = format!("{CASE}.seed2");
    assert!(kept(&d, &seed2).is_file(), "the first report kept seed 2");
    // seed 2 run again, and this time it failed
    edit(&cases.join(&seed2).join("run.json"), |j| {
        j["status"] = "failed".into();
        j["reason"] = "particle 23 is outside the container".into();
    });
    let (terminal, md) = report(&d, &cases);
    let r = row(&md);
    println!("{r}");
    assert_eq!(
        seeds(&r),
        "1, 0",
        "the failed rerun counts neither way: {r}"
    );
    assert_left_out(
        &terminal,
        &md,
        &seed2,
        &[
            "did not finish",
            "\"failed\"",
            "outside the container",
            "record an earlier report kept of it is not used",
        ],
    );
}

#[test]
fn a_kept_record_of_a_failed_run_is_left_out() {
    let d = scratch("kept-failed");
    let cases = cases_with(&d, &[2]);
    report(&d, &cases);
    let seed2 = format!("{CASE}.seed2");
    kept_only(&d, &cases, &seed2, |j| j["run"]["status"] = "failed".into());
    let (terminal, md) = report(&d, &cases);
    let r = row(&md);
    println!("{r}");
    assert_eq!(seeds(&r), "1, 0", "{r}");
    assert_left_out(
        &terminal,
        &md,
        &seed2,
        &["\"failed\"", "its record kept by an earlier report"],
    );
}

#[test]
fn runs_of_another_vibrobed_are_left_out_from_their_folder_or_their_kept_record() {
    let d = scratch("version");
    let cases = cases_with(&d, &[2, 3]);
    report(&d, &cases);
    let (seed2, seed3) = (format!("{CASE}.seed2"), format!("{CASE}.seed3"));
    edit(&cases.join(&seed2).join("run.json"), |j| {
        j["vibrobed_version"] = "0.0.9".into()
    });
    kept_only(&d, &cases, &seed3, |j| {
        j["run"]["vibrobed_version"] = "9.9.9".into()
    });
    let (terminal, md) = report(&d, &cases);
    let r = row(&md);
    println!("{r}");
    assert_eq!(seeds(&r), "1, 0", "{r}");
    let this = env!("CARGO_PKG_VERSION");
    assert_left_out(
        &terminal,
        &md,
        &seed2,
        &["written by vibrobed 0.0.9, not", this],
    );
    assert_left_out(
        &terminal,
        &md,
        &seed3,
        &[
            "written by vibrobed 9.9.9, not",
            "kept by an earlier report",
        ],
    );
}

#[test]
fn a_figure_that_is_not_a_number_is_left_out_by_name_and_the_seeds_are_the_values_used() {
    let d = scratch("string");
    let cases = cases_with(&d, &[2, 3]);
    report(&d, &cases);
    let (seed2, seed3) = (format!("{CASE}.seed2"), format!("{CASE}.seed3"));
    // a kept record whose Δ̄ is a string, and a folder whose current analysis.json holds a list
    kept_only(&d, &cases, &seed2, |j| {
        j["figures"]["segregation"]["mean_second_half"] = "0.2".into()
    });
    edit(&cases.join(&seed3).join("analysis.json"), |j| {
        j["segregation"]["mean_second_half"] = serde_json::json!([0.2])
    });
    let (terminal, md) = report(&d, &cases);
    let r = row(&md);
    println!("{r}");
    assert_eq!(seeds(&r), "1, 0", "{r}");
    assert!(r.contains("(1 seed)"), "as many seeds as values used: {r}");
    assert_left_out(
        &terminal,
        &md,
        &seed2,
        &["segregation.mean_second_half is \"0.2\", not a number"],
    );
    assert_left_out(
        &terminal,
        &md,
        &seed3,
        &["segregation.mean_second_half is [0.2], not a number"],
    );
}

#[test]
fn a_huge_figure_is_written_with_an_exponent_and_a_spread_that_overflows_as_undefined() {
    let d = scratch("huge");
    let cases = cases_with(&d, &[2]);
    report(&d, &cases);
    let seed2 = format!("{CASE}.seed2");
    kept_only(&d, &cases, &seed2, |j| {
        j["figures"]["segregation"]["mean_second_half"] = 1e308.into()
    });
    let (_, md) = report(&d, &cases);
    let r = row(&md);
    println!("{r}");
    assert_eq!(seeds(&r), "2, 0", "{r}");
    // the mean of 1e308 and a small Δ̄ is 5e307; their spread overflows
    assert!(r.contains("+5.000e307 ± undefined (2)"), "{r}");
    let longest_digits = md
        .split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap();
    println!("longest run of digits in the report: {longest_digits}");
    assert!(longest_digits < 20, "a number written out in full:\n{md}");
    let bad = common::non_finite_words(&md);
    assert!(
        bad.is_empty(),
        "an infinity or a NaN written: {bad:?}\n{md}"
    );
}

#[test]
fn a_run_json_without_a_status_is_not_counted_as_finished() {
    let d = scratch("no-status");
    let cases = cases_with(&d, &[2]);
    let seed2 = format!("{CASE}.seed2");
    edit(&cases.join(&seed2).join("run.json"), |j| {
        j.as_object_mut().unwrap().remove("status");
    });
    let (terminal, md) = report(&d, &cases);
    let r = row(&md);
    println!("{r}");
    assert_eq!(seeds(&r), "1, 0", "{r}");
    assert_left_out(
        &terminal,
        &md,
        &seed2,
        &["did not finish", "records no status"],
    );
}

#[test]
fn a_resumed_lengthened_runs_analysis_is_stale_and_the_report_analyses_it_again() {
    use vibrobed::io::analyze::{analysis_is_current, analysis_staleness};
    let d = scratch("stale");
    let cases = d.join("cases");
    let dir = cases.join(CASE);
    run(&shipped(CASE), &dir, &["--checkpoint-every", "0.05"]);
    let (code, o, e) = vibrobed(&["analyze", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{o}\n{e}");
    let analysed = |dir: &Path| read(&dir.join("analysis.json"))["analysed"].clone();
    let run_json = |dir: &Path| read(&dir.join("run.json"));
    // what the analysis records of the run it analysed
    let a = analysed(&dir);
    let j = run_json(&dir);
    let rows = std::fs::read_to_string(dir.join("series.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    println!(
        "analysed {a}; run.json steps {} t {}",
        j["steps"], j["simulated_seconds"]
    );
    assert_eq!(a["steps"], j["steps"]);
    assert_eq!(a["simulated_seconds"], j["simulated_seconds"]);
    assert_eq!(a["status"], "finished");
    assert_eq!(a["series_rows"], rows);
    assert_eq!(a["strobe_snapshots"], j["strobes"]);
    assert_eq!(a["snapshots"], j["snapshots"]);
    assert!(analysis_is_current(&dir), "{:?}", analysis_staleness(&dir));
    // a report uses the current analysis
    let (terminal, _) = report(&d, &cases);
    assert!(
        terminal.contains("its analysis.json is current"),
        "{terminal}"
    );
    // resumed and lengthened to 0.1 s: the analysis describes the shorter run
    let (code, o, e) = vibrobed(&[
        "resume",
        dir.to_str().unwrap(),
        "--duration",
        "0.1",
        "--threads",
        "1",
        "--backend",
        "cpu",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{o}\n{e}");
    let j = run_json(&dir);
    let why = analysis_staleness(&dir);
    println!(
        "after the resume: run.json steps {} t {}; stale: {why:?}",
        j["steps"], j["simulated_seconds"]
    );
    assert!(!analysis_is_current(&dir));
    assert!(why.unwrap().contains("steps"));
    let (terminal, md) = report(&d, &cases);
    println!("{}", row(&md));
    assert!(
        terminal.contains(&format!("analysing {}", dir.display())),
        "the stale analysis is done again:\n{terminal}"
    );
    let a = analysed(&dir);
    println!("analysed after the report {a}");
    assert_eq!(a["steps"], j["steps"]);
    assert_eq!(a["simulated_seconds"], j["simulated_seconds"]);
    assert_eq!(a["strobe_snapshots"], j["strobes"]);
    assert!(j["strobes"].as_u64().unwrap() > 3, "{j}");
    assert!(analysis_is_current(&dir), "{:?}", analysis_staleness(&dir));
    assert!(row(&md).contains("| 0.10 s |"), "{}", row(&md));
    // an analysis made while the run was still going is stale once it finished
    edit(&dir.join("analysis.json"), |a| {
        a["analysed"]["status"] = "running".into()
    });
    assert!(!analysis_is_current(&dir));
    let (terminal, _) = report(&d, &cases);
    assert!(
        terminal.contains(&format!("analysing {}", dir.display())),
        "{terminal}"
    );
    assert_eq!(analysed(&dir)["status"], "finished");
    // one without "analysed" (an analysis.json of before) is stale
    edit(&dir.join("analysis.json"), |a| {
        a.as_object_mut().unwrap().remove("analysed");
    });
    println!("without analysed: {:?}", analysis_staleness(&dir));
    assert!(!analysis_is_current(&dir));
}

/// A run the health check stopped while it shook is judged with its figures up to the stop and
/// counted as stopped (issue 41: leaving it out keeps the calmer runs only); one that failed
/// while settling never shook and is left out. Mutation-checked: `stopped_by_health_check`
/// returning None leaves the stopped run out and this fails.
#[test]
fn a_run_the_health_check_stopped_is_judged_up_to_its_stop_and_marked() {
    let d = scratch("stopped");
    let cases = cases_with(&d, &[2, 3]);
    let (seed2, seed3) = (format!("{CASE}.seed2"), format!("{CASE}.seed3"));
    edit(&cases.join(&seed2).join("run.json"), |j| {
        j["status"] = "failed".into();
        j["reason"] = "health check failed at t = 0.050000 s (step 19541): particle 3 overlaps \
                       wall 0 by 12.7 % of its diameter (limit 10 %)\nno checkpoint was written"
            .into();
    });
    edit(&cases.join(&seed3).join("run.json"), |j| {
        j["status"] = "failed".into();
        j["reason"] = "health check failed while settling, t = 0.01 s: particle 3 overlaps".into();
    });
    let (terminal, md) = report(&d, &cases);
    let r = row(&md);
    println!("{r}");
    assert_eq!(seeds(&r), "2 (1 stopped), 0", "{r}");
    let line = md
        .lines()
        .find(|l| l.starts_with(&format!("- `{seed2}`, stopped: ")))
        .unwrap_or_else(|| panic!("{seed2} not listed as stopped:\n{md}"));
    println!("{line}");
    assert!(
        line.contains("health check failed at t = 0.050000 s") && !line.contains("no checkpoint")
    );
    assert!(left_out(&md, &seed2).is_none(), "judged, not left out");
    assert_left_out(
        &terminal,
        &md,
        &seed3,
        &["did not finish", "while settling"],
    );
}

/// A case is judged from one analysis version: a kept record of an older analysis (no
/// `analysis_version`: version 1) beside runs of today's is left out by name, with both
/// versions, and its figures are not averaged in. Mutation-checked: the version filter
/// taken out judges it and this fails.
#[test]
fn a_record_of_an_older_analysis_is_not_judged_beside_todays() {
    let d = scratch("version-of-analysis");
    let cases = cases_with(&d, &[2]);
    report(&d, &cases);
    let seed2 = format!("{CASE}.seed2");
    kept_only(&d, &cases, &seed2, |j| {
        let figures = j["figures"].as_object_mut().unwrap();
        assert!(figures.remove("analysis_version").is_some(), "kept: {j}");
    });
    let (terminal, md) = report(&d, &cases);
    let r = row(&md);
    println!("{r}");
    assert_eq!(seeds(&r), "1, 0", "{r}");
    assert_left_out(
        &terminal,
        &md,
        &seed2,
        &["analysis version 1", "of version 3"],
    );
}

/// `report CASES --seeds N --emit-jobs DIR` writes a job for each run the cases lack: a
/// finished or a failed run is kept (a failed run is a result, never replaced), one stopped
/// with its checkpoint is resumed, a missing one is started at the seed's duration with a
/// scenario of its seed; the Slurm array spans the jobs.
#[test]
fn report_emits_the_runs_the_cases_lack_as_jobs_keeping_failed_runs() {
    let d = scratch("emit");
    let cases = d.join("cases");
    let mk = |name: &str, status: &str, checkpoint: bool| {
        let run = cases.join(name);
        std::fs::create_dir_all(&run).unwrap();
        std::fs::write(
            run.join("run.json"),
            format!("{{\"status\": \"{status}\"}}"),
        )
        .unwrap();
        if checkpoint {
            std::fs::write(run.join("checkpoint.bin"), b"x").unwrap();
        }
    };
    mk("mixture-a", "finished", false);
    mk("mixture-a-vacuum", "failed", false);
    mk("mixture-a.seed2", "running", true);
    mk("table2-600-7.0hz-g2.0.seed2", "running", false);
    let jobs = d.join("jobs");
    let emit = |seeds: &str| {
        let (c, j) = (cases.to_str().unwrap(), jobs.to_str().unwrap());
        vibrobed(&["report", c, "--seeds", seeds, "--emit-jobs", j])
    };
    let (code, said, err) = emit("2");
    println!("{}", said.trim());
    assert_eq!(code, 0, "{err}");
    assert!(
        said.contains("52 runs wanted") && said.contains("1 finished and 1 failed kept"),
        "{said}"
    );
    assert!(said.contains("1 to resume and 49 to start"), "{said}");
    let text = std::fs::read_to_string(jobs.join("jobs.txt")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 50);
    let out_of = |l: &str| {
        l.rsplit(' ')
            .next()
            .unwrap()
            .rsplit('/')
            .next()
            .unwrap()
            .to_string()
    };
    let outs: Vec<String> = lines
        .iter()
        .filter(|l| l.contains(" run "))
        .map(|l| out_of(l))
        .collect();
    for kept in ["mixture-a", "mixture-a-vacuum"] {
        assert!(
            !lines.iter().any(|l| l.ends_with(&format!("/{kept}"))),
            "{kept} is kept, not run again"
        );
    }
    let resume: Vec<&&str> = lines.iter().filter(|l| l.contains(" resume ")).collect();
    assert_eq!(resume.len(), 1);
    assert!(resume[0].contains("/mixture-a.seed2 "), "{}", resume[0]);
    // a torn run without a checkpoint starts again; its twin's seed 2 too
    for name in [
        "table2-600-7.0hz-g2.0.seed2",
        "table2-600-7.0hz-g2.0-vacuum.seed2",
    ] {
        assert!(outs.contains(&name.to_string()), "no job for {name}");
    }
    let t600 = lines
        .iter()
        .find(|l| l.ends_with("/table2-600-7.0hz-g2.0.seed2"))
        .unwrap();
    assert!(t600.contains("--duration 5 "), "the seed's 5 s: {t600}");
    let point =
        std::fs::read_to_string(jobs.join("points/table2-600-7.0hz-g2.0-vacuum.seed2.toml"))
            .unwrap();
    assert!(point.lines().any(|l| l.trim() == "seed = 2"), "{point}");
    let slurm = std::fs::read_to_string(jobs.join("report.slurm")).unwrap();
    assert!(slurm.contains("#SBATCH --array=0-49"), "{slurm}");
    let (code, _, err) = emit("0");
    assert_eq!(code, 1);
    assert!(err.contains("--seeds = 0"), "{err}");
}
