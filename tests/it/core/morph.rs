//! Morph engine: invariants (identity, translation, linear precision), ARAP's
//! rigidity and monotone energy, factorise-once re-solves, and bad input.

use crate::common::data;
use morphwatt::mesh::{generate, measure, LoadOptions, Mesh};
use morphwatt::morph::{Constraint, Handles, Method, MorphSettings, Morpher, WeightScheme};
use morphwatt::Error;

const SCHEMES: [WeightScheme; 3] = [
    WeightScheme::Uniform,
    WeightScheme::Cotangent,
    WeightScheme::Gauss,
];

fn all_settings() -> Vec<MorphSettings> {
    let mut v = Vec::new();
    for w in SCHEMES {
        for c in [Constraint::Hard, Constraint::Soft(10.0)] {
            let mut l = MorphSettings::laplacian(w);
            l.constraint = c;
            v.push(l);
            let mut a = MorphSettings::arap(5);
            a.weights = w;
            a.constraint = c;
            v.push(a);
        }
    }
    v
}

/// A 10 x 10 x 40 bar, midpoint-subdivided 4 times (a 16 x 16 grid per face).
fn bar() -> Mesh {
    let m = generate::cuboid([10.0, 10.0, 40.0], [0.0, 0.0, 20.0]);
    let mut m = generate::subdivide(&m);
    for _ in 0..3 {
        m = generate::subdivide(&m);
    }
    m
}

fn select(m: &Mesh, f: impl Fn([f64; 3]) -> bool) -> Vec<u32> {
    (0..m.vertex_count() as u32)
        .filter(|&i| f(m.positions()[i as usize]))
        .collect()
}

fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn zero_displacement_is_the_identity() {
    let m = bar();
    let p = m.positions().to_vec();
    let fixed = select(&m, |q| q[2] < 1e-9);
    let moved = select(&m, |q| q[2] > 40.0 - 1e-9);
    let targets: Vec<[f64; 3]> = moved.iter().map(|&i| p[i as usize]).collect();
    let h = Handles {
        fixed,
        moved,
        roi: None,
    };
    for s in all_settings() {
        let mut mo = Morpher::new(&m, &h, &s).unwrap();
        let out = mo.solve(&targets).unwrap();
        assert!(
            max_diff(&out.positions, &p) < 1e-12,
            "{s:?}: {}",
            max_diff(&out.positions, &p)
        );
        assert!(out.energy < 1e-20, "{s:?}: energy {}", out.energy);
        assert!(out.max_displacement < 1e-12);
    }
}

#[test]
fn translating_every_handle_translates_the_mesh() {
    let m = generate::subdivide(&generate::torus(20.0, 6.0, 24, 12));
    let p = m.positions().to_vec();
    // No fixed vertices: every handle moves by t.
    let moved = select(&m, |q| q[2] > 3.0 || q[0] < -20.0);
    let t = [3.5, -2.25, 7.0];
    let targets: Vec<[f64; 3]> = moved
        .iter()
        .map(|&i| {
            let q = p[i as usize];
            [q[0] + t[0], q[1] + t[1], q[2] + t[2]]
        })
        .collect();
    let expect: Vec<[f64; 3]> = p
        .iter()
        .map(|q| [q[0] + t[0], q[1] + t[1], q[2] + t[2]])
        .collect();
    let h = Handles {
        fixed: vec![],
        moved,
        roi: None,
    };
    for s in all_settings() {
        let mut mo = Morpher::new(&m, &h, &s).unwrap();
        let out = mo.solve(&targets).unwrap();
        let d = max_diff(&out.positions, &expect);
        assert!(d < 1e-9, "{s:?}: off by {d}");
        // A rigid motion keeps the volume.
        let v0 = measure::signed_volume(&p, m.faces());
        let v1 = measure::signed_volume(&out.positions, m.faces());
        assert!(((v1 - v0) / v0).abs() < 1e-9, "{s:?}: volume {v0} -> {v1}");
    }
}

/// A regular triangulated n x n grid in the plane z = 0 (every interior vertex
/// is the centroid of its six neighbours).
fn grid(n: u32, h: f64) -> Mesh {
    let mut pos = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            pos.push([i as f64 * h, j as f64 * h, 0.0]);
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut faces = Vec::new();
    for j in 0..n {
        for i in 0..n {
            faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::new(pos, faces).unwrap()
}

#[test]
fn uniform_laplacian_reproduces_a_linear_field() {
    let n = 20;
    let m = grid(n, 1.5);
    let p = m.positions().to_vec();
    let a = [[1.2, 0.3, -0.1], [-0.2, 0.9, 0.4], [0.5, -0.7, 1.1]];
    let t = [4.0, -1.0, 2.5];
    let f = |q: [f64; 3]| {
        let mut r = t;
        for (k, rk) in r.iter_mut().enumerate() {
            *rk += a[k][0] * q[0] + a[k][1] * q[1] + a[k][2] * q[2];
        }
        r
    };
    let edge = 1.5 * n as f64;
    let boundary = select(&m, |q| {
        q[0] < 1e-9 || q[1] < 1e-9 || q[0] > edge - 1e-9 || q[1] > edge - 1e-9
    });
    // Half the boundary fixed (where f is not the identity, so "fixed" means
    // moved to f(p) = p there: use a field that fixes x = 0 instead).
    let targets: Vec<[f64; 3]> = boundary.iter().map(|&i| f(p[i as usize])).collect();
    let h = Handles {
        fixed: vec![],
        moved: boundary,
        roi: None,
    };
    let mut mo = Morpher::new(&m, &h, &MorphSettings::laplacian(WeightScheme::Uniform)).unwrap();
    let out = mo.solve(&targets).unwrap();
    let expect: Vec<[f64; 3]> = p.iter().map(|&q| f(q)).collect();
    let d = max_diff(&out.positions, &expect);
    assert!(d < 1e-10, "linear field reproduced to {d}");
    // Cotangent weights on this grid are positive on the axis edges, the
    // floor on the diagonals: the grid is still linearly precise for them.
    let mut mo = Morpher::new(&m, &h, &MorphSettings::laplacian(WeightScheme::Cotangent)).unwrap();
    let d = max_diff(&mo.solve(&targets).unwrap().positions, &expect);
    assert!(d < 1e-9, "cotangent: {d}");
}

/// RMS over edges of |e'| / |e| - 1.
fn rms_edge_strain(m: &Mesh, q: &[[f64; 3]]) -> f64 {
    let p = m.positions();
    let mut s = 0.0;
    let mut n = 0usize;
    for f in m.faces() {
        for k in 0..3 {
            let (a, b) = (f[k] as usize, f[(k + 1) % 3] as usize);
            let l0 = dist(p[a], p[b]);
            let l1 = dist(q[a], q[b]);
            s += (l1 / l0 - 1.0).powi(2);
            n += 1;
        }
    }
    (s / n as f64).sqrt()
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The surface of the box [-a/2, a/2]² x [0, len] cut into squares of side h
/// (each split into two triangles), seams welded: uniform, well-shaped cells.
fn thin_bar(a: f64, len: f64, h: f64) -> Mesh {
    let (na, nl) = ((a / h).round() as i64, (len / h).round() as i64);
    let mut xyz: Vec<f64> = Vec::new();
    let mut tri: Vec<u32> = Vec::new();
    // A face: origin o (grid units), axes u, v (unit grid steps), counts.
    let mut face = |o: [i64; 3], u: [i64; 3], v: [i64; 3], nu: i64, nv: i64| {
        let base = (xyz.len() / 3) as u32;
        for j in 0..=nv {
            for i in 0..=nu {
                for k in 0..3 {
                    let g = o[k] + i * u[k] + j * v[k];
                    let c = g as f64 * h;
                    xyz.push(if k < 2 { c - a / 2.0 } else { c });
                }
            }
        }
        let id = |i: i64, j: i64| base + (j * (nu + 1) + i) as u32;
        for j in 0..nv {
            for i in 0..nu {
                tri.extend([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tri.extend([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    };
    // Outward orientation: u x v points out of the box.
    face([0, 0, 0], [0, 1, 0], [1, 0, 0], na, na); // bottom (-z)
    face([0, 0, nl], [1, 0, 0], [0, 1, 0], na, na); // top (+z)
    face([0, 0, 0], [1, 0, 0], [0, 0, 1], na, nl); // y = 0 (-y)
    face([0, na, 0], [0, 0, 1], [1, 0, 0], nl, na); // y = a (+y)
    face([0, 0, 0], [0, 0, 1], [0, 1, 0], nl, na); // x = 0 (-x)
    face([na, 0, 0], [0, 1, 0], [0, 0, 1], na, nl); // x = a (+x)
    Mesh::from_flat(&xyz, &tri, true).unwrap()
}

/// The ideal bend of the bar through `theta` about the y axis: the centreline
/// becomes an arc of radius R = len / theta keeping its length.
fn bend(q: [f64; 3], len: f64, theta: f64) -> [f64; 3] {
    let r = len / theta;
    let phi = q[2] / r;
    let rho = r - q[0];
    [r - rho * phi.cos(), q[1], rho * phi.sin()]
}

/// A 2 x 2 x 40 bar: its bottom cap fixed, its top cap moved to where a 90°
/// bend takes it (rigidly: a rotation of the cap about the bend's centre).
fn bent_bar() -> (Mesh, Handles, Vec<[f64; 3]>) {
    let len = 40.0;
    let m = thin_bar(2.0, len, 0.5);
    let v = m.validation();
    assert!(
        v.watertight && v.manifold && v.consistently_oriented && !v.inward,
        "bad test bar"
    );
    let p = m.positions();
    let fixed = select(&m, |q| q[2] < 1e-9);
    let moved = select(&m, |q| q[2] > len - 1e-9);
    let targets = moved
        .iter()
        .map(|&i| bend(p[i as usize], len, std::f64::consts::FRAC_PI_2))
        .collect();
    (
        m,
        Handles {
            fixed,
            moved,
            roi: None,
        },
        targets,
    )
}

#[test]
fn arap_keeps_edge_lengths_where_laplacian_does_not() {
    let (m, h, targets) = bent_bar();
    let mut lap = Morpher::new(&m, &h, &MorphSettings::laplacian(WeightScheme::Cotangent)).unwrap();
    let lap_strain = rms_edge_strain(&m, &lap.solve(&targets).unwrap().positions);
    let mut strains = Vec::new();
    for it in [1, 2, 4, 8, 16, 32] {
        let mut mo = Morpher::new(&m, &h, &MorphSettings::arap(it)).unwrap();
        let out = mo.solve(&targets).unwrap();
        assert_eq!(out.iterations, it);
        assert_eq!(out.arap_energy.len(), it as usize);
        for w in out.arap_energy.windows(2) {
            assert!(
                w[1] <= w[0] * (1.0 + 1e-12),
                "ARAP energy rose: {:?}",
                out.arap_energy
            );
        }
        strains.push(rms_edge_strain(&m, &out.positions));
    }
    eprintln!("RMS edge strain: Laplacian {lap_strain:.4}, ARAP by iterations {strains:.4?}");
    for w in strains.windows(2) {
        assert!(
            w[1] < w[0],
            "edge strain must fall with iterations: {strains:?}"
        );
    }
    let last = *strains.last().unwrap();
    assert!(
        last * 4.0 < lap_strain,
        "ARAP {last} against Laplacian {lap_strain}"
    );
}

#[test]
fn tolerance_stops_early_and_reports_the_count() {
    let (m, h, targets) = bent_bar();
    let mut s = MorphSettings::arap(200);
    s.tolerance = 1e-3;
    let mut mo = Morpher::new(&m, &h, &s).unwrap();
    let out = mo.solve(&targets).unwrap();
    assert!(
        out.iterations >= 2 && out.iterations < 200,
        "{}",
        out.iterations
    );
    let e = &out.arap_energy;
    let k = e.len() - 1;
    assert!(((e[k - 1] - e[k]) / e[k]).abs() < 1e-3);
}

#[test]
fn re_solving_matches_a_fresh_morpher() {
    let (m, h, targets) = bent_bar();
    let half: Vec<[f64; 3]> = targets
        .iter()
        .zip(&h.moved)
        .map(|(t, &i)| {
            let p = m.positions()[i as usize];
            [
                (t[0] + p[0]) / 2.0,
                (t[1] + p[1]) / 2.0,
                (t[2] + p[2]) / 2.0,
            ]
        })
        .collect();
    for s in [
        MorphSettings::arap(5),
        MorphSettings::laplacian(WeightScheme::Gauss),
    ] {
        let mut a = Morpher::new(&m, &h, &s).unwrap();
        let _ = a.solve(&targets).unwrap();
        let again = a.solve(&half).unwrap();
        let fresh = Morpher::new(&m, &h, &s).unwrap().solve(&half).unwrap();
        // Equal up to rounding. Earlier runs were bit-identical, but one clean
        // run saw 1.0e-8 on this 40-long bar (2.6e-10 of its length, Gauss
        // weights): some sum runs in a different order from run to run (not
        // traced: the parallel assembly or faer's kernels). State kept from
        // the first solve would differ by the displacement itself, O(10).
        let d = max_diff(&again.positions, &fresh.positions);
        assert!(
            d <= 1e-8 * 40.0,
            "{s:?}: re-solve differs from a fresh morpher by {d}"
        );
        assert!((again.energy - fresh.energy).abs() <= 1e-8 * fresh.energy);
    }
}

#[test]
fn stiff_soft_handles_approach_hard_ones() {
    let (m, h, targets) = bent_bar();
    let hard = Morpher::new(&m, &h, &MorphSettings::arap(5))
        .unwrap()
        .solve(&targets)
        .unwrap();
    let mut prev = f64::INFINITY;
    for w in [1.0, 10.0, 100.0, 1000.0] {
        let mut s = MorphSettings::arap(5);
        s.constraint = Constraint::Soft(w);
        let soft = Morpher::new(&m, &h, &s).unwrap().solve(&targets).unwrap();
        let d = max_diff(&soft.positions, &hard.positions);
        assert!(d < prev, "w = {w}: {d} not below {prev}");
        prev = d;
    }
    assert!(prev < 1e-3, "w = 1000 still {prev} mm from hard");
}

#[test]
fn roi_outside_stays_put() {
    let (m, mut h, targets) = bent_bar();
    // ROI: the upper half; everything below z = 20 stays, whatever "fixed" says.
    h.roi = Some(select(&m, |q| q[2] > 20.0));
    h.fixed.clear();
    let out = Morpher::new(&m, &h, &MorphSettings::arap(3))
        .unwrap()
        .solve(&targets)
        .unwrap();
    for (i, q) in m.positions().iter().enumerate() {
        if q[2] <= 20.0 {
            assert_eq!(out.positions[i], *q, "vertex {i} outside the ROI moved");
        }
    }
    for (k, &i) in h.moved.iter().enumerate() {
        assert_eq!(out.positions[i as usize], targets[k]);
    }
}

#[test]
fn open_non_manifold_and_real_meshes_work_with_cotangent_weights() {
    // A fin: three triangles on one edge (non-manifold), plus an open strip.
    let m = Mesh::new(
        vec![
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.5],
            [-1.0, 0.0, 0.5],
            [0.0, 1.0, 0.5],
            [2.0, 0.0, 0.5],
        ],
        vec![[0, 1, 2], [1, 0, 3], [0, 1, 4], [2, 1, 5], [0, 2, 5]],
    )
    .unwrap();
    let h = Handles {
        fixed: vec![0, 1],
        moved: vec![5],
        roi: None,
    };
    for s in [
        MorphSettings::arap(10),
        MorphSettings::laplacian(WeightScheme::Cotangent),
    ] {
        let out = Morpher::new(&m, &h, &s)
            .unwrap()
            .solve(&[[2.0, 0.5, 1.0]])
            .unwrap();
        assert!(out.positions.iter().flatten().all(|c| c.is_finite()));
        assert_eq!(out.positions[5], [2.0, 0.5, 1.0]);
    }
    // A real open mesh (a hand with a wrist hole).
    let path = data::mesh("hand_smpl_lowres_open.obj");
    let m = Mesh::load(&path, LoadOptions { weld: false }).unwrap();
    let ys: Vec<f64> = m.positions().iter().map(|q| q[1]).collect();
    let (lo, hi) = ys
        .iter()
        .fold((f64::MAX, f64::MIN), |a, &y| (a.0.min(y), a.1.max(y)));
    let fixed = select(&m, |q| q[1] < lo + 0.1 * (hi - lo));
    let moved = select(&m, |q| q[1] > hi - 0.1 * (hi - lo));
    let targets: Vec<[f64; 3]> = moved
        .iter()
        .map(|&i| {
            let q = m.positions()[i as usize];
            [q[0], q[1], q[2] + 0.1]
        })
        .collect();
    let h = Handles {
        fixed,
        moved,
        roi: None,
    };
    let out = Morpher::new(&m, &h, &MorphSettings::arap(10))
        .unwrap()
        .solve(&targets)
        .unwrap();
    assert!(out.positions.iter().flatten().all(|c| c.is_finite()));
    assert!(out.max_displacement >= 0.1 - 1e-12 && out.max_displacement < 0.2);
}

/// `r` is refused as an invalid setting naming `field`, its message
/// containing `needle`.
fn expect_setting(r: morphwatt::Result<Morpher>, field: &str, needle: &str) {
    match r {
        Err(e @ Error::InvalidSetting { .. }) => {
            assert_eq!(e.setting_name(), Some(field), "{e:?}");
            let msg = e.to_string();
            assert!(msg.contains(needle), "message {msg:?} lacks {needle:?}")
        }
        other => panic!("expected InvalidSetting({field}: {needle}), got {other:?}"),
    }
}

fn expect_invalid(r: morphwatt::Result<Morpher>, needle: &str) {
    match r {
        Err(Error::InvalidArgument(msg)) => {
            assert!(msg.contains(needle), "message {msg:?} lacks {needle:?}")
        }
        other => panic!("expected InvalidArgument({needle}), got {other:?}"),
    }
}

#[test]
fn bad_handles_are_clear_errors() {
    let m = bar();
    let n = m.vertex_count() as u32;
    let s = MorphSettings::arap(3);
    let h = |fixed: Vec<u32>, moved: Vec<u32>, roi: Option<Vec<u32>>| Handles { fixed, moved, roi };
    expect_invalid(
        Morpher::new(&m, &h(vec![0, n], vec![1], None), &s),
        &format!("fixed[1] = {n} is out of range"),
    );
    expect_invalid(
        Morpher::new(&m, &h(vec![0], vec![n + 5], None), &s),
        "moved[0]",
    );
    expect_invalid(
        Morpher::new(&m, &h(vec![0], vec![1], Some(vec![1, 2, n])), &s),
        "roi[2]",
    );
    expect_invalid(
        Morpher::new(&m, &h(vec![0, 7], vec![1, 7], None), &s),
        "vertex 7 is both fixed and moved",
    );
    expect_invalid(
        Morpher::new(&m, &h(vec![0], vec![3, 4, 3], None), &s),
        "vertex 3 is moved twice",
    );
    expect_invalid(
        Morpher::new(&m, &h(vec![0], vec![3], Some(vec![0, 1, 2])), &s),
        "outside the ROI",
    );
    expect_invalid(
        Morpher::new(&m, &h(vec![], vec![], None), &s),
        "no fixed or moved vertex",
    );
    // Two boxes; handles only on the first: the second is free to float.
    let a = generate::cuboid([1.0, 1.0, 1.0], [0.0, 0.0, 0.0]);
    let b = generate::cuboid([1.0, 1.0, 1.0], [5.0, 0.0, 0.0]);
    let (mut pos, mut faces) = a.into_parts();
    let (pb, fb) = b.into_parts();
    let off = pos.len() as u32;
    pos.extend(pb);
    faces.extend(fb.iter().map(|f| [f[0] + off, f[1] + off, f[2] + off]));
    let two = Mesh::new(pos, faces).unwrap();
    expect_invalid(
        Morpher::new(&two, &h(vec![0], vec![1], None), &s),
        &format!("vertex {off}"),
    );
    // ... unless the second box is left out of the ROI.
    let roi: Vec<u32> = (0..off).collect();
    assert!(Morpher::new(&two, &h(vec![0], vec![1], Some(roi)), &s).is_ok());
}

#[test]
fn bad_settings_and_targets_are_clear_errors() {
    let (m, h, targets) = bent_bar();
    for w in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let mut s = MorphSettings::arap(3);
        s.constraint = Constraint::Soft(w);
        expect_setting(Morpher::new(&m, &h, &s), "constraint", "soft handle weight");
    }
    expect_setting(
        Morpher::new(&m, &h, &MorphSettings::arap(0)),
        "iterations",
        "at least 1 iteration",
    );
    let mut s = MorphSettings::arap(3);
    s.tolerance = f64::NAN;
    expect_setting(Morpher::new(&m, &h, &s), "tolerance", "tolerance");
    let mut mo = Morpher::new(&m, &h, &MorphSettings::arap(3)).unwrap();
    match mo.solve(&targets[1..]) {
        Err(Error::InvalidArgument(msg)) => assert!(msg.contains("targets given for"), "{msg}"),
        other => panic!("{other:?}"),
    }
    let mut bad = targets.clone();
    bad[3][1] = f64::NAN;
    match mo.solve(&bad) {
        Err(Error::NonFinite { vertex, .. }) => assert_eq!(vertex, h.moved[3] as usize),
        other => panic!("{other:?}"),
    }
    // The morpher still works after the refused calls.
    assert!(mo.solve(&targets).is_ok());
    let mut out = vec![[0.0; 3]; 3];
    assert!(matches!(
        mo.solve_into(&targets, &mut out),
        Err(Error::InvalidArgument(_))
    ));
    assert_eq!(out, vec![[0.0; 3]; 3], "nothing written on error");
}

#[test]
fn extreme_coordinates_give_finite_output_or_an_error() {
    for scale in [1e-150, 1e150, 1e300] {
        let (m, h, targets) = bent_bar();
        let pos: Vec<[f64; 3]> = m.positions().iter().map(|q| q.map(|c| c * scale)).collect();
        let m = Mesh::new(pos, m.faces().to_vec()).unwrap();
        let targets: Vec<[f64; 3]> = targets.iter().map(|q| q.map(|c| c * scale)).collect();
        for s in [
            MorphSettings::arap(3),
            MorphSettings::laplacian(WeightScheme::Cotangent),
        ] {
            match Morpher::new(&m, &h, &s).and_then(|mut mo| mo.solve(&targets)) {
                Ok(out) => assert!(
                    out.positions.iter().flatten().all(|c| c.is_finite()),
                    "scale {scale}: non-finite output"
                ),
                Err(e) => eprintln!("scale {scale}: {e}"),
            }
        }
    }
}

#[test]
fn methods_and_schemes_parse_back() {
    for m in [Method::Laplacian, Method::Arap] {
        assert_eq!(Method::parse(m.name()), Some(m));
    }
    for w in SCHEMES {
        assert_eq!(WeightScheme::parse(w.name()), Some(w));
    }
    assert_eq!(Method::parse("lsq"), None);
}
