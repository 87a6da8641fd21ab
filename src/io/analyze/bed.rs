//! The bed's motion as the series gives it — its mass, its flight cycle by cycle — and which
//! strobe snapshots the figures read (the start-up transient left out, one a period of the
//! bed's motion), with analysis.json's record of that choice.

use super::{column, num, nums, RunRecords, PROFILE_BIN_D};
use crate::common::model::{Model, G};
use crate::measure::analysis::{flight, mean, strobe};
use anyhow::Result;
use serde_json::{json, Value};

/// The bed's mass, kg: each species' particle mass times its count.
fn bed_mass(m: &Model) -> f64 {
    (0..m.counts.len())
        .map(|k| m.masses[k] * m.counts[k] as f64)
        .sum()
}

/// The bed's flight over each whole base cycle from the series, every motion with its own
/// start and frequency (a resume that changed the vibration leaves more than one; cycles are
/// numbered on), and each cycle's flight in cycles.
pub(super) fn bed_flight(rec: &RunRecords) -> Result<(Vec<flight::Cycle>, Vec<f64>)> {
    let m = &rec.model;
    let s = &m.scenario;
    let (t, force) = (column(rec, "t")?, column(rec, "base_force")?);
    let mut zc = vec![0.0; t.len()];
    let mass = bed_mass(m);
    for (k, sp) in s.species.iter().enumerate() {
        let w = m.masses[k] * m.counts[k] as f64;
        for (a, z) in zc
            .iter_mut()
            .zip(column(rec, &format!("z_mean_{}", sp.name))?)
        {
            *a += w * z;
        }
    }
    zc.iter_mut()
        .for_each(|z| *z /= mass.max(f64::MIN_POSITIVE));
    let mut cyc = Vec::new();
    let mut in_cycles = Vec::new();
    for mo in m.motions() {
        let rows: Vec<usize> = (0..t.len())
            .filter(|&i| t[i] >= mo.start_s && t[i] < mo.until_s)
            .collect();
        let pick = |v: &[f64]| rows.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        let (tt, ff, zz) = (pick(&t), pick(&force), pick(&zc));
        for mut c in flight::cycles(&tt, &ff, &zz, mo.start_s, mo.frequency_hz, mass * G) {
            c.k += mo.first_cycle;
            in_cycles.push(c.duration * mo.frequency_hz);
            cyc.push(c);
        }
    }
    Ok((cyc, in_cycles))
}

/// Which strobe snapshots the figures read ([`strobe::choose`]) and the analysis's record of
/// it. A run whose vibration changed on resume keeps every snapshot.
pub fn strobe_choice(rec: &RunRecords) -> Result<(strobe::Choice, Value)> {
    let m = &rec.model;
    let n = rec.strobe.len();
    let keep_all = |why: &str| {
        let c = strobe::Choice {
            period_cycles: 1,
            first_cycle: 0,
            used: (0..n).collect(),
            applied: false,
        };
        (c, why.to_string())
    };
    let (choice, note) = if !m.earlier.is_empty() {
        keep_all("the vibration changed on resume: every strobe snapshot is used")
    } else {
        let v = &m.scenario.vibration;
        let phase = m.scenario.output.strobe_phase;
        // each snapshot's cycle, as its file is numbered
        let cycle: Vec<u64> = rec
            .strobe
            .iter()
            .map(|f| ((f.t - v.start) * v.frequency - phase).round().max(0.0) as u64)
            .collect();
        // the lowest tenth of the particles: how high the bed sits above the base
        let low: Vec<f64> = rec
            .strobe
            .iter()
            .map(|f| {
                let mut z: Vec<f64> = f.grains.iter().map(|g| g.z - g.r).collect();
                z.sort_by(f64::total_cmp);
                let k = (z.len() / 10).max(1).min(z.len());
                z[..k].iter().sum::<f64>() / k.max(1) as f64
            })
            .collect();
        let (flights, _) = bed_flight(rec)?;
        let row = m.scenario.output.series_interval;
        let c = strobe::choose(&cycle, &low, &flights, row);
        let note = if c.applied {
            "the start-up transient left out, one snapshot a period of the bed's motion"
        } else {
            "too few cycles to tell a transient or a period: every strobe snapshot is used"
        };
        (c, note.to_string())
    };
    let t_first = choice.used.first().map(|&i| rec.strobe[i].t);
    // whether the bed rests on the base at the strobe: the series row nearest each snapshot
    // used has the base bearing at least 5 % of the bed's weight (flight's own rule)
    let at_rest = {
        let (t, force) = (column(rec, "t")?, column(rec, "base_force")?);
        let weight = bed_mass(m) * G;
        let rests: Vec<bool> = choice
            .used
            .iter()
            .filter_map(|&i| {
                let ts = rec.strobe[i].t;
                let k = t.partition_point(|&x| x < ts);
                let near = [k.checked_sub(1), (k < t.len()).then_some(k)]
                    .into_iter()
                    .flatten()
                    .min_by(|&a, &b| (t[a] - ts).abs().total_cmp(&(t[b] - ts).abs()))?;
                Some(force[near] >= flight::FREE * weight)
            })
            .collect();
        (!rests.is_empty())
            .then(|| rests.iter().filter(|&&r| r).count() as f64 / rests.len() as f64)
    };
    let v = json!({
        "at_rest_share": num(at_rest),
        "definition": "the strobe snapshots the figures read: from the first cycle k0 ≥ 1 from which 3 cycles running each fly within a fifth (or two series rows) of their parity's median flight over the second half; one a period, 2 cycles where the even and odd cycles' median flights differ by more than a fifth, then those of the parity where the bed's lowest tenth sits lower",
        "snapshots": n,
        "used": choice.used.len(),
        "period_cycles": choice.period_cycles,
        "first_cycle": choice.first_cycle,
        "first_used_t_s": num(t_first),
        "applied": choice.applied,
        "note": note,
    });
    Ok((choice, v))
}

/// The flight figures of `analysis.json`: each whole cycle's flight from the series, and the
/// void layers of the snapshots (or the strobe's).
pub(super) fn flight_json(rec: &RunRecords, d: f64) -> Result<Value> {
    let s = &rec.model.scenario;
    let (cyc, in_cycles) = bed_flight(rec)?;
    let (dur, hgt) = flight::mean_flight(&cyc);
    let frames = if rec.snapshots.is_empty() {
        &rec.strobe
    } else {
        &rec.snapshots
    };
    let bin = PROFILE_BIN_D * d;
    let voids: Vec<Vec<f64>> = frames
        .iter()
        .map(|f| flight::voids(&flight::packing(&f.grains, s.container.width, bin), bin))
        .collect();
    let with = voids.iter().filter(|v| !v.is_empty()).count();
    let heavy = s.densest_species() as u32;
    let lifted = (s.densest_species() != s.lightest_species()).then(|| {
        frames
            .iter()
            .zip(&voids)
            .filter(|(f, v)| flight::heavy_lifted(&f.grains, v, heavy))
            .count()
    });
    Ok(json!({
        "definition": "per whole base cycle from series.csv: time the base bears under 5 % of the bed's weight; rise of the centre of mass above the base; void layers: bins under a quarter of the median packing fraction between dense bins",
        "cycles": cyc.len(),
        "cycle": cyc.iter().map(|c| c.k).collect::<Vec<_>>(),
        "duration_s": nums(cyc.iter().map(|c| Some(c.duration))),
        "height_m": nums(cyc.iter().map(|c| Some(c.height))),
        "duration_mean_s": num(dur),
        "duration_mean_cycles": num(mean(in_cycles.iter().copied())),
        "height_mean_m": num(hgt),
        "height_mean_diameters": num(hgt.map(|x| x / d)),
        "void_layers": {
            "frames": frames.len(),
            "from": if rec.snapshots.is_empty() { "strobe" } else { "snapshots" },
            "frames_with_void": num((!frames.is_empty()).then(|| with as f64 / frames.len() as f64)),
            "frames_with_heavy_lifted": num(lifted.filter(|_| !frames.is_empty()).map(|k| k as f64 / frames.len() as f64)),
            "heavy_lifted_definition": "a void layer whose particles above hold a heavy number fraction at least 0.2 above those below: a heavy band lifted off a light one",
            "mean_count": num(mean(voids.iter().map(|v| v.len() as f64))),
            "mean_height_m": num(mean(voids.iter().flatten().copied())),
        },
    }))
}
