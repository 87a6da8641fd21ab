//! `vibrobed render` and `vibrobed export`: pictures, an animation, a plot, and files for
//! ParaView (VTK PolyData and ImageData with `.pvd` collections) and OVITO (LAMMPS dump text),
//! all from the files a run wrote.

use crate::gas::GasParams;
use crate::layout::Particle;
use crate::model::Model;
use crate::output::{write_atomic, Snapshot};
use crate::render::{series_plot, GasFrame, Overlay, Scene};
use crate::scenario::{parse_colour, Scenario};
use anyhow::{bail, Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The model a run was made with, from its `run.json`; a run that failed, or stopped early,
/// is read with a note saying so. A run with no `run.json` (killed, or still running) is read
/// from the scenario in its checkpoint, with a note.
pub fn run_model(dir: &Path) -> Result<Model> {
    static NOTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    let note = |text: String| {
        if !NOTED.swap(true, std::sync::atomic::Ordering::Relaxed) {
            eprintln!("{text}");
        }
    };
    if !dir.is_dir() {
        bail!(
            "{}: no such folder (give a run's output folder)",
            dir.display()
        );
    }
    let path = dir.join("run.json");
    if !path.exists() {
        let ck = crate::checkpoint::path(dir);
        if ck.exists() {
            let (_, model) = crate::checkpoint::Checkpoint::read(&ck).with_context(|| {
                format!("{} has no run.json, and its checkpoint", dir.display())
            })?;
            note(format!(
                "note: {} has no run.json (the run has not ended, or was killed): reading its snapshots \
                 with the scenario of {}",
                dir.display(),
                ck.display()
            ));
            return Ok(model);
        }
    }
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "cannot read {} (is {} a run folder?)",
            path.display(),
            dir.display()
        )
    })?;
    let json: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
    let scenario: Scenario = serde_json::from_value(json["scenario"].clone())
        .with_context(|| format!("{}: no scenario in it", path.display()))?;
    match json["status"].as_str() {
        Some("failed") => note(format!(
            "note: the run in {} failed after {:.6} s of shaking ({}); reading the outputs it wrote before",
            dir.display(),
            json["simulated_seconds"].as_f64().unwrap_or(0.0),
            json["reason"].as_str().unwrap_or("no reason recorded").lines().next().unwrap_or("")
        )),
        Some(s @ ("stopped" | "interrupted")) => note(format!(
            "note: the run in {} was {s} at t = {:.6} s; reading the outputs it wrote so far",
            dir.display(),
            json["simulated_seconds"].as_f64().unwrap_or(0.0)
        )),
        _ => {}
    }
    Ok(Model::new(&scenario))
}

/// The run's snapshot files in order, with their gas grids where they exist.
pub fn snapshot_files(dir: &Path) -> Result<Vec<(PathBuf, Option<PathBuf>)>> {
    let snaps = dir.join("snapshots");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&snaps)
        .with_context(|| format!("cannot list {}", snaps.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("snapshot-") && n.ends_with(".csv"))
        })
        .collect();
    files.sort();
    Ok(files
        .into_iter()
        .map(|p| {
            let gas = p.with_file_name(
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .replace("snapshot-", "gas-"),
            );
            let gas = gas.exists().then_some(gas);
            (p, gas)
        })
        .collect())
}

/// Per cell (eps, p, ux, uz) from a `gas-NNNNNN.csv`.
pub fn read_gas_grid(path: &Path) -> Result<Vec<[f32; 4]>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = Vec::new();
    for (k, line) in text.lines().skip(2).enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 9 {
            bail!("{}: row {k}: expected 9 fields", path.display());
        }
        let num = |i: usize| {
            f[i].parse::<f32>()
                .with_context(|| format!("{}: row {k}: bad number {:?}", path.display(), f[i]))
        };
        out.push([num(4)?, num(5)?, num(6)?, num(7)?]);
    }
    Ok(out)
}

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

fn write_gif(path: &Path, frames: Vec<image::RgbaImage>) -> Result<()> {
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

/// `series.png` from `series.csv`: segregation index, bed height, pressure under the bed.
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
    let panels = vec![
        ("segregation index", series("segregation_index")),
        ("bed height m", series("bed_height")),
        ("pressure under the bed Pa", series("pressure_under_bed")),
    ];
    series_plot(&t, &panels, &dir.join("series.png"))?;
    Ok(())
}

/// One VTK PolyData file of particles (points with radius, species, velocity, omega).
pub fn vtp(snap: &Snapshot) -> String {
    let n = snap.particles.len();
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\">\n<PolyData>");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">");
    let list = |f: &dyn Fn(&Particle) -> String| {
        snap.particles.iter().map(f).collect::<Vec<_>>().join(" ")
    };
    let _ = writeln!(s, "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">{}</DataArray></Points>", list(&|q| {
        let c = q.centre();
        format!("{} 0 {}", c[0], c[1])
    }));
    let ids: Vec<String> = (0..n).map(|i| i.to_string()).collect();
    let offs: Vec<String> = (1..=n).map(|i| i.to_string()).collect();
    let _ = writeln!(s, "<Verts><DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">{}</DataArray><DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">{}</DataArray></Verts>", ids.join(" "), offs.join(" "));
    let _ = writeln!(s, "<PointData Scalars=\"radius\">");
    let _ = writeln!(
        s,
        "<DataArray type=\"Float32\" Name=\"radius\" format=\"ascii\">{}</DataArray>",
        list(&|q| q.radius.to_string())
    );
    let _ = writeln!(
        s,
        "<DataArray type=\"Int32\" Name=\"species\" format=\"ascii\">{}</DataArray>",
        list(&|q| q.species.to_string())
    );
    let _ = writeln!(s, "<DataArray type=\"Float32\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">{}</DataArray>", list(&|q| format!("{} 0 {}", q.vel[0], q.vel[1])));
    let _ = writeln!(
        s,
        "<DataArray type=\"Float32\" Name=\"omega\" format=\"ascii\">{}</DataArray>",
        list(&|q| q.omega.to_string())
    );
    let _ = writeln!(s, "</PointData>\n</Piece>\n</PolyData>\n</VTKFile>");
    s
}

/// One VTK ImageData file of the gas grid (cell data: eps, p, velocity), in the lab frame.
pub fn vti(g: &GasParams, base_z: f64, cells: &[[f32; 4]]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\">");
    let _ = writeln!(
        s,
        "<ImageData WholeExtent=\"0 {nx} 0 0 0 {nz}\" Origin=\"0 0 {base_z}\" Spacing=\"{} 1 {}\">\n<Piece Extent=\"0 {nx} 0 0 0 {nz}\">\n<CellData Scalars=\"eps\">",
        g.h[0],
        g.h[1],
        nx = g.nx,
        nz = g.nz
    );
    let list = |f: &dyn Fn(&[f32; 4]) -> String| cells.iter().map(f).collect::<Vec<_>>().join(" ");
    let _ = writeln!(
        s,
        "<DataArray type=\"Float32\" Name=\"eps\" format=\"ascii\">{}</DataArray>",
        list(&|c| c[0].to_string())
    );
    let _ = writeln!(
        s,
        "<DataArray type=\"Float32\" Name=\"p\" format=\"ascii\">{}</DataArray>",
        list(&|c| c[1].to_string())
    );
    let _ = writeln!(s, "<DataArray type=\"Float32\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">{}</DataArray>", list(&|c| format!("{} 0 {}", c[2], c[3])));
    let _ = writeln!(s, "</CellData>\n</Piece>\n</ImageData>\n</VTKFile>");
    s
}

/// A ParaView collection of (time, file).
pub fn pvd(entries: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n",
    );
    for (t, f) in entries {
        let _ = writeln!(s, "<DataSet timestep=\"{t}\" file=\"{f}\"/>");
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

/// One LAMMPS dump frame (OVITO reads it): id type x y z vx vy vz radius omegay; y is the
/// out-of-plane axis, type is species + 1.
pub fn lammps_frame(snap: &Snapshot, width: f64, height: f64) -> String {
    let r = snap
        .particles
        .iter()
        .map(|q| q.radius)
        .fold(0.0f32, f32::max);
    let mut s = format!(
        "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff pp ff\n0 {}\n{} {}\n{} {}\nITEM: ATOMS id type x y z vx vy vz radius omegay\n",
        snap.step,
        snap.particles.len(),
        width,
        -r,
        r,
        snap.base_z,
        snap.base_z + height
    );
    for (i, q) in snap.particles.iter().enumerate() {
        let c = q.centre();
        let _ = writeln!(
            s,
            "{} {} {} 0 {} {} 0 {} {} {}",
            i + 1,
            q.species + 1,
            c[0],
            c[1],
            q.vel[0],
            q.vel[1],
            q.radius,
            q.omega
        );
    }
    s
}

/// Reads the frames of a LAMMPS dump written by [`lammps_frame`] back into particles
/// (positions as f64 centres split into high and low f32 parts; angles are not in the dump).
pub fn read_lammps(text: &str) -> Result<Vec<(u64, Vec<Particle>)>> {
    let mut out = Vec::new();
    let mut lines = text.lines();
    while let Some(line) = lines.next() {
        if line.trim() != "ITEM: TIMESTEP" {
            continue;
        }
        let step: u64 = lines
            .next()
            .context("dump ends after TIMESTEP")?
            .trim()
            .parse()?;
        lines.next();
        let n: usize = lines
            .next()
            .context("dump ends after NUMBER OF ATOMS")?
            .trim()
            .parse()?;
        // the box (a header and three lines) and the ATOMS header
        for _ in 0..5 {
            lines.next();
        }
        let mut ps = Vec::with_capacity(n);
        for _ in 0..n {
            let f: Vec<f64> = lines
                .next()
                .context("dump ends inside ATOMS")?
                .split_whitespace()
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect();
            if f.len() != 10 {
                bail!("ATOMS row with {} fields", f.len());
            }
            let split = |x: f64| {
                let hi = x as f32;
                (hi, (x - hi as f64) as f32)
            };
            let ((xh, xl), (zh, zl)) = (split(f[2]), split(f[4]));
            ps.push(Particle {
                pos: [xh, zh],
                pos_lo: [xl, zl],
                vel: [f[5] as f32, f[7] as f32],
                radius: f[8] as f32,
                omega: f[9] as f32,
                species: f[1] as u32 - 1,
                angle: 0.0,
            });
        }
        out.push((step, ps));
    }
    Ok(out)
}

/// Writes `vtk/particles-NNNNNN.vtp` with `vtk/particles.pvd`, the gas grids as
/// `vtk/gas-NNNNNN.vti` with `vtk/gas.pvd`, and `dump.lammpstrj`. Returns the frame count.
pub fn export(dir: &Path) -> Result<usize> {
    let model = run_model(dir)?;
    let vtk = dir.join("vtk");
    std::fs::create_dir_all(&vtk)?;
    let (mut parts, mut gases, mut dump) = (Vec::new(), Vec::new(), String::new());
    let files = snapshot_files(dir)?;
    for (k, (snap_path, gas_path)) in files.iter().enumerate() {
        if crate::run::interrupted() {
            crate::run::kept(format!(
                "{k} snapshots in {} (no .pvd collections, no dump.lammpstrj)",
                vtk.display()
            ));
            bail!(crate::run::Interrupted);
        }
        let snap = Snapshot::read(snap_path).map_err(anyhow::Error::msg)?;
        let name = format!("particles-{k:06}.vtp");
        write_atomic(&vtk.join(&name), &vtp(&snap))?;
        parts.push((snap.t, name));
        if let (Some(p), Some(g)) = (gas_path, &model.gas) {
            let name = format!("gas-{k:06}.vti");
            write_atomic(&vtk.join(&name), &vti(g, snap.base_z, &read_gas_grid(p)?))?;
            gases.push((snap.t, name));
        }
        dump.push_str(&lammps_frame(
            &snap,
            model.scenario.container.width,
            model.scenario.container.height,
        ));
    }
    write_atomic(&vtk.join("particles.pvd"), &pvd(&parts))?;
    if !gases.is_empty() {
        write_atomic(&vtk.join("gas.pvd"), &pvd(&gases))?;
    }
    write_atomic(&dir.join("dump.lammpstrj"), &dump)?;
    Ok(files.len())
}
