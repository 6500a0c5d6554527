//! The one panic and error boundary every export runs behind.
//!
//! An export's body runs inside [`call`] (fallible calls) or [`infallible`]
//! (calls that cannot fail: the `_free`s, `mw_version`, `mw_abi_version`,
//! `mw_last_error`). Both catch a panic, turn it into
//! [`Error::Internal`] naming the export, store its message for
//! `mw_last_error`, and return what the export's C type says a failure is
//! ([`Exported::failure`]: `MW_ERR_INTERNAL` for an `MwStatus`, NULL for a
//! pointer) or the documented default given to [`infallible`].
//!
//! With the cargo feature `ffi-panic-injection` (tests only; see
//! `tests/ffi_boundary.rs`) [`panic_injection::arm`] makes the next call of a
//! named export on this thread panic inside its boundary.

use super::status::MwStatus;
use crate::error::Error;
use std::any::Any;
use std::cell::RefCell;
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// Store `msg` as this thread's last error (a NUL inside is escaped).
pub(crate) fn set_last_error(msg: &str) {
    let c = CString::new(msg.replace('\0', "\\0")).unwrap_or_default();
    // try_with: during thread teardown the slot may be gone; never panic here.
    let _ = LAST_ERROR.try_with(|e| *e.borrow_mut() = c);
}

/// This thread's last error message (`""` when there is none). The pointer
/// stays valid until the message is next set on this thread.
pub(crate) fn last_error_ptr() -> *const c_char {
    LAST_ERROR
        .try_with(|e| e.borrow().as_ptr())
        .unwrap_or(c"".as_ptr())
}

/// A C return type of a fallible export: how a success and a failure look.
pub(crate) trait Exported: Sized {
    /// What the body gives on success.
    type Value;
    /// The C value for a success.
    fn success(v: Self::Value) -> Self;
    /// The C value for a failure (the message is already stored).
    fn failure(e: &Error) -> Self;
}

impl Exported for MwStatus {
    type Value = ();
    fn success((): ()) -> Self {
        MwStatus::MW_OK
    }
    fn failure(e: &Error) -> Self {
        MwStatus::from(e)
    }
}

/// A pointer-returning export fails with NULL (`mw_rig_joint_name`).
impl<T> Exported for *const T {
    type Value = *const T;
    fn success(v: *const T) -> Self {
        v
    }
    fn failure(_: &Error) -> Self {
        std::ptr::null()
    }
}

/// The text of a panic payload (`panic!` gives a `&str` or a `String`).
fn panic_text(payload: &(dyn Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Run `f` catching a panic; a panic becomes [`Error::Internal`] naming
/// `export`.
fn catch<T>(export: &'static str, f: impl FnOnce() -> Result<T, Error>) -> Result<T, Error> {
    let run = || {
        panic_injection::fire(export);
        f()
    };
    match catch_unwind(AssertUnwindSafe(run)) {
        Ok(r) => r,
        Err(payload) => {
            let what = panic_text(&*payload);
            // Dropping a payload runs foreign code; a panic there must not
            // unwind into C either.
            let _ = catch_unwind(AssertUnwindSafe(move || drop(payload)));
            Err(Error::Internal(format!("{export}: {what}")))
        }
    }
}

/// The boundary of a fallible export named `export`: clear this thread's
/// message, run `f`, and map its result (or a panic) to the C return type,
/// storing the error's message.
pub(crate) fn call<R: Exported>(
    export: &'static str,
    f: impl FnOnce() -> Result<R::Value, Error>,
) -> R {
    set_last_error("");
    match catch(export, f) {
        Ok(v) => R::success(v),
        Err(e) => {
            set_last_error(&e.to_string());
            R::failure(&e)
        }
    }
}

/// The boundary of an export that cannot fail: run `f`, leaving the
/// thread's message as it is; on a panic store its message and return
/// `default` (the value the export documents for that case).
pub(crate) fn infallible<R>(export: &'static str, default: R, f: impl FnOnce() -> R) -> R {
    match catch(export, || Ok(f())) {
        Ok(v) => v,
        Err(e) => {
            set_last_error(&e.to_string());
            default
        }
    }
}

/// Panic injection for the boundary test (`tests/ffi_boundary.rs`): the
/// cargo feature `ffi-panic-injection`, which only the tests turn on.
#[cfg(feature = "ffi-panic-injection")]
#[doc(hidden)]
pub mod panic_injection {
    use std::cell::Cell;

    thread_local! {
        static ARMED: Cell<Option<&'static str>> = const { Cell::new(None) };
    }

    /// Make the next call of `export` on this thread panic inside its
    /// boundary (once).
    pub fn arm(export: &'static str) {
        ARMED.with(|a| a.set(Some(export)));
    }

    /// The export still armed on this thread (`None` once it has fired).
    pub fn armed() -> Option<&'static str> {
        ARMED.with(Cell::get)
    }

    pub(crate) fn fire(export: &'static str) {
        if ARMED.with(|a| a.get() == Some(export)) {
            ARMED.with(|a| a.set(None));
            panic!("injected panic in {export}");
        }
    }
}

#[cfg(not(feature = "ffi-panic-injection"))]
mod panic_injection {
    #[inline(always)]
    pub(crate) fn fire(_export: &'static str) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_an_internal_error_naming_the_export() {
        let s: MwStatus = call("mw_example", || panic!("boom"));
        assert_eq!(s, MwStatus::MW_ERR_INTERNAL);
        let msg = unsafe { std::ffi::CStr::from_ptr(last_error_ptr()) };
        let msg = msg.to_str().unwrap();
        assert!(msg.contains("mw_example") && msg.contains("boom"), "{msg}");
    }

    #[test]
    fn pointer_exports_fail_with_null_and_infallible_ones_with_their_default() {
        let p: *const c_char = call("mw_example", || Err(Error::NullPointer("rig")));
        assert!(p.is_null());
        let v = infallible("mw_example", 7u32, || -> u32 { panic!("boom") });
        assert_eq!(v, 7);
        set_last_error("kept");
        assert_eq!(infallible("mw_example", 0u32, || 3u32), 3);
        let msg = unsafe { std::ffi::CStr::from_ptr(last_error_ptr()) };
        assert_eq!(
            msg.to_str().unwrap(),
            "kept",
            "an infallible call keeps the message"
        );
    }
}
