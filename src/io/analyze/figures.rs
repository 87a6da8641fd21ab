//! The figures of `analysis.json`, one function an observable (docs/analysis.md).

use super::bed::flight_json;
use super::{column, num, nums, stop_if_asked, RunRecords, MIN_STROBES, PROFILE_BIN_D};
use crate::common::model::G;
use crate::measure::analysis::convection::{self, Drift};
use crate::measure::analysis::gas::{self, GasMean};
use crate::measure::analysis::{
    chambers, concentrates, flight, mean, segregation, surface, tracer, Frame, Grain,
};
use crate::measure::diagnostics::partitions;
use anyhow::{anyhow, Result};
use serde_json::{json, Value};

/// Cells of the intensity of segregation: this many mean diameters a side.
pub const INTENSITY_CELL_D: f64 = 3.0;
/// Cells of the drift field: this many mean diameters a side.
pub const DRIFT_CELL_D: f64 = 2.0;
/// Random relabellings behind the intensity's baseline, per frame.
pub const RELABELLINGS: usize = 20;
/// Series in the JSON keep at most this many points (every k-th row).
pub const MAX_POINTS: usize = 500;

/// What [`all`] makes: the JSON's top-level fields, and what the pictures draw.
pub struct Parts {
    pub fields: Vec<(&'static str, Value)>,
    pub drift: Option<Drift>,
    pub gas: Option<GasMean>,
    /// The time-mean surface profile h(x), m.
    pub surface_mean: Vec<Option<f64>>,
    /// Its spread: the standard deviation of h(x) over the strobe snapshots, m (none where
    /// fewer than two snapshots have the column).
    pub surface_sd: Vec<Option<f64>>,
}

/// Every k-th of `n` items so that at most [`MAX_POINTS`] remain.
fn stride(n: usize) -> usize {
    n.div_ceil(MAX_POINTS).max(1)
}

/// The mean particle diameter of the first strobe snapshot, m.
fn diameter(rec: &RunRecords) -> f64 {
    let g = &rec.strobe[0].grains;
    2.0 * g.iter().map(|g| g.r).sum::<f64>() / g.len().max(1) as f64
}

pub fn all(rec: &RunRecords) -> Result<Parts> {
    let d = diameter(rec);
    let s = &rec.model.scenario;
    let (heavy, light) = (s.densest_species() as u32, s.lightest_species() as u32);
    let two = heavy != light;
    let mut fields = vec![("segregation", segregation_json(rec)?)];
    stop_if_asked()?;
    fields.push((
        "intensity_of_segregation",
        intensity_json(rec, two.then_some(heavy), d)?,
    ));
    stop_if_asked()?;
    fields.push((
        "local_concentrates",
        concentrates_json(rec, two.then_some(heavy), d),
    ));
    stop_if_asked()?;
    fields.push(("profile", profile_json(rec, two.then_some(heavy), d)));
    stop_if_asked()?;
    if !rec.model.earlier.is_empty() {
        // a resume changed the vibration: the flight and the drift are taken per motion
        fields.push((
            "motions",
            json!({
                "definition": "the base's motions, each from its start to the end of a cycle where the next takes over (resume --set); flight cycles and strobe pairs are taken within one motion each, cycle numbers run on",
                "list": rec.model.motions().iter().map(|mo| json!({
                    "frequency_hz": mo.frequency_hz,
                    "amplitude_m": mo.amplitude_m,
                    "gamma": mo.amplitude_m * (2.0 * std::f64::consts::PI * mo.frequency_hz).powi(2) / G,
                    "start_s": mo.start_s,
                    "until_s": num(Some(mo.until_s)),
                    "first_cycle": mo.first_cycle,
                })).collect::<Vec<_>>(),
            }),
        ));
    }
    if s.tracer.is_some() {
        fields.push(("tracer", tracer_json(rec, d)));
    }
    let (conv, drift) = convection_json(rec, d);
    fields.push(("convection", conv));
    stop_if_asked()?;
    let (surf, surface_mean, surface_sd) = surface_json(rec, d);
    fields.push(("surface", surf));
    stop_if_asked()?;
    fields.push(("flight", flight_json(rec, d)?));
    stop_if_asked()?;
    if !partitions(&rec.model).is_empty() {
        fields.push((
            "chambers",
            chambers_json(rec, heavy as usize, light as usize)?,
        ));
    }
    let mut gas_mean = None;
    if let Some(g) = rec.model.gas {
        let m = gas::mean_grid(&rec.gas, g.nx as usize, g.nz as usize).ok_or_else(|| {
            anyhow!(
                "the gas grids are not of the run's {} × {} cells",
                g.nx,
                g.nz
            )
        })?;
        let mut gj = gas_json(&m, [g.h[0] as f64, g.h[1] as f64]);
        // where the air enters the bed from below, grid by grid: its rising channels along the
        // bed's bottom, where the air rises faster than 1 % of Aω somewhere
        let floor = 0.01 * rec.model.amplitude * rec.model.omega;
        let channels: Vec<usize> = rec
            .gas
            .iter()
            .filter_map(|grid| gas::inflow_channels(grid, g.nx as usize, g.nz as usize, floor))
            .collect();
        gj["inflow"] = json!({
            "definition": "per gas grid, along the bed's bottom (each column's lowest cell of void fraction under 0.9), the runs of neighbouring columns where the gas rises at least a quarter of the row's largest |u_z|; over the grids where it rises faster than 1 % of Aω somewhere",
            "grids": channels.len(),
            "of_grids": rec.gas.len(),
            "channels_mean": num(mean(channels.iter().map(|&c| c as f64))),
        });
        fields.push(("gas", gj));
        gas_mean = Some(m);
    }
    Ok(Parts {
        fields,
        drift,
        gas: gas_mean,
        surface_mean,
        surface_sd,
    })
}

fn segregation_json(rec: &RunRecords) -> Result<Value> {
    let (t, mut delta) = (column(rec, "t")?, column(rec, "segregation_index")?);
    // Δ of one species cannot be formed (series.csv holds 0 there): null, as docs/analysis.md
    let s = &rec.model.scenario;
    if s.densest_species() == s.lightest_species() {
        delta.iter_mut().for_each(|d| *d = f64::NAN);
    }
    let half = t.last().copied().unwrap_or(0.0) / 2.0;
    let k = stride(t.len());
    Ok(json!({
        "definition": "Δ = (z̄_heavy − z̄_light)/H_bed from series.csv (positive: heavy on top)",
        "t_s": nums(t.iter().step_by(k).map(|&x| Some(x))),
        "delta": nums(delta.iter().step_by(k).map(|&x| Some(x))),
        "mean": num(mean(delta.iter().copied())),
        "mean_second_half": num(mean(t.iter().zip(&delta).filter(|p| *p.0 >= half).map(|p| *p.1))),
        "final": num(delta.last().copied()),
    }))
}

fn grains(frames: &[Frame]) -> Vec<&[Grain]> {
    frames.iter().map(|f| f.grains.as_slice()).collect()
}

fn concentrates_json(rec: &RunRecords, heavy: Option<u32>, d: f64) -> Value {
    let cell = INTENSITY_CELL_D * d;
    let frames = grains(&rec.strobe);
    let c = heavy.and_then(|h| concentrates::local_concentrates(&frames, h, cell, RELABELLINGS, 1));
    let n = rec.strobe.len();
    // strobe snapshots are one a base cycle: the lifetime in seconds by their mean spacing
    let spacing = (n > 1).then(|| (rec.strobe[n - 1].t - rec.strobe[0].t) / (n - 1) as f64);
    // the same over each half of the snapshots: concentrates that come and go early and hold
    // later average away in the first half's mean field and stand out in the second's
    let h =
        heavy.and_then(|h| concentrates::halves(&frames, h, cell, RELABELLINGS, 1, MIN_STROBES));
    let (first, second) = (h.map(|h| h.0), h.map(|h| h.1));
    let c = c.as_ref();
    json!({
        "excess_first_half": num(first),
        "excess_second_half": num(second),
        "second_half_less_first": num(first.zip(second).map(|(a, b)| b - a)),
        "definition": "Danckwerts' intensity I of the time-averaged heavy fraction over square cells of the strobe snapshots, less I_strata, the same with the species relabelled at random within height strata, particle by particle (the particles whose mean height falls in one cell row share their species out, each keeping its new label in every snapshot): excess = I − I_strata, 0 for a mixed or a layered bed, near 1 for pure clusters side by side (Danckwerts 1952, Appl. Sci. Res. A3, 279); clusters: 4-connected cells whose heavy fraction is more than halfway from their row's to pure; lifetime: the lag at which the autocorrelation of the cells' deviations from their row falls below 1/e",
        "cell_m": cell,
        "cell_diameters": INTENSITY_CELL_D,
        "min_mean_particles_per_cell": concentrates::MIN_PER_CELL,
        "frames": n,
        "relabellings": RELABELLINGS,
        "intensity": num(c.map(|c| c.intensity)),
        "strata_baseline": num(c.map(|c| c.strata_baseline)),
        "excess": num(c.map(|c| c.excess)),
        "cells": c.map(|c| c.cells),
        "clusters": c.map(|c| c.clusters),
        "mean_cluster_cells": num(c.map(|c| c.mean_cluster_cells)),
        "lifetime_cycles": num(c.and_then(|c| c.lifetime_frames)),
        "lifetime_s": num(c.and_then(|c| c.lifetime_frames).zip(spacing).map(|(l, s)| l * s)),
        "lifetime_longer_than_half_the_run": c.map(|c| c.lifetime_frames.is_none()),
    })
}

fn tracer_json(rec: &RunRecords, d: f64) -> Value {
    let band = tracer::NEAR_WALL_D * d;
    let p = tracer::path(
        &grains(&rec.strobe),
        rec.model.scenario.container.width,
        band,
    );
    json!({
        "definition": "the share of the strobe snapshots with the tracer's centre (particle 0) within near_wall_m of a side wall; baseline: the same share for all the particles, what a tracer that goes wherever the bed goes shows",
        "near_wall_m": band,
        "near_wall_diameters": tracer::NEAR_WALL_D,
        "near_walls": num(p.as_ref().map(|p| p.near_walls)),
        "baseline": num(p.as_ref().map(|p| p.baseline)),
        "frames": p.as_ref().map(|p| p.frames),
    })
}

fn intensity_json(rec: &RunRecords, heavy: Option<u32>, d: f64) -> Result<Value> {
    let cell = INTENSITY_CELL_D * d;
    let (mut t, mut i, mut b) = (Vec::new(), Vec::new(), Vec::new());
    if let Some(h) = heavy {
        for (k, f) in rec.strobe.iter().enumerate() {
            stop_if_asked()?;
            t.push(Some(f.t));
            i.push(segregation::intensity(&f.grains, h, cell));
            b.push(segregation::relabelled_intensity(
                &f.grains,
                h,
                cell,
                RELABELLINGS,
                k as u64 + 1,
            ));
        }
    }
    let (mi, mb) = (
        mean(i.iter().flatten().copied()),
        mean(b.iter().flatten().copied()),
    );
    Ok(json!({
        "definition": "Danckwerts: Σ n_i (c_i − c̄)² / (Σ n_i c̄(1 − c̄)) over square cells of the strobe snapshots; baseline: the same positions with the species relabelled at random",
        "cell_m": cell,
        "cell_diameters": INTENSITY_CELL_D,
        "min_particles_per_cell": segregation::MIN_PER_CELL,
        "t_s": nums(t),
        "intensity": nums(i),
        "baseline": nums(b),
        "mean": num(mi),
        "baseline_mean": num(mb),
        "excess_over_baseline": num(mi.zip(mb).map(|(a, b)| a - b)),
    }))
}

fn profile_json(rec: &RunRecords, heavy: Option<u32>, d: f64) -> Value {
    let bin = PROFILE_BIN_D * d;
    let frames = grains(&rec.strobe);
    let c = heavy.map_or(Vec::new(), |h| segregation::profile(&frames, h, bin));
    let width = rec.model.scenario.container.width;
    let phis: Vec<Vec<f64>> = frames
        .iter()
        .map(|g| flight::packing(g, width, bin))
        .collect();
    let n = phis.iter().map(|p| p.len()).max().unwrap_or(0);
    let phi: Vec<Option<f64>> = (0..n)
        .map(|j| {
            Some(
                phis.iter()
                    .map(|p| p.get(j).copied().unwrap_or(0.0))
                    .sum::<f64>()
                    / phis.len() as f64,
            )
        })
        .collect();
    let sw = heavy.and_then(|h| segregation::sandwich(&frames, h));
    json!({
        "definition": "heavy species' number fraction c(z) and packing (area) fraction φ(z) in bins above the base, over the strobe snapshots",
        "bin_m": bin,
        "bin_diameters": PROFILE_BIN_D,
        "z_m": nums((0..c.len().max(n)).map(|j| Some((j as f64 + 0.5) * bin))),
        "heavy_fraction": nums(c),
        "packing_fraction": nums(phi),
        "sandwich": sw.map_or(Value::Null, |s| json!({
            "bottom_quarter": s.bottom,
            "middle_half": s.middle,
            "top_quarter": s.top,
            "threshold": s.threshold,
            "detected": s.detected,
        })),
    })
}

fn convection_json(rec: &RunRecords, d: f64) -> (Value, Option<Drift>) {
    let m = &rec.model;
    let a_omega = m.amplitude * m.omega;
    // consecutive strobe snapshots of one motion of the base each (a resume that changed the
    // vibration leaves more than one)
    let groups: Vec<&[Frame]> = m
        .motions()
        .iter()
        .map(|mo| {
            // within half a step: a strobe's time is its step's
            let half = 0.5 * m.delta_t;
            let a = rec.strobe.partition_point(|f| f.t < mo.start_s - half);
            let b = rec.strobe.partition_point(|f| f.t < mo.until_s - half);
            &rec.strobe[a..b.max(a)]
        })
        .collect();
    let Some(dr) = convection::drift_groups(&groups, m.scenario.container.width, DRIFT_CELL_D * d)
    else {
        return (Value::Null, None);
    };
    let r = convection::rolls(&dr);
    let v = json!({
        "definition": "drift over whole base cycles between consecutive strobe snapshots, averaged in square cells; ψ with u = ∂ψ/∂z, w = −∂ψ/∂x; a roll between each up and down band of the column-mean vertical drift, a band where the mean over cycles of a column's cycle mean exceeds 2 standard errors of those cycle means (each cycle one sample)",
        "band_sigmas": convection::BAND_SIGMAS,
        "cell_m": [dr.cell_x(), dr.cell],
        "nx": dr.nx,
        "nz": dr.nz,
        "cycles": groups.iter().map(|g| g.len().saturating_sub(1)).sum::<usize>(),
        "u_m_per_s": nums(dr.u.iter().map(|&x| Some(x))),
        "w_m_per_s": nums(dr.w.iter().map(|&x| Some(x))),
        "count": dr.count,
        "psi_m2_per_s": nums(dr.psi.iter().map(|&x| Some(x))),
        "rolls": r.rolls.len(),
        "roll_list": r.rolls.iter().map(|x| json!({"x_m": x.x, "sense": x.sense})).collect::<Vec<_>>(),
        "walls": r.walls,
        "speed_m_per_s": num(Some(r.speed)),
        "speed_over_a_omega": num((a_omega > 0.0 && m.earlier.is_empty()).then(|| r.speed / a_omega)),
    });
    (v, Some(dr))
}

/// The surface's JSON, and for the picture the time-mean profile and its spread.
type Surface = (Value, Vec<Option<f64>>, Vec<Option<f64>>);

fn surface_json(rec: &RunRecords, d: f64) -> Surface {
    let width = rec.model.scenario.container.width;
    let n = ((width / d).round() as usize).max(1);
    let (mut t, mut tilt, mut heap, mut peak) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut sum, mut cnt) = (vec![0.0; n], vec![0usize; n]);
    let mut profiles = Vec::with_capacity(rec.strobe.len());
    for f in &rec.strobe {
        let h = surface::profile(&f.grains, width, n);
        for (k, v) in h.iter().enumerate() {
            if let Some(v) = v {
                sum[k] += v;
                cnt[k] += 1;
            }
        }
        t.push(f.t);
        tilt.push(surface::tilt(&h, width));
        let hp = surface::heap(&h, width);
        heap.push(hp.map(|h| h.angle));
        peak.push(hp.map(|h| h.peak));
        profiles.push(h);
    }
    let h_mean: Vec<Option<f64>> = sum
        .iter()
        .zip(&cnt)
        .map(|(&s, &c)| (c > 0).then(|| s / c as f64))
        .collect();
    // the spread about the mean, in a second pass (no cancellation of large squares)
    let surface_sd: Vec<Option<f64>> = (0..n)
        .map(|k| {
            let m = h_mean[k]?;
            let dev: Vec<f64> = profiles
                .iter()
                .filter_map(|h| h[k])
                .map(|v| v - m)
                .collect();
            (dev.len() > 1)
                .then(|| (dev.iter().map(|x| x * x).sum::<f64>() / (dev.len() - 1) as f64).sqrt())
        })
        .collect();
    let flips = surface::flips(&t, &tilt);
    let persistence = surface::persistence(&tilt);
    let span = t
        .last()
        .zip(t.first())
        .map(|(b, a)| b - a)
        .filter(|&s| s > 0.0);
    let v = json!({
        "definition": "h(x): highest particle top touching the bed per column at the strobe phase; tilt: least-squares slope; heap: tent fit a − s|x − x_p|; flips past ±2°",
        "columns": n,
        "column_m": width / n as f64,
        "h_mean_m": nums(h_mean.clone()),
        "t_s": nums(t.iter().map(|&x| Some(x))),
        "tilt_deg": nums(tilt.clone()),
        "heap_deg": nums(heap.clone()),
        "heap_peak_m": nums(peak),
        "tilt_mean_deg": num(mean(tilt.iter().flatten().copied())),
        "tilt_mean_abs_deg": num(mean(tilt.iter().flatten().map(|x| x.abs()))),
        "tilt_of_mean_profile_deg": num(surface::tilt(&h_mean, width)),
        "heap_mean_deg": num(mean(heap.iter().flatten().copied())),
        "heap_of_mean_profile_deg": num(surface::heap(&h_mean, width).map(|h| h.angle)),
        "tilt_flips": flips.at.len(),
        "flip_times_s": flips.at,
        "flip_period_s": num(flips.period),
        "tilt_persistence": num(persistence),
        "tilt_flips_per_s": num(span.map(|s| flips.at.len() as f64 / s)),
    });
    (v, h_mean, surface_sd)
}

fn chambers_json(rec: &RunRecords, heavy: usize, light: usize) -> Result<Value> {
    let s = &rec.model.scenario;
    let n = partitions(&rec.model).len() + 1;
    let t = column(rec, "t")?;
    let mut cols = Vec::new();
    for k in 1..=n {
        let mut per = Vec::new();
        for sp in &s.species {
            per.push(column(rec, &format!("n_{}_chamber{k}", sp.name))?);
        }
        cols.push(per);
    }
    let counts: Vec<Vec<Vec<f64>>> = (0..t.len())
        .map(|r| {
            cols.iter()
                .map(|c| c.iter().map(|v| v[r]).collect())
                .collect()
        })
        .collect();
    let shares = chambers::shares(&counts);
    let k = stride(t.len());
    let per: Vec<Value> = (0..n)
        .map(|c| {
            let sp: serde_json::Map<String, Value> = s
                .species
                .iter()
                .enumerate()
                .map(|(j, x)| {
                    let v = shares.iter().step_by(k).map(|r| Some(r[c][j]));
                    (x.name.clone(), nums(v))
                })
                .collect();
            json!({
                "chamber": c + 1,
                "share": sp,
                "final": s.species.iter().enumerate().map(|(j, x)| (x.name.clone(), num(shares.last().map(|r| r[c][j])))).collect::<serde_json::Map<_, _>>(),
            })
        })
        .collect();
    Ok(json!({
        "definition": "each species' share of its particles per chamber from series.csv; separation: the heavy and light shares of a chamber first differ by more than 0.2",
        "chambers": n,
        "t_s": nums(t.iter().step_by(k).map(|&x| Some(x))),
        "per_chamber": per,
        "separation_time_s": num(if heavy == light { None } else { chambers::separation_time(&t, &shares, heavy, light) }),
    }))
}

fn gas_json(m: &GasMean, h: [f64; 2]) -> Value {
    json!({
        "definition": "gas velocity in the container's frame averaged over the snapshots' gas grids; inside the bed: mean void fraction below 0.9; above: 0.99 or more above the column's bed cells",
        "nx": m.nx,
        "nz": m.nz,
        "cell_m": h,
        "speed_inside_m_per_s": num(m.inside),
        "speed_above_m_per_s": num(m.above),
        "speed_above_max_m_per_s": num(m.above_max),
        "ux_m_per_s": nums(m.ux.iter().map(|&x| Some(x))),
        "uz_m_per_s": nums(m.uz.iter().map(|&x| Some(x))),
        "eps": nums(m.eps.iter().map(|&x| Some(x))),
    })
}
