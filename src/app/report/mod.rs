//! `vibrobed report CASES_DIR`: `docs/results.md` from real runs of the paper's cases, judged
//! phenomenon by phenomenon. Each case's runs are `<case>` (its scenario's seed) and
//! `<case>.seedK` beside it, with and without air (`<case>-vacuum…`); every run is analysed
//! (docs/analysis.md) and each phenomenon the seed states for the case is judged by one figure
//! of the analysis over the seeds: mean ± standard error and a verdict from its 95 % interval
//! against the stated threshold (judge.rs). Pictures of the first seed follow per case.
//!
//! Each run's figures are kept beside the report (`<pictures>/runs/<run>.json`: its run.json and
//! the part of its analysis the claims read), so a later report takes the earlier runs from
//! there and new seeds from the cases folder; a run folder there replaces its record.

use crate::io::analyze;
use crate::io::export::run_model;
use crate::say;
use anyhow::{Context, Result};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;

mod between;
mod case;
mod faults;
pub mod jobs;
pub mod judge;
mod measure;
mod pictures;
mod runs;
mod seed;
mod table;
mod tests_of_chance;
mod text;

use between::between;
use case::{case_runs, judge_claims, run_figure};
use faults::{stopped_by_health_check, Want};
use judge::{
    miss, number, paired_change, seeds_to_decide, sign_test, signed, verdict, Stats, Verdict,
};
pub use measure::Measure;
use runs::{case_scenario, judged_runs, run_names, unfinished_folders, Analysed, LeftOut};
pub use seed::{claims, seed_duration, seed_finding, seed_times, study, study_link, Claim, CASES};
use table::{case_rows, md_cell, section};
use text::{HEADER, THRESHOLDS};

/// The analysis of one case's run folder (docs/analysis.md), as `vibrobed analyze` writes
/// it into the folder: for a report judged per phenomenon.
pub fn analyse_case(dir: &Path) -> Result<Value> {
    analyze::analyze(dir).with_context(|| format!("analysing the case in {}", dir.display()))
}

/// The report's arguments checked before any work, and before anything is created: the cases
/// folder exists, `out` names a file (not a folder) with an extension, so that its pictures
/// folder (`out` without it) is another path, and that path is not a file.
fn check_arguments(cases: &Path, out: &Path) -> Result<()> {
    if cases.is_file() {
        anyhow::bail!(
            "{} is a file, not a folder: give the folder of the cases' run folders (`vibrobed \
             report CASES_DIR`)",
            cases.display()
        );
    }
    if !cases.is_dir() {
        anyhow::bail!(
            "{}: no such folder (give the folder of the cases' run folders, `vibrobed report \
             CASES_DIR`)",
            cases.display()
        );
    }
    if out.is_dir() {
        anyhow::bail!(
            "--out {} is a folder: give the Markdown file to write, e.g. --out {}",
            out.display(),
            out.join("results.md").display()
        );
    }
    if out.file_name().is_none() || out.extension().is_none() {
        anyhow::bail!(
            "--out {}: give a Markdown file with an extension (e.g. results.md): its pictures go \
             beside it, in the folder of its name without the extension",
            out.display()
        );
    }
    let pictures = out.with_extension("");
    if pictures.exists() && !pictures.is_dir() {
        anyhow::bail!(
            "{} is a file: the report of --out {} puts its pictures in a folder there",
            pictures.display(),
            out.display()
        );
    }
    Ok(())
}

/// Writes `out` (Markdown) and its pictures beside it in `<out stem>/`; returns the cases.
pub fn report(cases: &Path, out: &Path) -> Result<usize> {
    check_arguments(cases, out)?;
    let pictures = out.with_extension("");
    std::fs::create_dir_all(&pictures)
        .with_context(|| format!("cannot create {}", pictures.display()))?;
    let rel = pictures.file_name().unwrap().to_string_lossy().to_string();
    let kept = pictures.join("runs");
    let all = run_names(cases, &kept);
    let candidates: Vec<String> = all
        .iter()
        .filter(|n| !n.ends_with("-vacuum") && !n.contains(".seed"))
        .cloned()
        .collect();
    let mut md = String::from(HEADER);
    md.push_str("| case | seeds (air, vacuum) | simulated | phenomenon | seed says | figure | seed's side | with air | verdict | in vacuum | verdict in vacuum | air − vacuum |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut sections = String::new();
    let mut tally = [0usize; 4];
    // every run left out, by name, with why; and every run name a case took up
    let mut left: Vec<LeftOut> = Vec::new();
    let mut seen: Vec<String> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    // the runs the health check stopped (judged up to the stop), and why
    let mut stopped: Vec<(String, String)> = Vec::new();
    // what would decide each undecided verdict
    let mut to_decide: Vec<String> = Vec::new();
    // each case's gas speed above the bed with air, m/s, seed by seed (for [`between`])
    let mut gas_by_case: Vec<(String, Vec<(u64, f64)>)> = Vec::new();
    for name in &candidates {
        let Some(scenario) = case_scenario(cases, &kept, name) else {
            seen.push(name.clone());
            left.push(LeftOut {
                run: name.clone(),
                why: "no scenario in its run.json or its kept record to judge the case's runs by"
                    .into(),
            });
            continue;
        };
        let want = |vacuum| Want {
            case: name,
            scenario: &scenario,
            vacuum,
        };
        let (air, vac) = case_runs(cases, &kept, &all, name, want, &mut left, &mut seen)?;
        if air.is_empty() {
            continue;
        }
        names.push(name.clone());
        for r in air.iter().chain(&vac) {
            if let Some(why) = stopped_by_health_check(&r.run) {
                stopped.push((r.name.clone(), why));
            }
        }
        let gas_speed: Vec<(u64, f64)> = air
            .iter()
            .filter_map(|r| {
                let v = Measure::AirAbove.value(&r.analysis, r.a_omega)? * r.a_omega;
                Some((r.run["scenario"]["seed"].as_u64()?, v))
            })
            .filter(|(_, v)| v.is_finite())
            .collect();
        gas_by_case.push((name.clone(), gas_speed));
        let judged = judge_claims(name, &air, &vac);
        case_rows(
            &mut md,
            name,
            &judged,
            (&air, &vac),
            &mut tally,
            &mut to_decide,
        );
        sections.push_str(&section(name, &air, &vac, &judged, &pictures, &rel)?);
    }
    // the claims that set one case beside another
    let between_md = between(&gas_by_case, &mut tally);
    md.push_str(&between_md);
    notes(
        &mut md,
        cases,
        &all,
        &names,
        tally,
        &stopped,
        &to_decide,
        (left, &seen),
    );
    md.push_str(THRESHOLDS);
    md.push_str(&sections);
    std::fs::write(out, md)?;
    Ok(names.len())
}

/// The notes under the table: the tally of verdicts, the paper's cases not run, the runs the
/// health check stopped, what would decide each undecided verdict, and every run left out
/// with why (those the cases left out, `left`, and those no case took up: not in `seen`, or in
/// folders that hold no finished run).
#[allow(clippy::too_many_arguments)]
fn notes(
    md: &mut String,
    cases: &Path,
    all: &[String],
    names: &[String],
    tally: [usize; 4],
    stopped: &[(String, String)],
    to_decide: &[String],
    (mut left, seen): (Vec<LeftOut>, &[String]),
) {
    let [agrees, undecided, differs, unmeasured] = tally;
    let _ = writeln!(
        md,
        "\nOver the {} cases: {agrees} phenomena agree, {undecided} undecided, {differs} differ, {unmeasured} not measured.",
        names.len()
    );
    let missing: Vec<String> = CASES
        .iter()
        .filter(|c| !names.iter().any(|n| n == *c))
        .map(|c| format!("`{c}`"))
        .collect();
    if !missing.is_empty() {
        let _ = writeln!(
            md,
            "\nThe paper's cases with no run in this report: {}.",
            missing.join(", ")
        );
    }
    if !stopped.is_empty() {
        let _ = writeln!(
            md,
            "\nRuns the health check stopped, judged with their figures up to the stop (leaving them out would keep only the calmer runs, and break their pairs):\n"
        );
        for (run, why) in stopped {
            let _ = writeln!(md, "- `{run}`, stopped: {}.", md_cell(why));
        }
    }
    if !to_decide.is_empty() {
        let _ = writeln!(
            md,
            "\nWhat would decide the undecided verdicts: the seeds (with air) at which the 95 % interval would clear the threshold if the mean and the seeds' spread stayed as they are (an estimate to plan runs by, not a promise; each case is to be run to a decision or to 10 seeds):\n"
        );
        for t in to_decide {
            let _ = writeln!(md, "- {t}.");
        }
    }
    // the runs no case took up (a seed or a vacuum run without its case), and the folders that
    // hold no finished run, beside those the cases left out
    for run in all.iter().filter(|n| !seen.contains(n)) {
        let base = run.split(".seed").next().unwrap_or(run);
        let case = base.strip_suffix("-vacuum").unwrap_or(base);
        left.push(LeftOut {
            run: run.clone(),
            why: format!("no case `{case}` (its run with air) in this report to judge it with"),
        });
    }
    for u in unfinished_folders(cases) {
        if !left.iter().any(|l| l.run == u.run) {
            left.push(u);
        }
    }
    left.sort_by(|a, b| a.run.cmp(&b.run));
    if !left.is_empty() {
        let _ = writeln!(
            md,
            "\nRuns left out of this report, none of them judged (each run by its folder's name, and why):\n"
        );
        for l in &left {
            let _ = writeln!(md, "- `{}`: {}.", l.run, md_cell(&l.why));
            say!("left out {}: {}", l.run, l.why);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_figure_fits_one_table_cell() {
        for case in CASES {
            for c in claims(case) {
                let row = format!("| {} |", md_cell(c.measure.figure()));
                let bars = row.matches('|').count() - row.matches("\\|").count();
                assert_eq!(bars, 2, "{case}: {row}");
            }
        }
    }
}
