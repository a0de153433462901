//! Axis ranges and tick labels: which values can be drawn, the span a panel's axes cover,
//! and how a tick's value reads.

/// Larger magnitudes are treated like non-finite values: beyond this the axis
/// span or the pixel mapping could overflow.
const MAX_ABS: f64 = 1e150;

/// A value that can be placed on an axis.
pub(crate) fn usable(v: f64) -> bool {
    v.is_finite() && v.abs() <= MAX_ABS
}

/// Data range padded by 5 %, widened when degenerate so plotters always gets a proper interval.
/// A log axis spans whole decades.
pub(crate) fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if lo > hi {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        let (a, b) = (lo.log10().floor(), hi.log10().ceil());
        return (10f64.powf(a), 10f64.powf(if b > a { b } else { a + 1.0 }));
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()).max(1.0) {
        let mid = 0.5 * (lo + hi);
        let half = (1e-3 * mid.abs()).max(1e-3);
        return (mid - half, mid + half);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// Up to 4 significant digits; scientific notation when the axis is tiny or huge,
/// so 1e-4 m does not print as "0.0001" or "0".
pub(crate) fn tick_label(v: f64, lo: f64, hi: f64, log: bool) -> String {
    if log {
        // Ticks sit at decades and their multiples: the value's own digits read best.
        return if (1e-2..1e5).contains(&v) {
            trim_zeros(&format!("{v:.3}")).to_string()
        } else {
            format!("{v:.0e}")
        };
    }
    let scale = lo.abs().max(hi.abs());
    // Tick generation can leave round-off like 1e-17 where 0 is meant.
    if v == 0.0 || v.abs() < 1e-9 * (hi - lo) {
        return "0".into();
    }
    if !(1e-2..1e5).contains(&scale) {
        let s = format!("{v:.3e}");
        return match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim_zeros(m)),
            None => s,
        };
    }
    // 4 significant digits, more only if the ticks would otherwise look equal (e.g. 100.001).
    let digits = (3 - v.abs().log10().floor() as i32).max(2 - (hi - lo).log10().floor() as i32);
    let decimals = digits.clamp(0, 12) as usize;
    trim_zeros(&format!("{v:.decimals$}")).to_string()
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_readable() {
        assert_eq!(tick_label(1e-4, 0.0, 2e-4, false), "1e-4");
        assert_eq!(tick_label(1.25e-4, 0.0, 2e-4, false), "1.25e-4");
        assert_eq!(tick_label(0.30000000000000004, 0.0, 1.0, false), "0.3");
        assert_eq!(tick_label(1e-17, -1.0, 1.0, false), "0");
        assert_eq!(tick_label(250.0, 0.0, 1000.0, false), "250");
        assert_eq!(tick_label(100.001, 100.0, 100.004, false), "100.001");
        assert_eq!(tick_label(1000.0, 1.0, 1e4, true), "1000");
        assert_eq!(tick_label(0.5, 0.1, 10.0, true), "0.5");
        assert_eq!(tick_label(1e6, 1.0, 1e7, true), "1e6");
    }

    #[test]
    fn log_axes_span_decades() {
        assert_eq!(axis_range([3.0, 470.0].into_iter(), true), (1.0, 1000.0));
        assert_eq!(axis_range([10.0].into_iter(), true), (10.0, 100.0));
    }
}
