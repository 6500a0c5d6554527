//! Infill lines joined along the region's boundary, as PrusaSlicer joins
//! them (`Fill::connect_infill`, with its `infill_anchor` and
//! `infill_anchor_max`): the clipped lines of a pattern end on the boundary
//! of the infill region, and a slicer prints the boundary between two
//! neighbouring ends as part of the infill, so the nozzle goes on to the
//! next line without a travel.
//!
//! * Every line end is placed on the boundary contour it lies on, at its arc
//!   length `s` along that contour; each end has a neighbour before and
//!   after it along the contour.
//! * The lines of a surface (an outer contour and its holes) are joined and
//!   anchored only when it has more than one; a lone line is left bare.
//! * Sparse infill (a line spacing given): a line covers the wall within 0.8
//!   spacings of it, but for its last 1.7 spacings at either end. Line ends
//!   inside a covered stretch are done (nothing is drawn from them), and the
//!   wall beside an end is free only up to the nearest covered point.
//! * Joints: two neighbouring ends of different chains whose wall between
//!   is free and shorter than [`Anchors::max_mm`] are joined, shortest first
//!   (equal lengths, to a micrometre, in their order along the contours),
//!   never closing a loop (a union-find over the lines), so the joined lines
//!   are open chains. A joint too long anchors both ends instead.
//! * The ends left try a joint to the nearer, then the farther neighbour,
//!   and else get an anchor: the wall followed towards the freer side for
//!   [`Anchors::length_mm`], at most its free length and the way to the
//!   next end less half a line.
//!
//! Ends are found on the boundary, and the wall near a line, through a
//! uniform grid of its edges (each edge in the cells along it), so a layer
//! costs about O((n + m) log n) for n ends and m boundary edges, and the
//! covered wall a search of the cells along each line.

use crate::slice::infill::dist;
use crate::slice::{contains, signed_area};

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

    /// Vertex `i` (`i <= n`: vertex `n` is vertex 0 again).
    fn vertex(&self, i: usize) -> [f64; 2] {
        if i < self.pts.len() {
            self.pts[i]
        } else {
            self.pts[i - self.pts.len()]
        }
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

impl EdgeGrid {
    /// Every (contour, edge) within `r` of the segment `a b` (and maybe a
    /// few more), each once: the cells within `r` and half a cell of points
    /// half a cell apart along it.
    /// `seen[first[c] + e]` marks edge `e` of contour `c` as found for the
    /// query `id` (a stamp, so no clearing between queries).
    fn near_segment(
        &self,
        (a, b, r): ([f64; 2], [f64; 2], f64),
        (first, seen, id): (&[usize], &mut [u32], u32),
        out: &mut Vec<(u32, u32)>,
    ) {
        out.clear();
        // An edge point within r of the segment is within r + cell / 2 of a
        // sample point of both (each within a quarter cell of its cell's
        // sample), so this many cells either side hold its edge.
        let k = (r / self.cell + 0.5).floor() as usize + 1;
        let steps = (dist(a, b) / (0.5 * self.cell)).ceil().min(1e7) as usize + 1;
        let mut last = (usize::MAX, usize::MAX);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (cx, cy) = self.index([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            if (cx, cy) == last {
                continue;
            }
            last = (cx, cy);
            for y in cy.saturating_sub(k)..=(cy + k).min(self.ny - 1) {
                for x in cx.saturating_sub(k)..=(cx + k).min(self.nx - 1) {
                    for &(c, e) in &self.cells[y * self.nx + x] {
                        let slot = &mut seen[first[c as usize] + e as usize];
                        if *slot != id {
                            *slot = id;
                            out.push((c, e));
                        }
                    }
                }
            }
        }
    }
}

/// The part `[t0, t1]` (fractions of `p q`, `0 <= t0 <= t1 <= 1`) of the
/// segment `p q` within `r` of the segment `a b` (inside the capsule of
/// radius `r` around it), if any. The capsule is convex, so the part is one
/// interval: the hull of the parts in its two discs and its rectangle.
fn capsule_interval(
    p: [f64; 2],
    q: [f64; 2],
    a: [f64; 2],
    b: [f64; 2],
    r: f64,
) -> Option<(f64, f64)> {
    let d = [q[0] - p[0], q[1] - p[1]];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut add = |t0: f64, t1: f64| {
        let (t0, t1) = (t0.max(0.0), t1.min(1.0));
        if t0 <= t1 {
            lo = lo.min(t0);
            hi = hi.max(t1);
        }
    };
    let dot = |u: [f64; 2], v: [f64; 2]| u[0] * v[0] + u[1] * v[1];
    for c in [a, b] {
        // |p + t d - c|^2 <= r^2
        let f = [p[0] - c[0], p[1] - c[1]];
        let (qa, qb, qc) = (dot(d, d), 2.0 * dot(f, d), dot(f, f) - r * r);
        if qa == 0.0 {
            if qc <= 0.0 {
                add(0.0, 1.0);
            }
            continue;
        }
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            add((-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa));
        }
    }
    let l = dist(a, b);
    if l > 0.0 {
        let w = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
        let n = [-w[1], w[0]];
        let f = [p[0] - a[0], p[1] - a[1]];
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (x0, dx, x_lo, x_hi) in [
            (dot(f, w), dot(d, w), 0.0, l),
            (dot(f, n), dot(d, n), -r, r),
        ] {
            if dx == 0.0 {
                if x0 < x_lo || x0 > x_hi {
                    t0 = 1.0;
                    t1 = 0.0;
                }
            } else {
                let (ta, tb) = ((x_lo - x0) / dx, (x_hi - x0) / dx);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
            }
        }
        if t0 <= t1 {
            add(t0, t1);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// The island of each contour: an outer contour (counter-clockwise) is its
/// own, a hole belongs to the smallest outer contour around it.
fn islands(contours: &[Contour]) -> Vec<usize> {
    let area: Vec<f64> = contours.iter().map(|c| signed_area(c.pts)).collect();
    (0..contours.len())
        .map(|h| {
            if area[h] >= 0.0 {
                return h;
            }
            let q = contours[h].pts[0];
            (0..contours.len())
                .filter(|&o| area[o] > 0.0 && contains(contours[o].pts, q))
                .min_by(|&a, &b| area[a].total_cmp(&area[b]))
                .unwrap_or(h)
        })
        .collect()
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// PrusaSlicer's reach of an infill line over the wall beside it, in line
/// spacings (FillBase.cpp, `create_boundary_infill_graph`): the wall within
/// `COVER_SPACINGS` of a line is covered by it, but for the line's last
/// `END_SPACINGS` at either end.
const COVER_SPACINGS: f64 = 0.8;
const END_SPACINGS: f64 = 1.7;

/// Lengths below this are none, mm (PrusaSlicer's `SCALED_EPSILON`).
const EPS_MM: f64 = 1e-4;

/// A line end on the boundary, its neighbours along its contour and what is
/// left of the wall on either side (PrusaSlicer's `ContourIntersectionPoint`).
#[derive(Clone, Copy, Debug)]
struct End {
    contour: usize,
    /// Arc position along the contour, mm.
    s: f64,
    /// The ends before and after it along the contour (itself when alone).
    prev: usize,
    next: usize,
    /// Joined or anchored, or its line's end covered by another line:
    /// nothing more is drawn from it.
    consumed: bool,
    /// The wall towards `prev` (`next`) is partly covered or taken.
    prev_trimmed: bool,
    next_trimmed: bool,
    /// How much of the wall towards `prev` (`next`) is free, mm.
    free_prev: f64,
    free_next: f64,
}

impl End {
    fn consume_prev(&mut self) {
        self.free_prev = 0.0;
        self.prev_trimmed = true;
        self.consumed = true;
    }

    fn consume_next(&mut self) {
        self.free_next = 0.0;
        self.next_trimmed = true;
        self.consumed = true;
    }

    fn trim_prev(&mut self, len: f64) {
        if len < self.free_prev {
            self.free_prev = len;
            self.prev_trimmed = true;
        }
    }

    fn trim_next(&mut self, len: f64) {
        if len < self.free_next {
            self.free_next = len;
            self.next_trimmed = true;
        }
    }
}

/// The joints, anchors and the state of the ends while they are made.
struct Joiner<'a> {
    contours: &'a [Contour<'a>],
    ends: Vec<Option<End>>,
    /// Union-find over the segments: which chain each belongs to.
    parent: Vec<usize>,
    /// `link[e]`: the end joined to `e` and the wall between them (from `e`).
    link: Vec<Option<(usize, Vec<[f64; 2]>)>>,
    /// `anchor[e]`: the wall followed from the free end `e`, from its point.
    anchor: Vec<Vec<[f64; 2]>>,
    /// Half a line: an anchor stops this short of the next end, mm.
    half_width: f64,
}

impl Joiner<'_> {
    fn end(&self, e: usize) -> End {
        self.ends[e].expect("an end on the boundary")
    }

    fn end_mut(&mut self, e: usize) -> &mut End {
        self.ends[e].as_mut().expect("an end on the boundary")
    }

    /// Counter-clockwise distance from arc position `a` to `b` on contour `c`.
    fn ccw(&self, c: usize, a: f64, b: f64) -> f64 {
        if b >= a {
            b - a
        } else {
            self.contours[c].perimeter() - a + b
        }
    }

    fn could_connect_next(&self, e: usize) -> bool {
        let x = self.end(e);
        let n = self.end(x.next);
        !x.consumed && x.next != e && !n.consumed && !x.next_trimmed && !n.prev_trimmed
    }

    fn could_connect_prev(&self, e: usize) -> bool {
        let x = self.end(e);
        let p = self.end(x.prev);
        !x.consumed && x.prev != e && !p.consumed && !x.prev_trimmed && !p.next_trimmed
    }

    /// The wall of contour `c` from `p1` to `p2` (arc positions on one edge)
    /// is covered by a line: the ends between are consumed, the free wall
    /// of the ends either side shortened.
    fn cover(&mut self, along: &[(f64, usize)], c: usize, p1: f64, p2: f64) {
        let m = along.len();
        let (lo, hi) = if m == 1 {
            (along[0].1, along[0].1)
        } else {
            let k1 = along.partition_point(|x| x.0 < p1);
            let mut lo = along[if k1 == m { 0 } else { k1 }].1;
            if self.end(lo).s != p1 {
                lo = self.end(lo).prev;
            }
            let k2 = along.partition_point(|x| x.0 < p2);
            (lo, along[if k2 == m { 0 } else { k2 }].1)
        };
        if m > 1 && lo != hi {
            let mut x = self.end(lo).next;
            while x != hi {
                let y = self.end_mut(x);
                y.consume_prev();
                y.consume_next();
                x = y.next;
            }
        }
        let d_lo = self.ccw(c, self.end(lo).s, p1);
        let d_hi = self.ccw(c, p2, self.end(hi).s);
        self.end_mut(lo).trim_next(d_lo);
        self.end_mut(hi).trim_prev(d_hi);
    }

    /// Join the chains of ends `e` and `f`, `f` the next end after `e`
    /// along the contour (or the previous one, `backwards`).
    fn connect(&mut self, e: usize, f: usize, backwards: bool) {
        let (x, y) = (self.end(e), self.end(f));
        let (r0, r1) = (find(&mut self.parent, e / 2), find(&mut self.parent, f / 2));
        self.parent[r0] = r1;
        let c = &self.contours[x.contour];
        let path = if backwards {
            let mut p = c.walk(y.s, x.s);
            p.reverse();
            p
        } else {
            c.walk(x.s, y.s)
        };
        let mut back = path.clone();
        back.reverse();
        self.link[e] = Some((f, path));
        self.link[f] = Some((e, back));
        if backwards {
            self.end_mut(e).consume_prev();
            self.end_mut(f).consume_next();
        } else {
            self.end_mut(e).consume_next();
            self.end_mut(f).consume_prev();
        }
    }

    /// An anchor from `e` along the wall, backwards (clockwise) or not: at
    /// most `length` mm, the free wall on that side, and the way to the
    /// neighbouring end less half a line (PrusaSlicer's `take_limited`).
    fn take_limited(&mut self, e: usize, backwards: bool, length: f64) {
        let x = self.end(e);
        let free = if backwards { x.free_prev } else { x.free_next };
        if x.consumed || free <= EPS_MM {
            return;
        }
        let c = x.contour;
        let mut len = length.min(free);
        if x.next == e {
            len = len
                .min(self.contours[c].perimeter() - self.half_width)
                .max(0.0);
            let y = self.end_mut(e);
            y.consume_prev();
            y.consume_next();
        } else {
            let other = if backwards { x.prev } else { x.next };
            let os = self.end(other).s;
            let l = if backwards {
                self.ccw(c, os, x.s)
            } else {
                self.ccw(c, x.s, os)
            };
            len = len.min(l - self.half_width).max(0.0);
            if backwards {
                self.end_mut(e).consume_prev();
                if len > EPS_MM {
                    self.end_mut(other).trim_next(l - len);
                }
            } else {
                self.end_mut(e).consume_next();
                if len > EPS_MM {
                    self.end_mut(other).trim_prev(l - len);
                }
            }
        }
        if len > EPS_MM {
            let contour = &self.contours[c];
            self.anchor[e] = if backwards {
                let mut p = contour.walk(x.s - len, x.s);
                p.reverse();
                p
            } else {
                contour.walk(x.s, x.s + len)
            };
        }
    }
}

/// The segments joined into open polylines along `region`'s boundary (the
/// module doc), with anchors at the free ends. `spacing_mm` is the line
/// spacing of sparse infill, whose lines cover the wall beside them
/// (PrusaSlicer's `Fill::connect_infill`); `None` for solid lines, which
/// cover none. Without joints or anchors ([`Anchors::none`]) every segment
/// is its own two-point polyline.
pub fn join(
    region: &[Vec<[f64; 2]>],
    segs: &[[[f64; 2]; 2]],
    a: &Anchors,
    spacing_mm: Option<f64>,
) -> Vec<Vec<[f64; 2]>> {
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
    let mut ends: Vec<Option<End>> = vec![None; n_ends];
    for (c, v) in along.iter_mut().enumerate() {
        v.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let m = v.len();
        let p = contours[c].perimeter();
        for k in 0..m {
            let (s, e) = v[k];
            let (sp, prev) = v[(k + m - 1) % m];
            let (sn, next) = v[(k + 1) % m];
            let (free_prev, free_next) = if m == 1 {
                (p, p)
            } else {
                ((s - sp).rem_euclid(p), (sn - s).rem_euclid(p))
            };
            ends[e] = Some(End {
                contour: c,
                s,
                prev,
                next,
                consumed: false,
                prev_trimmed: false,
                next_trimmed: false,
                free_prev,
                free_next,
            });
        }
    }
    // PrusaSlicer joins and anchors the lines of a surface (an outer
    // contour with its holes) only when it has more than one
    // (`fill_surface_by_multilines`): a lone line is printed bare.
    let island = islands(&contours);
    let mut lines_in = vec![0usize; contours.len()];
    for i in 0..segs.len() {
        if let Some((c, _)) = place[2 * i].or(place[2 * i + 1]) {
            lines_in[island[c]] += 1;
        }
    }
    for (e, x) in ends.iter_mut().enumerate() {
        let seg = place[e & !1].or(place[e | 1]);
        if let (Some(x), Some((c, _))) = (x, seg) {
            if lines_in[island[c]] <= 1 {
                x.consumed = true;
            }
        }
    }
    let mut j = Joiner {
        contours: &contours,
        ends,
        parent: (0..segs.len()).collect(),
        link: vec![None; n_ends],
        anchor: vec![Vec::new(); n_ends],
        half_width: 0.5 * spacing_mm.unwrap_or(0.0),
    };
    // The wall each sparse line covers (but for its ends).
    if let Some(s) = spacing_mm {
        let (r, clip) = (COVER_SPACINGS * s, END_SPACINGS * s);
        let mut near = Vec::new();
        let first: Vec<usize> = contours
            .iter()
            .scan(0, |n, c| {
                let f = *n;
                *n += c.pts.len();
                Some(f)
            })
            .collect();
        let mut seen = vec![0u32; contours.iter().map(|c| c.pts.len()).sum()];
        for (id, g) in segs.iter().enumerate() {
            let l = dist(g[0], g[1]);
            if l <= 2.0 * clip {
                continue;
            }
            let u = [(g[1][0] - g[0][0]) / l, (g[1][1] - g[0][1]) / l];
            let a0 = [g[0][0] + clip * u[0], g[0][1] + clip * u[1]];
            let b0 = [g[1][0] - clip * u[0], g[1][1] - clip * u[1]];
            grid.near_segment((a0, b0, r), (&first, &mut seen, id as u32 + 1), &mut near);
            for &(c, e) in &near {
                let (c, e) = (c as usize, e as usize);
                if along[c].is_empty() {
                    continue;
                }
                let contour = &contours[c];
                let (p, q) = (contour.vertex(e), contour.vertex(e + 1));
                if let Some((t0, t1)) = capsule_interval(p, q, a0, b0, r) {
                    let le = contour.arc[e + 1] - contour.arc[e];
                    let p1 = contour.arc[e] + t0 * le;
                    let p2 = contour.arc[e] + t1 * le;
                    j.cover(&along[c], c, p1, p2);
                }
            }
        }
    }
    // Joints between neighbouring ends, shortest first; lengths equal to a
    // micrometre (parallel lines' joints, equal but for rounding) keep their
    // order along the contours, so the choice does not hang on the last
    // bits of the coordinates. A joint over the limit anchors both ends.
    let mut arcs: Vec<(f64, usize)> = Vec::new();
    for v in &along {
        for &(s, e) in v {
            if j.could_connect_next(e) {
                let n = j.end(e).next;
                arcs.push((j.ccw(j.end(e).contour, s, j.end(n).s), e));
            }
        }
    }
    arcs.sort_by_key(|x| (x.0 * 1e3).round() as i64);
    for (len, e) in arcs {
        let f = j.end(e).next;
        if j.end(e).consumed || j.end(f).consumed {
            continue;
        }
        if find(&mut j.parent, e / 2) == find(&mut j.parent, f / 2) {
            continue;
        }
        if len < a.max_mm {
            j.connect(e, f, false);
        } else if a.length_mm > EPS_MM {
            j.take_limited(e, false, a.length_mm);
            j.take_limited(f, true, a.length_mm);
        }
    }
    // The ends left: a joint to either neighbour (the nearer first) that
    // closes no loop, or else an anchor along the freer side.
    for e in 0..n_ends {
        let Some(x) = j.ends[e] else { continue };
        if x.consumed {
            continue;
        }
        let p = x.contour;
        let lprev = if j.could_connect_prev(e) {
            j.ccw(p, j.end(x.prev).s, x.s)
        } else {
            f64::INFINITY
        };
        let lnext = if j.could_connect_next(e) {
            j.ccw(p, x.s, j.end(x.next).s)
        } else {
            f64::INFINITY
        };
        let order = if lprev <= lnext {
            [(lprev, true), (lnext, false)]
        } else {
            [(lnext, false), (lprev, true)]
        };
        let mut connected = false;
        for (l, backwards) in order {
            if !l.is_finite() || l > a.max_mm {
                break;
            }
            let f = if backwards { x.prev } else { x.next };
            if find(&mut j.parent, e / 2) == find(&mut j.parent, f / 2) {
                continue;
            }
            j.connect(e, f, backwards);
            connected = true;
            break;
        }
        if !connected && a.length_mm > EPS_MM {
            let x = j.end(e);
            if x.free_prev.max(x.free_next) > EPS_MM {
                j.take_limited(e, x.free_prev > x.free_next, a.length_mm);
            }
        }
    }
    // Walk the chains from their free ends.
    let Joiner { link, anchor, .. } = j;
    let mut used = vec![false; segs.len()];
    let mut out = Vec::new();
    for start in 0..n_ends {
        if used[start / 2] || link[start].is_some() {
            continue;
        }
        let mut poly: Vec<[f64; 2]> = anchor[start].iter().rev().copied().collect();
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
                    for &q in &anchor[other] {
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
        let out = join(&square(10.0), &lines(), &a, None);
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
        let out = join(&square(10.0), &lines(), &a, None);
        assert_eq!(out.len(), 10);
        assert!(out.iter().all(|p| (length(p) - 10.0).abs() < 1e-12));
        assert_eq!(
            join(&square(10.0), &lines(), &Anchors::none(), None).len(),
            10
        );
    }

    #[test]
    fn a_free_end_gets_its_anchor_along_the_wall() {
        // Two lines, joints off: each end follows the wall for 1 mm.
        let a = Anchors {
            length_mm: 1.0,
            max_mm: 0.0,
        };
        let segs = [[[0.0, 3.0], [10.0, 3.0]], [[0.0, 7.0], [10.0, 7.0]]];
        let out = join(&square(10.0), &segs, &a, None);
        assert_eq!(out.len(), 2);
        for p in &out {
            // 10 mm of line and 1 mm of wall at each end.
            assert!((length(p) - 12.0).abs() < 1e-9, "{}", length(p));
            // The anchors lie on the wall (x = 0 or 10).
            for q in [p[0], p[p.len() - 1]] {
                assert!(q[0] == 0.0 || q[0] == 10.0, "{q:?}");
            }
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
        let out = join(&diamond, &segs, &a, None);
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
        let out = join(&square(10.0), &segs, &a, None);
        assert_eq!(out.len(), 1);
        assert!((length(&out[0]) - 22.0).abs() < 1e-9, "{}", length(&out[0]));
        assert!(out[0].contains(&[10.0, 0.0]));
    }

    #[test]
    fn a_line_beside_the_wall_covers_it_and_the_ends_there() {
        // A and B cross the square 2 mm apart; C runs 0.2 mm under the top
        // wall, within 0.8 spacings of it, so the top wall between A's and
        // B's ends is covered (PrusaSlicer's rule) and those ends are not
        // joined; their bottom ends are. Without the rule (solid lines)
        // A's top end joins C's left end (1.2 mm), the shortest joint.
        let segs = [
            [[1.0, 0.0], [1.0, 10.0]],
            [[3.0, 0.0], [3.0, 10.0]],
            [[0.0, 9.8], [10.0, 9.8]],
        ];
        let a = Anchors {
            length_mm: 0.0,
            max_mm: 50.0,
        };
        let mut covered: Vec<f64> = join(&square(10.0), &segs, &a, Some(0.5))
            .iter()
            .map(|p| length(p))
            .collect();
        covered.sort_by(f64::total_cmp);
        assert_eq!(covered.len(), 2, "{covered:?}");
        assert!(
            (covered[0] - 10.0).abs() < 1e-9 && (covered[1] - 22.0).abs() < 1e-9,
            "{covered:?}"
        );
        let plain = join(&square(10.0), &segs, &a, None);
        assert_eq!(plain.len(), 1);
        assert!(
            (length(&plain[0]) - 33.2).abs() < 1e-9,
            "{}",
            length(&plain[0])
        );
    }

    #[test]
    fn a_lone_line_in_its_island_gets_no_anchor() {
        // Two squares 20 mm apart: one line in the first, two in the
        // second. PrusaSlicer joins and anchors only where a surface has
        // more than one line.
        let mut region = square(10.0);
        region.push(vec![[20.0, 0.0], [30.0, 0.0], [30.0, 10.0], [20.0, 10.0]]);
        let segs = [
            [[0.0, 5.0], [10.0, 5.0]],
            [[20.0, 3.0], [30.0, 3.0]],
            [[20.0, 7.0], [30.0, 7.0]],
        ];
        let a = Anchors {
            length_mm: 1.0,
            max_mm: 50.0,
        };
        let out = join(&region, &segs, &a, Some(0.4));
        assert_eq!(out.len(), 2);
        let mut l: Vec<f64> = out.iter().map(|p| length(p)).collect();
        l.sort_by(f64::total_cmp);
        // The lone line bare; the pair joined by 4 mm of wall, each free
        // end anchored by 1 mm.
        assert!((l[0] - 10.0).abs() < 1e-9, "{l:?}");
        assert!((l[1] - 26.0).abs() < 1e-9, "{l:?}");
    }

    #[test]
    fn the_capsule_interval_is_the_part_within_reach() {
        // The x axis from 0 to 10 against the segment (2, 1)-(6, 1) with
        // radius 2: within reach where the distance to it is <= 2, from
        // x = 2 - sqrt(3) to 6 + sqrt(3).
        let (t0, t1) =
            capsule_interval([0.0, 0.0], [10.0, 0.0], [2.0, 1.0], [6.0, 1.0], 2.0).unwrap();
        let r3 = 3f64.sqrt();
        assert!((10.0 * t0 - (2.0 - r3)).abs() < 1e-12 && (10.0 * t1 - (6.0 + r3)).abs() < 1e-12);
        assert!(capsule_interval([0.0, 0.0], [10.0, 0.0], [2.0, 3.0], [6.0, 3.0], 2.0).is_none());
    }
}
