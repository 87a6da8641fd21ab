//! `vibrobed export`: VTK PolyData and ImageData with `.pvd` collections (ParaView), a LAMMPS
//! dump (OVITO).

use super::*;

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
