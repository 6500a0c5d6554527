//! A layer printed island by island, as slicers print it: PrusaSlicer goes
//! through a layer's islands in turn (`GCode::process_layer`), each
//! island's walls and then its infill, so the head crosses between the
//! separate parts of a section once per part, not once per wall.
//!
//! The islands are the counter-clockwise contours of the outermost shell
//! (the external perimeters). A path belongs to the island of its own
//! contour if it is one, else to the smallest island around its first
//! point (a hole's walls and an island inside a hole go with theirs), or,
//! when none is around it, to the last island. Islands are taken in the
//! order of their walls; inside one: walls, top surface, solid infill,
//! sparse infill, each in the order it had.

use crate::slice::infill::{dist, LayerPaths};
use crate::slice::{bbox, contains, signed_area};

/// Which of a layer's path lists ([`LayerPaths`]) a path is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    /// `perimeters` (the first `external_perimeters` are the outermost).
    Perimeter,
    /// `top_solid`.
    TopSolid,
    /// `solid`.
    Solid,
    /// `infill` (sparse).
    Infill,
}

/// Put the layer's paths in island order ([`LayerPaths::order`]; left
/// empty for a layer of one island, whose order is the lists' own) and
/// its travel, the jumps between consecutive paths, measured in that order.
pub fn order(p: &mut LayerPaths) {
    p.order.clear();
    let ext = p.external_perimeters.min(p.perimeters.len());
    // (perimeter index, box, area) of each island's outline.
    let outlines: Vec<(usize, [f64; 4], f64)> = p.perimeters[..ext]
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let a = signed_area(c);
            (a > 0.0).then(|| {
                let b = bbox(c.iter());
                (i, b, a)
            })
        })
        .collect();
    if outlines.len() <= 1 {
        return;
    }
    let island_of = |q: [f64; 2]| -> usize {
        outlines
            .iter()
            .enumerate()
            .filter(|(_, (i, b, _))| {
                q[0] >= b[0]
                    && q[0] <= b[2]
                    && q[1] >= b[1]
                    && q[1] <= b[3]
                    && contains(&p.perimeters[*i], q)
            })
            .min_by(|x, y| x.1 .2.total_cmp(&y.1 .2))
            .map_or(outlines.len() - 1, |(k, _)| k)
    };
    let mut buckets: Vec<Vec<(Feature, usize)>> = vec![Vec::new(); outlines.len()];
    for (feature, list) in [
        (Feature::Perimeter, &p.perimeters),
        (Feature::TopSolid, &p.top_solid),
        (Feature::Solid, &p.solid),
        (Feature::Infill, &p.infill),
    ] {
        for (i, path) in list.iter().enumerate() {
            let Some(&q) = path.first() else { continue };
            let own = (feature == Feature::Perimeter)
                .then(|| outlines.iter().position(|o| o.0 == i))
                .flatten();
            buckets[own.unwrap_or_else(|| island_of(q))].push((feature, i));
        }
    }
    p.order = buckets.concat();
    let mut travel = 0.0;
    let mut last: Option<[f64; 2]> = None;
    for path in p.paths() {
        if let (Some(a), Some(&b)) = (last, path.first()) {
            travel += dist(a, b);
        }
        last = path.last().copied().or(last);
    }
    p.travel_length = travel;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed counter-clockwise square from (x, y), side a.
    fn square(x: f64, y: f64, a: f64) -> Vec<[f64; 2]> {
        vec![[x, y], [x + a, y], [x + a, y + a], [x, y + a], [x, y]]
    }

    #[test]
    fn two_islands_are_printed_one_after_the_other() {
        // Two 10 mm squares 20 mm apart, each with an outer and an inner
        // wall and one infill line, listed wall by wall as the offsets give
        // them: A's outer, B's outer, A's inner, B's inner.
        let mut p = LayerPaths {
            perimeters: vec![
                square(0.0, 0.0, 10.0),
                square(30.0, 0.0, 10.0),
                square(1.0, 1.0, 8.0),
                square(31.0, 1.0, 8.0),
            ],
            external_perimeters: 2,
            infill: vec![vec![[32.0, 5.0], [38.0, 5.0]], vec![[2.0, 5.0], [8.0, 5.0]]],
            ..LayerPaths::default()
        };
        order(&mut p);
        use Feature::*;
        assert_eq!(
            p.order,
            vec![
                (Perimeter, 0),
                (Perimeter, 2),
                (Infill, 1),
                (Perimeter, 1),
                (Perimeter, 3),
                (Infill, 0)
            ]
        );
        // The jumps: A's outer to its inner, to its line, to B's outer,
        // to its inner, to its line.
        let want = 2f64.sqrt()
            + dist([1.0, 1.0], [2.0, 5.0])
            + dist([8.0, 5.0], [30.0, 0.0])
            + 2f64.sqrt()
            + dist([31.0, 1.0], [32.0, 5.0]);
        assert!(
            (p.travel_length - want).abs() < 1e-12,
            "{} vs {want}",
            p.travel_length
        );
        assert_eq!(p.paths().count(), 6);
    }

    #[test]
    fn one_island_keeps_the_lists_order_and_a_hole_goes_with_its_island() {
        // A square with a square hole: one island (the hole's wall is
        // clockwise), so no order is needed.
        let mut hole = square(4.0, 4.0, 2.0);
        hole.reverse();
        let mut p = LayerPaths {
            perimeters: vec![square(0.0, 0.0, 10.0), hole],
            external_perimeters: 2,
            infill: vec![vec![[1.0, 1.0], [9.0, 1.0]]],
            ..LayerPaths::default()
        };
        order(&mut p);
        assert!(p.order.is_empty());
        // An island inside the hole is its own: the smallest around it.
        p.perimeters.push(square(4.5, 4.5, 1.0));
        p.external_perimeters = 3;
        p.infill.push(vec![[4.6, 5.0], [5.4, 5.0]]);
        order(&mut p);
        use Feature::*;
        assert_eq!(
            p.order,
            vec![
                (Perimeter, 0),
                (Perimeter, 1),
                (Infill, 0),
                (Perimeter, 2),
                (Infill, 1)
            ]
        );
    }
}
