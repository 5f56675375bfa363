//! Percentiles of measurements: error statistics, timings, latencies. One definition for the
//! whole workspace, so that a p50 or a median printed anywhere means the same thing.
//!
//! The definition is the nearest rank: the `p` percentile of `n` sorted values is the smallest
//! value with at least `p·n` values at or below it, `sorted[⌈p·n⌉ − 1]` (the first value for
//! `p = 0`). It is always one of the values, never an interpolation between two. The median is
//! the 0.5 percentile: the middle value for odd `n`, the lower of the two middle ones for even
//! `n`.

/// The nearest-rank `p` percentile (`p` in [0, 1], clamped) of values sorted in ascending
/// order (as `sort_by(f64::total_cmp)` leaves them); `None` when there are none.
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    debug_assert!(
        sorted.windows(2).all(|w| w[0].total_cmp(&w[1]).is_le()),
        "percentile of unsorted values"
    );
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let rank = (n as f64 * p.clamp(0.0, 1.0)).ceil() as usize;
    Some(sorted[rank.clamp(1, n) - 1])
}

/// The median of sorted values: [`percentile`] 0.5.
pub fn median(sorted: &[f64]) -> Option<f64> {
    percentile(sorted, 0.5)
}

/// Sorts `values` in place (NaNs last) and returns them, ready for [`percentile`].
pub fn sort(values: &mut [f64]) -> &[f64] {
    values.sort_by(f64::total_cmp);
    values
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank_elements() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.99), Some(99.0));
        assert_eq!(percentile(&v, 0.5), Some(50.0));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&v, 1.0), Some(100.0));
        // 0.991 · 100 = 99.1: the 100th value is the first with 99.1 at or below it.
        assert_eq!(percentile(&v, 0.991), Some(100.0));
        assert_eq!(percentile(&v, 1.5), Some(100.0));
        assert_eq!(percentile(&v, -1.0), Some(1.0));
    }

    #[test]
    fn the_median_is_the_middle_or_the_lower_middle() {
        assert_eq!(median(&[1.0, 2.0, 3.0]), Some(2.0));
        assert_eq!(median(&[1.0, 2.0, 3.0, 4.0]), Some(2.0));
        assert_eq!(median(&[7.0]), Some(7.0));
        assert_eq!(median(&[]), None);
        assert_eq!(percentile(&[], 0.99), None);
    }

    #[test]
    fn sort_puts_nans_last() {
        let mut v = [3.0, f64::NAN, 1.0, 2.0];
        let sorted = sort(&mut v);
        assert_eq!(&sorted[..3], &[1.0, 2.0, 3.0]);
        assert!(sorted[3].is_nan());
        assert_eq!(median(sorted), Some(2.0));
    }
}
