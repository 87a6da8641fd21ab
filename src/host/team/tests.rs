//! The team's cuts by its shares.

use super::{Scratch, Team};
use crate::common::model::Model;
use crate::common::scenario::Scenario;
use crate::cpu::engine::CpuEngine;
use crate::cpu::workers::Alone;
use crate::sim::fill::fill;

/// The team cuts its particles by the shares it is given (by their lists' work) and the
/// pairs likewise; unusable shares (a NaN, a negative, another number of threads) give
/// even ones. (tests/bed.rs runs batches on shares.) Mutation-checked: a team that cuts
/// evenly whatever its shares fails.
#[test]
fn the_team_cuts_its_work_by_the_shares() {
    let s = Scenario::from_toml(include_str!("../../../scenarios/mixture-a-vacuum.toml")).unwrap();
    let model = Model::new(&s);
    let mut state = CpuEngine::new(&model, fill(&model).unwrap(), &Alone).state;
    // the lists and pairs of a few steps
    for _ in 0..5 {
        state.step();
    }
    state.refresh_pairs();
    let n = state.particles.len();
    let work = |r: &std::ops::Range<usize>, counts: &[u32]| -> u64 {
        counts[r.clone()].iter().map(|&c| 3 + c as u64).sum()
    };
    let counts = state.neighbour_count.clone();
    let pairs = state.pairs.ij.len();
    let total = work(&(0..n), &counts);
    for shares in [vec![0.2, 0.8], vec![0.7, 0.1, 0.2]] {
        let mut scratch = Scratch::new(&mut state, shares.len());
        let team = Team::new(&mut state, &mut scratch, &shares);
        // SAFETY: one thread
        let cuts: Vec<_> = (0..shares.len())
            .map(|t| unsafe { team.pairs_of(t) })
            .collect();
        let ranges = team.ranges.clone();
        println!("shares {shares:?}: particles {ranges:?}, pairs {cuts:?} of {pairs}");
        for (t, w) in shares.iter().enumerate() {
            let f = work(&ranges[t], &counts) as f64 / total as f64;
            assert!(
                (f - w).abs() < 0.01,
                "thread {t}: {f} of the particles' work"
            );
            let g = cuts[t].len() as f64 / pairs as f64;
            assert!((g - w).abs() < 0.01, "thread {t}: {g} of the pairs");
        }
    }
    for bad in [vec![0.5, f64::NAN], vec![1.3, -0.3], vec![1.0]] {
        let shares = super::usable(&bad, 2);
        println!("{bad:?} -> {shares:?}");
        assert_eq!(shares, vec![0.5, 0.5]);
    }
}
