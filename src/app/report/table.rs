//! The report's table and sections: a case's rows, its section, the cells.

use super::case::Judged;
use super::*;

/// Text for a Markdown table cell: a `|` in it would end the cell, so it is escaped.
pub(super) fn md_cell(text: &str) -> String {
    text.replace('|', "\\|")
}

pub(super) fn cell(s: &Option<Stats>, digits: usize) -> String {
    s.as_ref().map_or("—".into(), |s| s.cell(digits))
}

/// "air − vacuum" for the table: the difference, its s.e., and whether the air changes it.
pub(super) fn change_cell(j: &Judged) -> String {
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
pub(super) fn why_not(case: &str, j: &Judged) -> Option<String> {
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

/// The table's rows of case `name`, a claim a row (the case's name, seeds and length in its
/// first); each verdict counted in `tally`, and what would decide each undecided one.
pub(super) fn case_rows(
    md: &mut String,
    name: &str,
    judged: &[Judged],
    (air, vac): (&[Analysed], &[Analysed]),
    tally: &mut [usize; 4],
    to_decide: &mut Vec<String>,
) {
    // the case's length: its longest run (a run the health check stopped is shorter)
    let sim = air
        .iter()
        .chain(vac)
        .filter_map(|r| r.run["simulated_seconds"].as_f64())
        .fold(f64::NAN, f64::max);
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
                format!("{}{}, {}{}", air.len(), halted(air), vac.len(), halted(vac)),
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
}

/// One case's section: what the seed says, how each phenomenon that does not agree misses,
/// the settled start over the seeds, the wall time, the pictures of the first seed.
pub(super) fn section(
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
