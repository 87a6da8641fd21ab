//! The sweep's files: sweep.csv, the plan a sweep goes on from, the jobs of `--emit-jobs`
//! and what `--collect` merges. Each writer holds the folder's lock ([`lock`]): one sweep,
//! `--emit-jobs` or `--collect` at a time in a folder.

use super::*;
use crate::common::cadence::Cadence;
use crate::io::export::snapshot_files;
use crate::io::lock::lock;
use crate::io::output::write_atomic;
use crate::io::output::SeriesTable;

/// The rows of a `sweep.csv` ([`write_csv`]) as results (without the final particles).
pub fn read_csv(path: &Path) -> Result<Vec<MemberResult>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    parse_csv(&text, &path.display().to_string())
}

/// The rows of a sweep.csv's text (`origin` names it in an error), as [`read_csv`].
pub fn parse_csv(text: &str, origin: &str) -> Result<Vec<MemberResult>> {
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let bad = || anyhow!("{origin} line {}: not a sweep.csv row", k + 1);
        // ten numbers, then the state (a failed member's quoted with its reason)
        let f: Vec<&str> = line.splitn(11, ',').collect();
        if f.len() != 11 {
            return Err(bad());
        }
        let num = |i: usize| f[i].parse::<f64>().map_err(|_| bad());
        let member = Member {
            frequency: num(0)?,
            gamma: num(1)?,
            replica: f[2].parse().map_err(|_| bad())?,
            seed: f[3].parse().map_err(|_| bad())?,
        };
        if let Some(reason) = failure_reason(f[10]) {
            out.push(MemberResult::failed(member, reason));
            continue;
        }
        if f[10].contains(',') {
            return Err(bad());
        }
        out.push(MemberResult {
            member,
            settle_time: num(4)?,
            final_segregation: num(5)?,
            mean_segregation: num(6)?,
            enrichment: [num(7)?, num(8)?, num(9)?],
            state: State::parse(f[10]).ok_or_else(bad)?,
            reason: None,
            particles: Vec::new(),
        });
    }
    Ok(out)
}

/// The state field of a failed member: `"failed: REASON"`, quoted as CSV quotes it.
fn failure_field(reason: &str) -> String {
    format!(
        "\"failed: {}\"",
        reason.replace('"', "\"\"").replace('\n', " ")
    )
}

/// The reason in a failed member's state field, if it is one.
fn failure_reason(field: &str) -> Option<String> {
    let inner = field.strip_prefix('"')?.strip_suffix('"')?;
    let reason = inner.strip_prefix("failed: ")?;
    Some(reason.replace("\"\"", "\""))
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
    let _lock = lock(dir, "the sweep")?;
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
    write_atomic(&plan_path, &serde_json::to_string_pretty(&plan)?)
        .with_context(|| format!("cannot write {}", plan_path.display()))?;
    Ok(done)
}

/// `sweep.csv`: one row per member; a member that failed has NaN figures and the state
/// `"failed: REASON"`.
pub fn write_csv(path: &Path, results: &[MemberResult]) -> Result<()> {
    write_atomic(path, &csv_text(results))?;
    Ok(())
}

/// A cell of the sweep table.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A figure, as sweep.csv prints it.
    Number(f64, Print),
    Count(u64),
    /// The member's state, and why it failed.
    State(&'static str, Option<String>),
}

/// How sweep.csv prints a figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Print {
    /// As Rust prints it (the point's frequency and Γ as given).
    Plain,
    /// Six digits after the point, in exponent form.
    Exp6,
    /// Four digits after the point.
    Fixed4,
}

/// The sweep table's columns and a member's cells in them: the one list of names sweep.csv
/// and Python's `sweep()` and `sweep_table()` use.
pub fn row(r: &MemberResult) -> [(&'static str, Cell); 11] {
    let m = &r.member;
    let n = |x: f64, p: Print| Cell::Number(x, p);
    [
        ("frequency", n(m.frequency, Print::Plain)),
        ("gamma", n(m.gamma, Print::Plain)),
        ("replica", Cell::Count(m.replica as u64)),
        ("seed", Cell::Count(m.seed)),
        ("settle_time", n(r.settle_time, Print::Exp6)),
        ("final_segregation", n(r.final_segregation, Print::Exp6)),
        ("mean_segregation", n(r.mean_segregation, Print::Exp6)),
        ("enrichment_bottom", n(r.enrichment[0], Print::Fixed4)),
        ("enrichment_middle", n(r.enrichment[1], Print::Fixed4)),
        ("enrichment_top", n(r.enrichment[2], Print::Fixed4)),
        ("state", Cell::State(r.state.name(), r.reason.clone())),
    ]
}

impl Cell {
    /// The cell as sweep.csv writes it (a figure of a failed member: nan).
    fn csv(&self) -> String {
        match self {
            Cell::Number(x, _) if x.is_nan() => "nan".into(),
            Cell::Number(x, Print::Plain) => x.to_string(),
            Cell::Number(x, Print::Exp6) => format!("{x:.6e}"),
            Cell::Number(x, Print::Fixed4) => format!("{x:.4}"),
            Cell::Count(k) => k.to_string(),
            Cell::State(_, Some(reason)) => failure_field(reason),
            Cell::State(name, None) => name.to_string(),
        }
    }
}

/// The sweep table's column names, in [`row`]'s order.
pub fn columns() -> Vec<&'static str> {
    row(&MemberResult::failed(Member::default(), String::new()))
        .iter()
        .map(|(name, _)| *name)
        .collect()
}

/// The header of sweep.csv.
pub fn csv_header() -> String {
    columns().join(",") + "\n"
}

/// sweep.csv's text: the header, then one row per member.
pub fn csv_text(results: &[MemberResult]) -> String {
    let mut t = csv_header();
    for r in results {
        let cells: Vec<String> = row(r).iter().map(|(_, c)| c.csv()).collect();
        let _ = writeln!(t, "{}", cells.join(","));
    }
    t
}

/// The member list of an emitted or finished sweep (`sweep.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Plan {
    pub scenario: Scenario,
    pub members: Vec<Member>,
}

/// The scenario of member `m`'s job: its point's, keeping every record.
pub(super) fn job_scenario(base: &Scenario, m: &Member) -> Scenario {
    let mut s = m.scenario(base);
    s.output.snapshots = true;
    s.output.series = true;
    s
}

/// `--emit-jobs DIR`: `DIR/points/NAME.toml` per member, `DIR/jobs.txt` (one `vibrobed run
/// … --backend BACKEND` per line, for GNU parallel; `$VIBROBED` names the binary when it is
/// not `vibrobed` on the PATH), `DIR/sweep.slurm` (a Slurm job array over those lines) and
/// `DIR/sweep.json` for `--collect`.
pub fn emit_jobs(dir: &Path, base: &Scenario, members: &[Member], backend: &str) -> Result<()> {
    let _lock = lock(dir, "the sweep's jobs")?;
    let points = dir.join("points");
    std::fs::create_dir_all(&points)
        .with_context(|| format!("cannot create {}", points.display()))?;
    let mut jobs = String::new();
    for m in members {
        let s = job_scenario(base, m);
        let file = points.join(format!("{}.toml", m.name()));
        write_atomic(&file, &s.to_toml())?;
        let _ = writeln!(
            jobs,
            "${{VIBROBED:-vibrobed}} run points/{name}.toml --out runs/{name} --backend {backend} --quiet",
            name = m.name()
        );
    }
    write_atomic(&dir.join("jobs.txt"), &jobs)?;
    let slurm = format!(
        "#!/bin/bash\n# A Slurm job array: one sweep member per task. Submit from this folder:\n#   sbatch sweep.slurm\n# then merge with: vibrobed sweep --collect .\n#SBATCH --job-name=vibrobed-sweep\n#SBATCH --array=0-{}\n#SBATCH --cpus-per-task=1\n#SBATCH --time=24:00:00\n#SBATCH --output=runs/slurm-%A_%a.out\ncd \"${{SLURM_SUBMIT_DIR:-.}}\"\nmkdir -p runs\nexport RAYON_NUM_THREADS=${{SLURM_CPUS_PER_TASK:-1}}\nline=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" jobs.txt)\neval \"$line\"\n",
        members.len().saturating_sub(1)
    );
    write_atomic(&dir.join("sweep.slurm"), &slurm)?;
    let plan = Plan {
        scenario: base.clone(),
        members: members.to_vec(),
    };
    write_atomic(
        &dir.join("sweep.json"),
        &serde_json::to_string_pretty(&plan)?,
    )?;
    Ok(())
}

/// The result of a member from its `vibrobed run` folder: the series' segregation index and
/// the profiles of its snapshots (each checked whole against `model`).
pub fn member_from_run(run: &Path, member: &Member, model: &Model) -> Result<MemberResult> {
    let series = SeriesTable::read(run).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            anyhow!("{}: no series.csv (has the job run?)", run.display())
        } else {
            anyhow!(e)
        }
    })?;
    let deltas = series
        .column("segregation_index")
        .with_context(|| format!("{}: no segregation_index column", run.display()))?;
    let files = snapshot_files(run)?;
    let mut profiles = Vec::new();
    let mut last = Vec::new();
    for (p, _) in &files {
        let snap = Snapshot::read_for(p, model).map_err(anyhow::Error::msg)?;
        profiles.push(enrichment(model, &snap.particles, snap.base_z));
        last = snap.particles;
    }
    let settle_time = read_json(&run.join("run.json"))?["settle_time_s"]
        .as_f64()
        .with_context(|| format!("{}: no settle_time_s in run.json", run.display()))?;
    Ok(summarise(
        member.clone(),
        settle_time,
        &deltas,
        &profiles,
        last,
    ))
}

/// The JSON file `path`; an error names it.
fn read_json(path: &Path) -> Result<serde_json::Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))
}

/// A scenario's fingerprint: FNV-1a (64 bits) of its JSON with the keys in order.
pub(super) fn scenario_hash(s: &Scenario) -> u64 {
    fnv1a(&serde_json::to_value(s).map_or(String::new(), |v| v.to_string()))
}

/// FNV-1a (64 bits) of `text`'s bytes.
pub(super) fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The fields where two JSON values differ (`a` the plan's, `b` the run's), each as `NAME =
/// RUN'S (the plan's PLAN'S)`, dotted names below `at`.
fn differing(a: &serde_json::Value, b: &serde_json::Value, at: &str, out: &mut Vec<String>) {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let here = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                differing(
                    x.get(k).unwrap_or(&Value::Null),
                    y.get(k).unwrap_or(&Value::Null),
                    &here,
                    out,
                );
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (k, (p, q)) in x.iter().zip(y).enumerate() {
                differing(p, q, &format!("{at}[{k}]"), out);
            }
        }
        _ if a != b => out.push(format!("{at} = {b} (the plan's {a})")),
        _ => {}
    }
}

/// What is wrong with the run of `member` in `run` against the plan's scenario `base`: its
/// run.json must say it finished, and hold the member's point and seed, the planned duration
/// and steps, and otherwise the plan's scenario (the same hash). None when it belongs.
pub(super) fn mismatch(run: &Path, base: &Scenario, member: &Member) -> Result<Option<String>> {
    let path = run.join("run.json");
    let json = read_json(&path)?;
    let status = json["status"].as_str().unwrap_or("(none)");
    if status != "finished" {
        let why = json["reason"]
            .as_str()
            .and_then(|r| r.lines().next())
            .map_or(String::new(), |r| format!(" ({r})"));
        return Ok(Some(format!(
            "its run.json says status {status:?}, not \"finished\"{why}: run it again to its end"
        )));
    }
    let had: Scenario = serde_json::from_value(json["scenario"].clone())
        .with_context(|| format!("{}: no scenario in it", path.display()))?;
    let want = job_scenario(base, member);
    let (f, g) = (had.vibration.frequency, had.vibration.gamma);
    if f != member.frequency || g != Some(member.gamma) {
        let point = match (g, had.vibration.amplitude) {
            (Some(g), _) => format!("f = {f} Hz, Γ = {g}"),
            (None, Some(a)) => format!("f = {f} Hz, amplitude {a} m"),
            (None, None) => format!("f = {f} Hz"),
        };
        return Ok(Some(format!(
            "it ran the point {point}, not this member's f = {} Hz, Γ = {}",
            member.frequency, member.gamma
        )));
    }
    if had.seed != member.seed {
        return Ok(Some(format!(
            "it ran seed {}, not this member's seed {}",
            had.seed, member.seed
        )));
    }
    if had.time.duration != want.time.duration {
        return Ok(Some(format!(
            "it ran for time.duration = {} s, not the planned {} s",
            had.time.duration, want.time.duration
        )));
    }
    let (hash, planned) = (scenario_hash(&had), scenario_hash(&want));
    if hash != planned {
        let mut fields = Vec::new();
        differing(
            &serde_json::to_value(&want)?,
            &serde_json::to_value(&had)?,
            "",
            &mut fields,
        );
        let more = fields.len().saturating_sub(3);
        fields.truncate(3);
        return Ok(Some(format!(
            "it ran another scenario than the plan's (hash {hash:016x}, the plan's {planned:016x}): {}{}",
            fields.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        )));
    }
    let steps = Cadence::new(&Model::new(&want)).total;
    match json["steps"].as_u64() {
        Some(s) if s == steps => Ok(None),
        s => Ok(Some(format!(
            "its run.json says {} steps of shaking, the plan's duration takes {steps}",
            s.map_or("no".to_string(), |s| s.to_string())
        ))),
    }
}

/// `--collect DIR`: every member's run folder to `sweep.csv` and `phase-diagram.png`. Each
/// member's run must belong to the plan in `DIR/sweep.json` (`mismatch`); a plan with no
/// members, or one listing a member (a run folder) twice, is refused.
pub fn collect(dir: &Path) -> Result<Vec<MemberResult>> {
    let path = dir.join("sweep.json");
    if !path.exists() {
        bail!("{}: no sweep.json (made by --emit-jobs)", dir.display());
    }
    let _lock = lock(dir, "the collect")?;
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: no sweep.json (made by --emit-jobs)", dir.display()))?;
    let plan: Plan = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a sweep plan (made by --emit-jobs)",
            path.display()
        )
    })?;
    if plan.members.is_empty() {
        bail!("{}: the plan lists no members", path.display());
    }
    for (k, m) in plan.members.iter().enumerate() {
        if let Some(j) = plan.members[..k].iter().position(|o| o.name() == m.name()) {
            bail!(
                "{}: members {j} and {k} are both {} (one run folder, runs/{}): each member once",
                path.display(),
                m.name(),
                m.name()
            );
        }
    }
    let mut results = Vec::new();
    let mut missing = Vec::new();
    let mut wrong = Vec::new();
    for m in &plan.members {
        let run = dir.join("runs").join(m.name());
        if !run.join("run.json").exists() {
            missing.push(m.name());
            continue;
        }
        if let Some(why) = mismatch(&run, &plan.scenario, m)? {
            wrong.push(format!("{}: {why}", run.display()));
            continue;
        }
        let model = Model::new(&m.scenario(&plan.scenario));
        results.push(member_from_run(&run, m, &model)?);
    }
    if !wrong.is_empty() {
        bail!(
            "{} of {} members' runs do not belong to the plan in {}:\n  {}",
            wrong.len(),
            plan.members.len(),
            path.display(),
            wrong.join("\n  ")
        );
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

/// Writes `sweep.csv` and `phase-diagram.png`, holding the folder's lock (a sweep that holds
/// it already, on this thread, goes on; another writer is refused naming it).
pub fn finish(dir: &Path, results: &[MemberResult]) -> Result<()> {
    let _lock = lock(dir, "the sweep")?;
    write_csv(&dir.join("sweep.csv"), results)?;
    // the scenario and its shaking from the plan, where the folder holds one
    let plan: Option<serde_json::Value> = std::fs::read_to_string(dir.join("sweep-plan.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let of = plan
        .as_ref()
        .and_then(|p| {
            let s = &p["scenario"];
            let d = s["description"].as_str()?;
            let t = s["time"]["duration"].as_f64()?;
            Some(format!(
                " of {}, shaken {t} s each",
                d.split(',').next().unwrap_or(d)
            ))
        })
        .unwrap_or_default();
    let title = format!(
        "phase diagram{of}: {} points, {} members",
        point_states(results).len(),
        results.len()
    );
    phase_diagram(&dir.join("phase-diagram.png"), results, &title)
}
