//! Text in the shipped font (DejaVu Sans, in assets/fonts under its licence), so that every
//! machine draws the same letters: frames, plots and maps all write with it.

use anyhow::{anyhow, Result};
use plotters::prelude::*;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// The family name the shipped font is registered under.
pub(crate) const FAMILY: &str = "vibrobed-sans";

/// Registers the shipped font with plotters (once).
pub(crate) fn font() -> Result<()> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(anyhow!("the shipped font DejaVu Sans could not be read"))
    }
}

/// Writes `text` in the shipped font, `px` pixels high, onto an RGB image (`buf`, 3 bytes a
/// pixel, `size` pixels), its top-left corner at `at`.
pub(crate) fn text_on_rgb(
    buf: &mut [u8],
    size: (u32, u32),
    at: (i32, i32),
    text: &str,
    px: f64,
    colour: [u8; 3],
) -> Result<()> {
    font()?;
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
    let style = (FAMILY, px)
        .into_font()
        .color(&RGBColor(colour[0], colour[1], colour[2]));
    root.draw_text(text, &style, at)
        .map_err(|e| anyhow!("drawing the text {text:?}: {e}"))?;
    root.present()
        .map_err(|e| anyhow!("drawing the text {text:?}: {e}"))
}

/// The width of `text` in the shipped font, `px` pixels high, in pixels (0 were the font
/// unreadable, as [`text_on_rgb`] would then draw nothing).
pub(crate) fn text_width(text: &str, px: f64) -> f64 {
    if font().is_err() {
        return 0.0;
    }
    (FAMILY, px)
        .into_font()
        .box_size(text)
        .map_or(0.0, |(w, _)| w as f64)
}

/// A text anchor at the text's centre, across and up.
pub(crate) fn centred() -> plotters::style::text_anchor::Pos {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    Pos::new(HPos::Center, VPos::Center)
}
