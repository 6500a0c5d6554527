//! `MwGcodeEstimate`: the time, filament and energy of a G-code file
//! (`energy::gcode`), from C.

use super::args::{arg_optional_str, arg_out, arg_path, arg_ref, nth};
use super::boundary::call;
use super::energy::MwBreakdown;
use super::handle::{release, Handle};
use super::MwStatus;
use crate::energy::gcode::{estimate_file, GcodeEstimate, GcodeOptions};
use std::ffi::c_char;

/// The estimate of one G-code file (opaque). Made by `mw_gcode_estimate`,
/// freed by `mw_gcode_free`. Immutable: may be read from several threads.
pub struct MwGcodeEstimate {
    estimate: GcodeEstimate,
}

/// Totals of an `MwGcodeEstimate`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwGcodeSummary {
    /// Print time without heater waits (moves, dwells, homing), s.
    pub time_s: f64,
    /// Time waiting for heaters (`M109`, `M190`), s.
    pub heat_wait_s: f64,
    /// The slicer's own time estimate, s; NaN when the file has none.
    pub slicer_time_s: f64,
    /// Filament pushed (net positive extrusion), mm.
    pub filament_mm: f64,
    /// Filament mass, g.
    pub mass_g: f64,
    /// Number of layers (for `mw_gcode_layer`).
    pub layers: usize,
    /// Unknown G/M/T commands, counted and skipped.
    pub unknown_words: u64,
    /// Whether the file ended mid-line (that line was dropped or flagged).
    pub truncated: bool,
    /// Energy of the whole file, J at the wall.
    pub energy: MwBreakdown,
}

/// One layer of an `MwGcodeEstimate`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwGcodeLayer {
    /// Layer height, mm (NaN when unknown).
    pub z: f64,
    /// Time of the layer, s.
    pub time_s: f64,
    /// Filament pushed in the layer, mm.
    pub filament_mm: f64,
    /// Energy of the layer, J at the wall.
    pub energy: MwBreakdown,
}

/// Estimate the G-code file at `path` with printer profile `printer` (a
/// built-in name or a JSON file; NULL: "mk3s") and filament `material`
/// (NULL: "pla"); `*out` receives a new handle.
///
/// Errors: `MW_ERR_NULL_POINTER` (path or out NULL), `MW_ERR_IO` (missing or
/// unreadable file), `MW_ERR_PARSE` (malformed or absurd values; the message
/// names the line), `MW_ERR_INVALID_ARGUMENT` (unknown printer or material).
///
/// # Safety
/// `path` (and `printer`, `material` when non-NULL) NUL-terminated strings;
/// `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_gcode_estimate(
    path: *const c_char,
    printer: *const c_char,
    material: *const c_char,
    out: *mut *mut MwGcodeEstimate,
) -> MwStatus {
    call("mw_gcode_estimate", || {
        // SAFETY: checked by the helpers; contract above.
        let path = unsafe { arg_path(path, "path") }?;
        let printer = unsafe { arg_optional_str(printer, "printer") }?.unwrap_or("mk3s");
        let material = unsafe { arg_optional_str(material, "material") }?.unwrap_or("pla");
        let out = unsafe { arg_out(out, "out") }?;
        let opts = GcodeOptions::named(printer, material)?;
        let estimate = estimate_file(&path, &opts)?;
        MwGcodeEstimate { estimate }.give(out);
        Ok(())
    })
}

/// Totals of `estimate`.
///
/// # Safety
/// `estimate` a live handle, `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_gcode_summary(
    estimate: *const MwGcodeEstimate,
    out: *mut MwGcodeSummary,
) -> MwStatus {
    call("mw_gcode_summary", || {
        // SAFETY: checked by the helpers; contract above.
        let e = &unsafe { arg_ref(estimate, "estimate") }?.estimate;
        unsafe { arg_out(out, "out") }?.put(MwGcodeSummary {
            time_s: e.time_s,
            heat_wait_s: e.heat_wait_s,
            slicer_time_s: e.slicer_time_s.unwrap_or(f64::NAN),
            filament_mm: e.filament_mm,
            mass_g: e.mass_g,
            layers: e.layers.len(),
            unknown_words: e.unknown_words,
            truncated: e.truncated,
            energy: MwBreakdown::from(&e.energy),
        });
        Ok(())
    })
}

/// Layer `index` (0-based, below `MwGcodeSummary.layers`) of `estimate`.
///
/// Errors: `MW_ERR_NULL_POINTER`; `MW_ERR_INVALID_ARGUMENT` for an index out
/// of range (the message gives the range).
///
/// # Safety
/// `estimate` a live handle, `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_gcode_layer(
    estimate: *const MwGcodeEstimate,
    index: usize,
    out: *mut MwGcodeLayer,
) -> MwStatus {
    call("mw_gcode_layer", || {
        // SAFETY: checked by the helpers; contract above.
        let e = &unsafe { arg_ref(estimate, "estimate") }?.estimate;
        let out = unsafe { arg_out(out, "out") }?;
        let l = nth(&e.layers, index, "layer")?;
        out.put(MwGcodeLayer {
            z: l.z,
            time_s: l.time_s,
            filament_mm: l.filament_mm,
            energy: MwBreakdown::from(&l.energy),
        });
        Ok(())
    })
}

/// Release an estimate (NULL is a no-op).
///
/// # Safety
/// `estimate` NULL or a handle not yet freed.
#[no_mangle]
pub unsafe extern "C" fn mw_gcode_free(estimate: *mut MwGcodeEstimate) {
    // SAFETY: contract above.
    unsafe { release("mw_gcode_free", estimate) }
}
