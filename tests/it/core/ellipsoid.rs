//! `grasp::ellipsoid`: the minimum-volume enclosing ellipsoid (Eq 5-11), its
//! axes and angles, the cover by several ellipsoids and the point-file reader
//! (the CLI is in cli::ellipsoid, the C ABI in ffi::ellipsoid). Expected values
//! come from closed forms (the MVEE of a cube's corners and of a regular
//! simplex is their circumsphere; points on an ellipsoid's surface have that
//! ellipsoid as MVEE), from affine equivariance, or from the definition (every
//! point inside, and the certificate recomputed here from the returned
//! ellipsoid).

#![allow(clippy::needless_range_loop)] // matrix entries by index read clearest

use crate::common::{refused_setting, rel, Rng};
use morphwatt::grasp::ellipsoid::{
    cover, cover_parts, mvee, rotation_from_angles, CoverSettings, Ellipsoid, MveeSettings,
};
use morphwatt::grasp::points::read_points;
use std::f64::consts::PI;

fn mat_vec(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    ]
}

/// `n` points on the surface `c + R diag(axes) s`, `s` uniform on the sphere,
/// plus the 6 axis endpoints (which make that ellipsoid the exact MVEE: the
/// endpoints with equal weights satisfy John's optimality conditions).
pub(crate) fn on_ellipsoid(
    c: [f64; 3],
    axes: [f64; 3],
    r: &[[f64; 3]; 3],
    n: usize,
    seed: u64,
) -> Vec<[f64; 3]> {
    let mut rng = Rng(seed);
    let mut s: Vec<[f64; 3]> = (0..n).map(|_| rng.unit()).collect();
    for k in 0..3 {
        for sign in [-1.0, 1.0] {
            let mut e = [0.0; 3];
            e[k] = sign;
            s.push(e);
        }
    }
    s.iter()
        .map(|u| {
            let x = mat_vec(r, [axes[0] * u[0], axes[1] * u[1], axes[2] * u[2]]);
            [c[0] + x[0], c[1] + x[1], c[2] + x[2]]
        })
        .collect()
}

pub(crate) fn max_level(e: &Ellipsoid, pts: &[[f64; 3]]) -> f64 {
    pts.iter()
        .map(|p| e.level(*p))
        .fold(f64::NEG_INFINITY, f64::max)
}

fn settings(tol: f64) -> MveeSettings {
    MveeSettings {
        tolerance: tol,
        ..MveeSettings::default()
    }
}

#[test]
fn recovers_a_known_oblique_ellipsoid() {
    let angles = [0.3, -0.4, 1.1];
    let r = rotation_from_angles(angles);
    let (c, axes) = ([1.0, -2.0, 3.5], [7.0, 3.0, 1.5]);
    let pts = on_ellipsoid(c, axes, &r, 3000, 1);
    for prefilter in [true, false] {
        let s = MveeSettings {
            hull_prefilter: prefilter,
            ..settings(1e-9)
        };
        let rep = mvee(&pts, &s).unwrap();
        let e = &rep.ellipsoid;
        let truth = Ellipsoid::from_axes(c, axes, r).unwrap();
        // Volume: the certificate bounds the excess; the truth is the MVEE.
        assert!(rep.achieved_tolerance <= 1e-9, "{rep:?}");
        assert!(e.volume() >= truth.volume() * (1.0 - 1e-12));
        assert!(e.volume() <= truth.volume() * (1.0 + 1e-9));
        // Matrix and centre to about sqrt of the volume tolerance.
        for i in 0..3 {
            assert!((e.center[i] - c[i]).abs() < 1e-4, "{:?}", e.center);
            for j in 0..3 {
                let d = (e.matrix[i][j] - truth.matrix[i][j]).abs();
                assert!(d < 1e-4 * truth.matrix[2][2].abs().max(1.0), "{i}{j}: {d}");
            }
        }
        let got = e.semi_axes();
        for k in 0..3 {
            assert!(rel(got[k], axes[k], 1e-4), "{got:?}");
        }
        let a = e.angles();
        for k in 0..3 {
            assert!((a[k] - angles[k]).abs() < 1e-4, "{a:?} vs {angles:?}");
        }
        assert!(max_level(e, &pts) <= 1.0 + 1e-12);
    }
}

#[test]
fn random_clouds_are_enclosed_and_certified() {
    let mut rng = Rng(7);
    for (trial, n) in [10usize, 100, 2_000, 50_000].into_iter().enumerate() {
        let pts: Vec<[f64; 3]> = (0..n)
            .map(|_| {
                [
                    5.0 * rng.normal() + 100.0,
                    2.0 * rng.normal() + 0.5 * rng.uniform(),
                    rng.normal() - 40.0,
                ]
            })
            .collect();
        for tol in [1e-3, 1e-7] {
            let rep = mvee(&pts, &settings(tol)).unwrap();
            let e = &rep.ellipsoid;
            assert!(max_level(e, &pts) <= 1.0 + 1e-12, "trial {trial}");
            assert!(e.contains(pts[0]));
            assert!(rep.achieved_tolerance <= tol, "{rep:?}");
            // The certificate: L = max level of A_0 = rescale factor; the returned
            // matrix is A_0 / L, so its max level is 1 (to rounding).
            assert!((max_level(e, &pts) - 1.0).abs() < 1e-9);
            assert!(rep.max_level >= 1.0 - 1e-12);
            // Without the prefilter the same volume to the tolerance.
            let raw = mvee(
                &pts,
                &MveeSettings {
                    hull_prefilter: false,
                    ..settings(tol)
                },
            )
            .unwrap();
            let (v1, v2) = (e.volume(), raw.ellipsoid.volume());
            assert!(
                v1 <= v2 * (1.0 + tol) && v2 <= v1 * (1.0 + tol),
                "{v1} {v2}"
            );
        }
    }
}

#[test]
fn cube_corners_give_the_circumsphere() {
    let h = 2.5; // half-edge
    let mut pts = Vec::new();
    for i in 0..8 {
        pts.push([
            if i & 1 == 0 { -h } else { h } + 10.0,
            if i & 2 == 0 { -h } else { h },
            if i & 4 == 0 { -h } else { h } - 3.0,
        ]);
    }
    let rep = mvee(&pts, &settings(1e-10)).unwrap();
    let r = 3f64.sqrt() * h;
    let v = 4.0 / 3.0 * PI * r.powi(3);
    assert!(rel(rep.ellipsoid.volume(), v, 1e-9), "{rep:?}");
    for a in rep.ellipsoid.semi_axes() {
        assert!(rel(a, r, 1e-6));
    }
    for (x, y) in rep.ellipsoid.center.iter().zip([10.0, 0.0, -3.0]) {
        assert!((x - y).abs() < 1e-6);
    }
}

#[test]
fn regular_simplex_gives_the_circumsphere() {
    // Alternate cube corners: a regular tetrahedron with circumradius sqrt(3).
    let pts = [
        [1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
    ];
    let rep = mvee(&pts, &settings(1e-10)).unwrap();
    let v = 4.0 / 3.0 * PI * 3f64.sqrt().powi(3);
    assert!(rel(rep.ellipsoid.volume(), v, 1e-9), "{rep:?}");
    // Exactly 4 points: every one touches the MVEE.
    for p in pts {
        assert!((rep.ellipsoid.level(p) - 1.0).abs() < 1e-6);
    }
}

#[test]
fn mvee_is_affine_equivariant() {
    let mut rng = Rng(11);
    let pts: Vec<[f64; 3]> = (0..5000)
        .map(|_| {
            [
                rng.normal(),
                rng.uniform() * 3.0,
                rng.normal() * rng.normal(),
            ]
        })
        .collect();
    // x -> G x + t with a sheared, scaled G.
    let g = [[2.0, 0.5, -0.3], [0.1, 0.7, 0.2], [-0.4, 0.3, 1.5]];
    let t = [5.0, -1.0, 2.0];
    let det = g[0][0] * (g[1][1] * g[2][2] - g[1][2] * g[2][1])
        - g[0][1] * (g[1][0] * g[2][2] - g[1][2] * g[2][0])
        + g[0][2] * (g[1][0] * g[2][1] - g[1][1] * g[2][0]);
    let mapped: Vec<[f64; 3]> = pts
        .iter()
        .map(|p| {
            let q = mat_vec(&g, *p);
            [q[0] + t[0], q[1] + t[1], q[2] + t[2]]
        })
        .collect();
    let tol = 1e-9;
    let e1 = mvee(&pts, &settings(tol)).unwrap().ellipsoid;
    let e2 = mvee(&mapped, &settings(tol)).unwrap().ellipsoid;
    assert!(rel(e2.volume(), e1.volume() * det.abs(), 2.0 * tol));
    // The mapped centre is the centre of the mapped set's MVEE.
    let c = mat_vec(&g, e1.center);
    for k in 0..3 {
        assert!(
            (c[k] + t[k] - e2.center[k]).abs() < 1e-3,
            "{c:?} {:?}",
            e2.center
        );
    }
    // Levels agree point by point: level_2(Gp + t) = level_1(p).
    for (p, q) in pts.iter().zip(&mapped).step_by(97) {
        assert!((e1.level(*p) - e2.level(*q)).abs() < 1e-3);
    }
}

#[test]
fn angles_round_trip_within_the_documented_branch() {
    let mut rng = Rng(3);
    for _ in 0..200 {
        let a = [
            (rng.uniform() - 0.5) * 0.98 * PI,
            (rng.uniform() - 0.5) * 0.98 * PI,
            (rng.uniform() - 0.5) * 0.98 * PI,
        ];
        let r = rotation_from_angles(a);
        let e = Ellipsoid::from_axes([0.0; 3], [5.0, 2.0, 1.0], r).unwrap();
        let back = e.angles();
        for k in 0..3 {
            assert!((back[k] - a[k]).abs() < 1e-9, "{a:?} -> {back:?}");
        }
        let rr = e.rotation();
        for i in 0..3 {
            for j in 0..3 {
                assert!((rr[i][j] - r[i][j]).abs() < 1e-9);
            }
        }
        assert_eq!(e.semi_axes().map(|x| (x * 1e9).round()), [5e9, 2e9, 1e9]);
    }
    // Axes given in any order come back descending, paired with their columns.
    let r = rotation_from_angles([0.2, 0.1, -0.3]);
    let e = Ellipsoid::from_axes([0.0; 3], [1.0, 5.0, 2.0], r).unwrap();
    let (ax, rot) = (e.semi_axes(), e.rotation());
    for k in 0..3 {
        let dir = [rot[0][k], rot[1][k], rot[2][k]];
        let p = [ax[k] * dir[0], ax[k] * dir[1], ax[k] * dir[2]];
        assert!((e.level(p) - 1.0).abs() < 1e-12);
    }
    let det = rot[0][0] * (rot[1][1] * rot[2][2] - rot[1][2] * rot[2][1])
        - rot[0][1] * (rot[1][0] * rot[2][2] - rot[1][2] * rot[2][0])
        + rot[0][2] * (rot[1][0] * rot[2][1] - rot[1][1] * rot[2][0]);
    assert!((det - 1.0).abs() < 1e-12);
}

#[test]
fn to_mesh_is_closed_outward_and_on_the_surface() {
    let e = Ellipsoid::from_axes(
        [1.0, 2.0, 3.0],
        [4.0, 2.0, 1.0],
        rotation_from_angles([0.5, 0.2, -0.7]),
    )
    .unwrap();
    let m = e.to_mesh(4);
    let v = m.validation();
    assert!(v.watertight && v.manifold && v.consistently_oriented && !v.inward);
    assert_eq!(m.face_count(), 20 * 4usize.pow(4));
    for p in m.positions() {
        assert!((e.level(*p) - 1.0).abs() < 1e-12);
    }
    // The inscribed polyhedron's volume approaches 4/3 pi abc from below.
    let vol = m.measures().volume;
    assert!(vol < e.volume() && vol > 0.99 * e.volume());
    assert!(rel(e.volume(), 4.0 / 3.0 * PI * 8.0, 1e-12));
}

#[test]
fn bad_input_is_refused_with_clear_errors() {
    let good = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let e = mvee(&good[..3], &MveeSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("at least 4 points, got 3"), "{e}");
    let mut nan = good.to_vec();
    nan[2][1] = f64::NAN;
    let e = mvee(&nan, &MveeSettings::default()).unwrap_err();
    assert!(
        matches!(e, morphwatt::Error::NonFinite { vertex: 2, .. }),
        "{e}"
    );
    let flat: Vec<[f64; 3]> = (0..50)
        .map(|i| {
            [
                i as f64,
                (i * i % 7) as f64,
                2.0 * i as f64 + 3.0 * (i * i % 7) as f64,
            ]
        })
        .collect();
    let e = mvee(&flat, &MveeSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("coplanar"), "{e}");
    let line: Vec<[f64; 3]> = (0..10)
        .map(|i| [i as f64, 2.0 * i as f64, -(i as f64)])
        .collect();
    let e = mvee(&line, &MveeSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("collinear"), "{e}");
    for tol in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = mvee(&good, &settings(tol)).unwrap_err().to_string();
        assert!(e.contains("tolerance"), "{e}");
    }
    assert!(
        Ellipsoid::from_axes([0.0; 3], [1.0, 0.0, 1.0], rotation_from_angles([0.0; 3]))
            .unwrap_err()
            .to_string()
            .contains("semi_axes[1]")
    );
    let skew = [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    assert!(Ellipsoid::from_axes([0.0; 3], [1.0; 3], skew).is_err());
}

#[test]
fn read_points_parses_and_names_lines() {
    let p = read_points("# header\n1 2 3\n\n 4.5\t-6 7e-1 # tail\n8,9,10\n").unwrap();
    assert_eq!(p, vec![[1.0, 2.0, 3.0], [4.5, -6.0, 0.7], [8.0, 9.0, 10.0]]);
    let e = read_points("1 2 3\n1 2\n").unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("3 numbers"), "{e}");
    let e = read_points("1 2 3\n4 x 6\n").unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("\"x\""), "{e}");
    let e = read_points("1 2 3\n\n4 NaN 6\n").unwrap_err().to_string();
    assert!(e.contains("line 3") && e.contains("NaN"), "{e}");
    assert!(read_points("# nothing\n").is_err());
}

/// An L of two solid boxes: 40 x 4 x 4 along x and 4 x 40 x 4 along y.
fn l_cloud(n: usize) -> Vec<[f64; 3]> {
    let mut rng = Rng(5);
    (0..n)
        .map(|i| {
            let (a, b, c) = (rng.uniform(), rng.uniform(), rng.uniform());
            if i % 2 == 0 {
                [40.0 * a, 4.0 * b, 4.0 * c]
            } else {
                [4.0 * a, 4.0 + 36.0 * b, 4.0 * c]
            }
        })
        .collect()
}

#[test]
fn cover_meets_the_envelope_on_an_l_shape() {
    let pts = l_cloud(4000);
    let s = CoverSettings {
        envelope: 2.0,
        max_ellipsoids: 16,
        mvee: settings(1e-6),
    };
    // One ellipsoid is far from the envelope on an L.
    let one = mvee(&pts, &s.mvee).unwrap().ellipsoid;
    let parts = cover_parts(&pts, None, &s).unwrap();
    assert!(parts.len() >= 2 && parts.len() < 16, "{}", parts.len());
    let mut seen = vec![false; pts.len()];
    for part in &parts {
        let sub: Vec<[f64; 3]> = part.points.iter().map(|&i| pts[i as usize]).collect();
        assert!(max_level(&part.ellipsoid, &sub) <= 1.0 + 1e-12);
        // Envelope recomputed here from an independent hull volume.
        let hv = hull_volume(&sub);
        let err = part.ellipsoid.volume() / hv - 1.0;
        assert!((err - part.envelope_error).abs() < 1e-6 * (1.0 + err));
        assert!(err <= 2.0, "part error {err}");
        part.points.iter().for_each(|&i| seen[i as usize] = true);
    }
    assert!(seen.iter().all(|&b| b), "every point is in a part");
    let hv_all = hull_volume(&pts);
    assert!(one.volume() / hv_all - 1.0 > 2.0);
    // cover() gives the same ellipsoids; the union covers every point.
    let es = cover(&pts, None, &s).unwrap();
    assert_eq!(es.len(), parts.len());
    for p in &pts {
        assert!(es.iter().any(|e| e.level(*p) <= 1.0 + 1e-12));
    }
}

/// Convex hull volume by parry3d (independent of morphwatt's code path).
fn hull_volume(p: &[[f64; 3]]) -> f64 {
    use parry3d_f64::math::Vector3 as P;
    let ps: Vec<P> = p.iter().map(|q| P::new(q[0], q[1], q[2])).collect();
    let (v, f) = parry3d_f64::transformation::convex_hull(&ps);
    f.iter()
        .map(|t| {
            let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum::<f64>()
        .abs()
}

#[test]
fn cover_keeps_triangles_whole() {
    let m = morphwatt::mesh::generate::torus(10.0, 2.0, 48, 16);
    let (p, f) = (m.positions(), m.faces());
    let s = CoverSettings {
        envelope: 0.2,
        max_ellipsoids: 12,
        mvee: settings(1e-6),
    };
    // One ellipsoid misses this envelope (so splitting must happen).
    let one = mvee(p, &s.mvee).unwrap().ellipsoid;
    assert!(one.volume() / hull_volume(p) - 1.0 > 0.2);
    let parts = cover_parts(p, Some(f), &s).unwrap();
    assert!(parts.len() > 1);
    let mut owner = vec![usize::MAX; f.len()];
    for (k, part) in parts.iter().enumerate() {
        for &t in &part.triangles {
            assert_eq!(owner[t as usize], usize::MAX, "triangle {t} in two parts");
            owner[t as usize] = k;
            for &v in &f[t as usize] {
                assert!(part.ellipsoid.level(p[v as usize]) <= 1.0 + 1e-12);
            }
        }
    }
    assert!(
        owner.iter().all(|&o| o != usize::MAX),
        "every triangle assigned"
    );
    let bad = cover_parts(p, Some(&[[0, 1, p.len() as u32]]), &s).unwrap_err();
    assert!(matches!(
        bad,
        morphwatt::Error::IndexOutOfRange { face: 0, .. }
    ));
}

#[test]
fn cube_surface_grid_with_coplanar_hull_points_gives_the_circumsphere() {
    // 6 faces of 21 x 21 grid points (corners included) plus interior points:
    // many coplanar hull points, the prefilter's hard case. The MVEE is the
    // corners' circumsphere (the other points are inside it).
    let h = 1.5;
    let mut pts = Vec::new();
    let g = |i: usize| -h + 2.0 * h * i as f64 / 20.0;
    for axis in 0..3 {
        for side in [-h, h] {
            for i in 0..=20 {
                for j in 0..=20 {
                    let mut p = [0.0; 3];
                    p[axis] = side;
                    p[(axis + 1) % 3] = g(i);
                    p[(axis + 2) % 3] = g(j);
                    pts.push(p);
                }
            }
        }
    }
    let mut rng = Rng(21);
    for _ in 0..5000 {
        pts.push([
            h * (2.0 * rng.uniform() - 1.0),
            h * (2.0 * rng.uniform() - 1.0),
            h * (2.0 * rng.uniform() - 1.0),
        ]);
    }
    let want = 4.0 / 3.0 * PI * (3f64.sqrt() * h).powi(3);
    for prefilter in [true, false] {
        let rep = mvee(
            &pts,
            &MveeSettings {
                hull_prefilter: prefilter,
                ..settings(1e-9)
            },
        )
        .unwrap();
        assert!(rel(rep.ellipsoid.volume(), want, 1e-9), "{rep:?}");
        assert!(max_level(&rep.ellipsoid, &pts) <= 1.0 + 1e-12);
    }
}

#[test]
fn the_iteration_limit_still_gives_an_enclosing_ellipsoid() {
    let mut rng = Rng(8);
    let pts: Vec<[f64; 3]> = (0..3000)
        .map(|_| [rng.normal(), 3.0 * rng.normal(), rng.uniform()])
        .collect();
    let rep = mvee(
        &pts,
        &MveeSettings {
            max_iterations: 2,
            ..settings(1e-9)
        },
    )
    .unwrap();
    assert!(rep.iterations <= 2);
    assert!(rep.achieved_tolerance > 1e-9);
    assert!(max_level(&rep.ellipsoid, &pts) <= 1.0 + 1e-12);
    // The certificate is honest: the converged volume is within it.
    let best = mvee(&pts, &settings(1e-9)).unwrap().ellipsoid.volume();
    assert!(rep.ellipsoid.volume() <= best * (1.0 + rep.achieved_tolerance) * (1.0 + 1e-9));
    assert!(rep.ellipsoid.volume() >= best * (1.0 - 1e-9));
}

#[test]
fn mvee_and_cover_settings_refuse_bad_values_by_field() {
    MveeSettings::default().validate().unwrap();
    CoverSettings::default().validate().unwrap();
    for t in [0.0, -1e-7, f64::NAN, f64::INFINITY] {
        let s = MveeSettings {
            tolerance: t,
            ..MveeSettings::default()
        };
        assert_eq!(refused_setting(s.validate()), "tolerance", "{t}");
        // mvee() checks the settings before the points: three points (too
        // few for any ellipsoid) still get the settings' error.
        let pts = [[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        assert_eq!(refused_setting(mvee(&pts, &s)), "tolerance", "{t}");
    }
    let s = MveeSettings {
        max_iterations: 0,
        ..MveeSettings::default()
    };
    assert_eq!(refused_setting(s.validate()), "max_iterations");
    for e in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let c = CoverSettings {
            envelope: e,
            ..CoverSettings::default()
        };
        assert_eq!(refused_setting(c.validate()), "envelope", "{e}");
        assert_eq!(
            refused_setting(cover(&[[0.0; 3]; 4], None, &c)),
            "envelope",
            "{e}"
        );
    }
    let c = CoverSettings {
        max_ellipsoids: 0,
        ..CoverSettings::default()
    };
    assert_eq!(refused_setting(c.validate()), "max_ellipsoids");
    // The cover checks its MVEE's settings too.
    let c = CoverSettings {
        mvee: MveeSettings {
            tolerance: f64::NAN,
            ..MveeSettings::default()
        },
        ..CoverSettings::default()
    };
    assert_eq!(refused_setting(c.validate()), "tolerance");
}
