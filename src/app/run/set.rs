//! `vibrobed resume --set KEY=VALUE`: a parameter of the checkpoint's scenario changed
//! before going on.

use crate::common::model::{Model, Motion};
use crate::common::scenario::Scenario;
use crate::common::scenario::ScenarioError;
use anyhow::{anyhow, bail, Context, Result};

/// The scenario keys `resume --set` may change: none that changes the bed (species,
/// particles, container, fill, seed, tracer) or the gas grid.
const SETTABLE: [&str; 6] = [
    "contact.",
    "vibration.",
    "settle.",
    "output.",
    "time.",
    "gas.",
];
const FIXED_GAS: [&str; 4] = [
    "gas.enabled",
    "gas.cell_size",
    "gas.slab_thickness",
    "gas.inflow",
];

/// `scenario` with each `KEY=VALUE` of `sets` applied (VALUE in TOML: 0.4, true, "text").
pub fn apply_sets(scenario: &Scenario, sets: &[String]) -> Result<Scenario> {
    let mut fields = Vec::new();
    for set in sets {
        let (key, value) = set
            .split_once('=')
            .ok_or_else(|| anyhow!("--set {set:?}: give KEY=VALUE, e.g. gas.sweeps=400"))?;
        let key = key.trim();
        if !SETTABLE.iter().any(|p| key.starts_with(p)) || FIXED_GAS.contains(&key) {
            bail!(
                "--set {key}: a resumed run keeps its bed and gas grid; the keys it may change start with {} \
                 (not {}); to change anything else, edit the scenario and run again",
                SETTABLE.join(", "),
                FIXED_GAS.join(", ")
            );
        }
        let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {}", value.trim()))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .ok_or_else(|| anyhow!("--set {key}: {value:?} is not a TOML value (a number, true/false, or \"text\")"))?;
        fields.push((key.to_string(), value));
    }
    with_fields(scenario, &fields, "--set ")
}

/// `scenario` with each field `key` (dotted: `vibration.frequency`; an item of a list by its
/// index from 0: `species.1.density`) set to its value, read and validated as a scenario file
/// is; errors name the key, after `prefix`.
pub fn with_fields(
    scenario: &Scenario,
    fields: &[(String, toml::Value)],
    prefix: &str,
) -> Result<Scenario> {
    let mut doc: toml::Value =
        toml::from_str(&scenario.to_toml()).context("the scenario as TOML")?;
    for (key, value) in fields {
        let mut at = &mut doc;
        let parts: Vec<&str> = key.split('.').collect();
        for part in &parts[..parts.len() - 1] {
            let list = at.as_array().map(Vec::len);
            at = step_into(at, part).ok_or_else(|| match list {
                Some(n) => anyhow!("{prefix}{key}: {part:?} is not an index of a list of {n}"),
                None => anyhow!("{prefix}{key}: the scenario has no table {part:?}"),
            })?;
        }
        let last = parts[parts.len() - 1];
        match at {
            toml::Value::Table(table) => {
                table.insert(last.to_string(), value.clone());
            }
            toml::Value::Array(items) => {
                let n = items.len();
                let slot = last
                    .parse::<usize>()
                    .ok()
                    .and_then(|k| items.get_mut(k))
                    .ok_or_else(|| {
                        anyhow!("{prefix}{key}: {last:?} is not an index of a list of {n}")
                    })?;
                *slot = value.clone();
            }
            _ => bail!("{prefix}{key}: not a field of a table"),
        }
    }
    let text = toml::to_string(&doc).context("the changed scenario as TOML")?;
    let named = |e: ScenarioError| match prefix.trim_end() {
        "" => anyhow!("{e}"),
        p => anyhow!("{p}: {e}"),
    };
    let s = Scenario::from_toml(&text).map_err(named)?;
    s.validate().map_err(named)?;
    Ok(s)
}

/// The value under `part` of a table, or the item at index `part` of a list of tables
/// (`species.0.density`).
fn step_into<'a>(at: &'a mut toml::Value, part: &str) -> Option<&'a mut toml::Value> {
    match at {
        toml::Value::Table(t) => t.get_mut(part),
        toml::Value::Array(items) => items.get_mut(part.parse::<usize>().ok()?),
        _ => None,
    }
}

/// The model of a checkpoint's scenario changed by `sets` ([`apply_sets`]); the time step
/// must stay (a run's times are step × Δt).
pub fn with_sets(model: &Model, sets: &[String]) -> Result<Model> {
    let mut changed = Model::new(&apply_sets(&model.scenario, sets)?);
    changed.earlier = model.earlier.clone();
    if changed.delta_t != model.delta_t {
        bail!(
            "--set: the change makes Δt {:.6e} s instead of {:.6e} s, and a run keeps its step (its \
             times are step × Δt); give time.delta_t = {:e} with it, or edit the scenario and run again",
            changed.delta_t,
            model.delta_t,
            model.delta_t
        );
    }
    eprintln!(
        "note: {} changed in the checkpoint's scenario",
        sets.join(", ")
    );
    Ok(changed)
}

/// The model a resume at `t` (s after settling) goes on with when `sets` changed the base's
/// motion (`vibration.frequency`, `gamma`, `amplitude`): the base keeps its motion to the
/// end of the cycle it is in, where it is back at its rest height, and the new motion starts
/// there (its `vibration.start`), so the base does not jump; the motion it leaves is kept in
/// [`Model::earlier`] (the checkpoints and run.json carry it), and the strobe's cycle numbers
/// go on from it. A change of `vibration.start` itself is taken only while the base has not
/// started, and not before `t`.
pub fn with_motion_kept(old: &Model, changed: Model, t: f64) -> Result<Model> {
    let (a, b) = (&old.scenario.vibration, &changed.scenario.vibration);
    let same_motion = a.frequency == b.frequency && old.amplitude == changed.amplitude;
    if same_motion && a.start == b.start {
        return Ok(changed);
    }
    let moving = t >= a.start || !old.earlier.is_empty();
    if !moving {
        if b.start < t {
            bail!(
                "--set vibration.start = {}: the run is at t = {t} s already; give a start at or after it",
                b.start
            );
        }
        return Ok(changed);
    }
    if t < a.start {
        bail!(
            "--set: the base's motion changes at t = {} s (a change made by an earlier resume) and \
             the checkpoint is at t = {t} s; resume past that time first, then change it again",
            a.start
        );
    }
    if a.start != b.start {
        bail!(
            "--set vibration.start = {}: the base has moved since t = {} s; a resumed run cannot \
             move its start (change vibration.frequency or vibration.gamma, or run again)",
            b.start,
            a.start
        );
    }
    // the end of the cycle the base is in (where it is now, when that is a cycle's end)
    let cycles = ((t - a.start) * a.frequency).ceil().max(0.0);
    let until = a.start + cycles / a.frequency;
    let mut earlier = old.earlier.clone();
    earlier.push(Motion {
        frequency_hz: a.frequency,
        amplitude_m: old.amplitude,
        start_s: a.start,
        until_s: until,
        first_cycle: old.first_cycle(),
    });
    let mut s = changed.scenario.clone();
    s.vibration.start = until;
    s.validate()
        .map_err(|e| anyhow!("--set: the new motion from t = {until} s: {e}"))?;
    let mut model = Model::new(&s);
    model.earlier = earlier;
    eprintln!(
        "note: the base keeps f = {} Hz, A = {:.4e} m to the end of its cycle at t = {until:.6} s, \
         then shakes at f = {} Hz, A = {:.4e} m (Γ = {:.3}); run.json lists the motions",
        a.frequency, old.amplitude, b.frequency, model.amplitude, model.gamma
    );
    Ok(model)
}
