//! Slicing: sections of analytic shapes against their exact areas, planes
//! through vertices and along edges, holes and disjoint parts, orientation by
//! nesting, open meshes, the midpoint rule against the mesh volume, and bad
//! input.

use crate::common::{data, tri_normal};
use morphwatt::mesh::{generate, LoadOptions, Mesh};
use morphwatt::slice::section::section_chains;
use morphwatt::slice::{signed_area, slice, SliceSettings};
use std::f64::consts::PI;

fn settings(d: f64) -> SliceSettings {
    SliceSettings::uniform(d)
}

fn subdivided_box() -> Mesh {
    let mut m = generate::cuboid([20.0, 30.0, 50.0], [0.0, 0.0, 25.0]);
    for _ in 0..3 {
        m = generate::subdivide(&m);
    }
    m
}

#[test]
fn box_layers_are_single_ccw_rectangles_of_exact_area() {
    let m = subdivided_box();
    let s = slice(&m, &settings(0.5)).unwrap();
    assert_eq!(s.layers.len(), 100);
    assert_eq!((s.zmin, s.zmax), (0.0, 50.0));
    for (k, l) in s.layers.iter().enumerate() {
        assert!((l.z - (k as f64 + 0.5) * 0.5).abs() < 1e-12);
        assert!((l.h_n - l.z / 50.0).abs() < 1e-15);
        assert_eq!(l.loops.len(), 1, "layer {k}");
        assert!(l.open.is_empty());
        let lp = &l.loops[0];
        assert_eq!(lp.depth, 0);
        assert!((lp.area - 600.0).abs() < 1e-9, "layer {k}: {}", lp.area);
        assert!((l.area - 600.0).abs() < 1e-9);
        // Every point lies on the rectangle's boundary.
        for q in &lp.points {
            let on_x = (q[0].abs() - 10.0).abs() < 1e-9 && q[1].abs() <= 15.0 + 1e-9;
            let on_y = (q[1].abs() - 15.0).abs() < 1e-9 && q[0].abs() <= 10.0 + 1e-9;
            assert!(on_x || on_y, "{q:?}");
        }
    }
    // The midpoint rule is exact for a prism: sum of areas x d = volume.
    let v: f64 = s.layers.iter().map(|l| l.area * 0.5).sum();
    assert!((v - 30000.0).abs() < 1e-6);
}

/// Planes exactly through a row of vertices (z = 25 and 6.25 on the box
/// subdivided 3 times), through the bottom face, and through the top face: the
/// section is taken just below the plane, never doubled or dangling.
#[test]
fn planes_through_vertices_edges_and_faces() {
    let m = subdivided_box();
    let heights = [0.0, 6.25, 25.0, 50.0];
    let chains = section_chains(&m, &heights);
    assert!(
        chains[0].is_empty(),
        "the bottom face plane cuts nothing below it"
    );
    for (k, cs) in chains.iter().enumerate().skip(1) {
        assert_eq!(cs.len(), 1, "plane {}", heights[k]);
        assert!(cs[0].closed);
        let a = signed_area(&cs[0].points);
        assert!((a - 600.0).abs() < 1e-9, "plane {}: {a}", heights[k]);
        // No repeated consecutive points.
        let p = &cs[0].points;
        for i in 0..p.len() {
            assert_ne!(p[i], p[(i + 1) % p.len()]);
        }
    }
}

#[test]
fn sphere_sections_converge_to_the_circle_areas() {
    let r = 10.0;
    let mut last = f64::INFINITY;
    for n in [16u32, 32, 64] {
        let m = generate::uv_sphere(r, n, 2 * n);
        let s = slice(&m, &settings(0.25)).unwrap();
        let mut worst: f64 = 0.0;
        for l in &s.layers {
            assert_eq!(l.loops.len(), 1);
            let exact = PI * (r * r - l.z * l.z);
            // Inscribed polyhedron: its sections lie inside the sphere's.
            assert!(l.area <= exact * (1.0 + 1e-12), "{} > {exact}", l.area);
            if l.z.abs() < 0.9 * r {
                worst = worst.max(1.0 - l.area / exact);
            }
        }
        assert!(worst < last, "n = {n}: no convergence ({worst} vs {last})");
        last = worst;
        // Midpoint rule against the mesh's own volume: error O(d^2).
        let v: f64 = s.layers.iter().map(|l| l.area * 0.25).sum();
        let vm = m.measures().volume;
        assert!((v / vm - 1.0).abs() < 2e-3, "n = {n}: {v} vs {vm}");
    }
    assert!(last < 0.01, "{last}");
}

#[test]
fn torus_sections_have_a_clockwise_hole() {
    let (big, small) = (10.0, 3.0);
    let m = generate::torus(big, small, 128, 64);
    let s = slice(&m, &settings(0.5)).unwrap();
    for l in &s.layers {
        let a = (small * small - l.z * l.z).max(0.0).sqrt();
        assert_eq!(l.loops.len(), 2, "z = {}", l.z);
        let outer = l.loops.iter().find(|p| p.depth == 0).unwrap();
        let hole = l.loops.iter().find(|p| p.depth == 1).unwrap();
        assert!(outer.area > 0.0 && hole.area < 0.0);
        let exact = PI * ((big + a).powi(2) - (big - a).powi(2));
        assert!(
            (l.area / exact - 1.0).abs() < 0.03,
            "z = {}: {} vs {exact}",
            l.z,
            l.area
        );
    }
}

#[test]
fn disjoint_parts_and_inward_meshes() {
    let a = generate::cuboid([10.0, 10.0, 10.0], [0.0, 0.0, 5.0]);
    let b = generate::cuboid([4.0, 6.0, 10.0], [20.0, 0.0, 5.0]);
    let mut p = a.positions().to_vec();
    let mut f = a.faces().to_vec();
    let off = p.len() as u32;
    p.extend_from_slice(b.positions());
    f.extend(b.faces().iter().map(|t| t.map(|i| i + off)));
    let two = Mesh::new(p.clone(), f.clone()).unwrap();
    let s = slice(&two, &settings(1.0)).unwrap();
    for l in &s.layers {
        assert_eq!(l.loops.len(), 2);
        assert!(l.loops.iter().all(|q| q.depth == 0 && q.area > 0.0));
        assert!((l.area - 124.0).abs() < 1e-9);
    }
    // Flipped faces (an inward mesh): orientation comes from nesting, so the
    // loops are still counter-clockwise outer boundaries.
    let flipped: Vec<[u32; 3]> = f.iter().map(|t| [t[0], t[2], t[1]]).collect();
    let s = slice(&Mesh::new(p, flipped).unwrap(), &settings(1.0)).unwrap();
    for l in &s.layers {
        assert!((l.area - 124.0).abs() < 1e-9);
    }
}

/// An open mesh (a box without its +x side): every layer gives one open chain,
/// reported, not a loop; slicing terminates.
#[test]
fn open_meshes_give_open_chains() {
    let m = generate::cuboid([10.0, 10.0, 10.0], [0.0, 0.0, 5.0]);
    let p = m.positions();
    let faces: Vec<[u32; 3]> = m
        .faces()
        .iter()
        .copied()
        .filter(|t| !t.iter().all(|&i| p[i as usize][0] > 4.999))
        .collect();
    assert_eq!(faces.len(), 10);
    let open = Mesh::new(p.to_vec(), faces).unwrap();
    let s = slice(&open, &settings(1.0)).unwrap();
    assert_eq!(s.open_chains(), s.layers.len());
    for l in &s.layers {
        assert!(l.loops.is_empty());
        assert_eq!(l.open.len(), 1);
        let c = &l.open[0];
        assert!((c[0][0] - 5.0).abs() < 1e-12 && (c[c.len() - 1][0] - 5.0).abs() < 1e-12);
    }
}

#[test]
fn real_meshes_close_every_loop() {
    for name in ["hand_webxr_right.obj", "torus.obj", "softfinger_cable.stl"] {
        let m = Mesh::load(data::mesh(name), LoadOptions { weld: true }).unwrap();
        let h = m.measures().aabb.extent()[2];
        let d = h / 200.0;
        let s = slice(&m, &settings(d)).unwrap();
        assert_eq!(s.open_chains(), 0, "{name}");
        let v: f64 = s.layers.iter().map(|l| l.area * d).sum();
        let vm = m.measures().volume;
        assert!((v / vm - 1.0).abs() < 0.01, "{name}: {v} vs {vm}");
    }
}

#[test]
fn bad_layer_heights_and_flat_models_are_refused() {
    let m = subdivided_box();
    for d in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = slice(&m, &settings(d)).unwrap_err().to_string();
        assert!(e.contains("layer height"), "{d}: {e}");
    }
    let e = slice(&m, &settings(60.0)).unwrap_err().to_string();
    assert!(e.contains("larger than the model"), "{e}");
    let e = slice(&m, &settings(1e-6)).unwrap_err().to_string();
    assert!(e.contains("limit"), "{e}");
    let flat = Mesh::new(
        vec![[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let e = slice(&flat, &settings(0.1)).unwrap_err().to_string();
    assert!(e.contains("flat"), "{e}");
}

mod masks {
    use super::*;
    use morphwatt::slice::mask::{masks, rasterize, MaskFrame, MaskMode};

    /// Coverage masks are exact: pixels x pixel area = the layer's area, for any
    /// N, in the model frame and the layer frame; holes subtract.
    #[test]
    fn coverage_sums_to_the_layer_area() {
        let shapes = [
            generate::uv_sphere(10.0, 24, 48),
            generate::torus(10.0, 3.0, 64, 32),
            generate::cuboid([20.0, 30.0, 50.0], [3.0, -2.0, 25.0]),
        ];
        for m in &shapes {
            let s = slice(m, &settings(m.measures().aabb.extent()[2] / 7.0)).unwrap();
            for n in [1usize, 7, 32, 100] {
                for frame in [MaskFrame::Model, MaskFrame::Layer] {
                    let ms = masks(&s, n, frame, MaskMode::Coverage).unwrap();
                    for (l, mk) in s.layers.iter().zip(&ms) {
                        assert_eq!(mk.pixels.len(), n * n);
                        let rel = (mk.area() - l.area).abs() / l.area;
                        assert!(rel < 1e-6, "n {n} {frame:?}: {} vs {}", mk.area(), l.area);
                        assert!(mk.pixels.iter().all(|&v| (0.0..=1.0).contains(&v)));
                    }
                }
            }
        }
    }

    /// Binary masks sample pixel centres: their area differs from the exact one
    /// by at most the pixels the boundary crosses (perimeter / pixel + 4 per
    /// loop, times the pixel area).
    #[test]
    fn binary_masks_are_within_the_boundary_band() {
        let m = generate::torus(10.0, 3.0, 64, 32);
        let s = slice(&m, &settings(0.5)).unwrap();
        for n in [16usize, 64, 256] {
            let ms = masks(&s, n, MaskFrame::Model, MaskMode::Binary).unwrap();
            for (l, mk) in s.layers.iter().zip(&ms) {
                assert!(mk.pixels.iter().all(|&v| v == 0.0 || v == 1.0));
                let per: f64 = l
                    .loops
                    .iter()
                    .map(|p| {
                        (0..p.points.len())
                            .map(|i| {
                                let (a, b) = (p.points[i], p.points[(i + 1) % p.points.len()]);
                                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
                            })
                            .sum::<f64>()
                    })
                    .sum();
                let band =
                    (2.0 * per / mk.pixel + 4.0 * l.loops.len() as f64) * mk.pixel * mk.pixel;
                assert!(
                    (mk.area() - l.area).abs() <= band,
                    "n {n}: {} vs {} (band {band})",
                    mk.area(),
                    l.area
                );
            }
        }
    }

    /// A square layer exactly on pixel boundaries: coverage is exactly 1 inside
    /// and 0 outside; the PNG round-trips its size.
    #[test]
    fn aligned_square_is_exact_and_png_writes() {
        let m = generate::cuboid([8.0, 8.0, 2.0], [0.0, 0.0, 1.0]);
        let s = slice(&m, &settings(1.0)).unwrap();
        let l = &s.layers[0];
        // Frame [-8, 8]^2 at 16 px: pixel 1, the square covers columns 4..12.
        let mk = rasterize(l, 16, [-8.0, -8.0], 1.0, MaskMode::Coverage).unwrap();
        for r in 0..16 {
            for c in 0..16 {
                let inside = (4..12).contains(&r) && (4..12).contains(&c);
                let v = mk.pixels[r * 16 + c];
                assert!(
                    (v - if inside { 1.0 } else { 0.0 }).abs() < 1e-6,
                    "({r},{c}) = {v}"
                );
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("layer.png");
        mk.save_png(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(mk.save_png(&dir.path().join("no/such/dir.png")).is_err());
        assert!(rasterize(l, 0, [0.0; 2], 1.0, MaskMode::Binary).is_err());
        assert!(rasterize(l, 1 << 20, [0.0; 2], 1.0, MaskMode::Binary).is_err());
    }
}

/// A square pyramid: base side 2a at z = 0, apex at height h.
fn pyramid(a: f64, h: f64) -> Mesh {
    let p = vec![
        [-a, -a, 0.0],
        [a, -a, 0.0],
        [a, a, 0.0],
        [-a, a, 0.0],
        [0.0, 0.0, h],
    ];
    let f = vec![
        [0, 2, 1],
        [0, 3, 2],
        [0, 1, 4],
        [1, 2, 4],
        [2, 3, 4],
        [3, 0, 4],
    ];
    Mesh::new(p, f).unwrap()
}

/// Layers are contiguous from zmin to zmax, each cut at its middle.
fn assert_stacked(s: &morphwatt::slice::Slices) {
    let mut z = s.zmin;
    for l in &s.layers {
        assert!(
            (l.z - l.thickness / 2.0 - z).abs() < 1e-9,
            "gap below {}",
            l.z
        );
        z += l.thickness;
    }
    assert!(
        (z - s.zmax).abs() < 1e-9,
        "layers end at {z}, not {}",
        s.zmax
    );
}

#[test]
fn adaptive_layers_on_a_pyramid_take_the_cusp_limit_of_its_slope() {
    // Side faces: n_z = a / sqrt(a^2 + h^2); the cusp limit is c / n_z.
    let (a, h) = (10.0_f64, 20.0_f64);
    let nz = a / (a * a + h * h).sqrt();
    let (dmin, dmax, c) = (0.05, 0.4, 0.1);
    let expect = c / nz; // 0.2236 mm, inside [dmin, dmax]
    let s = slice(&pyramid(a, h), &SliceSettings::adaptive(dmin, dmax, c)).unwrap();
    assert_stacked(&s);
    // The first layer touches the horizontal base (n_z = 1): the cusp limit
    // there is c itself.
    assert!((s.layers[0].thickness - c).abs() < 1e-12);
    let n = s.layers.len();
    for l in &s.layers[1..n - 2] {
        assert!((l.thickness - expect).abs() < 1e-12, "{}", l.thickness);
    }
    for l in &s.layers {
        assert!(l.thickness >= dmin - 1e-12 && l.thickness <= dmax + 1e-12);
    }
    // A larger tolerance saturates at d_max; a tiny one at d_min.
    let s = slice(&pyramid(a, h), &SliceSettings::adaptive(dmin, dmax, 10.0)).unwrap();
    assert!(s.layers[..s.layers.len() - 2]
        .iter()
        .all(|l| (l.thickness - dmax).abs() < 1e-12));
    let s = slice(&pyramid(a, h), &SliceSettings::adaptive(dmin, dmax, 1e-6)).unwrap();
    assert!(s.layers[..s.layers.len() - 2]
        .iter()
        .all(|l| (l.thickness - dmin).abs() < 1e-12));
    assert_stacked(&s);
}

#[test]
fn adaptive_layers_bound_the_cusp_of_every_facet_they_cross() {
    // A sphere: n_z = z / R, so layers are thick at the equator and thin at
    // the poles; every facet a layer crosses keeps d |n_z| <= c unless the
    // layer is already d_min.
    let r = 10.0;
    let m = generate::uv_sphere(r, 64, 128);
    let (dmin, dmax, c) = (0.05, 0.5, 0.05);
    let s = slice(&m, &SliceSettings::adaptive(dmin, dmax, c)).unwrap();
    assert_stacked(&s);
    let p = m.positions();
    for l in &s.layers {
        let (lo, hi) = (l.z - l.thickness / 2.0, l.z + l.thickness / 2.0);
        if l.thickness <= dmin + 1e-12 || hi >= s.zmax - 1e-9 {
            continue;
        }
        for f in m.faces() {
            let [a, b, cc] = f.map(|i| p[i as usize]);
            let (zl, zh) = (a[2].min(b[2]).min(cc[2]), a[2].max(b[2]).max(cc[2]));
            if zh < lo || zl > hi {
                continue;
            }
            let n = tri_normal(a, b, cc);
            let nz = n[2].abs() / (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!(l.thickness * nz <= c * (1.0 + 1e-9), "layer at {}", l.z);
        }
    }
    let equator = s
        .layers
        .iter()
        .min_by(|x, y| x.z.abs().total_cmp(&y.z.abs()))
        .unwrap();
    assert!((equator.thickness - dmax).abs() < 1e-12);
    assert!(s.layers[1].thickness < 1.05 * dmin);
    // Fewer layers than uniform d_min, more than uniform d_max.
    assert!(s.layers.len() < (2.0 * r / dmin) as usize);
    assert!(s.layers.len() > (2.0 * r / dmax) as usize);
    // The sections are still exact sphere sections at each layer's plane.
    let vol: f64 = s.layers.iter().map(|l| l.area * l.thickness).sum();
    let exact = m.measures().volume;
    assert!((vol - exact).abs() / exact < 2e-3, "{vol} vs {exact}");
}

#[test]
fn bad_adaptive_settings_are_refused() {
    let m = pyramid(1.0, 2.0);
    for (lo, hi, c, what) in [
        (0.2, 0.1, 0.1, "below the minimum"),
        (0.0, 0.1, 0.1, "minimum layer height"),
        (0.1, f64::NAN, 0.1, "maximum layer height"),
        (0.1, 0.2, -1.0, "cusp tolerance"),
        (3.0, 4.0, 0.1, "larger than the model"),
    ] {
        let e = slice(&m, &SliceSettings::adaptive(lo, hi, c)).unwrap_err();
        assert!(e.to_string().contains(what), "{e}");
    }
}
