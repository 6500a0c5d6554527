//! The `fuzz_slice` target: quantised meshes sliced (Eq 30-31), masked and
//! compared with themselves (Eq 4).

use super::mesh::quantised_stl;
use morphwatt::mesh::{Format, LoadOptions, Mesh};

/// The `fuzz_slice` target: the first byte picks the layer height, the rest is
/// a [`quantised_stl`] (integer coordinates, so planes through vertices, edges
/// and faces, coincident and non-manifold triangles are common). Slicing must
/// finish without panicking; on success:
///
/// * `ceil(H / d)` layers, each loop with its shoelace area, area > 0 exactly
///   when its nesting depth is even (outer) for loops of non-zero area, depth
///   below the loop count, the layer area the sum of its loops';
/// * a watertight, consistently oriented mesh has no open chains;
/// * adaptive layers within [d/4, d] stack from zmin to zmax;
/// * 8 x 8 coverage masks of every layer and their 3-scale features are finite;
/// * the contour error of the mesh against itself is 0 at every layer (to
///   1e-9 of the model size).
pub fn run_slice(data: &[u8]) {
    use morphwatt::slice::deviation::layer_deviation;
    use morphwatt::slice::features::features;
    use morphwatt::slice::mask::{masks, MaskFrame, MaskMode};
    use morphwatt::slice::{signed_area, slice, SliceSettings};
    let Some((&k, rest)) = data.split_first() else {
        return;
    };
    let Ok(mesh) = Mesh::from_bytes(
        &quantised_stl(rest),
        Some(Format::Stl),
        LoadOptions { weld: true },
    ) else {
        return;
    };
    if mesh.face_count() == 0 {
        return;
    }
    let zs = mesh.positions().iter().map(|p| p[2]);
    let (lo, hi) = zs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
        (a.min(z), b.max(z))
    });
    let height = hi - lo;
    // d = 1, 2 (planes through integer heights), or H / n.
    let d = match k % 4 {
        0 => 1.0,
        1 => 2.0,
        _ => height / f64::from(1 + k / 4),
    };
    let settings = SliceSettings::uniform(d);
    let s = match slice(&mesh, &settings) {
        Ok(s) => s,
        Err(e) => {
            assert!(
                height <= 0.0 || d > height,
                "slice refused a {height} high mesh at d = {d}: {e}"
            );
            return;
        }
    };
    assert_eq!(s.layers.len(), (height / d).ceil() as usize);
    let v = mesh.validation();
    for l in &s.layers {
        let mut total = 0.0;
        for p in &l.loops {
            assert_eq!(p.area, signed_area(&p.points));
            assert!(p.depth < l.loops.len());
            if p.area != 0.0 {
                assert_eq!(p.area > 0.0, p.depth % 2 == 0, "loop orientation vs depth");
            }
            total += p.area;
        }
        assert!((l.area - total).abs() <= 1e-9 * (1.0 + total.abs()));
    }
    if v.watertight && v.consistently_oriented {
        assert_eq!(
            s.open_chains(),
            0,
            "a closed oriented mesh gave open chains"
        );
    }
    let a = slice(&mesh, &SliceSettings::adaptive(d / 4.0, d, d / 4.0)).expect("adaptive");
    let top = a.layers.iter().fold(a.zmin, |z, l| {
        assert!((l.z - l.thickness / 2.0 - z).abs() <= 1e-9 * (1.0 + z.abs()));
        z + l.thickness
    });
    assert!((top - a.zmax).abs() <= 1e-9 * (1.0 + top.abs()));
    for m in masks(&s, 8, MaskFrame::Model, MaskMode::Coverage).expect("masks") {
        assert!(m.pixels.iter().all(|x| x.is_finite()));
        let f = features(&m, 3).expect("features");
        assert!(f.summary().iter().all(|x| x.is_finite()));
    }
    let scale = 1e-9 * (1.0 + height + 256.0);
    for l in layer_deviation(&mesh, &mesh, &settings, None).expect("deviation") {
        let e = l.error.expect("the same mesh has contours on both sides");
        assert!(e <= scale, "self error {e} at z = {}", l.z);
    }
}
