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

use crate::io::analysis;
use crate::io::export::run_model;
use crate::say;
use anyhow::{Context, Result};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;

pub mod judge;
mod pictures;
mod runs;
mod seed;

use judge::{miss, number, paired_change, signed, verdict, Stats, Verdict};
use runs::{case_scenario, judged_runs, run_names, unfinished_folders, Analysed, LeftOut, Want};
pub use seed::{claims, seed_duration, seed_finding, seed_times, Claim, Measure, CASES};

/// The analysis of one case's run folder (docs/analysis.md), as `vibrobed analyze` writes
/// it into the folder: for a report judged per phenomenon.
pub fn analyse_case(dir: &Path) -> Result<Value> {
    analysis::analyze(dir).with_context(|| format!("analysing the case in {}", dir.display()))
}

/// The statistics of a claim's figure over analysed runs (None: no run gave it), and the
/// runs that did not give it (null or absent in their analysis, or not finite), by name.
fn stats_of(c: &Claim, runs: &[Analysed]) -> (Option<Stats>, Vec<String>) {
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
    (Stats::of(&v), missing)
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
fn why_not(j: &Judged) -> Option<String> {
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
            "**{}** differs: {} {} with air ({ci}), the seed's side {}; it misses by {}",
            j.claim.phenomenon,
            j.claim.measure.figure(),
            signed(s.mean, d),
            j.claim.side,
            number(m, d)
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

const HEADER: &str = "# The paper's cases, phenomenon by phenomenon

Made by `vibrobed report` from real runs: each case (`vibrobed run scenarios/<case>.toml
--backend cpu --duration T`, T the seed's duration) and its `-vacuum` twin, with the scenario's
seed and, for the others, a copy of the scenario with `seed = K` (folders `<case>.seedK`), each
run analysed by
`vibrobed analyze` (docs/analysis.md). For each phenomenon the seed states for a case, one
figure of the analysis judges it: the table gives its mean ± standard error over the seeds (the
count in brackets) with air and in vacuum, and the verdict with air — **agrees** only where
the 95 % interval of the mean (Student's t over the seeds) lies wholly on the seed's side of
the threshold, **undecided** where it straddles it (one seed gives no interval), **differs**
where it lies wholly on the other side. *air − vacuum* is the mean of the paired
differences, seed by seed (a seed fills the same bed with and without air, so each pair differs
by the air alone), with its standard error and the number of pairs; the air changes a figure
where the 95 % interval of that mean (Student's t over the pairs) excludes 0. A seed run one
way only is in the means but not in the pairs. Each
run's figures are kept in `results/runs/<run>.json` (its run.json and the figures the verdicts
read) and the first seed's pictures in `results/`, so a report made later takes these runs
from there beside its new seeds.

";

const THRESHOLDS: &str = "
## The thresholds and why

- **Δ̄ (layering), ±0.05.** Δ = (z̄_heavy − z̄_light)/H_bed over the second half of the run. The
  settled start of Mixture A is even to |Δ(0)| < 0.005 over seeds 1–16 (tests/fill.rs; the
  beds of two sizes start further off, each case's section gives its Δ(0)), so 0.05 is ten
  times that offset and about a tenth of full separation (Δ ≈ 0.5): a bed within ±0.05 shows
  no clear-cut layers; one above +0.05 has the heavy species on top.
- **Local concentrates, 0.05 above the baseline.** Danckwerts' intensity over 3 d cells beside
  the same positions relabelled at random (the finite-size value of a perfect mixture, about
  1/n for n particles a cell): an excess of 0.05 is 5 % of the way from a random mixture to
  pure cells. A run's excess is its mean over the strobe snapshots, whose excess scatters by
  0.01–0.04 (s.d.; 0.006–0.07 at the extremes) from snapshot to snapshot in the first runs of
  this report, so a run's figure is good to about 0.005; their mixed beds (|Δ̄| ≤ 0.05) show
  excesses of −0.005 to +0.045 (Mixture A with air, +0.062, aside), so the threshold lies just
  above what a bed without clear concentrates gives here.
- **Convection, 0.5 rolls.** The drift field's rolls are counted only where the columns'
  mean vertical drift lies beyond two standard errors (noise makes no roll); a mean over
  the seeds above half a roll means most seeds show one.
- **Heaping or tilting, 2°.** The larger of the mean heap angle and the mean |tilt| of the
  surface at the strobe phase, snapshot by snapshot. One particle's height over the 50 d
  width is 1.1°, but in the first runs of this report the surface's tilt scatters from
  snapshot to snapshot by 0.3–0.5° (s.d.) for Mixture C of 200 and 1° for Mixture C of 600 at
  45 Hz, and by 1–7° at 6.3–30 Hz, where the surface at the strobe phase is rough or the bed
  rocks: there a mean |tilt| above 2° says the surface is seldom level at that phase, not that
  it holds a slope. The stable tilt below is free of that scatter.
- **A stable tilt, 2°.** The tilt of the time-mean surface: a tilt that flips, and the
  snapshots' scatter, average away, and only a slope the bed keeps counts.
- **Layer separation, a void layer in 10 % of the snapshots.** A void layer is a run of
  bins under a quarter of the median packing fraction between dense bins (docs/analysis.md).
- **Air near the surface, 1 % of Aω.** The mean gas speed in the cells above the bed, over
  the base's peak speed Aω; the gas is at rest in a still container.
- **Top and bottom, 0.1.** The heavy number fraction of the top and of the bottom quarter
  of the particles each exceed the middle half's by 0.1 (three binomial spreads of a
  quarter's fraction for 600 particles is 0.11).
- **Chamber separation, 0.2.** The species' final shares of one chamber differ by more
  than 0.2 (the separation the seed shows by 4 s leaves most of one species in the other
  chamber).

Where a case is not reproduced, what we can say of the cause: the seed's container
dimensions were in a lost figure (25 mm × 50 mm assumed, SPEC §6) and its gas grid is only
sketched (4-diameter cells assumed here); how far the air lifts the heavy species depends on the
drag between air and bed, and so on the bed's depth, its permeability and the cell, which we
could not match to the seed's. Whether a 3D slab or another gas cell changes the outcome we
have not measured.
";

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
        let air = judged_runs(cases, &kept, &all, name, &want(false), &mut left, &mut seen)?;
        let vac = judged_runs(
            cases,
            &kept,
            &all,
            &format!("{name}-vacuum"),
            &want(true),
            &mut left,
            &mut seen,
        )?;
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
        let sim = air[0].run["simulated_seconds"].as_f64().unwrap_or(f64::NAN);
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
                    .then(|| paired_change(&seeded(&c, &air), &seeded(&c, &vac)))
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
        for (k, j) in judged.iter().enumerate() {
            tally[j.verdict as usize] += 1;
            let d = j.claim.measure.digits();
            let (case, seeds, simulated) = if k == 0 {
                (
                    format!("[{name}](#{name})"),
                    format!("{}, {}", air.len(), vac.len()),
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
    let notes: Vec<String> = judged.iter().filter_map(why_not).collect();
    if notes.is_empty() && !judged.is_empty() {
        let _ = writeln!(s, "Every phenomenon the seed states here agrees.\n");
    }
    for n in notes {
        let _ = writeln!(s, "- {n}.");
    }
    for j in judged {
        if !j.unmeasured.is_empty() {
            let runs: Vec<String> = j.unmeasured.iter().map(|n| format!("`{n}`")).collect();
            let _ = writeln!(
                s,
                "- {} is not measured in {} (null or absent in the analysis): left out of its statistics.",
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
