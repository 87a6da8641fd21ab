//! One case judged: its runs, the statistics of each claim's figure over them, the verdicts.

use super::*;

/// The statistics of a claim's figure over analysed runs (None: no run gave it), and the
/// runs that did not give it (null or absent in their analysis, or not finite), by name.
pub(super) fn stats_of(c: &Claim, runs: &[Analysed]) -> (Option<Stats>, Vec<String>) {
    let of = if c.measure.is_count() {
        Stats::of_presence
    } else {
        Stats::of
    };
    let v: Vec<Option<f64>> = runs
        .iter()
        .map(|r| {
            c.measure
                .value(&r.analysis, r.a_omega)
                .filter(|x| x.is_finite())
        })
        .collect();
    let missing = runs
        .iter()
        .zip(&v)
        .filter(|(_, x)| x.is_none())
        .map(|(r, _)| r.name.clone())
        .collect();
    (of(&v), missing)
}

/// A claim's figure run by run, with the run's seed (the runs whose figure is measured).
pub(super) fn seeded(c: &Claim, runs: &[Analysed]) -> Vec<(u64, f64)> {
    runs.iter()
        .filter_map(|r| {
            let seed = r.run["scenario"]["seed"].as_u64()?;
            let x = c.measure.value(&r.analysis, r.a_omega)?;
            x.is_finite().then_some((seed, x))
        })
        .collect()
}

/// The statistics of a figure of run.json over runs.
pub(super) fn run_figure(runs: &[Analysed], f: impl Fn(&Value) -> Option<f64>) -> Option<Stats> {
    Stats::of(&runs.iter().map(|r| f(&r.run)).collect::<Vec<_>>())
}

/// One phenomenon of one case, judged.
pub(super) struct Judged {
    pub(super) claim: Claim,
    pub(super) air: Option<Stats>,
    pub(super) vacuum: Option<Stats>,
    pub(super) verdict: Verdict,
    pub(super) vacuum_verdict: Option<Verdict>,
    /// air − vacuum seed by seed ([`paired_change`]).
    pub(super) change: Option<(Stats, Option<bool>)>,
    /// The runs judged whose figure is not measured (left out of its statistics), by name.
    pub(super) unmeasured: Vec<String>,
}

/// The runs of case `name` that are judged, with air and in vacuum (`want` says what each side's
/// runs must be), of one analysis version (its newest run's with air); the others are left out
/// with why. No run with air: the case is not judged (its runs in vacuum are left out too).
#[allow(clippy::too_many_arguments)]
pub(super) fn case_runs<'a>(
    cases: &Path,
    kept: &Path,
    all: &[String],
    name: &str,
    want: impl Fn(bool) -> Want<'a>,
    left: &mut Vec<LeftOut>,
    seen: &mut Vec<String>,
) -> Result<(Vec<Analysed>, Vec<Analysed>)> {
    let mut air = judged_runs(cases, kept, all, name, &want(false), left, seen)?;
    let mut vac = judged_runs(
        cases,
        kept,
        all,
        &format!("{name}-vacuum"),
        &want(true),
        left,
        seen,
    )?;
    // one analysis version a case: that of its newest run with air
    let version = |r: &Analysed| r.analysis["analysis_version"].as_u64().unwrap_or(1);
    if let Some(v) = air.iter().map(version).max() {
        for side in [&mut air, &mut vac] {
            side.retain(|r| {
                let of = version(r);
                if of != v {
                    left.push(LeftOut {
                        run: r.name.clone(),
                        why: format!(
                            "its figures are of analysis version {of}, the case's runs with air of version {v} (figures of two definitions are not set side by side): run the case again, or analyse its folders, with this vibrobed"
                        ),
                    });
                }
                of == v
            });
        }
    }
    if air.is_empty() {
        // no run with air to judge: the case is not in the table; its runs are listed
        for r in &vac {
            left.push(LeftOut {
                run: r.name.clone(),
                why: format!("no run of `{name}` with air is judged to set it beside"),
            });
        }
    }
    Ok((air, vac))
}

/// Each claim the seed makes of case `name` judged over its runs with air and in vacuum.
pub(super) fn judge_claims(name: &str, air: &[Analysed], vac: &[Analysed]) -> Vec<Judged> {
    claims(name)
        .into_iter()
        .map(|c| {
            let (a, mut unmeasured) = stats_of(&c, air);
            let in_vacuum = !c.air_only && !vac.is_empty();
            let v = if in_vacuum {
                let (v, missing) = stats_of(&c, vac);
                unmeasured.extend(missing);
                v
            } else {
                None
            };
            let change = in_vacuum
                .then(|| paired_change(&seeded(&c, air), &seeded(&c, vac), c.measure.is_count()))
                .flatten();
            Judged {
                verdict: verdict(a.as_ref(), c.side),
                vacuum_verdict: in_vacuum.then(|| verdict(v.as_ref(), c.side)),
                change,
                claim: c,
                air: a,
                vacuum: v,
                unmeasured,
            }
        })
        .collect()
}
