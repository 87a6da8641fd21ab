//! `vibrobed export`: VTK PolyData and ImageData with `.pvd` collections (ParaView), a LAMMPS
//! dump (OVITO).

use super::*;
use crate::common::stop::interrupted;
use crate::common::stop::kept;
use crate::common::stop::Interrupted;

/// An XML VTK file's arrays with their bytes appended raw after the XML (`format="appended"`,
/// `<AppendedData encoding="raw">`), each block a UInt64 byte count and the little-endian
/// values: 56 bytes a particle, about half the ASCII file and a fifth of its write time for
/// 10⁶ particles, with every value exact.
struct Appended {
    xml: String,
    data: Vec<u8>,
}

impl Appended {
    fn new(kind: &str) -> Appended {
        Appended {
            xml: format!(
                "<?xml version=\"1.0\"?>\n<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
            ),
            data: Vec::new(),
        }
    }

    /// A `<DataArray>` of `components` per item whose values are `bytes` (little-endian
    /// `vtk_type`).
    fn array(&mut self, vtk_type: &str, name: Option<&str>, components: usize, bytes: &[u8]) {
        let name = name.map_or(String::new(), |n| format!(" Name=\"{n}\""));
        let _ = writeln!(
            self.xml,
            "<DataArray type=\"{vtk_type}\"{name} NumberOfComponents=\"{components}\" format=\"appended\" offset=\"{}\"/>",
            self.data.len()
        );
        self.data
            .extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        self.data.extend_from_slice(bytes);
    }

    fn f32s(&mut self, name: Option<&str>, components: usize, v: impl Iterator<Item = f32>) {
        let bytes: Vec<u8> = v.flat_map(f32::to_le_bytes).collect();
        self.array("Float32", name, components, &bytes);
    }

    fn f64s(&mut self, name: Option<&str>, components: usize, v: impl Iterator<Item = f64>) {
        let bytes: Vec<u8> = v.flat_map(f64::to_le_bytes).collect();
        self.array("Float64", name, components, &bytes);
    }

    fn i32s(&mut self, name: Option<&str>, v: impl Iterator<Item = i32>) {
        let bytes: Vec<u8> = v.flat_map(i32::to_le_bytes).collect();
        self.array("Int32", name, 1, &bytes);
    }

    /// The file: the XML, then the appended bytes after an underscore.
    fn finish(mut self) -> Vec<u8> {
        self.xml.push_str("<AppendedData encoding=\"raw\">\n_");
        let mut out = self.xml.into_bytes();
        out.extend_from_slice(&self.data);
        out.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
        out
    }
}

/// One VTK PolyData file of particles (points with radius, species, velocity, omega), binary:
/// the centres in f64 (`pos + pos_lo`), the rest in f32 and i32.
pub fn vtp(snap: &Snapshot) -> Vec<u8> {
    let n = snap.particles.len();
    let ps = &snap.particles;
    let mut f = Appended::new("PolyData");
    let _ = writeln!(f.xml, "<PolyData>\n<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n<Points>");
    f.f64s(
        None,
        3,
        ps.iter().flat_map(|q| {
            let c = q.centre();
            [c[0], 0.0, c[1]]
        }),
    );
    f.xml.push_str("</Points>\n<Verts>\n");
    f.i32s(Some("connectivity"), 0..n as i32);
    f.i32s(Some("offsets"), 1..=n as i32);
    f.xml.push_str("</Verts>\n<PointData Scalars=\"radius\">\n");
    f.f32s(Some("radius"), 1, ps.iter().map(|q| q.radius));
    f.i32s(Some("species"), ps.iter().map(|q| q.species as i32));
    f.f32s(
        Some("velocity"),
        3,
        ps.iter().flat_map(|q| [q.vel[0], 0.0, q.vel[1]]),
    );
    f.f32s(Some("omega"), 1, ps.iter().map(|q| q.omega));
    f.xml.push_str("</PointData>\n</Piece>\n</PolyData>\n");
    f.finish()
}

/// One VTK ImageData file of the gas grid (cell data: eps, p, velocity), in the lab frame,
/// binary: one layer of cells the slab's thickness deep (y), so that every reader counts
/// nx × nz cells.
pub fn vti(g: &GasParams, base_z: f64, cells: &[[f32; 4]]) -> Vec<u8> {
    let mut f = Appended::new("ImageData");
    let _ = writeln!(
        f.xml,
        "<ImageData WholeExtent=\"0 {nx} 0 1 0 {nz}\" Origin=\"0 0 {base_z}\" Spacing=\"{} {} {}\">\n<Piece Extent=\"0 {nx} 0 1 0 {nz}\">\n<CellData Scalars=\"eps\">",
        g.h[0],
        if g.slab > 0.0 { g.slab } else { 1.0 },
        g.h[1],
        nx = g.nx,
        nz = g.nz
    );
    f.f32s(Some("eps"), 1, cells.iter().map(|c| c[0]));
    f.f32s(Some("p"), 1, cells.iter().map(|c| c[1]));
    f.f32s(
        Some("velocity"),
        3,
        cells.iter().flat_map(|c| [c[2], 0.0, c[3]]),
    );
    f.xml.push_str("</CellData>\n</Piece>\n</ImageData>\n");
    f.finish()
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
    let files = snapshot_files(dir)?;
    if files.is_empty() {
        bail!("{}", no_snapshots(dir, &model, "export"));
    }
    let vtk = dir.join("vtk");
    std::fs::create_dir_all(&vtk).with_context(|| format!("cannot create {}", vtk.display()))?;
    let write = |path: &Path, bytes: &[u8]| {
        write_atomic_bytes(path, bytes).with_context(|| format!("cannot write {}", path.display()))
    };
    let (mut parts, mut gases, mut dump) = (Vec::new(), Vec::new(), String::new());
    let bar = super::progress(files.len(), "snapshots exported");
    for (k, (snap_path, gas_path)) in files.iter().enumerate() {
        bar.set_position(k as u64);
        if interrupted() {
            bar.finish_and_clear();
            kept(format!(
                "{k} snapshots in {} (no .pvd collections, no dump.lammpstrj)",
                vtk.display()
            ));
            bail!(Interrupted);
        }
        let snap = Snapshot::read_for(snap_path, &model).map_err(anyhow::Error::msg)?;
        let name = format!("particles-{k:06}.vtp");
        write(&vtk.join(&name), &vtp(&snap))?;
        parts.push((snap.t, name));
        if let (Some(p), Some(g)) = (gas_path, &model.gas) {
            let name = format!("gas-{k:06}.vti");
            write(
                &vtk.join(&name),
                &vti(g, snap.base_z, &read_gas_grid_for(p, g)?),
            )?;
            gases.push((snap.t, name));
        }
        dump.push_str(&lammps_frame(
            &snap,
            model.scenario.container.width,
            model.scenario.container.height,
        ));
    }
    bar.finish_and_clear();
    write(&vtk.join("particles.pvd"), pvd(&parts).as_bytes())?;
    if !gases.is_empty() {
        write(&vtk.join("gas.pvd"), pvd(&gases).as_bytes())?;
    }
    write(&dir.join("dump.lammpstrj"), dump.as_bytes())?;
    Ok(files.len())
}
