//! Opaque handles: a Rust value boxed and lent to C as a pointer, made by a
//! `_new`-like call ([`Handle::give`]) and taken back by its `_free`
//! ([`release`]).
//!
//! Two kinds, and the header says which is which: a [`SharedHandle`] is never
//! mutated after it is made (every call takes it `const`), so several threads
//! may read it at once, which its `Sync` bound makes sound; an
//! [`ExclusiveHandle`] is mutated by some calls (they take it non-`const`), so
//! it must not be shared across threads while such a call may run.

use super::args::Out;
use super::boundary;

/// A type C holds as an opaque pointer it owns.
pub(crate) trait Handle: Sized + Send + 'static {
    /// Box `self` and hand it to C through `out`.
    fn give(self, out: Out<*mut Self>) {
        out.put(Box::into_raw(Box::new(self)));
    }
}

/// A handle no call mutates: may be read from several threads at once. No
/// code calls through it: its `Sync` bound is the point, `impl SharedHandle`
/// does not compile for a type that is unsafe to share.
#[allow(dead_code)]
pub(crate) trait SharedHandle: Handle + Sync {}

/// A handle some calls mutate: one thread at a time.
pub(crate) trait ExclusiveHandle: Handle {}

/// The body of every `_free`, behind the boundary as `export`: NULL is
/// ignored, anything else is dropped. The thread's message is left as is.
///
/// # Safety
/// `h` must be NULL or a pointer from [`Handle::give`] not yet released.
pub(crate) unsafe fn release<H: Handle>(export: &'static str, h: *mut H) {
    boundary::infallible(export, (), || {
        if !h.is_null() {
            // SAFETY: made by Box::into_raw in `Handle::give`, released once
            // by the caller's contract.
            drop(unsafe { Box::from_raw(h) });
        }
    });
}

/// Declare which handles are shared and which exclusive.
macro_rules! handles {
    (shared: $($s:ty),+ ; exclusive: $($x:ty),+ $(;)?) => {
        $(impl Handle for $s {} impl SharedHandle for $s {})+
        $(impl Handle for $x {} impl ExclusiveHandle for $x {})+
    };
}

use super::{
    MwChain, MwEnergyEstimate, MwGcodeEstimate, MwGraspSpace, MwMesh, MwMorpher, MwPoser, MwRig,
    MwSlices, MwSupports, MwToolpaths,
};

handles! {
    shared: MwMesh, MwChain, MwRig, MwGraspSpace, MwSlices, MwToolpaths, MwSupports,
            MwEnergyEstimate, MwGcodeEstimate;
    exclusive: MwMorpher, MwPoser;
}
