//! The exact and the Student's tests a verdict rests on: the binomial's tail, the
//! Clopper–Pearson interval of a share, the sign test of paired changes, Student's t.

/// P(X ≤ k) for X binomial(n, p).
fn binomial_cdf(k: usize, n: usize, p: f64) -> f64 {
    let mut c = 1.0f64; // n choose i
    let mut sum = 0.0;
    for i in 0..=k.min(n) {
        if i > 0 {
            c *= (n - i + 1) as f64 / i as f64;
        }
        sum += c * p.powi(i as i32) * (1.0 - p).powi((n - i) as i32);
    }
    sum.min(1.0)
}

/// The exact (Clopper & Pearson 1934, Biometrika 26, 404) two-sided 95 % interval of a
/// share from `k` of `n` trials: the shares under which k or more, or k or fewer, has a
/// chance of 2.5 %. (0.292, 1) for 3 of 3; (0, 0.522) for 0 of 5; (0.541, 1) for 6 of 6.
pub fn clopper_pearson(k: usize, n: usize) -> (f64, f64) {
    // the p at which P(X ≤ j) falls to `level`, by bisection (P falls as p grows)
    let solve = |j: usize, level: f64| {
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if binomial_cdf(j, n, mid) > level {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let lower = if k == 0 { 0.0 } else { solve(k - 1, 0.975) };
    let upper = if k >= n { 1.0 } else { solve(k, 0.025) };
    (lower, upper)
}

/// The two-sided p-value of the exact sign test: `plus` of the pairs went one way and `minus`
/// the other (ties left out); 1 with no pair that differs.
pub fn sign_test(plus: usize, minus: usize) -> f64 {
    let n = plus + minus;
    let k = plus.min(minus);
    // P(X ≤ k) for X binomial(n, 1/2), doubled
    let mut c = 1.0f64;
    let mut tail = 0.0;
    for i in 0..=k {
        if i > 0 {
            c *= (n - i + 1) as f64 / i as f64;
        }
        tail += c;
    }
    (2.0 * tail / 2f64.powi(n as i32)).min(1.0)
}

/// Student's t at 97.5 % for `dof` degrees of freedom (the two-sided 95 % interval).
pub fn t975(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match dof {
        0 => f64::INFINITY,
        d if d <= 30 => T[d - 1],
        _ => 1.96,
    }
}
