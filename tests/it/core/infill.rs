//! Perimeters and infill (slice::infill): infill lengths on a square against
//! the count of grid lines inside it, perimeter lengths and corners, the
//! density rule rho A / w on large regions for every pattern, holes, angle
//! invariance, real sliced layers and bad settings (the CLI is in cli::infill).

use crate::common::assert_close;
use morphwatt::mesh::generate;
use morphwatt::slice::infill::{layer_paths, toolpaths, InfillSettings, LayerPaths, Pattern};
use morphwatt::slice::{contains, signed_area, slice, Loop, SliceSettings};
use std::f64::consts::PI;

fn lp(points: Vec<[f64; 2]>) -> Loop {
    let area = signed_area(&points);
    Loop {
        points,
        area,
        depth: usize::from(area < 0.0),
    }
}

/// Counter-clockwise rectangle [x0, x1] x [y0, y1].
fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

fn disk(r: f64, n: usize, c: [f64; 2]) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = 2.0 * PI * k as f64 / n as f64;
            [c[0] + r * t.cos(), c[1] + r * t.sin()]
        })
        .collect()
}

fn settings(pattern: Pattern, density: f64, angle_deg: f64, perimeters: usize) -> InfillSettings {
    InfillSettings {
        pattern,
        density,
        angle_deg,
        line_width: 0.4,
        perimeters,
        origin: [0.0, 0.0],
    }
}

/// Integers i with lo < i s < hi: the grid lines (phase 0) strictly inside.
fn lines_inside(lo: f64, hi: f64, s: f64) -> usize {
    let first = (lo / s).floor() as i64 + 1;
    let last = (hi / s).ceil() as i64 - 1;
    (last - first + 1).max(0) as usize
}

#[test]
fn square_infill_length_counts_the_grid_lines_inside() {
    let (x0, y0, a) = (0.13, -0.71, 10.3);
    let sq = [lp(rect(x0, y0, x0 + a, y0 + a))];
    let w = 0.4;
    let rho = 0.25;
    // Lines at angle 0 are y = i s; at 90 degrees, x = i s.
    let s1 = w / rho;
    let ny = lines_inside(y0, y0 + a, s1);
    let nx = lines_inside(x0, x0 + a, s1);
    assert!(ny > 5 && nx > 5);
    for (angle, n) in [(0.0, ny), (90.0, nx)] {
        let p = layer_paths(&sq, &settings(Pattern::Lines, rho, angle, 0)).unwrap();
        assert_close(p.infill_length, n as f64 * a, 1e-5, "lines");
        assert_eq!(p.infill.len(), n);
        assert!(p.perimeters.is_empty());
        assert_close(p.extrusion_length, p.infill_length, 1e-12, "L_T");
        for g in &p.infill {
            assert_eq!(g.len(), 2);
            assert_close(
                (g[1][0] - g[0][0]).hypot(g[1][1] - g[0][1]),
                a,
                1e-6,
                "segment",
            );
        }
    }
    // Grid: both families, each spaced 2 w / rho.
    let s2 = 2.0 * w / rho;
    let n2 = lines_inside(y0, y0 + a, s2) + lines_inside(x0, x0 + a, s2);
    for angle in [0.0, 90.0] {
        let p = layer_paths(&sq, &settings(Pattern::Grid, rho, angle, 0)).unwrap();
        assert_close(p.infill_length, n2 as f64 * a, 1e-5, "grid");
        assert_eq!(p.infill.len(), n2);
    }
    // A square at the same place in the other axis gives twice one family.
    let sq2 = [lp(rect(x0, x0, x0 + a, x0 + a))];
    let p = layer_paths(&sq2, &settings(Pattern::Grid, rho, 0.0, 0)).unwrap();
    assert_close(
        p.infill_length,
        2.0 * lines_inside(x0, x0 + a, s2) as f64 * a,
        1e-5,
        "grid, twice",
    );
}

#[test]
fn the_lines_pass_through_the_pattern_origin() {
    // Lines at angle 0 are y = o_y + i s: moving the origin by a fraction
    // of the spacing moves every line with it, and the count of lines
    // across the square is that of the grid shifted to the origin.
    let (x0, y0, a) = (0.0, 0.0, 10.0);
    let sq = [lp(rect(x0, y0, x0 + a, y0 + a))];
    let s1 = 0.4 / 0.25;
    for oy in [0.0, 0.37, -1.1, 1e3 + 0.5] {
        let st = InfillSettings {
            origin: [5.0, oy],
            ..settings(Pattern::Lines, 0.25, 0.0, 0)
        };
        let p = layer_paths(&sq, &st).unwrap();
        assert_eq!(
            p.infill.len(),
            lines_inside(y0 - oy, y0 + a - oy, s1),
            "origin y {oy}"
        );
        for g in &p.infill {
            let k = (g[0][1] - oy) / s1;
            assert!(
                (k - k.round()).abs() < 1e-9,
                "origin y {oy}: a line at y {}",
                g[0][1]
            );
        }
    }
    let bad = InfillSettings {
        origin: [f64::NAN, 0.0],
        ..settings(Pattern::Lines, 0.25, 0.0, 0)
    };
    let e = layer_paths(&sq, &bad).unwrap_err();
    assert!(e.to_string().contains("origin"), "{e}");
}

#[test]
fn square_perimeters_have_offset_lengths_and_four_corners_each() {
    let (a, w) = (10.3, 0.4);
    let sq = [lp(rect(1.0, 2.0, 1.0 + a, 2.0 + a))];
    let p = layer_paths(&sq, &settings(Pattern::Lines, 0.2, 0.0, 2)).unwrap();
    assert_eq!(p.perimeters.len(), 2);
    let perim = p.extrusion_length - p.infill_length;
    assert_close(
        perim,
        4.0 * (a - w) + 4.0 * (a - 3.0 * w),
        1e-5,
        "perimeters",
    );
    for (k, c) in p.perimeters.iter().enumerate() {
        // Four corners, closed: the first point repeated.
        assert_eq!(c.len(), 5, "perimeter {k}: {c:?}");
        assert_eq!(c[0], c[4]);
        let side = a - (2 * k + 1) as f64 * w;
        for e in c.windows(2) {
            assert_close(
                (e[1][0] - e[0][0]).hypot(e[1][1] - e[0][1]),
                side,
                1e-6,
                "side",
            );
        }
    }
    // The infill lies in the square shrunk by 2 w: lines of length a - 4 w.
    for g in &p.infill {
        assert_close(
            (g[1][0] - g[0][0]).hypot(g[1][1] - g[0][1]),
            a - 4.0 * w,
            1e-6,
            "infill segment",
        );
    }
    // A square whose infill region vanishes: the two perimeters alone.
    let small = [lp(rect(0.0, 0.0, 1.6, 1.6))];
    let p = layer_paths(&small, &settings(Pattern::Triangles, 0.2, 0.0, 2)).unwrap();
    assert!(p.infill.is_empty());
    assert_eq!(p.perimeters.len(), 2);
    assert_close(p.extrusion_length, 4.0 * 1.2 + 4.0 * 0.4, 1e-6, "small");
    assert_eq!(p.turning_points, 8);
    // The travel is the jump from the outer seam to the nearest inner corner.
    assert_close(p.travel_length, 0.4 * 2f64.sqrt(), 1e-6, "travel");
    // More perimeters than fit stop early.
    let p = layer_paths(&small, &settings(Pattern::Lines, 0.2, 0.0, 10)).unwrap();
    assert_eq!(p.perimeters.len(), 2);
    assert!(p.infill.is_empty());
}

/// |L - rho A / w| <= k P (k families, P the boundary length): each family's
/// length times its spacing is a midpoint-free Riemann sum of the chord length,
/// off by at most the spacing times the chord's total variation (<= P).
#[test]
fn large_regions_follow_the_density_rule_for_every_pattern() {
    let w = 0.4;
    let regions: [(&str, Vec<[f64; 2]>); 2] = [
        ("square", rect(-50.0, -50.0, 50.0, 50.0)),
        ("disk", disk(50.0, 512, [3.0, -7.0])),
    ];
    for (name, pts) in regions {
        let area = signed_area(&pts);
        let perim: f64 = (0..pts.len())
            .map(|i| {
                let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
                (b[0] - a[0]).hypot(b[1] - a[1])
            })
            .sum();
        let loops = [lp(pts)];
        for pattern in Pattern::all() {
            for rho in [0.2, 0.5] {
                let k = match pattern {
                    Pattern::Lines => 1.0,
                    Pattern::Grid => 2.0,
                    _ => 3.0,
                };
                let p = layer_paths(&loops, &settings(pattern, rho, 30.0, 0)).unwrap();
                let want = rho * area / w;
                let err = (p.infill_length - want).abs();
                assert!(
                    err <= k * perim && err <= 0.02 * want,
                    "{name} {pattern} {rho}: {} vs {want}",
                    p.infill_length
                );
            }
        }
    }
}

#[test]
fn no_infill_inside_a_hole() {
    let w = 0.4;
    let outer = rect(0.0, 0.0, 20.0, 20.0);
    let mut hole = rect(6.0, 7.0, 13.0, 12.0);
    hole.reverse();
    let loops = [lp(outer), lp(hole.clone())];
    assert_eq!(loops[1].depth, 1);
    for pattern in Pattern::all() {
        let p = layer_paths(&loops, &settings(pattern, 0.3, 17.0, 2)).unwrap();
        assert!(!p.infill.is_empty());
        // Perimeters: 2 around the outside, 2 around the hole.
        assert_eq!(p.perimeters.len(), 4, "{pattern}");
        // The hole grown by the two walls (less a rounding margin), and the
        // outer square shrunk by them (plus the margin).
        let hole_grown = rect(
            6.0 - 2.0 * w + 1e-6,
            7.0 - 2.0 * w + 1e-6,
            13.0 + 2.0 * w - 1e-6,
            12.0 + 2.0 * w - 1e-6,
        );
        for g in &p.infill {
            // Points along each segment, ends included.
            for t in 0..=20 {
                let f = t as f64 / 20.0;
                let q = [
                    g[0][0] + f * (g[1][0] - g[0][0]),
                    g[0][1] + f * (g[1][1] - g[0][1]),
                ];
                assert!(!contains(&hole, q), "{pattern}: {q:?} in the hole");
                assert!(
                    !contains(&hole_grown, q),
                    "{pattern}: {q:?} on the hole's walls"
                );
                let m = 2.0 * w - 1e-6;
                assert!(
                    q[0] >= m && q[0] <= 20.0 - m && q[1] >= m && q[1] <= 20.0 - m,
                    "{pattern}: {q:?} outside the infill region"
                );
            }
        }
    }
}

#[test]
fn infill_length_hardly_depends_on_the_angle() {
    let loops = [lp(disk(30.0, 512, [0.0, 0.0]))];
    for pattern in Pattern::all() {
        let l: Vec<f64> = [0.0, 17.0, 45.0]
            .iter()
            .map(|&a| {
                layer_paths(&loops, &settings(pattern, 0.3, a, 2))
                    .unwrap()
                    .infill_length
            })
            .collect();
        let mean = l.iter().sum::<f64>() / 3.0;
        for x in &l {
            assert!((x - mean).abs() < 0.015 * mean, "{pattern}: {l:?}");
        }
    }
}

#[test]
fn travel_and_order_of_a_serpentine_square() {
    // Lines on a square: the greedy order walks line after line, each jump one
    // spacing (the nearest endpoint is the neighbour line's end).
    let sq = [lp(rect(0.1, 0.1, 10.1, 10.1))];
    let p = layer_paths(&sq, &settings(Pattern::Lines, 0.4, 0.0, 0)).unwrap();
    let n = p.infill.len();
    assert_eq!(n, lines_inside(0.1, 10.1, 1.0));
    assert_close(p.travel_length, (n - 1) as f64 * 1.0, 1e-6, "travel");
    // Every segment's two ends are turns but the very first and last points.
    assert_eq!(p.turning_points, 2 * n - 2);
}

#[test]
fn every_layer_of_a_sphere_has_finite_paths() {
    let m = generate::uv_sphere(10.0, 32, 64);
    let s = slice(&m, &SliceSettings::uniform(0.5)).unwrap();
    for pattern in Pattern::all() {
        let t = toolpaths(&s, &settings(pattern, 0.2, 0.0, 2)).unwrap();
        assert_eq!(t.len(), s.layers.len());
        let mut total = 0.0;
        for (k, l) in t.iter().enumerate() {
            for path in l.paths() {
                assert!(path.len() >= 2);
                assert!(path.iter().all(|q| q[0].is_finite() && q[1].is_finite()));
                // Inside the sphere's silhouette.
                assert!(path.iter().all(|q| q[0].hypot(q[1]) <= 10.0 + 1e-9));
            }
            for v in [l.extrusion_length, l.infill_length, l.travel_length] {
                assert!(v.is_finite() && v >= 0.0, "layer {k}");
            }
            assert!(l.infill_length <= l.extrusion_length);
            total += l.extrusion_length;
        }
        // The middle layers carry perimeters and infill.
        let mid = &t[t.len() / 2];
        assert_eq!(mid.perimeters.len(), 2);
        assert!(!mid.infill.is_empty() && mid.turning_points > 0);
        assert!(total > 0.0);
        // Same answer layer by layer.
        let k = t.len() / 3;
        let one: LayerPaths =
            layer_paths(&s.layers[k].loops, &settings(pattern, 0.2, 0.0, 2)).unwrap();
        assert_eq!(one, t[k]);
    }
}

#[test]
fn bad_settings_name_the_field() {
    let sq = [lp(rect(0.0, 0.0, 100.0, 100.0))];
    let ok = InfillSettings::default();
    assert_eq!(ok.pattern, Pattern::Triangles);
    assert_eq!((ok.density, ok.line_width, ok.perimeters), (0.2, 0.4, 2));
    let cases: Vec<(InfillSettings, &str)> = vec![
        (InfillSettings { density: 0.0, ..ok }, "density"),
        (
            InfillSettings {
                density: -0.1,
                ..ok
            },
            "density",
        ),
        (InfillSettings { density: 1.5, ..ok }, "density"),
        (
            InfillSettings {
                density: f64::NAN,
                ..ok
            },
            "density",
        ),
        (
            InfillSettings {
                angle_deg: f64::NAN,
                ..ok
            },
            "angle_deg",
        ),
        (
            InfillSettings {
                angle_deg: f64::INFINITY,
                ..ok
            },
            "angle_deg",
        ),
        (
            InfillSettings {
                line_width: 0.0,
                ..ok
            },
            "line_width",
        ),
        (
            InfillSettings {
                line_width: -0.4,
                ..ok
            },
            "line_width",
        ),
        (
            InfillSettings {
                line_width: f64::NAN,
                ..ok
            },
            "line_width",
        ),
        (
            InfillSettings {
                perimeters: 1_000_000,
                ..ok
            },
            "perimeters",
        ),
        (
            InfillSettings {
                line_width: 1e-6,
                density: 1.0,
                perimeters: 0,
                ..ok
            },
            "limit",
        ),
    ];
    for (s, field) in cases {
        let e = layer_paths(&sq, &s).unwrap_err().to_string();
        assert!(e.contains(field), "{s:?}: {e}");
        assert!(e.starts_with("invalid argument"), "{e}");
    }
    let e = layer_paths(&[lp(vec![[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]])], &ok)
        .unwrap_err()
        .to_string();
    assert!(e.contains("non-finite"), "{e}");
    // Through toolpaths, a layer's error names the layer.
    let m = generate::cuboid([100.0, 100.0, 1.0], [0.0, 0.0, 0.5]);
    let s = slice(&m, &SliceSettings::uniform(0.5)).unwrap();
    let tiny = InfillSettings {
        line_width: 1e-6,
        density: 1.0,
        ..ok
    };
    let e = toolpaths(&s, &tiny).unwrap_err().to_string();
    assert!(e.contains("layer ") && e.contains("limit"), "{e}");
    let e = toolpaths(&s, &InfillSettings { density: 2.0, ..ok })
        .unwrap_err()
        .to_string();
    assert!(e.contains("density"), "{e}");
    // Density 1 is allowed; no loops give no paths.
    assert!(layer_paths(&sq, &InfillSettings { density: 1.0, ..ok }).is_ok());
    assert_eq!(layer_paths(&[], &ok).unwrap(), LayerPaths::default());
    for p in Pattern::all() {
        assert_eq!(p.name().parse::<Pattern>().unwrap(), p);
        assert_eq!(p.to_string(), p.name());
    }
    assert_eq!("Grid".parse::<Pattern>().unwrap(), Pattern::Grid);
    let e = "honeycomb".parse::<Pattern>().unwrap_err().to_string();
    assert!(e.contains("honeycomb") && e.contains("trihexagon"), "{e}");
}
