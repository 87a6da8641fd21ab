//! `vibrobed report CASES_DIR`: `docs/results.md` from real runs of the paper's cases — for
//! each case, frames at the seed's instants, the time-averaged picture of the
//! second half, the series plot, and a table of the seed's finding against what the run shows
//! with air and in vacuum.

use crate::app::sweep::ENRICHMENT_TOLERANCE;
use crate::base::model::Model;
use crate::io::analysis;
use crate::io::export::plot_series;
use crate::io::export::{frame_scale, render_averages, run_model, scene, snapshot_files};
use crate::io::output::{SeriesTable, Snapshot};
use crate::measure::diagnostics::enrichment;
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::Path;

mod seed;

pub(crate) use seed::{expectation, seed_duration, Expect};
pub use seed::{seed_finding, seed_times};

/// The analysis of one case's run folder (docs/analysis.md), as `vibrobed analyze` writes
/// it into the folder: for a report judged per phenomenon.
pub fn analyse_case(dir: &Path) -> Result<serde_json::Value> {
    analysis::analyze(dir).with_context(|| format!("analysing the case in {}", dir.display()))
}

/// The heavy species' enrichment in the bed's thirds, averaged over (at most 40 of) the
/// snapshots of the second half.
fn thirds(dir: &Path, model: &Model) -> Result<[f64; 3]> {
    let files = snapshot_files(dir)?;
    let second = &files[files.len() / 2..];
    let stride = second.len().div_ceil(40).max(1);
    let mut e = [0.0; 3];
    let mut n = 0.0;
    for (p, _) in second.iter().step_by(stride) {
        let snap = Snapshot::read_for(p, model).map_err(anyhow::Error::msg)?;
        let x = enrichment(model, &snap.particles, snap.base_z);
        for k in 0..3 {
            e[k] += x[k];
        }
        n += 1.0;
    }
    Ok(if n > 0.0 { e.map(|v| v / n) } else { [1.0; 3] })
}

/// Whether a run shows what the seed found, and where it differs, why (what the runs say).
fn compare(
    case: &str,
    air: (f64, [f64; 3]),
    vacuum: Option<f64>,
    chambers: Option<f64>,
    sim: f64,
) -> (&'static str, String) {
    let (ma, e) = air;
    let tol = ENRICHMENT_TOLERANCE;
    let agrees = match expectation(case) {
        Expect::Mixed => ma.abs() <= 0.05,
        Expect::HeavyOnTop => ma > 0.05,
        Expect::Segregated => ma.abs() > 0.05,
        Expect::TopAndBottom => e[0] > 1.0 + tol / 2.0 && e[2] > 1.0 + tol / 2.0,
        // one species' share in the far chambers exceeds the other's by over 0.2
        Expect::Chambers => chambers.is_some_and(|s| s > 0.2),
    };
    let mut why = Vec::new();
    if let Some(mv) = vacuum {
        let d = ma - mv;
        if d.abs() > 0.03 {
            why.push(format!(
                "the air moves the heavy species {} (Δ̄ {d:+.3} against vacuum)",
                if d > 0.0 { "up" } else { "down" }
            ));
        } else {
            why.push(format!("the air changes Δ̄ by only {d:+.3}"));
        }
    }
    if let Some(sep) = chambers {
        why.push(format!(
            "the species' shares outside chamber 1 differ by {sep:.2}"
        ));
    }
    why.push(format!(
        "heavy-species enrichment bottom/middle/top {:.2}/{:.2}/{:.2}",
        e[0], e[1], e[2]
    ));
    let seed_t = seed_duration(case);
    if sim + 1e-6 < seed_t {
        why.push(format!(
            "this run is {sim:.1} s, the seed's about {seed_t} s"
        ));
    }
    if !agrees {
        let miss = match expectation(case) {
            Expect::Mixed if ma > 0.05 => {
                "not reproduced: the bed layers with the heavy species risen, where the seed saw only local concentrates".to_string()
            }
            Expect::Mixed => {
                "not reproduced: the heavy species sinks, where the seed saw only local concentrates".to_string()
            }
            Expect::HeavyOnTop | Expect::TopAndBottom if ma > 0.05 => {
                "not reproduced: the heavy species rises, but not into the seed's layers".to_string()
            }
            Expect::HeavyOnTop | Expect::TopAndBottom => {
                "not reproduced: the air does not lift the heavy species far enough".to_string()
            }
            Expect::Segregated => "not reproduced: Δ̄ stays within ±0.05".to_string(),
            Expect::Chambers => {
                "not reproduced: the species leave chamber 1 in nearly equal shares".to_string()
            }
        };
        why.push(format!("{miss} (see the note under the table)"));
    }
    (if agrees { "yes" } else { "no" }, why.join("; "))
}

/// Mean of the segregation index over the second half of a run, and its last value.
fn segregation(series: &SeriesTable) -> Result<(f64, f64)> {
    let delta = series
        .column("segregation_index")
        .context("no segregation_index column")?;
    let half = &delta[delta.len() / 2..];
    let mean = half.iter().sum::<f64>() / half.len().max(1) as f64;
    Ok((mean, *delta.last().unwrap_or(&f64::NAN)))
}

/// A run's `series.csv`, with the folder named when it is missing.
fn series_of(dir: &Path) -> Result<SeriesTable> {
    Ok(SeriesTable::read(dir)?)
}

fn state(delta: f64) -> &'static str {
    if delta > 0.05 {
        "heavy on top"
    } else if delta < -0.05 {
        "heavy at the bottom"
    } else {
        "mixed"
    }
}

/// How far the species have separated between the chambers at the end: the difference of
/// the shares of the first two species found outside chamber 1 (0: none, 1: complete).
fn chamber_separation(series: &SeriesTable) -> Option<f64> {
    let last = series.last();
    let mut per: Vec<(String, f64, f64)> = Vec::new(); // species, total, outside chamber 1
    for (k, h) in series.header.iter().enumerate() {
        let Some(rest) = h.strip_prefix("n_") else {
            continue;
        };
        let (sp, ch) = rest.rsplit_once("_chamber")?;
        let n = *last.get(k)?;
        let at = match per.iter().position(|p| p.0 == sp) {
            Some(i) => i,
            None => {
                per.push((sp.to_string(), 0.0, 0.0));
                per.len() - 1
            }
        };
        per[at].1 += n;
        if ch != "1" {
            per[at].2 += n;
        }
    }
    if per.len() < 2 || per[0].1 <= 0.0 || per[1].1 <= 0.0 {
        return None;
    }
    Some((per[0].2 / per[0].1 - per[1].2 / per[1].1).abs())
}

/// The last row's chamber counts ("chamber 1: 333 glass, 494 bronze; …"), if any.
fn chambers(series: &SeriesTable) -> Option<String> {
    let last = series.last();
    let cols: Vec<(usize, &str)> = series
        .header
        .iter()
        .enumerate()
        .filter(|(_, h)| h.starts_with("n_"))
        .map(|(k, h)| (k, h.as_str()))
        .collect();
    if cols.is_empty() {
        return None;
    }
    Some(
        cols.iter()
            .map(|(k, h)| format!("{} {}", last.get(*k).copied().unwrap_or(f64::NAN), &h[2..]))
            .collect::<Vec<_>>()
            .join(", "),
    )
}

/// Whether `dir` holds a run that ran to its end (a run stopped at a checkpoint is left out).
fn finished(dir: &Path) -> bool {
    std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|j| j["status"].as_str().is_none_or(|s| s == "finished"))
}

/// A case's runs: `<name>` (its scenario's seed) and any `<name>.seedK` beside it (the same
/// scenario with seed K), the finished ones, in order.
fn seed_runs(cases: &Path, name: &str) -> Vec<std::path::PathBuf> {
    let mut extra: Vec<(u64, std::path::PathBuf)> = std::fs::read_dir(cases)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let n = e.file_name().to_string_lossy().to_string();
            let k = n.strip_prefix(&format!("{name}.seed"))?.parse().ok()?;
            finished(&e.path()).then_some((k, e.path()))
        })
        .collect();
    extra.sort();
    let mut runs = vec![cases.join(name)];
    runs.extend(extra.into_iter().map(|(_, p)| p));
    runs.retain(|p| finished(p));
    runs
}

/// The settled Δ(0) a run recorded (NaN where its run.json predates it).
fn start_delta(dir: &Path) -> f64 {
    std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|j| j["settled"]["segregation_index"].as_f64())
        .unwrap_or(f64::NAN)
}

/// Over a case's seeds: (Δ(0) of each, Δ̄ of each).
fn over_seeds(runs: &[std::path::PathBuf]) -> Result<(Vec<f64>, Vec<f64>)> {
    let mut d0 = Vec::new();
    let mut mean = Vec::new();
    for r in runs {
        d0.push(start_delta(r));
        mean.push(segregation(&series_of(r)?)?.0);
    }
    Ok((d0, mean))
}

/// "Δ(0) → Δ̄ (final)" for one seed, and with more, the mean and spread of each over them.
fn delta_cell(d0: &[f64], means: &[f64], last: f64) -> String {
    let one = format!("{:+.3} → {:+.3} ({last:+.3})", d0[0], means[0]);
    if means.len() < 2 {
        return one;
    }
    let stats = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt();
        (m, sd)
    };
    let ((m0, s0), (m, s)) = (stats(d0), stats(means));
    format!(
        "{one}; {} seeds: Δ(0) {m0:+.3} ± {s0:.3}, Δ̄ {m:+.3} ± {s:.3}",
        means.len()
    )
}

/// Writes `out` (Markdown) and its pictures beside it in `<out stem>/`.
pub fn report(cases: &Path, out: &Path) -> Result<usize> {
    let pictures = out.with_extension("");
    std::fs::create_dir_all(&pictures)?;
    let rel = pictures.file_name().unwrap().to_string_lossy().to_string();
    let mut names: Vec<String> = std::fs::read_dir(cases)?
        .filter_map(|e| e.ok())
        .filter(|e| finished(&e.path()))
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| !n.ends_with("-vacuum") && !n.contains(".seed"))
        .collect();
    names.sort();
    let mut md = String::from("# The paper's cases\n\nMade by `vibrobed report` from real runs (`vibrobed run scenarios/<case>.toml --backend cpu`,\nand its `-vacuum` twin) on the CPU backend of a 2-core machine. Δ is the segregation index\n(z̄_heavy − z̄_light)/H_bed: positive means the heavy species sits higher; \"mixed\" is |Δ| ≤ 0.05.\nΔ(0) is its value when the shaking starts (after settling), Δ̄ its mean over the second half of\nthe run; where a case ran with several seeds (the scenario's, then `<case>.seedK`), the mean\nand the spread (sample standard deviation) over them follow, and *agrees?* judges the mean.\n\n");
    md.push_str("| case | seed's finding | with air: Δ(0) → Δ̄ (final) | in vacuum: Δ(0) → Δ̄ (final) | agrees? | where they differ and why | simulated | wall (air, vacuum) |\n|---|---|---|---|---|---|---|---|\n");
    let mut sections = String::new();
    let (mut up, mut pairs) = (0, 0);
    for name in &names {
        let air = cases.join(name);
        let vac = cases.join(format!("{name}-vacuum"));
        let has_vac = finished(&vac);
        let json = |d: &Path| -> Result<serde_json::Value> {
            let path = d.join("run.json");
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))
        };
        let air_series = series_of(&air)?;
        let (ja, (_, fa)) = (json(&air)?, segregation(&air_series)?);
        let (air_d0, air_means) = over_seeds(&seed_runs(cases, name))?;
        let ma = air_means.iter().sum::<f64>() / air_means.len() as f64;
        let air_cell = delta_cell(&air_d0, &air_means, fa);
        let vacuum = if has_vac {
            let (d0, means) = over_seeds(&seed_runs(cases, &format!("{name}-vacuum")))?;
            let fv = segregation(&series_of(&vac)?)?.1;
            let mv = means.iter().sum::<f64>() / means.len() as f64;
            Some((json(&vac)?, (mv, delta_cell(&d0, &means, fv))))
        } else {
            None
        };
        let sim = ja["simulated_seconds"].as_f64().unwrap_or(f64::NAN);
        let wall_a = ja["wall_seconds"].as_f64().unwrap_or(f64::NAN);
        let (vac_cell, wall_v, vac_state) = match &vacuum {
            Some((jv, (mv, cell))) => (
                format!("{cell}, {}", state(*mv)),
                format!("{:.0} s", jv["wall_seconds"].as_f64().unwrap_or(f64::NAN)),
                Some(state(*mv)),
            ),
            None => ("not run".into(), "—".into(), None),
        };
        if let Some((_, (mv, _))) = &vacuum {
            pairs += 1;
            up += (ma > *mv) as usize;
        }
        let model = run_model(&air)?;
        let e = thirds(&air, &model)?;
        let (agrees, why) = compare(
            name,
            (ma, e),
            vacuum.as_ref().map(|(_, (mv, _))| *mv),
            chamber_separation(&air_series),
            sim,
        );
        let _ = writeln!(md, "| [{name}](#{name}) | {} | {air_cell}, {} | {vac_cell} | {agrees} | {why} | {sim:.2} s | {wall_a:.0} s, {wall_v} |", seed_finding(name), state(ma));

        // pictures at the seed's instants; the average of the second half; the series
        let sc = scene(&model, frame_scale(&model));
        let files = snapshot_files(&air)?;
        let mut imgs = Vec::new();
        // the snapshot nearest each of the seed's instants within the run, else start/middle/end
        let wanted: Vec<usize> = match seed_times(name) {
            Some(times) => times
                .iter()
                .filter(|&&t| t <= sim + 1e-6)
                .map(|&t| {
                    let every = model.scenario.output.snapshot_interval;
                    ((t / every).round() as usize).min(files.len().saturating_sub(1))
                })
                .collect(),
            None => vec![0, files.len() / 2, files.len().saturating_sub(1)],
        };
        let beyond: Vec<f64> = seed_times(name)
            .unwrap_or(&[])
            .iter()
            .copied()
            .filter(|&t| t > sim + 1e-6)
            .collect();
        for (k, idx) in wanted.into_iter().enumerate() {
            if let Some((p, _)) = files.get(idx) {
                let snap = Snapshot::read_for(p, &model).map_err(anyhow::Error::msg)?;
                let file = format!("{name}-{k}.png");
                sc.frame(&snap, &[], None)
                    .write_png(&pictures.join(&file))?;
                imgs.push((snap.t, file));
            }
        }
        let half = files.len().div_ceil(2).max(1);
        render_averages(&air, half)?;
        let avg = air.join("averaged").join(format!(
            "average-{:06}.png",
            (files.len().saturating_sub(1)) / half
        ));
        let avg_file = format!("{name}-average.png");
        if avg.exists() {
            std::fs::copy(&avg, pictures.join(&avg_file))?;
        }
        plot_series(&air)?;
        let series_file = format!("{name}-series.png");
        std::fs::copy(air.join("series.png"), pictures.join(&series_file))?;

        let _ = writeln!(sections, "\n## {name}\n\n{}\n", model.scenario.description);
        let _ = writeln!(sections, "Seed: {}.\n", seed_finding(name));
        let air_state = state(ma);
        let verdict = match vac_state {
            Some(v) if v == air_state => format!("With air and in vacuum the bed ends {air_state} (Δ̄ = {ma:+.3} with air)."),
            Some(v) => format!("With air the bed is {air_state} (Δ̄ = {ma:+.3}); in vacuum {v}: the air changes the outcome."),
            None => format!("With air the bed is {air_state} (Δ̄ = {ma:+.3})."),
        };
        let _ = writeln!(
            sections,
            "{verdict} Simulated {sim:.2} s after settling, {wall_a:.0} s of wall time with air ({}).\n",
            ja["device"].as_str().unwrap_or("device not recorded")
        );
        if let Some(c) = chambers(&air_series) {
            let _ = writeln!(
                sections,
                "Particles per chamber at the end (with air): {c}.\n"
            );
        }
        for (t, f) in &imgs {
            let _ = write!(sections, "![{name} at t = {t:.2} s]({rel}/{f}) ");
        }
        let which = if seed_times(name).is_some() {
            "the seed's instants"
        } else {
            "the start, middle and end (the seed gives no instants)"
        };
        let missing = if beyond.is_empty() {
            String::new()
        } else {
            format!(
                "; the seed's frames at {} s lie beyond this run",
                beyond
                    .iter()
                    .map(|t| format!("{t}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        let _ = writeln!(
            sections,
            "\n\n*Frames at {which}: t = {}{missing}; glass blue, bronze red, the tracer green.*\n",
            imgs.iter()
                .map(|(t, _)| format!("{t:.2} s"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if pictures.join(&avg_file).exists() {
            let _ = writeln!(sections, "![time-averaged, second half]({rel}/{avg_file})\n\n*Area fraction of each species, averaged over the second half (blue low, red dense).*\n");
        }
        let _ = writeln!(sections, "![series]({rel}/{series_file})\n");
    }
    md.push_str(&format!("\n*Agrees?* compares the run with air to the seed's finding: \"nothing happens\" and \"local concentrates\" mean |Δ̄| ≤ 0.05; \"bronze on top\" Δ̄ > 0.05; \"segregation\" |Δ̄| > 0.05 either way; \"top and bottom\" the heavy species enriched (above 1.1) in both the top and the bottom third; \"separate between the chambers\" the two species' shares outside chamber 1 differing by more than 0.2. Where a case is not reproduced, what we can say of the cause: the seed's container dimensions were in a lost figure (25 mm × 50 mm assumed, SPEC §6) and its gas grid is only sketched (4-diameter cells assumed here); how far the air lifts the heavy species depends on the drag between air and bed, and so on the bed's depth, its permeability and the cell, which we could not match to the seed's; the runs show the air moving the heavy species up in {up} of {pairs} cases (Δ̄ with air above Δ̄ in vacuum), and each row says which way the case misses the seed. Whether a longer run, a 3D slab or another gas cell changes the outcome we have not measured.\n"));
    md.push_str("\nHow far these runs reproduce the seed: the table says it case by case, and where our\nfinding differs from the seed's it is reported as such. Each run's simulated duration is in the\ntable; the seed's pictures come after about 4 s (Mixture C), 5 s (Table 2 with 600 particles,\nMixture B), 10 s (Mixture A) and up to 19 s (Table 2 with 1000), the partition cell's at 0.6, 1\nand 4 s, so in shorter runs the slow processes (convection rolls, heaping, the separation\nbetween the chambers) may not have developed yet.\n");
    let mut unfinished: Vec<String> = std::fs::read_dir(cases)?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir() && !finished(&e.path()))
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    unfinished.sort();
    if !unfinished.is_empty() {
        let _ = writeln!(
            md,
            "\nRuns that did not finish (no `run.json` with status finished; a run stopped by a health check writes none), left out of the table above: {}.",
            unfinished
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    md.push_str(&sections);
    std::fs::write(out, md)?;
    Ok(names.len())
}
