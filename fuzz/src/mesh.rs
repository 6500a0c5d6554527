//! The mesh-loader targets (`fuzz_stl_binary`, `fuzz_stl_ascii`,
//! `fuzz_obj`, `fuzz_off`, `fuzz_any`): the `(bytes, hint)` cases built from
//! the fuzzer's input, and the invariants of a loaded mesh (indices in range,
//! finite coordinates, validation and measures run, the oriented box encloses
//! every vertex) or of a parse error (its location inside the input).

use morphwatt::error::{Error, Location};
use morphwatt::mesh::{Format, LoadOptions, Mesh};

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
