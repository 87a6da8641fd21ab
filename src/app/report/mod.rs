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
pub mod jobs;
pub mod judge;
mod measure;
mod pictures;
mod runs;
mod seed;
mod text;

use between::between;
use judge::{
    miss, number, paired_change, seeds_to_decide, sign_test, signed, verdict, Stats, Verdict,
};
pub use measure::Measure;
use runs::{
    case_scenario, judged_runs, run_names, stopped_by_health_check, unfinished_folders, Analysed,
    LeftOut, Want,
};
pub use seed::{claims, seed_duration, seed_finding, seed_times, study, study_link, Claim, CASES};
use text::{HEADER, THRESHOLDS};

/// The analysis of one case's run folder (docs/analysis.md), as `vibrobed analyze` writes
/// it into the folder: for a report judged per phenomenon.
pub fn analyse_case(dir: &Path) -> Result<Value> {
    analyze::analyze(dir).with_context(|| format!("analysing the case in {}", dir.display()))
}

/// The statistics of a claim's figure over analysed runs (None: no run gave it), and the
/// runs that did not give it (null or absent in their analysis, or not finite), by name.
fn stats_of(c: &Claim, runs: &[Analysed]) -> (Option<Stats>, Vec<String>) {
    let of = if c.measure.is_count() {
        Stats::of_presence
    } else {
        Stats::of
    };
    let v: Vec<Option<f64>> = runs
        .iter()
        .map(|r| {
            c.measure
                .value(&r.analysis, r.a_omega)
                .filter(|x| x.is_finite())
        })
        .collect();
    let missing = runs
        .iter()
        .zip(&v)
        .filter(|(_, x)| x.is_none())
        .map(|(r, _)| r.name.clone())
        .collect();
    (of(&v), missing)
}

/// A claim's figure run by run, with the run's seed (the runs whose figure is measured).
fn seeded(c: &Claim, runs: &[Analysed]) -> Vec<(u64, f64)> {
    runs.iter()
        .filter_map(|r| {
            let seed = r.run["scenario"]["seed"].as_u64()?;
            let x = c.measure.value(&r.analysis, r.a_omega)?;
            x.is_finite().then_some((seed, x))
        })
        .collect()
}

/// The statistics of a figure of run.json over runs.
fn run_figure(runs: &[Analysed], f: impl Fn(&Value) -> Option<f64>) -> Option<Stats> {
    Stats::of(&runs.iter().map(|r| f(&r.run)).collect::<Vec<_>>())
}

/// One phenomenon of one case, judged.
struct Judged {
    claim: Claim,
    air: Option<Stats>,
    vacuum: Option<Stats>,
    verdict: Verdict,
    vacuum_verdict: Option<Verdict>,
    /// air − vacuum seed by seed ([`paired_change`]).
    change: Option<(Stats, Option<bool>)>,
    /// The runs judged whose figure is not measured (left out of its statistics), by name.
    unmeasured: Vec<String>,
}

/// Text for a Markdown table cell: a `|` in it would end the cell, so it is escaped.
fn md_cell(text: &str) -> String {
    text.replace('|', "\\|")
}

fn cell(s: &Option<Stats>, digits: usize) -> String {
    s.as_ref().map_or("—".into(), |s| s.cell(digits))
}

/// "air − vacuum" for the table: the difference, its s.e., and whether the air changes it.
fn change_cell(j: &Judged) -> String {
    let Some((s, changes)) = &j.change else {
        return "—".into();
    };
    let d = j.claim.measure.digits();
    let n = s.values.len();
    let pairs = if n == 1 { "1 pair" } else { "pairs" };
    if j.claim.measure.is_count() && n >= 2 {
        let plus = s.values.iter().filter(|&&x| x > 0.0).count();
        let minus = s.values.iter().filter(|&&x| x < 0.0).count();
        return format!(
            "{} ({n} pairs; {plus} up, {minus} down): {}",
            signed(s.mean, d),
            if *changes == Some(true) {
                format!("changes, sign test p = {:.3}", sign_test(plus, minus))
            } else {
                format!("sign test p = {:.3}", sign_test(plus, minus))
            }
        );
    }
    match changes {
        Some(true) => format!(
            "{} ± {} ({n} {pairs}): changes",
            signed(s.mean, d),
            number(s.se, d)
        ),
        Some(false) => format!(
            "{} ± {} ({n} {pairs}): 95 % interval holds 0",
            signed(s.mean, d),
            number(s.se, d)
        ),
        None => format!("{} ({pairs})", signed(s.mean, d)),
    }
}

/// The sentence of a phenomenon that does not agree: which side the figure is on, by how much.
fn why_not(case: &str, j: &Judged) -> Option<String> {
    let s = j.air.as_ref()?;
    let d = j.claim.measure.digits();
    let m = miss(s.mean, j.claim.side);
    let (lo, hi) = s.interval();
    let ci = if s.values.len() < 2 {
        "one seed, no interval".to_string()
    } else if lo.is_finite() && hi.is_finite() {
        format!("95 % interval {} to {}", signed(lo, d), signed(hi, d))
    } else {
        "no interval: the seeds' spread is undefined".to_string()
    };
    match j.verdict {
        Verdict::Agrees | Verdict::NotMeasured => None,
        Verdict::Differs => Some(format!(
            "**{}** differs: {} {} with air ({ci}), the seed's side {}; it misses by {}; {}",
            j.claim.phenomenon,
            j.claim.measure.figure(),
            signed(s.mean, d),
            j.claim.side,
            number(m, d),
            study(case, j.claim.phenomenon).map_or("no study of it yet".to_string(), |name| {
                format!("its study: {}", study_link(name))
            })
        )),
        Verdict::Undecided => Some(format!(
            "**{}** undecided: {} {} with air ({ci}) straddles {}",
            j.claim.phenomenon,
            j.claim.measure.figure(),
            signed(s.mean, d),
            j.claim.side
        )),
    }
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
        let mut air = judged_runs(cases, &kept, &all, name, &want(false), &mut left, &mut seen)?;
        let mut vac = judged_runs(
            cases,
            &kept,
            &all,
            &format!("{name}-vacuum"),
            &want(true),
            &mut left,
            &mut seen,
        )?;
        // one analysis version a case: that of its newest run with air
        let version = |r: &Analysed| r.analysis["analysis_version"].as_u64().unwrap_or(1);
        if let Some(v) = air.iter().map(version).max() {
            for side in [&mut air, &mut vac] {
                side.retain(|r| {
                    let of = version(r);
                    if of != v {
                        left.push(LeftOut {
                            run: r.name.clone(),
                            why: format!(
                                "its figures are of analysis version {of}, the case's runs with air of version {v} (figures of two definitions are not set side by side): run the case again, or analyse its folders, with this vibrobed"
                            ),
                        });
                    }
                    of == v
                });
            }
        }
        if air.is_empty() {
            // no run with air to judge: the case is not in the table; its runs are listed
            for r in &vac {
                left.push(LeftOut {
                    run: r.name.clone(),
                    why: format!("no run of `{name}` with air is judged to set it beside"),
                });
            }
            continue;
        }
        names.push(name.clone());
        // the case's length: its longest run (a run the health check stopped is shorter)
        let sim = air
            .iter()
            .chain(&vac)
            .filter_map(|r| r.run["simulated_seconds"].as_f64())
            .fold(f64::NAN, f64::max);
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
        let judged: Vec<Judged> = claims(name)
            .into_iter()
            .map(|c| {
                let (a, mut unmeasured) = stats_of(&c, &air);
                let in_vacuum = !c.air_only && !vac.is_empty();
                let v = if in_vacuum {
                    let (v, missing) = stats_of(&c, &vac);
                    unmeasured.extend(missing);
                    v
                } else {
                    None
                };
                let change = in_vacuum
                    .then(|| {
                        paired_change(&seeded(&c, &air), &seeded(&c, &vac), c.measure.is_count())
                    })
                    .flatten();
                Judged {
                    verdict: verdict(a.as_ref(), c.side),
                    vacuum_verdict: in_vacuum.then(|| verdict(v.as_ref(), c.side)),
                    change,
                    claim: c,
                    air: a,
                    vacuum: v,
                    unmeasured,
                }
            })
            .collect();
        let halted = |runs: &[Analysed]| match runs
            .iter()
            .filter(|r| stopped_by_health_check(&r.run).is_some())
            .count()
        {
            0 => String::new(),
            k => format!(" ({k} stopped)"),
        };
        for (k, j) in judged.iter().enumerate() {
            tally[j.verdict as usize] += 1;
            if let (Verdict::Undecided, Some(a)) = (j.verdict, &j.air) {
                let n = a.values.len();
                to_decide.push(match seeds_to_decide(a, j.claim.side) {
                    Some(m) if m <= 10 => format!(
                        "{name}, {}: {m} seeds at today's mean and spread (has {n})",
                        j.claim.phenomenon
                    ),
                    _ => format!(
                        "{name}, {}: more than 10 seeds at today's mean and spread (has {n}): the mean lies near the threshold",
                        j.claim.phenomenon
                    ),
                });
            }
            let d = j.claim.measure.digits();
            let (case, seeds, simulated) = if k == 0 {
                (
                    format!("[{name}](#{name})"),
                    format!(
                        "{}{}, {}{}",
                        air.len(),
                        halted(&air),
                        vac.len(),
                        halted(&vac)
                    ),
                    format!("{} s", number(sim, 2)),
                )
            } else {
                Default::default()
            };
            let _ = writeln!(
                md,
                "| {case} | {seeds} | {simulated} | {} | {} | {} | {} | {} | **{}** | {} | {} | {} |",
                j.claim.phenomenon,
                j.claim.seed_says,
                md_cell(j.claim.measure.figure()),
                j.claim.side,
                cell(&j.air, d),
                j.verdict,
                cell(&j.vacuum, d),
                j.vacuum_verdict.map_or("—".into(), |v| v.to_string()),
                change_cell(j),
            );
        }
        sections.push_str(&section(name, &air, &vac, &judged, &pictures, &rel)?);
    }
    // the claims that set one case beside another
    let between_md = between(&gas_by_case, &mut tally);
    md.push_str(&between_md);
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
        for (run, why) in &stopped {
            let _ = writeln!(md, "- `{run}`, stopped: {}.", md_cell(why));
        }
    }
    if !to_decide.is_empty() {
        let _ = writeln!(
            md,
            "\nWhat would decide the undecided verdicts: the seeds (with air) at which the 95 % interval would clear the threshold if the mean and the seeds' spread stayed as they are (an estimate to plan runs by, not a promise; each case is to be run to a decision or to 10 seeds):\n"
        );
        for t in &to_decide {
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
    md.push_str(THRESHOLDS);
    md.push_str(&sections);
    std::fs::write(out, md)?;
    Ok(names.len())
}

/// One case's section: what the seed says, how each phenomenon that does not agree misses,
/// the settled start over the seeds, the wall time, the pictures of the first seed.
fn section(
    name: &str,
    air: &[Analysed],
    vac: &[Analysed],
    judged: &[Judged],
    pictures: &Path,
    rel: &str,
) -> Result<String> {
    let first = &air[0];
    let sim = first.run["simulated_seconds"].as_f64().unwrap_or(f64::NAN);
    let description = first.run["scenario"]["description"].as_str().unwrap_or("");
    let mut s = String::new();
    let _ = writeln!(s, "\n## {name}\n\n{description}\n");
    let _ = writeln!(s, "Seed: {}.\n", seed_finding(name));
    let notes: Vec<String> = judged.iter().filter_map(|j| why_not(name, j)).collect();
    if notes.is_empty() && !judged.is_empty() {
        let _ = writeln!(s, "Every phenomenon the seed states here agrees.\n");
    }
    for n in notes {
        let _ = writeln!(s, "- {n}.");
    }
    for j in judged {
        if !j.unmeasured.is_empty() {
            let runs: Vec<String> = j.unmeasured.iter().map(|n| format!("`{n}`")).collect();
            let v = first.analysis["analysis_version"].as_u64().unwrap_or(1);
            let why = if v < analyze::ANALYSIS_VERSION {
                format!(
                    "the case's runs are of analysis version {v}, made before this figure: run the case again to measure it"
                )
            } else {
                "null or absent in the analysis".to_string()
            };
            let _ = writeln!(
                s,
                "- {} is not measured in {} ({why}): left out of its statistics.",
                j.claim.measure.figure(),
                runs.join(", ")
            );
        }
    }
    let d0 = |runs: &[Analysed]| {
        cell(
            &run_figure(runs, |j| j["settled"]["segregation_index"].as_f64()),
            4,
        )
    };
    let wall = |runs: &[Analysed]| {
        run_figure(runs, |j| j["wall_seconds"].as_f64()).map_or("—".into(), |w| number(w.mean, 0))
    };
    let _ = writeln!(
        s,
        "\nSettled start Δ(0): {} with air, {} in vacuum. Simulated {} s after settling; mean wall time a run {} s with air, {} s in vacuum ({}).\n",
        d0(air),
        d0(vac),
        number(sim, 2),
        wall(air),
        wall(vac),
        air[0].run["device"].as_str().unwrap_or("device not recorded")
    );
    if sim + 1e-6 < seed_duration(name) {
        let _ = writeln!(
            s,
            "This run is {} s, the seed's about {} s: slow processes (rolls, heaping, the chambers' separation) may not have developed.\n",
            number(sim, 2),
            seed_duration(name)
        );
    }
    if let Some(c) = &first.chambers {
        let _ = writeln!(
            s,
            "Particles per chamber at the end (first seed, with air): {c}.\n"
        );
    }
    // the pictures of the first seed: drawn from its records, or those an earlier report drew
    let kept_md = pictures.join("runs").join(format!("{name}.pictures.md"));
    match &first.dir {
        Some(dir) => {
            let md = pictures::draw(name, dir, &run_model(dir)?, sim, pictures, rel)?;
            std::fs::write(&kept_md, &md)
                .with_context(|| format!("cannot write {}", kept_md.display()))?;
            s.push_str(&md);
        }
        None => match std::fs::read_to_string(&kept_md) {
            Ok(md) => s.push_str(&md),
            Err(_) => s.push_str(
                "*No pictures: the first seed's records were not at hand for this report or an earlier one.*\n",
            ),
        },
    }
    Ok(s)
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
