//! The analysis' pictures, as PNG and SVG (plotters, the shipped font): the drift field
//! over its stream function, the time-averaged gas velocity over its void fraction, the mean
//! free surface.

use super::RunRecords;
use crate::io::export::plots::png_and_svg;
use crate::io::render::sig3;
use crate::io::text::centred;
use crate::io::text::{font, FAMILY};
use crate::measure::analysis::convection::Drift;
use crate::measure::analysis::gas::GasMean;
use crate::measure::analysis::surface::{heap, tilt};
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
    /// Cells whose arrow is drawn grey: too few samples to read (the note says how few).
    faint: Vec<bool>,
    /// The legend under the title.
    note: String,
    /// The colour bar beside the field.
    bar: Bar,
}

/// A colour bar: the quantity with its unit, the values at its two ends, and the shade
/// (-1..1, as [`Field::shade`]) at each.
struct Bar {
    label: String,
    lo: f64,
    hi: f64,
    shade_lo: f64,
    shade_hi: f64,
}

/// Pixels across the colour bar's panel, right of a field.
const BAR_PX: u32 = 110;
/// Pixels of the heading's two lines above a field.
const HEAD_PX: u32 = 50;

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
    // two lines of heading: what is drawn, then how to read it
    let (all_w, _) = root.dim_in_pixel();
    let (head, body) = root.split_vertically(HEAD_PX);
    let mid = all_w as i32 / 2;
    let centred = |size: u32| text(size).color(&BLACK).pos(centred());
    head.draw_text(&f.title, &centred(16), (mid, 16))
        .map_err(err)?;
    head.draw_text(&f.note, &centred(13), (mid, 38))
        .map_err(err)?;
    let (main, side) = body.split_horizontally(all_w - BAR_PX);
    // the bar: as tall as the field
    let side = side.margin(12, 12 + 40, 4, 12);
    draw_bar(&side, &f.bar).map_err(|e| anyhow!("drawing {}'s colour bar: {e}", f.title))?;
    let mut chart = ChartBuilder::on(&main)
        .margin(12)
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
        let ink = if f.faint.get(k).copied().unwrap_or(false) {
            RGBColor(170, 170, 170)
        } else {
            BLACK
        };
        chart
            .draw_series(std::iter::once(PathElement::new(pts.to_vec(), ink)))
            .map_err(err)?;
    }
    Ok(())
}

/// A vertical colour bar with its value axis and label.
fn draw_bar<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, b: &Bar) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
    let text = |size: u32| (FAMILY, size).into_font();
    let (lo, hi) = if b.hi > b.lo {
        (b.lo, b.hi)
    } else {
        (b.lo - 1.0, b.lo + 1.0)
    };
    let mut chart = ChartBuilder::on(area)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(b.label.as_str())
        .y_labels(5)
        .y_label_formatter(&|v| sig3(*v))
        .label_style(text(12))
        .axis_desc_style(text(13))
        .draw()
        .map_err(err)?;
    let n = 100;
    let steps = (0..n).map(|k| {
        let (a, c) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
        let mid = (a + c) / 2.0;
        let shade = b.shade_lo + (b.shade_hi - b.shade_lo) * mid;
        Rectangle::new(
            [(0.0, lo + (hi - lo) * a), (1.0, lo + (hi - lo) * c)],
            colour(shade).filled(),
        )
    });
    chart.draw_series(steps).map_err(err)?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(0.0, lo), (1.0, hi)],
            BLACK.stroke_width(1),
        )))
        .map_err(err)?;
    Ok(())
}

/// Fewer displacements than this in a cell: its drift arrow is drawn grey (the mean of so
/// few one-cycle displacements is mostly their scatter).
pub const FAINT_BELOW: u32 = 10;

/// The picture's size for a field `w` × `h` mm.
fn size(w: f64, h: f64) -> (u32, u32) {
    let ratio = (h / w).clamp(0.3, 3.0);
    (WIDTH_PX + BAR_PX, (WIDTH_PX as f64 * ratio) as u32 + 80)
}

fn write_field(f: &Field, dir: &Path, stem: &str) -> Result<()> {
    let (png, svg) = (
        dir.join(format!("{stem}.png")),
        dir.join(format!("{stem}.svg")),
    );
    let px = size(f.nx as f64 * f.hx, f.nz as f64 * f.hz);
    png_and_svg!(&png, &svg, px, |root| draw_field(&root, f))
}

/// `convection.png` and `.svg`: the drift arrows over ψ (red: positive, an anticlockwise
/// turn; blue: negative, clockwise), with ψ's colour bar in mm²/s; arrows of cells with
/// fewer than [`FAINT_BELOW`] displacements grey.
pub fn convection(d: &Drift, dir: &Path) -> Result<()> {
    let top = d.psi.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    let speed =
        d.u.iter()
            .zip(&d.w)
            .map(|(a, b)| a.hypot(*b))
            .fold(0.0f64, f64::max);
    let cycles = d.cycles.len();
    let f = Field {
        title: format!(
            "drift between strobe snapshots: {cycles} interval{} of whole cycles",
            if cycles == 1 { "" } else { "s" },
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
        faint: d.count.iter().map(|&c| c < FAINT_BELOW).collect(),
        note: format!(
            "longest arrow {} mm/s; red anticlockwise, blue clockwise; grey arrows: < {FAINT_BELOW} displacements",
            sig3(speed * 1e3)
        ),
        bar: Bar {
            label: "stream function ψ, mm²/s".into(),
            lo: -top * 1e6,
            hi: top * 1e6,
            shade_lo: -1.0,
            shade_hi: 1.0,
        },
    };
    write_field(&f, dir, "convection")
}

/// `gas.png` and `.svg`: the time-averaged gas velocity over the solid fraction 1 − ε
/// (white: free gas, blue: the bed, full blue from 0.5), with its colour bar.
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
        faint: Vec::new(),
        note: format!("longest arrow {} mm/s", sig3(speed * 1e3)),
        bar: Bar {
            label: "solid fraction 1 − ε (≥ 0.5 full blue)".into(),
            lo: 0.0,
            hi: 0.5,
            shade_lo: 0.0,
            shade_hi: -1.0,
        },
    };
    write_field(&f, dir, "gas")
}

/// `surface.png` and `.svg`: the time-mean free surface h(x) at the strobe phase, with a
/// band of ± one standard deviation over the snapshots, their count, and the mean profile's
/// tilt and heap.
pub fn surface(rec: &RunRecords, h: &[Option<f64>], sd: &[Option<f64>], dir: &Path) -> Result<()> {
    let (png, svg) = (dir.join("surface.png"), dir.join("surface.svg"));
    let width = rec.model.scenario.container.width;
    let w = width * 1e3;
    let col = w / h.len().max(1) as f64;
    let at = |i: usize| (i as f64 + 0.5) * col;
    let pts: Vec<(f64, f64)> = h
        .iter()
        .enumerate()
        .filter_map(|(i, v)| v.map(|z| (at(i), z * 1e3)))
        .collect();
    let band: Vec<(f64, f64, f64)> = h
        .iter()
        .zip(sd)
        .enumerate()
        .filter_map(|(i, (m, s))| {
            let (m, s) = ((*m)?, (*s)?);
            Some((at(i), (m - s) * 1e3, (m + s) * 1e3))
        })
        .collect();
    let deg = |x: Option<f64>| x.map_or("–".into(), |v| format!("{v:.1}°"));
    let title = format!(
        "free surface h(x) at the strobe phase: mean of {} snapshots, band ± 1 s.d.; mean profile's tilt {}, heap {}",
        rec.strobe.len(),
        deg(tilt(h, width)),
        deg(heap(h, width).map(|x| x.angle)),
    );
    png_and_svg!(&png, &svg, (WIDTH_PX, 400), |root| draw_surface(
        &root, w, &pts, &band, &title
    ))
}

fn draw_surface<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    w: f64,
    pts: &[(f64, f64)],
    band: &[(f64, f64, f64)],
    title: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the surface: {e}");
    root.fill(&WHITE).map_err(err)?;
    let top = pts
        .iter()
        .map(|p| p.1)
        .chain(band.iter().map(|b| b.2))
        .fold(0.0f64, f64::max)
        .max(1e-3)
        * 1.1;
    let text = |size: u32| (FAMILY, size).into_font();
    let mut chart = ChartBuilder::on(root)
        .margin(12)
        .caption(title, text(14))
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
    if band.len() > 1 {
        let outline: Vec<(f64, f64)> = band
            .iter()
            .map(|b| (b.0, b.2))
            .chain(band.iter().rev().map(|b| (b.0, b.1)))
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                outline,
                RGBColor(170, 190, 255).mix(0.5).filled(),
            )))
            .map_err(err)?
            .label("± 1 s.d. over the snapshots")
            .legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 5), (x + 16, y + 5)],
                    RGBColor(200, 212, 255).filled(),
                )
            });
    }
    chart
        .draw_series(LineSeries::new(pts.iter().copied(), BLUE.stroke_width(2)))
        .map_err(err)?
        .label("time mean")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLUE.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font(text(13))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    Ok(())
}
