//! Support columns (paper Fig 8b): shapes whose overhangs, column ends and
//! lengths are known from their construction (a T extrusion, floating and
//! touching boxes, slopes either side of the threshold, a sphere against the
//! normals rule), length statistics by hand, orientation handling, columns per
//! layer, bad settings and a 1.3M-face mesh (the CLI is in cli::support).

use morphwatt::mesh::{generate, Mesh};
use morphwatt::slice::support::{per_layer, supports, LengthStats, SupportSettings, Supports};
use morphwatt::slice::{slice, SliceSettings};
use morphwatt::Error;

fn angle(threshold_deg: f64) -> SupportSettings {
    SupportSettings {
        threshold_deg,
        bed_z: None,
    }
}

pub(crate) fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + b.abs())
}

/// A closed prism: the polygon `profile` in the (x, z) plane, counter-clockwise
/// (positive area in x, z), triangulated by `cap` (counter-clockwise
/// triangles), extruded along y from 0 to `len`.
fn prism(profile: &[[f64; 2]], cap: &[[u32; 3]], len: f64) -> Mesh {
    let n = profile.len() as u32;
    let mut p: Vec<[f64; 3]> = profile.iter().map(|q| [q[0], 0.0, q[1]]).collect();
    p.extend(profile.iter().map(|q| [q[0], len, q[1]]));
    // A counter-clockwise (x, z) triangle has normal -y: the y = 0 cap as is,
    // the y = len cap reversed.
    let mut f: Vec<[u32; 3]> = cap.to_vec();
    f.extend(cap.iter().map(|t| [t[0] + n, t[2] + n, t[1] + n]));
    for i in 0..n {
        let j = (i + 1) % n;
        f.push([i, j + n, j]);
        f.push([i, i + n, j + n]);
    }
    Mesh::new(p, f).unwrap()
}

fn transformed(m: &Mesh, g: impl Fn([f64; 3]) -> [f64; 3]) -> Mesh {
    Mesh::new(
        m.positions().iter().map(|&q| g(q)).collect(),
        m.faces().to_vec(),
    )
    .unwrap()
}

fn union(parts: &[&Mesh]) -> Mesh {
    let (mut p, mut f) = (Vec::new(), Vec::new());
    for m in parts {
        let o = p.len() as u32;
        p.extend_from_slice(m.positions());
        f.extend(m.faces().iter().map(|t| t.map(|i| i + o)));
    }
    Mesh::new(p, f).unwrap()
}

fn flipped(m: &Mesh) -> Mesh {
    Mesh::new(
        m.positions().to_vec(),
        m.faces().iter().map(|t| [t[0], t[2], t[1]]).collect(),
    )
    .unwrap()
}

fn subdivided(mut m: Mesh, times: usize) -> Mesh {
    for _ in 0..times {
        m = generate::subdivide(&m);
    }
    m
}

/// Unit normal of face `t`, computed here from the corners.
fn normal(m: &Mesh, t: [u32; 3]) -> [f64; 3] {
    let [a, b, c] = t.map(|i| m.positions()[i as usize]);
    let (u, v) = (
        [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
        [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
    );
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    [n[0] / l, n[1] / l, n[2] / l]
}

fn check_counts(s: &Supports) {
    assert_eq!(s.count, s.columns.len());
    assert_eq!(s.bottom, s.columns.iter().filter(|c| c.on_bed).count());
    assert_eq!(s.bottom + s.non_bottom, s.count);
}

/// Lower box [0, 10]^2 x [0, 5], upper box [5, 15] x [0, 10] x [8, 10]:
/// the upper floats 3 above the lower and overhangs it by half.
pub(crate) fn two_boxes(times: usize) -> Mesh {
    let lower = subdivided(generate::cuboid([10.0, 10.0, 5.0], [5.0, 5.0, 2.5]), times);
    let upper = subdivided(generate::cuboid([10.0, 10.0, 2.0], [10.0, 5.0, 9.0]), times);
    union(&[&lower, &upper])
}

#[test]
fn t_shape_arm_undersides_are_the_only_overhangs() {
    let (a, b, h1, h2, len) = (2.0, 6.0, 10.0, 14.0, 8.0);
    let profile = [
        [-a, 0.0],
        [a, 0.0],
        [a, h1],
        [b, h1],
        [b, h2],
        [-b, h2],
        [-b, h1],
        [-a, h1],
    ];
    let cap = [
        [0, 1, 2],
        [0, 2, 7],
        [5, 6, 7],
        [5, 7, 2],
        [5, 2, 3],
        [5, 3, 4],
    ];
    let times = 2;
    let m = subdivided(prism(&profile, &cap, len), times);
    let v = m.validation();
    assert!(v.watertight && v.consistently_oriented && !v.inward);
    // Closed-form volume of the T: stem 2a h1 plus bar 2b (h2 - h1), times len.
    let vol = (2.0 * a * h1 + 2.0 * b * (h2 - h1)) * len;
    assert!(close(m.measures().volume, vol));
    let s = supports(&m, &SupportSettings::default()).unwrap();
    check_counts(&s);
    // Two arm undersides, one quad (two triangles) each, 4^times after subdivision.
    assert_eq!(s.count, 2 * 2 * 4usize.pow(times as u32));
    assert_eq!(s.bottom, s.count);
    for c in &s.columns {
        assert!(close(c.top[2], h1), "{c:?}");
        assert!(c.top[0].abs() > a && c.top[0].abs() < b, "{c:?}");
        assert_eq!(c.bottom_z, 0.0);
        assert!(close(c.length(), h1));
    }
    assert!(close(s.length.sum, h1 * s.count as f64));
    assert!(close(s.length.median, h1) && close(s.length.min, h1));
}

#[test]
fn floating_box_lands_on_the_lower_box_where_it_overhangs_it() {
    let times = 2;
    let m = two_boxes(times);
    let s = supports(&m, &SupportSettings::default()).unwrap();
    check_counts(&s);
    // The upper box's bottom: 2 triangles, 4^times each after subdivision; the
    // plane x = 10 is a cell boundary of its grid, so half lie on either side.
    let bottom_faces = 2 * 4usize.pow(times as u32);
    assert_eq!(s.count, bottom_faces);
    assert_eq!(s.non_bottom, bottom_faces / 2);
    assert_eq!(s.bottom, bottom_faces / 2);
    for c in &s.columns {
        assert!(close(c.top[2], 8.0));
        if c.top[0] < 10.0 {
            assert!(!c.on_bed, "{c:?}");
            assert!(close(c.bottom_z, 5.0) && close(c.length(), 3.0), "{c:?}");
        } else {
            assert!(c.on_bed, "{c:?}");
            assert_eq!(c.bottom_z, 0.0);
            assert!(close(c.length(), 8.0), "{c:?}");
        }
    }
}

#[test]
fn a_column_through_a_shared_edge_does_not_leak() {
    // The upper box's two bottom centroids lie exactly above the diagonal of
    // the lower box's top (the lower box is turned 90 degrees, so its top
    // diagonal runs along y = -x, through both centroids).
    let lower = transformed(&generate::cuboid([4.0, 4.0, 2.0], [0.0, 0.0, 1.0]), |q| {
        [-q[1], q[0], q[2]]
    });
    let upper = generate::cuboid([2.0, 2.0, 1.0], [0.0, 0.0, 5.0]);
    let m = union(&[&lower, &upper]);
    assert!(!m.validation().inward && m.validation().consistently_oriented);
    let s = supports(&m, &SupportSettings::default()).unwrap();
    assert_eq!(s.count, 2);
    for c in &s.columns {
        assert!(close(c.top[0], -c.top[1]), "centroid on y = -x: {c:?}");
        assert!(!c.on_bed, "the column slipped through the seam: {c:?}");
        assert!(close(c.bottom_z, 2.0) && close(c.length(), 2.5));
    }
}

#[test]
fn a_box_resting_on_another_needs_columns_only_beyond_it() {
    let times = 2;
    let lower = subdivided(generate::cuboid([10.0, 10.0, 5.0], [5.0, 5.0, 2.5]), times);
    // Upper box bottom exactly on the lower's top (z = 5), overhanging by half.
    let upper = subdivided(generate::cuboid([10.0, 10.0, 2.0], [10.0, 5.0, 6.0]), times);
    let m = union(&[&lower, &upper]);
    let s = supports(&m, &SupportSettings::default()).unwrap();
    check_counts(&s);
    assert_eq!(s.count, 4usize.pow(times as u32));
    assert_eq!(s.bottom, s.count);
    for c in &s.columns {
        assert!(c.top[0] > 10.0 && close(c.length(), 5.0), "{c:?}");
    }
}

/// A trapezoid prism resting on the bed: the left side slopes 30 degrees from
/// vertical, the right side 60 degrees, both leaning outward.
fn slopes() -> (Mesh, f64) {
    let (w, h) = (10.0, 5.0);
    let profile = [
        [0.0, 0.0],
        [w, 0.0],
        [w + h * 60f64.to_radians().tan(), h],
        [-h * 30f64.to_radians().tan(), h],
    ];
    (prism(&profile, &[[0, 1, 2], [0, 2, 3]], 6.0), w)
}

#[test]
fn threshold_separates_30_and_60_degree_slopes() {
    let times = 1;
    let (m, w) = slopes();
    let m = subdivided(m, times);
    let per_side = 2 * 4usize.pow(times as u32);
    let run = |alpha: f64| supports(&m, &angle(alpha)).unwrap();
    // 45: only the 60-degree side (right, x > w).
    let s = run(45.0);
    assert_eq!(s.count, per_side);
    assert!(s.columns.iter().all(|c| c.top[0] > w && c.on_bed));
    for c in &s.columns {
        let n = normal(&m, m.faces()[c.face as usize]);
        assert!(close(-n[2], 60f64.to_radians().sin()), "{n:?}");
        assert!(close(c.length(), c.top[2]));
    }
    // Just either side of 60 and of 30.
    assert_eq!(run(59.0).count, per_side);
    assert_eq!(run(61.0).count, 0);
    assert_eq!(run(31.0).count, per_side);
    let s = run(29.0);
    assert_eq!(s.count, 2 * per_side);
    assert_eq!(
        s.columns.iter().filter(|c| c.top[0] < 0.0).count(),
        per_side
    );
    assert_eq!(s.bottom, s.count);
    // The slope triangles have equal areas and their centroid heights are
    // symmetric about h / 2 = 2.5 (each slope quad is symmetric under a half
    // turn about its centre): mean and median 2.5.
    assert!(close(s.length.sum, 2.0 * per_side as f64 * 2.5));
    assert!(close(s.length.median, 2.5));
}

#[test]
fn sphere_overhangs_follow_the_normals_rule() {
    let m = generate::uv_sphere(10.0, 24, 48);
    for alpha in [30.0f64, 45.0, 60.0] {
        let s = supports(&m, &angle(alpha)).unwrap();
        let expect: Vec<u32> = (0..m.face_count() as u32)
            .filter(|&i| -normal(&m, m.faces()[i as usize])[2] > alpha.to_radians().sin())
            .collect();
        assert!(!expect.is_empty());
        let got: Vec<u32> = s.columns.iter().map(|c| c.face).collect();
        assert_eq!(got, expect, "alpha {alpha}");
        assert_eq!(s.bottom, s.count);
        for c in &s.columns {
            assert_eq!(c.bottom_z, -10.0);
            assert!(close(c.length(), c.top[2] + 10.0));
        }
    }
}

#[test]
fn a_box_on_the_bed_has_no_supports_unless_the_bed_is_lower() {
    let m = subdivided(generate::cuboid([3.0, 4.0, 5.0], [0.0, 0.0, 2.5]), 1);
    let s = supports(&m, &SupportSettings::default()).unwrap();
    assert_eq!((s.count, s.bottom, s.non_bottom), (0, 0, 0));
    assert_eq!(s.length, LengthStats::default());
    assert_eq!(
        (
            s.length.min,
            s.length.max,
            s.length.mean,
            s.length.median,
            s.length.sum
        ),
        (0.0, 0.0, 0.0, 0.0, 0.0)
    );
    // The same box 5 above the bed: its 8 bottom triangles hang 5 high.
    let s = supports(
        &m,
        &SupportSettings {
            threshold_deg: 45.0,
            bed_z: Some(-5.0),
        },
    )
    .unwrap();
    assert_eq!((s.count, s.bottom), (8, 8));
    assert!(s
        .columns
        .iter()
        .all(|c| c.bottom_z == -5.0 && close(c.length(), 5.0)));
}

#[test]
fn length_statistics_by_hand() {
    let bed = SupportSettings {
        threshold_deg: 45.0,
        bed_z: Some(0.0),
    };
    // Two unit boxes floating 1 and 3 above the bed: two bottom triangles each.
    let a = generate::cuboid([1.0, 1.0, 1.0], [0.0, 0.0, 1.5]);
    let b = generate::cuboid([1.0, 1.0, 1.0], [5.0, 0.0, 3.5]);
    let s = supports(&union(&[&a, &b]), &bed).unwrap();
    // Lengths 1, 1, 3, 3: median (1 + 3) / 2, mean 8 / 4.
    assert_eq!((s.count, s.bottom), (4, 4));
    let l = s.length;
    assert!(close(l.min, 1.0) && close(l.max, 3.0) && close(l.sum, 8.0));
    assert!(close(l.mean, 2.0) && close(l.median, 2.0));
    // Plus a tetrahedron whose one downward face is 2.5 above the bed:
    // lengths 1, 1, 2.5, 3, 3: median 2.5, mean 10.5 / 5 = 2.1.
    let (p, f) = generate::tetrahedron();
    let t = transformed(&Mesh::new(p, f).unwrap(), |q| {
        [q[0] + 10.0, q[1], q[2] + 2.5]
    });
    let s = supports(&union(&[&a, &b, &t]), &bed).unwrap();
    assert_eq!(s.count, 5);
    let l = s.length;
    assert!(close(l.min, 1.0) && close(l.max, 3.0) && close(l.sum, 10.5));
    assert!(close(l.mean, 2.1) && close(l.median, 2.5));
    // The public helper on its own.
    let h = LengthStats::of(&[4.0, 1.0, 2.0, 10.0]);
    assert_eq!(
        (h.min, h.max, h.sum, h.mean, h.median),
        (1.0, 10.0, 17.0, 4.25, 3.0)
    );
    assert_eq!(LengthStats::of(&[]), LengthStats::default());
}

#[test]
fn an_inward_mesh_gives_the_same_supports_and_an_inconsistent_one_is_refused() {
    let m = two_boxes(1);
    let out = supports(&m, &SupportSettings::default()).unwrap();
    let inv = flipped(&m);
    assert!(inv.validation().inward);
    let inw = supports(&inv, &SupportSettings::default()).unwrap();
    assert!(out.count > 0);
    assert_eq!(
        (out.count, out.bottom, out.non_bottom),
        (inw.count, inw.bottom, inw.non_bottom)
    );
    for (a, b) in out.columns.iter().zip(&inw.columns) {
        assert_eq!((a.face, a.on_bed), (b.face, b.on_bed));
        assert!((0..3).all(|k| close(a.top[k], b.top[k])) && close(a.bottom_z, b.bottom_z));
    }
    assert!(close(out.length.sum, inw.length.sum));
    // One face turned over: up and down cannot be told apart.
    let (p, mut f) = m.into_parts();
    f[3].swap(1, 2);
    let bad = Mesh::new(p, f).unwrap();
    match supports(&bad, &SupportSettings::default()) {
        Err(Error::InvalidMesh(msg)) => assert!(msg.contains("orientation"), "{msg}"),
        other => panic!("expected InvalidMesh, got {other:?}"),
    }
}

#[test]
fn columns_per_layer_count_the_spans_crossing_each_plane() {
    let times = 2;
    let m = two_boxes(times);
    let s = supports(&m, &SupportSettings::default()).unwrap();
    let sl = slice(&m, &SliceSettings::uniform(1.0)).unwrap();
    let n = per_layer(&s, &sl);
    assert_eq!(n.len(), sl.layers.len());
    let half = 4usize.pow(times as u32);
    // Bottom columns span z in [0, 8], non-bottom ones [5, 8].
    for (l, &k) in sl.layers.iter().zip(&n) {
        let want = if l.z < 5.0 {
            half
        } else if l.z < 8.0 {
            2 * half
        } else {
            0
        };
        assert_eq!(k, want, "layer at z {}", l.z);
    }
}

#[test]
fn bad_settings_and_empty_meshes_are_errors_naming_the_field() {
    let m = generate::cuboid([1.0, 1.0, 1.0], [0.0; 3]);
    for a in [0.0, 90.0, -5.0, 120.0, f64::NAN, f64::INFINITY] {
        match supports(&m, &angle(a)) {
            Err(Error::InvalidSetting { setting, message }) => {
                assert_eq!(setting, "threshold_deg");
                assert!(message.contains("threshold_deg"), "{message}")
            }
            other => panic!("threshold {a}: {other:?}"),
        }
    }
    for b in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let st = SupportSettings {
            threshold_deg: 45.0,
            bed_z: Some(b),
        };
        match supports(&m, &st) {
            Err(Error::InvalidSetting { setting, message }) => {
                assert_eq!(setting, "bed_z");
                assert!(message.contains("bed_z"), "{message}")
            }
            other => panic!("bed {b}: {other:?}"),
        }
    }
    let empty = Mesh::new(vec![], vec![]).unwrap();
    match supports(&empty, &SupportSettings::default()) {
        Err(Error::InvalidArgument(msg)) => assert!(msg.contains("no faces"), "{msg}"),
        other => panic!("empty mesh: {other:?}"),
    }
}

#[test]
fn a_1_3m_face_sphere_follows_the_normals_rule() {
    let m = generate::subdivide(&generate::uv_sphere(20.0, 288, 576));
    assert!(m.face_count() > 1_300_000);
    let s = supports(&m, &SupportSettings::default()).unwrap();
    let sin = 45f64.to_radians().sin();
    let expect = m
        .faces()
        .iter()
        .filter(|&&t| -normal(&m, t)[2] > sin)
        .count();
    assert_eq!(s.count, expect);
    assert_eq!(s.bottom, s.count);
    assert!(s.columns.iter().all(|c| close(c.length(), c.top[2] + 20.0)));
}
