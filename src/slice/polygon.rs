//! Regions of a layer and the two operations walls and shells are made of:
//! offsets (a region grown or shrunk by a distance, mitred joins) and
//! booleans (intersection, difference, union, non-zero fill).
//!
//! A region is a set of closed contours in mm, outer contours
//! counter-clockwise and holes clockwise, the last point not repeated. Both
//! operations are Clipper2's (the `clipper2-rust` port; PrusaSlicer's own
//! offsets and booleans are Clipper's) on an integer grid of
//! [`GRID_PER_MM`] points per mm, so their results are exact to half a grid
//! step (0.5 um). A region wider than the grid allows (about 10^12 mm)
//! is worked on a coarser grid.
//!
//! Why Clipper2 and not i_overlay, which this module used before: an offset
//! of one layer of the WebXR hand (78 vertices on average) took i_overlay
//! 189 us against Clipper2's 61 us, and a difference of two sections 56 us
//! against 29 us (`offbench` in BENCHMARKS.md, one run beside each other);
//! i_overlay's offset also returned half as many vertices again (every join's
//! two ends), which every later operation pays for. Offsets and booleans
//! were almost all of a mesh estimate's time.

use crate::slice::signed_area;
use clipper2_rust::core::{FillRule, Path64, Paths64, Point};
use clipper2_rust::engine::ClipType;
use clipper2_rust::engine_public::{Clipper64, PolyTree64};
use clipper2_rust::offset::{ClipperOffset, EndType, JoinType};
use std::cell::RefCell;

thread_local! {
    /// Each thread's clipper and offsetter, cleared before each use: their
    /// buffers are kept from one operation to the next (allocation was a
    /// tenth of an estimate).
    static CLIPPER: RefCell<(Clipper64, ClipperOffset)> =
        RefCell::new((Clipper64::new(), ClipperOffset::new(MITER_LIMIT, 0.0, false, false)));
}

/// A region: closed contours (outer counter-clockwise, holes clockwise), mm.
pub(crate) type Region = Vec<Vec<[f64; 2]>>;

/// The integer grid of the offsets and booleans, points per mm: 1 um, a
/// thousandth of a line width. Points a nanometre apart are one point, so
/// the nearly equal sections of a wall's layers do not make sliver edges.
pub(crate) const GRID_PER_MM: f64 = 1000.0;

/// Largest grid coordinate used, well inside Clipper2's range (2^62), so a
/// region grown by its own size still fits.
const MAX_GRID: f64 = 1e15;

/// Clipper2's miter limit: a mitred corner reaches at most this many offset
/// distances from the corner, and is squared off beyond (Clipper's and
/// PrusaSlicer's default for perimeters, 3).
pub(crate) const MITER_LIMIT: f64 = 3.0;

/// The grid scale for the regions given: [`GRID_PER_MM`], or coarser when a
/// coordinate (grown by `margin` mm) would leave [`MAX_GRID`].
fn scale_for<'a>(regions: impl IntoIterator<Item = &'a [Vec<[f64; 2]>]>, margin: f64) -> f64 {
    let m = regions
        .into_iter()
        .flatten()
        .flatten()
        .fold(margin.abs(), |m, p| {
            m.max(p[0].abs() + margin.abs())
                .max(p[1].abs() + margin.abs())
        });
    if m * GRID_PER_MM <= MAX_GRID {
        GRID_PER_MM
    } else {
        MAX_GRID / m
    }
}

fn to_grid(region: &[Vec<[f64; 2]>], s: f64) -> Paths64 {
    region
        .iter()
        .filter(|c| c.len() >= 3)
        .map(|c| {
            c.iter()
                .map(|p| Point::new(round(p[0] * s), round(p[1] * s)))
                .collect::<Path64>()
        })
        .collect()
}

/// `v` to the nearest integer, halves away from zero (as `f64::round`,
/// which is a library call on x86-64 without SSE4.1; a profiled 2 % of an
/// estimate). Saturates at the ends of `i64`.
fn round(v: f64) -> i64 {
    (v + 0.5_f64.copysign(v)) as i64
}

fn contour_of(c: &Path64, s: f64) -> Vec<[f64; 2]> {
    c.iter().map(|p| [p.x as f64 / s, p.y as f64 / s]).collect()
}

fn from_grid(paths: &Paths64, s: f64) -> Region {
    paths
        .iter()
        .filter(|c| c.len() >= 3)
        .map(|c| contour_of(c, s))
        .collect()
}

/// `region` offset by `delta` mm (negative: inward), mitred joins cut off at
/// [`MITER_LIMIT`]: every contour moved `|delta|` along its normals and the
/// result resolved with the positive fill rule, so parts narrower than
/// `2 |delta|` vanish when shrinking and parts closer than that merge when
/// growing. Empty when nothing is left.
pub(crate) fn offset(region: &[Vec<[f64; 2]>], delta: f64) -> Region {
    if region.is_empty() {
        return Vec::new();
    }
    let s = scale_for([region], delta);
    let paths = to_grid(region, s);
    if paths.is_empty() {
        return Vec::new();
    }
    let mut out = Paths64::new();
    CLIPPER.with_borrow_mut(|(_, o)| {
        o.clear();
        o.add_paths(&paths, JoinType::Miter, EndType::Polygon);
        o.execute(delta * s, &mut out);
    });
    from_grid(&out, s)
}

fn boolean(kind: ClipType, a: &[Vec<[f64; 2]>], b: &[Vec<[f64; 2]>]) -> Region {
    let s = scale_for([a, b], 0.0);
    let (a, b) = (to_grid(a, s), to_grid(b, s));
    let mut out = Paths64::new();
    CLIPPER.with_borrow_mut(|(c, _)| {
        c.clear();
        c.add_subject(&a);
        c.add_clip(&b);
        c.execute(kind, FillRule::NonZero, &mut out, None);
    });
    from_grid(&out, s)
}

/// `a ∩ b` (non-zero fill).
pub(crate) fn intersection(a: &[Vec<[f64; 2]>], b: &[Vec<[f64; 2]>]) -> Region {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    boolean(ClipType::Intersection, a, b)
}

/// `a \ b` (non-zero fill).
pub(crate) fn difference(a: &[Vec<[f64; 2]>], b: &[Vec<[f64; 2]>]) -> Region {
    if a.is_empty() {
        return Vec::new();
    }
    boolean(ClipType::Difference, a, b)
}

/// `a ∪ b` (non-zero fill).
pub(crate) fn union(a: &[Vec<[f64; 2]>], b: &[Vec<[f64; 2]>]) -> Region {
    if a.is_empty() && b.is_empty() {
        return Vec::new();
    }
    boolean(ClipType::Union, a, b)
}

/// The islands of `region` (each an outer contour and its holes) with their
/// areas, mm^2. Islands inside a hole are islands of their own.
pub(crate) fn islands(region: &[Vec<[f64; 2]>]) -> Vec<(Region, f64)> {
    if region.is_empty() {
        return Vec::new();
    }
    let s = scale_for([region], 0.0);
    let mut tree = PolyTree64::new();
    clipper2_rust::boolean_op_tree_64(
        ClipType::Union,
        FillRule::NonZero,
        &to_grid(region, s),
        &Paths64::new(),
        &mut tree,
    );
    clipper2_rust::poly_tree_to_faces64(&tree)
        .into_iter()
        .map(|face| {
            let mut island = vec![contour_of(&face.outer, s)];
            island.extend(face.holes.iter().map(|h| contour_of(h, s)));
            let area = island.iter().map(|c| signed_area(c)).sum::<f64>().abs();
            (island, area)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slice::test_rng::Lcg;

    fn area(r: &Region) -> f64 {
        r.iter().map(|c| signed_area(c)).sum()
    }

    fn square(x0: f64, y0: f64, side: f64) -> Vec<[f64; 2]> {
        vec![
            [x0, y0],
            [x0 + side, y0],
            [x0 + side, y0 + side],
            [x0, y0 + side],
        ]
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn a_square_offsets_to_the_analytic_squares() {
        let sq = vec![square(0.0, 0.0, 10.0)];
        // Inward by 1: the 8 mm square. Outward by 1, mitred (a right angle's
        // miter reaches sqrt 2 offsets, inside the limit of 3): the 12 mm one.
        let inner = offset(&sq, -1.0);
        assert_eq!(inner.len(), 1);
        assert!(close(area(&inner), 64.0, 1e-6), "{}", area(&inner));
        let outer = offset(&sq, 1.0);
        assert!(close(area(&outer), 144.0, 1e-6), "{}", area(&outer));
        // Outer contours come out counter-clockwise.
        assert!(signed_area(&outer[0]) > 0.0);
        // Narrower than twice the offset: nothing is left.
        assert!(offset(
            &[vec![[0.0, 0.0], [20.0, 0.0], [20.0, 1.5], [0.0, 1.5]]],
            -0.8
        )
        .is_empty());
        assert!(offset(&Vec::new(), 1.0).is_empty());
    }

    #[test]
    fn a_hole_grows_as_its_region_shrinks() {
        // A 20 mm square with a 10 mm square hole (clockwise), shrunk by 1:
        // 18^2 - 12^2.
        let mut hole = square(5.0, 5.0, 10.0);
        hole.reverse();
        let region = vec![square(0.0, 0.0, 20.0), hole];
        let r = offset(&region, -1.0);
        assert_eq!(r.len(), 2);
        assert!(close(area(&r), 324.0 - 144.0, 1e-6), "{}", area(&r));
        assert_eq!(r.iter().filter(|c| signed_area(c) < 0.0).count(), 1);
    }

    #[test]
    fn a_sharp_corner_is_squared_off_at_the_miter_limit() {
        // A thin isosceles triangle with a 10-degree apex: its miter would
        // reach 1 / sin(5 deg) = 11.5 offsets, beyond the limit of 3, so the
        // grown triangle is less than the full miter's (the triangle scaled).
        let t = vec![vec![[0.0, 0.0], [100.0, -8.748866], [100.0, 8.748866]]];
        let grown = area(&offset(&t, 1.0));
        // The full miter: the triangle whose sides are 1 mm out (its inradius
        // r grows by 1, so the area scales by ((r + 1) / r)^2).
        let a0 = area(&t);
        let p: f64 = t[0]
            .iter()
            .zip(t[0].iter().cycle().skip(1))
            .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
            .sum();
        let r = 2.0 * a0 / p;
        let full = a0 * ((r + 1.0) / r).powi(2);
        // Clipper's (and PrusaSlicer's) rule squares the apex off one offset
        // from the vertex, perpendicular to its bisector: the full miter's
        // tip beyond x = -1 is cut, a triangle of height 1 / sin(5 deg) - 1
        // and half-width height * tan(5 deg). The base corners (87.5 degrees)
        // are mitred in full.
        let half = 5f64.to_radians();
        let h = 1.0 / half.sin() - 1.0;
        let want = full - h * h * half.tan();
        // Each vertex is rounded to the grid: up to the boundary's length
        // times a grid step.
        assert!(
            close(grown, want, (p + 10.0) / GRID_PER_MM),
            "{grown} vs {want} (full miter {full})"
        );
    }

    #[test]
    fn booleans_of_two_squares_are_the_analytic_areas() {
        let a = vec![square(0.0, 0.0, 10.0)];
        let b = vec![square(5.0, 5.0, 10.0)];
        assert!(close(area(&intersection(&a, &b)), 25.0, 1e-9));
        assert!(close(area(&difference(&a, &b)), 75.0, 1e-9));
        assert!(close(area(&union(&a, &b)), 175.0, 1e-9));
        // Apart, and with an empty operand.
        let c = vec![square(20.0, 0.0, 1.0)];
        assert!(intersection(&a, &c).is_empty());
        assert!(close(area(&difference(&a, &c)), 100.0, 1e-9));
        assert!(intersection(&a, &Vec::new()).is_empty());
        assert!(close(area(&union(&Vec::new(), &a)), 100.0, 1e-9));
    }

    #[test]
    fn an_island_in_a_hole_is_an_island_of_its_own() {
        let mut hole = square(5.0, 5.0, 10.0);
        hole.reverse();
        let region = vec![square(0.0, 0.0, 20.0), hole, square(8.0, 8.0, 4.0)];
        let mut found: Vec<(usize, f64)> = islands(&region)
            .into_iter()
            .map(|(c, a)| (c.len(), a))
            .collect();
        found.sort_by(|x, y| x.1.total_cmp(&y.1));
        assert_eq!(found.len(), 2);
        assert_eq!(found[0].0, 1);
        assert!(close(found[0].1, 16.0, 1e-9));
        assert_eq!(found[1].0, 2);
        assert!(close(found[1].1, 400.0 - 100.0, 1e-9));
    }

    #[test]
    fn far_from_the_origin_the_grid_coarsens_and_areas_hold() {
        // 1e13 mm out: 1e16 grid points at 1 um, beyond the grid's range.
        let sq = vec![square(1e13, 1e13, 1e6)];
        let r = offset(&sq, -1e5);
        assert!(close(area(&r), 8e5 * 8e5, 1e-3 * 6.4e11), "{}", area(&r));
        let b = vec![square(1e13 + 5e5, 1e13, 1e6)];
        assert!(close(area(&intersection(&sq, &b)), 5e11, 1e-3 * 5e11));
    }

    /// A star-shaped polygon about (cx, cy) with `m` vertices, its radii
    /// within 15 % of `radius`: no corner is sharp enough for the miter
    /// limit, where the two engines differ (Clipper squares such a corner
    /// off one offset from the vertex, as PrusaSlicer's Clipper does;
    /// i_overlay at the limit).
    fn star(r: &mut Lcg, cx: f64, cy: f64, m: usize, radius: f64) -> Vec<[f64; 2]> {
        (0..m)
            .map(|i| {
                let a = std::f64::consts::TAU * (i as f64 + 0.3 * r.next()) / m as f64;
                let q = radius * (0.85 + 0.15 * r.next());
                [cx + q * a.cos(), cy + q * a.sin()]
            })
            .collect()
    }

    #[test]
    fn random_stars_offset_and_clip_as_a_second_engine_does() {
        use i_overlay::core::fill_rule::FillRule as F;
        use i_overlay::core::overlay_rule::OverlayRule;
        use i_overlay::float::single::SingleFloatOverlay;
        use i_overlay::mesh::float::outline::offset::OutlineOffset;
        use i_overlay::mesh::float::style::{LineJoin, OutlineStyle};
        let peer_area = |shapes: Vec<Vec<Vec<[f64; 2]>>>| -> f64 {
            shapes.iter().flatten().map(|c| signed_area(c)).sum()
        };
        let perimeter = |r: &Region| -> f64 {
            r.iter()
                .map(|c| {
                    (0..c.len())
                        .map(|i| crate::slice::infill::dist(c[i], c[(i + 1) % c.len()]))
                        .sum::<f64>()
                })
                .sum()
        };
        let mut r = Lcg(5);
        for case in 0..30 {
            let m = 8 + case % 40;
            let a = vec![star(&mut r, 0.0, 0.0, m, 20.0)];
            let b = vec![star(&mut r, 8.0, 3.0, m + 3, 15.0)];
            // Each vertex is rounded to the 1 um grid: the area may move by
            // up to the boundary's length times a grid step.
            let tol = (perimeter(&a) + perimeter(&b)) / GRID_PER_MM;
            for delta in [-2.0, -0.45, 0.2, 3.0] {
                // i_overlay's miter limit is the smallest angle it mitres:
                // 2 asin(1 / 3) for Clipper's limit of 3.
                let style = OutlineStyle::new(delta)
                    .line_join(LineJoin::Miter(2.0 * (1.0f64 / 3.0).asin()));
                let want = peer_area(a.outline(&style));
                let got = area(&offset(&a, delta));
                // The offset's boundary is at most as long as the star's
                // plus 2 pi |delta| plus the squared-off corners.
                let tol =
                    (perimeter(&a) + 2.0 * std::f64::consts::TAU * delta.abs() * 3.0) / GRID_PER_MM;
                assert!(
                    close(got, want, tol),
                    "case {case} offset {delta}: {got} vs {want}"
                );
            }
            for (rule, ours) in [
                (OverlayRule::Intersect, intersection(&a, &b)),
                (OverlayRule::Difference, difference(&a, &b)),
                (OverlayRule::Union, union(&a, &b)),
            ] {
                let want = peer_area(a.overlay(&b, rule, F::NonZero));
                let got = area(&ours);
                assert!(
                    close(got, want, tol),
                    "case {case} {rule:?}: {got} vs {want}"
                );
            }
        }
    }
}
