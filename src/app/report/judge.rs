//! The report's judgement of one phenomenon over a case's seeds: the figure's mean and
//! standard error, its 95 % interval (Student's t over the seeds; for the rolls, the share of
//! seeds that show one, with the exact interval of Clopper & Pearson 1934), and whether that interval lies on the
//! seed's side of the stated threshold. What the air changes is judged pair by pair: Student's
//! t over the paired differences, or for counts the exact sign test.

pub use super::tests_of_chance::{clopper_pearson, sign_test, t975};
use std::fmt;

/// Where the seed puts a figure, against its threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Side {
    /// The figure exceeds the threshold.
    Above(f64),
    /// The figure stays under the threshold.
    Below(f64),
    /// The figure's magnitude stays within the threshold: −t ≤ x ≤ t.
    Within(f64),
}

impl fmt::Display for Side {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Side::Above(t) => write!(f, "> {}", short(t)),
            Side::Below(t) => write!(f, "< {}", short(t)),
            Side::Within(t) => write!(f, "within ±{}", short(t)),
        }
    }
}

/// A threshold as written in the report: as few digits as it needs.
fn short(t: f64) -> String {
    let s = format!("{t:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The verdict on one phenomenon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The whole 95 % interval lies on the seed's side of the threshold.
    Agrees,
    /// The interval straddles the threshold (or one seed gives no interval).
    Undecided,
    /// The whole interval lies on the other side.
    Differs,
    /// No seed gave the figure.
    NotMeasured,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Agrees => "agrees",
            Verdict::Undecided => "undecided",
            Verdict::Differs => "differs",
            Verdict::NotMeasured => "not measured",
        })
    }
}

/// A figure over seeds: its values (the finite ones), mean, standard error of the mean and
/// the half-width of its 95 % interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    pub values: Vec<f64>,
    pub mean: f64,
    pub se: f64,
    pub half_width: f64,
    /// For a share of seeds (those showing a phenomenon): its exact 95 % interval
    /// ([`clopper_pearson`]), which takes the place of mean ± half_width.
    pub exact: Option<(f64, f64)>,
}

impl Stats {
    /// The statistics of the finite values among `values`; None when there are none.
    pub fn of(values: &[Option<f64>]) -> Option<Stats> {
        let v: Vec<f64> = values
            .iter()
            .flatten()
            .copied()
            .filter(|x| x.is_finite())
            .collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len() as f64;
        // each value over n, then the sum: values near f64::MAX average without overflowing
        let mean = v.iter().map(|x| x / n).sum::<f64>();
        let (se, half_width) = if v.len() < 2 {
            (f64::NAN, f64::INFINITY)
        } else {
            let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
            let se = (var / n).sqrt();
            (se, t975(v.len() - 1) * se)
        };
        Some(Stats {
            values: v,
            mean,
            se,
            half_width,
            exact: None,
        })
    }

    /// The share of the seeds whose count (rolls, whole numbers ≥ 0) is at least one, with
    /// its exact interval ([`clopper_pearson`]): a count that a box bounds to a few, and that
    /// is 1 in every seed, has no spread for Student's t to work with, and is better read as
    /// "how many seeds show it". None when no value is a finite count ≥ 0.
    pub fn of_presence(values: &[Option<f64>]) -> Option<Stats> {
        let shown: Vec<Option<f64>> = values
            .iter()
            .map(|v| {
                v.filter(|x| x.is_finite() && *x >= 0.0 && x.fract() == 0.0)
                    .map(|x| if x >= 1.0 { 1.0 } else { 0.0 })
            })
            .collect();
        let mut s = Stats::of(&shown)?;
        let n = s.values.len();
        let k = s.values.iter().filter(|&&x| x > 0.0).count();
        s.exact = Some(clopper_pearson(k, n));
        Some(s)
    }

    /// The 95 % interval, (low, high).
    pub fn interval(&self) -> (f64, f64) {
        self.exact
            .unwrap_or((self.mean - self.half_width, self.mean + self.half_width))
    }

    /// "mean ± s.e. (n)", in `digits` decimals ("mean (1 seed)" for one), as [`number`]
    /// writes them: a spread that overflows is "± undefined".
    pub fn cell(&self, digits: usize) -> String {
        let n = self.values.len();
        if let Some((lo, hi)) = self.exact {
            let k = self.values.iter().filter(|&&x| x > 0.0).count();
            return format!(
                "{k} of {n} seeds (95 % {}–{})",
                number(lo, digits),
                number(hi, digits)
            );
        }
        if n < 2 {
            format!("{} (1 seed)", signed(self.mean, digits))
        } else {
            format!(
                "{} ± {} ({n})",
                signed(self.mean, digits),
                number(self.se, digits)
            )
        }
    }
}

/// A figure as the report writes it: `digits` decimals up to a million, else three
/// significant decimals with an exponent (1e308 is "1.000e308", not 309 digits); a value that
/// is not finite (a spread that overflowed) is "undefined".
pub fn number(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        "undefined".into()
    } else if x.abs() >= 1e6 {
        format!("{x:.3e}")
    } else {
        format!("{x:.digits$}")
    }
}

/// [`number`] with its sign ("+0.120", "-1.000e308").
pub fn signed(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        "undefined".into()
    } else if x.abs() >= 1e6 {
        format!("{x:+.3e}")
    } else {
        format!("{x:+.digits$}")
    }
}

/// The verdict of `stats` against `side`: "agrees" only where the whole 95 % interval lies on
/// the seed's side of the threshold, "differs" where it lies wholly on the other side,
/// "undecided" where it straddles it (as one seed's unbounded interval always does; a share's
/// exact interval is bounded from one seed on).
pub fn verdict(stats: Option<&Stats>, side: Side) -> Verdict {
    let Some(s) = stats else {
        return Verdict::NotMeasured;
    };
    let (lo, hi) = s.interval();
    let (yes, no) = match side {
        Side::Above(t) => (lo > t, hi <= t),
        Side::Below(t) => (hi < t, lo >= t),
        Side::Within(t) => (lo >= -t && hi <= t, lo > t || hi < -t),
    };
    if yes {
        Verdict::Agrees
    } else if no {
        Verdict::Differs
    } else {
        Verdict::Undecided
    }
}

/// The seeds the 95 % interval would need to clear `side`'s threshold if the figure kept its
/// mean and its seeds' spread (for a share of seeds, that share): None where it already
/// decides, or where 100 seeds would not (a mean on the threshold).
pub fn seeds_to_decide(s: &Stats, side: Side) -> Option<usize> {
    let n0 = s.values.len();
    if n0 == 0 || verdict(Some(s), side) != Verdict::Undecided {
        return None;
    }
    // the same figure over n seeds, judged by the one rule of [`verdict`]
    (n0.max(2)..=100).find(|&n| {
        let mut at = s.clone();
        if s.exact.is_some() {
            at.exact = Some(clopper_pearson((s.mean * n as f64).round() as usize, n));
        } else if n0 < 2 {
            return false;
        } else {
            at.half_width = t975(n - 1) * s.se * (n0 as f64).sqrt() / (n as f64).sqrt();
        }
        verdict(Some(&at), side) != Verdict::Undecided
    })
}

/// How far a mean misses the seed's side of its threshold (positive: by how much it misses;
/// the figure's own units).
pub fn miss(mean: f64, side: Side) -> f64 {
    match side {
        Side::Above(t) => t - mean,
        Side::Below(t) => mean - t,
        Side::Within(t) => mean.abs() - t,
    }
}

/// What the air changes in a figure, seed by seed: the paired differences air − vacuum over
/// the seeds run both ways (a seed fills the same bed with and without air, so each pair
/// differs by the air alone), their [`Stats`], and whether the 95 % interval of their mean
/// (Student's t over the pairs) excludes 0 (None below two pairs). For a count the
/// differences are whole numbers that Student's t fits badly: the air changes it where the
/// exact sign test over the pairs that differ gives p < 0.05 (six pairs all one way at least).
/// Seeds run one way only are left out of it.
pub fn paired_change(
    air: &[(u64, f64)],
    vacuum: &[(u64, f64)],
    count: bool,
) -> Option<(Stats, Option<bool>)> {
    let d: Vec<Option<f64>> = air
        .iter()
        .filter_map(|&(seed, a)| {
            vacuum
                .iter()
                .find(|v| v.0 == seed)
                .map(|&(_, v)| Some(a - v))
        })
        .collect();
    let s = Stats::of(&d)?;
    let changes = (s.values.len() >= 2).then(|| {
        if count {
            let plus = s.values.iter().filter(|&&x| x > 0.0).count();
            let minus = s.values.iter().filter(|&&x| x < 0.0).count();
            sign_test(plus, minus) < 0.05
        } else {
            let (lo, hi) = s.interval();
            lo > 0.0 || hi < 0.0
        }
    });
    Some((s, changes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[f64]) -> Stats {
        Stats::of(&v.iter().map(|&x| Some(x)).collect::<Vec<_>>()).unwrap()
    }

    #[test]
    fn the_interval_uses_students_t_over_the_seeds() {
        // five seeds 1..5: mean 3, s.d. √2.5, s.e. √0.5, t(4) = 2.776
        let st = s(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        let want = 2.776 * 0.5f64.sqrt();
        println!(
            "mean {} s.e. {} half width {} (want {want})",
            st.mean, st.se, st.half_width
        );
        assert!((st.mean - 3.0).abs() < 1e-12);
        assert!((st.half_width - want).abs() < 1e-9);
        assert_eq!(st.cell(2), "+3.00 ± 0.71 (5)");
    }

    #[test]
    fn agrees_only_where_the_whole_interval_is_on_the_seeds_side() {
        let tight = s(&[0.10, 0.11, 0.09, 0.10, 0.10]); // 0.10 ± 0.009 (95 %)
        let wide = s(&[0.0, 0.2, 0.05, 0.15, 0.1]); // 0.10 ± 0.10
        let low = s(&[0.0, 0.01, -0.01, 0.0, 0.0]);
        assert_eq!(verdict(Some(&tight), Side::Above(0.05)), Verdict::Agrees);
        assert_eq!(verdict(Some(&wide), Side::Above(0.05)), Verdict::Undecided);
        assert_eq!(verdict(Some(&low), Side::Above(0.05)), Verdict::Differs);
        assert_eq!(verdict(Some(&low), Side::Within(0.05)), Verdict::Agrees);
        assert_eq!(verdict(Some(&tight), Side::Within(0.05)), Verdict::Differs);
        assert_eq!(verdict(Some(&wide), Side::Within(0.05)), Verdict::Undecided);
        assert_eq!(verdict(Some(&low), Side::Below(0.05)), Verdict::Agrees);
        assert_eq!(verdict(Some(&tight), Side::Below(0.05)), Verdict::Differs);
        // an interval across the threshold is undecided below it too (issue 44: `lo >= t`
        // turned to `hi >= t` called it "differs")
        assert_eq!(verdict(Some(&wide), Side::Below(0.05)), Verdict::Undecided);
        // a negative mean far below −t is outside "within" too
        assert_eq!(
            verdict(Some(&s(&[-0.2, -0.21, -0.19])), Side::Within(0.05)),
            Verdict::Differs
        );
        // one seed gives no interval: never agrees, never differs
        assert_eq!(
            verdict(Some(&s(&[0.3])), Side::Above(0.05)),
            Verdict::Undecided
        );
        assert_eq!(verdict(None, Side::Above(0.05)), Verdict::NotMeasured);
        assert_eq!(
            Stats::of(&[None, Some(f64::NAN)]),
            None,
            "no finite value: not measured"
        );
    }

    #[test]
    fn the_air_changes_a_figure_where_the_paired_interval_excludes_zero() {
        // seeds 1-3 with air 0.10, 0.11, 0.09 and in vacuum 0.00, 0.01, -0.01: each pair
        // differs by 0.10 exactly, so the interval is 0.10 ± 0 however the seeds scatter
        let a = [(1, 0.10), (2, 0.11), (3, 0.09)];
        let v = [(1, 0.00), (2, 0.01), (3, -0.01)];
        let (d, changes) = paired_change(&a, &v, false).unwrap();
        println!(
            "air − vacuum {} ± {} over {} pairs",
            d.mean,
            d.se,
            d.values.len()
        );
        assert!((d.mean - 0.1).abs() < 1e-12 && d.se < 1e-12 && changes == Some(true));
        // the same values paired otherwise: the seeds' own scatter is no longer cancelled
        let shuffled = [(1, 0.01), (2, -0.01), (3, 0.00)];
        let (d2, _) = paired_change(&a, &shuffled, false).unwrap();
        assert!((d2.mean - 0.1).abs() < 1e-12 && d2.se > 0.005, "{d2:?}");
        // a difference within the pairs' scatter does not change the figure
        let close = [(1, 0.12), (2, 0.08), (3, 0.10)];
        assert_eq!(paired_change(&a, &close, false).unwrap().1, Some(false));
        // a seed run one way only is left out; one pair gives no interval
        let (one, c) = paired_change(&a, &[(2, 0.0), (7, 0.5)], false).unwrap();
        assert_eq!((one.values.len(), c), (1, None));
        assert!(paired_change(&a, &[(9, 0.0)], false).is_none());
        assert!((miss(0.02, Side::Above(0.05)) - 0.03).abs() < 1e-12);
        assert!((miss(-0.12, Side::Within(0.05)) - 0.07).abs() < 1e-12);
    }

    #[test]
    fn rolls_are_judged_by_the_share_of_seeds_that_show_one() {
        // Clopper-Pearson against the beta quantiles: 3 of 3 (0.2924, 1), 0 of 5 (0, 0.5218),
        // 6 of 6 (0.5407, 1), 2 of 5 (0.0527, 0.8534)
        for (k, n, lo, hi) in [
            (3, 3, 0.2924, 1.0),
            (0, 5, 0.0, 0.5218),
            (6, 6, 0.5407, 1.0),
            (2, 5, 0.0527, 0.8534),
        ] {
            let (l, h) = clopper_pearson(k, n);
            println!("{k} of {n}: ({l:.4}, {h:.4}), want ({lo}, {hi})");
            assert!((l - lo).abs() < 2e-4 && (h - hi).abs() < 2e-4);
        }
        let c = |v: &[f64]| Stats::of_presence(&v.iter().map(|&x| Some(x)).collect::<Vec<_>>());
        // a roll in each of 3 seeds: Student's t says 1 ± 0 and agrees; 3 of 3 seeds is
        // (0.29, 1), which straddles half
        let three = c(&[1.0, 3.0, 2.0]).unwrap();
        println!("{}", three.cell(2));
        assert!((three.mean - 1.0).abs() < 1e-12);
        assert_eq!(verdict(Some(&three), Side::Above(0.5)), Verdict::Undecided);
        // 6 of 6 agrees; no roll in 5 seeds is undecided, in 6 it differs
        assert_eq!(
            verdict(
                c(&[1.0, 2.0, 1.0, 1.0, 3.0, 1.0]).as_ref(),
                Side::Above(0.5)
            ),
            Verdict::Agrees
        );
        assert_eq!(
            verdict(c(&[0.0; 5]).as_ref(), Side::Above(0.5)),
            Verdict::Undecided
        );
        assert_eq!(
            verdict(c(&[0.0; 6]).as_ref(), Side::Above(0.5)),
            Verdict::Differs
        );
        assert_eq!(
            c(&[2.0, 0.0, 1.0]).unwrap().cell(2),
            "2 of 3 seeds (95 % 0.09–0.99)"
        );
        // what is not a count is not counted
        assert_eq!(c(&[0.5, -1.0]), None);
        assert_eq!(c(&[2.0, 0.5]).unwrap().values, vec![1.0]);
    }

    #[test]
    fn the_seeds_a_verdict_needs_follow_from_its_spread() {
        // mean 0.10, s.d. 0.05 over 3 seeds against > 0.05: t(n−1)·0.05/√n < 0.05 first at
        // n = 7 (2.447 · 0.05/√7 = 0.046; n = 6: 2.571 · 0.05/√6 = 0.052)
        let st = s(&[0.05, 0.10, 0.15]);
        assert_eq!(verdict(Some(&st), Side::Above(0.05)), Verdict::Undecided);
        assert_eq!(seeds_to_decide(&st, Side::Above(0.05)), Some(7));
        // decided already: none needed
        assert_eq!(
            seeds_to_decide(&s(&[0.5, 0.51, 0.49]), Side::Above(0.05)),
            None
        );
        // rolls in 3 seeds of 3: undecided; 6 of 6 decides
        let c = Stats::of_presence(&[Some(1.0), Some(2.0), Some(1.0)]).unwrap();
        assert_eq!(seeds_to_decide(&c, Side::Above(0.5)), Some(6));
    }

    #[test]
    fn count_changes_are_judged_by_the_sign_test() {
        // p = 2 · 0.5^n with every pair one way: 0.0625 for 5, 0.03125 for 6
        assert!((sign_test(5, 0) - 0.0625).abs() < 1e-12);
        assert!((sign_test(0, 6) - 0.03125).abs() < 1e-12);
        // 7 one way, 1 the other: 2 · 9/256
        assert!((sign_test(7, 1) - 18.0 / 256.0).abs() < 1e-12);
        assert_eq!(sign_test(0, 0), 1.0);
        type Seeded = Vec<(u64, f64)>;
        let pairs = |a: &[f64], v: &[f64]| -> (Seeded, Seeded) {
            (
                a.iter().enumerate().map(|(k, &x)| (k as u64, x)).collect(),
                v.iter().enumerate().map(|(k, &x)| (k as u64, x)).collect(),
            )
        };
        // one roll more with air in each of 3 seeds: Student's t over the pairs says 1 ± 0
        // and "changes"; the sign test over 3 pairs cannot (p = 0.25)
        let (a, v) = pairs(&[2.0, 2.0, 2.0], &[1.0, 1.0, 1.0]);
        assert_eq!(paired_change(&a, &v, false).unwrap().1, Some(true));
        assert_eq!(paired_change(&a, &v, true).unwrap().1, Some(false));
        let (a, v) = pairs(&[2.0; 6], &[1.0, 0.0, 1.0, 1.0, 0.0, 1.0]);
        assert_eq!(paired_change(&a, &v, true).unwrap().1, Some(true));
    }
}
