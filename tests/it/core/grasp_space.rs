//! The flexible grasping space: hull volumes against analytic solids with a
//! rigorous sampling bound, the rigid-sweep shortcut against direct MVEEs of
//! the posed vertices, hull monotonicity, and the fit query.

use crate::common::{data, refused_setting, tri_normal};
use morphwatt::grasp::bind::{bind, Binding};
use morphwatt::grasp::ellipsoid::{mvee, Ellipsoid, MveeSettings};
use morphwatt::grasp::pose::{PoseSettings, Poser};
use morphwatt::grasp::rig::Rig;
use morphwatt::grasp::space::{sequence, GraspSpace, SpaceSettings, SweptEllipsoid};
use morphwatt::mesh::{LoadOptions, Mesh};
use std::f64::consts::PI;

fn webxr() -> (Mesh, Rig) {
    (
        Mesh::load(
            data::mesh("hand_webxr_right.obj"),
            LoadOptions { weld: true },
        )
        .unwrap(),
        Rig::load(&data::rig("hand_webxr_right.rig.json")).unwrap(),
    )
}

fn sphere(c: [f64; 3], r: f64) -> Ellipsoid {
    let i = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    Ellipsoid::from_axes(c, [r, r, r], i).unwrap()
}

fn swept(e: Vec<Ellipsoid>) -> Vec<SweptEllipsoid> {
    e.into_iter()
        .map(|ellipsoid| SweptEllipsoid {
            pose: 0,
            bone: None,
            ellipsoid,
        })
        .collect()
}

/// Smallest distance from `c` to the planes of the hull's faces: the hull
/// contains the ball of that radius about `c` (it is convex and `c` is inside).
fn inradius_about(m: &Mesh, c: [f64; 3]) -> f64 {
    let p = m.positions();
    m.faces()
        .iter()
        .map(|f| {
            let a = p[f[0] as usize];
            let n = tri_normal(a, p[f[1] as usize], p[f[2] as usize]);
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            ((a[0] - c[0]) * n[0] + (a[1] - c[1]) * n[1] + (a[2] - c[2]) * n[2]) / l
        })
        .fold(f64::INFINITY, f64::min)
}

/// The hull of one sampled sphere is inscribed in the sphere and contains the
/// ball of its inradius: (ρ/r)³ V ≤ V_hull ≤ V, and the bound tightens with
/// the sampling.
#[test]
fn hull_of_a_sphere_is_bracketed_by_analytic_volumes() {
    let (c, r) = ([1.0, -2.0, 0.5], 3.0);
    let v = 4.0 / 3.0 * PI * r * r * r;
    let mut last_gap = f64::INFINITY;
    for sub in [1, 2, 3, 4] {
        let s = GraspSpace::from_ellipsoids(swept(vec![sphere(c, r)]), sub).unwrap();
        let rho = inradius_about(&s.hull, c);
        assert!(rho > 0.0 && rho <= r * (1.0 + 1e-12));
        let lower = (rho / r).powi(3) * v;
        assert!(
            s.volume <= v * (1.0 + 1e-12),
            "sub {sub}: {} > {v}",
            s.volume
        );
        assert!(
            s.volume >= lower * (1.0 - 1e-12),
            "sub {sub}: {} < {lower}",
            s.volume
        );
        let gap = 1.0 - s.volume / v;
        assert!(gap < last_gap, "sub {sub}: the hull did not converge");
        last_gap = gap;
        for (g, w) in s.centroid.iter().zip(c) {
            assert!((g - w).abs() < 1e-9 * r);
        }
        assert!(s.area <= 4.0 * PI * r * r);
    }
    assert!(last_gap < 0.01, "4 subdivisions: {last_gap}");
}

/// Two equal spheres a distance L apart: the hull is a capsule, volume
/// π r² L + 4/3 π r³, bracketed as for one sphere; its centroid is the midpoint.
#[test]
fn hull_of_two_spheres_is_a_capsule() {
    let (r, l) = (1.0, 5.0);
    let caps = |r: f64| PI * r * r * l + 4.0 / 3.0 * PI * r * r * r;
    let s = GraspSpace::from_ellipsoids(
        swept(vec![sphere([0.0, 0.0, 0.0], r), sphere([l, 0.0, 0.0], r)]),
        4,
    )
    .unwrap();
    // The sampled hull contains the capsule of radius ρ (the hull of the two
    // inscribed balls, each ρ from its centre to every face plane).
    let rho = inradius_about(&s.hull, [0.0, 0.0, 0.0]).min(inradius_about(&s.hull, [l, 0.0, 0.0]));
    assert!(s.volume <= caps(r) * (1.0 + 1e-12));
    assert!(s.volume >= caps(rho) * (1.0 - 1e-12));
    assert!((s.centroid[0] - l / 2.0).abs() < 1e-9 && s.centroid[1].abs() < 1e-9);
    let v = s.hull.validation();
    assert!(v.watertight && v.manifold && !v.inward);
}

/// The sweep moves each bone's rest ellipsoid rigidly; that must equal the MVEE
/// of the bone's vertices in the posed mesh (the MVEE commutes with rigid
/// motions, and bound vertices move rigidly).
#[test]
fn swept_ellipsoids_equal_the_mvees_of_the_posed_bones() {
    let (m, r) = webxr();
    let settings = SpaceSettings::default();
    let q = r.preset("power").unwrap();
    let bound = bind(&m, &r).unwrap();
    let space = GraspSpace::sweep(&m, &r, &bound, std::slice::from_ref(&q), &settings).unwrap();
    let mut poser = Poser::new(&m, r.clone(), &PoseSettings::default()).unwrap();
    let posed = poser.pose(&q).unwrap();
    let tight = MveeSettings {
        tolerance: 1e-10,
        ..MveeSettings::default()
    };
    for e in space.ellipsoids.iter().filter(|e| e.bone.is_some()) {
        let b = e.bone.unwrap() as u32;
        let pts: Vec<[f64; 3]> = bound
            .role
            .iter()
            .enumerate()
            .filter(|(_, r)| **r == Binding::Bone(b))
            .map(|(i, _)| posed.mesh.positions()[i])
            .collect();
        let direct = mvee(&pts, &tight).unwrap().ellipsoid;
        let rel = (direct.volume() / e.ellipsoid.volume() - 1.0).abs();
        assert!(
            rel < 1e-6,
            "bone {b}: volume {} vs {}",
            direct.volume(),
            e.ellipsoid.volume()
        );
        let scale = direct.semi_axes()[0];
        for k in 0..3 {
            assert!((direct.center[k] - e.ellipsoid.center[k]).abs() < 1e-5 * scale);
        }
    }
}

/// A longer sweep holds the shorter one's ellipsoids, so its hull is no smaller:
/// open ⊂ open→power ⊂ every preset.
#[test]
fn the_space_grows_with_the_sweep() {
    let (m, r) = webxr();
    let s = SpaceSettings::default();
    let bound = bind(&m, &r).unwrap();
    let open = GraspSpace::sweep(&m, &r, &bound, &[vec![0.0; r.dof()]], &s).unwrap();
    let power = GraspSpace::of_rig(&m, &r, Some("power"), 4, &s).unwrap();
    let all = GraspSpace::of_rig(&m, &r, None, 4, &s).unwrap();
    assert!(
        open.volume < power.volume,
        "{} vs {}",
        open.volume,
        power.volume
    );
    assert!(power.volume <= all.volume * (1.0 + 1e-12));
    assert_eq!(power.ellipsoids.len(), 15 * 5 + 1);
    let seq = sequence(&r, None, 4).unwrap();
    assert_eq!(seq.len(), 1 + 4 * r.preset_names().len());
    // The hand at rest lies within the swept space (its bone ellipsoids enclose
    // the bound vertices and the palm's the fixed ones) except free joint skin.
    let f = power.fit(m.positions()).unwrap();
    assert!(f.fraction > 0.8, "{f:?}");
}

#[test]
fn fit_counts_points_inside_the_hull() {
    let (m, r) = webxr();
    let s = GraspSpace::of_rig(&m, &r, Some("power"), 2, &SpaceSettings::default()).unwrap();
    let c = s.centroid;
    let scaled = |k: f64| -> Vec<[f64; 3]> {
        s.hull
            .positions()
            .iter()
            .map(|p| std::array::from_fn(|i| c[i] + k * (p[i] - c[i])))
            .collect()
    };
    let f = s.fit(&scaled(0.5)).unwrap();
    assert_eq!((f.inside, f.fraction, f.max_outside), (f.total, 1.0, 0.0));
    let f = s.fit(&scaled(2.0)).unwrap();
    assert_eq!(f.inside, 0);
    assert!(f.max_outside > 0.0);
    let mut half = scaled(0.5);
    half.extend(scaled(2.0));
    assert!((s.fit(&half).unwrap().fraction - 0.5).abs() < 1e-12);
    assert_eq!(s.fit(&[]).unwrap().total, 0);
    assert!(s.fit(&[[f64::NAN, 0.0, 0.0]]).is_err());
}

#[test]
fn bad_sweeps_are_refused() {
    let (m, r) = webxr();
    let bound = bind(&m, &r).unwrap();
    let s = SpaceSettings::default();
    assert!(GraspSpace::sweep(&m, &r, &bound, &[], &s).is_err());
    assert!(GraspSpace::sweep(&m, &r, &bound, &[vec![0.0; 3]], &s).is_err());
    assert!(GraspSpace::of_rig(&m, &r, Some("wave"), 4, &s).is_err());
    for steps in [0, 1001, usize::MAX] {
        let e = GraspSpace::of_rig(&m, &r, Some("power"), steps, &s).unwrap_err();
        assert!(e.to_string().contains("steps"), "{e}");
    }
    // Too many poses for one space: refused before any allocation.
    let poses = vec![vec![0.0; r.dof()]; 1000];
    let e = GraspSpace::sweep(&m, &r, &bound, &poses, &s).unwrap_err();
    assert!(e.to_string().contains("ellipsoids"), "{e}");
    assert!(GraspSpace::from_ellipsoids(Vec::new(), 3).is_err());
}

#[test]
fn space_settings_refuse_bad_values_before_any_work() {
    SpaceSettings::default().validate().unwrap();
    let with = |envelope| SpaceSettings {
        envelope,
        ..SpaceSettings::default()
    };
    with(Some(0.5)).validate().unwrap();
    // The rig and the mesh do not matter: an empty mesh (which no rig can
    // bind) still gets the settings' error, so nothing is bound or fitted.
    let (_, r) = webxr();
    let empty = Mesh::new(vec![], vec![]).unwrap();
    for e in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        assert_eq!(refused_setting(with(Some(e)).validate()), "envelope", "{e}");
        assert_eq!(
            refused_setting(GraspSpace::of_rig(
                &empty,
                &r,
                Some("power"),
                2,
                &with(Some(e))
            )),
            "envelope",
            "{e}"
        );
    }
    let s = SpaceSettings {
        mvee: MveeSettings {
            tolerance: 0.0,
            ..MveeSettings::default()
        },
        ..SpaceSettings::default()
    };
    assert_eq!(refused_setting(s.validate()), "tolerance");
    assert_eq!(
        refused_setting(GraspSpace::of_rig(&empty, &r, Some("power"), 2, &s)),
        "tolerance"
    );
    // Too many poses names the argument (the demo renames it `steps`).
    let (m, r) = webxr();
    let bound = bind(&m, &r).unwrap();
    let poses = vec![vec![0.0; r.dof()]; 1000];
    assert_eq!(
        refused_setting(GraspSpace::sweep(
            &m,
            &r,
            &bound,
            &poses,
            &SpaceSettings::default()
        )),
        "poses"
    );
}

#[test]
fn pose_settings_refuse_bad_values_before_binding() {
    PoseSettings::default().validate().unwrap();
    let (_, r) = webxr();
    let empty = Mesh::new(vec![], vec![]).unwrap();
    type Edit = fn(&mut PoseSettings);
    let bad: [(Edit, &str); 5] = [
        (|s| s.morph.iterations = 0, "iterations"),
        (|s| s.morph.tolerance = -1e-4, "tolerance"),
        (|s| s.morph.tolerance = f64::NAN, "tolerance"),
        (
            |s| s.morph.constraint = morphwatt::morph::Constraint::Soft(0.0),
            "constraint",
        ),
        (
            |s| s.morph.constraint = morphwatt::morph::Constraint::Soft(f64::NAN),
            "constraint",
        ),
    ];
    for (edit, field) in bad {
        let mut s = PoseSettings::default();
        edit(&mut s);
        assert_eq!(refused_setting(s.validate()), field);
        // Refused before the (empty, unbindable) mesh is looked at.
        assert_eq!(refused_setting(Poser::new(&empty, r.clone(), &s)), field);
    }
}
