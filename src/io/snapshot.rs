//! Snapshots (`snapshots/snapshot-NNNNNN.csv`, `strobe/strobe-NNNNNN.csv`) and gas grids
//! (`snapshots/gas-NNNNNN.csv`): their writers and the snapshot's reader (formats in
//! docs/outputs.md).

use super::files::{atomic, shorten, write_atomic};
use crate::common::gas::{GasCell, GasParams};
use crate::common::layout::Particle;
use crate::common::model::Model;
use std::fs::File;
use std::io::{BufRead, BufReader, Lines, Write};
use std::path::{Path, PathBuf};

/// One snapshot: every particle's state at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Time since the end of settling, s.
    pub t: f64,
    /// Step number since the end of settling.
    pub step: u64,
    /// Base displacement, m.
    pub base_z: f64,
    /// Particles in id order (id 0 is the tracer when there is one).
    pub particles: Vec<Particle>,
}

pub const SNAPSHOT_HEADER: &str = "id,species,x,z,vx,vz,angle,omega,radius,x_lo,z_lo";

/// File name of snapshot number k.
pub fn snapshot_path(dir: &Path, k: usize) -> PathBuf {
    dir.join(format!("snapshot-{k:06}.csv"))
}

/// File name of the strobe snapshot of base cycle k (in a run's `strobe/`).
pub fn strobe_path(dir: &Path, k: u64) -> PathBuf {
    dir.join(format!("strobe-{k:06}.csv"))
}

/// Writes the strobe snapshot of base cycle `cycle` into `dir` (created when missing), in
/// the snapshot format ([`Snapshot::write`]): the same bytes a snapshot of the same state
/// has. Returns its path.
pub fn write_strobe(dir: &Path, cycle: u64, snapshot: &Snapshot) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| {
        std::io::Error::new(e.kind(), format!("cannot create {}: {e}", dir.display()))
    })?;
    let p = strobe_path(dir, cycle);
    snapshot
        .write(&p)
        .map_err(|e| std::io::Error::new(e.kind(), format!("cannot write {}: {e}", p.display())))?;
    Ok(p)
}

impl Snapshot {
    /// Writes the snapshot as CSV: two `#` lines (format version; t, step, base_z), a header
    /// and one row per particle. Floats are printed in their shortest form that reads back
    /// to the same f32, so a snapshot round-trips bit for bit. Written to a temporary file
    /// and renamed, so a reader never sees half a snapshot.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        atomic(path, |out| {
            writeln!(out, "# vibrobed snapshot v1")?;
            writeln!(
                out,
                "# t={:e} step={} base_z={:e}",
                self.t, self.step, self.base_z
            )?;
            writeln!(out, "{SNAPSHOT_HEADER}")?;
            for (i, p) in self.particles.iter().enumerate() {
                writeln!(
                    out,
                    "{i},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
                    p.species,
                    p.pos[0],
                    p.pos[1],
                    p.vel[0],
                    p.vel[1],
                    p.angle,
                    p.omega,
                    p.radius,
                    p.pos_lo[0],
                    p.pos_lo[1]
                )?;
            }
            Ok(())
        })
    }

    /// Reads a snapshot file; an error names the file and, for a bad row, its line.
    pub fn read(path: &Path) -> Result<Snapshot, String> {
        let (mut lines, (t, step, base_z)) = open_snapshot(path)?;
        let bad = |what: &str| format!("{}: {what}", path.display());
        if next_line(&mut lines, path)?.trim() != SNAPSHOT_HEADER {
            return Err(bad("unexpected column header"));
        }
        let mut particles = Vec::new();
        for (k, line) in lines.enumerate() {
            let n = k + 4;
            let line = line.map_err(|e| bad(&e.to_string()))?;
            if line.trim().is_empty() {
                continue;
            }
            let f: Vec<&str> = line.split(',').collect();
            if f.len() != 11 {
                return Err(bad(&format!(
                    "line {n}: expected 11 fields, found {}",
                    f.len()
                )));
            }
            let num = |i: usize| {
                let v = f[i]
                    .parse::<f32>()
                    .map_err(|_| bad(&format!("line {n}: bad number {:?}", shorten(f[i]))))?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(bad(&format!(
                        "line {n}: {} = {v}: not a finite number (the file is damaged)",
                        SNAPSHOT_HEADER.split(',').nth(i).unwrap_or("a field")
                    )))
                }
            };
            if f[0].parse::<usize>().ok() != Some(particles.len()) {
                return Err(bad(&format!(
                    "line {n}: id {:?} where particle {} belongs",
                    shorten(f[0]),
                    particles.len()
                )));
            }
            particles.push(Particle {
                species: f[1]
                    .parse()
                    .map_err(|_| bad(&format!("line {n}: bad species {:?}", shorten(f[1]))))?,
                pos: [num(2)?, num(3)?],
                vel: [num(4)?, num(5)?],
                angle: num(6)?,
                omega: num(7)?,
                radius: num(8)?,
                pos_lo: [num(9)?, num(10)?],
            });
        }
        let finite = |v: Option<f64>, name: &str| match v {
            Some(x) if x.is_finite() => Ok(x),
            Some(x) => Err(bad(&format!(
                "line 2: {name}={x}: not a finite number (the file is damaged)"
            ))),
            None => Err(bad(&format!("line 2: missing {name}"))),
        };
        Ok(Snapshot {
            t: finite(t, "t")?,
            step: step.ok_or_else(|| bad("line 2: no step=N (a whole number of steps)"))?,
            base_z: finite(base_z, "base_z")?,
            particles,
        })
    }

    /// [`Snapshot::read`] of a snapshot of a run of `model`, which must be whole: a row for
    /// each of the run's particles, each of one of its species with a finite positive radius.
    pub fn read_for(path: &Path, model: &Model) -> Result<Snapshot, String> {
        let snap = Snapshot::read(path)?;
        snap.check(
            model.params.n_particles as usize,
            model.scenario.species.len(),
        )
        .and_then(|()| snap.check_inside(model))
        .and_then(|()| {
            // a record of the run lies within it: from the end of settling to its duration
            let end = model.scenario.time.duration;
            if snap.t >= 0.0 && snap.t <= end + 2.0 * model.delta_t {
                Ok(())
            } else {
                Err(format!(
                    "line 2: t={:e}: not within the run, 0 to {end} s (the file is damaged)",
                    snap.t
                ))
            }
        })
        .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(snap)
    }

    /// Whether every particle's centre is inside the run's container, within its radius (a
    /// run checks it at every record it writes: one outside is a damaged file).
    pub fn check_inside(&self, model: &Model) -> Result<(), String> {
        let c = &model.scenario.container;
        for (k, p) in self.particles.iter().enumerate() {
            let [x, z] = p.centre();
            let (r, z) = (p.radius as f64, z - self.base_z);
            if !(x >= -r && x <= c.width + r && z >= -r && z <= c.height + r) {
                return Err(format!(
                    "line {}: particle {k} at x = {x:e} m, z = {z:e} m above the base is outside \
                     the container ({} m × {} m): the file is damaged",
                    k + 4,
                    c.width,
                    c.height
                ));
            }
        }
        Ok(())
    }

    /// Whether the snapshot holds `particles` particles, each of a species below `species`
    /// with a finite positive radius; the first that is not, by its line in the file.
    pub fn check(&self, particles: usize, species: usize) -> Result<(), String> {
        if self.particles.len() != particles {
            return Err(format!(
                "{} particle rows, the run has {particles} particles",
                self.particles.len()
            ));
        }
        for (k, p) in self.particles.iter().enumerate() {
            let line = k + 4;
            if p.species as usize >= species {
                return Err(format!(
                    "line {line}: particle {k} is of species {}, the run has {species} (0 to {})",
                    p.species,
                    species - 1
                ));
            }
            if !(p.radius.is_finite() && p.radius > 0.0) {
                return Err(format!(
                    "line {line}: particle {k} has radius {:e}, not a finite positive radius",
                    p.radius
                ));
            }
        }
        Ok(())
    }

    /// The step of the snapshot in `path` (from its first two lines, without reading its
    /// rows).
    pub fn read_step(path: &Path) -> Result<u64, String> {
        open_snapshot(path)?.1 .1.ok_or_else(|| {
            format!(
                "{}: line 2: no step=N (a whole number of steps): the file is damaged",
                path.display()
            )
        })
    }
}

/// A snapshot file's lines after its first two: the format line checked, and (t, step,
/// base_z) from the second; an error names the file.
fn open_snapshot(path: &Path) -> Result<(Lines<BufReader<File>>, SnapshotTime), String> {
    let f = File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = BufReader::new(f).lines();
    if next_line(&mut lines, path)?.trim() != "# vibrobed snapshot v1" {
        return Err(format!("{}: not a vibrobed snapshot v1", path.display()));
    }
    let time = snapshot_time(&next_line(&mut lines, path)?);
    Ok((lines, time))
}

/// The next of `path`'s `lines`; its end or a read error is an error naming the file.
fn next_line(lines: &mut Lines<BufReader<File>>, path: &Path) -> Result<String, String> {
    lines
        .next()
        .ok_or_else(|| format!("{}: file ends early", path.display()))?
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// (t, step, base_z) of a snapshot's second line, when there.
type SnapshotTime = (Option<f64>, Option<u64>, Option<f64>);

/// (t, step, base_z) of a snapshot's second line, `# t=… step=… base_z=…`.
fn snapshot_time(meta: &str) -> SnapshotTime {
    let (mut t, mut step, mut base_z) = (None, None, None);
    for kv in meta.trim_start_matches('#').split_whitespace() {
        match kv.split_once('=') {
            Some(("t", v)) => t = v.parse::<f64>().ok(),
            Some(("step", v)) => step = v.parse::<u64>().ok(),
            Some(("base_z", v)) => base_z = v.parse::<f64>().ok(),
            _ => {}
        }
    }
    (t, step, base_z)
}

/// The gas grid at one time, as CSV: a `#` line (t), the header `i,j,x,z,eps,p,ux,uz,beta_s`,
/// then one row per cell from the base up (x, z: the cell centre in container coordinates, m;
/// eps: void fraction; p: gauge pressure, Pa; ux, uz: gas velocity in the container's frame,
/// m/s; beta_s: β/(1 − ε), kg/(m³·s)). Written atomically.
pub fn write_gas_grid(
    path: &Path,
    g: &GasParams,
    t: f64,
    cells: &[GasCell],
) -> std::io::Result<()> {
    let mut text = format!("# vibrobed gas grid v1 t={t:e}\ni,j,x,z,eps,p,ux,uz,beta_s\n");
    for (k, c) in cells.iter().enumerate() {
        let (i, j) = (k % g.nx as usize, k / g.nx as usize);
        let [x, z] = g.cell_centre(k);
        text.push_str(&format!(
            "{i},{j},{:e},{:e},{:e},{:e},{:e},{:e},{:e}\n",
            x as f32, z as f32, c.eps, c.p, c.u[0], c.u[1], c.beta_s
        ));
    }
    write_atomic(path, &text)
}
