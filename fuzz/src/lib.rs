//! Shared code of the morphwatt fuzz targets.
//!
//! Each target turns the fuzzer's bytes into one or more `(bytes, hint)` cases
//! ([`cases`]) and loads each with `Mesh::from_bytes`, weld on and off
//! ([`check`]). A load may fail, but must not panic, and:
//!
//! * on success: every face index is `< vertex_count`, every coordinate is
//!   finite, and `validation()` and `measures()` run without panicking (and the
//!   validation counts match the mesh); the oriented bounding box has no
//!   negative extent and, for coordinates below 1e100, is finite and encloses
//!   every vertex;
//! * on `Error::Parse`: the location is inside the input (a line number from 1
//!   to the number of lines, a byte offset at most the length).
//!
//! This file has no dependency on libfuzzer: `tests/fuzz_regressions.rs`
//! includes it with `#[path]`, so the regression test replays saved inputs
//! through exactly the same cases and checks.

use morphwatt::error::{Error, Location};
use morphwatt::mesh::{Format, LoadOptions, Mesh};

/// The fuzz targets, in the order the scripts run them.
pub const TARGETS: &[&str] = &[
    "fuzz_stl_binary",
    "fuzz_stl_ascii",
    "fuzz_obj",
    "fuzz_off",
    "fuzz_any",
];

/// Bytes of a binary STL header plus count.
const STL_HEADER: usize = 84;
/// Bytes of a binary STL triangle record.
const STL_RECORD: usize = 50;

/// The `(bytes, hint)` cases target `target` loads for fuzzer input `data`.
///
/// * `fuzz_stl_binary`: the raw bytes (hint STL); the same bytes with the
///   triangle count rewritten to agree with the length (header = first 80 bytes,
///   records = what follows, cut to a multiple of 50), so that mutations reach
///   the record parser instead of the size check; and a "quantised" STL whose
///   coordinates are small integers, one input byte each (9 bytes a triangle),
///   which makes coincident, collinear and coplanar points common: welding,
///   degenerate faces and flat or 1-D convex hulls get exercised.
/// * `fuzz_stl_ascii`: the raw bytes with hint STL and with hint STL-ASCII.
/// * `fuzz_obj`, `fuzz_off`: the raw bytes with that hint.
/// * `fuzz_any`: the raw bytes, no hint.
///
/// # Panics
/// For an unknown target name.
pub fn cases(target: &str, data: &[u8]) -> Vec<(Vec<u8>, Option<Format>)> {
    match target {
        "fuzz_stl_binary" => vec![
            (data.to_vec(), Some(Format::Stl)),
            (consistent_stl(data), Some(Format::Stl)),
            (quantised_stl(data), Some(Format::Stl)),
        ],
        "fuzz_stl_ascii" => vec![
            (data.to_vec(), Some(Format::Stl)),
            (data.to_vec(), Some(Format::StlAscii)),
        ],
        "fuzz_obj" => vec![(data.to_vec(), Some(Format::Obj))],
        "fuzz_off" => vec![(data.to_vec(), Some(Format::Off))],
        "fuzz_any" => vec![(data.to_vec(), None)],
        other => panic!("unknown fuzz target `{other}`"),
    }
}

/// The hint a file saved under `fuzz/regressions/<target>/` is loaded with when
/// replayed raw (the first case of [`cases`]).
pub fn hint_of(target: &str) -> Option<Format> {
    cases(target, &[]).first().and_then(|c| c.1)
}

/// `data` as a binary STL whose count agrees with its length: header = the first
/// 80 bytes (zero-padded), records = the bytes after offset 84 cut to a multiple
/// of 50 (bytes 80..84 are overwritten by the count).
pub fn consistent_stl(data: &[u8]) -> Vec<u8> {
    let mut out = vec![0u8; STL_HEADER];
    let h = data.len().min(80);
    out[..h].copy_from_slice(&data[..h]);
    let body = data.get(STL_HEADER..).unwrap_or(&[]);
    let n = body.len() / STL_RECORD;
    out[80..84].copy_from_slice(&(n as u32).to_le_bytes());
    out.extend_from_slice(&body[..n * STL_RECORD]);
    out
}

/// A binary STL with one triangle per 9 input bytes, each byte one coordinate
/// (`byte as i8` as f32, so -128..=127), zero normals and attribute bytes.
pub fn quantised_stl(data: &[u8]) -> Vec<u8> {
    let n = data.len() / 9;
    let mut out = Vec::with_capacity(STL_HEADER + STL_RECORD * n);
    let mut header = [b' '; 80];
    header[..13].copy_from_slice(b"quantised stl");
    out.extend_from_slice(&header);
    out.extend_from_slice(&(n as u32).to_le_bytes());
    for t in data.chunks_exact(9) {
        out.extend_from_slice(&[0u8; 12]); // normal
        for &b in t {
            out.extend_from_slice(&((b as i8) as f32).to_le_bytes());
        }
        out.extend_from_slice(&[0u8; 2]); // attribute byte count
    }
    out
}

/// Run every case of `target` on `data`, panicking on the first violated
/// invariant (the fuzz targets' body).
pub fn run(target: &str, data: &[u8]) {
    for (bytes, hint) in cases(target, data) {
        check(&bytes, hint);
    }
}

/// Load `bytes` with `hint`, weld on and off, and check the invariants listed in
/// the module docs. Panics on a violation (or lets a panic inside morphwatt
/// through).
pub fn check(bytes: &[u8], hint: Option<Format>) {
    let mut checked: Option<Mesh> = None;
    for weld in [true, false] {
        match Mesh::from_bytes(bytes, hint, LoadOptions { weld }) {
            // Validation and measures are deterministic functions of the mesh:
            // a second load giving the same mesh (STL ignores `weld`; OBJ and OFF
            // without duplicate or unused vertices) need not be measured again.
            Ok(mesh) if checked.as_ref() == Some(&mesh) => {}
            Ok(mesh) => {
                check_mesh(&mesh);
                checked = Some(mesh);
            }
            Err(e) => check_error(bytes, &e),
        }
    }
}

/// The invariants of a loaded mesh, and that validation and measures run.
pub fn check_mesh(mesh: &Mesh) {
    let nv = mesh.vertex_count();
    assert_eq!(nv, mesh.positions().len());
    for (i, f) in mesh.faces().iter().enumerate() {
        for &j in f {
            assert!(
                (j as usize) < nv,
                "face {i} has index {j} >= vertex_count {nv}"
            );
        }
    }
    for (i, p) in mesh.positions().iter().enumerate() {
        assert!(
            p.iter().all(|x| x.is_finite()),
            "vertex {i} is not finite: {p:?}"
        );
    }
    let v = mesh.validation();
    assert_eq!(v.vertices, nv, "validation vertex count");
    assert_eq!(v.faces, mesh.face_count(), "validation face count");
    assert_eq!(v.non_finite_vertices, 0);
    assert_eq!(v.out_of_range_indices, 0);
    let m = mesh.measures();
    // Values may be infinite for huge coordinates; only shape is checked.
    assert!(
        m.obb.extents.iter().all(|e| e.is_nan() || *e >= 0.0),
        "negative OBB extent: {:?}",
        m.obb.extents
    );
    check_obb_encloses(mesh.positions(), &m.obb);
}

/// Below this coordinate size nothing in the OBB search can overflow, so the
/// box must be finite and must enclose every vertex.
const OBB_CHECKED_BELOW: f64 = 1e100;

/// The oriented box encloses every vertex (to a relative 1e-9 of the size of
/// the coordinates), as `mesh::obb` documents.
pub fn check_obb_encloses(positions: &[[f64; 3]], obb: &morphwatt::mesh::Obb) {
    let size = positions
        .iter()
        .flatten()
        .fold(0.0f64, |m, x| m.max(x.abs()));
    if positions.is_empty() || size.is_nan() || size >= OBB_CHECKED_BELOW {
        return;
    }
    let finite = obb
        .center
        .iter()
        .chain(obb.axes.iter().flatten())
        .chain(&obb.extents)
        .all(|x| x.is_finite());
    assert!(
        finite,
        "OBB not finite for coordinates below {size:e}: {obb:?}"
    );
    let tol = 1e-9 * size.max(f64::MIN_POSITIVE);
    for (i, p) in positions.iter().enumerate() {
        for k in 0..3 {
            let a = obb.axes[k];
            let d = a[0] * (p[0] - obb.center[0])
                + a[1] * (p[1] - obb.center[1])
                + a[2] * (p[2] - obb.center[2]);
            assert!(
                d.abs() <= 0.5 * obb.extents[k] + tol,
                "OBB does not enclose vertex {i} {p:?}: {d:e} from the centre along axis {k}, half extent {:e}; {obb:?}",
                0.5 * obb.extents[k]
            );
        }
    }
}

/// A parse error's location must lie inside the input.
pub fn check_error(bytes: &[u8], e: &Error) {
    let text = e.to_string();
    assert!(!text.is_empty());
    if let Error::Parse { location, .. } = e {
        match *location {
            Location::Line(n) => {
                let lines = bytes.iter().filter(|&&b| b == b'\n').count() + 1;
                assert!(
                    n >= 1 && n <= lines,
                    "error at line {n}, input has {lines} lines: {text}"
                );
            }
            Location::Byte(b) => {
                assert!(
                    b <= bytes.len() as u64,
                    "error at byte {b}, input has {} bytes: {text}",
                    bytes.len()
                );
            }
            Location::Whole => {}
        }
    }
}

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
