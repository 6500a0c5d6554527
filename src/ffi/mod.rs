//! The C ABI. All `unsafe` and `extern "C"` code of morphwatt lives here.
//!
//! Conventions (see `docs/c-api.md`):
//! * functions are `mw_*`, types `Mw*`, constants and enum values `MW_*`;
//! * every export runs behind one boundary (`boundary.rs`): a fallible call
//!   returns an [`MwStatus`] (or NULL for a pointer), sets the thread's
//!   message for [`mw_last_error`] on failure and writes no output; a panic
//!   becomes `MW_ERR_INTERNAL` (or the export's documented default);
//! * arguments are checked by the helpers of `args.rs`: pointers for NULL and
//!   alignment, lengths for consistency, enum codes against their values;
//! * counts and defaults come back through an out-pointer with a status;
//!   copy-out buffers are pointer + capacity (in elements) + an optional
//!   `needed` that receives the size;
//! * handles (`handle.rs`) are made by `mw_*_load` / `_new` / `_from_*` and
//!   released with `mw_*_free`. `MwMorpher` and `MwPoser` are mutated by the
//!   calls that take them non-`const` (solves, posing): one thread at a time
//!   each. Every other handle is immutable once made and may be read from
//!   several threads at once. Freeing a handle while another thread uses it
//!   is the caller's bug.

mod args;
mod boundary;
mod cenum;
mod handle;

mod energy;
mod gcode;
mod integrate;
mod kinematics;
mod mesh;
mod morph;
mod mvee;
mod png;
mod print;
mod rig;
mod slice;
mod status;
mod support;

pub use energy::*;
pub use gcode::*;
pub use integrate::*;
pub use kinematics::*;
pub use mesh::*;
pub use morph::*;
pub use mvee::*;
pub use png::*;
pub use print::{MwBackend, MwPrintSettings, MwShellSettings, MwSpeeds};
pub use rig::*;
pub use slice::*;
pub use status::MwStatus;
pub use support::*;

/// Test-only panic injection (cargo feature `ffi-panic-injection`).
#[cfg(feature = "ffi-panic-injection")]
#[doc(hidden)]
pub use boundary::panic_injection;

use std::ffi::{c_char, CStr};

/// Version of the C ABI described by `morphwatt.h`. It changes whenever a
/// declaration in the header changes incompatibly; compare it with
/// `mw_abi_version()` at load time (the FreeCAD adapter does).
/// Version 2: counts and defaults through out-pointers, `needed` on every
/// copy-out buffer (`docs/c-api-changes.md`). Version 3: `MwEnergySummary`
/// gained `size_mm` and `warnings` (`MW_WARNING_*`, text by
/// `mw_energy_warnings`), and `mw_slice_settings_default` was added.
/// Version 4: `MwPrintSettings` holds a speed per feature (`MwSpeeds`),
/// solid shells (`MwShellSettings`), skirt, retraction and the slowdown's
/// minimum speed instead of one `speed_mm_s`. Version 5: `MwPrintSettings`
/// names its backend (`backend`, an `MwBackend`: the mesh model or
/// PrusaSlicer) and the slicer's `slicer_executable` and `slicer_config`;
/// `MW_BACKEND_CURAENGINE` (2) was added to it later without a new version:
/// an added enum value changes no layout and no existing meaning, and a
/// library without it refuses it as any unknown `MwBackend`
/// (`MW_ERR_INVALID_ARGUMENT` naming the field).
pub const MW_ABI_VERSION: u32 = 5;

/// The library version, e.g. `"0.1.0"` (a static string; do not free).
/// Never NULL: `""` after a caught internal error.
#[no_mangle]
pub extern "C" fn mw_version() -> *const c_char {
    const V: &CStr =
        match CStr::from_bytes_with_nul(concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes()) {
            Ok(v) => v,
            Err(_) => panic!("version has a NUL"),
        };
    boundary::infallible("mw_version", c"".as_ptr(), || V.as_ptr())
}

/// The ABI version this library was built with; equal to `MW_ABI_VERSION` of
/// the header it was built from (0, which no header has, after a caught
/// internal error).
#[no_mangle]
pub extern "C" fn mw_abi_version() -> u32 {
    boundary::infallible("mw_abi_version", 0, || MW_ABI_VERSION)
}

/// The message of the last failed call on this thread ("" when the last
/// fallible call succeeded; the `_free`s, `mw_version`, `mw_abi_version` and
/// this call leave it as it is). The pointer stays valid until the next
/// morphwatt call on the same thread; copy the text if you need it longer.
/// Never NULL.
#[no_mangle]
pub extern "C" fn mw_last_error() -> *const c_char {
    boundary::infallible("mw_last_error", c"".as_ptr(), boundary::last_error_ptr)
}
