//! Output files: `run.json`, `series.csv` and `snapshots/` (formats in docs/outputs.md).

use crate::base::gas::GasCell;
use crate::base::gas::GasParams;
use crate::base::layout::Particle;
use crate::base::model::Model;
use crate::measure::diagnostics;
use crate::measure::diagnostics::SeriesRow;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Lines, Write};
use std::path::{Path, PathBuf};

/// `series.csv`, appended a whole row at a time (one write per row, no buffering), so that a
/// run killed at any moment leaves the file readable up to its last row.
pub struct SeriesWriter {
    out: File,
    bytes: u64,
}

impl SeriesWriter {
    /// Opens an existing series and cuts it to its first `bytes` bytes (a resumed run's
    /// length at its checkpoint), to append from there.
    pub fn append(path: &Path, bytes: u64) -> std::io::Result<SeriesWriter> {
        let out = std::fs::OpenOptions::new().write(true).open(path)?;
        let len = out.metadata()?.len();
        if len < bytes {
            return Err(std::io::Error::other(format!(
                "{} is {len} bytes long, shorter than the {bytes} bytes it had at the checkpoint",
                path.display()
            )));
        }
        out.set_len(bytes)?;
        let mut w = SeriesWriter { out, bytes };
        use std::io::Seek;
        w.out.seek(std::io::SeekFrom::End(0))?;
        Ok(w)
    }

    /// Bytes written so far.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    pub fn create(path: &Path, model: &Model) -> std::io::Result<SeriesWriter> {
        let mut out = File::create(path)?;
        let header = series_columns(model).join(",") + "\n";
        out.write_all(header.as_bytes())?;
        Ok(SeriesWriter {
            out,
            bytes: header.len() as u64,
        })
    }

    pub fn write(&mut self, r: &SeriesRow) -> std::io::Result<()> {
        let mut line = format!(
            "{:.7e},{:.7e},{:.7e},{:.7e}",
            r.t, r.base_z, r.kinetic_energy, r.bed_height
        );
        for z in &r.species_z {
            line.push_str(&format!(",{z:.7e}"));
        }
        line.push_str(&format!(
            ",{:.7e},{:.7e},{:.7e},{:.7e},{:.7e},{:.7e}",
            r.segregation_index,
            r.base_force,
            r.tracer[0],
            r.tracer[1],
            r.pressure_under_bed,
            r.gas_residual
        ));
        for chamber in &r.chambers {
            for n in chamber {
                line.push_str(&format!(",{n}"));
            }
        }
        line.push('\n');
        self.out.write_all(line.as_bytes())?;
        self.bytes += line.len() as u64;
        Ok(())
    }
}

/// The columns of `series.csv` (and of [`SeriesRow::values`]) for a model.
pub fn series_columns(model: &Model) -> Vec<String> {
    let mut c: Vec<String> = ["t", "base_z", "kinetic_energy", "bed_height"]
        .map(String::from)
        .into();
    for s in &model.scenario.species {
        c.push(format!("z_mean_{}", s.name));
    }
    for name in [
        "segregation_index",
        "base_force",
        "tracer_x",
        "tracer_z",
        "pressure_under_bed",
        "gas_residual",
    ] {
        c.push(name.into());
    }
    let partitions = diagnostics::partitions(model).len();
    if partitions > 0 {
        for k in 1..=partitions + 1 {
            for s in &model.scenario.species {
                c.push(format!("n_{}_chamber{k}", s.name));
            }
        }
    }
    c
}

/// `series.csv` read back: its header and every row as numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesTable {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
    /// The line of a last row cut short (a run killed, or still writing, while it wrote
    /// that row), left out of `rows`.
    pub torn: Option<usize>,
}

impl SeriesTable {
    /// Reads `DIR/series.csv`. Every row must be whole: as many fields as the header, each a
    /// number, else the error names the file and the line. A last row without its line end
    /// (the run was writing it when it was killed, or is writing it now) is left out, with a
    /// note on standard error, as a resumed run cuts it.
    pub fn read(dir: &Path) -> std::io::Result<SeriesTable> {
        let path = dir.join("series.csv");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            std::io::Error::new(e.kind(), format!("cannot read {}: {e}", path.display()))
        })?;
        let table = SeriesTable::parse(&path, &text)?;
        if let Some(line) = table.torn {
            eprintln!(
                "note: {} line {line}: the last row is cut short (the run was writing it): left out",
                path.display()
            );
        }
        Ok(table)
    }

    /// The table in `text`, the contents of the series file `path` (named in errors).
    pub fn parse(path: &Path, text: &str) -> std::io::Result<SeriesTable> {
        let bad = |what: String| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("{}{what}", path.display()),
            )
        };
        // a file whose last line has no line end was cut inside that line
        let (whole, torn) = if text.ends_with('\n') {
            (text, None)
        } else if text.is_empty() {
            return Err(bad(" is empty (no header line)".into()));
        } else if let Some(end) = text.rfind('\n') {
            (&text[..=end], Some(text[..end].lines().count() + 1))
        } else {
            return Err(bad(" line 1: the header is cut short".into()));
        };
        let mut lines = whole.lines();
        let header: Vec<String> = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(String::from)
            .collect();
        if header.iter().any(|h| h.trim().is_empty()) {
            return Err(bad(format!(
                " line 1: not a series header (an empty column name): {:?}",
                shorten(whole.lines().next().unwrap_or(""))
            )));
        }
        let t_col = header.iter().position(|h| h == "t");
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for (k, line) in lines.enumerate() {
            let n = k + 2;
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != header.len() {
                return Err(bad(format!(
                    " line {n}: {} fields, the header has {}: {:?}",
                    fields.len(),
                    header.len(),
                    shorten(line)
                )));
            }
            let row = fields
                .iter()
                .zip(&header)
                .map(|(v, name)| {
                    v.trim().parse::<f64>().map_err(|_| {
                        bad(format!(
                            " line {n}: {name} = {:?} is not a number",
                            shorten(v)
                        ))
                    })
                })
                .collect::<std::io::Result<Vec<f64>>>()?;
            for (v, name) in row.iter().zip(&header) {
                // NaN is written only where there is nothing to measure: no tracer, or a
                // species without particles
                let may_be_nan = name.starts_with("tracer_") || name.starts_with("z_mean_");
                if v.is_infinite() || (v.is_nan() && !may_be_nan) {
                    return Err(bad(format!(
                        " line {n}: {name} = {v}: not a finite number (the file is damaged)"
                    )));
                }
            }
            if let (Some(k), Some(prev)) = (t_col, rows.last()) {
                let (a, b): (f64, f64) = (prev[k], row[k]);
                if b <= a {
                    return Err(bad(format!(
                        " line {n}: t = {b:e} s does not follow the previous row's t = {a:e} s \
                         (rows out of order or repeated: the file is damaged)"
                    )));
                }
            }
            rows.push(row);
        }
        Ok(SeriesTable { header, rows, torn })
    }

    /// The index of column `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// Column `name`, top to bottom; None when there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.index(name)?;
        Some(
            self.rows
                .iter()
                .map(|r| r.get(k).copied().unwrap_or(f64::NAN))
                .collect(),
        )
    }

    /// The last row (empty when there is none).
    pub fn last(&self) -> &[f64] {
        self.rows.last().map_or(&[], |r| r.as_slice())
    }
}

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

/// `text` cut to 60 characters for a message.
fn shorten(text: &str) -> String {
    if text.chars().count() > 60 {
        let cut: String = text.chars().take(60).collect();
        format!("{cut}…")
    } else {
        text.to_string()
    }
}

/// A byte count in words: 512 B, 3.4 kB, 12.0 MB, 1.2 GB.
pub fn human_bytes(b: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB", "PB"];
    let mut x = b;
    let mut k = 0;
    while x >= 1000.0 && k + 1 < units.len() {
        x /= 1000.0;
        k += 1;
    }
    if k == 0 {
        format!("{x:.0} B")
    } else {
        format!("{x:.1} {}", units[k])
    }
}

/// Writes `path` atomically: `write` fills a temporary file beside it (PATH.EXT where `ext`
/// is the file's extension followed by `.tmp`), which is then renamed over `path`. A write
/// that fails removes the temporary file, so none is left behind.
pub fn atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut name = path.as_os_str().to_owned();
    name.push(".tmp");
    let tmp = PathBuf::from(name);
    let result = (|| {
        let mut out = BufWriter::new(File::create(&tmp)?);
        write(&mut out)?;
        out.flush()?;
        drop(out);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `text` to `path` atomically ([`atomic`]).
pub fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    atomic(path, |out| out.write_all(text.as_bytes()))
}

/// [`write_atomic`] of bytes.
pub fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    atomic(path, |out| out.write_all(bytes))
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

/// Writes `args` to standard output (with a newline when `line`). A closed pipe (`vibrobed
/// check F | head -1`) ends the program quietly with status 0: the reader wants no more, and
/// everything the command writes to files is written before it prints. Any other failure
/// (`> /dev/full`) ends it with a message and status 1. `println!` would panic instead.
pub fn say_fmt(args: std::fmt::Arguments, line: bool) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let written = out
        .write_fmt(args)
        .and_then(|_| if line { out.write_all(b"\n") } else { Ok(()) })
        .and_then(|_| out.flush());
    if let Err(e) = written {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to standard output: {e}");
        std::process::exit(1);
    }
}

/// `println!` through [`say_fmt`].
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => {
        $crate::io::output::say_fmt(format_args!($($t)*), true)
    };
}

/// `print!` through [`say_fmt`].
#[macro_export]
macro_rules! say_part {
    ($($t:tt)*) => {
        $crate::io::output::say_fmt(format_args!($($t)*), false)
    };
}
