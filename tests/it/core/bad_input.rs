//! Every malformed input named in the Foundation issue gives a clear error that
//! names the file and the line or byte offset, never a panic.

use morphwatt::error::{Error, Location};
use morphwatt::mesh::{generate, Format, LoadOptions, Mesh};
use std::path::{Path, PathBuf};

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn load(p: &Path) -> Error {
    match Mesh::load(p, LoadOptions::default()) {
        Ok(m) => panic!(
            "{} loaded ({} faces) but should fail",
            p.display(),
            m.face_count()
        ),
        Err(e) => e,
    }
}

/// The error is a parse error at `want`, and its message names the file.
fn assert_parse_at(e: &Error, p: &Path, want: Location, needle: &str) {
    let msg = e.to_string();
    match e {
        Error::Parse { location, .. } => assert_eq!(*location, want, "{msg}"),
        other => panic!("expected a parse error, got {other:?}"),
    }
    assert!(
        msg.contains(&p.display().to_string()),
        "message does not name the file: {msg}"
    );
    assert!(msg.contains(needle), "message lacks `{needle}`: {msg}");
}

fn binary_stl(tris: &[[[f32; 3]; 3]], claimed: Option<u32>) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&claimed.unwrap_or(tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend_from_slice(&[0u8; 12]);
        for v in t {
            for x in v {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}

const TRI: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

#[test]
fn empty_file() {
    let d = tempfile::tempdir().unwrap();
    for name in ["empty.stl", "empty.obj", "empty.off", "empty"] {
        let p = write(d.path(), name, b"");
        assert_parse_at(&load(&p), &p, Location::Whole, "empty");
    }
}

#[test]
fn directory_and_missing_paths_are_io_errors() {
    let d = tempfile::tempdir().unwrap();
    let e = load(d.path());
    assert!(matches!(e, Error::Io { .. }), "{e:?}");
    assert!(e.to_string().contains("directory"), "{e}");
    let missing = d.path().join("nope.stl");
    let e = load(&missing);
    assert!(
        matches!(e, Error::Io { .. }) && e.to_string().contains("nope.stl"),
        "{e}"
    );
}

#[test]
fn truncated_binary_stl() {
    let d = tempfile::tempdir().unwrap();
    let full = binary_stl(&[TRI, TRI], None);
    // Cut in the middle of the second record: the header promises 2 triangles.
    let p = write(d.path(), "cut.stl", &full[..full.len() - 20]);
    assert_parse_at(&load(&p), &p, Location::Byte(80), "truncated");
    // Shorter than the header.
    let p = write(d.path(), "tiny.stl", &full[..40]);
    assert_parse_at(&load(&p), &p, Location::Byte(40), "84-byte header");
}

#[test]
fn binary_stl_count_disagrees_with_size() {
    let d = tempfile::tempdir().unwrap();
    // Claims 1 triangle but holds 3 records.
    let p = write(
        d.path(),
        "count.stl",
        &binary_stl(&[TRI, TRI, TRI], Some(1)),
    );
    assert_parse_at(&load(&p), &p, Location::Byte(80), "1 triangles");
}

#[test]
fn binary_stl_with_solid_header_is_still_binary() {
    // Many exporters start the binary header with "solid": the size rule wins.
    let d = tempfile::tempdir().unwrap();
    let mut b = binary_stl(&[TRI], None);
    b[..11].copy_from_slice(b"solid fake ");
    let p = write(d.path(), "solid.stl", &b);
    let m = Mesh::load(&p, LoadOptions::default()).unwrap();
    assert_eq!((m.vertex_count(), m.face_count()), (3, 1));
}

#[test]
fn non_finite_coordinates_in_every_format() {
    let d = tempfile::tempdir().unwrap();
    let mut t = TRI;
    t[1][2] = f32::NAN;
    let p = write(d.path(), "nan.stl", &binary_stl(&[TRI, t], None));
    // Record 1 starts at 84 + 50; its second vertex's z is at +12 +12 +8.
    assert_parse_at(
        &load(&p),
        &p,
        Location::Byte(84 + 50 + 12 + 12 + 8),
        "non-finite",
    );

    let ascii = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 inf\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
    let p = write(d.path(), "inf.stl", ascii.as_bytes());
    assert_parse_at(&load(&p), &p, Location::Line(5), "non-finite");

    let obj = "v 0 0 0\nv 1 0 0\nv 0 NaN 0\nf 1 2 3\n";
    let p = write(d.path(), "nan.obj", obj.as_bytes());
    assert_parse_at(&load(&p), &p, Location::Line(3), "non-finite");

    let off = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 -inf 0\n3 0 1 2\n";
    let p = write(d.path(), "inf.off", off.as_bytes());
    assert_parse_at(&load(&p), &p, Location::Line(5), "non-finite");
}

#[test]
fn ascii_stl_broken_facet() {
    let d = tempfile::tempdir().unwrap();
    let cases = [
        // missing `outer`
        ("solid t\nfacet normal 0 0 1\n loop\n", 3, "expected `outer`"),
        // only two vertices before endloop
        ("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\n", 6, "expected `vertex`"),
        // a coordinate that is not a number
        ("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zero\n", 4, "expected a number"),
        // file ends inside a facet
        ("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n", 4, "file ends inside a facet"),
        // no endsolid
        ("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n", 8, "endsolid"),
    ];
    for (i, (text, line, needle)) in cases.iter().enumerate() {
        let p = write(d.path(), &format!("broken{i}.stl"), text.as_bytes());
        assert_parse_at(&load(&p), &p, Location::Line(*line), needle);
    }
}

#[test]
fn obj_out_of_range_and_zero_index() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "range.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\n",
    );
    assert_parse_at(&load(&p), &p, Location::Line(5), "out of range");
    let p = write(
        d.path(),
        "zero.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
    );
    assert_parse_at(&load(&p), &p, Location::Line(4), "index 0");
    let p = write(
        d.path(),
        "neg.obj",
        b"v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n",
    );
    assert_parse_at(&load(&p), &p, Location::Line(3), "out of range");
    let p = write(
        d.path(),
        "word.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n",
    );
    assert_parse_at(&load(&p), &p, Location::Line(4), "bad face index");
    let p = write(d.path(), "short.obj", b"v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_parse_at(&load(&p), &p, Location::Line(1), "bad vertex");
}

#[test]
fn obj_negative_indices_and_uv_seams_are_fine() {
    let d = tempfile::tempdir().unwrap();
    // A quad with texture and normal indices, given twice with different UVs:
    // positions are shared, so welding and keeping both give 4 vertices.
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n\
               f 1/1/1 2/2/1 3/3/1\nf -4/1/1 -2/3/1 -1/2/1\n";
    let p = write(d.path(), "quad.obj", obj.as_bytes());
    for weld in [true, false] {
        let m = Mesh::load(&p, LoadOptions { weld }).unwrap();
        assert_eq!((m.vertex_count(), m.face_count()), (4, 2));
        assert!((m.measures().area - 1.0).abs() < 1e-15);
    }
}

#[test]
fn off_wrong_counts() {
    let d = tempfile::tempdir().unwrap();
    // Header says 4 vertices, file has 3 and a face.
    let p = write(
        d.path(),
        "few.off",
        b"OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    );
    assert_parse_at(&load(&p), &p, Location::Line(6), "header says 1");
    // Header says 1 face, file has 2.
    let p = write(
        d.path(),
        "more.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n",
    );
    assert_parse_at(&load(&p), &p, Location::Line(7), "wrong counts");
    // Header says 2 faces, file ends after 1.
    let p = write(
        d.path(),
        "end.off",
        b"OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    );
    assert_parse_at(&load(&p), &p, Location::Line(6), "header says 2");
    // Counts that no file of this size could hold (no huge allocation).
    let p = write(d.path(), "huge.off", b"OFF\n99999999999 1 0\n0 0 0\n");
    assert_parse_at(&load(&p), &p, Location::Line(2), "vertex count");
    // Index out of range.
    let p = write(
        d.path(),
        "idx.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
    );
    assert_parse_at(&load(&p), &p, Location::Line(6), "out of range");
    // Counts on the header line, comments and a polygon are fine.
    let p = write(
        d.path(),
        "ok.off",
        b"OFF 4 1 0 # square\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3 255 0 0\n",
    );
    let m = Mesh::load(&p, LoadOptions::default()).unwrap();
    assert_eq!(m.face_count(), 2);
}

#[test]
fn unknown_content_is_unsupported() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "x.bin", &[1, 2, 3, 0, 5, 6, 7]);
    assert!(matches!(load(&p), Error::UnsupportedFormat { .. }));
}

#[test]
fn a_failed_save_leaves_the_old_file_alone() {
    let d = tempfile::tempdir().unwrap();
    let target = d.path().join("keep.obj");
    let m = generate::cuboid([1.0, 2.0, 3.0], [0.0; 3]);
    m.save(&target, None).unwrap();
    let before = std::fs::read(&target).unwrap();
    // Unknown extension: refused before anything is written.
    assert!(matches!(
        m.save(d.path().join("x.xyz"), None),
        Err(Error::UnsupportedFormat { .. })
    ));
    // Saving onto a directory fails and leaves no temporary file behind.
    let sub = d.path().join("sub.stl");
    std::fs::create_dir(&sub).unwrap();
    assert!(matches!(
        m.save(&sub, Some(Format::Stl)),
        Err(Error::Io { .. })
    ));
    let names: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    assert_eq!(std::fs::read(&target).unwrap(), before);
}

#[test]
fn round_trips_keep_the_mesh() {
    let d = tempfile::tempdir().unwrap();
    let m = generate::torus(30.0, 10.0, 48, 24);
    // OBJ and OFF keep the vertex array itself; STL has no shared vertices, so
    // its welded vertices come in first-use order: compare corner positions.
    for (name, fmt, indexed, exact) in [
        ("t.obj", Format::Obj, true, true),
        ("t.off", Format::Off, true, true),
        ("t_ascii.stl", Format::StlAscii, false, true),
        ("t.stl", Format::Stl, false, false),
    ] {
        let p = d.path().join(name);
        m.save(&p, Some(fmt)).unwrap();
        let r = Mesh::load(&p, LoadOptions::default()).unwrap();
        assert_eq!(
            (r.vertex_count(), r.face_count()),
            (m.vertex_count(), m.face_count()),
            "{name}"
        );
        if indexed {
            assert!(
                r.faces() == m.faces(),
                "{name}: faces, vertex order and orientation kept"
            );
            assert!(
                r.positions() == m.positions(),
                "{name}: shortest round-trip decimals"
            );
        }
        for (fr, fm) in r.faces().iter().zip(m.faces()) {
            for k in 0..3 {
                let (a, b) = (r.positions()[fr[k] as usize], m.positions()[fm[k] as usize]);
                for c in 0..3 {
                    let want = if exact { b[c] } else { b[c] as f32 as f64 };
                    assert_eq!(a[c], want, "{name}: corner position");
                }
            }
        }
    }
}

#[test]
fn comment_before_off_header_and_utf8_bom_are_accepted() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "c.off",
        b"# made by hand\nOFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    );
    assert_eq!(
        Mesh::load(&p, LoadOptions::default()).unwrap().face_count(),
        1
    );
    // With a BOM, the first `v` line must not be lost (negative indices would
    // then silently pick other vertices).
    let p = write(
        d.path(),
        "bom.obj",
        "\u{feff}v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf -1 -2 -3\n".as_bytes(),
    );
    let m = Mesh::load(&p, LoadOptions::default()).unwrap();
    assert_eq!(m.vertex_count(), 3);
    assert_eq!(m.positions()[0], [1.0, 0.0, 0.0]);
    let p = write(
        d.path(),
        "bom.off",
        "\u{feff}OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n".as_bytes(),
    );
    assert_eq!(
        Mesh::load(&p, LoadOptions::default()).unwrap().face_count(),
        1
    );
}

#[test]
fn binary_stl_refuses_coordinates_float32_cannot_hold() {
    let d = tempfile::tempdir().unwrap();
    let m = Mesh::new(
        vec![[1e39, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let e = m
        .save(d.path().join("big.stl"), Some(Format::Stl))
        .unwrap_err();
    assert!(e.to_string().contains("float32"), "{e}");
    assert!(
        std::fs::read_dir(d.path()).unwrap().next().is_none(),
        "nothing left behind"
    );
    // OBJ keeps them exactly.
    m.save(d.path().join("big.obj"), None).unwrap();
    let r = Mesh::load(d.path().join("big.obj"), LoadOptions::default()).unwrap();
    assert_eq!(r.positions()[0][0], 1e39);
}

// ---- issue 15's bad input: whole-file readers, overflow, printer sizes ----

use morphwatt::energy::{material, printer};
use morphwatt::grasp::kinematics::Chain;
use morphwatt::grasp::rig::Rig;

/// A JSON loader by path, its result dropped.
type Loader = fn(&Path) -> Result<(), Error>;

/// Every JSON loader, by path.
fn json_loaders() -> Vec<(&'static str, Loader)> {
    vec![
        ("rig", |p| Rig::load(p).map(drop)),
        ("DH chain", |p| Chain::load(p).map(drop)),
        ("material", |p| {
            material::resolve(p.to_str().unwrap()).map(drop)
        }),
        ("printer", |p| {
            printer::resolve(p.to_str().unwrap()).map(drop)
        }),
        ("material list", |p| material::load_file(p).map(drop)),
    ]
}

#[test]
fn json_loaders_refuse_devices_and_symlinks_to_them_without_reading() {
    let d = tempfile::tempdir().unwrap();
    let link = d.path().join("endless.json");
    std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
    for (what, load) in json_loaders() {
        // A directory given to a name-or-path lookup (material, printer) is
        // taken for a name: only the path loaders see it as a directory.
        let dir = !matches!(what, "material" | "printer");
        let paths: Vec<&Path> = if dir {
            vec![&link, d.path()]
        } else {
            vec![&link]
        };
        for p in paths {
            // /dev/zero read whole would never end: a quick error is the check.
            let e = load(p).unwrap_err();
            assert!(
                matches!(e, Error::Io { .. }),
                "{what} {}: {e:?}",
                p.display()
            );
            let msg = e.to_string();
            assert!(
                msg.contains("not a regular file") || msg.contains("directory"),
                "{what}: {msg}"
            );
        }
    }
    // Named directly (not *.json) a device is no file to read: it is looked
    // up as a name and refused as unknown, still without reading it.
    let e = material::resolve("/dev/zero").unwrap_err();
    assert!(matches!(e, Error::InvalidArgument(_)), "{e:?}");
}

#[test]
fn json_loaders_bound_what_they_read() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("huge.json");
    // 65 MiB of spaces: valid JSON whitespace, over the 64 MiB bound.
    let f = std::fs::File::create(&p).unwrap();
    f.set_len(65 << 20).unwrap();
    drop(f);
    for (what, load) in json_loaders() {
        let e = load(&p).unwrap_err();
        assert!(matches!(e, Error::Io { .. }), "{what}: {e:?}");
        assert!(e.to_string().contains("byte limit"), "{what}: {e}");
    }
}

#[test]
fn invalid_utf8_in_json_is_a_parse_error_at_its_line() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "bad.json", b"{\n  \"name\": \"caf\xe9\"\n}\n");
    for (what, load) in json_loaders() {
        let e = load(&p).unwrap_err();
        assert_parse_at(&e, &p, Location::Line(2), "invalid UTF-8 at byte 16");
        assert!(!what.is_empty());
    }
}

/// A closed tetrahedron scaled by `s`.
fn tetra(s: f64) -> Mesh {
    Mesh::new(
        vec![[0.0, 0.0, 0.0], [s, 0.0, 0.0], [0.0, s, 0.0], [0.0, 0.0, s]],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
    .unwrap()
}

#[test]
fn measures_that_overflow_are_errors_not_infinities() {
    // Volume s^3/6 and area (3 + sqrt 3) s^2 / 2, exactly, where f64 holds them.
    let m = tetra(1e50).measures().checked().unwrap();
    assert!(
        (m.volume / (1e150 / 6.0) - 1.0).abs() < 1e-12,
        "{}",
        m.volume
    );
    assert!((m.area / ((3.0 + 3f64.sqrt()) / 2.0 * 1e100) - 1.0).abs() < 1e-12);
    assert!(tetra(1e50).validation().checked().is_ok());
    // 1e200: the area (1e400) and volume (1e600) are past f64.
    let big = tetra(1e200);
    let raw = big.measures();
    assert!(
        !raw.area.is_finite(),
        "the unchecked value overflows: {}",
        raw.area
    );
    for e in [
        big.measures().checked().unwrap_err(),
        big.validation().checked().map(drop).unwrap_err(),
    ] {
        assert!(matches!(e, Error::InvalidMesh(_)), "{e:?}");
        assert!(e.to_string().contains("overflows"), "{e}");
    }
    // 1e100: the volume (s^3) fits, the area's squared cross products and
    // the centroid's moments (s^4) do not.
    let e = tetra(1e100).measures().checked().unwrap_err();
    assert!(e.to_string().contains("area overflows"), "{e}");
    let v = tetra(1e100).validation().checked().unwrap().signed_volume;
    assert!((v / (1e300 / 6.0) - 1.0).abs() < 1e-12, "{v}");
}

#[test]
fn melting_energy_that_overflows_is_an_error() {
    let pla = material::lookup("pla").unwrap();
    let ok = material::melting_energy(&pla, 1000.0, 483.15, 295.15).unwrap();
    assert_eq!(ok, material::melting_energy_j(&pla, 1000.0, 483.15, 295.15));
    let e = material::melting_energy(&pla, 1e308, 483.15, 295.15).unwrap_err();
    assert!(
        matches!(e, Error::InvalidArgument(_)) && e.to_string().contains("overflows"),
        "{e}"
    );
    for (v, melt, amb) in [
        (-1.0, 483.15, 295.15),
        (1.0, 0.0, 295.15),
        (1.0, 200.0, 295.15),
    ] {
        assert!(matches!(
            material::melting_energy(&pla, v, melt, amb),
            Err(Error::InvalidArgument(_))
        ));
    }
}

#[test]
fn a_printer_bed_must_have_positive_finite_sizes() {
    let mut p = printer::lookup("mk3s").unwrap();
    p.validate().unwrap();
    for bad in [
        [-250.0, 210.0],
        [250.0, 0.0],
        [f64::NAN, 210.0],
        [250.0, f64::INFINITY],
    ] {
        p.bed_size_mm = bad;
        let e = p.validate().unwrap_err();
        assert!(e.to_string().contains("bed_size_mm"), "{bad:?}: {e}");
        if bad.iter().all(|v| v.is_finite()) {
            let text = serde_json::to_string(&p).unwrap();
            let e = printer::Printer::from_json(&text, "p.json").unwrap_err();
            assert!(matches!(e, Error::InvalidArgument(_)), "{e:?}");
        }
    }
}

#[test]
fn scaling_a_mesh_scales_its_measures_and_refuses_bad_factors() {
    // A 1 x 2 x 3 box times 10: volume times 10^3, area times 10^2.
    let m = generate::cuboid([1.0, 2.0, 3.0], [0.0; 3]);
    let big = m.clone().scaled(10.0).unwrap();
    let (v, a) = (big.measures().volume, big.measures().area);
    assert!((v - 6000.0).abs() < 1e-9, "{v}");
    assert!((a - 2200.0).abs() < 1e-9, "{a}");
    assert_eq!(m.clone().scaled(1.0).unwrap(), m);
    for s in [0.0, -2.0, f64::NAN, f64::INFINITY] {
        let e = m.clone().scaled(s).unwrap_err();
        assert!(matches!(e, Error::InvalidSetting { .. }), "{s}: {e}");
        assert!(e.to_string().contains("scale"), "{e}");
    }
    // A factor that overflows a coordinate: refused, not an infinite mesh.
    let e = m.clone().scaled(1.5e308).unwrap_err();
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    // OpenSCAD's STL holds float32: a finite f64 beyond it is refused there.
    let e = morphwatt::scad::scaled(&m, 1e39).unwrap_err();
    assert!(e.to_string().contains("float32"), "{e}");
}
