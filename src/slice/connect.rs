//! Infill lines joined along the region's boundary, as PrusaSlicer joins
//! them (its `infill_anchor` and `infill_anchor_max`): the clipped lines of a
//! pattern end on the boundary of the infill region, and a slicer prints the
//! boundary between two neighbouring ends as part of the infill, so the
//! nozzle goes on to the next line without a travel.
//!
//! * Every line end is placed on the boundary contour it lies on, at its arc
//!   length `s` along that contour.
//! * Along each contour, two ends that follow each other (no other end
//!   between them) and belong to different lines are a candidate joint of
//!   length `s_b - s_a`, the boundary between them; joints longer than
//!   [`Anchors::max_mm`] are not made.
//! * Joints are taken shortest first (equal lengths, to a micrometre, in
//!   their order along the contours), each end at most once, never closing
//!   a loop (a union-find over the lines), so the joined lines are open
//!   chains.
//! * An end left free gets an anchor: the boundary followed from it for
//!   [`Anchors::length_mm`], or up to half way to the next end if that is
//!   nearer.
//!
//! Ends are found on the boundary through a uniform grid of its edges (each
//! edge in the cells along it), so a layer costs about O((n + m) log n) for
//! n ends and m boundary edges.

use crate::slice::infill::dist;

/// How infill lines are joined (PrusaSlicer's names in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchors {
    /// A free end follows the boundary this far, mm (`infill_anchor`, by
    /// default 600 % of a 0.4 mm line).
    pub length_mm: f64,
    /// Two ends are joined along the boundary when it is at most this long
    /// between them, mm (0: no joints; `infill_anchor_max`).
    pub max_mm: f64,
}

impl Anchors {
    /// PrusaSlicer 2.5's defaults for a 0.4 mm line: anchors of 2.4 mm,
    /// joints up to 50 mm.
    pub fn prusa() -> Self {
        Anchors {
            length_mm: 2.4,
            max_mm: 50.0,
        }
    }

    /// Lines left as they are: no joints, no anchors.
    pub fn none() -> Self {
        Anchors {
            length_mm: 0.0,
            max_mm: 0.0,
        }
    }

    /// Check both lengths are finite and >= 0; the error names the field
    /// (`infill_anchor_mm`, `infill_anchor_max_mm`).
    pub fn validate(&self) -> crate::Result<()> {
        for (field, what, v) in [
            ("infill_anchor_mm", "infill anchor length", self.length_mm),
            ("infill_anchor_max_mm", "longest infill joint", self.max_mm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(crate::Error::setting(
                    field,
                    format!("{what} must be a finite number >= 0, got {v} mm"),
                ));
            }
        }
        Ok(())
    }
}

/// A boundary contour with the arc length at each vertex.
struct Contour<'a> {
    pts: &'a [[f64; 2]],
    /// `arc[i]`: length from vertex 0 to vertex i; `arc[n]` the perimeter.
    arc: Vec<f64>,
}

impl Contour<'_> {
    fn perimeter(&self) -> f64 {
        self.arc[self.pts.len()]
    }

    fn vertex(&self, i: usize) -> [f64; 2] {
        self.pts[i % self.pts.len()]
    }

    /// The boundary from arc position `s0` forward to `s1` (wrapping; less
    /// than a perimeter): its two end points and the vertices between.
    fn walk(&self, s0: f64, s1: f64) -> Vec<[f64; 2]> {
        let p = self.perimeter();
        let n = self.pts.len();
        let s0 = s0.rem_euclid(p);
        let end = s0 + (s1 - s0).rem_euclid(p);
        let mut out = vec![self.at(s0)];
        // The first vertex after s0; vertex i lies at base + arc[i].
        let mut i = self.arc.partition_point(|&a| a <= s0);
        let mut base = 0.0;
        for _ in 0..=n {
            if i >= n {
                i -= n;
                base += p;
            }
            if base + self.arc[i] >= end {
                break;
            }
            out.push(self.pts[i]);
            i += 1;
        }
        out.push(self.at(end));
        out
    }

    /// The point at arc position `s` (taken modulo the perimeter).
    fn at(&self, s: f64) -> [f64; 2] {
        let p = self.perimeter();
        let s = s.rem_euclid(p);
        let n = self.pts.len();
        let i = self.arc.partition_point(|&a| a <= s).clamp(1, n) - 1;
        let (a, b) = (self.vertex(i), self.vertex(i + 1));
        let l = self.arc[i + 1] - self.arc[i];
        let t = if l > 0.0 { (s - self.arc[i]) / l } else { 0.0 };
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }
}

/// A uniform grid over the boundary's edges: (contour, edge) per cell.
struct EdgeGrid {
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<(u32, u32)>>,
}

impl EdgeGrid {
    fn new(contours: &[Contour]) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut edges = 0usize;
        for c in contours {
            edges += c.pts.len();
            for p in c.pts {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        let w = (hi[0] - lo[0]).max(1e-9);
        let h = (hi[1] - lo[1]).max(1e-9);
        // About one edge per cell, at most 2^20 cells.
        let cells = (edges.max(1) as f64).min((1 << 20) as f64);
        let cell = ((w * h) / cells).sqrt().max(w.max(h) / 1024.0);
        let nx = ((w / cell).floor() as usize + 1).min(1 << 11);
        let ny = ((h / cell).floor() as usize + 1).min(1 << 11);
        let mut g = EdgeGrid {
            origin: lo,
            cell,
            nx,
            ny,
            cells: vec![Vec::new(); nx * ny],
        };
        // Each edge goes into the cells of points half a cell apart along it
        // (linear in its length, not its bounding box's area); every point
        // of the edge is then within a quarter cell of one of them, so a
        // search of a point's cell and its neighbours finds the edge.
        for (ci, c) in contours.iter().enumerate() {
            for e in 0..c.pts.len() {
                let (a, b) = (c.vertex(e), c.vertex(e + 1));
                let steps = (dist(a, b) / (0.5 * cell)).ceil().min(1e7) as usize + 1;
                let mut last = usize::MAX;
                for s in 0..=steps {
                    let t = s as f64 / steps as f64;
                    let (x, y) = g.index([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
                    let at = y * nx + x;
                    if at != last {
                        g.cells[at].push((ci as u32, e as u32));
                        last = at;
                    }
                }
            }
        }
        g
    }

    fn index(&self, p: [f64; 2]) -> (usize, usize) {
        let f =
            |v: f64, o: f64, n: usize| (((v - o) / self.cell).floor().max(0.0) as usize).min(n - 1);
        (
            f(p[0], self.origin[0], self.nx),
            f(p[1], self.origin[1], self.ny),
        )
    }

    /// The contour and arc position of the boundary point nearest `p`
    /// within `tol`, searching `p`'s cell and its neighbours.
    fn locate(&self, contours: &[Contour], p: [f64; 2], tol: f64) -> Option<(usize, f64)> {
        let (cx, cy) = self.index(p);
        let mut best: Option<(f64, usize, f64)> = None;
        for y in cy.saturating_sub(1)..=(cy + 1).min(self.ny - 1) {
            for x in cx.saturating_sub(1)..=(cx + 1).min(self.nx - 1) {
                for &(ci, e) in &self.cells[y * self.nx + x] {
                    let c = &contours[ci as usize];
                    let e = e as usize;
                    let (a, b) = (c.vertex(e), c.vertex(e + 1));
                    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                    let l2 = dx * dx + dy * dy;
                    let t = if l2 > 0.0 {
                        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let q = [a[0] + t * dx, a[1] + t * dy];
                    let d = dist(p, q);
                    if d <= tol && best.is_none_or(|b| d < b.0) {
                        let s = c.arc[e] + t * (c.arc[e + 1] - c.arc[e]);
                        best = Some((d, ci as usize, s));
                    }
                }
            }
        }
        best.map(|b| (b.1, b.2))
    }
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// The segments joined into open polylines along `region`'s boundary (the
/// module doc), with anchors at the free ends. Without joints or anchors
/// ([`Anchors::none`]) every segment is its own two-point polyline.
pub fn join(region: &[Vec<[f64; 2]>], segs: &[[[f64; 2]; 2]], a: &Anchors) -> Vec<Vec<[f64; 2]>> {
    let plain = || segs.iter().map(|g| vec![g[0], g[1]]).collect();
    if segs.is_empty() || (a.max_mm <= 0.0 && a.length_mm <= 0.0) {
        return plain();
    }
    let contours: Vec<Contour> = region
        .iter()
        .filter(|c| c.len() >= 3)
        .map(|c| {
            let mut arc = Vec::with_capacity(c.len() + 1);
            arc.push(0.0);
            for i in 0..c.len() {
                let l = dist(c[i], c[(i + 1) % c.len()]);
                arc.push(arc[i] + l);
            }
            Contour { pts: c, arc }
        })
        .filter(|c| c.perimeter() > 0.0)
        .collect();
    if contours.is_empty() {
        return plain();
    }
    let grid = EdgeGrid::new(&contours);
    let extent = grid.cell * grid.nx.max(grid.ny) as f64;
    let tol = 1e-6 * extent.max(1.0);
    // End 2 i + k is end k of segment i; where it lies on the boundary.
    let n_ends = 2 * segs.len();
    let place: Vec<Option<(usize, f64)>> = (0..n_ends)
        .map(|e| grid.locate(&contours, segs[e / 2][e % 2], tol))
        .collect();
    // Ends along each contour in arc order.
    let mut along: Vec<Vec<(f64, usize)>> = vec![Vec::new(); contours.len()];
    for (e, p) in place.iter().enumerate() {
        if let Some((c, s)) = *p {
            along[c].push((s, e));
        }
    }
    for v in &mut along {
        v.sort_by(|x, y| x.0.total_cmp(&y.0));
    }
    // Candidate joints: consecutive ends of different segments.
    let mut cand: Vec<(f64, usize, usize, usize)> = Vec::new();
    for (c, v) in along.iter().enumerate() {
        let p = contours[c].perimeter();
        let m = v.len();
        if m < 2 {
            continue;
        }
        for k in 0..m {
            let (s0, e0) = v[k];
            let (s1, e1) = v[(k + 1) % m];
            if e0 / 2 == e1 / 2 {
                continue;
            }
            let len = (s1 - s0).rem_euclid(p);
            if len <= a.max_mm {
                cand.push((len, c, e0, e1));
            }
        }
    }
    // Shortest first; lengths equal to a micrometre (parallel lines' joints,
    // equal but for rounding) keep their order along the contours, so the
    // choice does not hang on the last bits of the coordinates.
    cand.sort_by_key(|x| (x.0 * 1e3).round() as i64);
    let mut parent: Vec<usize> = (0..segs.len()).collect();
    // link[e]: the end joined to e and the boundary between them (from e).
    let mut link: Vec<Option<(usize, Vec<[f64; 2]>)>> = vec![None; n_ends];
    for (_, c, e0, e1) in cand {
        if link[e0].is_some() || link[e1].is_some() {
            continue;
        }
        let (r0, r1) = (find(&mut parent, e0 / 2), find(&mut parent, e1 / 2));
        if r0 == r1 {
            continue;
        }
        parent[r0] = r1;
        let (s0, s1) = (place[e0].unwrap().1, place[e1].unwrap().1);
        let path = contours[c].walk(s0, s1);
        let mut back = path.clone();
        back.reverse();
        link[e0] = Some((e1, path));
        link[e1] = Some((e0, back));
    }
    // Anchors for free ends: along the boundary, at most half way to the
    // next end.
    let anchor = |e: usize| -> Vec<[f64; 2]> {
        let Some((c, s)) = place[e] else {
            return Vec::new();
        };
        if a.length_mm <= 0.0 {
            return Vec::new();
        }
        let v = &along[c];
        let p = contours[c].perimeter();
        let k = v.partition_point(|x| x.0 < s);
        let next = v
            .iter()
            .cycle()
            .skip(k)
            .take(v.len())
            .find(|x| x.1 != e)
            .map_or(p, |x| (x.0 - s).rem_euclid(p));
        let len = a.length_mm.min(next / 2.0);
        if len <= 0.0 {
            return Vec::new();
        }
        contours[c].walk(s, s + len)
    };
    // Walk the chains from their free ends.
    let mut used = vec![false; segs.len()];
    let mut out = Vec::new();
    for start in 0..n_ends {
        if used[start / 2] || link[start].is_some() {
            continue;
        }
        let mut poly: Vec<[f64; 2]> = anchor(start).into_iter().rev().collect();
        let mut e = start;
        loop {
            let i = e / 2;
            used[i] = true;
            let other = e ^ 1;
            push(&mut poly, segs[i][e % 2]);
            push(&mut poly, segs[i][other % 2]);
            match &link[other] {
                Some((next, path)) => {
                    for &q in path {
                        push(&mut poly, q);
                    }
                    e = *next;
                }
                None => {
                    for q in anchor(other) {
                        push(&mut poly, q);
                    }
                    break;
                }
            }
        }
        out.push(poly);
    }
    out
}

/// Append `q` unless it repeats the last point.
fn push(poly: &mut Vec<[f64; 2]>, q: [f64; 2]) {
    if poly.last().is_none_or(|&l| dist(l, q) > 1e-12) {
        poly.push(q);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(a: f64) -> Vec<Vec<[f64; 2]>> {
        vec![vec![[0.0, 0.0], [a, 0.0], [a, a], [0.0, a]]]
    }

    fn length(p: &[[f64; 2]]) -> f64 {
        p.windows(2).map(|w| dist(w[0], w[1])).sum()
    }

    /// Ten lines across a 10 mm square, 1 mm apart.
    fn lines() -> Vec<[[f64; 2]; 2]> {
        (0..10)
            .map(|i| {
                let y = 0.5 + i as f64;
                [[0.0, y], [10.0, y]]
            })
            .collect()
    }

    #[test]
    fn parallel_lines_join_into_one_zigzag() {
        let a = Anchors {
            length_mm: 0.0,
            max_mm: 50.0,
        };
        let out = join(&square(10.0), &lines(), &a);
        // One chain: the ten lines and nine joints of 1 mm along the walls.
        assert_eq!(out.len(), 1);
        assert!(
            (length(&out[0]) - 109.0).abs() < 1e-9,
            "{}",
            length(&out[0])
        );
        // It starts and ends at the first and the last line.
        let ys = [out[0][0][1], out[0][out[0].len() - 1][1]];
        assert!(ys.contains(&0.5) && ys.contains(&9.5), "{ys:?}");
    }

    #[test]
    fn joints_longer_than_the_limit_are_not_made() {
        let a = Anchors {
            length_mm: 0.0,
            max_mm: 0.5,
        };
        let out = join(&square(10.0), &lines(), &a);
        assert_eq!(out.len(), 10);
        assert!(out.iter().all(|p| (length(p) - 10.0).abs() < 1e-12));
        assert_eq!(join(&square(10.0), &lines(), &Anchors::none()).len(), 10);
    }

    #[test]
    fn a_free_end_gets_its_anchor_along_the_wall() {
        let a = Anchors {
            length_mm: 1.0,
            max_mm: 0.0,
        };
        let out = join(&square(10.0), &[[[0.0, 5.0], [10.0, 5.0]]], &a);
        assert_eq!(out.len(), 1);
        // 10 mm of line and 1 mm of wall at each end.
        assert!((length(&out[0]) - 12.0).abs() < 1e-9, "{}", length(&out[0]));
        // The anchors lie on the wall (x = 0 or 10).
        for q in [out[0][0], out[0][out[0].len() - 1]] {
            assert!(q[0] == 0.0 || q[0] == 10.0, "{q:?}");
        }
    }

    #[test]
    fn ends_on_long_diagonal_walls_are_found() {
        // A diamond: four long diagonal walls; two horizontal lines whose
        // ends lie on them, 1 mm apart: one joint along the right wall.
        let diamond = vec![vec![[0.0, -50.0], [50.0, 0.0], [0.0, 50.0], [-50.0, 0.0]]];
        let segs = [[[-49.0, 1.0], [49.0, 1.0]], [[-48.0, 2.0], [48.0, 2.0]]];
        let a = Anchors {
            length_mm: 0.0,
            max_mm: 5.0,
        };
        let out = join(&diamond, &segs, &a);
        assert_eq!(out.len(), 1);
        let want = 98.0 + 96.0 + 2f64.sqrt();
        assert!((length(&out[0]) - want).abs() < 1e-9, "{}", length(&out[0]));
    }

    #[test]
    fn a_joint_across_a_corner_follows_the_wall() {
        // Two lines ending near the corner (10, 0): one along y = 1 to
        // x = 10, one along x = 9 down to y = 0; the wall between their ends
        // runs (10, 1) -> (10, 0) -> (9, 0): 2 mm, the contour's order.
        let segs = [[[0.0, 1.0], [10.0, 1.0]], [[9.0, 10.0], [9.0, 0.0]]];
        let a = Anchors {
            length_mm: 0.0,
            max_mm: 3.0,
        };
        let out = join(&square(10.0), &segs, &a);
        assert_eq!(out.len(), 1);
        assert!((length(&out[0]) - 22.0).abs() < 1e-9, "{}", length(&out[0]));
        assert!(out[0].contains(&[10.0, 0.0]));
    }
}
