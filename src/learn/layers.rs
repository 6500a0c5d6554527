//! What the network sees of a layer (paper section 4.1-4.2): its layer
//! customised mask (LCM, Fig 9) and its scalars.
//!
//! * The mask: the layer's coverage (each pixel the fraction of its area
//!   inside the section, `slice::mask`'s coverage mode) times 255, rounded,
//!   as u8, over a square of a fixed side in mm ([`Frame`]) centred on the
//!   part's x-y bounding box. The side is the data set's, not the part's, so
//!   a pixel is the same area in every pose and a larger section lights more
//!   pixels. What lies outside the square is cut off (the scalars keep the
//!   exact area).
//! * The scalars ([`SCALARS`], in this order): the cutting plane's height z
//!   (mm), the layer thickness (mm), h_n (Eq 30), the part's height (mm),
//!   the section's area (Eq 31, mm^2), its contours' length (mm) and count,
//!   the area not covered by the layer the top shell counts up from it and
//!   not standing on the one the bottom shell counts down (`A_k \ A_{k+n}`
//!   and `A_k \ A_{k-n}`, mm^2: where the slicer lays solid infill), 1 on
//!   the first layer, the nozzle set-point at the layer (K), the set-point
//!   gradient (K/mm) and the speed factor.

use crate::energy::model::PrintSettings;
use crate::learn::family::Draw;
use crate::mesh::Mesh;
use crate::slice::mask::{self, MaskMode};
use crate::slice::{polygon, signed_area, Slices};
use crate::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The scalars of a layer, in the order [`inputs`] writes them.
pub const SCALARS: [&str; 14] = [
    "z_mm",
    "thickness_mm",
    "h_n",
    "height_mm",
    "area_mm2",
    "perimeter_mm",
    "loops",
    "exposed_top_mm2",
    "exposed_bottom_mm2",
    "first_layer",
    "nozzle_temp_k",
    "temp_gradient_k_mm",
    "speed_factor",
    "layer_height_mm",
];

/// The number of scalars a layer has.
pub const SCALAR_COUNT: usize = SCALARS.len();

/// The square a mask spans: `side_mm` on a side, `resolution` pixels a
/// side, centred on the part's x-y bounding box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Pixels a side (1 to `slice::mask::MAX_RESOLUTION`).
    pub resolution: usize,
    /// Side of the square, mm.
    pub side_mm: f64,
}

impl Frame {
    /// The default frame for poses of `rest` (mm): 32 pixels (as the
    /// paper's Fig 9) over 1.1 times the longest side of its bounding box,
    /// rounded up to 5 mm, which a pose of the hand in any orientation
    /// keeps inside unless it spreads wider than it is long.
    pub fn for_rest(rest: &Mesh) -> Result<Frame> {
        let e = rest.measures().aabb.extent();
        let longest = e[0].max(e[1]).max(e[2]);
        if !(longest.is_finite() && longest > 0.0) {
            return Err(Error::InvalidMesh(
                "the rest mesh has no extent to frame its masks by".into(),
            ));
        }
        Ok(Frame {
            resolution: 32,
            side_mm: (1.1 * longest / 5.0).ceil() * 5.0,
        })
    }

    /// Check the resolution and a finite side above 0.
    pub fn validate(&self) -> Result<()> {
        mask::check_n(self.resolution).map_err(|e| match e {
            Error::InvalidArgument(m) => Error::setting("resolution", m),
            other => other,
        })?;
        if !(self.side_mm.is_finite() && self.side_mm > 0.0) {
            return Err(Error::setting(
                "side_mm",
                format!(
                    "a mask frame of {} mm must be finite and above 0",
                    self.side_mm
                ),
            ));
        }
        Ok(())
    }
}

/// The inputs of every layer of a part.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerInputs {
    /// Layers, bottom to top.
    pub layers: usize,
    /// The frame of the masks.
    pub frame: Frame,
    /// Masks, `layers x resolution x resolution`, row-major, row 0 at the
    /// top (+y up), 0 outside to 255 inside.
    pub masks: Vec<u8>,
    /// Scalars, `layers x SCALAR_COUNT`, in [`SCALARS`]' order.
    pub scalars: Vec<f32>,
    /// The largest area of a section outside the frame, mm^2 (0 when every
    /// section fits).
    pub clipped_mm2: f64,
}

/// Solid layers a shell of `count` layers and `min_mm` least thickness
/// takes at thickness `d` mm.
fn shell_layers(count: usize, min_mm: f64, d: f64) -> usize {
    let by_thickness = if min_mm > 0.0 && d > 0.0 {
        (min_mm / d - 1e-9).ceil() as usize
    } else {
        0
    };
    count.max(by_thickness)
}

/// The inputs of every layer of `slices` (a part sliced at the settings'
/// layer height `settings` with its draw `draw`), masks in `frame`.
///
/// Errors: an invalid frame (named `resolution` or `side_mm`).
pub fn inputs(
    slices: &Slices,
    settings: &PrintSettings,
    draw: &Draw,
    frame: &Frame,
) -> Result<LayerInputs> {
    frame.validate()?;
    let n = frame.resolution;
    let (lo, hi) = mask::model_box(slices);
    let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    let pixel = frame.side_mm / n as f64;
    let origin = [
        centre[0] - 0.5 * frame.side_mm,
        centre[1] - 0.5 * frame.side_mm,
    ];
    let regions: Vec<Vec<Vec<[f64; 2]>>> = slices
        .layers
        .iter()
        .map(|l| l.loops.iter().map(|p| p.points.clone()).collect())
        .collect();
    let d = settings.layer_height_mm;
    let sh = &settings.shells;
    let up = shell_layers(sh.top_layers, sh.top_min_thickness_mm, d);
    let down = shell_layers(sh.bottom_layers, sh.bottom_min_thickness_mm, d);
    let area = |r: &[Vec<[f64; 2]>]| r.iter().map(|p| signed_area(p)).sum::<f64>().max(0.0);
    let count = slices.layers.len();
    let height = slices.zmax - slices.zmin;
    let per_layer: Vec<(Vec<u8>, Vec<f32>, f64)> = slices
        .layers
        .par_iter()
        .enumerate()
        .map(|(k, layer)| {
            let m = mask::rasterize(layer, n, origin, pixel, MaskMode::Coverage)?;
            let clipped = (layer.area - m.area()).max(0.0);
            let pixels = m.pixels.iter().map(|&v| mask::gray_level(v)).collect();
            // The section less the layer `j`, or all of it past the end.
            let exposed = |other: Option<usize>| match other {
                Some(j) => area(&polygon::difference(&regions[k], &regions[j])),
                None => layer.area.max(0.0),
            };
            let top = if up == 0 {
                0.0
            } else {
                exposed(Some(k + up).filter(|&j| j < count))
            };
            let bottom = if down == 0 {
                0.0
            } else {
                exposed(k.checked_sub(down))
            };
            let perimeter: f64 = layer
                .loops
                .iter()
                .map(|p| {
                    let q = &p.points;
                    (0..q.len())
                        .map(|i| {
                            let (a, b) = (q[i], q[(i + 1) % q.len()]);
                            (b[0] - a[0]).hypot(b[1] - a[1])
                        })
                        .sum::<f64>()
                })
                .sum();
            let set_point = draw.nozzle_temp_k + draw.temp_gradient_k_mm * (layer.z - slices.zmin);
            let s = [
                layer.z,
                layer.thickness,
                layer.h_n,
                height,
                layer.area,
                perimeter,
                layer.loops.len() as f64,
                top,
                bottom,
                if k == 0 { 1.0 } else { 0.0 },
                set_point,
                draw.temp_gradient_k_mm,
                draw.speed_factor,
                draw.layer_height_mm,
            ];
            Ok((pixels, s.map(|v| v as f32).to_vec(), clipped))
        })
        .collect::<Result<_>>()?;
    let mut out = LayerInputs {
        layers: count,
        frame: *frame,
        masks: Vec::with_capacity(count * n * n),
        scalars: Vec::with_capacity(count * SCALAR_COUNT),
        clipped_mm2: 0.0,
    };
    for (m, s, c) in per_layer {
        out.masks.extend(m);
        out.scalars.extend(s);
        out.clipped_mm2 = out.clipped_mm2.max(c);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::material;
    use crate::mesh::generate;
    use crate::slice::{slice, SliceSettings};

    fn settings(d: f64) -> PrintSettings {
        let mut s = PrintSettings::for_material(&material::resolve("tpu").unwrap());
        s.layer_height_mm = d;
        s
    }

    #[test]
    fn a_box_lights_its_area_and_its_shells() {
        // A 20 x 10 x 4 mm box at 0.2 mm: 20 layers; 3 top and 3 bottom
        // solid layers, so the exposed areas are the whole section there.
        let m = generate::cuboid([20.0, 10.0, 4.0], [0.0, 0.0, 2.0]);
        let s = settings(0.2);
        let sl = slice(&m, &SliceSettings::uniform(0.2)).unwrap();
        let frame = Frame {
            resolution: 40,
            side_mm: 40.0,
        };
        let d = Draw::of(&s);
        let x = inputs(&sl, &s, &d, &frame).unwrap();
        assert_eq!(x.layers, 20);
        assert_eq!(x.masks.len(), 20 * 40 * 40);
        assert_eq!(x.clipped_mm2, 0.0);
        let col = |name: &str| SCALARS.iter().position(|n| *n == name).unwrap();
        for k in 0..20 {
            let row = &x.scalars[k * SCALAR_COUNT..(k + 1) * SCALAR_COUNT];
            // 1 mm pixels: the mask's sum is the area, 200 mm^2.
            let lit: f64 = x.masks[k * 1600..(k + 1) * 1600]
                .iter()
                .map(|&v| v as f64 / 255.0)
                .sum();
            assert!((lit - 200.0).abs() < 1e-6, "{lit}");
            assert!((row[col("area_mm2")] - 200.0).abs() < 1e-3);
            assert!((row[col("perimeter_mm")] - 60.0).abs() < 1e-3);
            let top = row[col("exposed_top_mm2")];
            let bottom = row[col("exposed_bottom_mm2")];
            assert!(
                (top - if k >= 17 { 200.0 } else { 0.0 }).abs() < 1e-2,
                "{k} {top}"
            );
            assert!(
                (bottom - if k < 3 { 200.0 } else { 0.0 }).abs() < 1e-2,
                "{k} {bottom}"
            );
            assert_eq!(row[col("first_layer")], if k == 0 { 1.0 } else { 0.0 });
        }
        // The frame is centred: the box covers columns 10..30, rows 15..25.
        assert_eq!(x.masks[20 * 40 + 10], 255);
        assert_eq!(x.masks[20 * 40 + 9], 0);
        assert_eq!(x.masks[14 * 40 + 20], 0);
    }

    #[test]
    fn a_step_exposes_its_ledge_and_the_set_point_follows_the_gradient() {
        // A 20 x 20 base 2 mm high under a 10 x 10 tower: the base's top
        // layers expose the ledge, 400 - 100 mm^2.
        let base = generate::cuboid([20.0, 20.0, 2.0], [0.0, 0.0, 1.0]);
        let tower = generate::cuboid([10.0, 10.0, 2.0], [0.0, 0.0, 3.0]);
        let m = crate::mesh::Mesh::new(
            base.positions()
                .iter()
                .chain(tower.positions())
                .copied()
                .collect(),
            base.faces()
                .iter()
                .copied()
                .chain(
                    tower
                        .faces()
                        .iter()
                        .map(|f| f.map(|v| v + base.positions().len() as u32)),
                )
                .collect(),
        )
        .unwrap();
        let mut s = settings(0.25);
        s.shells.top_layers = 2;
        let sl = slice(&m, &SliceSettings::uniform(0.25)).unwrap();
        let d = Draw {
            temp_gradient_k_mm: 0.5,
            ..Draw::of(&s)
        };
        let x = inputs(
            &sl,
            &s,
            &d,
            &Frame {
                resolution: 8,
                side_mm: 30.0,
            },
        )
        .unwrap();
        let col = |name: &str| SCALARS.iter().position(|n| *n == name).unwrap();
        let row = |k: usize| &x.scalars[k * SCALAR_COUNT..(k + 1) * SCALAR_COUNT];
        // Layers 0..8 are the base, the tower 8..16; 2 top layers.
        assert!((row(6)[col("exposed_top_mm2")] - 300.0).abs() < 0.1);
        assert!((row(5)[col("exposed_top_mm2")]).abs() < 0.1);
        let z = row(6)[col("z_mm")] as f64;
        let t = s.nozzle_temp_k + 0.5 * (z - sl.zmin);
        assert!((row(6)[col("nozzle_temp_k")] as f64 - t).abs() < 1e-3);
    }

    #[test]
    fn what_leaves_the_frame_is_counted_and_bad_frames_are_named() {
        let m = generate::cuboid([20.0, 10.0, 1.0], [0.0, 0.0, 0.5]);
        let s = settings(0.2);
        let sl = slice(&m, &SliceSettings::uniform(0.2)).unwrap();
        let d = Draw::of(&s);
        // A 10 mm square keeps 10 x 10 of the 20 x 10 section.
        let x = inputs(
            &sl,
            &s,
            &d,
            &Frame {
                resolution: 10,
                side_mm: 10.0,
            },
        )
        .unwrap();
        assert!((x.clipped_mm2 - 100.0).abs() < 1e-6);
        for (f, name) in [
            (
                Frame {
                    resolution: 0,
                    side_mm: 10.0,
                },
                "resolution",
            ),
            (
                Frame {
                    resolution: 8,
                    side_mm: f64::NAN,
                },
                "side_mm",
            ),
        ] {
            assert_eq!(
                inputs(&sl, &s, &d, &f).unwrap_err().setting_name(),
                Some(name)
            );
        }
    }
}
