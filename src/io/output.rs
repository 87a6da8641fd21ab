//! Output files: `run.json`, `series.csv` and `snapshots/` (formats in docs/outputs.md).

use super::files::shorten;
pub use super::files::{atomic, write_atomic, write_atomic_bytes};
pub use super::snapshot::{
    snapshot_path, strobe_path, write_gas_grid, write_strobe, Snapshot, SNAPSHOT_HEADER,
};
use crate::common::model::Model;
use crate::measure::diagnostics;
use crate::measure::diagnostics::SeriesRow;
use std::fs::File;
use std::io::Write;
use std::path::Path;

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
