//! `vibrobed sweep`: a phase diagram over frequency and Γ, each point run by R replicas (seeds
//! `seed`, `seed + 1`, …), classified from the heavy species' profile over the bed's thirds.
//!
//! Each member is a full run of the scenario at its (f, Γ, seed): fill, settle, shake for
//! `time.duration`. It records the segregation index at every `output.series_interval` (as
//! `series.csv` would hold it) and the heavy species' enrichment in the bed's bottom, middle
//! and top thirds at every `output.snapshot_interval` (from the positions a snapshot would
//! hold), so that a member run in-process and the same point run by `vibrobed run` (the
//! `--emit-jobs` route) give the same row to the last digit.
//!
//! Classification ([`classify`]): the bed's height H is twice the mean centre height; a
//! particle's third is z/H in [0, 1/3), [1/3, 2/3) or [2/3, ∞). The enrichment of a third is its
//! heavy fraction over the whole bed's heavy fraction (1 when the third is empty), averaged over
//! the snapshots of the run's second half. The state is *mixed* when every enrichment is within
//! [`ENRICHMENT_TOLERANCE`] of 1; else *sandwich* (light–heavy–light, as Burtally, King & Swift
//! 2002 saw with air) when the middle third is enriched beyond the tolerance and both the bottom
//! and the top are depleted (below 1); else *heavy-on-top* when the top third is richer than the
//! bottom one, and *heavy-at-bottom* otherwise.

use crate::model::Model;
use crate::output::Snapshot;
use crate::scenario::Scenario;
use crate::sim::Simulation;
use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// An enrichment within this of 1 counts as no enrichment.
pub const ENRICHMENT_TOLERANCE: f64 = 0.2;

/// A segregation state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum State {
    Mixed,
    HeavyOnTop,
    Sandwich,
    HeavyAtBottom,
}

impl State {
    pub fn name(self) -> &'static str {
        match self {
            State::Mixed => "mixed",
            State::HeavyOnTop => "heavy-on-top",
            State::Sandwich => "sandwich",
            State::HeavyAtBottom => "heavy-at-bottom",
        }
    }
    pub fn parse(s: &str) -> Option<State> {
        [
            State::Mixed,
            State::HeavyOnTop,
            State::Sandwich,
            State::HeavyAtBottom,
        ]
        .into_iter()
        .find(|x| x.name() == s)
    }
    /// The state's colour in the phase diagram.
    pub fn colour(self) -> crate::render::Rgb {
        match self {
            State::Mixed => [200, 200, 200],
            State::HeavyOnTop => [210, 60, 40],
            State::Sandwich => [240, 180, 40],
            State::HeavyAtBottom => [50, 90, 200],
        }
    }
}

/// The state of a profile: enrichment of the heavy species in the [bottom, middle, top] thirds.
pub fn classify(enrichment: [f64; 3]) -> State {
    let [bottom, middle, top] = enrichment;
    if enrichment
        .iter()
        .all(|e| (e - 1.0).abs() <= ENRICHMENT_TOLERANCE)
    {
        State::Mixed
    } else if middle > 1.0 + ENRICHMENT_TOLERANCE && bottom < 1.0 && top < 1.0 {
        State::Sandwich
    } else if top > bottom {
        State::HeavyOnTop
    } else {
        State::HeavyAtBottom
    }
}

/// The heavy species' enrichment in the bed's [bottom, middle, top] thirds (see the module's
/// documentation); `base_z` is the base's height, m.
pub fn enrichment(model: &Model, particles: &[crate::layout::Particle], base_z: f64) -> [f64; 3] {
    let heavy = model.scenario.densest_species() as u32;
    if particles.is_empty() {
        return [1.0; 3];
    }
    let zs: Vec<f64> = particles.iter().map(|p| p.centre()[1] - base_z).collect();
    let h = 2.0 * zs.iter().sum::<f64>() / zs.len() as f64;
    let (mut n, mut nh) = ([0usize; 3], [0usize; 3]);
    for (p, z) in particles.iter().zip(&zs) {
        let k = if h > 0.0 {
            ((3.0 * z / h).floor().max(0.0) as usize).min(2)
        } else {
            0
        };
        n[k] += 1;
        nh[k] += (p.species == heavy) as usize;
    }
    let all = nh.iter().sum::<usize>() as f64 / particles.len() as f64;
    let mut e = [1.0; 3];
    for k in 0..3 {
        if n[k] > 0 && all > 0.0 {
            e[k] = (nh[k] as f64 / n[k] as f64) / all;
        }
    }
    e
}

/// An inclusive range `start:stop:step` of values.
pub fn parse_range(flag: &str, text: &str) -> Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(':').collect();
    let num = |s: &str| -> Result<f64> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| anyhow!("{flag} = {text:?}: {s:?} is not a number"))
    };
    let (a, b, step) = match parts.as_slice() {
        [x] => (num(x)?, num(x)?, 1.0),
        [a, b] => bail!(
            "{flag} = {text:?}: give the step too, START:STOP:STEP (e.g. {}:{}:5), or one value",
            a.trim(),
            b.trim()
        ),
        [a, b, s] => (num(a)?, num(b)?, num(s)?),
        _ => bail!("{flag} = {text:?}: give START:STOP:STEP, e.g. 10:60:5, or one value"),
    };
    if a <= 0.0 || b < a {
        bail!("{flag} = {text:?}: need 0 < START <= STOP");
    }
    if step <= 0.0 {
        bail!("{flag} = {text:?}: STEP must be positive");
    }
    let n = ((b - a) / step + 1e-9).floor() as usize + 1;
    if n > 10_000 {
        bail!("{flag} = {text:?}: {n} values; at most 10000");
    }
    Ok((0..n).map(|k| a + k as f64 * step).collect())
}

/// One member of the ensemble: a point and a replica.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Member {
    pub frequency: f64,
    pub gamma: f64,
    pub replica: u32,
    pub seed: u64,
}

impl Member {
    /// A file-name-safe name, e.g. `f30-g3.5-r0`.
    pub fn name(&self) -> String {
        format!("f{}-g{}-r{}", self.frequency, self.gamma, self.replica)
    }
    /// The scenario of this member: the base one at this frequency, Γ and seed.
    pub fn scenario(&self, base: &Scenario) -> Scenario {
        let mut s = base.clone();
        s.vibration.frequency = self.frequency;
        s.vibration.gamma = Some(self.gamma);
        s.vibration.amplitude = None;
        s.seed = self.seed;
        s
    }
}

/// Every (f, Γ) point times every replica, f slowest.
pub fn members(base: &Scenario, freqs: &[f64], gammas: &[f64], replicas: u32) -> Vec<Member> {
    let mut v = Vec::new();
    for &f in freqs {
        for &g in gammas {
            for r in 0..replicas {
                v.push(Member {
                    frequency: f,
                    gamma: g,
                    replica: r,
                    seed: base.seed.wrapping_add(r as u64),
                });
            }
        }
    }
    v
}

/// What one member gave.
#[derive(Debug, Clone, PartialEq)]
pub struct MemberResult {
    pub member: Member,
    /// How long the member settled before the shaking began, s.
    pub settle_time: f64,
    pub final_delta: f64,
    /// Mean segregation index over the second half of the series.
    pub mean_delta: f64,
    pub enrichment: [f64; 3],
    pub state: State,
    /// The particles at the end (for the equality test against a single run).
    pub particles: Vec<crate::layout::Particle>,
}

/// The Δ as `series.csv` prints it.
fn as_printed(x: f64) -> f64 {
    format!("{x:.7e}").parse().unwrap_or(f64::NAN)
}

/// The summary of a member's run from its records.
fn summarise(
    member: Member,
    settle_time: f64,
    deltas: &[f64],
    profiles: &[[f64; 3]],
    particles: Vec<crate::layout::Particle>,
) -> MemberResult {
    let half = &deltas[deltas.len() / 2..];
    let mean_delta = half.iter().sum::<f64>() / half.len().max(1) as f64;
    let second = &profiles[profiles.len() / 2..];
    let mut e = [0.0; 3];
    for p in second {
        for k in 0..3 {
            e[k] += p[k] / second.len() as f64;
        }
    }
    if second.is_empty() {
        e = [1.0; 3];
    }
    MemberResult {
        member,
        settle_time,
        final_delta: *deltas.last().unwrap_or(&f64::NAN),
        mean_delta,
        enrichment: e,
        state: classify(e),
        particles,
    }
}

/// Runs one member on the CPU, on the calling thread. Records at the steps `vibrobed run`
/// writes them: series rows every `series_interval`, snapshots every `snapshot_interval`, and
/// both at the last step.
pub fn run_member(base: &Scenario, member: &Member) -> Result<MemberResult> {
    run_member_on(base, member, 1)
}

/// [`run_member`] with `threads` CPU threads for the one member (the one-after-another
/// baseline of the ensemble benchmark).
pub fn run_member_on(base: &Scenario, member: &Member, threads: usize) -> Result<MemberResult> {
    let s = member.scenario(base);
    s.validate()
        .map_err(|e| anyhow!("sweep point {}: {e}", member.name()))?;
    let model = Model::new(&s);
    let particles = crate::fill::fill(&model)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .context("a thread pool")?;
    pool.install(|| drive_member(Simulation::cpu(model, particles), member))
}

/// One member alone on a GPU (what a replica of a GPU ensemble is compared against).
pub fn run_member_gpu(
    ctx: &crate::gpu::GpuContext,
    base: &Scenario,
    member: &Member,
) -> Result<MemberResult> {
    let s = member.scenario(base);
    s.validate()
        .map_err(|e| anyhow!("sweep point {}: {e}", member.name()))?;
    let model = Model::new(&s);
    let particles = crate::fill::fill(&model)?;
    let engine = crate::gpu::engine::GpuEngine::new(ctx.clone(), &model, &particles);
    drive_member(Simulation::new(model, Box::new(engine)), member)
}

/// Settles, shakes and records one member's simulation; a signal stops it with
/// [`crate::run::Interrupted`].
fn drive_member(mut sim: Simulation, member: &Member) -> Result<MemberResult> {
    {
        let piece = crate::run::piece(sim.model.params.n_particles as u64);
        let settle_time = match crate::sim::Settling::new(&sim.model, &sim.engine.particles()) {
            None => 0.0,
            Some(mut settling) => sim
                .settle_from(&mut settling, piece, &crate::run::interrupted)
                .map_err(|e| anyhow!("{}: {e}", member.name()))?
                .ok_or(crate::run::Interrupted)?,
        };
        let mut rec = Recorder::new(&sim.model);
        loop {
            let step = sim.step;
            let (row, snap) = rec.wants(step);
            if row || snap {
                let p = sim.engine.particles();
                let f = if row { sim.engine.forces() } else { Vec::new() };
                rec.record(&sim.model, step, &p, row.then_some(&f[..]), snap);
            }
            if step >= rec.total {
                break;
            }
            if crate::run::interrupted() {
                bail!(crate::run::Interrupted);
            }
            sim.advance(rec.next(step).min(step + piece) - step)
                .map_err(|e| anyhow!("{}: {e}", member.name()))?;
        }
        let p = sim.engine.particles();
        Ok(rec.finish(member.clone(), settle_time, p))
    }
}

/// A member's records, taken at the steps `vibrobed run` writes them: series rows every
/// `series_interval`, snapshots every `snapshot_interval`, both at the last step.
pub(crate) struct Recorder {
    /// Steps of the run after settling.
    pub total: u64,
    series_every: u64,
    snap_every: u64,
    deltas: Vec<f64>,
    profiles: Vec<[f64; 3]>,
}

impl Recorder {
    pub fn new(model: &Model) -> Recorder {
        let (s, dt) = (&model.scenario, model.delta_t);
        Recorder {
            total: (s.time.duration / dt).ceil() as u64,
            series_every: ((s.output.series_interval / dt).round() as u64).max(1),
            snap_every: ((s.output.snapshot_interval / dt).round() as u64).max(1),
            deltas: Vec::new(),
            profiles: Vec::new(),
        }
    }

    /// Whether step `step` (after settling) takes a series row, a snapshot.
    pub fn wants(&self, step: u64) -> (bool, bool) {
        (
            step.is_multiple_of(self.series_every) || step == self.total,
            step.is_multiple_of(self.snap_every) || step == self.total,
        )
    }

    /// The next step after `step` that records something.
    pub fn next(&self, step: u64) -> u64 {
        ((step / self.series_every + 1) * self.series_every)
            .min((step / self.snap_every + 1) * self.snap_every)
            .min(self.total)
    }

    /// Records step `step`: a series row when `forces` are given, a profile when `snap`.
    pub fn record(
        &mut self,
        model: &Model,
        step: u64,
        particles: &[crate::layout::Particle],
        forces: Option<&[crate::layout::Force]>,
        snap: bool,
    ) {
        let base_z = model.frame(step).base_z as f64;
        if let Some(f) = forces {
            let t = step as f64 * model.delta_t;
            let r = crate::diagnostics::series_row(model, t, base_z, particles, f);
            self.deltas.push(as_printed(r.segregation_index));
        }
        if snap {
            self.profiles.push(enrichment(model, particles, base_z));
        }
    }

    pub fn finish(
        self,
        member: Member,
        settle_time: f64,
        particles: Vec<crate::layout::Particle>,
    ) -> MemberResult {
        summarise(member, settle_time, &self.deltas, &self.profiles, particles)
    }
}

/// Runs the members on `threads` threads at once (each member on one), in order of the list;
/// `progress` is called after each member.
pub fn run_ensemble(
    base: &Scenario,
    members: &[Member],
    threads: usize,
    progress: impl Fn() + Sync,
) -> Vec<Result<MemberResult>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<Result<MemberResult>>>> =
        Mutex::new((0..members.len()).map(|_| None).collect());
    std::thread::scope(|sc| {
        for _ in 0..threads.max(1).min(members.len().max(1)) {
            sc.spawn(|| loop {
                if crate::run::interrupted() {
                    break;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= members.len() {
                    break;
                }
                let r = run_member(base, &members[k]);
                out.lock().expect("no member panics")[k] = Some(r);
                progress();
            });
        }
    });
    out.into_inner()
        .expect("no member panics")
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(anyhow!(crate::run::Interrupted))))
        .collect()
}

/// The rows of a `sweep.csv` ([`write_csv`]) as results (without the final particles).
pub fn read_csv(path: &Path) -> Result<Vec<MemberResult>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let bad = || anyhow!("{} line {}: not a sweep.csv row", path.display(), k + 1);
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 11 {
            return Err(bad());
        }
        let num = |i: usize| f[i].parse::<f64>().map_err(|_| bad());
        out.push(MemberResult {
            member: Member {
                frequency: num(0)?,
                gamma: num(1)?,
                replica: f[2].parse().map_err(|_| bad())?,
                seed: f[3].parse().map_err(|_| bad())?,
            },
            settle_time: num(4)?,
            final_delta: num(5)?,
            mean_delta: num(6)?,
            enrichment: [num(7)?, num(8)?, num(9)?],
            state: State::parse(f[10]).ok_or_else(bad)?,
            particles: Vec::new(),
        });
    }
    Ok(out)
}

/// The members of `members` already in `DIR/sweep.csv` from an earlier, interrupted run of
/// the same sweep (`DIR/sweep-plan.json` holds its plan), and writes the plan for this one.
/// A folder holding another sweep is refused unless `overwrite`.
pub fn continue_from(
    dir: &Path,
    base: &Scenario,
    members: &[Member],
    overwrite: bool,
) -> Result<Vec<MemberResult>> {
    let plan = serde_json::to_value(Plan {
        scenario: base.clone(),
        members: members.to_vec(),
    })?;
    let plan_path = dir.join("sweep-plan.json");
    let csv = dir.join("sweep.csv");
    let mut done = Vec::new();
    if csv.exists() && !overwrite {
        let old: Option<serde_json::Value> = std::fs::read_to_string(&plan_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        if old.as_ref() != Some(&plan) {
            bail!(
                "{} holds another sweep (its sweep-plan.json differs from this one's): give --overwrite \
                 to replace it, or another --out",
                dir.display()
            );
        }
        done = read_csv(&csv)?
            .into_iter()
            .filter(|r| members.contains(&r.member))
            .collect();
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    crate::output::write_atomic(&plan_path, &serde_json::to_string_pretty(&plan)?)
        .with_context(|| format!("cannot write {}", plan_path.display()))?;
    Ok(done)
}

/// `sweep.csv`: one row per member.
pub fn write_csv(path: &Path, results: &[MemberResult]) -> Result<()> {
    let mut t = String::from(
        "frequency,gamma,replica,seed,settle_time,final_segregation,mean_segregation,enrichment_bottom,enrichment_middle,enrichment_top,state\n",
    );
    for r in results {
        let m = &r.member;
        let _ = writeln!(
            t,
            "{},{},{},{},{:.6e},{:.6e},{:.6e},{:.4},{:.4},{:.4},{}",
            m.frequency,
            m.gamma,
            m.replica,
            m.seed,
            r.settle_time,
            r.final_delta,
            r.mean_delta,
            r.enrichment[0],
            r.enrichment[1],
            r.enrichment[2],
            r.state.name()
        );
    }
    crate::output::write_atomic(path, &t)?;
    Ok(())
}

/// The majority state of each point (ties go to the earlier state in the order mixed,
/// heavy-on-top, sandwich, heavy-at-bottom).
pub fn point_states(results: &[MemberResult]) -> Vec<(f64, f64, State, usize, usize)> {
    let mut points: Vec<(f64, f64)> = Vec::new();
    for r in results {
        let p = (r.member.frequency, r.member.gamma);
        if !points.contains(&p) {
            points.push(p);
        }
    }
    points
        .into_iter()
        .map(|(f, g)| {
            let at: Vec<State> = results
                .iter()
                .filter(|r| r.member.frequency == f && r.member.gamma == g)
                .map(|r| r.state)
                .collect();
            let order = [
                State::Mixed,
                State::HeavyOnTop,
                State::Sandwich,
                State::HeavyAtBottom,
            ];
            let (best, n) = order
                .iter()
                .map(|s| (*s, at.iter().filter(|x| *x == s).count()))
                .fold((State::Mixed, 0), |a, b| if b.1 > a.1 { b } else { a });
            (f, g, best, n, at.len())
        })
        .collect()
}

/// `phase-diagram.png`: one cell per point, f across, Γ up, coloured by the majority state,
/// with the agreement of the replicas written in it, and a legend.
pub fn phase_diagram(path: &Path, results: &[MemberResult], title: &str) -> Result<()> {
    use crate::render::{Canvas, BLACK, WHITE};
    let pts = point_states(results);
    let mut fs: Vec<f64> = pts.iter().map(|p| p.0).collect();
    let mut gs: Vec<f64> = pts.iter().map(|p| p.1).collect();
    fs.sort_by(f64::total_cmp);
    fs.dedup();
    gs.sort_by(f64::total_cmp);
    gs.dedup();
    let cell = 48i64;
    let (left, top, bottom) = (70i64, 40i64, 60i64);
    let w = (left + cell * fs.len() as i64 + 180).max(20 + 12 * title.chars().count() as i64);
    let h = top + cell * gs.len() as i64 + bottom;
    let mut c = Canvas::new(w as u32, h as u32, WHITE);
    c.text(10, 10, title, 2, BLACK);
    for (f, g, s, n, of) in &pts {
        let i = fs.iter().position(|x| x == f).unwrap_or(0) as i64;
        let j = gs.iter().position(|x| x == g).unwrap_or(0) as i64;
        let x0 = left + i * cell;
        let y0 = top + (gs.len() as i64 - 1 - j) * cell;
        c.rect(
            x0 as f64 + 1.0,
            y0 as f64 + 1.0,
            (x0 + cell) as f64 - 1.0,
            (y0 + cell) as f64 - 1.0,
            s.colour(),
        );
        c.text(x0 + 6, y0 + cell / 2 - 7, &format!("{n}/{of}"), 2, BLACK);
    }
    for (i, f) in fs.iter().enumerate() {
        c.text(
            left + i as i64 * cell + 4,
            top + cell * gs.len() as i64 + 8,
            &format!("{f}"),
            1,
            BLACK,
        );
    }
    c.text(left, top + cell * gs.len() as i64 + 30, "f (Hz)", 2, BLACK);
    for (j, g) in gs.iter().enumerate() {
        let y = top + (gs.len() as i64 - 1 - j as i64) * cell + cell / 2 - 4;
        c.text(8, y, &format!("G {g}"), 1, BLACK);
    }
    let lx = left + cell * fs.len() as i64 + 16;
    for (k, s) in [
        State::Mixed,
        State::HeavyOnTop,
        State::Sandwich,
        State::HeavyAtBottom,
    ]
    .iter()
    .enumerate()
    {
        let y = top + k as i64 * 24;
        c.rect(
            lx as f64,
            y as f64,
            (lx + 16) as f64,
            (y + 16) as f64,
            s.colour(),
        );
        c.text(lx + 22, y + 4, s.name(), 1, BLACK);
    }
    c.write_png(path)?;
    Ok(())
}

/// The member list of an emitted or finished sweep (`sweep.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Plan {
    pub scenario: Scenario,
    pub members: Vec<Member>,
}

/// `--emit-jobs DIR`: `DIR/points/NAME.toml` per member, `DIR/jobs.txt` (one `vibrobed run
/// … --backend BACKEND` per line, for GNU parallel; `$VIBROBED` names the binary when it is
/// not `vibrobed` on the PATH), `DIR/sweep.slurm` (a Slurm job array over those lines) and
/// `DIR/sweep.json` for `--collect`.
pub fn emit_jobs(dir: &Path, base: &Scenario, members: &[Member], backend: &str) -> Result<()> {
    let points = dir.join("points");
    std::fs::create_dir_all(&points)
        .with_context(|| format!("cannot create {}", points.display()))?;
    let mut jobs = String::new();
    for m in members {
        let mut s = m.scenario(base);
        s.output.snapshots = true;
        s.output.series = true;
        let file = points.join(format!("{}.toml", m.name()));
        crate::output::write_atomic(&file, &s.to_toml())?;
        let _ = writeln!(
            jobs,
            "${{VIBROBED:-vibrobed}} run points/{name}.toml --out runs/{name} --backend {backend} --quiet",
            name = m.name()
        );
    }
    crate::output::write_atomic(&dir.join("jobs.txt"), &jobs)?;
    let slurm = format!(
        "#!/bin/bash\n# A Slurm job array: one sweep member per task. Submit from this folder:\n#   sbatch sweep.slurm\n# then merge with: vibrobed sweep --collect .\n#SBATCH --job-name=vibrobed-sweep\n#SBATCH --array=0-{}\n#SBATCH --cpus-per-task=1\n#SBATCH --time=24:00:00\n#SBATCH --output=runs/slurm-%A_%a.out\ncd \"${{SLURM_SUBMIT_DIR:-.}}\"\nmkdir -p runs\nexport RAYON_NUM_THREADS=${{SLURM_CPUS_PER_TASK:-1}}\nline=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" jobs.txt)\neval \"$line\"\n",
        members.len().saturating_sub(1)
    );
    crate::output::write_atomic(&dir.join("sweep.slurm"), &slurm)?;
    let plan = Plan {
        scenario: base.clone(),
        members: members.to_vec(),
    };
    crate::output::write_atomic(
        &dir.join("sweep.json"),
        &serde_json::to_string_pretty(&plan)?,
    )?;
    Ok(())
}

/// The result of a member from its `vibrobed run` folder: the series' segregation index and
/// the profiles of its snapshots.
pub fn member_from_run(run: &Path, member: &Member, model: &Model) -> Result<MemberResult> {
    let deltas = crate::output::SeriesTable::read(run)
        .with_context(|| format!("{}: no series.csv (has the job run?)", run.display()))?
        .column("segregation_index")
        .with_context(|| format!("{}: no segregation_index column", run.display()))?;
    let files = crate::export::snapshot_files(run)?;
    let mut profiles = Vec::new();
    let mut last = Vec::new();
    for (p, _) in &files {
        let snap = Snapshot::read(p).map_err(|e| anyhow!("{}: {e}", p.display()))?;
        profiles.push(enrichment(model, &snap.particles, snap.base_z));
        last = snap.particles;
    }
    let settle_time = std::fs::read_to_string(run.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["settle_time_s"].as_f64())
        .with_context(|| format!("{}: no settle_time_s in run.json", run.display()))?;
    Ok(summarise(
        member.clone(),
        settle_time,
        &deltas,
        &profiles,
        last,
    ))
}

/// `--collect DIR`: every member's run folder to `sweep.csv` and `phase-diagram.png`.
pub fn collect(dir: &Path) -> Result<Vec<MemberResult>> {
    let plan: Plan = serde_json::from_str(
        &std::fs::read_to_string(dir.join("sweep.json"))
            .with_context(|| format!("{}: no sweep.json (made by --emit-jobs)", dir.display()))?,
    )?;
    let mut results = Vec::new();
    let mut missing = Vec::new();
    for m in &plan.members {
        let run = dir.join("runs").join(m.name());
        if !run.join("run.json").exists() {
            missing.push(m.name());
            continue;
        }
        let model = Model::new(&m.scenario(&plan.scenario));
        results.push(member_from_run(&run, m, &model)?);
    }
    if !missing.is_empty() {
        bail!(
            "{} of {} members have not finished (no runs/NAME/run.json): {}",
            missing.len(),
            plan.members.len(),
            missing.join(", ")
        );
    }
    finish(dir, &results)?;
    Ok(results)
}

/// Writes `sweep.csv` and `phase-diagram.png`.
pub fn finish(dir: &Path, results: &[MemberResult]) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    write_csv(&dir.join("sweep.csv"), results)?;
    let title = format!(
        "phase diagram: {} points, {} members",
        point_states(results).len(),
        results.len()
    );
    phase_diagram(&dir.join("phase-diagram.png"), results, &title)
}
