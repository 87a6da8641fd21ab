//! `vibrobed render`: frames, the animation, the time-averaged pictures, series.png.

use super::*;
use crate::common::stop::interrupted;
use crate::common::stop::kept;
use crate::common::stop::Interrupted;
use crate::host::gpu::open;
use crate::io::draw;
use crate::io::output::SeriesTable;
use crate::sim::backend::Backend;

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
        names: s.species.iter().map(|sp| sp.name.clone()).collect(),
        overlay: Overlay::None,
        arrows: false,
        frequency: s.vibration.frequency,
        gamma: model.gamma,
        amplitude: model.amplitude,
        tracer: s.tracer.is_some(),
        scale,
    }
}

/// The smallest particle is at least this many pixels across in a frame drawn at the
/// default scale.
pub const MIN_PARTICLE_PX: f64 = 10.0;

/// The frames' default scale, pixels per metre: the smallest particle [`MIN_PARTICLE_PX`]
/// across and the container at least 600 px across, unless that makes a frame larger than
/// [`Scene::MAX_SIDE`] a side (then the largest that fits, in tenths of a px/mm).
pub fn frame_scale(model: &Model) -> f64 {
    let s = &model.scenario;
    let d_min = s
        .species
        .iter()
        .map(|x| x.diameter)
        .fold(f64::INFINITY, f64::min);
    let want = (MIN_PARTICLE_PX / d_min).max(600.0 / s.container.width);
    largest_fitting(model, want)
}

/// Whether frames at `scale` pixels per metre are at most [`Scene::MAX_SIDE`] a side, with
/// every row of the key the run can have (the overlay's colour bar and the arrows' scale
/// where it has the gas).
fn fits(model: &Model, scale: f64) -> bool {
    let (w, h) = fullest(model, scale).size();
    w.max(h) <= Scene::MAX_SIDE
}

/// The run's scene with the most rows of key its frames can have.
fn fullest(model: &Model, scale: f64) -> Scene {
    let sc = scene(model, scale);
    match model.gas {
        Some(_) => Scene {
            overlay: Overlay::Pressure,
            arrows: true,
            ..sc
        },
        None => sc,
    }
}

/// `want` (pixels per metre) where its frames fit, else the largest scale in tenths of a
/// px/mm whose frames do: the margins and strips do not scale, so from the ratio of the
/// sizes down a tenth at a time.
fn largest_fitting(model: &Model, want: f64) -> f64 {
    if fits(model, want) {
        return want;
    }
    let (w, h) = fullest(model, want).size();
    let mut tenths = (want / 100.0 * Scene::MAX_SIDE as f64 / w.max(h) as f64).floor();
    while tenths > 1.0 && !fits(model, tenths * 100.0) {
        tenths -= 1.0;
    }
    tenths * 100.0
}

#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    /// Pixels per millimetre; 0 picks [`frame_scale`]'s.
    pub scale: f64,
    pub overlay: Overlay,
    pub arrows: bool,
    /// Snapshots of tracer trail.
    pub trail: usize,
    /// Snapshots per time-averaged picture.
    pub average: usize,
    /// Where the frames are drawn (the gas overlays are drawn on the CPU either way): a wgpu
    /// render pass on an adapter (auto: when one opens, else the CPU rasteriser; gpu: an
    /// adapter or an error naming why none opened), or the CPU rasteriser (cpu).
    pub backend: Backend,
}

/// Renders every snapshot to `frames/frame-NNNNNN.png`, the animation `animation.gif`
/// (and `animation.mp4` when ffmpeg is on the PATH), and `series.png`. Returns the frame count.
pub fn render(dir: &Path, opts: &RenderOptions) -> Result<usize> {
    let (model, sc) = render_scene(dir, opts)?;
    let files = snapshot_files(dir)?;
    if files.is_empty() {
        bail!("{}", no_snapshots(dir, &model, "render"));
    }
    let frames_dir = dir.join("frames");
    std::fs::create_dir_all(&frames_dir)
        .with_context(|| format!("cannot create {}", frames_dir.display()))?;
    let mut trail: Vec<[f64; 2]> = Vec::new();
    let mut gif_frames = Vec::new();
    let ctx = match opts.backend {
        Backend::Cpu => None,
        Backend::Auto => open(None).ok(),
        Backend::Gpu => Some(open(None).map_err(|e| anyhow!("render --backend gpu: {e}"))?),
    };
    let bar = super::progress(files.len(), "frames");
    for (k, (snap_path, gas_path)) in files.iter().enumerate() {
        bar.set_position(k as u64);
        if interrupted() {
            bar.finish_and_clear();
            kept(format!("{k} frames in {}", frames_dir.display()));
            bail!(Interrupted);
        }
        let snap = Snapshot::read_for(snap_path, &model).map_err(anyhow::Error::msg)?;
        if let Some(q) = snap.particles.first() {
            // the trail in the container's frame: the path relative to the walls
            let c = q.centre();
            trail.push([c[0], c[1] - snap.base_z]);
            if trail.len() > opts.trail.max(1) {
                trail.remove(0);
            }
        }
        let cells = match (gas_path, &model.gas) {
            (Some(p), Some(g)) => Some(read_gas_grid_for(p, g)?),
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
            Some(ctx) => draw::frame(ctx, &sc, &snap, &trail, gas.as_ref()),
            None => sc.frame(&snap, &trail, gas.as_ref()),
        };
        let png = frames_dir.join(format!("frame-{k:06}.png"));
        canvas
            .write_png(&png)
            .with_context(|| format!("cannot write {}", png.display()))?;
        gif_frames.push(canvas.to_rgba());
    }
    bar.finish_and_clear();
    write_gif(&dir.join("animation.gif"), gif_frames)?;
    encode_mp4(dir, &frames_dir);
    plot_series(dir)?;
    render_averages(dir, opts.average)?;
    Ok(files.len())
}

/// The run's model and the scene `render` draws it in: the options checked (a positive scale
/// that fits the largest frame, an overlay or arrows only with gas).
fn render_scene(dir: &Path, opts: &RenderOptions) -> Result<(Model, Scene)> {
    if !(opts.scale.is_finite() && opts.scale >= 0.0) {
        bail!(
            "--scale = {}: give a positive number of pixels per millimetre (0: the default, \
             the smallest particle {MIN_PARTICLE_PX} px across)",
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
        opts.scale * 1e3
    } else {
        frame_scale(&model)
    };
    let sc = Scene {
        overlay: opts.overlay,
        arrows: opts.arrows,
        ..scene(&model, scale)
    };
    if !fits(&model, scale) {
        let (w, h) = sc.size();
        bail!(
            "--scale = {} px/mm draws {w} × {h} px frames; the largest is {} px a side, \
             so give at most {:.1} px/mm",
            opts.scale,
            Scene::MAX_SIDE,
            largest_fitting(&model, scale) / 1e3
        );
    }
    Ok((model, sc))
}

/// animation.mp4 from the frames, where ffmpeg is installed (nothing otherwise).
fn encode_mp4(dir: &Path, frames_dir: &Path) {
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
}

/// Time-averaged pictures, as in the seed's figures: over each window of `window` snapshots,
/// the area fraction each species covers in cells of about two diameters (a particle's area
/// in the cell of its centre), one panel per species with the container's walls and a colour
/// bar, to `averaged/average-NNNNNN.png` and `.svg`. Returns the number of pictures.
pub fn render_averages(dir: &Path, window: usize) -> Result<usize> {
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
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let files = snapshot_files(dir)?;
    let mut pictures = 0;
    let windows = files.len().div_ceil(window.max(1));
    let bar = super::progress(windows, "time-averaged maps");
    for (k, chunk) in files.chunks(window.max(1)).enumerate() {
        bar.set_position(k as u64);
        if interrupted() {
            bar.finish_and_clear();
            kept(format!("{k} averaged pictures in {}", out.display()));
            bail!(Interrupted);
        }
        let mut area = vec![0.0f64; ns * nx * nz];
        let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
        for (snap_path, _) in chunk {
            let snap = Snapshot::read_for(snap_path, &model).map_err(anyhow::Error::msg)?;
            (t0, t1) = (t0.min(snap.t), t1.max(snap.t));
            for q in &snap.particles {
                let c = q.centre();
                let (x, z) = (c[0], c[1] - snap.base_z);
                let i = ((x / cw).floor().max(0.0) as usize).min(nx - 1);
                let j = ((z / ch).floor().max(0.0) as usize).min(nz - 1);
                if let Some(a) = area.get_mut((q.species as usize * nz + j) * nx + i) {
                    *a += std::f64::consts::PI * (q.radius as f64).powi(2);
                }
            }
        }
        let norm = chunk.len() as f64 * cw * ch;
        let species = s
            .species
            .iter()
            .enumerate()
            .map(|(sp, x)| {
                let cells = area[sp * nx * nz..(sp + 1) * nx * nz]
                    .iter()
                    .map(|a| a / norm)
                    .collect();
                (
                    format!("{} ({} µm)", x.name, (x.diameter * 1e6).round()),
                    cells,
                )
            })
            .collect();
        let maps = super::averages::Averages {
            width: w,
            height: h,
            nx,
            nz,
            species,
            walls: &model.walls,
            title: format!(
                "area fraction, t = {t0:.3}–{t1:.3} s ({} snapshots), {} Hz, Γ = {:.2}",
                chunk.len(),
                s.vibration.frequency,
                model.gamma
            ),
        };
        super::averages::draw(
            &maps,
            &out.join(format!("average-{k:06}.png")),
            &out.join(format!("average-{k:06}.svg")),
        )?;
        pictures += 1;
    }
    bar.finish_and_clear();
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
    let table = SeriesTable::read(dir)?;
    let series = |name: &str| -> Vec<f64> { table.column(name).unwrap_or_default() };
    let t = series("t");
    let delta = series("segregation_index");
    let height: Vec<f64> = series("bed_height").iter().map(|h| 1e3 * h).collect();
    let pressure = series("pressure_under_bed");
    let band = super::plots::MIXED_BAND;
    let mixed = format!("mixed, |Δ| ≤ {band}");
    let mut panels = vec![
        super::plots::Panel {
            label: "Δ (+: heavy above light)",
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
            label: "bottom − top pressure, Pa",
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
