//! Fig 9 convolution features and the Eq 4 per-layer geometric error, against
//! closed forms: kernel responses to constant masks and steps, pooling that
//! keeps the masked area, and the Hausdorff distance of translated and scaled
//! sections.

use morphwatt::mesh::{generate, Mesh};
use morphwatt::slice::deviation::layer_deviation;
use morphwatt::slice::features::{convolve, features, pool, KERNELS};
use morphwatt::slice::mask::{masks, Mask, MaskFrame, MaskMode};
use morphwatt::slice::{slice, SliceSettings};

fn kernel(name: &str) -> [[f32; 3]; 3] {
    KERNELS.iter().find(|k| k.0 == name).unwrap().1
}

fn mask_of(n: usize, f: impl Fn(usize, usize) -> f32) -> Mask {
    Mask {
        n,
        pixels: (0..n * n).map(|k| f(k / n, k % n)).collect(),
        origin: [0.0, 0.0],
        pixel: 0.5,
    }
}

#[test]
fn derivative_kernels_vanish_on_constants_and_linear_ramps() {
    let n = 12;
    let ones = mask_of(n, |_, _| 1.0);
    // A ramp in x: value = column.
    let ramp = mask_of(n, |_, j| j as f32);
    for name in ["sobel_x", "sobel_y", "laplacian"] {
        let c = convolve(&ones.pixels, n, &kernel(name));
        for i in 1..n - 1 {
            for j in 1..n - 1 {
                assert_eq!(c[i * n + j], 0.0, "{name} at {i},{j}");
            }
        }
    }
    // d/dx of the ramp: the Sobel weights (1 + 2 + 1) times the step 2.
    let c = convolve(&ramp.pixels, n, &kernel("sobel_x"));
    let l = convolve(&ramp.pixels, n, &kernel("laplacian"));
    for i in 1..n - 1 {
        for j in 1..n - 1 {
            assert_eq!(c[i * n + j], 8.0);
            assert_eq!(l[i * n + j], 0.0);
        }
    }
    // The blur of a constant is the constant inside.
    let s = convolve(&ones.pixels, n, &kernel("smooth"));
    assert!(s[n + 1..2 * n - 1].iter().all(|&v| (v - 1.0).abs() < 1e-6));
    // Corner with zero padding keeps (4 + 2 + 2 + 1) / 16 of it.
    assert!((s[0] - 9.0 / 16.0).abs() < 1e-6);
}

#[test]
fn a_step_gives_the_documented_edge_responses() {
    // Right half 1: a step in +x between columns 5 and 6; top half 1: a step
    // in +y (rows run down).
    let n = 12;
    let right = mask_of(n, |_, j| if j >= 6 { 1.0 } else { 0.0 });
    let sx = convolve(&right.pixels, n, &kernel("sobel_x"));
    let sy = convolve(&right.pixels, n, &kernel("sobel_y"));
    let lap = convolve(&right.pixels, n, &kernel("laplacian"));
    for i in 1..n - 1 {
        for j in 0..n - 1 {
            let want = if j == 5 || j == 6 { 4.0 } else { 0.0 };
            assert_eq!(sx[i * n + j], want, "sobel_x at {i},{j}");
            assert_eq!(sy[i * n + j], 0.0);
            let want = match j {
                5 => 1.0,
                6 => -1.0,
                _ => 0.0,
            };
            assert_eq!(lap[i * n + j], want);
        }
    }
    let top = mask_of(n, |i, _| if i < 6 { 1.0 } else { 0.0 });
    let sy = convolve(&top.pixels, n, &kernel("sobel_y"));
    assert_eq!(sy[5 * n + 4], 4.0);
    assert_eq!(sy[6 * n + 4], 4.0);
    assert_eq!(sy[3 * n + 4], 0.0);
}

#[test]
fn pooling_keeps_the_masked_area_at_every_scale() {
    // Real masks: a torus layer, 37 x 37 (odd, so pooling pads).
    let m = generate::torus(20.0, 6.0, 96, 48);
    let s = slice(&m, &SliceSettings::uniform(1.0)).unwrap();
    let ms = masks(&s, 37, MaskFrame::Model, MaskMode::Coverage).unwrap();
    let mid = &ms[ms.len() / 2];
    let f = features(mid, 4).unwrap();
    assert_eq!(
        f.scales.iter().map(|s| s.n).collect::<Vec<_>>(),
        vec![37, 19, 10, 5]
    );
    let area = mid.area();
    assert!(area > 0.0);
    for sc in &f.scales {
        let a: f64 = sc.pooled.iter().map(|&v| v as f64).sum::<f64>() * sc.pixel * sc.pixel;
        assert!(
            (a - area).abs() < 1e-5 * area,
            "scale n={}: {a} vs {area}",
            sc.n
        );
        assert_eq!(sc.maps.len(), KERNELS.len());
        // The blur keeps the sum when the mask is zero next to the frame edge.
        let blur: f64 = sc.maps[0].iter().map(|&v| v as f64).sum();
        let plain: f64 = sc.pooled.iter().map(|&v| v as f64).sum();
        let edge: f64 = (0..sc.n)
            .flat_map(|k| [k, (sc.n - 1) * sc.n + k, k * sc.n, k * sc.n + sc.n - 1])
            .map(|i| sc.pooled[i] as f64)
            .sum();
        if edge == 0.0 {
            assert!((blur - plain).abs() < 1e-4 * plain);
        }
    }
    assert_eq!(f.summary().len(), 4 * KERNELS.len() * 2);
    // pool by hand: 2 x 2 of ones -> 1; 3 x 3 of ones -> [1, .5; .5, .25].
    assert_eq!(pool(&[1.0; 4], 2), vec![1.0]);
    assert_eq!(pool(&[1.0; 9], 3), vec![1.0, 0.5, 0.5, 0.25]);
    assert!(features(mid, 0).is_err());
    assert!(features(mid, 17)
        .unwrap_err()
        .to_string()
        .contains("scales 17"));
}

fn moved(m: &Mesh, f: impl Fn([f64; 3]) -> [f64; 3]) -> Mesh {
    Mesh::new(
        m.positions().iter().map(|&p| f(p)).collect(),
        m.faces().to_vec(),
    )
    .unwrap()
}

#[test]
fn identical_meshes_have_zero_error_and_a_translation_gives_its_length() {
    let mut b = generate::cuboid([20.0, 10.0, 8.0], [0.0, 0.0, 4.0]);
    b = generate::subdivide(&b);
    let st = SliceSettings::uniform(0.5);
    for l in layer_deviation(&b, &b, &st, None).unwrap() {
        // Samples interpolated along an edge lie on it to rounding.
        assert!(l.error.unwrap() < 1e-12, "{l:?}");
    }
    // Shift in xy by (0.3, 0.4): the Hausdorff distance of a rectangle and its
    // translate is the shift's length (attained at a corner).
    let t = moved(&b, |p| [p[0] + 0.3, p[1] + 0.4, p[2]]);
    let ls = layer_deviation(&b, &t, &st, Some(0.05)).unwrap();
    assert_eq!(ls.len(), 16);
    for l in &ls {
        assert!((l.error.unwrap() - 0.5).abs() < 1e-12, "{:?}", l);
        assert_eq!((l.chains_a, l.chains_b), (1, 1));
    }
    // A shorter part: planes above it have a contour on one side only.
    let short = moved(&b, |p| [p[0], p[1], p[2].min(5.0)]);
    let ls = layer_deviation(&b, &short, &st, None).unwrap();
    for l in &ls {
        if l.z < 5.0 {
            assert!(l.error.unwrap() < 1e-12);
        } else {
            assert_eq!(l.error, None);
        }
    }
}

#[test]
fn scaling_in_xy_gives_the_scale_excess_times_the_largest_radius() {
    // Sections of a sphere are convex polygons around the axis; scaling xy by
    // s moves each by at most (s - 1)|q|, and the farthest vertex by exactly
    // (s - 1) R_max: the Hausdorff distance is (s - 1) R_max.
    let a = generate::uv_sphere(10.0, 24, 48);
    let s = 1.05;
    let b = moved(&a, |p| [s * p[0], s * p[1], p[2]]);
    let st = SliceSettings::uniform(0.7);
    let ls = layer_deviation(&a, &b, &st, Some(1e-3)).unwrap();
    let sa = slice(&a, &st).unwrap();
    for (l, layer) in ls.iter().zip(&sa.layers) {
        let rmax = layer
            .loops
            .iter()
            .flat_map(|p| p.points.iter())
            .map(|q| q[0].hypot(q[1]))
            .fold(0.0, f64::max);
        let want = (s - 1.0) * rmax;
        assert!(
            (l.error.unwrap() - want).abs() < 1e-9 * rmax,
            "z {}: {:?} vs {want}",
            l.z,
            l.error
        );
    }
}

#[test]
fn bad_deviation_input_is_refused() {
    let a = generate::uv_sphere(1.0, 8, 16);
    let st = SliceSettings::uniform(0.1);
    let e = layer_deviation(&a, &a, &st, Some(0.0)).unwrap_err();
    assert!(e.to_string().contains("sampling step"), "{e}");
    let e = layer_deviation(&a, &a, &st, Some(1e-300)).unwrap_err();
    assert!(e.to_string().contains("too fine"), "{e}");
    let e = layer_deviation(&a, &a, &SliceSettings::uniform(-1.0), None).unwrap_err();
    assert!(e.to_string().contains("layer height"), "{e}");
}
