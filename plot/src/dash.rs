//! Splitting a polyline into dashes by its cumulative length, so the pattern runs on across
//! vertices: plotters' DashedLineSeries restarts it at every segment, and a densely sampled
//! curve (segments under a pixel) then shows only faint dots.

/// The "on" pieces of `line` for a pattern of `on` drawn, `off` skipped (same units as the
/// points, pixels here). The pattern starts with a dash at the first point; each piece is a
/// polyline whose length is `on` (the last one may be shorter).
pub(crate) fn dash_pieces(line: &[(f64, f64)], on: f64, off: f64) -> Vec<Vec<(f64, f64)>> {
    let mut pieces = Vec::new();
    let Some(&first) = line.first() else {
        return pieces;
    };
    // No pattern to lay out: one solid piece.
    if !(on > 0.0 && off > 0.0) {
        return vec![line.to_vec()];
    }
    let mut drawing = true;
    // Length left in the current phase of the pattern.
    let mut left = on;
    let mut piece = vec![first];
    for w in line.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        if !(len > 0.0 && len.is_finite()) {
            continue;
        }
        let mut done = 0.0;
        // Phase boundaries inside this segment.
        while len - done > left {
            done += left;
            let t = done / len;
            let p = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            // Ends the dash, or starts the next one.
            piece.push(p);
            if drawing {
                pieces.push(std::mem::take(&mut piece));
                left = off;
            } else {
                left = on;
            }
            drawing = !drawing;
        }
        left -= len - done;
        if drawing {
            piece.push(b);
        }
    }
    if drawing && piece.len() >= 2 {
        pieces.push(piece);
    }
    pieces
}

/// `line` with points closer than `min_step` to the last one kept dropped (the ends stay):
/// plotters' 1 px lines lose an end pixel per diagonal step, which on sub-pixel segments
/// leaves a dash as scattered dots.
pub(crate) fn coarsen(line: &[(f64, f64)], min_step: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(line.len());
    for (i, &p) in line.iter().enumerate() {
        let far = out
            .last()
            .is_none_or(|q| (p.0 - q.0).hypot(p.1 - q.1) >= min_step);
        if far || i + 1 == line.len() {
            out.push(p);
        }
    }
    out
}

/// Length of a polyline.
#[cfg(test)]
pub(crate) fn length(line: &[(f64, f64)]) -> f64 {
    line.windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
        (b.0 - a.0).hypot(b.1 - a.1)
    }

    #[test]
    fn straight_line_splits_at_exact_lengths() {
        // 0..40 px in 3 segments of uneven length: 13 px periods cross their ends.
        let line = [(0.0, 0.0), (3.0, 0.0), (20.0, 0.0), (40.0, 0.0)];
        let p = dash_pieces(&line, 8.0, 5.0);
        let spans: Vec<(f64, f64)> = p.iter().map(|s| (s[0].0, s[s.len() - 1].0)).collect();
        let want = [(0.0, 8.0), (13.0, 21.0), (26.0, 34.0), (39.0, 40.0)];
        assert_eq!(spans.len(), want.len(), "{spans:?}");
        for (got, want) in spans.iter().zip(want) {
            assert!((got.0 - want.0).abs() < 1e-9 && (got.1 - want.1).abs() < 1e-9);
        }
        // The vertex at x = 20 lies inside the second dash and is kept.
        assert_eq!(p[1], vec![(13.0, 0.0), (20.0, 0.0), (21.0, 0.0)]);
    }

    #[test]
    fn dense_circle_keeps_8_px_dashes() {
        // 1000 points on a 100 px circle: segments of 0.63 px, far shorter than a dash.
        let n = 1000;
        let circle: Vec<(f64, f64)> = (0..=n)
            .map(|i| std::f64::consts::TAU * i as f64 / n as f64)
            .map(|a| (100.0 * a.cos(), 100.0 * a.sin()))
            .collect();
        let total = length(&circle);
        let pieces = dash_pieces(&circle, 8.0, 5.0);
        let full = (total / 13.0).floor() as usize;
        assert!(
            pieces.len() == full || pieces.len() == full + 1,
            "{}",
            pieces.len()
        );
        // Every dash but the last is 8 px of arc; chords are within 0.03 px of that.
        for p in &pieces[..pieces.len() - 1] {
            assert!((length(p) - 8.0).abs() < 1e-6, "dash {}", length(p));
            assert!(p.len() > 10, "a dash spans many segments: {}", p.len());
        }
        // Gaps: 5 px of arc, a chord of just under 5 px.
        for w in pieces.windows(2) {
            let gap = dist(*w[0].last().unwrap(), w[1][0]);
            assert!((gap - 5.0).abs() < 0.01, "gap {gap}");
        }
        let drawn: f64 = pieces.iter().map(|p| length(p)).sum();
        assert!(
            (drawn / total - 8.0 / 13.0).abs() < 0.02,
            "{drawn} of {total}"
        );
    }

    #[test]
    fn coarsen_keeps_ends_and_spacing() {
        let line: Vec<(f64, f64)> = (0..=10).map(|i| (0.7 * f64::from(i), 0.0)).collect();
        let c = coarsen(&line, 2.0);
        // Kept at 0, 2.1, 4.2, 6.3 and the end 7.0.
        let xs: Vec<f64> = c.iter().map(|p| p.0).collect();
        let want = [0.0, 2.1, 4.2, 6.3, 7.0];
        assert_eq!(xs.len(), want.len(), "{xs:?}");
        assert!(
            xs.iter().zip(want).all(|(x, w)| (x - w).abs() < 1e-9),
            "{xs:?}"
        );
        assert_eq!(coarsen(&[(1.0, 1.0)], 2.0), vec![(1.0, 1.0)]);
        assert!(coarsen(&[], 2.0).is_empty());
    }

    #[test]
    fn degenerate_input() {
        assert!(dash_pieces(&[], 8.0, 5.0).is_empty());
        assert!(dash_pieces(&[(1.0, 1.0)], 8.0, 5.0).is_empty());
        // Repeated points add no length and no pieces.
        let p = dash_pieces(&[(0.0, 0.0), (0.0, 0.0), (4.0, 0.0), (4.0, 0.0)], 8.0, 5.0);
        assert_eq!(p, vec![vec![(0.0, 0.0), (4.0, 0.0)]]);
    }
}
