//! The claims of the seed that set one case beside another (air stronger at 40 Hz than at
//! 30 Hz), judged on differences paired seed by seed.

use super::judge::{number, paired_change, signed, verdict, Side, Verdict};
use super::seed::study_link;
use std::fmt::Write as _;

/// The claims of the seed that set one case beside another, each judged on the paired
/// differences seed by seed (the cases fill the same bed for a seed: only the vibration
/// differs), as a table after the cases' ("" when neither case has runs); each verdict goes into
/// `tally`.
pub(super) fn between(gas_by_case: &[(String, Vec<(u64, f64)>)], tally: &mut [usize; 4]) -> String {
    let of = |case: &str| {
        gas_by_case
            .iter()
            .find(|(n, _)| n == case)
            .map(|(_, v)| v.as_slice())
    };
    let (a, b) = ("mixture-a-40hz-g4.0", "mixture-a");
    let (Some(va), Some(vb)) = (of(a), of(b)) else {
        return String::new();
    };
    let mut md = String::from(
        "\nBetween cases (each figure paired seed by seed: for one seed the cases fill the same bed and differ in the vibration only; the verdict from the 95 % interval of the paired mean, Student's t):\n\n| cases | phenomenon | seed says | figure | seed's side | paired difference | verdict |\n|---|---|---|---|---|---|---|\n",
    );
    let side = Side::Above(0.0);
    let d = paired_change(va, vb, false);
    let stats = d.as_ref().map(|d| &d.0);
    let v = verdict(stats, side);
    tally[v as usize] += 1;
    let cell = stats.map_or("—".into(), |s| match s.values.len() {
        1 => format!("{} (1 pair)", signed(s.mean, 4)),
        n => format!("{} ± {} ({n} pairs)", signed(s.mean, 4), number(s.se, 4)),
    });
    let _ = writeln!(
        md,
        "| {a} − {b} | air stronger at 40 Hz | air currents somewhat stronger than at 30 Hz (Figs. 7, 8) | mean gas speed above the bed, m/s (40 Hz, Γ 4 less 30 Hz, Γ 3.5) | {side} | {cell} | **{v}** |"
    );
    if v == Verdict::Differs {
        let _ = writeln!(
            md,
            "\n- **air stronger at 40 Hz** differs: the mean gas speed above the bed at 40 Hz, Γ 4 less that at 30 Hz, Γ 3.5 is {cell} m/s, the seed's side {side}; its study: {}.",
            study_link(GAS_STUDY)
        );
    }
    md
}

/// The study (docs/studies/NAME.md) of the gas speeds between the cases.
const GAS_STUDY: &str = "gas-speed";
