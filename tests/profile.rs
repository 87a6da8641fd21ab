//! `bench --profile`'s figures on a team of two threads: each pass's time on the lead, and the
//! waits of every thread at the pass's barriers.

use vibrobed::app::bench_profile::profile_bed;
use vibrobed::common::passes::Pass;

/// On a gas update the lead runs the grid's passes (predict to cells) alone while the other
/// thread waits at the barrier after them: that wait holds the lead's time in those passes.
/// And a thread's waits are part of its time in a pass, so the lead's never exceed it.
#[test]
fn the_helper_waits_out_the_leads_gas_grid_and_the_leads_waits_lie_within_its_passes() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    // 1000 particles: a team (from 512); 500 steps hold 25 gas updates
    let b = pool.install(|| profile_bed(1000, true, true, 500));
    let p = &b.profile;
    assert_eq!(p.others, 1, "one thread beside the lead");
    let rows = p.rows();
    for r in &rows {
        println!(
            "{:<12} {:8.3} µs/step, the lead waits {:8.3}, the other {:8.3}",
            r.pass.name(),
            r.us,
            r.lead_wait_us,
            r.other_wait_us
        );
        assert!(
            r.lead_wait_us >= 0.0 && r.other_wait_us >= 0.0,
            "{}: negative wait",
            r.pass.name()
        );
        assert!(
            r.lead_wait_us <= r.us * (1.0 + 1e-9),
            "{}: the lead waits {} µs a step of its {} µs in the pass",
            r.pass.name(),
            r.lead_wait_us,
            r.us
        );
    }
    let ratio = |rows: &[vibrobed::cpu::profile::PassRow]| {
        let row = |pass: Pass| rows.iter().find(|r| r.pass == pass);
        let grid: f64 = [
            Pass::GasPredict,
            Pass::GasRhs,
            Pass::GasSolve,
            Pass::GasCorrect,
        ]
        .into_iter()
        .map(|pass| row(pass).map_or(0.0, |r| r.us))
        .sum();
        let helper = row(Pass::GasCells).expect("gas_cells ran").other_wait_us;
        println!(
            "the lead's grid passes {grid:.3} µs a step; the other thread waits {helper:.3} at \
             gas_cells: {:.2} of it",
            helper / grid
        );
        assert!(grid > 0.0, "the grid passes ran");
        helper / grid
    };
    // The wait covers the grid but for the moment between the barriers (tolerance: half). A
    // wait is wall time, and a busy machine can hold the helper off its core while the lead
    // runs the grid, so that it arrives late and waits less: the best of five profiles is
    // judged (a wait put on another pass would leave all five near 0).
    let mut best = ratio(&rows);
    for _ in 1..5 {
        let b = pool.install(|| profile_bed(1000, true, true, 500));
        best = best.max(ratio(&b.profile.rows()));
    }
    assert!(
        best >= 0.5,
        "the other thread waits at gas_cells at most {best:.2} of the lead's time in the grid \
         passes before it, in five profiles"
    );
}
