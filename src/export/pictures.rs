//! `vibrobed render`: frames, the animation, the time-averaged pictures, series.png.

use super::*;

/// The scene of a run's frames, `scale` pixels per metre.
pub fn scene(model: &Model, scale: f64) -> Scene {
    let s = &model.scenario;
    Scene {
        width: s.container.width,
        height: s.container.height,
        walls: model.walls.clone(),
        colours: s
            .species
            .iter()
            .map(|sp| parse_colour(&sp.colour).unwrap_or([128, 128, 128]))
            .collect(),
        frequency: s.vibration.frequency,
        gamma: model.gamma,
        amplitude: model.amplitude,
        tracer: s.tracer.is_some(),
        scale,
    }
}

#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    /// Pixels per metre; 0 picks about 600 pixels across.
    pub scale: f64,
    pub overlay: Overlay,
    pub arrows: bool,
    /// Snapshots of tracer trail.
    pub trail: usize,
    /// Snapshots per time-averaged picture.
    pub average: usize,
    /// Draw with a wgpu render pass when there is an adapter (the gas overlays are drawn on
    /// the CPU either way); otherwise, or when false, the CPU rasteriser.
    pub gpu: bool,
}

/// Renders every snapshot to `frames/frame-NNNNNN.png`, the animation `animation.gif`
/// (and `animation.mp4` when ffmpeg is on the PATH), and `series.png`. Returns the frame count.
pub fn render(dir: &Path, opts: &RenderOptions) -> Result<usize> {
    if !(opts.scale.is_finite() && opts.scale >= 0.0) {
        bail!(
            "--scale = {}: give a positive number of pixels per metre (0: about 600 pixels across)",
            opts.scale
        );
    }
    let model = run_model(dir)?;
    if model.gas.is_none() && (opts.overlay != Overlay::None || opts.arrows) {
        bail!(
            "{}: the run has no gas (a vacuum scenario), so there is nothing for {} to draw",
            dir.display(),
            if opts.arrows { "--arrows" } else { "--overlay" }
        );
    }
    let scale = if opts.scale > 0.0 {
        opts.scale
    } else {
        600.0 / model.scenario.container.width.max(1e-9)
    };
    let sc = scene(&model, scale.min(4.0e5));
    let frames_dir = dir.join("frames");
    std::fs::create_dir_all(&frames_dir)?;
    let files = snapshot_files(dir)?;
    let mut trail: Vec<[f64; 2]> = Vec::new();
    let mut gif_frames = Vec::new();
    let ctx = if opts.gpu {
        crate::gpu::GpuContext::open(None).ok()
    } else {
        None
    };
    for (k, (snap_path, gas_path)) in files.iter().enumerate() {
        if crate::run::interrupted() {
            crate::run::kept(format!("{k} frames in {}", frames_dir.display()));
            bail!(crate::run::Interrupted);
        }
        let snap = Snapshot::read(snap_path).map_err(anyhow::Error::msg)?;
        if let Some(q) = snap.particles.first() {
            // the trail in the container's frame: the path relative to the walls
            let c = q.centre();
            trail.push([c[0], c[1] - snap.base_z]);
            if trail.len() > opts.trail.max(1) {
                trail.remove(0);
            }
        }
        let cells = match (gas_path, model.gas) {
            (Some(p), Some(_)) => Some(read_gas_grid(p)?),
            _ => None,
        };
        let g: Option<GasParams> = model.gas;
        let gas = match (&cells, &g) {
            (Some(c), Some(g)) if opts.overlay != Overlay::None || opts.arrows => {
                Some(GasFrame { g, cells: c })
            }
            _ => None,
        };
        let canvas = match &ctx {
            Some(ctx) => crate::gpu::draw::frame(
                ctx,
                &sc,
                &snap,
                &trail,
                gas.as_ref().map(|gf| (gf, opts.overlay, opts.arrows)),
            ),
            None => sc.frame(
                &snap,
                &trail,
                gas.as_ref().map(|gf| (gf, opts.overlay, opts.arrows)),
            ),
        };
        canvas.write_png(&frames_dir.join(format!("frame-{k:06}.png")))?;
        gif_frames.push(canvas.to_rgba());
    }
    write_gif(&dir.join("animation.gif"), gif_frames)?;
    if std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok()
    {
        let _ = std::process::Command::new("ffmpeg")
            .args(["-y", "-loglevel", "error", "-framerate", "10", "-i"])
            .arg(frames_dir.join("frame-%06d.png"))
            .args([
                "-pix_fmt",
                "yuv420p",
                "-vf",
                "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            ])
            .arg(dir.join("animation.mp4"))
            .status();
    }
    plot_series(dir)?;
    render_averages(dir, opts.average, 0.0)?;
    Ok(files.len())
}

/// Time-averaged pictures, as in the seed's figures: over each window of `window` snapshots,
/// the area fraction each species covers in cells of about two diameters, one panel per
/// species (blue 0 → red at the densest packing), to `averaged/average-NNNNNN.png`.
/// Returns the number of pictures.
pub fn render_averages(dir: &Path, window: usize, scale: f64) -> Result<usize> {
    let model = run_model(dir)?;
    let s = &model.scenario;
    let d = model.d_max();
    let (w, h) = (s.container.width, s.container.height);
    let (nx, nz) = (
        ((w / (2.0 * d)).round() as usize).max(1),
        ((h / (2.0 * d)).round() as usize).max(1),
    );
    let (cw, ch) = (w / nx as f64, h / nz as f64);
    let ns = s.species.len();
    let out = dir.join("averaged");
    std::fs::create_dir_all(&out)?;
    let files = snapshot_files(dir)?;
    let scale = if scale > 0.0 {
        scale
    } else {
        300.0 / w.max(1e-9)
    };
    let mut pictures = 0;
    for (k, chunk) in files.chunks(window.max(1)).enumerate() {
        let mut area = vec![0.0f64; ns * nx * nz];
        for (snap_path, _) in chunk {
            let snap = Snapshot::read(snap_path).map_err(anyhow::Error::msg)?;
            for q in &snap.particles {
                let c = q.centre();
                let (x, z) = (c[0], c[1] - snap.base_z);
                let i = ((x / cw).floor().max(0.0) as usize).min(nx - 1);
                let j = ((z / ch).floor().max(0.0) as usize).min(nz - 1);
                area[(q.species as usize * nz + j) * nx + i] +=
                    std::f64::consts::PI * (q.radius as f64).powi(2);
            }
        }
        let norm = chunk.len() as f64 * cw * ch * 0.85;
        let (pw, ph) = ((w * scale).ceil() as u32, (h * scale).ceil() as u32);
        let mut c =
            crate::render::Canvas::new(ns as u32 * (pw + 10) + 10, ph + 40, crate::render::WHITE);
        for sp in 0..ns {
            let x0 = 10.0 + sp as f64 * (pw as f64 + 10.0);
            for j in 0..nz {
                for i in 0..nx {
                    let f = area[(sp * nz + j) * nx + i] / norm;
                    if f > 0.0 {
                        let (px0, px1) =
                            (x0 + i as f64 * cw * scale, x0 + (i + 1) as f64 * cw * scale);
                        let (py0, py1) = (
                            30.0 + (nz - 1 - j) as f64 * ch * scale,
                            30.0 + (nz - j) as f64 * ch * scale,
                        );
                        c.rect(px0, py0, px1, py1, crate::render::ramp(f));
                    }
                }
            }
            c.line(x0, 30.0, x0, 30.0 + ph as f64, 1.0, crate::render::BLACK);
            c.line(
                x0 + pw as f64,
                30.0,
                x0 + pw as f64,
                30.0 + ph as f64,
                1.0,
                crate::render::BLACK,
            );
            c.line(
                x0,
                30.0 + ph as f64,
                x0 + pw as f64,
                30.0 + ph as f64,
                1.0,
                crate::render::BLACK,
            );
            let name: String = s.species[sp]
                .name
                .chars()
                .filter(|ch| ch.is_ascii_lowercase())
                .collect();
            c.text(x0 as i64, 8, &name, 2, crate::render::BLACK);
        }
        c.write_png(&out.join(format!("average-{k:06}.png")))?;
        pictures += 1;
    }
    Ok(pictures)
}

pub(crate) fn write_gif(path: &Path, frames: Vec<image::RgbaImage>) -> Result<()> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut enc = GifEncoder::new_with_speed(file, 10);
    enc.set_repeat(Repeat::Infinite)?;
    for f in frames {
        enc.encode_frame(image::Frame::from_parts(
            f,
            0,
            0,
            image::Delay::from_numer_denom_ms(100, 1),
        ))?;
    }
    Ok(())
}

/// `series.png` and `series.svg` from `series.csv`: the segregation index (with its zero line
/// and the seed's mixed band), the bed height and, with air, the pressure under the bed,
/// sharing one time axis.
pub fn plot_series(dir: &Path) -> Result<()> {
    if !dir.join("series.csv").exists() {
        eprintln!(
            "note: {} has no series.csv (the run wrote none), so no series.png",
            dir.display()
        );
        return Ok(());
    }
    let table = crate::output::SeriesTable::read(dir)
        .with_context(|| format!("cannot read {}", dir.join("series.csv").display()))?;
    let series = |name: &str| -> Vec<f64> { table.column(name).unwrap_or_default() };
    let t = series("t");
    let delta = series("segregation_index");
    let height: Vec<f64> = series("bed_height").iter().map(|h| 1e3 * h).collect();
    let pressure = series("pressure_under_bed");
    let band = super::plots::MIXED_BAND;
    let mixed = format!("mixed, |Δ| ≤ {band}");
    let mut panels = vec![
        super::plots::Panel {
            label: "segregation index Δ",
            values: &delta,
            zero_line: true,
            band: Some((-band, band, &mixed)),
        },
        super::plots::Panel {
            label: "bed height, mm",
            values: &height,
            zero_line: false,
            band: None,
        },
    ];
    // in vacuum the pressure column is empty or zero: no panel
    if pressure.iter().any(|p| p.is_finite() && *p != 0.0) {
        panels.push(super::plots::Panel {
            label: "pressure under the bed, Pa",
            values: &pressure,
            zero_line: true,
            band: None,
        });
    }
    // the scenario's description, else the folder's name
    let title = std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|j| j["scenario"]["description"].as_str().map(String::from))
        .or_else(|| dir.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_default();
    super::plots::series(
        &t,
        &panels,
        &title,
        &dir.join("series.png"),
        &dir.join("series.svg"),
    )?;
    Ok(())
}
