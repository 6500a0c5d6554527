//! Mask images from C: the 8-bit grey levels of an `n` x `n` Layer Customised
//! Mask and the greyscale PNG `morphwatt slice --masks` writes of it, so that
//! every binding uses the library's one rounding rule and one encoder
//! (`slice::mask::gray_level`, `slice::mask::encode_png`).

use super::args::{arg_slice, copy_out};
use super::boundary::call;
use super::MwStatus;
use crate::error::Error;
use crate::slice::mask;

/// The `n * n` pixels of a mask from C: `n` in 1..=16384, every value finite.
///
/// # Safety
/// `pixels` NULL or `n * n` readable floats.
unsafe fn mask_pixels<'a>(pixels: *const f32, n: usize) -> Result<&'a [f32], Error> {
    mask::check_n(n)?;
    // SAFETY: contract above; n <= 16384, so n * n does not overflow.
    let px = unsafe { arg_slice(pixels, n * n, "pixels") }?;
    if let Some(i) = px.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument(format!(
            "pixel {i} (row {}, column {}) is {}: mask values must be finite (they are clamped to [0, 1])",
            i / n,
            i % n,
            px[i]
        )));
    }
    Ok(px)
}

/// The 8-bit grey level of each pixel of the `n` x `n` mask `pixels` (`n * n`
/// floats, row-major, row 0 at the top, as `mw_slices_mask` writes them) into
/// `buf` (capacity `len` bytes): `round(clamp(v, 0, 1) * 255)`, the product in
/// float and halves rounded away from zero. These are the levels of the PNG
/// of `mw_mask_png` and of `morphwatt slice --masks`.
///
/// Errors: `MW_ERR_NULL_POINTER` (`pixels` or `buf`), `MW_ERR_INVALID_ARGUMENT`
/// (`n` is 0 or above 16384, a pixel is NaN or infinite),
/// `MW_ERR_BUFFER_TOO_SMALL` (`len` below `n * n`; `*needed` = `n * n`).
///
/// # Safety
/// `pixels` NULL or `n * n` readable floats; `buf` NULL or `len` writable
/// bytes; `needed` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mask_gray(
    pixels: *const f32,
    n: usize,
    buf: *mut u8,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_mask_gray", || {
        // SAFETY: checked by the helpers; contract above.
        let px = unsafe { mask_pixels(pixels, n) }?;
        let levels: Vec<u8> = px.iter().map(|&v| mask::gray_level(v)).collect();
        unsafe { copy_out(&levels, buf, len, needed, "buf") }
    })
}

/// The `n` x `n` mask `pixels` (as for `mw_mask_gray`) as an 8-bit greyscale
/// PNG (0 black outside, 255 white inside; levels as `mw_mask_gray` gives
/// them) into `buf` (capacity `len` bytes): byte for byte the file `morphwatt
/// slice --masks` writes for that mask. The size is known only after
/// encoding: `*needed` (when not NULL) gets it on success and on
/// `MW_ERR_BUFFER_TOO_SMALL`; call with `buf` NULL and `len` 0 to ask.
///
/// Errors: `MW_ERR_NULL_POINTER` (`pixels`, or `buf` with a large enough
/// `len`), `MW_ERR_INVALID_ARGUMENT` (`n` is 0 or above 16384, a pixel is NaN
/// or infinite), `MW_ERR_BUFFER_TOO_SMALL`.
///
/// # Safety
/// `pixels` NULL or `n * n` readable floats; `buf` NULL or `len` writable
/// bytes; `needed` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mask_png(
    pixels: *const f32,
    n: usize,
    buf: *mut u8,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_mask_png", || {
        // SAFETY: checked by the helpers; contract above.
        let px = unsafe { mask_pixels(pixels, n) }?;
        let png = mask::encode_png(n, px)?;
        unsafe { copy_out(&png, buf, len, needed, "buf") }
    })
}
