//! Which strobe snapshots are one state of the bed: the start-up transient left out, and one
//! snapshot a period of the bed's motion where the bed alternates between two flights (a
//! period-doubled bed, Mixture A at Γ 3.5), the one of the two phases where it sits lower.
//!
//! The rule, fixed before the runs it serves (issue 41):
//! - the bed's flight per cycle (flight::cycles, from the series) is the state's clock;
//! - the bed's period is 2 cycles when, over the second half of the cycles (at least 4 of
//!   each parity), the median flights of the even and the odd cycles differ by more than a
//!   fifth of the median flight ([`ALTERNATION`]), else 1;
//! - the transient ends at the first cycle k0 ≥ 1 from which 3 cycles running each fly
//!   within a fifth ([`STEADY`]) of their parity's median over the second half (or within
//!   two series rows of it, for short flights a row resolves coarsely); never: the second
//!   half's first cycle;
//! - with period 2, the parity whose strobe snapshots sit lower (the mean height of the
//!   lowest tenth of the particles above the base) is the one kept: the bed rests on the base.
//!
//! A run too short to keep [`MIN_FRAMES`] snapshots after that keeps them all, and says so.

use super::flight::Cycle;

/// Two parities alternate when their median flights differ by more than this share.
pub const ALTERNATION: f64 = 0.2;
/// A cycle's flight is steady within this share of its parity's median.
pub const STEADY: f64 = 0.2;
/// Cycles running that must be steady for the transient to have ended.
pub const RUN: usize = 3;
/// The fewest snapshots a choice keeps (as the analysis needs).
pub const MIN_FRAMES: usize = 3;

/// The strobe snapshots chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// The bed's period, base cycles (1 or 2).
    pub period_cycles: u64,
    /// The first cycle of the steady state (the transient's end).
    pub first_cycle: u64,
    /// The indices (into the strobe snapshots) kept.
    pub used: Vec<usize>,
    /// Whether the choice stands: false when too few snapshots remained and all are kept.
    pub applied: bool,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The [`Choice`] for strobe snapshots of cycles `cycle[i]` whose lowest tenth of particles
/// sits `low[i]` m above the base on average, from the flight of the run's cycles `flight`;
/// `row` is the series' row interval, s.
pub fn choose(cycle: &[u64], low: &[f64], flight: &[Cycle], row: f64) -> Choice {
    let all = Choice {
        period_cycles: 1,
        first_cycle: 0,
        used: (0..cycle.len()).collect(),
        applied: false,
    };
    if flight.len() < 2 * RUN {
        return all;
    }
    let half = &flight[flight.len() / 2..];
    let of = |p: u64| {
        half.iter()
            .filter(|c| c.k % 2 == p)
            .map(|c| c.duration)
            .collect::<Vec<f64>>()
    };
    let (even, odd) = (of(0), of(1));
    let Some(whole) = median(half.iter().map(|c| c.duration).collect()) else {
        return all;
    };
    let (me, mo) = (median(even.clone()), median(odd.clone()));
    let period = match (me, mo) {
        (Some(a), Some(b))
            if even.len() >= 4 && odd.len() >= 4 && (a - b).abs() > ALTERNATION * whole =>
        {
            2
        }
        _ => 1,
    };
    let reference = |k: u64| match (period, k % 2) {
        (2, 0) => me.unwrap_or(whole),
        (2, _) => mo.unwrap_or(whole),
        _ => whole,
    };
    let steady = |c: &Cycle| {
        let r = reference(c.k);
        (c.duration - r).abs() <= (STEADY * r).max(2.0 * row)
    };
    let first = flight
        .windows(RUN)
        .find(|w| w[0].k >= 1 && w.iter().all(steady))
        .map_or(half[0].k, |w| w[0].k);
    let mut used: Vec<usize> = (0..cycle.len()).filter(|&i| cycle[i] >= first).collect();
    if period == 2 {
        let mean_low = |p: u64| {
            let v: Vec<f64> = used
                .iter()
                .filter(|&&i| cycle[i] % 2 == p)
                .map(|&i| low[i])
                .collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        };
        let keep = match (mean_low(0), mean_low(1)) {
            (Some(a), Some(b)) if b < a => 1,
            _ => 0,
        };
        used.retain(|&i| cycle[i] % 2 == keep);
    }
    if used.len() < MIN_FRAMES {
        return all;
    }
    Choice {
        period_cycles: period,
        first_cycle: first,
        used,
        applied: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flights(d: impl Fn(u64) -> f64, n: u64) -> Vec<Cycle> {
        (0..n)
            .map(|k| Cycle {
                k,
                duration: d(k),
                height: 0.0,
            })
            .collect()
    }

    const ROW: f64 = 1e-3;

    #[test]
    fn a_transient_is_left_out_until_three_cycles_fly_steadily() {
        // 20 cycles: the first four fly 60, 45, 35, 30 ms, then 20 ms ± 1 ms
        let f = flights(
            |k| match k {
                0 => 0.060,
                1 => 0.045,
                2 => 0.035,
                3 => 0.030,
                _ => 0.020 + if k % 3 == 0 { 0.001 } else { -0.001 },
            },
            20,
        );
        let cycles: Vec<u64> = (0..20).collect();
        let c = choose(&cycles, &[0.0; 20], &f, ROW);
        println!("{c:?}");
        // 30 ms is 50 % above 20 ms: not steady; 4, 5, 6 are
        assert_eq!((c.period_cycles, c.first_cycle, c.applied), (1, 4, true));
        assert_eq!(c.used, (4..20).collect::<Vec<usize>>());
    }

    #[test]
    fn an_alternating_bed_keeps_one_snapshot_a_period_where_it_sits_lower() {
        // from the start: even cycles fly 30 ms, odd 18 ms; at the strobe the bed sits 1.1 mm
        // above the base after an odd cycle, 1.8 mm after an even one
        let f = flights(|k| if k % 2 == 0 { 0.030 } else { 0.018 }, 24);
        let cycles: Vec<u64> = (0..24).collect();
        let low: Vec<f64> = cycles
            .iter()
            .map(|k| if k % 2 == 1 { 1.1e-3 } else { 1.8e-3 })
            .collect();
        let c = choose(&cycles, &low, &f, ROW);
        println!("{c:?}");
        assert_eq!((c.period_cycles, c.first_cycle), (2, 1));
        assert!(c.used.iter().all(|&i| cycles[i] % 2 == 1), "{c:?}");
        assert_eq!(c.used.len(), 12);
    }

    #[test]
    fn a_steady_bed_loses_only_its_first_snapshot_and_a_short_run_keeps_all() {
        let f = flights(|_| 0.02, 10);
        let cycles: Vec<u64> = (0..10).collect();
        let c = choose(&cycles, &[0.0; 10], &f, ROW);
        assert_eq!((c.period_cycles, c.first_cycle, c.used.len()), (1, 1, 9));
        // 3 cycles: too few to tell a transient; every snapshot kept, and said
        let short = choose(&[0, 1, 2], &[0.0; 3], &flights(|_| 0.02, 3), ROW);
        assert_eq!((short.applied, short.used.len()), (false, 3));
    }
}
