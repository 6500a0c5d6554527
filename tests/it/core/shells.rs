//! Solid shells (`slice::shells::regions`): which part of each layer is top
//! surface, solid and sparse, against areas worked out by hand from
//! PrusaSlicer 2.5's rule on shapes with straight edges (a stepped block, a
//! square frustum), where every offset is exact.

use morphwatt::mesh::{generate, Mesh};
use morphwatt::slice::infill::InfillSettings;
use morphwatt::slice::shells::{regions, ShellSettings, EXTERNAL_INFILL_MARGIN_MM};
use morphwatt::slice::{signed_area, slice, SliceSettings};

fn area(r: &[Vec<[f64; 2]>]) -> f64 {
    r.iter().map(|c| signed_area(c)).sum()
}

/// 0.4 mm lines at a 0.4 mm spacing, 2 walls: the infill region is the
/// section less 0.8 mm all round.
fn walls() -> InfillSettings {
    InfillSettings {
        line_width: 0.4,
        perimeters: 2,
        ..InfillSettings::default()
    }
}

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() < 1e-3 * b.abs().max(1.0),
        "{what}: {a} vs {b}"
    );
}

#[test]
fn a_top_surface_takes_3_mm_of_the_infill_beside_it() {
    // A 30 x 30 x 2 block with a 12 x 12 x 2 tower on it, 0.2 mm layers:
    // layer 9 (z 1.9) is the block's last. Its top surface, the block's
    // infill region (28.4 mm square) less the tower, grows 3 mm under the
    // tower: only a 6 mm square of the tower's 12 mm footprint stays
    // sparse, on layer 9 and on the two below it (3 top layers); layer 6
    // is all sparse. The 36 mm^2 island is under the 70 mm^2 small-region
    // limit but stays sparse: PrusaSlicer tests the islands before the
    // growth (the footprint, 144 mm^2, then).
    let (mut p, mut f) = generate::cuboid([30.0, 30.0, 2.0], [0.0, 0.0, 1.0]).into_parts();
    let (q, g) = generate::cuboid([12.0, 12.0, 2.0], [0.0, 0.0, 3.0]).into_parts();
    let n = p.len() as u32;
    p.extend(q);
    f.extend(g.iter().map(|t| t.map(|i| i + n)));
    let mesh = Mesh::new(p, f).unwrap();
    let slices = slice(&mesh, &SliceSettings::uniform(0.2)).unwrap();
    assert_eq!(slices.layers.len(), 20);
    let r = regions(&slices, &walls(), 0.4, &ShellSettings::prusa()).unwrap();
    let infill = 28.4 * 28.4;
    let hole = (12.0 - 2.0 * EXTERNAL_INFILL_MARGIN_MM).powi(2);
    close(area(&r[9].top), infill - hole, "layer 9 top");
    close(area(&r[9].solid), 0.0, "layer 9 solid");
    close(area(&r[9].sparse), hole, "layer 9 sparse");
    for k in [7, 8] {
        close(area(&r[k].top), 0.0, &format!("layer {k} top"));
        close(
            area(&r[k].solid),
            infill - hole,
            &format!("layer {k} solid"),
        );
        close(area(&r[k].sparse), hole, &format!("layer {k} sparse"));
    }
    for (k, l) in r.iter().enumerate().take(7).skip(3) {
        close(area(&l.solid) + area(&l.top), 0.0, &format!("layer {k}"));
        close(area(&l.sparse), infill, &format!("layer {k} sparse"));
    }
    // The tower: sparse (a 10.4 mm square) up to its own top shells.
    for (k, l) in r.iter().enumerate().take(17).skip(10) {
        close(area(&l.sparse), 10.4 * 10.4, &format!("layer {k} sparse"));
    }
}

#[test]
fn a_slope_gets_a_band_of_solid_where_its_shadow_is_narrow() {
    // A square frustum, half-side h(z) = 15 - 2.5 z from z 0 to 4: each
    // 0.2 mm layer is 0.5 mm smaller all round. A layer's own top ring (0.5
    // mm) stays in its walls (0.8 mm), so no top surface grows; but the ring
    // of layer k+1, from h_k - 1 to h_k - 0.5, overlaps the infill region of
    // layer k (edge h_k - 0.8) by 0.2 mm, and that of layer k+2 lies inside
    // it (h_k - 1.5 to h_k - 1). Each is narrower than 6 w = 2.4 mm, so each
    // grows by 3 w = 1.2 mm: layer k is solid from h_k - 2.7 to its infill
    // edge, sparse inside. (The old rule, the infill not under the section 3
    // layers up, gave only h_k - 1.5 to h_k - 0.8.)
    let mesh = Mesh::new(
        vec![
            [-15.0, -15.0, 0.0],
            [15.0, -15.0, 0.0],
            [15.0, 15.0, 0.0],
            [-15.0, 15.0, 0.0],
            [-5.0, -5.0, 4.0],
            [5.0, -5.0, 4.0],
            [5.0, 5.0, 4.0],
            [-5.0, 5.0, 4.0],
        ],
        vec![
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ],
    )
    .unwrap();
    assert!(mesh.validation().problems().is_empty());
    let slices = slice(&mesh, &SliceSettings::uniform(0.2)).unwrap();
    assert_eq!(slices.layers.len(), 20);
    let shells = ShellSettings {
        solid_below_area_mm2: 0.0,
        ..ShellSettings::prusa()
    };
    let r = regions(&slices, &walls(), 0.4, &shells).unwrap();
    for (k, l) in r.iter().enumerate().take(17).skip(3) {
        let h = 15.0 - 2.5 * slices.layers[k].z;
        let (edge, band) = (2.0 * (h - 0.8), 2.0 * (h - 2.7));
        close(area(&l.top), 0.0, &format!("layer {k} top"));
        close(
            area(&l.solid),
            edge * edge - band * band,
            &format!("layer {k} solid"),
        );
        close(area(&l.sparse), band * band, &format!("layer {k} sparse"));
    }
    // The first 3 layers are solid (bottom shells), the last is top surface
    // and the two under it solid.
    for k in [0, 1, 2, 17, 18] {
        close(area(&r[k].sparse), 0.0, &format!("layer {k} sparse"));
    }
    close(area(&r[19].solid) + area(&r[19].sparse), 0.0, "layer 19");
}
