//! `MwSlices`: a mesh sliced into layers of oriented loops (Eq 30-31), their
//! Layer Customised Masks and their infill toolpaths, from C.

use super::args::{
    arg_buf, arg_enum, arg_optional_out, arg_out, arg_ref, copy_out, nth, out_of_range,
};
use super::boundary::call;
use super::cenum::c_enum;
use super::handle::{release, Handle};
use super::mesh::MwMesh;
use super::MwStatus;
use crate::error::Error;
use crate::slice::infill::{toolpaths, InfillSettings, LayerPaths, Pattern};
use crate::slice::mask::{self, MaskMode};
use crate::slice::{slice, Heights, SliceSettings, Slices};

/// `MwSliceSettings.heights`: how layer thicknesses are chosen.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwHeights {
    /// Every layer `layer_height` thick.
    MW_HEIGHTS_UNIFORM = 0,
    /// Thickness from the surface slope within `[min_height, max_height]`
    /// for the cusp tolerance `cusp`.
    MW_HEIGHTS_ADAPTIVE = 1,
}
c_enum!(MwHeights {
    MW_HEIGHTS_UNIFORM,
    MW_HEIGHTS_ADAPTIVE
});

/// `mw_slices_mask` frame: the box whose square a mask covers.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwMaskFrameKind {
    /// The model's XY box, the same for every layer.
    MW_MASK_FRAME_MODEL = 0,
    /// The layer's own XY box.
    MW_MASK_FRAME_LAYER = 1,
}
c_enum!(MwMaskFrameKind {
    MW_MASK_FRAME_MODEL,
    MW_MASK_FRAME_LAYER
});

/// `mw_slices_mask` mode: what a pixel holds.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwMaskMode {
    /// Each pixel's covered area fraction in [0, 1].
    MW_MASK_COVERAGE = 0,
    /// 1 where the pixel centre is inside, else 0.
    MW_MASK_BINARY = 1,
}
c_enum!(MwMaskMode {
    MW_MASK_COVERAGE,
    MW_MASK_BINARY
});

/// How `mw_slice` chooses layers. All lengths in mesh units (mm).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwSliceSettings {
    /// An `MwHeights` value.
    pub heights: u32,
    /// Uniform layer height d (> 0, at most the model's height).
    pub layer_height: f64,
    /// Adaptive: thinnest layer d_min (> 0).
    pub min_height: f64,
    /// Adaptive: thickest layer d_max (>= d_min).
    pub max_height: f64,
    /// Adaptive: cusp-height tolerance c (> 0); d_min is a good default.
    pub cusp: f64,
}

/// A sliced mesh (opaque). Made by `mw_slice`, freed by `mw_slices_free`.
/// Immutable: may be read from several threads at once.
pub struct MwSlices {
    slices: Slices,
    model_box: ([f64; 2], [f64; 2]),
}

/// Totals of an `MwSlices`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwSlicesSummary {
    /// Number of layers.
    pub layers: usize,
    /// Closed loops over all layers.
    pub loops: usize,
    /// Chains that did not close (0 for a closed manifold mesh).
    pub open_chains: usize,
    /// Lowest z of the mesh (mm).
    pub zmin: f64,
    /// Highest z of the mesh (mm).
    pub zmax: f64,
    /// The model's XY box, min corner (mm): the frame of model-frame masks.
    pub xy_min: [f64; 2],
    /// The model's XY box, max corner (mm).
    pub xy_max: [f64; 2],
}

/// One layer of an `MwSlices`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwLayerInfo {
    /// Height of the cutting plane, mid-layer (mm).
    pub z: f64,
    /// Layer thickness (mm).
    pub thickness: f64,
    /// Normalised height (z - zmin) / (zmax - zmin), Eq 30.
    pub h_n: f64,
    /// Section area: the sum of the loops' signed areas, Eq 31 (mm^2).
    pub area: f64,
    /// Closed loops.
    pub loops: usize,
    /// Of which holes (clockwise).
    pub holes: usize,
    /// Open chains in this layer.
    pub open_chains: usize,
    /// Points over all loops.
    pub points: usize,
}

/// One loop of a layer.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwLoopInfo {
    /// Vertices (the first is not repeated).
    pub points: usize,
    /// Signed area (mm^2): positive counter-clockwise outer, negative hole.
    pub area: f64,
    /// Number of other loops of the layer that contain it.
    pub depth: usize,
}

/// Where a mask lies: pixel (i, j) (row i from the top, column j) covers
/// x in [x0 + j p, x0 + (j+1) p], y in [y1 - (i+1) p, y1 - i p], y1 = y0 + n p.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwMaskFrame {
    /// Lower-left corner (x0, y0) of the square frame (mm).
    pub origin: [f64; 2],
    /// Pixel side p (mm).
    pub pixel: f64,
}

fn settings_of(s: &MwSliceSettings) -> Result<SliceSettings, Error> {
    Ok(SliceSettings {
        heights: match arg_enum(s.heights, "settings.heights")? {
            MwHeights::MW_HEIGHTS_UNIFORM => Heights::Uniform(s.layer_height),
            MwHeights::MW_HEIGHTS_ADAPTIVE => Heights::Adaptive {
                min: s.min_height,
                max: s.max_height,
                cusp: s.cusp,
            },
        },
    })
}

/// Write the defaults to `*out`: uniform 0.2 mm layers (the print settings'
/// default layer height), and for `MW_HEIGHTS_ADAPTIVE` 0.1 to 0.3 mm with a
/// 0.1 mm cusp tolerance (the thinnest layer: never a worse stair step than
/// uniform 0.1 mm layers). Change `heights` to slice adaptively.
///
/// # Safety
/// `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_slice_settings_default(out: *mut MwSliceSettings) -> MwStatus {
    call("mw_slice_settings_default", || {
        // SAFETY: checked by the helper; contract above.
        unsafe { arg_out(out, "out") }?.put(MwSliceSettings {
            heights: MwHeights::MW_HEIGHTS_UNIFORM as u32,
            layer_height: 0.2,
            min_height: 0.1,
            max_height: 0.3,
            cusp: 0.1,
        });
        Ok(())
    })
}

/// Slice `mesh` into layers; `*out` receives a new handle.
///
/// Errors: `MW_ERR_NULL_POINTER`; `MW_ERR_INVALID_ARGUMENT` for an unknown
/// `heights`, a layer height that is not positive and finite or exceeds the
/// model, d_max < d_min, a flat or empty model, or more than a million layers.
///
/// # Safety
/// `mesh` a live handle, `settings` readable, `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_slice(
    mesh: *const MwMesh,
    settings: *const MwSliceSettings,
    out: *mut *mut MwSlices,
) -> MwStatus {
    call("mw_slice", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let st = settings_of(unsafe { arg_ref(settings, "settings") }?)?;
        let out = unsafe { arg_out(out, "out") }?;
        let slices = slice(&m.mesh, &st)?;
        let model_box = mask::model_box(&slices);
        MwSlices { slices, model_box }.give(out);
        Ok(())
    })
}

/// Totals of `slices`.
///
/// # Safety
/// `slices` a live handle, `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_slices_summary(
    slices: *const MwSlices,
    out: *mut MwSlicesSummary,
) -> MwStatus {
    call("mw_slices_summary", || {
        // SAFETY: checked by the helpers; contract above.
        let h = unsafe { arg_ref(slices, "slices") }?;
        let s = &h.slices;
        unsafe { arg_out(out, "out") }?.put(MwSlicesSummary {
            layers: s.layers.len(),
            loops: s.layers.iter().map(|l| l.loops.len()).sum(),
            open_chains: s.open_chains(),
            zmin: s.zmin,
            zmax: s.zmax,
            xy_min: h.model_box.0,
            xy_max: h.model_box.1,
        });
        Ok(())
    })
}

/// Layer `index` (0 at the bottom) of `slices`.
///
/// Errors: `MW_ERR_INVALID_ARGUMENT` for an index past the last layer.
///
/// # Safety
/// `slices` a live handle, `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_slices_layer(
    slices: *const MwSlices,
    index: usize,
    out: *mut MwLayerInfo,
) -> MwStatus {
    call("mw_slices_layer", || {
        // SAFETY: checked by the helpers; contract above.
        let s = &unsafe { arg_ref(slices, "slices") }?.slices;
        let l = nth(&s.layers, index, "layer")?;
        unsafe { arg_out(out, "out") }?.put(MwLayerInfo {
            z: l.z,
            thickness: l.thickness,
            h_n: l.h_n,
            area: l.area,
            loops: l.loops.len(),
            holes: l.loops.iter().filter(|p| p.depth % 2 == 1).count(),
            open_chains: l.open.len(),
            points: l.loops.iter().map(|p| p.points.len()).sum(),
        });
        Ok(())
    })
}

/// Loop `index` of layer `layer`: its info into `*info` (may be NULL) and its
/// points as x0, y0, x1, y1, ... into `xy` (capacity `len` doubles; 2 per
/// point). Outer loops run counter-clockwise seen from +z, holes clockwise.
///
/// Errors: `MW_ERR_INVALID_ARGUMENT` (no such layer or loop),
/// `MW_ERR_BUFFER_TOO_SMALL` (`*needed`, when not NULL, gets the doubles
/// needed; call with `xy` NULL and `len` 0 to ask).
///
/// # Safety
/// `slices` a live handle; `xy` writable for `len` doubles; `needed`, `info`
/// NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_slices_loop(
    slices: *const MwSlices,
    layer: usize,
    index: usize,
    info: *mut MwLoopInfo,
    xy: *mut f64,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_slices_loop", || {
        // SAFETY: checked by the helpers; contract above.
        let s = &unsafe { arg_ref(slices, "slices") }?.slices;
        let l = nth(&s.layers, layer, "layer")?;
        let p = nth(&l.loops, index, &format!("layer {layer}: loop"))?;
        let info = unsafe { arg_optional_out(info, "info") }?;
        let flat: &[f64] = p.points.as_flattened();
        unsafe { copy_out(flat, xy, len, needed, "xy") }?;
        if let Some(i) = info {
            i.put(MwLoopInfo {
                points: p.points.len(),
                area: p.area,
                depth: p.depth,
            });
        }
        Ok(())
    })
}

/// The `n` x `n` Layer Customised Mask of layer `layer` into `pixels`
/// (capacity `len` floats, row-major, row 0 at the top), and where it lies
/// into `*frame_out` (may be NULL). `frame` is an `MwMaskFrameKind` value:
/// `MW_MASK_FRAME_MODEL` (the model's XY box, the same for every layer) or
/// `MW_MASK_FRAME_LAYER`; the frame is the square centred on that box with
/// the box's longer side. `mode` is an `MwMaskMode` value: `MW_MASK_COVERAGE`
/// (exact area fraction; the pixels times the pixel area sum to the layer's
/// area up to rounding) or `MW_MASK_BINARY`.
///
/// Errors: `MW_ERR_INVALID_ARGUMENT` (no such layer, `n` is 0 or above 16384,
/// unknown frame or mode), `MW_ERR_BUFFER_TOO_SMALL` (`*needed` = n * n).
///
/// # Safety
/// `slices` a live handle; `pixels` writable for `len` floats; `needed`,
/// `frame_out` NULL or writable.
#[no_mangle]
#[must_use]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn mw_slices_mask(
    slices: *const MwSlices,
    layer: usize,
    n: usize,
    frame: u32,
    mode: u32,
    pixels: *mut f32,
    len: usize,
    needed: *mut usize,
    frame_out: *mut MwMaskFrame,
) -> MwStatus {
    call("mw_slices_mask", || {
        // SAFETY: checked by the helpers; contract above.
        let h = unsafe { arg_ref(slices, "slices") }?;
        let l = nth(&h.slices.layers, layer, "layer")?;
        let bounds = match arg_enum(frame, "mask frame")? {
            MwMaskFrameKind::MW_MASK_FRAME_MODEL => h.model_box,
            MwMaskFrameKind::MW_MASK_FRAME_LAYER => mask::layer_box(l),
        };
        let mode = match arg_enum(mode, "mask mode")? {
            MwMaskMode::MW_MASK_COVERAGE => MaskMode::Coverage,
            MwMaskMode::MW_MASK_BINARY => MaskMode::Binary,
        };
        let frame_out = unsafe { arg_optional_out(frame_out, "frame_out") }?;
        // Size check before the work.
        if n == 0 || n > mask::MAX_RESOLUTION {
            return Err(Error::InvalidArgument(format!(
                "mask resolution {n} must be 1 to {}",
                mask::MAX_RESOLUTION
            )));
        }
        let buf = unsafe { arg_buf(pixels, len, needed, n * n, "pixels") }?;
        let m = mask::rasterize_in(l, n, bounds, mode)?;
        buf.fill(&m.pixels)?;
        if let Some(f) = frame_out {
            f.put(MwMaskFrame {
                origin: m.origin,
                pixel: m.pixel,
            });
        }
        Ok(())
    })
}

/// Free a handle from `mw_slice`. NULL is ignored.
///
/// # Safety
/// `slices` NULL or a handle not yet freed.
#[no_mangle]
pub unsafe extern "C" fn mw_slices_free(slices: *mut MwSlices) {
    // SAFETY: contract above.
    unsafe { release("mw_slices_free", slices) }
}

/// `MwInfillSettings.pattern`: the infill's line families.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwInfillPattern {
    /// One family of parallel lines.
    MW_INFILL_LINES = 0,
    /// Two families at 0 and 90 degrees.
    MW_INFILL_GRID = 1,
    /// Three families at 0, 60, 120 degrees through common points.
    MW_INFILL_TRIANGLES = 2,
    /// Three families forming hexagons and triangles.
    MW_INFILL_TRIHEXAGON = 3,
}
c_enum!(MwInfillPattern {
    MW_INFILL_LINES,
    MW_INFILL_GRID,
    MW_INFILL_TRIANGLES,
    MW_INFILL_TRIHEXAGON
});

/// Settings of `mw_slices_toolpaths`. Lengths in mesh units (mm).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MwInfillSettings {
    /// An `MwInfillPattern` value.
    pub pattern: u32,
    /// Infill density in (0, 1] (a fraction, not percent). Each line family
    /// is spaced k w / density apart, k the number of families (as Cura does).
    pub density: f64,
    /// Direction of the first line family (degrees from +x).
    pub angle_deg: f64,
    /// Extrusion line width w (> 0).
    pub line_width: f64,
    /// Perimeter shells, the first offset w/2 inside the layer's region.
    pub perimeters: usize,
}

/// Per-layer toolpaths of an `MwSlices` (opaque). Made by
/// `mw_slices_toolpaths`, freed by `mw_toolpaths_free`. Immutable: may be
/// read from several threads at once.
pub struct MwToolpaths {
    layers: Vec<LayerPaths>,
    spacing: f64,
}

/// Totals of an `MwToolpaths`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwToolpathsSummary {
    /// Layers (as in the slices).
    pub layers: usize,
    /// L_T summed over layers: perimeters plus infill (mm).
    pub extrusion_length: f64,
    /// Infill alone (mm).
    pub infill_length: f64,
    /// Travel between paths within layers (mm).
    pub travel_length: f64,
    /// n_point summed over layers.
    pub turning_points: usize,
    /// Line spacing of each family (mm).
    pub spacing: f64,
}

/// The toolpaths of one layer.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwLayerToolpaths {
    /// L_T: extruded length, perimeters plus infill (mm).
    pub extrusion_length: f64,
    /// Infill alone (mm).
    pub infill_length: f64,
    /// Sum of the jumps between consecutive paths (mm).
    pub travel_length: f64,
    /// n_point: vertices of the layer's whole toolpath where the heading turns.
    pub turning_points: usize,
    /// Perimeter paths (closed: the first point repeated at the end); they
    /// come first in print order.
    pub perimeters: usize,
    /// Infill segments (two points each), after the perimeters.
    pub infill: usize,
}

/// The core settings of a C `MwInfillSettings` (the pattern code checked;
/// the lines pass through the origin, as C has no field for it).
pub(crate) fn infill_of(c: &MwInfillSettings) -> Result<InfillSettings, Error> {
    Ok(InfillSettings {
        pattern: match arg_enum(c.pattern, "settings.pattern")? {
            MwInfillPattern::MW_INFILL_LINES => Pattern::Lines,
            MwInfillPattern::MW_INFILL_GRID => Pattern::Grid,
            MwInfillPattern::MW_INFILL_TRIANGLES => Pattern::Triangles,
            MwInfillPattern::MW_INFILL_TRIHEXAGON => Pattern::Trihexagon,
        },
        density: c.density,
        angle_deg: c.angle_deg,
        line_width: c.line_width,
        perimeters: c.perimeters,
        origin: [0.0, 0.0],
    })
}

/// The C form of `InfillSettings::default()`.
pub(crate) fn infill_default() -> MwInfillSettings {
    infill_to_c(&InfillSettings::default())
}

/// The C form of `d`.
pub(crate) fn infill_to_c(d: &InfillSettings) -> MwInfillSettings {
    MwInfillSettings {
        pattern: match d.pattern {
            Pattern::Lines => MwInfillPattern::MW_INFILL_LINES,
            Pattern::Grid => MwInfillPattern::MW_INFILL_GRID,
            Pattern::Triangles => MwInfillPattern::MW_INFILL_TRIANGLES,
            Pattern::Trihexagon => MwInfillPattern::MW_INFILL_TRIHEXAGON,
        } as u32,
        density: d.density,
        angle_deg: d.angle_deg,
        line_width: d.line_width,
        perimeters: d.perimeters,
    }
}

/// Write the defaults (triangles at 20 %, angle 0, 0.4 mm lines, 2
/// perimeters) to `*out`.
///
/// # Safety
/// `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_infill_settings_default(out: *mut MwInfillSettings) -> MwStatus {
    call("mw_infill_settings_default", || {
        // SAFETY: checked by the helper; contract above.
        unsafe { arg_out(out, "out") }?.put(infill_default());
        Ok(())
    })
}

/// Perimeters and infill of every layer of `slices` under `settings` (NULL:
/// the defaults) into `*out`.
///
/// Errors: `MW_ERR_NULL_POINTER`; `MW_ERR_INVALID_ARGUMENT` (unknown pattern,
/// density not in (0, 1], a non-finite angle, a line width that is not
/// positive, too many perimeters or pattern lines; the message names the
/// field and, for a layer's failure, the layer).
///
/// # Safety
/// `slices` a live handle; `settings` NULL or readable; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_slices_toolpaths(
    slices: *const MwSlices,
    settings: *const MwInfillSettings,
    out: *mut *mut MwToolpaths,
) -> MwStatus {
    call("mw_slices_toolpaths", || {
        // SAFETY: checked by the helpers; contract above.
        let s = &unsafe { arg_ref(slices, "slices") }?.slices;
        let st = if settings.is_null() {
            InfillSettings::default()
        } else {
            infill_of(unsafe { arg_ref(settings, "settings") }?)?
        };
        let out = unsafe { arg_out(out, "out") }?;
        let layers = toolpaths(s, &st)?;
        MwToolpaths {
            layers,
            spacing: st.spacing(),
        }
        .give(out);
        Ok(())
    })
}

/// Totals of `toolpaths`.
///
/// # Safety
/// `toolpaths` a live handle, `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_toolpaths_summary(
    toolpaths: *const MwToolpaths,
    out: *mut MwToolpathsSummary,
) -> MwStatus {
    call("mw_toolpaths_summary", || {
        // SAFETY: checked by the helpers; contract above.
        let t = unsafe { arg_ref(toolpaths, "toolpaths") }?;
        let mut s = MwToolpathsSummary {
            layers: t.layers.len(),
            spacing: t.spacing,
            ..MwToolpathsSummary::default()
        };
        for l in &t.layers {
            s.extrusion_length += l.extrusion_length;
            s.infill_length += l.infill_length;
            s.travel_length += l.travel_length;
            s.turning_points += l.turning_points;
        }
        unsafe { arg_out(out, "out") }?.put(s);
        Ok(())
    })
}

/// The toolpaths of layer `layer`.
///
/// Errors: `MW_ERR_INVALID_ARGUMENT` for a layer past the last.
///
/// # Safety
/// `toolpaths` a live handle, `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_toolpaths_layer(
    toolpaths: *const MwToolpaths,
    layer: usize,
    out: *mut MwLayerToolpaths,
) -> MwStatus {
    call("mw_toolpaths_layer", || {
        // SAFETY: checked by the helpers; contract above.
        let t = unsafe { arg_ref(toolpaths, "toolpaths") }?;
        let l = nth(&t.layers, layer, "layer")?;
        unsafe { arg_out(out, "out") }?.put(MwLayerToolpaths {
            extrusion_length: l.extrusion_length,
            infill_length: l.infill_length,
            travel_length: l.travel_length,
            turning_points: l.turning_points,
            perimeters: l.perimeters.len(),
            infill: l.infill.len(),
        });
        Ok(())
    })
}

/// Path `index` of layer `layer` in print order (perimeters first, then the
/// infill segments) as x0, y0, x1, y1, ... into `xy` (capacity `len` doubles).
///
/// Errors: `MW_ERR_INVALID_ARGUMENT` (no such layer or path),
/// `MW_ERR_BUFFER_TOO_SMALL` (`*needed`, when not NULL, gets the doubles needed).
///
/// # Safety
/// `toolpaths` a live handle; `xy` writable for `len` doubles; `needed` NULL or
/// writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_toolpaths_path(
    toolpaths: *const MwToolpaths,
    layer: usize,
    index: usize,
    xy: *mut f64,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_toolpaths_path", || {
        // SAFETY: checked by the helpers; contract above.
        let t = unsafe { arg_ref(toolpaths, "toolpaths") }?;
        let l = nth(&t.layers, layer, "layer")?;
        // Print order: the perimeters, then the infill segments.
        let (np, count) = (l.perimeters.len(), l.perimeters.len() + l.infill.len());
        let p = l
            .perimeters
            .get(index)
            .or_else(|| l.infill.get(index - np))
            .ok_or_else(|| out_of_range(&format!("layer {layer}: path"), index, count))?;
        unsafe { copy_out(p.as_flattened(), xy, len, needed, "xy") }
    })
}

/// Free a handle from `mw_slices_toolpaths`. NULL is ignored.
///
/// # Safety
/// `toolpaths` NULL or a handle not yet freed.
#[no_mangle]
pub unsafe extern "C" fn mw_toolpaths_free(toolpaths: *mut MwToolpaths) {
    // SAFETY: contract above.
    unsafe { release("mw_toolpaths_free", toolpaths) }
}
