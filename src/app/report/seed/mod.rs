//! What the seed paper found for each case: its finding, the times of its figures, what the
//! report compares against.

use super::judge::Side;
use super::measure::Measure;

mod claims;
pub use claims::claims;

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

/// The studies of docs/studies/ (their file stems), each with the cases and the phenomena
/// (the claims' names, or the start of them) whose misses it diagnoses: the experiment that set
/// the case against what may explain it.
const STUDIES: &[(&[&str], &str, &str)] = &[
    (MIXTURES_AB, "convection", "mixture-a-rolls"),
    (
        &["mixture-a", "mixture-a-40hz-g4.0", "mixture-b-30hz-g3.0"],
        "local concentrates",
        "concentrates-scale",
    ),
    (
        &[
            "mixture-a",
            "mixture-a-40hz-g4.0",
            "table2-1000-6.3hz-g1.6",
            "table2-1000-7.0hz-g2.0",
        ],
        "tracer near the walls",
        "tracer-path",
    ),
    (&["table2-1000-7.0hz-g2.0"], "tilt held", "tilt-held"),
    (&["mixture-c-200-45hz-g2.25"], "heavy on top", "c200-width"),
    (
        &["mixture-c-600-9hz-g2.0"],
        "top and bottom",
        "c600-9hz-20s",
    ),
    (
        &["partition-cell-45hz-g2.25"],
        "chamber separation",
        "partition-geometry",
    ),
    (
        &["partition-cell-45hz-g2.25"],
        "separated by 1 s",
        "partition-geometry",
    ),
    (
        &["table2-600-7.0hz-g2.0", "table2-1000-7.0hz-g2.0"],
        "layer separation",
        "t600-kn",
    ),
];

/// Mixtures A and B at the points where the seed sees rolls.
const MIXTURES_AB: &[&str] = &[
    "mixture-a",
    "mixture-a-30hz-g3.0",
    "mixture-a-40hz-g4.0",
    "mixture-b-30hz-g3.0",
];

/// The link to study `name` (docs/studies/NAME.md) as docs/results.md writes it.
pub fn study_link(name: &str) -> String {
    format!("[docs/studies/{name}.md](studies/{name}.md)")
}

/// The study (docs/studies/NAME.md: its NAME) of `case`'s `phenomenon`, where one diagnoses it.
pub fn study(case: &str, phenomenon: &str) -> Option<&'static str> {
    STUDIES
        .iter()
        .find(|(cases, p, _)| cases.contains(&case) && phenomenon.starts_with(p))
        .map(|s| s.2)
}

/// The duration of the seed's run of each case, s.
pub fn seed_duration(case: &str) -> f64 {
    seed_times(case)
        .and_then(|t| t.last().copied())
        .unwrap_or(10.0)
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

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn each_study_names_a_written_study_and_claims_the_cases_state() {
        let docs = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/studies");
        for (cases, phenomenon, name) in STUDIES {
            let md = format!("{docs}/{name}.md");
            assert!(std::path::Path::new(&md).is_file(), "{md} is not written");
            for case in *cases {
                assert!(CASES.contains(case), "{case} is not a case of the report");
                let claimed = claims(case)
                    .iter()
                    .any(|c| c.phenomenon.starts_with(phenomenon));
                assert!(claimed, "{case} states no phenomenon {phenomenon:?}");
                assert_eq!(study(case, phenomenon), Some(*name));
            }
        }
        assert_eq!(study("mixture-a", "no layering"), None);
        // the kept report: each "differs" of a case links a study that is written
        let root = env!("CARGO_MANIFEST_DIR");
        let md = std::fs::read_to_string(format!("{root}/docs/results.md")).unwrap();
        let misses: Vec<&str> = md.lines().filter(|l| l.contains("** differs: ")).collect();
        for line in &misses {
            let link = line
                .split("](studies/")
                .nth(1)
                .and_then(|l| l.split(')').next());
            let link = link.unwrap_or_else(|| panic!("no study linked: {line}"));
            let path = format!("{root}/docs/studies/{link}");
            assert!(
                std::path::Path::new(&path).is_file(),
                "{path} is not written"
            );
        }
        assert!(
            !misses.is_empty(),
            "docs/results.md holds no \"differs\" note"
        );
        println!(
            "docs/results.md: {} differs, each linking its study",
            misses.len()
        );
        println!(
            "{} studies, each written and each of its claims stated",
            STUDIES.len()
        );
    }
}
