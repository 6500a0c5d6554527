//! The C ABI. All `unsafe` and `extern "C"` code of morphwatt lives here.
//!
//! Conventions (see README "API conventions"):
//! * functions are `mw_*`, types `Mw*`, constants `MW_*`;
//! * every fallible call returns an [`MwStatus`]; on failure
//!   [`mw_last_error`] gives a message, and no output is written;
//! * no panic crosses the boundary: a panic becomes `MW_ERR_INTERNAL`;
//! * pointers are checked for NULL and alignment, lengths for consistency,
//!   numbers for finiteness;
//! * output buffers are passed as pointer + capacity (in elements) and the
//!   needed element count comes back through an optional `needed` pointer;
//! * handles (`MwMesh *`) are created by `mw_*_load` / `mw_*_from_*` and released
//!   with `mw_*_free`. A handle is immutable once made, so it may be read from
//!   several threads at once; freeing it while another thread uses it is the
//!   caller's bug.

mod energy;
mod gcode;
mod integrate;
mod kinematics;
mod mesh;
mod morph;
mod mvee;
mod png;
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
pub use rig::*;
pub use slice::*;
pub use status::MwStatus;
pub use support::*;

use crate::error::Error;
use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Version of the C ABI described by `morphwatt.h`. It changes whenever a
/// declaration in the header changes incompatibly; compare it with
/// `mw_abi_version()` at load time (the FreeCAD adapter does).
pub const MW_ABI_VERSION: u32 = 1;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(msg: &str) {
    let c = CString::new(msg.replace('\0', "\\0")).unwrap_or_default();
    // try_with: during thread teardown the slot may be gone; never panic here.
    let _ = LAST_ERROR.try_with(|e| *e.borrow_mut() = c);
}

/// Run `f` at the boundary: clear the message, catch panics, map errors.
pub(crate) fn guard(f: impl FnOnce() -> Result<(), Error>) -> MwStatus {
    set_last_error("");
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => MwStatus::MW_OK,
        Ok(Err(e)) => {
            set_last_error(&e.to_string());
            MwStatus::from(&e)
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            let e = Error::Internal(what);
            set_last_error(&e.to_string());
            MwStatus::from(&e)
        }
    }
}

/// A shared reference from a possibly-null, possibly-misaligned pointer.
///
/// # Safety
/// `p`, when non-null and aligned, must point to a live `T`.
pub(crate) unsafe fn arg_ref<'a, T>(p: *const T, what: &'static str) -> Result<&'a T, Error> {
    if p.is_null() {
        return Err(Error::NullPointer(what));
    }
    if !p.is_aligned() {
        return Err(Error::InvalidArgument(format!("{what} is misaligned")));
    }
    // SAFETY: non-null and aligned; liveness is the caller's contract.
    Ok(unsafe { &*p })
}

/// A `&mut T` from a handle pointer: NULL and misalignment are errors.
///
/// # Safety
/// `p` must be NULL or point to a live `T` that nothing else accesses for `'a`.
pub(crate) unsafe fn arg_mut<'a, T>(p: *mut T, what: &'static str) -> Result<&'a mut T, Error> {
    if p.is_null() {
        return Err(Error::NullPointer(what));
    }
    if !p.is_aligned() {
        return Err(Error::InvalidArgument(format!("{what} is misaligned")));
    }
    Ok(unsafe { &mut *p })
}

/// A checked output pointer: written with [`Out::put`], never read, so the
/// caller's memory may be uninitialised (no Rust reference is formed to it).
pub(crate) struct Out<T>(std::ptr::NonNull<T>);

impl<T> Out<T> {
    /// Store `v` (the old contents are neither read nor dropped).
    pub(crate) fn put(self, v: T) {
        // SAFETY: non-null and aligned (checked in `arg_out`); writable by the
        // caller's contract; `write` does not read or drop the old value.
        unsafe { self.0.as_ptr().write(v) }
    }
}

/// Check an output pointer for NULL and alignment.
///
/// # Safety
/// `p`, when non-null and aligned, must point to writable memory for a `T`.
pub(crate) unsafe fn arg_out<T>(p: *mut T, what: &'static str) -> Result<Out<T>, Error> {
    let Some(nn) = std::ptr::NonNull::new(p) else {
        return Err(Error::NullPointer(what));
    };
    if !p.is_aligned() {
        return Err(Error::InvalidArgument(format!("{what} is misaligned")));
    }
    Ok(Out(nn))
}

/// `None` for a NULL `p` (an optional output), else [`arg_out`].
///
/// # Safety
/// `p` must be NULL or valid for a write of `T`.
pub(crate) unsafe fn arg_optional_out<T>(
    p: *mut T,
    what: &'static str,
) -> Result<Option<Out<T>>, Error> {
    if p.is_null() {
        Ok(None)
    } else {
        // SAFETY: contract above.
        Ok(Some(unsafe { arg_out(p, what) }?))
    }
}

/// A slice from pointer + length. A NULL pointer is allowed only with length 0.
///
/// # Safety
/// When `len > 0`, `p` must point to `len` readable `T`.
pub(crate) unsafe fn arg_slice<'a, T>(
    p: *const T,
    len: usize,
    what: &'static str,
) -> Result<&'a [T], Error> {
    if len == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(Error::NullPointer(what));
    }
    if !p.is_aligned() {
        return Err(Error::InvalidArgument(format!("{what} is misaligned")));
    }
    if len
        .checked_mul(std::mem::size_of::<T>())
        .is_none_or(|b| b > isize::MAX as usize)
    {
        return Err(Error::InvalidArgument(format!(
            "{what}: length {len} is too large"
        )));
    }
    // SAFETY: checked non-null, aligned, size in range; readability is the
    // caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(p, len) })
}

/// A NUL-terminated C string as a path.
///
/// # Safety
/// `p`, when non-null, must point to a NUL-terminated string.
pub(crate) unsafe fn arg_path(
    p: *const c_char,
    what: &'static str,
) -> Result<std::path::PathBuf, Error> {
    if p.is_null() {
        return Err(Error::NullPointer(what));
    }
    // SAFETY: non-null, NUL-terminated by contract.
    let c = unsafe { CStr::from_ptr(p) };
    if c.is_empty() {
        return Err(Error::InvalidArgument(format!("{what} is an empty string")));
    }
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        Ok(std::ffi::OsStr::from_bytes(c.to_bytes()).into())
    }
    #[cfg(not(unix))]
    {
        c.to_str()
            .map(Into::into)
            .map_err(|_| Error::InvalidArgument(format!("{what} is not valid UTF-8")))
    }
}

/// A NUL-terminated UTF-8 C string as `&str` (a name, not a path).
///
/// # Safety
/// `p`, when non-null, must point to a NUL-terminated string that outlives `'a`.
pub(crate) unsafe fn arg_str<'a>(p: *const c_char, what: &'static str) -> Result<&'a str, Error> {
    if p.is_null() {
        return Err(Error::NullPointer(what));
    }
    // SAFETY: non-null, NUL-terminated by contract.
    let c = unsafe { CStr::from_ptr(p) };
    let s = c
        .to_str()
        .map_err(|_| Error::InvalidArgument(format!("{what} is not valid UTF-8")))?;
    if s.is_empty() {
        return Err(Error::InvalidArgument(format!("{what} is an empty string")));
    }
    Ok(s)
}

/// Item `index` of `items`, or an error naming `what` and how many exist.
pub(crate) fn nth<'a, T>(items: &'a [T], index: usize, what: &str) -> Result<&'a T, Error> {
    items.get(index).ok_or_else(|| {
        Error::InvalidArgument(format!(
            "{what} {index} does not exist (there are {})",
            items.len()
        ))
    })
}

/// The library version, e.g. `"0.1.0"` (a static string; do not free).
#[no_mangle]
pub extern "C" fn mw_version() -> *const c_char {
    static V: &CStr =
        match CStr::from_bytes_with_nul(concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes()) {
            Ok(v) => v,
            Err(_) => panic!("version has a NUL"),
        };
    V.as_ptr()
}

/// The ABI version this library was built with; equal to `MW_ABI_VERSION` of
/// the header it was built from.
#[no_mangle]
pub extern "C" fn mw_abi_version() -> u32 {
    MW_ABI_VERSION
}

/// The message of the last failed call on this thread ("" when the last call
/// succeeded). The pointer stays valid until the next morphwatt call on the same
/// thread; copy the text if you need it longer. Never NULL.
#[no_mangle]
pub extern "C" fn mw_last_error() -> *const c_char {
    LAST_ERROR
        .try_with(|e| e.borrow().as_ptr())
        .unwrap_or(c"".as_ptr())
}
