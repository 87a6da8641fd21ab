//! Why a run is not what its name says: its scenario is not its case's (all but the seed;
//! in vacuum also the description and the air), or its run.json is not a finished run of this
//! vibrobed with the seed its name gives.

use super::*;

/// What the runs of one side of a case must be.
pub(super) struct Want<'a> {
    /// The case (`<case>`, the run with air).
    pub(super) case: &'a str,
    /// The scenario as run of `<case>` ([`super::runs::case_scenario`]).
    pub(super) scenario: &'a Value,
    /// In vacuum: the runs are `<case>-vacuum…`, without air.
    pub(super) vacuum: bool,
}

/// The vibrobed whose runs this report judges.
const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The reason of a run the health check stopped while it shook (its figures are judged up to
/// the stop); None for any other run, a run that failed while settling among them.
pub(super) fn stopped_by_health_check(run: &Value) -> Option<String> {
    let reason = run["reason"].as_str()?;
    (run["status"].as_str() == Some("failed") && reason.starts_with("health check failed at t = "))
        .then(|| short(reason.lines().next().unwrap_or(reason)))
}

/// Why run.json `run` does not record a run to judge (None: its status is "finished", or the
/// health check stopped it while it shook, [`stopped_by_health_check`]; a run.json without a
/// status is not known to have finished).
pub(super) fn not_finished(run: &Value) -> Option<String> {
    if stopped_by_health_check(run).is_some() {
        return None;
    }
    match run.get("status") {
        Some(Value::String(s)) if s == "finished" => None,
        None | Some(Value::Null) => Some("its run.json records no status".into()),
        Some(s) => {
            let reason = run["reason"]
                .as_str()
                .map_or(String::new(), |r| format!(": {}", short(r)));
            Some(format!("its status is {s}, not \"finished\"{reason}"))
        }
    }
}

/// A text cut to its first line and 160 characters, for a reason in a list.
pub(super) fn short(text: &str) -> String {
    let line = text.lines().next().unwrap_or("");
    if line.chars().count() > 160 || text.lines().nth(1).is_some() {
        format!("{}…", line.chars().take(160).collect::<String>())
    } else {
        line.to_string()
    }
}

/// The paths (dotted) where `got` and `want` differ, leaf by leaf.
fn differences(got: &Value, want: &Value, path: &str, out: &mut Vec<String>) {
    let at = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    match (got, want) {
        (Value::Object(g), Value::Object(w)) => {
            let mut keys: Vec<&String> = g.keys().chain(w.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let null = Value::Null;
                differences(
                    g.get(k.as_str()).unwrap_or(&null),
                    w.get(k.as_str()).unwrap_or(&null),
                    &at(k),
                    out,
                );
            }
        }
        (Value::Array(g), Value::Array(w)) if g.len() == w.len() => {
            for (k, (a, b)) in g.iter().zip(w).enumerate() {
                differences(a, b, &at(&k.to_string()), out);
            }
        }
        (a, b) if a != b => out.push(path.to_string()),
        _ => {}
    }
}

/// Why the scenario as run `got` is not the case's (`want`) with seed `seed` (None: it is).
pub(super) fn scenario_fault(got: &Value, seed: Option<u64>, want: &Want) -> Option<String> {
    if !got.is_object() {
        return Some("its run.json records no scenario".into());
    }
    let case_seed = want.scenario["seed"].as_u64();
    let (name, wanted) = match seed {
        Some(k) => (format!("{}.seed{k}", side(want)), Some(k)),
        None => (side(want), case_seed),
    };
    if got["seed"].as_u64() != wanted {
        return Some(match seed {
            Some(k) => format!(
                "its seed is {}, not {k} as its name `{name}` says",
                got["seed"]
            ),
            None => format!(
                "its seed is {}, not the case's own seed {} (that of `{}`)",
                got["seed"], want.scenario["seed"], want.case
            ),
        });
    }
    if seed.is_some() && seed == case_seed {
        return Some(format!(
            "seed {} is the case's own seed: a second run of `{}`, not another seed",
            got["seed"],
            side(want)
        ));
    }
    let mut g = got.clone();
    let mut w = want.scenario.clone();
    for s in [&mut g, &mut w] {
        if let Some(o) = s.as_object_mut() {
            // the description is prose (its units' spelling has changed): not the physics
            o.remove("seed");
            o.remove("description");
        }
    }
    if want.vacuum {
        w["gas"]["enabled"] = Value::Bool(false);
    } else if got["gas"]["enabled"] != Value::Bool(true) {
        return Some(format!(
            "it runs without air (gas.enabled = {}): not a run of `{}` with air",
            got["gas"]["enabled"], want.case
        ));
    }
    let mut diff = Vec::new();
    differences(&g, &w, "", &mut diff);
    if diff.is_empty() {
        return None;
    }
    let shown: Vec<String> = diff
        .iter()
        .take(4)
        .map(|p| {
            let pointer = format!("/{}", p.replace('.', "/"));
            let value = |v: &Value| {
                v.pointer(&pointer)
                    .map_or("absent".to_string(), |x| short(&x.to_string()))
            };
            format!("{p} = {} (the case's {})", value(&g), value(&w))
        })
        .collect();
    let more = if diff.len() > 4 {
        format!(" and {} more", diff.len() - 4)
    } else {
        String::new()
    };
    let what = if want.vacuum {
        format!(
            "the vacuum twin of `{}`'s (all but the seed, the description and gas.enabled = false)",
            want.case
        )
    } else {
        format!("`{}`'s (all but the seed and the description)", want.case)
    };
    Some(format!(
        "its scenario is not {what}: {}{more}",
        shown.join(", ")
    ))
}

/// The run name of a side's first run: `<case>` or `<case>-vacuum`.
fn side(want: &Want) -> String {
    if want.vacuum {
        format!("{}-vacuum", want.case)
    } else {
        want.case.to_string()
    }
}

/// Why run.json `run` is not one this report judges as run `name` of a case (None: it is):
/// not finished, another vibrobed's, not the case's scenario with the seed its name states, a
/// figure the report reads not a number.
pub(super) fn run_fault(run: &Value, seed: Option<u64>, want: &Want) -> Option<String> {
    if let Some(why) = not_finished(run) {
        return Some(format!("did not finish: {why}"));
    }
    match run.get("vibrobed_version") {
        Some(Value::String(v)) if v == VERSION => {}
        None | Some(Value::Null) => {
            return Some(format!(
                "its run.json records no vibrobed_version (this report is vibrobed {VERSION}'s)"
            ))
        }
        Some(v) => {
            let v = v.as_str().map_or(v.to_string(), str::to_string);
            return Some(format!(
                "written by vibrobed {v}, not this report's vibrobed {VERSION}"
            ));
        }
    }
    if let Some(why) = scenario_fault(&run["scenario"], seed, want) {
        return Some(why);
    }
    if !run["simulated_seconds"].is_number() {
        return Some(format!(
            "simulated_seconds is {}, not a number",
            short(&run["simulated_seconds"].to_string())
        ));
    }
    for p in ["/settled/segregation_index", "/wall_seconds"] {
        if let Some(v) = run.pointer(p) {
            if !(v.is_null() || v.is_number()) {
                return Some(format!(
                    "{} is {}, not a number",
                    p[1..].replace('/', "."),
                    short(&v.to_string())
                ));
            }
        }
    }
    None
}
