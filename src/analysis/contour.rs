//! A level line through a map sampled on a grid (marching squares): the stability
//! boundary of a chart, where the gain per pass is 1.
//!
//! The samples sit at the grid's nodes, `values[iy][ix]` at `(xs[ix], ys[iy])`. Each
//! square of four nodes is crossed where the value passes the level between two of
//! its corners, at the point linear interpolation along that edge gives. A square
//! whose corners alternate (a saddle) is resolved by the mean of its corners, as is
//! usual; a square with a missing (non-finite) corner is left out, so that the line
//! stops at a failed point instead of running through it.

/// One piece of a level line: from one point to the other, in the axes' units.
pub type Segment = [(f64, f64); 2];

/// The pieces of the line where `values` equals `level`.
pub fn level_line(xs: &[f64], ys: &[f64], values: &[Vec<f64>], level: f64) -> Vec<Segment> {
    let mut segments = Vec::new();
    let at = |ix: usize, iy: usize| values.get(iy).and_then(|r| r.get(ix)).copied();
    for iy in 0..ys.len().saturating_sub(1) {
        for ix in 0..xs.len().saturating_sub(1) {
            // Corners counter-clockwise from the lower left: (x, y, value − level).
            let corners = [(ix, iy), (ix + 1, iy), (ix + 1, iy + 1), (ix, iy + 1)]
                .map(|(i, j)| (xs[i], ys[j], at(i, j).map_or(f64::NAN, |v| v - level)));
            if corners.iter().any(|c| !c.2.is_finite()) {
                continue;
            }
            // Where each edge k (corner k to k + 1) is crossed.
            let crossing = |k: usize| {
                let (a, b) = (corners[k], corners[(k + 1) % 4]);
                if (a.2 < 0.0) == (b.2 < 0.0) {
                    return None;
                }
                let u = a.2 / (a.2 - b.2);
                Some((a.0 + u * (b.0 - a.0), a.1 + u * (b.1 - a.1)))
            };
            let crossed: Vec<(usize, (f64, f64))> =
                (0..4).filter_map(|k| crossing(k).map(|p| (k, p))).collect();
            match crossed.as_slice() {
                [(_, p), (_, q)] => segments.push([*p, *q]),
                [(k0, p0), (_, p1), (_, p2), (_, p3)] => {
                    // A saddle: the mean decides which corners the line cuts off.
                    let mean = corners.iter().map(|c| c.2).sum::<f64>() / 4.0;
                    let first_corner_side = corners[*k0].2 < 0.0;
                    if (mean < 0.0) == first_corner_side {
                        segments.push([*p0, *p1]);
                        segments.push([*p2, *p3]);
                    } else {
                        segments.push([*p3, *p0]);
                        segments.push([*p1, *p2]);
                    }
                }
                _ => {}
            }
        }
    }
    segments
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// The level 1 of g = x + y on a grid lies on the line x + y = 1: every piece's
    /// ends are on it, and the pieces cover it from one edge of the map to the other.
    #[test]
    fn a_plane_is_cut_along_its_level_line() {
        let xs: Vec<f64> = (0..11).map(|i| f64::from(i) * 0.1).collect();
        let ys = xs.clone();
        let values: Vec<Vec<f64>> = ys
            .iter()
            .map(|y| xs.iter().map(|x| x + y).collect())
            .collect();
        let segments = level_line(&xs, &ys, &values, 1.0);
        assert!(!segments.is_empty());
        for s in &segments {
            for (x, y) in s {
                assert!((x + y - 1.0).abs() < 1e-12, "{s:?}");
            }
        }
        let length: f64 = segments
            .iter()
            .map(|[a, b]| (a.0 - b.0).hypot(a.1 - b.1))
            .sum();
        assert!((length - 2f64.sqrt()).abs() < 1e-9, "length {length}");
    }

    /// A missing point leaves a gap: no piece runs through its squares.
    #[test]
    fn the_line_stops_at_a_missing_point() {
        let xs = [0.0, 1.0, 2.0];
        let ys = [0.0, 1.0];
        let values = vec![vec![0.0, 2.0, f64::NAN], vec![0.0, 2.0, 0.0]];
        let segments = level_line(&xs, &ys, &values, 1.0);
        assert_eq!(segments.len(), 1, "{segments:?}");
        assert!(segments[0].iter().all(|p| (p.0 - 0.5).abs() < 1e-12));
    }
}
