//! Thinning long series before they are drawn: every n-th point of a series in memory
//! (`decimate`), or each bucket's extremes of a series that streams by (`Envelope`), so a
//! spike in a long run still shows.

/// Keeps every n-th point (and always the last) so long time series plot fast.
pub fn decimate(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    let max_points = max_points.max(1);
    if points.len() <= max_points {
        return points.to_vec();
    }
    let step = points.len().div_ceil(max_points);
    let mut out: Vec<_> = points.iter().copied().step_by(step).collect();
    if !(points.len() - 1).is_multiple_of(step) {
        out.extend(points.last().copied());
    }
    out
}

/// A series thinned while it streams by: per bucket of `stride` points, its lowest and its
/// highest point, in time order.
pub struct Envelope {
    stride: u64,
    seen: u64,
    low: (f64, f64),
    high: (f64, f64),
    points: Vec<(f64, f64)>,
}

impl Envelope {
    /// For about `expected` points, kept as at most `buckets` buckets (two points each).
    pub fn new(expected: u64, buckets: u64) -> Self {
        Self {
            stride: expected.div_ceil(buckets.max(1)).max(1),
            seen: 0,
            low: (0.0, f64::INFINITY),
            high: (0.0, f64::NEG_INFINITY),
            points: Vec::new(),
        }
    }

    pub fn push(&mut self, x: f64, y: f64) {
        if y < self.low.1 {
            self.low = (x, y);
        }
        if y > self.high.1 {
            self.high = (x, y);
        }
        self.seen += 1;
        if self.seen.is_multiple_of(self.stride) {
            self.close_bucket();
        }
    }

    fn close_bucket(&mut self) {
        if self.low.1.is_finite() {
            let (a, b) = if self.low.0 <= self.high.0 {
                (self.low, self.high)
            } else {
                (self.high, self.low)
            };
            self.points.push(a);
            if b != a {
                self.points.push(b);
            }
        }
        self.low = (0.0, f64::INFINITY);
        self.high = (0.0, f64::NEG_INFINITY);
    }

    /// The kept points, the last bucket's included.
    pub fn finish(mut self) -> Vec<(f64, f64)> {
        self.close_bucket();
        self.points
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimate_keeps_ends_and_bounds_count() {
        for len in 0..60 {
            let pts: Vec<_> = (0..len).map(|i| (i as f64, 0.0)).collect();
            for max in 0..12 {
                let out = decimate(&pts, max);
                assert!(
                    out.len() <= max.max(1) + 1,
                    "len {len} max {max}: {}",
                    out.len()
                );
                assert_eq!((out.first(), out.last()), (pts.first(), pts.last()));
            }
        }
    }

    #[test]
    fn envelope_keeps_each_buckets_extremes_in_time_order() {
        let mut e = Envelope::new(8 * 100, 100);
        assert_eq!(e.stride, 8);
        for i in 0..16 {
            let v = if i == 5 {
                100.0
            } else if i == 12 {
                -50.0
            } else {
                i as f64 * 0.1
            };
            e.push(i as f64, v);
        }
        let p = e.finish();
        assert_eq!(
            p,
            vec![(0.0, 0.0), (5.0, 100.0), (12.0, -50.0), (15.0, 1.5)]
        );
    }
}
