//! The figures of a run's analysis that the seed's phenomena are judged by: where each is read
//! (JSON pointers into analysis.json), what a report keeps of an analysis, and what in one is
//! not a number.

use serde_json::Value;

/// Where in an analysis (JSON pointers) the measures read their numbers (with the chambers'
/// final shares, `chambers.per_chamber[k].final`).
/// Beside the figures the claims read today, those the next verdicts are to read (issue 41),
/// so that runs kept now serve them: local concentrates, the time-mean surface's heap and the
/// tilt's persistence, the rolls' speed, the chambers' separation time (and, in words,
/// [`KEPT_TEXT`]).
const FIGURES: [&str; 26] = [
    "/gas/inflow/channels_mean",
    "/flight/void_layers/frames_with_heavy_lifted",
    "/analysis_version",
    "/local_concentrates/second_half_less_first",
    "/tracer/near_walls",
    "/tracer/baseline",
    "/analysed/simulated_seconds",
    "/local_concentrates/excess",
    "/local_concentrates/clusters",
    "/local_concentrates/lifetime_cycles",
    "/surface/heap_of_mean_profile_deg",
    "/surface/tilt_persistence",
    "/surface/tilt_flips_per_s",
    "/convection/speed_over_a_omega",
    "/chambers/separation_time_s",
    "/segregation/mean_second_half",
    "/intensity_of_segregation/excess_over_baseline",
    "/convection/rolls",
    "/surface/heap_mean_deg",
    "/surface/tilt_mean_abs_deg",
    "/surface/tilt_of_mean_profile_deg",
    "/flight/void_layers/frames_with_void",
    "/gas/speed_above_m_per_s",
    "/profile/sandwich/top_quarter",
    "/profile/sandwich/middle_half",
    "/profile/sandwich/bottom_quarter",
];

/// What a report keeps of an analysis beside [`FIGURES`] that is words, not a number: the
/// rolls' sense at the walls.
const KEPT_TEXT: [&str; 1] = ["/convection/walls"];

/// A figure of a run's analysis (docs/analysis.md) that one of the seed's phenomena is judged by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measure {
    /// `segregation.mean_second_half`: Δ̄ over the second half of the run.
    Delta,
    /// `local_concentrates.excess`: Danckwerts' intensity of the time-mean heavy fraction
    /// above its relabelling within cell rows (0 for a mixed or a layered bed).
    Concentrates,
    /// `local_concentrates.second_half_less_first`: the excess of the second half's
    /// snapshots less the first half's (concentrates that hold stand out in a mean field).
    ConcentratesLater,
    /// `convection.rolls`: the number of rolls in the drift field.
    Rolls,
    /// The larger of |`surface.heap_of_mean_profile_deg`| and
    /// |`surface.tilt_of_mean_profile_deg`|: the time-mean surface's shape, degrees.
    HeapOrTilt,
    /// |`surface.tilt_of_mean_profile_deg`|: the tilt that survives averaging, degrees.
    Tilt,
    /// `surface.tilt_persistence`: the share of the snapshots whose tilt has the sign most
    /// of them have (0.5 for a level surface, 1 for a tilt held one way).
    TiltHeld,
    /// `flight.void_layers.frames_with_void`: the share of snapshots with a void layer.
    VoidLayers,
    /// `flight.void_layers.frames_with_heavy_lifted`: the share of snapshots with a void
    /// layer under a heavy band and over a light one.
    HeavyLifted,
    /// `gas.speed_above_m_per_s` over Aω, the base's peak speed.
    AirAbove,
    /// `gas.inflow.channels_mean`: the channels by which the air rises into the bed from
    /// below, on average over the gas grids where it does.
    AirInflow,
    /// The smaller of top − middle and bottom − middle of `profile.sandwich`'s heavy fractions.
    Sandwich,
    /// The largest difference between the species' final shares of one chamber.
    Chambers,
    /// `chambers.separation_time_s`, s; a partitioned run whose chambers never separate
    /// gives its whole length (`analysed.simulated_seconds`): it separated later, if at all.
    SeparationTime,
    /// `tracer.near_walls`: the share of the snapshots with the tracer by a side wall.
    TracerNearWalls,
}

impl Measure {
    /// The figure in `analysis` (a run's analysis.json); `a_omega` the base's peak speed, m/s.
    pub fn value(self, a: &Value, a_omega: f64) -> Option<f64> {
        let f = |v: &Value| v.as_f64();
        match self {
            Measure::Delta => f(&a["segregation"]["mean_second_half"]),
            Measure::Concentrates => f(&a["local_concentrates"]["excess"]),
            Measure::ConcentratesLater => f(&a["local_concentrates"]["second_half_less_first"]),
            Measure::Rolls => f(&a["convection"]["rolls"]),
            Measure::HeapOrTilt => {
                let s = &a["surface"];
                Some(
                    f(&s["heap_of_mean_profile_deg"])?
                        .abs()
                        .max(f(&s["tilt_of_mean_profile_deg"])?.abs()),
                )
            }
            Measure::Tilt => f(&a["surface"]["tilt_of_mean_profile_deg"]).map(f64::abs),
            Measure::TiltHeld => f(&a["surface"]["tilt_persistence"]),
            Measure::SeparationTime => {
                a["chambers"]["per_chamber"].as_array()?;
                f(&a["chambers"]["separation_time_s"])
                    .or_else(|| f(&a["analysed"]["simulated_seconds"]))
            }
            Measure::TracerNearWalls => f(&a["tracer"]["near_walls"]),
            Measure::VoidLayers => f(&a["flight"]["void_layers"]["frames_with_void"]),
            Measure::HeavyLifted => f(&a["flight"]["void_layers"]["frames_with_heavy_lifted"]),
            Measure::AirInflow => f(&a["gas"]["inflow"]["channels_mean"]),
            Measure::AirAbove => f(&a["gas"]["speed_above_m_per_s"])
                .map(|v| v / a_omega)
                .filter(|v| v.is_finite()),
            Measure::Sandwich => {
                let s = &a["profile"]["sandwich"];
                let mid = f(&s["middle_half"])?;
                Some((f(&s["top_quarter"])? - mid).min(f(&s["bottom_quarter"])? - mid))
            }
            Measure::Chambers => a["chambers"]["per_chamber"]
                .as_array()?
                .iter()
                .filter_map(|c| {
                    let v: Vec<f64> = c["final"].as_object()?.values().filter_map(f).collect();
                    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                    (v.len() >= 2).then_some(hi - lo)
                })
                .reduce(f64::max),
        }
    }

    /// The part of an analysis that `value` reads, for every measure: what a report keeps of a
    /// run (`<pictures>/runs/<run>.json`) so that a later report judges it without its records.
    pub fn kept(a: &Value) -> Value {
        let mut out = Value::Object(Default::default());
        for path in FIGURES.iter().chain(&KEPT_TEXT) {
            if let Some(v) = a.pointer(path) {
                let mut at = &mut out;
                for key in path[1..].split('/') {
                    at = at
                        .as_object_mut()
                        .expect("an object")
                        .entry(key)
                        .or_insert_with(|| Value::Object(Default::default()));
                }
                *at = v.clone();
            }
        }
        if let Some(chambers) = a["chambers"]["per_chamber"].as_array() {
            let finals: Vec<Value> = chambers
                .iter()
                .map(|c| serde_json::json!({ "final": c["final"].clone() }))
                .collect();
            out["chambers"]["per_chamber"] = Value::Array(finals);
        }
        out
    }

    /// What in an analysis (or the figures a report kept of it) is not a number where the
    /// measures read one: each as "path is value, not a number" (an object on the way, a
    /// string, a list, a boolean). An absent or null figure is not measured, not a fault.
    pub fn faults(a: &Value) -> Vec<String> {
        let mut out = Vec::new();
        let shown = |v: &Value| {
            let s = v.to_string();
            if s.chars().count() > 40 {
                format!("{}…", s.chars().take(40).collect::<String>())
            } else {
                s
            }
        };
        for path in FIGURES {
            let mut at = a;
            let keys: Vec<&str> = path[1..].split('/').collect();
            for (k, key) in keys.iter().enumerate() {
                let here = if k == 0 {
                    "the analysis".to_string()
                } else {
                    keys[..k].join(".")
                };
                match at {
                    Value::Null => break,
                    Value::Object(m) => match m.get(*key) {
                        Some(v) => at = v,
                        None => {
                            at = &Value::Null;
                            break;
                        }
                    },
                    v => {
                        out.push(format!("{here} is {}, not an object of figures", shown(v)));
                        at = &Value::Null;
                        break;
                    }
                }
            }
            if !(at.is_null() || at.is_number()) {
                out.push(format!("{} is {}, not a number", keys.join("."), shown(at)));
            }
        }
        match &a["chambers"]["per_chamber"] {
            Value::Null => {}
            Value::Array(list) => {
                for (k, c) in list.iter().enumerate() {
                    match &c["final"] {
                        Value::Null => {}
                        Value::Object(m) => {
                            for (species, v) in m {
                                if !(v.is_null() || v.is_number()) {
                                    out.push(format!(
                                        "chambers.per_chamber.{k}.final.{species} is {}, not a number",
                                        shown(v)
                                    ));
                                }
                            }
                        }
                        v => out.push(format!(
                            "chambers.per_chamber.{k}.final is {}, not an object of shares",
                            shown(v)
                        )),
                    }
                }
            }
            v => out.push(format!(
                "chambers.per_chamber is {}, not a list of chambers",
                shown(v)
            )),
        }
        out.dedup();
        out
    }

    /// What the figure is, with its unit.
    pub fn figure(self) -> &'static str {
        match self {
            Measure::Delta => "Δ̄, the segregation index over the second half",
            Measure::Concentrates => {
                "Danckwerts' intensity of the time-mean heavy fraction above its within-row relabelling"
            }
            Measure::ConcentratesLater => {
                "that excess over the second half of the snapshots less over the first"
            }
            Measure::Rolls => "seeds with a convection roll in the cycle drift field",
            Measure::HeapOrTilt => "|heap| or |tilt| of the time-mean surface, the larger (°)",
            Measure::Tilt => "|tilt| of the time-mean surface (°)",
            Measure::TiltHeld => "share of the snapshots tilted the way most are",
            Measure::VoidLayers => "share of snapshots with a void layer inside the bed",
            Measure::HeavyLifted => {
                "share of snapshots with a void layer under a heavy band and over a light one"
            }
            Measure::AirAbove => "mean gas speed above the bed over Aω",
            Measure::AirInflow => "channels by which the air rises into the bed from below, a gas grid",
            Measure::Sandwich => "heavy fraction: min(top − middle, bottom − middle)",
            Measure::Chambers => "largest gap between the species' final shares of a chamber",
            Measure::SeparationTime => {
                "time the species' shares of a chamber first differ by 0.2 (s; the run's length if never)"
            }
            Measure::TracerNearWalls => "share of the snapshots with the tracer within 5 d of a side wall",
        }
    }

    /// Decimals to show the figure with.
    pub fn digits(self) -> usize {
        match self {
            Measure::Rolls
            | Measure::HeapOrTilt
            | Measure::Tilt
            | Measure::SeparationTime
            | Measure::AirInflow => 2,
            _ => 3,
        }
    }

    /// Whether the figure is a count a run (whole numbers: judged by the share of seeds with
    /// at least one, its changes by the sign test, judge.rs).
    pub fn is_count(self) -> bool {
        self == Measure::Rolls
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_figures_are_read_from_an_analysis_as_defined() {
        let a = json!({
            "segregation": {"mean_second_half": 0.12},
            "profile": {"sandwich": {"top_quarter": 0.5, "middle_half": 0.2, "bottom_quarter": 0.35}},
            "surface": {"heap_mean_deg": 1.5, "tilt_mean_abs_deg": 3.0, "tilt_of_mean_profile_deg": -2.5,
                        "heap_of_mean_profile_deg": -3.5, "tilt_persistence": 0.85},
            "gas": {"speed_above_m_per_s": 0.002, "inflow": {"channels_mean": 1.7}},
            "chambers": {"per_chamber": [
                {"chamber": 1, "final": {"glass": 0.5, "bronze": 0.1}},
                {"chamber": 2, "final": {"glass": 0.3, "bronze": 0.3}},
                {"chamber": 3, "final": {"glass": 0.2, "bronze": 0.6}}
            ], "separation_time_s": null},
            "analysed": {"simulated_seconds": 4.0},
            "local_concentrates": {"excess": 0.07, "second_half_less_first": -0.01},
            "tracer": {"near_walls": 0.6},
            "flight": {"void_layers": {"frames_with_void": 0.3, "frames_with_heavy_lifted": 0.2}}
        });
        let v = |m: Measure| m.value(&a, 0.1).unwrap();
        println!(
            "sandwich {} chambers {} heap/tilt {} tilt {} air {}",
            v(Measure::Sandwich),
            v(Measure::Chambers),
            v(Measure::HeapOrTilt),
            v(Measure::Tilt),
            v(Measure::AirAbove)
        );
        assert!((v(Measure::Delta) - 0.12).abs() < 1e-12);
        // min(0.5 − 0.2, 0.35 − 0.2)
        assert!((v(Measure::Sandwich) - 0.15).abs() < 1e-12);
        // the largest gap of three chambers, 0.4, 0 and 0.4 (issue 44: two chambers' gaps are
        // always equal, so the smallest passed as well; the middle chamber's 0 tells them apart)
        assert!((v(Measure::Chambers) - 0.4).abs() < 1e-12);
        // the time-mean surface's: max(|−3.5|, |−2.5|), a valley counted as a heap
        assert!((v(Measure::HeapOrTilt) - 3.5).abs() < 1e-12);
        assert!((v(Measure::Tilt) - 2.5).abs() < 1e-12);
        assert!((v(Measure::TiltHeld) - 0.85).abs() < 1e-12);
        assert!((v(Measure::AirAbove) - 0.02).abs() < 1e-12);
        assert!((v(Measure::AirInflow) - 1.7).abs() < 1e-12);
        assert!((v(Measure::Concentrates) - 0.07).abs() < 1e-12);
        assert!((v(Measure::ConcentratesLater) + 0.01).abs() < 1e-12);
        assert!((v(Measure::TracerNearWalls) - 0.6).abs() < 1e-12);
        assert!((v(Measure::VoidLayers) - 0.3).abs() < 1e-12);
        assert!((v(Measure::HeavyLifted) - 0.2).abs() < 1e-12);
        // chambers that never separate: the run's whole length
        assert!((v(Measure::SeparationTime) - 4.0).abs() < 1e-12);
        let mut b = a.clone();
        b["chambers"]["separation_time_s"] = json!(0.8);
        assert_eq!(Measure::SeparationTime.value(&b, 0.1), Some(0.8));
        // no chambers: not measured, whatever the run's length
        b["chambers"] = json!(null);
        assert_eq!(Measure::SeparationTime.value(&b, 0.1), None);
        assert_eq!(Measure::Rolls.value(&a, 0.1), None, "absent: not measured");
    }

    #[test]
    fn what_a_report_keeps_of_an_analysis_gives_every_figure() {
        let a = json!({
            "segregation": {"mean_second_half": 0.12, "t_s": [0.0, 0.1], "delta": [0.0, 0.2]},
            "intensity_of_segregation": {"excess_over_baseline": 0.03, "mean": 0.2},
            "convection": {"rolls": 2, "u_m_per_s": [0.1, 0.2, 0.3]},
            "flight": {"void_layers": {"frames_with_void": 0.25, "mean_count": 1.0}},
            "profile": {"sandwich": {"top_quarter": 0.5, "middle_half": 0.2, "bottom_quarter": 0.35},
                        "heavy_fraction": [0.1, 0.2]},
            "surface": {"heap_mean_deg": 1.5, "tilt_mean_abs_deg": 3.0, "tilt_of_mean_profile_deg": -2.5,
                        "h_mean_m": [0.01, 0.02]},
            "gas": {"speed_above_m_per_s": 0.002, "eps": [0.4, 0.9]},
            "chambers": {"per_chamber": [
                {"chamber": 1, "final": {"glass": 0.7, "bronze": 0.2}, "t_s": [0.0]},
                {"chamber": 2, "final": {"glass": 0.3, "bronze": 0.8}, "t_s": [0.0]}
            ], "separation_time_s": 0.8},
            "local_concentrates": {"excess": 0.4, "clusters": 3, "lifetime_cycles": null, "cells": 12,
                                   "second_half_less_first": 0.05},
            "tracer": {"near_walls": 0.3, "baseline": 0.2, "frames": 100},
            "analysed": {"simulated_seconds": 4.0, "steps": 1000}
        });
        let mut a = a;
        a["surface"]["heap_of_mean_profile_deg"] = json!(-1.2);
        a["surface"]["tilt_persistence"] = json!(0.9);
        a["gas"]["inflow"] = json!({"channels_mean": 1.2, "grids": 10});
        a["flight"]["void_layers"]["frames_with_heavy_lifted"] = json!(0.1);
        let k = Measure::kept(&a);
        // what the next verdicts are to read is kept too, the wall sense in words among it
        let mut b = a.clone();
        b["surface"]["heap_of_mean_profile_deg"] = json!(-1.2);
        b["surface"]["tilt_persistence"] = json!(0.9);
        b["convection"]["walls"] = json!("down at the walls");
        b["convection"]["speed_over_a_omega"] = json!(0.02);
        let kb = Measure::kept(&b);
        for p in [
            "/local_concentrates/excess",
            "/local_concentrates/clusters",
            "/surface/heap_of_mean_profile_deg",
            "/surface/tilt_persistence",
            "/convection/walls",
            "/convection/speed_over_a_omega",
            "/chambers/separation_time_s",
        ] {
            assert_eq!(kb.pointer(p), b.pointer(p), "{p} kept");
        }
        assert!(kb["local_concentrates"].get("cells").is_none());
        assert!(
            Measure::faults(&kb).is_empty(),
            "{:?}",
            Measure::faults(&kb)
        );
        println!("kept {k}");
        for m in [
            Measure::Delta,
            Measure::Concentrates,
            Measure::ConcentratesLater,
            Measure::Rolls,
            Measure::HeapOrTilt,
            Measure::Tilt,
            Measure::TiltHeld,
            Measure::VoidLayers,
            Measure::HeavyLifted,
            Measure::AirAbove,
            Measure::AirInflow,
            Measure::Sandwich,
            Measure::Chambers,
            Measure::SeparationTime,
            Measure::TracerNearWalls,
        ] {
            assert!(m.value(&a, 0.1).is_some(), "{m:?} in the analysis");
            assert_eq!(m.value(&k, 0.1), m.value(&a, 0.1), "{m:?} kept");
        }
        for (key, field) in [
            ("convection", "u_m_per_s"),
            ("segregation", "delta"),
            ("gas", "eps"),
        ] {
            assert!(k[key].get(field).is_none(), "{key}.{field} stays behind");
        }
        // a figure the analysis lacks is not made up
        let k = Measure::kept(&json!({"segregation": {"mean_second_half": 0.1}}));
        assert_eq!(Measure::Rolls.value(&k, 0.1), None);
        assert_eq!(Measure::Chambers.value(&k, 0.1), None);
    }
}
