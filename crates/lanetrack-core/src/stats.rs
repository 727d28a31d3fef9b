//! Robust statistics, the one home of the median, its absolute deviation and the factor that
//! makes that deviation a standard deviation. The view's consensus, its move check and ridge
//! fit, and the scores of `eval` all reject outliers this way, so they share one definition.
//! Hand-written: a sort per call is all these few-dozen-value sets need, and no crate's
//! conventions for even counts and NaN match the ones the estimates were tuned with.

/// 1.4826 · median absolute deviation estimates the standard deviation of normal scatter
/// (1 / Φ⁻¹(3/4)).
pub const MAD_TO_SIGMA: f64 = 1.4826;

/// The median of the finite values (the mean of the middle two for an even count); NaN for
/// none.
pub fn median(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// The lower median of `xs` (the lower middle for an even count, so an infinite upper half does
/// not leak in); `None` for none.
pub fn lower_median(xs: &[f64]) -> Option<f64> {
    let mut a = xs.to_vec();
    a.sort_by(f64::total_cmp);
    a.get(a.len().saturating_sub(1) / 2).copied()
}

/// The value at the middle index of `xs` once sorted (the upper middle for an even count),
/// sorting `xs` in place; `None` for none. A caller-owned buffer: the ridge fit calls it once
/// per refit.
pub fn upper_median_in_place(xs: &mut [f64]) -> Option<f64> {
    xs.sort_by(f64::total_cmp);
    xs.get(xs.len() / 2).copied()
}

/// The quantile `q` (0..=1) of sorted `sorted` by linear interpolation between the closest
/// ranks (the usual "type 7": q 0 is the minimum, q 1 the maximum). `sorted` must not be empty.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    let rank = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (rank.floor() as usize, rank.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (rank - lo as f64)
}

/// Nearest-rank percentile `p` (0..=100) of |x|; `None` for none.
pub fn percentile_abs(xs: &[f64], p: f64) -> Option<f64> {
    let mut a: Vec<f64> = xs.iter().map(|x| x.abs()).collect();
    a.sort_by(f64::total_cmp);
    let rank = ((p / 100.0) * a.len() as f64).ceil() as usize;
    a.get(rank.max(1) - 1).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_of_odd_even_and_empty_sets() {
        assert_eq!(median([3.0, 1.0, 2.0].into_iter()), 2.0);
        assert_eq!(median([4.0, 1.0, 2.0, 3.0].into_iter()), 2.5);
        assert_eq!(median([f64::NAN, 5.0, f64::INFINITY].into_iter()), 5.0);
        assert!(median(std::iter::empty()).is_nan());
        assert_eq!(lower_median(&[4.0, 1.0, f64::INFINITY, 3.0]), Some(3.0));
        assert_eq!(lower_median(&[]), None);
        assert_eq!(upper_median_in_place(&mut [4.0, 1.0, 2.0, 3.0]), Some(3.0));
        assert_eq!(upper_median_in_place(&mut []), None);
    }

    #[test]
    fn nearest_rank_percentiles() {
        let xs = [-1.0, 2.0, -3.0, 4.0];
        assert_eq!(percentile_abs(&xs, 50.0), Some(2.0));
        assert_eq!(percentile_abs(&xs, 100.0), Some(4.0));
        assert_eq!(percentile_abs(&xs, 0.0), Some(1.0));
        assert_eq!(percentile_abs(&[], 50.0), None);
        let sorted = [1.0, 2.0, 4.0, 8.0, 16.0];
        assert_eq!(quantile_sorted(&sorted, 0.0), 1.0);
        assert_eq!(quantile_sorted(&sorted, 0.5), 4.0);
        assert_eq!(quantile_sorted(&sorted, 0.625), 6.0);
        assert_eq!(quantile_sorted(&sorted, 1.0), 16.0);
    }
}
