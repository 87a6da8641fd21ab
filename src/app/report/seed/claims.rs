//! The seed's claims, case by case: the phenomenon, what the seed says, the figure and the
//! threshold that judge it.

use super::{
    claim, Claim, Measure, Side, AIR_ABOVE, ANGLE_DEG, CHAMBERS, CHANNELS, CONCENTRATES, DELTA,
    HELD, LATER, NEAR_WALLS, ROLLS, SANDWICH, SEPARATED_BY_S, VOIDS,
};

/// The phenomena the seed states for `case` (SPEC §6 and the seed's abstract, which places
/// convection at 30/3.5, 40/4 and 30/3 and layer separation at 7 Hz, Γ 2), with the figure and
/// threshold that judge each.
pub fn claims(case: &str) -> Vec<Claim> {
    if case.starts_with("table2") {
        table2(case)
    } else if case.starts_with("mixture-a") {
        mixture_a(case)
    } else {
        other(case)
    }
}

fn no_layers() -> Claim {
    claim(
        "no layering",
        "no clear-cut layers",
        Measure::Delta,
        Side::Within(DELTA),
    )
}

fn concentrates() -> Claim {
    claim(
        "local concentrates",
        "local bronze concentrates",
        Measure::Concentrates,
        Side::Above(CONCENTRATES),
    )
}

fn convection() -> Claim {
    claim(
        "convection",
        "convection currents",
        Measure::Rolls,
        Side::Above(ROLLS),
    )
}

fn air() -> Claim {
    Claim {
        air_only: true,
        ..claim(
            "air near the surface",
            "air currents near the surface",
            Measure::AirAbove,
            Side::Above(AIR_ABOVE),
        )
    }
}

fn tracer() -> Claim {
    claim(
        "tracer near the walls",
        "the tracer moves mostly close to the walls",
        Measure::TracerNearWalls,
        Side::Above(NEAR_WALLS),
    )
}

fn heavy_on_top(says: &'static str) -> Claim {
    claim("heavy on top", says, Measure::Delta, Side::Above(DELTA))
}

/// Table 2's cases (§5.2, Figs. 5 and 6).
fn table2(c: &str) -> Vec<Claim> {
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

/// Mixture A's cases (§5.3, Figs. 7 and 8; SPEC §6 for 30 Hz, Γ 3 and 20 Hz, Γ 2).
fn mixture_a(case: &str) -> Vec<Claim> {
    match case {
        // §5.3, Fig. 7: concentrates "less stable … in the initial simulation stages", "stable
        // local bronze concentrates" later; the tracer's movements mostly "very close to the
        // container boundaries"
        "mixture-a" => vec![
            no_layers(),
            concentrates(),
            claim(
                "concentrates steadier later",
                "unstable early, stable later",
                Measure::ConcentratesLater,
                Side::Above(LATER),
            ),
            convection(),
            air(),
            Claim {
                air_only: true,
                ..claim(
                    "air from various points",
                    "air introduced from various locations at the bottom",
                    Measure::AirInflow,
                    Side::Above(CHANNELS),
                )
            },
            tracer(),
        ],
        // the seed's Figure 8: "a stable tilt formation and clear-cut particle layer
        // segregation was never observed"; the tracer "mostly near to the container walls"
        "mixture-a-40hz-g4.0" => vec![
            no_layers(),
            concentrates(),
            convection(),
            air(),
            claim(
                "no stable tilt",
                "a stable tilt was never observed",
                Measure::TiltHeld,
                Side::Below(HELD),
            ),
            tracer(),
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
        _ => Vec::new(),
    }
}

/// Mixtures B and C (§5.3, Figs. 9 and 10) and the partitioned container (§5.4, Fig. 11).
fn other(case: &str) -> Vec<Claim> {
    match case {
        // Fig. 9: the tracer "did not patrol in the outer particle bed trajectory close to the
        // rectangular cell walls"
        c if c.starts_with("mixture-b") => vec![
            no_layers(),
            concentrates(),
            convection(),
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
