//! Checking what C passes in: pointers (NULL, alignment), slices, strings,
//! paths, enum codes, flag bits, indices, and the one copy-out buffer shape
//! (`buf`, `len` in elements, optional `needed`). Every export takes its
//! arguments through these helpers, so a bad argument gives the same error
//! everywhere.

use super::cenum::BadEnum;
use super::handle::ExclusiveHandle;
use crate::error::Error;
use std::ffi::{c_char, CStr};
use std::ptr::NonNull;

fn misaligned(what: &str) -> Error {
    Error::InvalidArgument(format!("{what} is misaligned"))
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
        return Err(misaligned(what));
    }
    // SAFETY: non-null and aligned; liveness is the caller's contract.
    Ok(unsafe { &*p })
}

/// A `&mut H` from a handle that calls may mutate: NULL and misalignment are
/// errors. Only [`ExclusiveHandle`]s are ever mutated.
///
/// # Safety
/// `p` must be NULL or point to a live `H` that nothing else accesses for `'a`.
pub(crate) unsafe fn arg_mut<'a, H: ExclusiveHandle>(
    p: *mut H,
    what: &'static str,
) -> Result<&'a mut H, Error> {
    if p.is_null() {
        return Err(Error::NullPointer(what));
    }
    if !p.is_aligned() {
        return Err(misaligned(what));
    }
    // SAFETY: non-null and aligned; exclusive access is the caller's contract.
    Ok(unsafe { &mut *p })
}

/// A checked output pointer: written with [`Out::put`], never read, so the
/// caller's memory may be uninitialised (no Rust reference is formed to it).
pub(crate) struct Out<T>(NonNull<T>);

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
    let Some(nn) = NonNull::new(p) else {
        return Err(Error::NullPointer(what));
    };
    if !p.is_aligned() {
        return Err(misaligned(what));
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
        return Err(misaligned(what));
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

/// Points from `n_points` x, y, z triples at `xyz` (`3 * n_points` doubles).
///
/// # Safety
/// As [`arg_slice`] for `3 * n_points` doubles.
pub(crate) unsafe fn arg_points(
    xyz: *const f64,
    n_points: usize,
    what: &'static str,
) -> Result<Vec<[f64; 3]>, Error> {
    let len = n_points
        .checked_mul(3)
        .ok_or_else(|| Error::InvalidArgument(format!("n_points = {n_points} is too large")))?;
    // SAFETY: contract above.
    let flat = unsafe { arg_slice(xyz, len, what) }?;
    points_of(flat, what)
}

/// Points from a flat x, y, z array whose length must be a multiple of 3.
pub(crate) fn points_of(flat: &[f64], what: &str) -> Result<Vec<[f64; 3]>, Error> {
    if !flat.len().is_multiple_of(3) {
        return Err(Error::InvalidArgument(format!(
            "{what}: length {} is not a multiple of 3",
            flat.len()
        )));
    }
    Ok(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// The bytes of a NUL-terminated C string.
///
/// # Safety
/// `p`, when non-null, must point to a NUL-terminated string.
unsafe fn arg_cstr<'a>(p: *const c_char, what: &'static str) -> Result<&'a CStr, Error> {
    if p.is_null() {
        return Err(Error::NullPointer(what));
    }
    // SAFETY: non-null, NUL-terminated by contract.
    let c = unsafe { CStr::from_ptr(p) };
    if c.is_empty() {
        return Err(Error::InvalidArgument(format!("{what} is an empty string")));
    }
    Ok(c)
}

/// A NUL-terminated C string as a path.
///
/// # Safety
/// `p`, when non-null, must point to a NUL-terminated string.
pub(crate) unsafe fn arg_path(
    p: *const c_char,
    what: &'static str,
) -> Result<std::path::PathBuf, Error> {
    // SAFETY: contract above.
    let c = unsafe { arg_cstr(p, what) }?;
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

/// A NUL-terminated, non-empty UTF-8 C string as `&str` (a name, not a path).
///
/// # Safety
/// `p`, when non-null, must point to a NUL-terminated string that outlives `'a`.
pub(crate) unsafe fn arg_str<'a>(p: *const c_char, what: &'static str) -> Result<&'a str, Error> {
    // SAFETY: contract above.
    unsafe { arg_cstr(p, what) }?
        .to_str()
        .map_err(|_| Error::InvalidArgument(format!("{what} is not valid UTF-8")))
}

/// `None` for NULL (the caller's default), else [`arg_str`].
///
/// # Safety
/// As [`arg_str`].
pub(crate) unsafe fn arg_optional_str<'a>(
    p: *const c_char,
    what: &'static str,
) -> Result<Option<&'a str>, Error> {
    if p.is_null() {
        Ok(None)
    } else {
        // SAFETY: contract above.
        Ok(Some(unsafe { arg_str(p, what) }?))
    }
}

/// A C enum code (a `uint32_t` field or argument) decoded, or an error that
/// names `what` and the valid values.
pub(crate) fn arg_enum<E: TryFrom<u32, Error = BadEnum>>(
    code: u32,
    what: &str,
) -> Result<E, Error> {
    E::try_from(code).map_err(|e| Error::InvalidArgument(e.describe(what)))
}

/// Refuse flag bits outside `allowed`.
pub(crate) fn check_flags(flags: u32, allowed: u32, what: &str) -> Result<(), Error> {
    if flags & !allowed != 0 {
        return Err(Error::InvalidArgument(format!(
            "{what}: unknown flag bits 0x{:x}",
            flags & !allowed
        )));
    }
    Ok(())
}

/// Item `index` of `items`, or an error naming `what` and how many exist.
pub(crate) fn nth<'a, T>(items: &'a [T], index: usize, what: &str) -> Result<&'a T, Error> {
    items
        .get(index)
        .ok_or_else(|| out_of_range(what, index, items.len()))
}

/// The error of [`nth`]: item `index` of `count` does not exist.
pub(crate) fn out_of_range(what: &str, index: usize, count: usize) -> Error {
    Error::InvalidArgument(format!("{what} {index} does not exist (there are {count})"))
}

/// A caller's copy-out buffer, checked before the work: `buf` holds `len`
/// elements, the output needs `need`, and `*needed` (when not NULL)
/// receives `need` on success and on `MW_ERR_BUFFER_TOO_SMALL`, on no other
/// error.
pub(crate) struct Buf<T> {
    ptr: *mut T,
    need: usize,
    needed: Option<Out<usize>>,
}

/// Check `buf` / `len` / `needed` for an output of `need` elements: a
/// too-small `len` is `BufferTooSmall` (with `*needed` set; so `buf = NULL,
/// len = 0` asks for the size), a NULL or misaligned `buf` with room is an
/// error naming `what`.
///
/// # Safety
/// `buf` NULL or `len` writable `T`; `needed` NULL or writable.
pub(crate) unsafe fn arg_buf<T>(
    buf: *mut T,
    len: usize,
    needed: *mut usize,
    need: usize,
    what: &'static str,
) -> Result<Buf<T>, Error> {
    // SAFETY: contract above.
    let needed = unsafe { arg_optional_out(needed, "needed") }?;
    if len < need {
        if let Some(n) = needed {
            n.put(need);
        }
        return Err(Error::BufferTooSmall {
            needed: need,
            given: len,
        });
    }
    if need > 0 {
        if buf.is_null() {
            return Err(Error::NullPointer(what));
        }
        if !buf.is_aligned() {
            return Err(misaligned(what));
        }
    }
    Ok(Buf {
        ptr: buf,
        need,
        needed,
    })
}

/// As [`arg_buf`], but `buf = NULL` with `len = 0` skips the output (only
/// `*needed` is written, on success).
///
/// # Safety
/// As [`arg_buf`].
pub(crate) unsafe fn arg_optional_buf<T>(
    buf: *mut T,
    len: usize,
    needed: *mut usize,
    need: usize,
    what: &'static str,
) -> Result<Buf<T>, Error> {
    if buf.is_null() && len == 0 {
        // SAFETY: contract above.
        let needed = unsafe { arg_optional_out(needed, "needed") }?;
        return Ok(Buf {
            ptr: std::ptr::null_mut(),
            need,
            needed,
        });
    }
    // SAFETY: contract above.
    unsafe { arg_buf(buf, len, needed, need, what) }
}

impl<T: Copy> Buf<T> {
    /// Write `src` (the `need` elements checked for) and the size.
    pub(crate) fn fill(self, src: &[T]) -> Result<(), Error> {
        if src.len() != self.need {
            return Err(Error::Internal(format!(
                "output of {} elements for a buffer checked for {}",
                src.len(),
                self.need
            )));
        }
        if !self.ptr.is_null() && !src.is_empty() {
            // SAFETY: non-null, aligned and holding at least `need` elements
            // (checked in `arg_buf`); `src` is Rust-owned, so no overlap.
            unsafe { std::ptr::copy_nonoverlapping(src.as_ptr(), self.ptr, src.len()) };
        }
        if let Some(n) = self.needed {
            n.put(self.need);
        }
        Ok(())
    }
}

/// Copy `src` into the caller's `buf` of capacity `len`, reporting the size
/// through `needed` ([`arg_buf`] then [`Buf::fill`]).
///
/// # Safety
/// As [`arg_buf`].
pub(crate) unsafe fn copy_out<T: Copy>(
    src: &[T],
    buf: *mut T,
    len: usize,
    needed: *mut usize,
    what: &'static str,
) -> Result<(), Error> {
    // SAFETY: contract above.
    unsafe { arg_buf(buf, len, needed, src.len(), what) }?.fill(src)
}
