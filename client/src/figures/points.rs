//! The points a figure draws: long series thinned to a few thousand points (keeping
//! each bucket's extremes, so chattering keeps its envelope) and axis ranges that are
//! never empty.

/// Buckets per time series; each keeps its minimum and maximum, so chattering keeps its
/// envelope while a 20,000-sample run draws 4,000 points per line.
const BUCKETS: usize = 2000;

/// Min/max decimation of one time series to at most 2 × BUCKETS points, in time order.
pub(super) fn envelope(t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    let n = t.len().min(v.len());
    if n <= 2 * BUCKETS {
        return (0..n)
            .filter(|&k| v[k].is_finite())
            .map(|k| (t[k], v[k]))
            .collect();
    }
    let size = n.div_ceil(BUCKETS);
    let mut out = Vec::with_capacity(2 * BUCKETS + 2);
    for start in (0..n).step_by(size) {
        let end = (start + size).min(n);
        let (mut lo, mut hi) = (None::<usize>, None::<usize>);
        for k in start..end {
            if !v[k].is_finite() {
                continue;
            }
            if lo.is_none_or(|l| v[k] < v[l]) {
                lo = Some(k);
            }
            if hi.is_none_or(|h| v[k] > v[h]) {
                hi = Some(k);
            }
        }
        match (lo, hi) {
            (Some(l), Some(h)) if l <= h => out.extend([(t[l], v[l]), (t[h], v[h])]),
            (Some(l), Some(h)) => out.extend([(t[h], v[h]), (t[l], v[l])]),
            _ => {}
        }
    }
    out
}

/// Every k-th point of a path, at most 4,000 points.
pub(super) fn thin(path: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let step = path.len().div_ceil(2 * BUCKETS).max(1);
    path.iter()
        .step_by(step)
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect()
}

/// The range covering every value, padded by 5 % (and never empty).
pub(super) fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        lo.abs().max(1e-9) * 0.05
    };
    (lo - pad, hi + pad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_keeps_extremes_in_time_order() {
        let n = 100_000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        let mut v: Vec<f64> = (0..n).map(|k| (k as f64 * 0.01).sin()).collect();
        v[54_321] = 7.0;
        v[12_345] = -9.0;
        v[999] = f64::NAN;
        let e = envelope(&t, &v);
        assert!(e.len() <= 2 * BUCKETS, "{} points", e.len());
        assert!(e.windows(2).all(|w| w[0].0 <= w[1].0), "not in time order");
        assert!(e.iter().any(|p| p.1 == 7.0) && e.iter().any(|p| p.1 == -9.0));
        assert!(e.iter().all(|p| p.1.is_finite()));
    }

    #[test]
    fn range_is_padded_and_never_empty() {
        assert_eq!(range([].into_iter()), (-1.0, 1.0));
        let (lo, hi) = range([1.0, 3.0, f64::NAN].into_iter());
        assert!((lo - 0.9).abs() < 1e-12 && (hi - 3.1).abs() < 1e-12);
        let (lo, hi) = range([2.0, 2.0].into_iter());
        assert!(lo < 2.0 && hi > 2.0);
    }
}
