//! The statistics the field reports for stochastic optimizers: best /
//! mean / std / median / worst over independent runs, and the Wilcoxon
//! rank-sum test (Mann-Whitney U) of one algorithm against the reference.
//!
//! The rank-sum test uses average ranks for ties, the tie-corrected
//! variance and the normal approximation with a continuity correction of
//! 0.5, two-sided: the textbook large-sample form (Hollander, Wolfe &
//! Chicken, "Nonparametric Statistical Methods", 3rd ed., section 4.1), and
//! what `scipy.stats.mannwhitneyu(method="asymptotic")` computes. With 20-30
//! runs per algorithm the approximation is the usual practice.

use serde::Serialize;

/// Arithmetic mean; NaN for an empty slice.
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample standard deviation (n - 1 in the denominator); NaN below 2 values.
pub fn std(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return f64::NAN;
    }
    let m = mean(x);
    let ss: f64 = x.iter().map(|v| (v - m) * (v - m)).sum();
    (ss / (x.len() - 1) as f64).sqrt()
}

/// Median (mean of the two middle values for an even count); NaN if empty.
pub fn median(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Smallest value; NaN if empty.
pub fn min(x: &[f64]) -> f64 {
    x.iter().copied().reduce(f64::min).unwrap_or(f64::NAN)
}

/// Largest value; NaN if empty.
pub fn max(x: &[f64]) -> f64 {
    x.iter().copied().reduce(f64::max).unwrap_or(f64::NAN)
}

/// Best / mean / std / median / worst of a sample of costs (lower is better).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Smallest.
    pub best: f64,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub std: f64,
    /// Median.
    pub median: f64,
    /// Largest.
    pub worst: f64,
}

impl Summary {
    /// Summarise `x`.
    pub fn of(x: &[f64]) -> Summary {
        Summary {
            n: x.len(),
            best: min(x),
            mean: mean(x),
            std: std(x),
            median: median(x),
            worst: max(x),
        }
    }
}

/// Result of a two-sided Wilcoxon rank-sum test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RankSum {
    /// Mann-Whitney U of the first sample: the number of pairs (x_i, y_j)
    /// with x_i > y_j, ties counting 1/2 (= R_x - n_x (n_x + 1) / 2).
    pub u: f64,
    /// Standardised statistic (continuity-corrected), signed like U - E\[U\].
    pub z: f64,
    /// Two-sided p-value by the normal approximation.
    pub p: f64,
}

/// Wilcoxon rank-sum / Mann-Whitney U test of `x` against `y`.
/// Identical samples (zero variance, e.g. all values tied) give p = 1;
/// an empty sample gives NaN.
pub(crate) fn rank_sum(x: &[f64], y: &[f64]) -> RankSum {
    let (n1, n2) = (x.len(), y.len());
    if n1 == 0 || n2 == 0 {
        return RankSum {
            u: f64::NAN,
            z: f64::NAN,
            p: f64::NAN,
        };
    }
    // Pool, sort, and give each run of tied values the mean of its ranks.
    let mut pooled: Vec<(f64, bool)> = x
        .iter()
        .map(|&v| (v, true))
        .chain(y.iter().map(|&v| (v, false)))
        .collect();
    pooled.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = pooled.len();
    let mut r_x = 0.0;
    let mut tie_term = 0.0; // sum of t^3 - t over tie groups
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && pooled[j].0 == pooled[i].0 {
            j += 1;
        }
        let t = (j - i) as f64;
        let rank = (i + 1 + j) as f64 / 2.0; // mean of ranks i+1 ..= j
        r_x += rank * pooled[i..j].iter().filter(|p| p.1).count() as f64;
        tie_term += t * t * t - t;
        i = j;
    }
    let (n1f, n2f, nf) = (n1 as f64, n2 as f64, n as f64);
    let u = r_x - n1f * (n1f + 1.0) / 2.0;
    let mu = n1f * n2f / 2.0;
    let var = n1f * n2f / 12.0 * ((nf + 1.0) - tie_term / (nf * (nf - 1.0)));
    if var <= 0.0 {
        return RankSum { u, z: 0.0, p: 1.0 };
    }
    let dev = ((u - mu).abs() - 0.5).max(0.0);
    let z = dev / var.sqrt() * (u - mu).signum();
    let p = erfc(z.abs() / std::f64::consts::SQRT_2).min(1.0);
    RankSum { u, z, p }
}

/// Complementary error function, fractional error below 1.2e-7 everywhere
/// (the Chebyshev-fitted form of Press et al., "Numerical Recipes in C",
/// 2nd ed., section 6.2, `erfcc`): ample for p-values.
pub(crate) fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let ans = t * poly.exp();
    if x >= 0.0 {
        ans
    } else {
        2.0 - ans
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1.0)
    }

    #[test]
    fn descriptive_statistics_by_hand() {
        let x = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&x), 5.0);
        // Squared deviations 9+1+1+1+0+0+4+16 = 32; 32 / 7 with n - 1.
        assert!(close(std(&x), (32.0f64 / 7.0).sqrt(), 1e-15));
        assert_eq!(median(&x), 4.5);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(min(&x), 2.0);
        assert_eq!(max(&x), 9.0);
        let s = Summary::of(&x);
        assert_eq!((s.n, s.best, s.worst), (8, 2.0, 9.0));
        assert!(mean(&[]).is_nan() && std(&[1.0]).is_nan() && median(&[]).is_nan());
    }

    #[test]
    fn erfc_matches_reference_values() {
        for (x, want) in [
            (0.0, 1.0),
            (0.5, 0.479_500_122_186_953_5),
            (1.0, 0.157_299_207_050_285_13),
            (2.0, 0.004_677_734_981_047_265),
            (-1.0, 1.842_700_792_949_715),
        ] {
            assert!(
                (erfc(x) - want).abs() <= 1.2e-7 * want,
                "erfc({x}) = {}",
                erfc(x)
            );
        }
    }

    #[test]
    fn rank_sum_without_ties() {
        // x below every y: U = 0, E[U] = 4.5, Var = 3*3*7/12 = 5.25,
        // z = (4.5 - 0.5) / sqrt(5.25) = 1.745743, p = erfc(z / sqrt 2).
        let r = rank_sum(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]);
        assert_eq!(r.u, 0.0);
        assert!(close(r.z, -1.745_743_121_887_939, 1e-12));
        assert!(close(r.p, 0.080_855_598_370_052_3, 1e-6));
        // Symmetric: swapping the samples gives U' = n1 n2 - U and the same p.
        let s = rank_sum(&[4.0, 5.0, 6.0], &[1.0, 2.0, 3.0]);
        assert_eq!(s.u, 9.0);
        assert!(close(s.p, r.p, 1e-12));
    }

    #[test]
    fn rank_sum_with_ties() {
        // Pooled: 1x 2x 2x 2y 3x 3y 4y 4y; ranks 1, 3 3 3, 5.5 5.5, 7.5 7.5.
        // R_x = 1 + 3 + 3 + 5.5 = 12.5, U = 12.5 - 10 = 2.5, E[U] = 8.
        // Ties t = 3, 2, 2: sum t^3 - t = 36;
        // Var = 16/12 * (9 - 36/56) = 11.142857, z = 5 / 3.338092 = 1.497862.
        let r = rank_sum(&[1.0, 2.0, 2.0, 3.0], &[2.0, 3.0, 4.0, 4.0]);
        assert_eq!(r.u, 2.5);
        assert!(close(r.z, -1.497_861_723_788_195, 1e-12));
        assert!(close(r.p, 0.134_169_180_128_125_8, 1e-6));
    }

    #[test]
    fn identical_samples_are_not_different() {
        let r = rank_sum(&[1.0, 1.0, 1.0], &[1.0, 1.0]);
        assert_eq!(r.p, 1.0);
        let r = rank_sum(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]);
        assert!(r.p > 0.99, "p = {}", r.p);
        assert!(rank_sum(&[], &[1.0]).p.is_nan());
    }

    #[test]
    fn rank_sum_separates_clearly_different_samples() {
        let a: Vec<f64> = (0..30).map(|i| i as f64).collect();
        let b: Vec<f64> = (0..30).map(|i| 100.0 + i as f64).collect();
        let r = rank_sum(&a, &b);
        // z = (450 - 0.5) / sqrt(30*30*61/12) = 6.6456: p about 3e-11.
        assert!(r.p < 1e-10 && r.p > 1e-12, "p = {}", r.p);
    }
}
