//! What the seed paper found for each case: its finding, the times of its figures, what the
//! report compares against.

use super::judge::Side;
use serde_json::Value;

/// The paper's cases, as the scenarios name them (each has a `-vacuum` twin).
pub const CASES: [&str; 13] = [
    "mixture-a",
    "mixture-a-20hz-g2.0",
    "mixture-a-30hz-g3.0",
    "mixture-a-40hz-g4.0",
    "mixture-b-30hz-g3.0",
    "mixture-c-200-45hz-g2.25",
    "mixture-c-600-45hz-g2.25",
    "mixture-c-600-9hz-g2.0",
    "partition-cell-45hz-g2.25",
    "table2-1000-6.3hz-g1.6",
    "table2-1000-7.0hz-g2.0",
    "table2-600-6.3hz-g1.6",
    "table2-600-7.0hz-g2.0",
];

/// What the seed reports for each case (SPEC §6), by the scenario file's name.
pub fn seed_finding(case: &str) -> &'static str {
    match case {
        c if c.starts_with("table2-1000") => {
            "segregation with convection, slight heaping; a tilt with 1000 particles"
        }
        c if c.starts_with("table2-600") => "segregation with convection, slight heaping",
        "mixture-a-20hz-g2.0" | "mixture-a-30hz-g3.0" => "nothing happens",
        "mixture-a" | "mixture-a-40hz-g4.0" => {
            "bronze concentrates locally; air currents near the surface"
        }
        c if c.starts_with("mixture-b") => "like Mixture A: local bronze concentration",
        "mixture-c-200-45hz-g2.25" => "bronze clearly on top",
        "mixture-c-600-45hz-g2.25" => "no appreciable segregation",
        c if c.starts_with("mixture-c-600") => "bronze on top and at the bottom",
        c if c.starts_with("partition") => "the species separate between the chambers within 4 s",
        _ => "—",
    }
}

/// The instants, s after the shaking starts, of the seed's frames of each case (its figures
/// 6–11); where the seed gives no instants, or has no figure, None (the report then shows the
/// start, the middle and the end of the run).
pub fn seed_times(case: &str) -> Option<&'static [f64]> {
    match case {
        // Fig. 6a: 600 particles "in nearly 5 sec"
        c if c.starts_with("table2-600") => Some(&[0.0, 5.0]),
        // Fig. 6c–f: 1000 particles after 10, 13, 17 and 19 s
        c if c.starts_with("table2-1000") => Some(&[0.0, 10.0, 13.0, 17.0, 19.0]),
        // Fig. 9: "nearly 5.0 sec"
        c if c.starts_with("mixture-b") => Some(&[0.0, 5.0]),
        // Fig. 10: "nearly 4 sec"
        c if c.starts_with("mixture-c") => Some(&[0.0, 4.0]),
        // Fig. 11a–d: the charge, then 0.6, 1.0 and 4.0 s
        c if c.starts_with("partition") => Some(&[0.0, 0.6, 1.0, 4.0]),
        // Figs. 7 and 8: a–l over about 10 s, instants not given
        _ => None,
    }
}

/// The study of a case's miss (docs/studies/NAME.md), for the phenomenon it diagnoses: the
/// experiment that set the case against what may explain it.
pub fn study(case: &str) -> Option<(&'static str, &'static str)> {
    match case {
        "mixture-c-200-45hz-g2.25" => Some(("heavy on top", "c200-width")),
        "mixture-c-600-9hz-g2.0" => Some(("top and bottom", "c600-9hz-20s")),
        c if c.starts_with("partition") => Some(("chamber separation", "partition-geometry")),
        c if c.contains("7.0hz-g2.0") => Some(("layer separation", "t600-kn")),
        _ => None,
    }
}

/// The duration of the seed's run of each case, s.
pub fn seed_duration(case: &str) -> f64 {
    seed_times(case)
        .and_then(|t| t.last().copied())
        .unwrap_or(10.0)
}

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

/// One phenomenon the seed states for a case: its name, the seed's words, the figure that
/// judges it and the side of its threshold the seed puts it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Claim {
    pub phenomenon: &'static str,
    pub seed_says: &'static str,
    pub measure: Measure,
    pub side: Side,
    /// Judged with air only (the gas near the surface).
    pub air_only: bool,
}

const fn claim(
    phenomenon: &'static str,
    seed_says: &'static str,
    measure: Measure,
    side: Side,
) -> Claim {
    Claim {
        phenomenon,
        seed_says,
        measure,
        side,
        air_only: false,
    }
}

/// The thresholds (docs/results.md says why): Δ̄ of ±0.05 for layering; an intensity 0.05
/// above its baseline for local concentrates; a roll in more than half the seeds for convection; 2° for a
/// heap or a tilt; a void layer in a tenth of the snapshots; a gas speed above the bed of 1 %
/// of Aω; a heavy fraction 0.1 above the middle's in both the top and the bottom quarter; a
/// gap of 0.2 between the species' shares of a chamber; a tilt held one way in 80 % of the
/// snapshots; concentrates that stand out more in the second half than in the first; the
/// tracer by a wall in most snapshots; the chambers separated by 1 s.
pub const DELTA: f64 = 0.05;
pub const CONCENTRATES: f64 = 0.05;
pub const ROLLS: f64 = 0.5;
pub const ANGLE_DEG: f64 = 2.0;
pub const VOIDS: f64 = 0.1;
pub const AIR_ABOVE: f64 = 0.01;
pub const SANDWICH: f64 = 0.1;
pub const CHAMBERS: f64 = 0.2;
pub const HELD: f64 = 0.8;
pub const LATER: f64 = 0.0;
pub const NEAR_WALLS: f64 = 0.5;
pub const SEPARATED_BY_S: f64 = 1.0;
pub const CHANNELS: f64 = 1.5;

/// The phenomena the seed states for `case` (SPEC §6 and the seed's abstract, which places
/// convection at 30/3.5, 40/4 and 30/3 and layer separation at 7 Hz, Γ 2), with the figure and
/// threshold that judge each.
pub fn claims(case: &str) -> Vec<Claim> {
    let no_layers = claim(
        "no layering",
        "no clear-cut layers",
        Measure::Delta,
        Side::Within(DELTA),
    );
    let concentrates = claim(
        "local concentrates",
        "local bronze concentrates",
        Measure::Concentrates,
        Side::Above(CONCENTRATES),
    );
    let convection = claim(
        "convection",
        "convection currents",
        Measure::Rolls,
        Side::Above(ROLLS),
    );
    let air = Claim {
        air_only: true,
        ..claim(
            "air near the surface",
            "air currents near the surface",
            Measure::AirAbove,
            Side::Above(AIR_ABOVE),
        )
    };
    let tracer = claim(
        "tracer near the walls",
        "the tracer moves mostly close to the walls",
        Measure::TracerNearWalls,
        Side::Above(NEAR_WALLS),
    );
    let heavy_on_top = |says| claim("heavy on top", says, Measure::Delta, Side::Above(DELTA));
    match case {
        c if c.starts_with("table2") => {
            let mut v = vec![
                heavy_on_top("high density particles on top"),
                claim(
                    "convection",
                    "convective particle motions",
                    Measure::Rolls,
                    Side::Above(ROLLS),
                ),
                claim(
                    "heaping or tilting",
                    "slight heaping and/or tilting",
                    Measure::HeapOrTilt,
                    Side::Above(ANGLE_DEG),
                ),
            ];
            if c.starts_with("table2-1000") {
                v.push(claim(
                    "tilt",
                    "a tilt that remains stable",
                    Measure::Tilt,
                    Side::Above(ANGLE_DEG),
                ));
                // Fig. 6c–f: the tilt the same way at 10, 13, 17 and 19 s
                v.push(claim(
                    "tilt held",
                    "the tilt stays one way (10, 13, 17, 19 s)",
                    Measure::TiltHeld,
                    Side::Above(HELD),
                ));
                // §5.2: the tracer rises "very close to the boundary walls"
                v.push(claim(
                    "tracer near the walls",
                    "the tracer rises close to the walls",
                    Measure::TracerNearWalls,
                    Side::Above(NEAR_WALLS),
                ));
            }
            if c.contains("7.0hz-g2.0") {
                // the abstract's "layer separation", in its two readings: a void layer inside
                // the bed, and a heavy band lifted off the light one by it
                v.push(claim(
                    "layer separation (a void)",
                    "layer separation",
                    Measure::VoidLayers,
                    Side::Above(VOIDS),
                ));
                v.push(claim(
                    "layer separation (heavy lifted)",
                    "layer separation",
                    Measure::HeavyLifted,
                    Side::Above(VOIDS),
                ));
            }
            v
        }
        // §5.3, Fig. 7: concentrates "less stable … in the initial simulation stages", "stable
        // local bronze concentrates" later; the tracer's movements mostly "very close to the
        // container boundaries"
        "mixture-a" => vec![
            no_layers,
            concentrates,
            claim(
                "concentrates steadier later",
                "unstable early, stable later",
                Measure::ConcentratesLater,
                Side::Above(LATER),
            ),
            convection,
            air,
            Claim {
                air_only: true,
                ..claim(
                    "air from various points",
                    "air introduced from various locations at the bottom",
                    Measure::AirInflow,
                    Side::Above(CHANNELS),
                )
            },
            tracer,
        ],
        // the seed's Figure 8: "a stable tilt formation and clear-cut particle layer
        // segregation was never observed"; the tracer "mostly near to the container walls"
        "mixture-a-40hz-g4.0" => vec![
            no_layers,
            concentrates,
            convection,
            air,
            claim(
                "no stable tilt",
                "a stable tilt was never observed",
                Measure::TiltHeld,
                Side::Below(HELD),
            ),
            tracer,
        ],
        // SPEC §6 has nothing happen at 30 Hz, Γ 3; the seed's abstract places convection
        // there: both are judged
        "mixture-a-30hz-g3.0" => vec![
            claim(
                "no layering",
                "nothing happens",
                Measure::Delta,
                Side::Within(DELTA),
            ),
            claim(
                "no local concentrates",
                "nothing happens",
                Measure::Concentrates,
                Side::Below(CONCENTRATES),
            ),
            claim(
                "convection",
                "convection currents (the abstract)",
                Measure::Rolls,
                Side::Above(ROLLS),
            ),
        ],
        "mixture-a-20hz-g2.0" => vec![
            claim(
                "no layering",
                "nothing happens",
                Measure::Delta,
                Side::Within(DELTA),
            ),
            claim(
                "no local concentrates",
                "nothing happens",
                Measure::Concentrates,
                Side::Below(CONCENTRATES),
            ),
        ],
        // Fig. 9: the tracer "did not patrol in the outer particle bed trajectory close to the
        // rectangular cell walls"
        c if c.starts_with("mixture-b") => vec![
            no_layers,
            concentrates,
            convection,
            claim(
                "tracer away from the walls",
                "the tracer did not patrol close to the walls",
                Measure::TracerNearWalls,
                Side::Below(NEAR_WALLS),
            ),
        ],
        "mixture-c-200-45hz-g2.25" => vec![heavy_on_top("bronze clearly on top")],
        "mixture-c-600-45hz-g2.25" => vec![claim(
            "no layering",
            "no appreciable segregation",
            Measure::Delta,
            Side::Within(DELTA),
        )],
        c if c.starts_with("mixture-c-600") => vec![claim(
            "top and bottom",
            "bronze on top and at the bottom",
            Measure::Sandwich,
            Side::Above(SANDWICH),
        )],
        c if c.starts_with("partition") => vec![
            claim(
                "chamber separation",
                "the species separate between the chambers within 4 s",
                Measure::Chambers,
                Side::Above(CHAMBERS),
            ),
            // Fig. 11b–c: the separation under way at 0.6 s and clear at 1.0 s
            claim(
                "separated by 1 s",
                "separation already at 0.6–1.0 s",
                Measure::SeparationTime,
                Side::Below(SEPARATED_BY_S),
            ),
        ],
        _ => Vec::new(),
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

    #[test]
    fn every_case_states_at_least_one_phenomenon() {
        for case in CASES {
            assert!(!claims(case).is_empty(), "{case}");
        }
        let mut shipped: Vec<String> =
            std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios"))
                .unwrap()
                .filter_map(|e| {
                    let n = e.unwrap().file_name().to_string_lossy().to_string();
                    let n = n.strip_suffix(".toml")?.to_string();
                    (!n.ends_with("-vacuum")).then_some(n)
                })
                .collect();
        shipped.sort();
        assert_eq!(shipped, CASES, "the cases are the shipped scenarios");
        assert_eq!(claims("table2-1000-7.0hz-g2.0").len(), 8);
        assert_eq!(claims("table2-600-6.3hz-g1.6").len(), 3);
        // the seed's Figure 8 (no stable tilt at 40 Hz) and its abstract (convection at
        // 30 Hz, Γ 3) are judged too
        let has = |case: &str, phenomenon: &str, m: Measure| {
            claims(case)
                .iter()
                .any(|c| c.phenomenon == phenomenon && c.measure == m)
        };
        assert!(has(
            "mixture-a-40hz-g4.0",
            "no stable tilt",
            Measure::TiltHeld
        ));
        assert!(has("mixture-a-30hz-g3.0", "convection", Measure::Rolls));
    }
}
