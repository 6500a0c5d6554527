//! A family of parallel lines clipped to a polygon set by scanline crossings:
//! the infill pattern's lines inside a layer's region.
//!
//! # What it computes
//! The lines are `n . p = c + i s` for the integers `i` in `i0..=i1`, with
//! unit normal `n`, unit direction `d` (`d . n = 0`), phase `c` and spacing `s`
//! (mm). In the frame `u = n . p`, `t = d . p` every edge of the region
//! `(u0, t0) -> (u1, t1)` that spans a line's `u` crosses it once at
//! `t = t0 + (u - u0) (t1 - t0) / (u1 - u0)`, with the winding direction
//! `sign(u1 - u0)`. Along each line the crossings sorted by `t` give the
//! winding number of the region (non-zero rule, as the slicer's regions are
//! oriented loops, outer boundaries counter-clockwise, holes clockwise) on
//! each interval between them; the line's pieces are the intervals where it
//! is not zero, and pieces that touch (within `eps`) are one piece.
//!
//! # Lines through vertices and along edges
//! A line through a vertex must count the edges there once: an edge is taken
//! as spanning `u` when `min(u0, u1) <= u < max(u0, u1)`, which gives the
//! region's points just above the line (in `u`). That rule alone would keep a
//! line lying along a boundary edge with the region above it, so a line that
//! passes through a vertex is clipped a second time with the mirrored rule
//! (`min < u <= max`: the points just below) and only what both keep is kept.
//! So a line through the region's interior is kept, a line along its boundary
//! (the region on one side only) is dropped, as the lines of a clipper with
//! the boundary excluded.
//!
//! # Cost
//! O(E + K log K) for E edges and K crossings (a counting sort by line, then
//! each line's crossings by `t`), with memory O(K + lines): against a general
//! polygon clipper (i_overlay's string clipping, used before) the pattern of
//! a layer costs a few per cent of the time.

/// One crossing of a line: its `t`, its winding direction, and which rule
/// keeps it (bit 0: the points above the line, bit 1: below).
#[derive(Clone, Copy)]
struct Crossing {
    t: f64,
    dir: i32,
    rules: u8,
}

const ABOVE: u8 = 1;
const BELOW: u8 = 2;

/// The pieces of the lines `n . p = c + i s`, `i` in `i0..=i1`, inside
/// `region` (non-zero winding), appended to `out` as segments from low to
/// high `t = d . p`, line by line in order of `i`. Pieces closer than `eps`
/// (mm) are joined, and pieces no longer than `eps` dropped.
pub(crate) fn clip_family(
    region: &[Vec<[f64; 2]>],
    (d, n): ([f64; 2], [f64; 2]),
    (c, s): (f64, f64),
    (i0, i1): (i64, i64),
    eps: f64,
    out: &mut Vec<[[f64; 2]; 2]>,
) {
    if i1 < i0 {
        return;
    }
    let lines = (i1 - i0 + 1) as usize;
    let uv = |p: &[f64; 2]| (n[0] * p[0] + n[1] * p[1], d[0] * p[0] + d[1] * p[1]);
    // The lines an edge spans (closed range; the rules decide the ends).
    let span = |ua: f64, ub: f64| -> Option<(usize, usize)> {
        let (lo, hi) = if ua < ub { (ua, ub) } else { (ub, ua) };
        let a = (((lo - c) / s).ceil() as i64).max(i0);
        let b = (((hi - c) / s).floor() as i64).min(i1);
        (a <= b).then(|| ((a - i0) as usize, (b - i0) as usize))
    };
    let edges = || {
        region.iter().flat_map(|ring| {
            let m = ring.len();
            (0..m).map(move |k| (&ring[k], &ring[(k + 1) % m]))
        })
    };
    // Counting sort of the crossings by line: counts, offsets, fill.
    let mut start = vec![0usize; lines + 1];
    for (p, q) in edges() {
        let ((ua, _), (ub, _)) = (uv(p), uv(q));
        if ua == ub {
            continue;
        }
        if let Some((a, b)) = span(ua, ub) {
            for k in a..=b {
                start[k + 1] += 1;
            }
        }
    }
    for k in 0..lines {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut crossings = vec![
        Crossing {
            t: 0.0,
            dir: 0,
            rules: 0
        };
        start[lines]
    ];
    for (p, q) in edges() {
        let ((ua, ta), (ub, tb)) = (uv(p), uv(q));
        if ua == ub {
            continue;
        }
        let Some((a, b)) = span(ua, ub) else { continue };
        let (lo, hi) = if ua < ub { (ua, ub) } else { (ub, ua) };
        let dir = if ub > ua { 1 } else { -1 };
        let slope = (tb - ta) / (ub - ua);
        for k in a..=b {
            let u = c + (i0 + k as i64) as f64 * s;
            let mut rules = 0;
            if lo <= u && u < hi {
                rules |= ABOVE;
            }
            if lo < u && u <= hi {
                rules |= BELOW;
            }
            let t = if u == ua {
                ta
            } else if u == ub {
                tb
            } else {
                ta + (u - ua) * slope
            };
            crossings[fill[k]] = Crossing { t, dir, rules };
            fill[k] += 1;
        }
    }
    let mut above = Vec::new();
    let mut below = Vec::new();
    let mut both = Vec::new();
    for k in 0..lines {
        let xs = &mut crossings[start[k]..start[k + 1]];
        if xs.is_empty() {
            continue;
        }
        xs.sort_by(|a, b| a.t.total_cmp(&b.t));
        let u = c + (i0 + k as i64) as f64 * s;
        let at = |t: f64| [u * n[0] + t * d[0], u * n[1] + t * d[1]];
        let pieces: &[(f64, f64)] = if xs.iter().all(|x| x.rules == ABOVE | BELOW) {
            sweep(xs, ABOVE, eps, &mut above);
            &above
        } else {
            sweep(xs, ABOVE, eps, &mut above);
            sweep(xs, BELOW, eps, &mut below);
            intersect(&above, &below, eps, &mut both);
            &both
        };
        out.extend(pieces.iter().map(|&(t0, t1)| [at(t0), at(t1)]));
    }
}

/// The intervals of non-zero winding along one line from its crossings
/// sorted by `t`, taking the crossings of `rule`; touching intervals joined,
/// intervals no longer than `eps` dropped.
fn sweep(xs: &[Crossing], rule: u8, eps: f64, out: &mut Vec<(f64, f64)>) {
    out.clear();
    let mut winding = 0;
    let mut open = 0.0;
    for x in xs.iter().filter(|x| x.rules & rule != 0) {
        let was = winding;
        winding += x.dir;
        if was == 0 && winding != 0 {
            open = x.t;
        } else if was != 0 && winding == 0 {
            match out.last_mut() {
                Some(last) if open <= last.1 + eps => last.1 = x.t,
                _ => out.push((open, x.t)),
            }
        }
    }
    out.retain(|&(a, b)| b - a > eps);
}

/// The intersection of two sorted lists of disjoint intervals, intervals no
/// longer than `eps` dropped.
fn intersect(a: &[(f64, f64)], b: &[(f64, f64)], eps: f64, out: &mut Vec<(f64, f64)>) {
    out.clear();
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        let lo = a[i].0.max(b[j].0);
        let hi = a[i].1.min(b[j].1);
        if hi - lo > eps {
            out.push((lo, hi));
        }
        if a[i].1 < b[j].1 {
            i += 1;
        } else {
            j += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slice::test_rng::Lcg;

    fn horizontal(
        region: &[Vec<[f64; 2]>],
        c: f64,
        s: f64,
        i0: i64,
        i1: i64,
    ) -> Vec<[[f64; 2]; 2]> {
        let mut out = Vec::new();
        clip_family(
            region,
            ([1.0, 0.0], [0.0, 1.0]),
            (c, s),
            (i0, i1),
            1e-9,
            &mut out,
        );
        out
    }

    #[test]
    fn a_square_keeps_its_interior_lines_and_drops_its_edges() {
        let sq = vec![vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]];
        // Lines y = 0, 1, ..., 10: y = 0 and y = 10 lie along edges.
        let segs = horizontal(&sq, 0.0, 1.0, 0, 10);
        assert_eq!(segs.len(), 9);
        for (k, s) in segs.iter().enumerate() {
            assert_eq!(*s, [[0.0, (k + 1) as f64], [10.0, (k + 1) as f64]]);
        }
        // Clockwise (a hole's orientation alone) fills the same under non-zero.
        let cw: Vec<Vec<[f64; 2]>> = vec![sq[0].iter().rev().copied().collect()];
        assert_eq!(horizontal(&cw, 0.0, 1.0, 0, 10), segs);
    }

    #[test]
    fn a_hole_splits_the_lines_and_a_vertex_counts_once() {
        // A diamond with its tips on the lines y = 0 and y = 4, a square hole.
        let region = vec![
            vec![[2.0, 0.0], [4.0, 2.0], [2.0, 4.0], [0.0, 2.0]],
            vec![[1.5, 1.5], [1.5, 2.5], [2.5, 2.5], [2.5, 1.5]],
        ];
        let segs = horizontal(&region, 0.0, 1.0, 0, 4);
        // y = 1: x in [1, 3]; y = 2: [0, 1.5] and [2.5, 4]; y = 3: [1, 3]; the
        // tips (y = 0, 4) are single points.
        let want = vec![
            [[1.0, 1.0], [3.0, 1.0]],
            [[0.0, 2.0], [1.5, 2.0]],
            [[2.5, 2.0], [4.0, 2.0]],
            [[1.0, 3.0], [3.0, 3.0]],
        ];
        assert_eq!(segs, want);
    }

    #[test]
    fn overlapping_and_touching_loops_are_one_region() {
        let a = vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]];
        let b = vec![[2.0, 1.0], [6.0, 1.0], [6.0, 3.0], [2.0, 3.0]];
        let c = vec![[6.0, 0.5], [8.0, 0.5], [8.0, 3.5], [6.0, 3.5]];
        let segs = horizontal(&[a, b, c], 0.5, 1.0, 0, 3);
        // y = 0.5: [0, 4] (c's bottom edge lies on it); 1.5, 2.5: [0, 8] as
        // one; 3.5: [0, 4].
        let want = vec![
            [[0.0, 0.5], [4.0, 0.5]],
            [[0.0, 1.5], [8.0, 1.5]],
            [[0.0, 2.5], [8.0, 2.5]],
            [[0.0, 3.5], [4.0, 3.5]],
        ];
        assert_eq!(segs, want);
    }

    /// The same lines clipped by i_overlay (a general polygon clipper, the
    /// boundary excluded), pieces of one line merged: the peer. Its integer
    /// grid spans the lines (120 mm): points exact to about 1e-7 mm.
    fn peer(
        region: &[Vec<[f64; 2]>],
        (d, n): ([f64; 2], [f64; 2]),
        (c, s): (f64, f64),
        (i0, i1): (i64, i64),
    ) -> Vec<(i64, f64, f64)> {
        use i_overlay::core::fill_rule::FillRule;
        use i_overlay::float::clip::FloatClip;
        use i_overlay::string::clip::ClipRule;
        let rule = ClipRule {
            invert: false,
            boundary_included: false,
        };
        let at = |u: f64, t: f64| [u * n[0] + t * d[0], u * n[1] + t * d[1]];
        let lines: Vec<Vec<[f64; 2]>> = (i0..=i1)
            .map(|i| {
                let u = c + i as f64 * s;
                vec![at(u, -60.0), at(u, 60.0)]
            })
            .collect();
        let proj = |v: [f64; 2], p: &[f64; 2]| v[0] * p[0] + v[1] * p[1];
        let mut pieces: Vec<(i64, f64, f64)> = lines
            .clip_by(&region.to_vec(), FillRule::NonZero, rule)
            .into_iter()
            .filter(|p| p.len() >= 2)
            .map(|p| {
                let u = proj(n, &p[0]);
                let (a, b) = (proj(d, &p[0]), proj(d, &p[p.len() - 1]));
                (((u - c) / s).round() as i64, a.min(b), a.max(b))
            })
            .collect();
        pieces.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let mut out: Vec<(i64, f64, f64)> = Vec::new();
        for p in pieces {
            match out.last_mut() {
                Some(l) if l.0 == p.0 && p.1 <= l.2 + 1e-6 => l.2 = l.2.max(p.2),
                _ => out.push(p),
            }
        }
        out.retain(|p| p.2 - p.1 > 1e-6);
        out
    }

    fn ours(
        region: &[Vec<[f64; 2]>],
        (d, n): ([f64; 2], [f64; 2]),
        (c, s): (f64, f64),
        (i0, i1): (i64, i64),
    ) -> Vec<(i64, f64, f64)> {
        let mut segs = Vec::new();
        clip_family(region, (d, n), (c, s), (i0, i1), 1e-9, &mut segs);
        let proj = |v: [f64; 2], p: &[f64; 2]| v[0] * p[0] + v[1] * p[1];
        segs.iter()
            .map(|g| {
                let u = proj(n, &g[0]);
                (((u - c) / s).round() as i64, proj(d, &g[0]), proj(d, &g[1]))
            })
            .filter(|p| p.2 - p.1 > 1e-6)
            .collect()
    }

    fn same(a: &[(i64, f64, f64)], b: &[(i64, f64, f64)], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}: {a:?}\nvs peer {b:?}");
        for (x, y) in a.iter().zip(b) {
            assert!(
                x.0 == y.0 && (x.1 - y.1).abs() < 1e-5 && (x.2 - y.2).abs() < 1e-5,
                "{what}: {x:?} vs peer {y:?}"
            );
        }
    }

    #[test]
    fn random_stars_with_holes_match_a_polygon_clipper() {
        let mut r = Lcg(7);
        for case in 0..40 {
            let mut region = Vec::new();
            for k in 0..1 + case % 4 {
                let (cx, cy) = (r.next() * 20.0, r.next() * 20.0);
                let m = 3 + (r.next() * 12.0) as usize;
                let mut angles: Vec<f64> =
                    (0..m).map(|_| r.next() * std::f64::consts::TAU).collect();
                angles.sort_by(f64::total_cmp);
                let radius = 3.0 + r.next() * 8.0;
                let mut ring: Vec<[f64; 2]> = angles
                    .iter()
                    .map(|a| {
                        let q = radius * (0.3 + 0.7 * r.next());
                        [cx + q * a.cos(), cy + q * a.sin()]
                    })
                    .collect();
                // Every third loop runs clockwise: a hole where it lies
                // inside another, a negative region elsewhere.
                if k % 3 == 2 {
                    ring.reverse();
                }
                region.push(ring);
            }
            let phi = r.next() * std::f64::consts::PI;
            let (sn, cs) = phi.sin_cos();
            let frame = ([cs, sn], [-sn, cs]);
            let fam = (r.next(), 0.3 + r.next());
            let lines = (-120, 120);
            same(
                &ours(&region, frame, fam, lines),
                &peer(&region, frame, fam, lines),
                &format!("case {case}"),
            );
        }
    }

    #[test]
    fn lattice_rectangles_with_lines_through_their_corners_match_a_polygon_clipper() {
        // Unions of integer rectangles cut by lines at integers (through every
        // corner, along every horizontal edge) and at half-integers.
        let mut r = Lcg(11);
        for case in 0..60 {
            let mut region = Vec::new();
            for _ in 0..1 + case % 5 {
                let x0 = (r.next() * 8.0).floor();
                let y0 = (r.next() * 8.0).floor();
                let x1 = x0 + 1.0 + (r.next() * 4.0).floor();
                let y1 = y0 + 1.0 + (r.next() * 4.0).floor();
                region.push(vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]);
            }
            for frame in [([1.0, 0.0], [0.0, 1.0]), ([0.0, 1.0], [-1.0, 0.0])] {
                for fam in [(0.0, 1.0), (0.5, 1.0), (0.0, 0.5)] {
                    let lines = (-30, 30);
                    same(
                        &ours(&region, frame, fam, lines),
                        &peer(&region, frame, fam, lines),
                        &format!("case {case} {frame:?} {fam:?}"),
                    );
                }
            }
        }
    }
}
