//! `vibrobed report CASES_DIR`: `docs/results.md` from real runs of the paper's cases — for
//! each case, frames at the seed's instants, the time-averaged picture of the
//! second half, the series plot, and a table of the seed's finding against what the run shows
//! with air and in vacuum.

use crate::export::{render_averages, run_model, scene, snapshot_files};
use crate::output::Snapshot;
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::Path;

/// What the seed reports for each case (SPEC §6), by the scenario file's name.
pub fn seed_finding(case: &str) -> &'static str {
    match case {
        c if c.starts_with("table2-1000") => {
            "segregation with convection, slight heaping; a tilt with 1000 particles"
        }
        c if c.starts_with("table2-600") => "segregation with convection, slight heaping",
        "mixture-a-20hz-g2.0" | "mixture-a-30hz-g3.0" => "nothing happens",
        "mixture-a" | "mixture-a-40hz-g4.0" => {
            "bronze concentrates locally; air currents near the surface"
        }
        c if c.starts_with("mixture-b") => "like Mixture A: local bronze concentration",
        "mixture-c-200-45hz-g2.25" => "bronze clearly on top",
        c if c.starts_with("mixture-c-600") => "bronze on top and at the bottom",
        c if c.starts_with("partition") => "the species separate between the chambers within 4 s",
        _ => "—",
    }
}

/// The instants, s after the shaking starts, of the seed's frames of each case (its figures
/// 6–11); where the seed gives no instants, or has no figure, None (the report then shows the
/// start, the middle and the end of the run).
pub fn seed_times(case: &str) -> Option<&'static [f64]> {
    match case {
        // Fig. 6a: 600 particles "in nearly 5 sec"
        c if c.starts_with("table2-600") => Some(&[0.0, 5.0]),
        // Fig. 6c–f: 1000 particles after 10, 13, 17 and 19 s
        c if c.starts_with("table2-1000") => Some(&[0.0, 10.0, 13.0, 17.0, 19.0]),
        // Fig. 9: "nearly 5.0 sec"
        c if c.starts_with("mixture-b") => Some(&[0.0, 5.0]),
        // Fig. 10: "nearly 4 sec"
        c if c.starts_with("mixture-c") => Some(&[0.0, 4.0]),
        // Fig. 11a–d: the charge, then 0.6, 1.0 and 4.0 s
        c if c.starts_with("partition") => Some(&[0.0, 0.6, 1.0, 4.0]),
        // Figs. 7 and 8: a–l over about 10 s, instants not given
        _ => None,
    }
}

/// Mean of the segregation index over the second half of a run, and its last value.
fn segregation(dir: &Path) -> Result<(f64, f64, Vec<f64>)> {
    let text = std::fs::read_to_string(dir.join("series.csv"))
        .with_context(|| format!("no series.csv in {}", dir.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "segregation_index")
        .context("no segregation_index column")?;
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let delta: Vec<f64> = rows.iter().map(|r| r[col]).collect();
    let half = &delta[delta.len() / 2..];
    let mean = half.iter().sum::<f64>() / half.len().max(1) as f64;
    let last = rows.last().cloned().unwrap_or_default();
    Ok((mean, *delta.last().unwrap_or(&f64::NAN), last))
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

/// The last row's chamber counts ("chamber 1: 333 glass, 494 bronze; …"), if any.
fn chambers(dir: &Path, last: &[f64]) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("series.csv")).ok()?;
    let header: Vec<&str> = text.lines().next()?.split(',').collect();
    let cols: Vec<(usize, &str)> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| h.starts_with("n_"))
        .map(|(k, h)| (k, *h))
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

/// Writes `out` (Markdown) and its pictures beside it in `<out stem>/`.
pub fn report(cases: &Path, out: &Path) -> Result<usize> {
    let pictures = out.with_extension("");
    std::fs::create_dir_all(&pictures)?;
    let rel = pictures.file_name().unwrap().to_string_lossy().to_string();
    let mut names: Vec<String> = std::fs::read_dir(cases)?
        .filter_map(|e| e.ok())
        .filter(|e| finished(&e.path()))
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| !n.ends_with("-vacuum"))
        .collect();
    names.sort();
    let mut md = String::from("# The paper's cases\n\nMade by `vibrobed report` from real runs (`vibrobed run scenarios/<case>.toml --backend cpu`,\nand its `-vacuum` twin) on the CPU backend of a 2-core machine. Δ is the segregation index\n(z̄_heavy − z̄_light)/H_bed: positive means the heavy species sits higher; \"mixed\" is |Δ| ≤ 0.05.\nΔ̄ is its mean over the second half of the run.\n\n");
    md.push_str("| case | seed's finding | with air: Δ̄ (final) | in vacuum: Δ̄ (final) | simulated | wall (air, vacuum) |\n|---|---|---|---|---|---|\n");
    let mut sections = String::new();
    for name in &names {
        let air = cases.join(name);
        let vac = cases.join(format!("{name}-vacuum"));
        let has_vac = finished(&vac);
        let json = |d: &Path| -> Result<serde_json::Value> {
            Ok(serde_json::from_str(&std::fs::read_to_string(
                d.join("run.json"),
            )?)?)
        };
        let (ja, (ma, fa, la)) = (json(&air)?, segregation(&air)?);
        let vacuum = if has_vac {
            Some((json(&vac)?, segregation(&vac)?))
        } else {
            None
        };
        let sim = ja["simulated_seconds"].as_f64().unwrap_or(f64::NAN);
        let wall_a = ja["wall_seconds"].as_f64().unwrap_or(f64::NAN);
        let (vac_cell, wall_v, vac_state) = match &vacuum {
            Some((jv, (mv, fv, _))) => (
                format!("{mv:+.3} ({fv:+.3}), {}", state(*mv)),
                format!("{:.0} s", jv["wall_seconds"].as_f64().unwrap_or(f64::NAN)),
                Some(state(*mv)),
            ),
            None => ("not run".into(), "—".into(), None),
        };
        let _ = writeln!(md, "| [{name}](#{name}) | {} | {ma:+.3} ({fa:+.3}), {} | {vac_cell} | {sim:.2} s | {wall_a:.0} s, {wall_v} |", seed_finding(name), state(ma));

        // pictures: start, middle, end; the average of the second half; the series
        let model = run_model(&air)?;
        let sc = scene(
            &model,
            8000.0 * 0.025 / model.scenario.container.width.max(1e-9),
        );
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
                let snap = Snapshot::read(p).map_err(anyhow::Error::msg)?;
                let file = format!("{name}-{k}.png");
                sc.frame(&snap, &[], None)
                    .write_png(&pictures.join(&file))?;
                imgs.push((snap.t, file));
            }
        }
        let half = files.len().div_ceil(2).max(1);
        render_averages(
            &air,
            half,
            4000.0 * 0.025 / model.scenario.container.width.max(1e-9),
        )?;
        let avg = air.join("averaged").join(format!(
            "average-{:06}.png",
            (files.len().saturating_sub(1)) / half
        ));
        let avg_file = format!("{name}-average.png");
        if avg.exists() {
            std::fs::copy(&avg, pictures.join(&avg_file))?;
        }
        crate::export::plot_series(&air)?;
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
            "{verdict} Simulated {sim:.2} s after settling, {wall_a:.0} s of wall time with air.\n"
        );
        if let Some(c) = chambers(&air, &la) {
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
    md.push_str("\nHow far these runs reproduce the seed: the table says it case by case, and where our\nfinding differs from the seed's it is reported as such. Each run's simulated duration is in the\ntable; the seed's pictures come after about 4 s (Mixture C), 5 s (Table 2 with 600 particles,\nMixture B), 10 s (Mixture A) and up to 19 s (Table 2 with 1000), the partition cell's at 0.6, 1\nand 4 s, so in shorter runs the slow processes (convection rolls, heaping, the separation\nbetween the chambers) may not have developed yet.\n");
    md.push_str(&sections);
    std::fs::write(out, md)?;
    Ok(names.len())
}
