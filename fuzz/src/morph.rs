//! The `fuzz_morph` target: handle files for a fixed bar, solved by every
//! morph method (Laplacian and ARAP, Eq 12-16).

use morphwatt::error::Error;
use morphwatt::mesh::Mesh;

/// The `fuzz_morph` target: the first byte picks the settings (bits 0-1 the
/// method and weights, bit 2 soft handles with weight 1 + (byte >> 4), bit 3 a
/// tolerance), the rest is a handle file (JSON) for a fixed 98-vertex bar. A
/// parse, build or solve may fail with a clear error, but must not panic; a
/// successful solve gives one finite position per vertex, hard handles exactly
/// at their targets, fixed and out-of-ROI vertices exactly where they were, and
/// a non-increasing ARAP energy.
pub fn run_morph(data: &[u8]) {
    use morphwatt::morph::{Constraint, Handles, MorphSettings, Morpher, WeightScheme};
    use std::sync::OnceLock;
    static BAR: OnceLock<Mesh> = OnceLock::new();
    let Some((&ctl, rest)) = data.split_first() else {
        return;
    };
    let mesh = BAR.get_or_init(|| {
        let m = morphwatt::mesh::generate::cuboid([4.0, 4.0, 8.0], [0.0, 0.0, 4.0]);
        morphwatt::mesh::generate::subdivide(&morphwatt::mesh::generate::subdivide(&m))
    });
    let text = String::from_utf8_lossy(rest);
    let Ok((h, targets)) = Handles::from_json(&text, "fuzz") else {
        return;
    };
    let mut s = match ctl & 3 {
        0 => MorphSettings::laplacian(WeightScheme::Uniform),
        1 => MorphSettings::laplacian(WeightScheme::Cotangent),
        2 => MorphSettings::arap(3),
        _ => {
            let mut a = MorphSettings::arap(3);
            a.weights = WeightScheme::Gauss;
            a
        }
    };
    let soft = ctl & 4 != 0;
    if soft {
        s.constraint = Constraint::Soft(1.0 + (ctl >> 4) as f64);
    }
    if ctl & 8 != 0 {
        s.tolerance = 1e-3;
    }
    let mut mo = match Morpher::new(mesh, &h, &s) {
        Ok(m) => m,
        Err(e) => {
            assert!(
                matches!(e, Error::InvalidArgument(_) | Error::Singular(_)),
                "unexpected build error: {e}"
            );
            return;
        }
    };
    let out = match mo.solve(&targets) {
        Ok(o) => o,
        Err(e) => {
            assert!(
                matches!(
                    e,
                    Error::InvalidArgument(_) | Error::NonFinite { .. } | Error::Singular(_)
                ),
                "unexpected solve error: {e}"
            );
            return;
        }
    };
    let p = mesh.positions();
    assert_eq!(out.positions.len(), p.len());
    assert!(out.positions.iter().flatten().all(|c| c.is_finite()));
    if !soft {
        for (k, &v) in h.moved.iter().enumerate() {
            assert_eq!(out.positions[v as usize], targets[k], "moved vertex {v}");
        }
    }
    for &v in &h.fixed {
        assert_eq!(out.positions[v as usize], p[v as usize], "fixed vertex {v}");
    }
    if let Some(roi) = &h.roi {
        let mut inside = vec![false; p.len()];
        for &v in roi {
            inside[v as usize] = true;
        }
        for (v, q) in p.iter().enumerate() {
            if !inside[v] {
                assert_eq!(out.positions[v], *q, "vertex {v} outside the ROI moved");
            }
        }
    }
    // Monotone up to rounding: each of the bar's 2E one-ring terms is a squared
    // difference of coordinates as large as `big`, exact only to ~1e-15 big, so
    // changes below 2E (1e-15 big)² are noise.
    let big = out
        .positions
        .iter()
        .chain(p.iter())
        .flatten()
        .fold(0.0f64, |m, c| m.max(c.abs()));
    let terms = 6.0 * mesh.face_count() as f64;
    let noise = terms * (1e-15 * big) * (1e-15 * big);
    for w in out.arap_energy.windows(2) {
        if w[0].is_finite() && w[1].is_finite() {
            assert!(
                w[1] <= w[0] * (1.0 + 1e-9) + noise,
                "ARAP energy rose: {w:?} (noise {noise:e})"
            );
        }
    }
}
