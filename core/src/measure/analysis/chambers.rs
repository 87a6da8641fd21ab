//! The chambers of a partitioned cell: each species' share per chamber over time and the
//! separation time.

/// Two species count as separated once their shares of one chamber differ by more than this.
pub const SEPARATED: f64 = 0.2;

/// Each species' share of its particles in each chamber at each row: `counts[row][chamber]
/// [species]` particles → `shares[row][chamber][species]`, 0..1 (0 for a species with no
/// particles).
pub fn shares(counts: &[Vec<Vec<f64>>]) -> Vec<Vec<Vec<f64>>> {
    counts
        .iter()
        .map(|row| {
            let species = row.first().map_or(0, |c| c.len());
            let total: Vec<f64> = (0..species)
                .map(|s| row.iter().map(|c| c[s]).sum())
                .collect();
            row.iter()
                .map(|c| {
                    c.iter()
                        .zip(&total)
                        .map(|(&n, &t)| if t > 0.0 { n / t } else { 0.0 })
                        .collect()
                })
                .collect()
        })
        .collect()
}

/// The first time (s) at which species `a`'s and `b`'s shares of some chamber differ by more
/// than [`SEPARATED`]; None when they never do.
pub fn separation_time(t: &[f64], shares: &[Vec<Vec<f64>>], a: usize, b: usize) -> Option<f64> {
    t.iter()
        .zip(shares)
        .find(|(_, row)| row.iter().any(|c| (c[a] - c[b]).abs() > SEPARATED))
        .map(|(&t, _)| t)
}
