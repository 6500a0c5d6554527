//! Real meshes against the reference figures trimesh 5.2.4 computed for them
//! (`stats.json` beside each set of meshes: an independent implementation).
//! The seven meshes in tests/data always run; the full set in
//! ../shared/data/meshes (or $MORPHWATT_TEST_DATA) runs when present.

use crate::common::{data, rel};
use morphwatt::mesh::{LoadOptions, Mesh};
use serde_json::Value;
use std::path::Path;

fn check_dir(dir: &Path) -> usize {
    let stats: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("stats.json")).expect("stats.json"))
            .expect("stats.json parses");
    let mut checked = 0;
    for (name, s) in stats.as_object().expect("object") {
        if name.starts_with('_') || name.ends_with(".glb") {
            continue;
        }
        let path = dir.join(name);
        let m = Mesh::load(&path, LoadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let v = m.validation();
        let me = m.measures();
        let int = |k: &str| s[k].as_i64().unwrap_or_else(|| panic!("{name}: {k}"));
        let num = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{name}: {k}"));
        assert_eq!(m.face_count() as i64, int("faces"), "{name}: faces");
        // trimesh welds positions equal to 8 decimals and counts the edges of
        // collapsed (repeated-index) triangles; morphwatt welds exactly equal
        // positions and leaves collapsed triangles out of the edge analysis
        // (reporting them as `repeated_index_faces`). The two differ on the dirty
        // Pisa palm only. Its figures under morphwatt's rules were derived
        // independently with a short Python script: read the 12552 float32
        // triangles, weld by a dict of exact (x, y, z) tuples (6147 vertices),
        // drop the 32 triangles with a repeated index, count undirected edges
        // (18778, of which 2 have more than two triangles): chi = 6147 - 18778 + 12520.
        let (welded, nm_edges, euler) = match name.as_str() {
            "softhand_pisa_palm_right.stl" => (6147, 2, -111),
            _ => (
                int("vertices_welded"),
                int("nonmanifold_edges"),
                int("euler"),
            ),
        };
        assert_eq!(m.vertex_count() as i64, welded, "{name}: welded vertices");
        assert_eq!(
            v.watertight,
            s["watertight"].as_bool().unwrap(),
            "{name}: watertight"
        );
        assert_eq!(
            v.consistently_oriented,
            s["winding_consistent"].as_bool().unwrap(),
            "{name}: winding"
        );
        assert_eq!(
            v.boundary_edges as i64,
            int("boundary_edges"),
            "{name}: boundary edges"
        );
        assert_eq!(
            v.non_manifold_edges as i64, nm_edges,
            "{name}: non-manifold edges"
        );
        assert_eq!(v.components as i64, int("bodies"), "{name}: bodies");
        assert_eq!(
            v.euler_characteristic, euler,
            "{name}: Euler characteristic"
        );
        assert!(
            rel(me.area, num("area"), 1e-9),
            "{name}: area {} vs {}",
            me.area,
            num("area")
        );
        // An open mesh has no volume; its "signed volume" depends on the apex of
        // the cones (trimesh takes the origin, morphwatt the AABB centre).
        if v.watertight {
            assert!(
                rel(me.volume, num("volume"), 1e-9),
                "{name}: volume {} vs {}",
                me.volume,
                num("volume")
            );
        }
        let b = &s["bounds"];
        let diag = me.diagonal;
        for k in 0..3 {
            let lo = b[0][k].as_f64().unwrap();
            let hi = b[1][k].as_f64().unwrap();
            assert!(
                (me.aabb.min[k] - lo).abs() <= 1e-12 * diag,
                "{name}: aabb min {k}"
            );
            assert!(
                (me.aabb.max[k] - hi).abs() <= 1e-12 * diag,
                "{name}: aabb max {k}"
            );
        }
        // The OBB encloses the mesh and is never larger than the AABB.
        let aabb_vol: f64 = me.aabb.extent().iter().product();
        assert!(
            me.obb.volume <= aabb_vol * (1.0 + 1e-12),
            "{name}: OBB larger than AABB"
        );
        let ax = me.obb.axes;
        for p in m.positions() {
            for (k, a) in ax.iter().enumerate() {
                let d: f64 = (0..3).map(|i| (p[i] - me.obb.center[i]) * a[i]).sum();
                assert!(
                    d.abs() <= 0.5 * me.obb.extents[k] + 1e-9 * diag,
                    "{name}: point outside OBB"
                );
            }
        }
        checked += 1;
    }
    checked
}

#[test]
fn repository_meshes_match_trimesh() {
    assert_eq!(check_dir(&data::repo("tests/data")), 7);
}

#[test]
fn shared_meshes_match_trimesh() {
    let dir = data::shared_dir();
    if !dir.join("stats.json").exists() {
        eprintln!(
            "note: {} not found; only tests/data was checked",
            dir.display()
        );
        return;
    }
    assert!(check_dir(&dir) >= 13);
}

#[test]
fn keep_vertices_splits_nothing_in_obj_but_keeps_duplicates() {
    // spot.obj-style seams: the welded hand has 1159 vertices; keeping the file's
    // vertices must not split by texture index (the derived OBJ has no UVs, so
    // the count is the same).
    let p = data::mesh("hand_webxr_right.obj");
    let kept = Mesh::load(&p, LoadOptions { weld: false }).unwrap();
    let welded = Mesh::load(&p, LoadOptions::default()).unwrap();
    assert_eq!(kept.vertex_count(), welded.vertex_count());
    assert_eq!(kept.face_count(), 2314);
}
