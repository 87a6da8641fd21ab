//! `cargo bench --bench lockstep`: what two threads that meet at a barrier every few
//! microseconds lose on the machine it runs on, first with plain arithmetic, then with the
//! bench's bed. The CPU team runs a step of a small bed as passes of a few µs each, every pass
//! ended by a barrier, so it can go no faster than the machine lets two threads keep in step.
//!
//! Each round runs the same units of plain arithmetic (a loop over an array in L1, calibrated
//! to the grain asked) three ways, in turn:
//! - **alone**: one thread;
//! - **copies**: two threads, each its own units, never waiting for the other (the two
//!   threads' rates summed, as `benches/peers/lammps/ceiling.sh` sums two processes);
//! - **lockstep**: two threads, each its own units, meeting at a spinning barrier after every
//!   unit (a barrier that never sleeps: the best case for the lockstep).
//!
//! It prints, for each grain, the medians over the rounds of `lockstep / copies` (what keeping
//! in step costs) and `copies / alone` (what the second thread gives with nothing shared).
//!
//! Then the same three ways with the bench's shaken bed of 1000 particles (`vibrobed bench`'s,
//! no gas) in place of the arithmetic: two copies of the bed, each on a 1-thread pool (the
//! serial step), stepped one step a call; in lockstep the two meet at the barrier after every
//! step, as any run of one bed on two threads must, since a step's contacts need every
//! particle's position after the step before. Both beds do the same work step by step (the
//! same bed, the same bytes), so whatever lockstep loses is the machine's: the two threads'
//! speeds differing from moment to moment. Beside them, the bed on the team of 2 threads.
//!
//! usage: `cargo bench --bench lockstep [-- ROUNDS [GRAIN_µs ...]]` (defaults: 5 rounds;
//! grains 2, 5, 10, 50, 500 µs)

use std::hint::black_box;
use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering};
use std::time::Instant;
use vibrobed::app::bench::{mixture_a, packed_fill};
use vibrobed::host::cpu::NATIVE;
use vibrobed::sim::Simulation;

/// Seconds of work per thread in each way of a round.
const SECONDS: f64 = 0.25;

/// One unit of work: `passes` sweeps over a small array.
fn unit(buf: &mut [f32; 512], passes: u32) {
    for _ in 0..passes {
        for x in buf.iter_mut() {
            *x = *x * 0.999_9 + 1.0e-4;
        }
        black_box(&mut *buf);
    }
}

/// A barrier for two threads that only spins.
#[derive(Default)]
struct Spin {
    arrived: AtomicUsize,
    generation: AtomicU32,
}

impl Spin {
    fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) == 1 {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
            return;
        }
        while self.generation.load(Ordering::Acquire) == generation {
            std::hint::spin_loop();
        }
    }
}

/// Seconds one thread takes for `units` units, meeting `barrier` after each when given.
fn run(units: u32, passes: u32, barrier: Option<&Spin>) -> f64 {
    let mut buf = [1.0f32; 512];
    let t0 = Instant::now();
    for _ in 0..units {
        unit(&mut buf, passes);
        if let Some(b) = barrier {
            b.wait();
        }
    }
    t0.elapsed().as_secs_f64()
}

/// Units a second: one thread, two copies summed, two in lockstep.
fn round(units: u32, passes: u32) -> [f64; 3] {
    let alone = units as f64 / run(units, passes, None);
    let copies = std::thread::scope(|s| {
        let other = s.spawn(|| run(units, passes, None));
        let mine = run(units, passes, None);
        units as f64 / mine + units as f64 / other.join().unwrap()
    });
    let barrier = Spin::default();
    let t0 = Instant::now();
    std::thread::scope(|s| {
        s.spawn(|| run(units, passes, Some(&barrier)));
        run(units, passes, Some(&barrier));
    });
    let lockstep = 2.0 * units as f64 / t0.elapsed().as_secs_f64();
    [alone, copies, lockstep]
}

/// Steps of the bed a way, in each round.
const BED_STEPS: u64 = 5_000;

/// The bench's shaken bed, warmed up, on `pool`.
fn bed(pool: &rayon::ThreadPool) -> Simulation {
    pool.install(|| {
        let model = mixture_a(1000, true);
        let mut sim = Simulation::cpu(model.clone(), packed_fill(&model), &NATIVE);
        sim.advance(2_000).expect("the bench bed runs");
        sim
    })
}

/// Seconds for [`BED_STEPS`] steps of `sim` on `pool`, a step a call, meeting `barrier` after
/// each when given.
fn step_by_step(sim: &mut Simulation, pool: &rayon::ThreadPool, barrier: Option<&Spin>) -> f64 {
    pool.install(|| {
        let t0 = Instant::now();
        for _ in 0..BED_STEPS {
            sim.advance(1).expect("the bench bed runs");
            if let Some(b) = barrier {
                b.wait();
            }
        }
        t0.elapsed().as_secs_f64()
    })
}

/// Particle-steps a second of the bed: alone (the mean of the two beds' turns), two copies
/// summed, two in lockstep, the team.
fn bed_round(beds: &mut [Simulation; 3], pools: &[rayon::ThreadPool; 3]) -> [f64; 4] {
    let rate = |t: f64| 1000.0 * BED_STEPS as f64 / t;
    let [a, b, team] = beds;
    // both beds alone in turn, so that the two stay at the same step (the same work)
    let alone =
        0.5 * (rate(step_by_step(a, &pools[0], None)) + rate(step_by_step(b, &pools[1], None)));
    let copies = std::thread::scope(|s| {
        let other = s.spawn(|| step_by_step(b, &pools[1], None));
        rate(step_by_step(a, &pools[0], None)) + rate(other.join().unwrap())
    });
    let barrier = Spin::default();
    let t0 = Instant::now();
    std::thread::scope(|s| {
        s.spawn(|| step_by_step(b, &pools[1], Some(&barrier)));
        step_by_step(a, &pools[0], Some(&barrier));
    });
    let lockstep = 2.0 * rate(t0.elapsed().as_secs_f64());
    let t0 = Instant::now();
    pools[2].install(|| team.advance(BED_STEPS).expect("the bench bed runs"));
    let team = rate(t0.elapsed().as_secs_f64());
    [alone, copies, lockstep, team]
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn main() {
    // `cargo bench` passes --bench; the numbers after it are the rounds, then the grains
    let numbers: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let rounds = numbers.first().map_or(5, |&r| (r as usize).max(1));
    let grains = if numbers.len() > 1 {
        numbers[1..].to_vec()
    } else {
        vec![2.0, 5.0, 10.0, 50.0, 500.0]
    };
    // the passes of a unit of one µs, from a quarter second of them
    let mut buf = [1.0f32; 512];
    let t0 = Instant::now();
    let mut calibrate = 0u64;
    while t0.elapsed().as_secs_f64() < 0.25 {
        unit(&mut buf, 100);
        calibrate += 100;
    }
    let per_us = calibrate as f64 / (t0.elapsed().as_secs_f64() * 1e6);
    println!(
        "two threads in lockstep against two that never wait, {rounds} rounds, {SECONDS} s of work a thread a way"
    );
    println!("| grain, µs | alone, units/s | copies / alone | lockstep / copies | lockstep / copies, range |");
    println!("|---|---|---|---|---|");
    for grain in grains {
        let passes = ((grain * per_us).round() as u32).max(1);
        let units = ((SECONDS * 1e6 / grain).round() as u32).max(1);
        let rows: Vec<[f64; 3]> = (0..rounds).map(|_| round(units, passes)).collect();
        let ratio: Vec<f64> = rows.iter().map(|r| r[2] / r[1]).collect();
        let (lo, hi) = ratio
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        println!(
            "| {grain} | {:.3e} | {:.2} | {:.2} | {lo:.2}–{hi:.2} |",
            median(rows.iter().map(|r| r[0]).collect()),
            median(rows.iter().map(|r| r[1] / r[0]).collect()),
            median(ratio),
        );
    }
    let pool = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("a thread pool")
    };
    let pools = [pool(1), pool(1), pool(2)];
    let mut beds = [bed(&pools[0]), bed(&pools[1]), bed(&pools[2])];
    println!();
    println!(
        "the bench's shaken bed (1000 particles), {BED_STEPS} steps a way, a step a call, {rounds} rounds; particle-steps/s"
    );
    println!("| round | alone | copies, summed | lockstep | the team of 2 | lockstep / copies | team / copies |");
    println!("|---|---|---|---|---|---|---|");
    let mut rows = Vec::new();
    for r in 0..rounds {
        let [alone, copies, lockstep, team] = bed_round(&mut beds, &pools);
        println!(
            "| {} | {alone:.3e} | {copies:.3e} | {lockstep:.3e} | {team:.3e} | {:.2} | {:.2} |",
            r + 1,
            lockstep / copies,
            team / copies
        );
        rows.push((lockstep / copies, team / copies));
    }
    println!(
        "| median | | | | | {:.2} | {:.2} |",
        median(rows.iter().map(|r| r.0).collect()),
        median(rows.iter().map(|r| r.1).collect())
    );
}
