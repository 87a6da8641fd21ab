//! Plots with ticks and labelled axes, as PNG and SVG, drawn with plotters in DejaVu Sans
//! (shipped in assets/fonts under its licence, so that every machine draws the same text).

use crate::io::text::{centred, font, FAMILY};
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Draws a figure (`draw` on the drawing area `root`, any backend) into `png` and `svg` of
/// `size` pixels, in the shipped font: a macro, as the drawing is generic over the backend.
macro_rules! png_and_svg {
    ($png:expr, $svg:expr, $size:expr, |$root:ident| $draw:expr) => {{
        font()?;
        {
            let $root = BitMapBackend::new($png, $size).into_drawing_area();
            $draw?;
            $root
                .present()
                .map_err(|e| anyhow!("cannot write {}: {e}", $png.display()))?;
        }
        let $root = SVGBackend::new($svg, $size).into_drawing_area();
        $draw?;
        $root
            .present()
            .map_err(|e| anyhow!("cannot write {}: {e}", $svg.display()))?;
        Ok(())
    }};
}
pub(crate) use png_and_svg;

/// The band of the segregation index the seed calls mixed: |Δ| ≤ this.
pub const MIXED_BAND: f64 = 0.05;

/// One panel of a series plot: a column against t.
pub struct Panel<'a> {
    /// The y axis's label, with its unit.
    pub label: &'a str,
    pub values: &'a [f64],
    /// Draw the line y = 0.
    pub zero_line: bool,
    /// A shaded band (low, high, legend).
    pub band: Option<(f64, f64, &'a str)>,
}

/// Pixels of the series plot: width, and height per panel.
pub const SERIES_SIZE: (u32, u32) = (1000, 260);

/// The series plot: panels sharing one time axis in s, as `stem.png` and `stem.svg`.
pub fn series(t: &[f64], panels: &[Panel], title: &str, png: &Path, svg: &Path) -> Result<()> {
    let size = (SERIES_SIZE.0, SERIES_SIZE.1 * panels.len().max(1) as u32);
    png_and_svg!(png, svg, size, |root| draw_series(&root, t, panels, title))
}

/// The range a panel's axis spans: its finite values with 5 % on each side (and the band).
fn span(values: &[f64], band: Option<(f64, f64, &str)>) -> (f64, f64) {
    let (mut lo, mut hi) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if let Some((a, b, _)) = band {
        lo = lo.min(a);
        hi = hi.max(b);
    }
    if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
        let mid = if lo.is_finite() { lo } else { 0.0 };
        let half = if mid == 0.0 { 1.0 } else { mid.abs() * 0.1 };
        return (mid - half, mid + half);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn draw_series<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    t: &[f64],
    panels: &[Panel],
    title: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the series plot: {e}");
    root.fill(&WHITE).map_err(err)?;
    let (t0, t1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0),
    );
    let t1 = if t1 > t0 { t1 } else { t0 + 1e-3 };
    let areas = root.split_evenly((panels.len().max(1), 1));
    let text = |size: u32| (FAMILY, size).into_font();
    for (k, (panel, area)) in panels.iter().zip(&areas).enumerate() {
        let last = k + 1 == panels.len();
        let (lo, hi) = span(panel.values, panel.band);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .caption(
                if k == 0 { title } else { "" },
                text(if k == 0 { 20 } else { 1 }),
            )
            .x_label_area_size(if last { 48 } else { 24 })
            .y_label_area_size(96)
            .build_cartesian_2d(t0..t1, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(if last {
                "t, s (0: the shaking starts)"
            } else {
                ""
            })
            .y_desc(panel.label)
            .label_style(text(14))
            .axis_desc_style(text(16))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        if let Some((a, b, name)) = panel.band {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(t0, a), (t1, b)],
                    RGBColor(200, 230, 200).mix(0.6).filled(),
                )))
                .map_err(err)?
                .label(name)
                .legend(|(x, y)| {
                    Rectangle::new(
                        [(x, y - 6), (x + 16, y + 6)],
                        RGBColor(200, 230, 200).filled(),
                    )
                });
        }
        if panel.zero_line {
            chart
                .draw_series(LineSeries::new(
                    [(t0, 0.0), (t1, 0.0)],
                    BLACK.stroke_width(1),
                ))
                .map_err(err)?;
        }
        let points = t
            .iter()
            .zip(panel.values)
            .filter(|(_, v)| v.is_finite())
            .map(|(&a, &b)| (a, b));
        chart
            .draw_series(LineSeries::new(
                points,
                RGBColor(200, 40, 30).stroke_width(2),
            ))
            .map_err(err)?;
        if panel.band.is_some() {
            chart
                .configure_series_labels()
                .label_font(text(14))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(err)?;
        }
    }
    Ok(())
}

/// One point of the phase map: (f, Γ), its colour and the text written in it.
pub struct MapPoint {
    pub f: f64,
    pub gamma: f64,
    pub colour: [u8; 3],
    pub text: String,
}

/// Pixels of the phase map.
pub const MAP_SIZE: (u32, u32) = (900, 640);

/// The phase diagram as an (f, Γ) map: a square per point in its state's colour with its
/// text, axes in Hz and Γ with ticks, and a legend of the states; as `png` and `svg`.
pub fn phase_map(
    points: &[MapPoint],
    legend: &[(&str, [u8; 3])],
    title: &str,
    png: &Path,
    svg: &Path,
) -> Result<()> {
    png_and_svg!(png, svg, MAP_SIZE, |root| draw_map(
        &root, points, legend, title
    ))
}

/// The smallest gap between distinct values (the grid's step), or a tenth of the value.
fn step(values: &mut Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values.dedup();
    let gap = values
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    if gap.is_finite() && gap > 0.0 {
        gap
    } else {
        values.first().map_or(1.0, |v| (0.1 * v.abs()).max(1e-3))
    }
}

fn draw_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    points: &[MapPoint],
    legend: &[(&str, [u8; 3])],
    title: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the phase diagram: {e}");
    root.fill(&WHITE).map_err(err)?;
    let text = |size: u32| (FAMILY, size).into_font();
    let mut fs: Vec<f64> = points.iter().map(|p| p.f).collect();
    let mut gs: Vec<f64> = points.iter().map(|p| p.gamma).collect();
    let (df, dg) = (step(&mut fs), step(&mut gs));
    let (f0, f1) = (
        fs.first().copied().unwrap_or(0.0),
        fs.last().copied().unwrap_or(1.0),
    );
    let (g0, g1) = (
        gs.first().copied().unwrap_or(0.0),
        gs.last().copied().unwrap_or(1.0),
    );
    // the map on the left, the legend in a column on the right
    let (map, side) = root.split_horizontally(MAP_SIZE.0 as i32 - 200);
    let mut chart = ChartBuilder::on(&map)
        .margin(16)
        .caption(title, text(20))
        .x_label_area_size(52)
        .y_label_area_size(64)
        .build_cartesian_2d(f0 - 0.6 * df..f1 + 0.6 * df, g0 - 0.6 * dg..g1 + 0.6 * dg)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("frequency f, Hz")
        .y_desc("Γ = A ω² / g")
        .label_style(text(14))
        .axis_desc_style(text(16))
        .draw()
        .map_err(err)?;
    let colour = |c: [u8; 3]| RGBColor(c[0], c[1], c[2]);
    chart
        .draw_series(points.iter().map(|p| {
            Rectangle::new(
                [
                    (p.f - 0.45 * df, p.gamma - 0.45 * dg),
                    (p.f + 0.45 * df, p.gamma + 0.45 * dg),
                ],
                colour(p.colour).filled(),
            )
        }))
        .map_err(err)?;
    chart
        .draw_series(points.iter().map(|p| {
            Text::new(
                p.text.clone(),
                (p.f, p.gamma),
                text(15).color(&BLACK).pos(centred()),
            )
        }))
        .map_err(err)?;
    side.draw(&Text::new("majority state", (10, 60), text(16)))
        .map_err(err)?;
    side.draw(&Text::new("(a tie: the first listed)", (10, 76), text(12)))
        .map_err(err)?;
    for (k, (name, c)) in legend.iter().enumerate() {
        let y = 90 + 28 * k as i32;
        side.draw(&Rectangle::new(
            [(10, y), (28, y + 18)],
            colour(*c).filled(),
        ))
        .map_err(err)?;
        side.draw(&Text::new(name.to_string(), (36, y + 2), text(14)))
            .map_err(err)?;
    }
    let y = 100 + 28 * legend.len() as i32;
    for (k, line) in ["n/R in a square: n of its", "R replicas in that state"]
        .iter()
        .enumerate()
    {
        side.draw(&Text::new(
            line.to_string(),
            (10, y + 20 * k as i32),
            text(13),
        ))
        .map_err(err)?;
    }
    Ok(())
}
