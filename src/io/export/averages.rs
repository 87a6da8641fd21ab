//! The time-averaged maps, as in the seed's figures: each species' area fraction in cells of
//! about two diameters, one panel per species with axes in mm and the container's walls, and
//! a colour bar; as PNG and SVG.

use super::plots::png_and_svg;
use crate::common::layout::Wall;
use crate::io::render::ramp;
use crate::io::text::{centred, font, FAMILY};
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The colour bar's top: about the densest packing of disks, π/(2√3) ≈ 0.907.
pub const AREA_FRACTION_MAX: f64 = 0.9;

/// The width of a panel's map, pixels (its height follows the container's aspect).
pub const PLOT_WIDTH: u32 = 320;
const MARGIN: u32 = 12;
const CAPTION: u32 = 34;
const X_LABELS: u32 = 50;
const Y_LABELS: u32 = 62;
const TITLE: u32 = 40;
const COLOUR_BAR: u32 = 150;

/// The maps of one window of snapshots.
pub struct Averages<'a> {
    /// The container's width and height, m.
    pub width: f64,
    pub height: f64,
    /// Cells across and up.
    pub nx: usize,
    pub nz: usize,
    /// Per species: its title and its area fraction per cell (row j from the base, i across:
    /// index j·nx + i).
    pub species: Vec<(String, Vec<f64>)>,
    /// The container's walls in its own frame, m.
    pub walls: &'a [Wall],
    /// The figure's title.
    pub title: String,
}

/// The height of a panel's map, pixels: the container's aspect at [`PLOT_WIDTH`].
fn plot_height(width: f64, height: f64) -> u32 {
    ((PLOT_WIDTH as f64 * height / width.max(1e-12)).round() as u32).clamp(60, 4 * PLOT_WIDTH)
}

/// Pixels of the figure for `species` panels of a `width` × `height` (m) container.
pub fn size(species: usize, width: f64, height: f64) -> (u32, u32) {
    let panel = PLOT_WIDTH + Y_LABELS + 2 * MARGIN;
    let h = plot_height(width, height) + CAPTION + X_LABELS + 2 * MARGIN + TITLE;
    (species.max(1) as u32 * panel + COLOUR_BAR, h)
}

/// Draws the maps into `png` and `svg`.
pub fn draw(a: &Averages, png: &Path, svg: &Path) -> Result<()> {
    let size = size(a.species.len(), a.width, a.height);
    png_and_svg!(png, svg, size, |root| draw_on(&root, a))
}

fn colour(f: f64) -> RGBColor {
    let [r, g, b] = ramp(f / AREA_FRACTION_MAX);
    RGBColor(r, g, b)
}

fn draw_on<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, a: &Averages) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the averaged map: {e}");
    let text = |size: u32| (FAMILY, size).into_font();
    root.fill(&WHITE).map_err(err)?;
    let (top, root) = root.split_vertically(TITLE);
    let (tw, th) = top.dim_in_pixel();
    top.draw(&Text::new(
        a.title.clone(),
        (tw as i32 / 2, th as i32 / 2),
        text(18).color(&BLACK).pos(centred()),
    ))
    .map_err(err)?;
    let (w_mm, h_mm) = (a.width * 1e3, a.height * 1e3);
    let (cw, ch) = (w_mm / a.nx.max(1) as f64, h_mm / a.nz.max(1) as f64);
    let panels_w = root.dim_in_pixel().0 - COLOUR_BAR;
    let (maps, bar) = root.split_horizontally(panels_w);
    let panels = maps.split_evenly((1, a.species.len().max(1)));
    for ((title, frac), area) in a.species.iter().zip(&panels) {
        let mut chart = ChartBuilder::on(area)
            .margin(MARGIN)
            .caption(title, text(18))
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(0.0..w_mm, 0.0..h_mm)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x, mm")
            .y_desc("z above the base, mm")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(text(13))
            .axis_desc_style(text(15))
            .draw()
            .map_err(err)?;
        let cells = (0..a.nz).flat_map(|j| (0..a.nx).map(move |i| (i, j)));
        chart
            .draw_series(cells.filter_map(|(i, j)| {
                let f = frac.get(j * a.nx + i).copied().unwrap_or(0.0);
                (f > 0.0).then(|| {
                    let (x, z) = (i as f64 * cw, j as f64 * ch);
                    Rectangle::new([(x, z), (x + cw, z + ch)], colour(f).filled())
                })
            }))
            .map_err(err)?;
        chart
            .draw_series(a.walls.iter().map(|w| {
                PathElement::new(
                    vec![
                        (w.a[0] as f64 * 1e3, w.a[1] as f64 * 1e3),
                        (w.b[0] as f64 * 1e3, w.b[1] as f64 * 1e3),
                    ],
                    BLACK.stroke_width(2),
                )
            }))
            .map_err(err)?;
    }
    // the colour bar, its scale beside it, as tall as the maps
    let mut chart = ChartBuilder::on(&bar)
        .margin(MARGIN)
        .caption(" ", text(18))
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(0.0..1.0, 0.0..AREA_FRACTION_MAX)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc("area fraction")
        .y_labels(10)
        .y_label_formatter(&|v| format!("{v:.1}"))
        .label_style(text(13))
        .axis_desc_style(text(15))
        .draw()
        .map_err(err)?;
    let steps = 90;
    chart
        .draw_series((0..steps).map(|k| {
            let (f0, f1) = (
                AREA_FRACTION_MAX * k as f64 / steps as f64,
                AREA_FRACTION_MAX * (k + 1) as f64 / steps as f64,
            );
            Rectangle::new([(0.0, f0), (0.4, f1)], colour(0.5 * (f0 + f1)).filled())
        }))
        .map_err(err)?;
    Ok(())
}
