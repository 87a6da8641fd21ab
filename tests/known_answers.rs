//! Known answers for the figures the report's verdicts read that had none (issue 41): the
//! bed's flight from a series of known flight, a void layer from a bed with a known gap, the
//! air's speed above the bed from a gas grid of known velocities, the chambers' shares and
//! separation time from known counts. Each answer is exact where the construction makes it
//! so, and the tolerance says why where it is not.

use vibrobed::measure::analysis::chambers::{separation_time, shares, SEPARATED};
use vibrobed::measure::analysis::flight::{cycles, heavy_lifted, mean_flight, packing, voids};
use vibrobed::measure::analysis::gas::mean_grid;
use vibrobed::measure::analysis::Grain;

/// A series of `n` cycles at `f` Hz, `rows` rows a cycle at phases k/rows: the base bears no
/// load from phase `off` to `on` of each cycle, and the centre of mass rises by `h` m over
/// that flight (a half sine), resting at 1 mm otherwise. The bed weighs 1 N.
fn series(
    n: usize,
    rows: usize,
    f: f64,
    off: f64,
    on: f64,
    h: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut t, mut force, mut z) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..n * rows {
        let phase = (k % rows) as f64 / rows as f64;
        t.push(k as f64 / rows as f64 / f);
        let flying = phase >= off && phase < on;
        force.push(if flying { 0.0 } else { 2.0 });
        let rise = if flying {
            h * (std::f64::consts::PI * (phase - off) / (on - off)).sin()
        } else {
            0.0
        };
        z.push(1e-3 + rise);
    }
    (t, force, z)
}

#[test]
fn the_flight_of_a_series_of_known_flight() {
    // 10 cycles at 20 Hz, 100 rows a cycle, in flight from phase 0.2 to 0.6: 40 rows of 100 a
    // cycle, 0.4/f = 20 ms, exactly; the centre rises 0.8 mm (the half sine's top falls on
    // the row at phase 0.4)
    let f = 20.0;
    let (t, force, z) = series(10, 100, f, 0.2, 0.6, 0.8e-3);
    let c = cycles(&t, &force, &z, 0.0, f, 1.0);
    let (duration, height) = mean_flight(&c);
    println!(
        "{} cycles, flight {:.6} s (want 0.020000), rise {:.6e} m (want 8e-4)",
        c.len(),
        duration.unwrap(),
        height.unwrap()
    );
    assert_eq!(c.len(), 10, "every cycle is whole");
    for cy in &c {
        assert!(
            (cy.duration - 0.4 / f).abs() < 1e-12,
            "cycle {}: {}",
            cy.k,
            cy.duration
        );
        assert!(
            (cy.height - 0.8e-3).abs() < 1e-12,
            "cycle {}: {}",
            cy.k,
            cy.height
        );
    }
    // a series cut after half a cycle drops that cycle, and one started late (the base
    // starting at 0.025 s, half a cycle in) numbers its cycles from the start
    let cut = t.len() - 50;
    assert_eq!(
        cycles(&t[..cut], &force[..cut], &z[..cut], 0.0, f, 1.0).len(),
        9
    );
    let late = cycles(&t[50..], &force[50..], &z[50..], 0.025, f, 1.0);
    assert_eq!(late.first().map(|c| c.k), Some(0));
}

/// A bed of disks of diameter `d` on a square lattice, `cols` across, in the rows `rows`.
fn rows_of(cols: usize, rows: impl Iterator<Item = usize>, d: f64) -> Vec<Grain> {
    rows.flat_map(|j| {
        (0..cols).map(move |i| Grain {
            x: (i as f64 + 0.5) * d,
            z: (j as f64 + 0.5) * d,
            r: 0.5 * d,
            species: 0,
        })
    })
    .collect()
}

#[test]
fn a_void_layer_of_known_height_and_none_without_it() {
    // 1 mm disks, 20 across a 20 mm cell; rows 0-4 and 7-11: a gap of two rows, 5-7 mm, its
    // centre at 6 mm. Bins of 1 mm are each one row of disks: π/4 packed, or empty
    let d = 1e-3;
    let gap = rows_of(20, (0..5).chain(7..12), d);
    let phi = packing(&gap, 20.0 * d, d);
    println!(
        "packing {:?}",
        phi.iter().map(|p| format!("{p:.3}")).collect::<Vec<_>>()
    );
    assert!(
        (phi[0] - std::f64::consts::FRAC_PI_4).abs() < 1e-9,
        "{}",
        phi[0]
    );
    // empty but for rounding at the disks' edges: asin(y/r) at y/r = 1 − 1e-16 is off by
    // √(2e-16) ≈ 1.4e-8 of a disk
    assert!(phi[5] < 1e-6 && phi[6] < 1e-6, "{} {}", phi[5], phi[6]);
    let v = voids(&phi, d);
    println!("void layers at {v:?} m (want one at 6e-3)");
    assert_eq!(v.len(), 1);
    assert!((v[0] - 6e-3).abs() < 1e-12, "{}", v[0]);
    // the same bed without the gap, and a bed whose empty rows are above it all: no void
    assert!(voids(&packing(&rows_of(20, 0..12, d), 20.0 * d, d), d).is_empty());
    assert!(voids(&packing(&rows_of(20, 0..5, d), 20.0 * d, 12.0 * d), d).is_empty());
}

/// The second reading of layer separation: a void with heavy above and light below lifts the
/// heavy band; the same gap with light above, or with the species mixed, does not.
/// Mutation-checked: `>= LIFTED` turned to `>= -LIFTED` passes the light-over-heavy bed and
/// this fails.
#[test]
fn a_heavy_band_lifted_off_a_light_one_and_not_the_other_way() {
    let d = 1e-3;
    let species = |rows: &[Grain], heavy_above: Option<bool>| -> Vec<Grain> {
        rows.iter()
            .enumerate()
            .map(|(k, g)| Grain {
                species: match heavy_above {
                    Some(up) => ((g.z > 6e-3) == up) as u32,
                    None => (k % 2) as u32,
                },
                ..*g
            })
            .collect()
    };
    let gap = rows_of(20, (0..5).chain(7..12), d);
    let v = voids(&packing(&gap, 20.0 * d, d), d);
    assert_eq!(v.len(), 1);
    let lifted = heavy_lifted(&species(&gap, Some(true)), &v, 1);
    let sunk = heavy_lifted(&species(&gap, Some(false)), &v, 1);
    let mixed = heavy_lifted(&species(&gap, None), &v, 1);
    println!("heavy over light: {lifted}; light over heavy: {sunk}; mixed: {mixed}");
    assert!(lifted && !sunk && !mixed);
    // heavy over light without a gap: no void, nothing lifted
    let whole = rows_of(20, 0..12, d);
    assert!(!heavy_lifted(
        &species(&whole, Some(true)),
        &voids(&packing(&whole, 20.0 * d, d), d),
        1
    ));
}

/// Where the air enters the bed from below: two rising columns apart along the bed's bottom are
/// two channels; rising all across is one; a bed at rest (no gas faster than the floor) gives
/// none. Mutation-checked: counting rising columns instead of runs of them gives 4 for the
/// two-channel grid and this fails.
#[test]
fn the_air_enters_the_bed_by_its_channels() {
    use vibrobed::measure::analysis::gas::inflow_channels;
    let (nx, nz) = (8, 6);
    // the bed in rows 1-3 (ε 0.5) over a gap at the base (row 0, ε 1), air above; along the
    // bed's bottom (row 1) the gas velocity up of each column given
    let grid = |uz: [f32; 8]| -> Vec<[f32; 4]> {
        (0..nx * nz)
            .map(|k| {
                let (i, j) = (k % nx, k / nx);
                let eps = if (1..4).contains(&j) { 0.5 } else { 1.0 };
                [eps, 0.0, 0.0, if j == 1 { uz[i] } else { 0.0 }]
            })
            .collect()
    };
    let two = inflow_channels(
        &grid([0.02, 0.03, -0.01, -0.01, 0.0, 0.04, 0.03, 0.0]),
        nx,
        nz,
        1e-3,
    );
    let one = inflow_channels(&grid([0.02; 8]), nx, nz, 1e-3);
    let rest = inflow_channels(&grid([1e-4; 8]), nx, nz, 1e-3);
    // a faint rise under a quarter of the strongest is no channel
    let faint = inflow_channels(
        &grid([0.04, 0.0, 0.005, 0.0, 0.0, 0.0, 0.0, 0.0]),
        nx,
        nz,
        1e-3,
    );
    println!(
        "two apart: {two:?}; all across: {one:?}; at rest: {rest:?}; a faint one beside: {faint:?}"
    );
    assert_eq!((two, one, rest, faint), (Some(2), Some(1), None, Some(1)));
}

#[test]
fn the_air_s_speed_above_the_bed_of_a_known_grid() {
    // 4 × 10 cells: the bed below row 4 (ε 0.5, the air rising at 0.01 m/s through it), free
    // air above (ε 1) moving at (0.03, 0.04) m/s on average over two grids: (0.06, 0.04) and
    // (0, 0.04). Above the bed |ū| = 0.05 m/s, inside 0.01 m/s
    let (nx, nz) = (4, 10);
    let grid = |ux: f32| -> Vec<[f32; 4]> {
        (0..nx * nz)
            .map(|k| {
                if k / nx < 4 {
                    [0.5, 0.0, 0.0, 0.01]
                } else {
                    [1.0, 0.0, ux, 0.04]
                }
            })
            .collect()
    };
    let m = mean_grid(&[grid(0.06), grid(0.0)], nx, nz).unwrap();
    println!(
        "above {:?} (want 0.05), largest {:?}, inside {:?} (want 0.01) m/s",
        m.above, m.above_max, m.inside
    );
    // f32 inputs: 1e-7 relative
    assert!((m.above.unwrap() - 0.05).abs() < 1e-8);
    assert!((m.above_max.unwrap() - 0.05).abs() < 1e-8);
    assert!((m.inside.unwrap() - 0.01).abs() < 1e-8);
    // a grid of another size is not averaged
    assert!(mean_grid(&[grid(0.0)], nx, nz + 1).is_none());
}

#[test]
fn the_chambers_shares_and_their_separation_time() {
    // two chambers, two species of 100 each; rows at t = 0, 1, 2, 3 s: the heavy species'
    // share of chamber 0 goes 0.5, 0.55, 0.62, 0.8 while the light one's stays 0.5: the shares
    // differ by 0, 0.05, 0.12, 0.3, past the 0.2 of SEPARATED first at t = 3 s
    let heavy = [50.0, 55.0, 62.0, 80.0];
    let counts: Vec<Vec<Vec<f64>>> = heavy
        .iter()
        .map(|&h| vec![vec![50.0, h], vec![50.0, 100.0 - h]])
        .collect();
    let s = shares(&counts);
    println!("shares {s:?}");
    assert!((s[3][0][1] - 0.8).abs() < 1e-12 && (s[3][1][1] - 0.2).abs() < 1e-12);
    assert!((s[2][0][0] - 0.5).abs() < 1e-12);
    let t = [0.0, 1.0, 2.0, 3.0];
    assert_eq!(SEPARATED, 0.2);
    assert_eq!(separation_time(&t, &s, 1, 0), Some(3.0));
    assert_eq!(
        separation_time(&t[..3], &s[..3], 1, 0),
        None,
        "never past 0.2"
    );
    // a species with no particles has share 0 everywhere, not NaN
    let empty = shares(&[vec![vec![10.0, 0.0], vec![30.0, 0.0]]]);
    assert_eq!(empty[0][0][1], 0.0);
}
