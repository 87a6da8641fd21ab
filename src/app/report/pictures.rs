//! The report's pictures of one case: frames at the seed's instants, the time-averaged
//! picture of the second half, the series plot, and the analysis's convection, surface and
//! gas pictures — all of its first seed's run, drawn by today's renderer.

use super::seed_times;
use crate::common::model::Model;
use crate::io::export::plot_series;
use crate::io::export::{frame_scale, render_averages, scene, snapshot_files};
use crate::io::output::Snapshot;
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

/// Draws case `name`'s pictures of the run in `run` into `pictures` (named `<name>-…`) and
/// returns the Markdown that shows them (`rel` the pictures' folder as the report links it).
pub(crate) fn draw(
    name: &str,
    run: &Path,
    model: &Model,
    sim: f64,
    pictures: &Path,
    rel: &str,
) -> Result<String> {
    let mut md = String::new();
    let sc = scene(model, frame_scale(model));
    let files = snapshot_files(run)?;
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
    let beyond: Vec<String> = seed_times(name)
        .unwrap_or(&[])
        .iter()
        .filter(|&&t| t > sim + 1e-6)
        .map(|t| format!("{t}"))
        .collect();
    let mut imgs = Vec::new();
    for (k, idx) in wanted.into_iter().enumerate() {
        if let Some((p, _)) = files.get(idx) {
            let snap = Snapshot::read_for(p, model).map_err(anyhow::Error::msg)?;
            let file = format!("{name}-{k}.png");
            sc.frame(&snap, &[], None)
                .write_png(&pictures.join(&file))?;
            imgs.push((snap.t, file));
        }
    }
    for (t, f) in &imgs {
        let _ = write!(md, "![{name} at t = {t:.2} s]({rel}/{f}) ");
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
            beyond.join(", ")
        )
    };
    let times: Vec<String> = imgs.iter().map(|(t, _)| format!("{t:.2} s")).collect();
    let _ = writeln!(
        md,
        "\n\n*Frames at {which}: t = {}{missing}; glass blue, bronze red, the tracer green.*\n",
        times.join(", ")
    );
    md.push_str(&averages_and_plots(name, run, files.len(), pictures, rel)?);
    Ok(md)
}

/// The time-averaged picture of the second half of the run's `snapshots`, its series plot,
/// and the analysis's pictures, copied into `pictures` for case `name`; the Markdown that
/// shows them.
fn averages_and_plots(
    name: &str,
    run: &Path,
    snapshots: usize,
    pictures: &Path,
    rel: &str,
) -> Result<String> {
    let mut md = String::new();
    let half = snapshots.div_ceil(2).max(1);
    render_averages(run, half)?;
    let avg = run.join("averaged").join(format!(
        "average-{:06}.png",
        (snapshots.saturating_sub(1)) / half
    ));
    if avg.exists() {
        let file = format!("{name}-average.png");
        std::fs::copy(&avg, pictures.join(&file))?;
        let _ = writeln!(md, "![time-averaged, second half]({rel}/{file})\n\n*Area fraction of each species, averaged over the second half (blue low, red dense).*\n");
    }
    plot_series(run)?;
    let file = format!("{name}-series.png");
    std::fs::copy(run.join("series.png"), pictures.join(&file))?;
    let _ = writeln!(md, "![series]({rel}/{file})\n");
    // the analysis's pictures, where `vibrobed analyze` drew them
    let mut drawn = Vec::new();
    for (what, caption) in [
        (
            "convection",
            "the drift over whole cycles: arrows over the stream function ψ",
        ),
        ("surface", "the free surface h(x) at the strobe phase"),
        ("gas", "the time-averaged gas velocity over 1 − ε"),
    ] {
        let src = run.join("analysis").join(format!("{what}.png"));
        if src.exists() {
            let file = format!("{name}-{what}.png");
            std::fs::copy(&src, pictures.join(&file))?;
            let _ = write!(md, "![{what}]({rel}/{file}) ");
            drawn.push(caption);
        }
    }
    if !drawn.is_empty() {
        let _ = writeln!(
            md,
            "\n\n*From `vibrobed analyze` of the first seed's run: {}.*\n",
            drawn.join("; ")
        );
    }
    Ok(md)
}
