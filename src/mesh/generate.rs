//! Analytic test shapes with known area and volume, and midpoint subdivision
//! (4 faces per pass, the surface unchanged, so area and volume stay exact).
//!
//! | shape | volume | area |
//! |---|---|---|
//! | [`cuboid`] `a x b x c` | `abc` (exact) | `2(ab + bc + ca)` (exact) |
//! | [`uv_sphere`] radius `r` | `-> 4/3 pi r^3` | `-> 4 pi r^2` |
//! | [`torus`] radii `R > r` | `-> 2 pi^2 R r^2` | `-> 4 pi^2 R r` |
//!
//! Triangulated curved shapes approach their limits as O(1/n^2) in the number of
//! segments; tests check that convergence rather than a hard-coded figure.

use super::Mesh;
use std::f64::consts::PI;

/// A regular-ish tetrahedron (raw buffers), outward oriented.
pub fn tetrahedron() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    (
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
}

/// An axis-aligned box with side lengths `dims` centred on `center`; 8 vertices,
/// 12 triangles, outward oriented.
pub fn cuboid(dims: [f64; 3], center: [f64; 3]) -> Mesh {
    let mut p = Vec::with_capacity(8);
    for i in 0..8 {
        p.push([
            center[0] + if i & 1 == 0 { -0.5 } else { 0.5 } * dims[0],
            center[1] + if i & 2 == 0 { -0.5 } else { 0.5 } * dims[1],
            center[2] + if i & 4 == 0 { -0.5 } else { 0.5 } * dims[2],
        ]);
    }
    let f = vec![
        [0, 2, 3],
        [0, 3, 1], // z-
        [4, 5, 7],
        [4, 7, 6], // z+
        [0, 1, 5],
        [0, 5, 4], // y-
        [2, 6, 7],
        [2, 7, 3], // y+
        [0, 4, 6],
        [0, 6, 2], // x-
        [1, 3, 7],
        [1, 7, 5], // x+
    ];
    Mesh::new(p, f).expect("cuboid is valid")
}

/// A UV sphere of radius `r` about the origin: `rings >= 2` latitude bands,
/// `segments >= 3` longitudes, poles as single vertices; closed, outward.
pub fn uv_sphere(r: f64, rings: u32, segments: u32) -> Mesh {
    let (rings, segments) = (rings.max(2), segments.max(3));
    let mut p = vec![[0.0, 0.0, r]];
    for i in 1..rings {
        let th = PI * i as f64 / rings as f64;
        for j in 0..segments {
            let ph = 2.0 * PI * j as f64 / segments as f64;
            p.push([
                r * th.sin() * ph.cos(),
                r * th.sin() * ph.sin(),
                r * th.cos(),
            ]);
        }
    }
    p.push([0.0, 0.0, -r]);
    let south = p.len() as u32 - 1;
    let at = |i: u32, j: u32| 1 + (i - 1) * segments + j % segments;
    let mut f = Vec::new();
    for j in 0..segments {
        f.push([0, at(1, j), at(1, j + 1)]);
        f.push([south, at(rings - 1, j + 1), at(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1));
            f.push([a, c, d]);
            f.push([a, d, b]);
        }
    }
    Mesh::new(p, f).expect("sphere is valid")
}

/// A torus about the z axis: tube centre radius `big_r`, tube radius `small_r`,
/// `nu` segments around the axis and `nv` around the tube; closed, outward.
pub fn torus(big_r: f64, small_r: f64, nu: u32, nv: u32) -> Mesh {
    let (nu, nv) = (nu.max(3), nv.max(3));
    let mut p = Vec::with_capacity((nu * nv) as usize);
    for i in 0..nu {
        let u = 2.0 * PI * i as f64 / nu as f64;
        for j in 0..nv {
            let v = 2.0 * PI * j as f64 / nv as f64;
            let w = big_r + small_r * v.cos();
            p.push([w * u.cos(), w * u.sin(), small_r * v.sin()]);
        }
    }
    let at = |i: u32, j: u32| (i % nu) * nv + j % nv;
    let mut f = Vec::with_capacity(2 * (nu * nv) as usize);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
            f.push([a, b, d]);
            f.push([a, d, c]);
        }
    }
    Mesh::new(p, f).expect("torus is valid")
}

/// One pass of midpoint subdivision: each triangle becomes four, new vertices at
/// edge midpoints (shared between the two faces of an edge). Area and volume are
/// unchanged (up to rounding), topology and orientation are kept.
pub fn subdivide(m: &Mesh) -> Mesh {
    let p0 = m.positions();
    let mut p = p0.to_vec();
    let mut mids: hashbrown::HashMap<(u32, u32), u32> =
        hashbrown::HashMap::with_capacity(m.face_count() * 3 / 2);
    let mut mid = |a: u32, b: u32, p: &mut Vec<[f64; 3]>| -> u32 {
        let key = (a.min(b), a.max(b));
        *mids.entry(key).or_insert_with(|| {
            let (x, y) = (p0[a as usize], p0[b as usize]);
            p.push([
                0.5 * (x[0] + y[0]),
                0.5 * (x[1] + y[1]),
                0.5 * (x[2] + y[2]),
            ]);
            p.len() as u32 - 1
        })
    };
    let mut f = Vec::with_capacity(m.face_count() * 4);
    for t in m.faces() {
        let ab = mid(t[0], t[1], &mut p);
        let bc = mid(t[1], t[2], &mut p);
        let ca = mid(t[2], t[0], &mut p);
        f.push([t[0], ab, ca]);
        f.push([ab, t[1], bc]);
        f.push([ca, bc, t[2]]);
        f.push([ab, bc, ca]);
    }
    Mesh::new(p, f).expect("subdivision keeps the invariants")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn sphere_converges_to_analytic_volume_and_area() {
        let r = 2.0;
        let (v, a) = (4.0 / 3.0 * PI * r * r * r, 4.0 * PI * r * r);
        let coarse = uv_sphere(r, 16, 32).measures();
        let fine = uv_sphere(r, 64, 128).measures();
        assert!(rel(fine.volume, v) < 2e-3 && rel(fine.area, a) < 2e-3);
        // O(1/n^2): four times the resolution, about sixteen times less error.
        assert!(rel(fine.volume, v) * 10.0 < rel(coarse.volume, v));
        let val = uv_sphere(r, 16, 32).validation().clone();
        assert!(val.watertight && val.manifold && val.consistently_oriented);
        assert_eq!(val.euler_characteristic, 2);
    }

    #[test]
    fn torus_converges_and_has_genus_one() {
        let (br, sr) = (3.0, 1.0);
        let m = torus(br, sr, 256, 128);
        let s = m.measures();
        assert!(rel(s.volume, 2.0 * PI * PI * br * sr * sr) < 1e-3);
        assert!(rel(s.area, 4.0 * PI * PI * br * sr) < 1e-3);
        assert_eq!(m.validation().euler_characteristic, 0);
        assert!(m.validation().watertight);
    }

    #[test]
    fn subdivision_keeps_area_volume_and_topology() {
        let m = uv_sphere(1.0, 8, 12);
        let s = subdivide(&m);
        assert_eq!(s.face_count(), 4 * m.face_count());
        let (a, b) = (m.measures(), s.measures());
        assert!(rel(a.volume, b.volume) < 1e-12 && rel(a.area, b.area) < 1e-12);
        assert!(s.validation().watertight && s.validation().euler_characteristic == 2);
    }
}
