//! The analysis' pictures, as PNG and SVG (plotters, the shipped font): the drift field
//! over its stream function, the time-averaged gas velocity over its void fraction, the mean
//! free surface.

use super::RunRecords;
use crate::io::export::plots::png_and_svg;
use crate::io::text::{font, FAMILY};
use crate::measure::analysis::convection::Drift;
use crate::measure::analysis::gas::GasMean;
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A field of arrows on a grid over a shaded map, in mm.
struct Field<'a> {
    title: String,
    /// The grid: columns, rows, cell width and height, mm.
    nx: usize,
    nz: usize,
    hx: f64,
    hz: f64,
    /// Per cell, -1..1: blue to red (white at 0).
    shade: Vec<f64>,
    u: &'a [f64],
    w: &'a [f64],
    /// The legend under the title.
    note: String,
}

/// Pixels across a field picture.
const WIDTH_PX: u32 = 800;

fn colour(s: f64) -> RGBColor {
    let s = s.clamp(-1.0, 1.0);
    let f = |a: f64| (255.0 * (1.0 - a.abs() * 0.7)) as u8;
    if s >= 0.0 {
        RGBColor(255, f(s), f(s))
    } else {
        RGBColor(f(s), f(s), 255)
    }
}

fn draw_field<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, f: &Field) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing {}: {e}", f.title);
    root.fill(&WHITE).map_err(err)?;
    let (w, h) = (f.nx as f64 * f.hx, f.nz as f64 * f.hz);
    let text = |size: u32| (FAMILY, size).into_font();
    let mut chart = ChartBuilder::on(root)
        .margin(12)
        .caption(format!("{} — {}", f.title, f.note), text(16))
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..w, 0.0..h)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x, mm")
        .y_desc("z above the base, mm")
        .label_style(text(13))
        .axis_desc_style(text(14))
        .disable_mesh()
        .draw()
        .map_err(err)?;
    let cells = (0..f.nx * f.nz).map(|k| {
        let (i, j) = ((k % f.nx) as f64, (k / f.nx) as f64);
        Rectangle::new(
            [(i * f.hx, j * f.hz), ((i + 1.0) * f.hx, (j + 1.0) * f.hz)],
            colour(f.shade[k]).filled(),
        )
    });
    chart.draw_series(cells).map_err(err)?;
    let top =
        f.u.iter()
            .zip(f.w)
            .map(|(a, b)| a.hypot(*b))
            .fold(0.0f64, f64::max);
    let scale = if top > 0.0 {
        0.9 * f.hx.min(f.hz) / top
    } else {
        0.0
    };
    for k in 0..f.nx * f.nz {
        let (x0, z0) = (
            ((k % f.nx) as f64 + 0.5) * f.hx,
            ((k / f.nx) as f64 + 0.5) * f.hz,
        );
        let (dx, dz) = (f.u[k] * scale, f.w[k] * scale);
        if dx.hypot(dz) < 1e-9 {
            continue;
        }
        let (x1, z1) = (x0 + dx, z0 + dz);
        // the head: two strokes back from the tip at ±25°
        let head = |a: f64| {
            let (c, s) = (a.cos(), a.sin());
            let (bx, bz) = (-dx * 0.3, -dz * 0.3);
            (x1 + bx * c - bz * s, z1 + bx * s + bz * c)
        };
        let pts = [(x0, z0), (x1, z1), head(0.44), (x1, z1), head(-0.44)];
        chart
            .draw_series(std::iter::once(PathElement::new(pts.to_vec(), BLACK)))
            .map_err(err)?;
    }
    Ok(())
}

/// The picture's size for a field `w` × `h` mm.
fn size(w: f64, h: f64) -> (u32, u32) {
    let ratio = (h / w).clamp(0.3, 3.0);
    (WIDTH_PX, (WIDTH_PX as f64 * ratio) as u32 + 80)
}

fn write_field(f: &Field, dir: &Path, stem: &str) -> Result<()> {
    let (png, svg) = (
        dir.join(format!("{stem}.png")),
        dir.join(format!("{stem}.svg")),
    );
    let px = size(f.nx as f64 * f.hx, f.nz as f64 * f.hz);
    png_and_svg!(&png, &svg, px, |root| draw_field(&root, f))
}

/// `convection.png` and `.svg`: the drift arrows over ψ (red: positive, blue: negative).
pub fn convection(rec: &RunRecords, d: &Drift, dir: &Path) -> Result<()> {
    let top = d.psi.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    let speed =
        d.u.iter()
            .zip(&d.w)
            .map(|(a, b)| a.hypot(*b))
            .fold(0.0f64, f64::max);
    let f = Field {
        title: format!(
            "drift over whole cycles, {} strobe snapshots",
            rec.strobe.len()
        ),
        nx: d.nx,
        nz: d.nz,
        hx: d.cell_x() * 1e3,
        hz: d.cell * 1e3,
        shade: d
            .psi
            .iter()
            .map(|p| if top > 0.0 { p / top } else { 0.0 })
            .collect(),
        u: &d.u,
        w: &d.w,
        note: format!("longest arrow {:.3} mm/s; shade ψ", speed * 1e3),
    };
    write_field(&f, dir, "convection")
}

/// `gas.png` and `.svg`: the time-averaged gas velocity over the void fraction (blue: the
/// bed, white: free gas).
pub fn gas(rec: &RunRecords, g: &GasMean, dir: &Path) -> Result<()> {
    let p = rec.model.gas.ok_or_else(|| anyhow!("the run has no gas"))?;
    let speed =
        g.ux.iter()
            .zip(&g.uz)
            .map(|(a, b)| a.hypot(*b))
            .fold(0.0f64, f64::max);
    let f = Field {
        title: format!("gas velocity, {} grids averaged", rec.gas.len()),
        nx: g.nx,
        nz: g.nz,
        hx: p.h[0] as f64 * 1e3,
        hz: p.h[1] as f64 * 1e3,
        shade: g
            .eps
            .iter()
            .map(|e| -(1.0 - e).clamp(0.0, 1.0) * 2.0)
            .collect(),
        u: &g.ux,
        w: &g.uz,
        note: format!("longest arrow {:.3} mm/s; shade 1 − ε", speed * 1e3),
    };
    write_field(&f, dir, "gas")
}

/// `surface.png` and `.svg`: the time-mean free surface h(x) at the strobe phase.
pub fn surface(rec: &RunRecords, h: &[Option<f64>], dir: &Path) -> Result<()> {
    let (png, svg) = (dir.join("surface.png"), dir.join("surface.svg"));
    let w = rec.model.scenario.container.width * 1e3;
    let col = w / h.len().max(1) as f64;
    let pts: Vec<(f64, f64)> = h
        .iter()
        .enumerate()
        .filter_map(|(i, v)| v.map(|z| ((i as f64 + 0.5) * col, z * 1e3)))
        .collect();
    png_and_svg!(&png, &svg, (WIDTH_PX, 400), |root| draw_surface(
        &root, w, &pts
    ))
}

fn draw_surface<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    w: f64,
    pts: &[(f64, f64)],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the surface: {e}");
    root.fill(&WHITE).map_err(err)?;
    let top = pts.iter().map(|p| p.1).fold(0.0f64, f64::max).max(1e-3) * 1.1;
    let text = |size: u32| (FAMILY, size).into_font();
    let mut chart = ChartBuilder::on(root)
        .margin(12)
        .caption("free surface h(x) at the strobe phase, time mean", text(16))
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..w, 0.0..top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x, mm")
        .y_desc("h above the base, mm")
        .label_style(text(13))
        .axis_desc_style(text(14))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(pts.iter().copied(), BLUE.stroke_width(2)))
        .map_err(err)?;
    Ok(())
}
