//! `MwSupports`: vertical support columns under a mesh's overhangs (paper Fig 8b,
//! section 5.2), from C.

use super::args::{arg_out, arg_ref, copy_out};
use super::boundary::call;
use super::handle::{release, Handle};
use super::mesh::MwMesh;
use super::MwStatus;
use crate::slice::support::{supports, SupportSettings, Supports};

/// Settings of `mw_supports`. Lengths in mesh units (mm), angles in degrees.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MwSupportSettings {
    /// A facet overhangs when its surface angle from vertical exceeds this
    /// (0 < threshold < 90; 45 by default): -n_z > sin(threshold).
    pub threshold_deg: f64,
    /// Whether `bed_z` is used; otherwise the bed is at the model's lowest z.
    pub has_bed_z: bool,
    /// Height of the bed.
    pub bed_z: f64,
}

/// Statistics of the column lengths along z (all 0 without columns).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwLengthStats {
    /// Shortest column.
    pub min: f64,
    /// Longest column.
    pub max: f64,
    /// Mean length.
    pub mean: f64,
    /// Median (the mean of the two middle lengths for an even count).
    pub median: f64,
    /// Total length.
    pub sum: f64,
}

/// Totals of an `MwSupports`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwSupportSummary {
    /// Columns: one per overhanging facet.
    pub count: usize,
    /// Columns that reach the bed.
    pub bottom: usize,
    /// Columns that land on the model.
    pub non_bottom: usize,
    /// Their lengths.
    pub length: MwLengthStats,
    /// The bed height used.
    pub bed_z: f64,
}

/// One support column.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwSupportColumn {
    /// Top: the overhanging facet's centroid (x, y, z).
    pub top: [f64; 3],
    /// z where the column ends (the bed, or the model below).
    pub bottom_z: f64,
    /// The overhanging facet's index.
    pub face: u32,
    /// True when the column reaches the bed.
    pub on_bed: bool,
}

/// Support columns of a mesh (opaque). Made by `mw_supports`, freed by
/// `mw_supports_free`. Immutable: may be read from several threads at once.
pub struct MwSupports {
    supports: Supports,
    columns: Vec<MwSupportColumn>,
}

/// Write the defaults (threshold 45 degrees, bed at the model's lowest z) to
/// `*out`.
///
/// # Safety
/// `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_support_settings_default(out: *mut MwSupportSettings) -> MwStatus {
    call("mw_support_settings_default", || {
        let d = SupportSettings::default();
        // SAFETY: checked by the helper; contract above.
        unsafe { arg_out(out, "out") }?.put(MwSupportSettings {
            threshold_deg: d.threshold_deg,
            has_bed_z: d.bed_z.is_some(),
            bed_z: d.bed_z.unwrap_or(0.0),
        });
        Ok(())
    })
}

/// Support columns of `mesh` (closed or open, consistently oriented; an inward
/// mesh is flipped) under `settings` (NULL: the defaults) into `*out`.
///
/// Errors: `MW_ERR_NULL_POINTER`; `MW_ERR_INVALID_ARGUMENT` (threshold not in
/// (0, 90), a non-finite bed, an empty mesh); `MW_ERR_INVALID_MESH`
/// (inconsistently oriented faces).
///
/// # Safety
/// `mesh` a live handle; `settings` NULL or readable; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_supports(
    mesh: *const MwMesh,
    settings: *const MwSupportSettings,
    out: *mut *mut MwSupports,
) -> MwStatus {
    call("mw_supports", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let st = if settings.is_null() {
            SupportSettings::default()
        } else {
            let s = unsafe { arg_ref(settings, "settings") }?;
            SupportSettings {
                threshold_deg: s.threshold_deg,
                bed_z: s.has_bed_z.then_some(s.bed_z),
            }
        };
        let out = unsafe { arg_out(out, "out") }?;
        let supports = supports(&m.mesh, &st)?;
        let columns = supports
            .columns
            .iter()
            .map(|c| MwSupportColumn {
                top: c.top,
                bottom_z: c.bottom_z,
                face: c.face,
                on_bed: c.on_bed,
            })
            .collect();
        MwSupports { supports, columns }.give(out);
        Ok(())
    })
}

/// Totals of `supports`: counts and length statistics (as the paper's
/// section 5.2 reports them).
///
/// # Safety
/// `supports` a live handle, `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_supports_summary(
    supports: *const MwSupports,
    out: *mut MwSupportSummary,
) -> MwStatus {
    call("mw_supports_summary", || {
        // SAFETY: checked by the helpers; contract above.
        let s = &unsafe { arg_ref(supports, "supports") }?.supports;
        let l = &s.length;
        unsafe { arg_out(out, "out") }?.put(MwSupportSummary {
            count: s.count,
            bottom: s.bottom,
            non_bottom: s.non_bottom,
            length: MwLengthStats {
                min: l.min,
                max: l.max,
                mean: l.mean,
                median: l.median,
                sum: l.sum,
            },
            bed_z: s.bed_z,
        });
        Ok(())
    })
}

/// Copy the columns into `buf` (capacity `len` columns).
///
/// Errors: `MW_ERR_BUFFER_TOO_SMALL` (`*needed`, when not NULL, gets the count).
///
/// # Safety
/// `supports` a live handle; `buf` writable for `len` columns; `needed` NULL or
/// writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_supports_columns(
    supports: *const MwSupports,
    buf: *mut MwSupportColumn,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_supports_columns", || {
        // SAFETY: checked by the helpers; contract above.
        let s = unsafe { arg_ref(supports, "supports") }?;
        unsafe { copy_out(&s.columns, buf, len, needed, "buf") }
    })
}

/// Free a handle from `mw_supports`. NULL is ignored.
///
/// # Safety
/// `supports` NULL or a handle not yet freed.
#[no_mangle]
pub unsafe extern "C" fn mw_supports_free(supports: *mut MwSupports) {
    // SAFETY: contract above.
    unsafe { release("mw_supports_free", supports) }
}
