//! `vibrobed report CASES --seeds N --emit-jobs DIR`: the runs the report still lacks, as jobs
//! for GNU parallel or a Slurm array. For every case of [`CASES`] and its `-vacuum` twin,
//! seeds 1 to N (`CASES/<case>` for seed 1, `CASES/<case>.seedK` for seed K), at the seed's
//! duration ([`seed_duration`]): a run whose run.json says finished or failed is kept as it is
//! (a failed run is a result, never replaced); a run stopped part-way with its checkpoint is
//! resumed; a missing or torn one is run from the start. The runs go straight into CASES, so
//! that `vibrobed report CASES` then judges them.

use super::{seed_duration, CASES};
use crate::app::run::{prepare, resume, run, RunOptions, RunSummary};
use crate::host::scenario::load as load_scenario;
use crate::io::output::write_atomic;
use crate::sim::backend::Backend;
use anyhow::{bail, Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One run the report lacks: to start from `point` (the case's scenario with its seed) for
/// `duration` s, or with no point to resume from its checkpoint; into `out` either way.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    pub point: Option<PathBuf>,
    pub duration: f64,
    pub out: PathBuf,
}

impl Job {
    /// Runs it here as `vibrobed run`/`resume` would (CPU, `threads` threads, a checkpoint
    /// every simulated second).
    pub fn run(&self, threads: usize) -> Result<RunSummary> {
        let opts = RunOptions {
            backend: Backend::Cpu,
            threads: Some(threads),
            checkpoint_every: Some(1.0),
            overwrite: self.point.is_some(),
            ..RunOptions::new(&self.out)
        };
        match &self.point {
            Some(point) => run(prepare(point, Some(self.duration))?, &opts),
            None => resume(&self.out, &opts),
        }
    }
}

/// What [`emit_jobs`] found and wrote.
#[derive(Debug, Default, PartialEq)]
pub struct Emitted {
    /// Runs wanted: cases × 2 × seeds.
    pub wanted: usize,
    /// Of them finished, and failed (kept as they are).
    pub finished: usize,
    pub failed: usize,
    /// Jobs written: runs to resume from their checkpoint, runs to start.
    pub resumes: usize,
    pub starts: usize,
    /// The jobs, in jobs.txt's order.
    pub jobs: Vec<Job>,
}

/// The status in a run folder's run.json, if it has one.
fn status(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("run.json")).ok()?;
    let json: serde_json::Value = serde_json::from_str(&text).ok()?;
    json["status"].as_str().map(String::from)
}

/// Writes `DIR/points/<run>.toml` for each run to start, `DIR/jobs.txt` (one command a line,
/// `$VIBROBED` naming the binary where it is not `vibrobed` on the PATH) and `DIR/report.slurm`
/// (a Slurm array over those lines), the scenarios read from `scenarios/<case>.toml`.
pub fn emit_jobs(cases: &Path, scenarios: &Path, seeds: u32, dir: &Path) -> Result<Emitted> {
    if seeds == 0 {
        bail!("--seeds = 0: give the seeds each case is to have, from 1");
    }
    let abs = |p: &Path| -> Result<PathBuf> {
        std::fs::create_dir_all(p).with_context(|| format!("cannot create {}", p.display()))?;
        p.canonicalize()
            .with_context(|| format!("cannot resolve {}", p.display()))
    };
    let (cases_abs, dir_abs) = (abs(cases)?, abs(dir)?);
    let points = dir_abs.join("points");
    std::fs::create_dir_all(&points)
        .with_context(|| format!("cannot create {}", points.display()))?;
    let mut jobs = String::new();
    let mut e = Emitted::default();
    for case in CASES {
        let duration = seed_duration(case);
        for twin in [case.to_string(), format!("{case}-vacuum")] {
            let file = scenarios.join(format!("{twin}.toml"));
            let scenario = load_scenario(&file)
                .with_context(|| format!("the case {twin}: cannot read {}", file.display()))?;
            for k in 1..=seeds {
                e.wanted += 1;
                let name = if k == 1 {
                    twin.clone()
                } else {
                    format!("{twin}.seed{k}")
                };
                let run = cases_abs.join(&name);
                match status(&run).as_deref() {
                    Some("finished") => e.finished += 1,
                    Some("failed") => e.failed += 1,
                    Some(_) if run.join("checkpoint.bin").exists() => {
                        e.resumes += 1;
                        e.jobs.push(Job {
                            point: None,
                            duration,
                            out: run.clone(),
                        });
                        let _ = writeln!(
                            jobs,
                            "${{VIBROBED:-vibrobed}} resume {} --backend cpu --threads 1 --quiet",
                            run.display()
                        );
                    }
                    _ => {
                        e.starts += 1;
                        let mut s = scenario.clone();
                        s.seed = k as u64;
                        let point = points.join(format!("{name}.toml"));
                        write_atomic(&point, &s.to_toml())?;
                        e.jobs.push(Job {
                            point: Some(point.clone()),
                            duration,
                            out: run.clone(),
                        });
                        let _ = writeln!(
                            jobs,
                            "${{VIBROBED:-vibrobed}} run {} --duration {duration} --backend cpu --threads 1 --quiet --checkpoint-every 1 --overwrite --out {}",
                            point.display(),
                            run.display()
                        );
                    }
                }
            }
        }
    }
    write_atomic(&dir_abs.join("jobs.txt"), &jobs)?;
    let n = e.resumes + e.starts;
    let slurm = format!(
        "#!/bin/bash\n# A Slurm job array: one run of the report's cases per task. Submit from anywhere:\n#   sbatch {dir}/report.slurm\n# then judge with: vibrobed report {cases}\n#SBATCH --job-name=vibrobed-report\n#SBATCH --array=0-{last}\n#SBATCH --cpus-per-task=1\n#SBATCH --time=48:00:00\n#SBATCH --output={dir}/slurm-%A_%a.out\nexport RAYON_NUM_THREADS=1\nline=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" {dir}/jobs.txt)\neval \"$line\"\n",
        dir = dir_abs.display(),
        cases = cases_abs.display(),
        last = n.saturating_sub(1)
    );
    write_atomic(&dir_abs.join("report.slurm"), &slurm)?;
    Ok(e)
}
