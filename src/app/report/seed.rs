//! What the seed paper found for each case: its finding, the times of its figures, what the
//! report compares against.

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

/// What the seed's finding means in terms the runs measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Expect {
    /// No layering (local concentrates at most): Δ̄ within ±0.05.
    Mixed,
    /// The heavy species on top: Δ̄ > 0.05.
    HeavyOnTop,
    /// Density segregation, either way: |Δ̄| > 0.05.
    Segregated,
    /// Heavy in the top and the bottom thirds (enrichment above 1 in both).
    TopAndBottom,
    /// The species in different chambers.
    Chambers,
}

pub(crate) fn expectation(case: &str) -> Expect {
    match case {
        c if c.starts_with("table2") => Expect::Segregated,
        "mixture-c-200-45hz-g2.25" => Expect::HeavyOnTop,
        "mixture-c-600-9hz-g2.0" => Expect::TopAndBottom,
        c if c.starts_with("partition") => Expect::Chambers,
        _ => Expect::Mixed,
    }
}

/// The duration of the seed's run of each case, s.
pub(crate) fn seed_duration(case: &str) -> f64 {
    seed_times(case)
        .and_then(|t| t.last().copied())
        .unwrap_or(10.0)
}
