//! C ABI of the power-log integral (Eq 29): total energy by the trapezoidal
//! rule with gaps left out, and energy per time window (per layer).

use super::args::{arg_out, arg_slice, copy_out};
use super::boundary::call;
use super::MwStatus;
use crate::error::Error;
use crate::power::{integrate, windows, Options};

/// The result of `mw_integrate`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwIntegral {
    /// Energy over the integrated intervals (J).
    pub energy_j: f64,
    /// Last sample time minus first (s).
    pub duration_s: f64,
    /// Total length of the integrated intervals (s).
    pub covered_s: f64,
    /// Number of intervals left out as gaps.
    pub gaps: usize,
}

/// `(t, p)` pairs from two arrays of `n` doubles.
///
/// # Safety
/// `t_s` and `power_w` must each point to `n` readable doubles (or be NULL
/// with `n == 0`).
unsafe fn samples_of(
    t_s: *const f64,
    power_w: *const f64,
    n: usize,
) -> Result<Vec<(f64, f64)>, Error> {
    // SAFETY: checked by arg_slice; contract above.
    let t = unsafe { arg_slice(t_s, n, "t_s") }?;
    let p = unsafe { arg_slice(power_w, n, "power_w") }?;
    Ok(t.iter().copied().zip(p.iter().copied()).collect())
}

fn options_of(max_gap_s: f64) -> Result<Options, Error> {
    if max_gap_s.is_nan() {
        return Err(Error::InvalidArgument("max_gap_s is NaN".into()));
    }
    Ok(Options {
        max_gap_s: (max_gap_s > 0.0).then_some(max_gap_s),
        bridge_gaps: false,
    })
}

/// Energy of `n` samples (`t_s[i]` s, `power_w[i]` W, time non-decreasing) by
/// the trapezoidal rule. Intervals longer than `max_gap_s` are gaps (not
/// integrated); `max_gap_s <= 0` selects the default rule, 10 x the median
/// sampling interval (`+INFINITY`: no gaps).
///
/// Errors: `MW_ERR_NULL_POINTER`; `MW_ERR_INVALID_ARGUMENT` for a non-finite
/// value, a decreasing time, fewer than 2 samples, a NaN `max_gap_s`.
///
/// # Safety
/// `t_s`, `power_w` point to `n` doubles each; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_integrate(
    t_s: *const f64,
    power_w: *const f64,
    n: usize,
    max_gap_s: f64,
    out: *mut MwIntegral,
) -> MwStatus {
    call("mw_integrate", || {
        // SAFETY: checked by the helpers; contract above.
        let s = unsafe { samples_of(t_s, power_w, n) }?;
        let out = unsafe { arg_out(out, "out") }?;
        let r = integrate(&s, &options_of(max_gap_s)?)?;
        out.put(MwIntegral {
            energy_j: r.energy_j,
            duration_s: r.duration_s,
            covered_s: r.covered_s,
            gaps: r.gaps.len(),
        });
        Ok(())
    })
}

/// Energy (J) of the samples between consecutive `bounds` (`nb` finite,
/// non-decreasing times: `nb - 1` windows) into `out_j` (capacity `len`),
/// with the power interpolated linearly at each cut and default-rule gaps
/// left out; windows covering the samples add up to `mw_integrate`'s energy.
/// `*needed` (optional) receives `nb - 1`.
///
/// Errors: those of `mw_integrate`; `MW_ERR_INVALID_ARGUMENT` for fewer than
/// 2 bounds, a non-finite or decreasing bound; `MW_ERR_BUFFER_TOO_SMALL`
/// when `len < nb - 1` (`*needed` is still set).
///
/// # Safety
/// `t_s`, `power_w` point to `n` doubles, `bounds` to `nb`, `out_j` to `len`
/// writable doubles; `needed` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_integrate_windows(
    t_s: *const f64,
    power_w: *const f64,
    n: usize,
    bounds: *const f64,
    nb: usize,
    out_j: *mut f64,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_integrate_windows", || {
        // SAFETY: checked by the helpers; contract above.
        let s = unsafe { samples_of(t_s, power_w, n) }?;
        let b = unsafe { arg_slice(bounds, nb, "bounds") }?;
        let e = windows(&s, b, &Options::default())?;
        unsafe { copy_out(&e, out_j, len, needed, "out_j") }
    })
}
