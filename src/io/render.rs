//! Pictures of a run, drawn on the CPU: frames of the bed (filled disks coloured by species,
//! the tracer green with a ring and a trail, the walls where the base has them, a label),
//! optional gas overlays, and `series.png`.

use crate::common::gas::GasParams;
use crate::common::layout::Wall;
use crate::io::output::atomic;
use crate::io::output::Snapshot;
pub use crate::io::shades::{pressure_shade, ramp, sig3, void_shade, Rgb};
use crate::io::text::{text_on_rgb, text_width};
use std::path::Path;

pub const WHITE: Rgb = [255, 255, 255];
pub const BLACK: Rgb = [0, 0, 0];
pub const TRACER: Rgb = [0, 170, 0];
pub const ARROW: Rgb = [90, 90, 90];

/// One shape of a gas overlay, in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GasShape {
    /// A cell's colour (pixels round(x0) ≤ x < round(x1), likewise y).
    Rect {
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
        colour: Rgb,
    },
    /// The gas velocity at a cell's centre: one cell per m/s.
    Arrow { x0: f64, y0: f64, x1: f64, y1: f64 },
}

/// An RGB image.
#[derive(Clone, Debug, PartialEq)]
pub struct Canvas {
    pub w: u32,
    pub h: u32,
    pub px: Vec<Rgb>,
}

impl Canvas {
    pub fn new(w: u32, h: u32, bg: Rgb) -> Canvas {
        Canvas {
            w,
            h,
            px: vec![bg; (w * h) as usize],
        }
    }
    pub fn get(&self, x: u32, y: u32) -> Rgb {
        self.px[(y * self.w + x) as usize]
    }
    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as u32) < self.w && (y as u32) < self.h {
            self.px[(y as u32 * self.w + x as u32) as usize] = c;
        }
    }
    /// A filled disk (pixel centres within r of the centre).
    pub fn disk(&mut self, cx: f64, cy: f64, r: f64, c: Rgb) {
        for y in (cy - r).floor() as i64..=(cy + r).ceil() as i64 {
            for x in (cx - r).floor() as i64..=(cx + r).ceil() as i64 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r {
                    self.set(x, y, c);
                }
            }
        }
    }
    /// A ring of the given thickness at radius r.
    pub fn ring(&mut self, cx: f64, cy: f64, r: f64, thick: f64, c: Rgb) {
        let ro = r + thick / 2.0;
        for y in (cy - ro).floor() as i64..=(cy + ro).ceil() as i64 {
            for x in (cx - ro).floor() as i64..=(cx + ro).ceil() as i64 {
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                if (d - r).abs() <= thick / 2.0 {
                    self.set(x, y, c);
                }
            }
        }
    }
    /// A line of the given thickness.
    pub fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, thick: f64, c: Rgb) {
        let len = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt().max(1e-9);
        let steps = (len * 2.0).ceil() as usize + 1;
        for k in 0..=steps {
            let s = k as f64 / steps as f64;
            self.disk(x0 + s * (x1 - x0), y0 + s * (y1 - y0), thick / 2.0, c);
        }
    }
    /// A filled rectangle, pixel corners inclusive–exclusive.
    pub fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: Rgb) {
        for y in y0.round() as i64..y1.round() as i64 {
            for x in x0.round() as i64..x1.round() as i64 {
                self.set(x, y, c);
            }
        }
    }
    /// Text in the shipped DejaVu Sans, `px` pixels high, its top-left corner at (x, y). The
    /// font is compiled in and read by a test, so it cannot fail to load; were it to, the
    /// frame would come without its text.
    pub fn text(&mut self, x: f64, y: f64, s: &str, px: f64, c: Rgb) {
        let size = (self.w, self.h);
        let at = (x.round() as i32, y.round() as i32);
        let _ = text_on_rgb(self.px.as_flattened_mut(), size, at, s, px, c);
    }
    pub fn write_png(&self, path: &Path) -> std::io::Result<()> {
        let img = image::RgbImage::from_fn(self.w, self.h, |x, y| image::Rgb(self.get(x, y)));
        atomic(path, |out| {
            img.write_to(out, image::ImageFormat::Png)
                .map_err(std::io::Error::other)
        })
    }
    pub fn to_rgba(&self) -> image::RgbaImage {
        image::RgbaImage::from_fn(self.w, self.h, |x, y| {
            let [r, g, b] = self.get(x, y);
            image::Rgba([r, g, b, 255])
        })
    }
}

/// What a frame needs of the run besides its snapshot.
#[derive(Clone, Debug)]
pub struct Scene {
    pub width: f64,
    pub height: f64,
    pub walls: Vec<Wall>,
    pub colours: Vec<Rgb>,
    /// The species' names, as the key writes them (in the order of `colours`).
    pub names: Vec<String>,
    /// The gas overlay drawn under the particles (its colour bar a row of the key).
    pub overlay: Overlay,
    /// Whether the gas velocity arrows are drawn (their scale a row of the key).
    pub arrows: bool,
    pub frequency: f64,
    pub gamma: f64,
    pub amplitude: f64,
    pub tracer: bool,
    /// Pixels per metre.
    pub scale: f64,
}

/// A gas overlay drawn under the particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Overlay {
    None,
    VoidFraction,
    Pressure,
}

pub struct GasFrame<'a> {
    pub g: &'a GasParams,
    /// Per cell: (eps, p, ux, uz).
    pub cells: &'a [[f32; 4]],
}

impl Scene {
    const MARGIN: f64 = 10.0;
    /// The largest size of a frame, pixels a side (what every GPU can draw).
    pub const MAX_SIDE: u32 = 8192;
    pub fn size(&self) -> (u32, u32) {
        let w = self.width * self.scale + 2.0 * Self::MARGIN;
        let h = (self.height + 2.0 * self.amplitude) * self.scale
            + 2.0 * Self::MARGIN
            + self.label_h()
            + self.bar_h()
            + self.key_h();
        (w.ceil() as u32, h.ceil() as u32)
    }
    /// Pixel of a lab-frame point.
    pub fn to_px(&self, x: f64, z: f64) -> (f64, f64) {
        let (_, h) = self.size();
        (
            Self::MARGIN + x * self.scale,
            h as f64
                - Self::MARGIN
                - self.key_h()
                - self.bar_h()
                - (z + self.amplitude) * self.scale,
        )
    }
    /// The scale bar: its length in mm (1, 2 or 5 times a power of ten, the longest within a
    /// fifth of the container's width) and in pixels.
    pub fn scale_bar(&self) -> (f64, f64) {
        let fifth_mm = self.width * 1e3 / 5.0 * (1.0 + 1e-6);
        let mut best = 1e-3;
        for e in -3..=4 {
            for m in [1.0, 2.0, 5.0] {
                let mm = m * 10f64.powi(e);
                if mm <= fifth_mm {
                    best = mm;
                }
            }
        }
        (best, best * 1e-3 * self.scale)
    }
    /// The label's text size, pixels: smaller in narrow frames.
    fn text_px(&self) -> f64 {
        ((self.width * self.scale + 2.0 * Self::MARGIN) / 34.0)
            .clamp(10.0, 48.0)
            .round()
    }
    /// The strip above the container holding the label, pixels.
    fn label_h(&self) -> f64 {
        (1.7 * self.text_px()).ceil()
    }
    /// The strip below it holding the scale bar, pixels.
    fn bar_h(&self) -> f64 {
        (1.6 * self.text_px()).ceil()
    }
    /// The rows of the key under the scale bar: the species, the overlay's colour bar, the
    /// arrows' scale.
    pub fn key_rows(&self) -> usize {
        1 + (self.overlay != Overlay::None) as usize + self.arrows as usize
    }
    /// The key's height, pixels.
    fn key_h(&self) -> f64 {
        self.key_rows() as f64 * self.bar_h()
    }

    /// The overlay's shapes: every cell's colour, then the arrows.
    pub fn gas_cells(&self, gf: &GasFrame, base: f64) -> Vec<GasShape> {
        let (overlay, arrows) = (self.overlay, self.arrows);
        let (nx, nz) = (gf.g.nx as usize, gf.g.nz as usize);
        let (hx, hz) = (gf.g.h[0] as f64, gf.g.h[1] as f64);
        let pmax = pressure_range(gf);
        let mut out = Vec::new();
        for (pass, want) in [(0, overlay != Overlay::None), (1, arrows)] {
            if !want {
                continue;
            }
            for j in 0..nz {
                for i in 0..nx {
                    let v = gf.cells[j * nx + i];
                    let (x0, y0) = self.to_px(i as f64 * hx, base + (j + 1) as f64 * hz);
                    let (x1, y1) = self.to_px((i + 1) as f64 * hx, base + j as f64 * hz);
                    if pass == 0 {
                        let colour = match overlay {
                            Overlay::VoidFraction => void_shade(v[0] as f64),
                            _ => pressure_shade(v[1] as f64 / pmax),
                        };
                        out.push(GasShape::Rect {
                            x0,
                            y0,
                            x1,
                            y1,
                            colour,
                        });
                    } else {
                        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
                        let (ax, ay) = (
                            v[2] as f64 * hx * self.scale,
                            -(v[3] as f64) * hz * self.scale,
                        );
                        out.push(GasShape::Arrow {
                            x0: cx,
                            y0: cy,
                            x1: cx + ax,
                            y1: cy + ay,
                        });
                    }
                }
            }
        }
        out
    }

    /// One frame: overlay, walls at the base's position, particles, tracer with its trail
    /// (container-frame points, oldest first, drawn where the container is now), label.
    pub fn frame(&self, snap: &Snapshot, trail: &[[f64; 2]], gas: Option<&GasFrame>) -> Canvas {
        let (w, h) = self.size();
        let mut c = Canvas::new(w, h, WHITE);
        let base = snap.base_z;
        if let Some(gf) = gas {
            for cell in self.gas_cells(gf, base) {
                match cell {
                    GasShape::Rect {
                        x0,
                        y0,
                        x1,
                        y1,
                        colour,
                    } => c.rect(x0, y0, x1, y1, colour),
                    GasShape::Arrow { x0, y0, x1, y1 } => c.line(x0, y0, x1, y1, 1.0, ARROW),
                }
            }
        }
        for wall in &self.walls {
            let (x0, y0) = self.to_px(wall.a[0] as f64, wall.a[1] as f64 + base);
            let (x1, y1) = self.to_px(wall.b[0] as f64, wall.b[1] as f64 + base);
            c.line(x0, y0, x1, y1, 2.0, BLACK);
        }
        for (k, q) in snap.particles.iter().enumerate() {
            let ctr = q.centre();
            let (x, y) = self.to_px(ctr[0], ctr[1]);
            let r = q.radius as f64 * self.scale;
            if k == 0 && self.tracer {
                continue;
            }
            let col = self
                .colours
                .get(q.species as usize)
                .copied()
                .unwrap_or([128, 128, 128]);
            c.disk(x, y, r, col);
        }
        if self.tracer {
            for w2 in trail.windows(2) {
                let (x0, y0) = self.to_px(w2[0][0], w2[0][1] + base);
                let (x1, y1) = self.to_px(w2[1][0], w2[1][1] + base);
                c.line(x0, y0, x1, y1, 1.5, TRACER);
            }
            if let Some(q) = snap.particles.first() {
                let ctr = q.centre();
                let (x, y) = self.to_px(ctr[0], ctr[1]);
                let r = q.radius as f64 * self.scale;
                c.disk(x, y, r, TRACER);
                c.ring(x, y, r + 1.5, 1.5, BLACK);
            }
        }
        self.label(&mut c, snap, gas);
        c
    }

    /// The label (t, f and Γ, above the container), the scale bar in mm (below it) and the
    /// key (below that: each species' colour and name, the tracer; with the gas the
    /// overlay's colour bar with its quantity, unit and sign, and the arrows' scale), in the
    /// shipped font.
    pub fn label(&self, c: &mut Canvas, snap: &Snapshot, gas: Option<&GasFrame>) {
        let label = format!(
            "t = {:.3} s     f = {} Hz     Γ = {:.2}",
            snap.t, self.frequency, self.gamma
        );
        let px = self.text_px();
        c.text(Self::MARGIN, (self.label_h() - px) / 2.0, &label, px, BLACK);
        let (mm, len) = self.scale_bar();
        let y = c.h as f64 - Self::MARGIN - self.key_h() - self.bar_h() / 2.0;
        let x0 = Self::MARGIN;
        // the bar and its end ticks, as thick as the text's strokes
        let t = (px / 8.0).round().max(2.0);
        c.rect(x0, y - t / 2.0, x0 + len, y + t / 2.0, BLACK);
        c.rect(x0, y - px / 3.0, x0 + t, y + px / 3.0, BLACK);
        c.rect(x0 + len - t, y - px / 3.0, x0 + len, y + px / 3.0, BLACK);
        let text = if mm >= 1.0 {
            format!("{mm} mm")
        } else {
            format!("{:.0} µm", mm * 1e3)
        };
        c.text(x0 + len + px / 2.0, y - px / 2.0 - 1.0, &text, px, BLACK);
        self.key(c, gas);
    }

    /// The centre line of the key's row `row` (0: the species), pixels from the top.
    pub fn key_row_y(&self, row: usize) -> f64 {
        let (_, h) = self.size();
        h as f64 - Self::MARGIN - self.key_h() + (row as f64 + 0.5) * self.bar_h()
    }

    /// The overlay's colour bar: its left and right ends, pixels across (the key's second
    /// row, [`Scene::key_row_y`] 1), after the quantity's name and the bar's low end.
    pub fn colour_bar_span(&self, gf: &GasFrame, overlay: Overlay) -> (f64, f64) {
        let px = self.text_px();
        let (w, _) = self.size();
        let (label, ends) = overlay_key(gf, overlay);
        let left = Self::MARGIN + text_width(label, px) + 0.8 * px + text_width(&ends[0], px);
        let left = left + 0.3 * px;
        let room = w as f64 - Self::MARGIN - 0.3 * px - text_width(&ends[1], px) - left;
        (left, left + room.min(0.3 * w as f64).max(3.0 * px))
    }

    fn key(&self, c: &mut Canvas, gas: Option<&GasFrame>) {
        let px = self.text_px();
        let y = self.key_row_y(0);
        let r = 0.4 * px;
        let mut x = Self::MARGIN;
        let mut entry = |c: &mut Canvas, colour: Rgb, ring: bool, name: &str| {
            c.disk(x + r, y, r, colour);
            if ring {
                c.ring(x + r, y, r + 1.0, 1.5, BLACK);
            }
            x += 2.0 * r + 0.4 * px;
            c.text(x, y - px / 2.0 - 1.0, name, px, BLACK);
            x += text_width(name, px) + 1.2 * px;
        };
        for (k, colour) in self.colours.iter().enumerate() {
            let name = self.names.get(k).map_or("", String::as_str);
            entry(c, *colour, false, name);
        }
        if self.tracer {
            entry(c, TRACER, true, "tracer (its path: the green line)");
        }
        let Some(gf) = gas else {
            return;
        };
        let mut row = 1;
        let overlay = self.overlay;
        if overlay != Overlay::None {
            let y = self.key_row_y(row);
            row += 1;
            let x = Self::MARGIN;
            let (label, ends) = overlay_key(gf, overlay);
            c.text(x, y - px / 2.0 - 1.0, label, px, BLACK);
            let (b0, b1) = self.colour_bar_span(gf, overlay);
            let lw = text_width(&ends[0], px);
            c.text(b0 - lw - 0.3 * px, y - px / 2.0 - 1.0, &ends[0], px, BLACK);
            let steps = (b1 - b0).round().max(1.0) as i64;
            for k in 0..steps {
                let s = (k as f64 + 0.5) / steps as f64;
                let colour = match overlay {
                    Overlay::Pressure => pressure_shade(2.0 * s - 1.0),
                    _ => void_shade(0.3 + 0.7 * s),
                };
                let xs = b0 + k as f64;
                c.rect(xs, y - px / 2.5, xs + 1.0, y + px / 2.5, colour);
            }
            // the bar's frame, so that its white end reads as part of it
            for (xa, xb, ya, yb) in [
                (b0 - 1.0, b1 + 1.0, y - px / 2.5 - 1.0, y - px / 2.5),
                (b0 - 1.0, b1 + 1.0, y + px / 2.5, y + px / 2.5 + 1.0),
                (b0 - 1.0, b0, y - px / 2.5, y + px / 2.5),
                (b1, b1 + 1.0, y - px / 2.5, y + px / 2.5),
            ] {
                c.rect(xa, ya, xb, yb, BLACK);
            }
            c.text(b1 + 0.3 * px, y - px / 2.0 - 1.0, &ends[1], px, BLACK);
        }
        if self.arrows {
            let y = self.key_row_y(row);
            let text = format!(
                "arrows: gas velocity, {} mm long per m/s",
                sig3(gf.g.h[0] as f64 * 1e3)
            );
            c.text(Self::MARGIN, y - px / 2.0 - 1.0, &text, px, BLACK);
        }
    }
}

/// The overlay's key: what its colour bar shows, with its unit and its zero, and the bar's
/// two ends.
pub fn overlay_key(gf: &GasFrame, overlay: Overlay) -> (&'static str, [String; 2]) {
    let ends = match overlay {
        Overlay::Pressure => {
            let p = pressure_range(gf);
            [format!("−{}", sig3(p)), format!("+{}", sig3(p))]
        }
        _ => ["≤ 0.3".to_string(), "1".to_string()],
    };
    (overlay_label(overlay, gf.g.lid), ends)
}

/// What the overlay's colour bar shows, with its unit and its zero (`lid`: the container
/// is closed on top, the gauge is then the mean).
pub fn overlay_label(overlay: Overlay, lid: u32) -> &'static str {
    match (overlay, lid) {
        (Overlay::VoidFraction, _) => "void fraction ε (1: no particles)",
        (Overlay::Pressure, 0) => "gas pressure, Pa (0: open top)",
        (Overlay::Pressure, _) => "gas pressure, Pa (0: mean under lid)",
        (Overlay::None, _) => "",
    }
}

/// The largest |p| of a gas frame, Pa: the pressure overlay's scale.
pub fn pressure_range(gf: &GasFrame) -> f64 {
    gf.cells.iter().map(|v| v[1].abs()).fold(1e-9f32, f32::max) as f64
}
