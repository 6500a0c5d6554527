//! Energy from a sampled power log (Eq 29): E_total = sum over the sampled
//! intervals of the integral of P_working dt, by the trapezoidal rule.
//!
//! Between two consecutive samples (t_i, P_i) and (t_i+1, P_i+1) the power is
//! taken as linear, so the interval contributes (P_i + P_i+1) / 2 (t_i+1 - t_i)
//! joules. The rule is exact for piecewise-linear power and converges as
//! O(h^2) in the sampling interval h for smooth power, also for uneven
//! sampling.
//!
//! **Gaps.** An interval is a *gap* (not integrated, reported in
//! [`Integral::gaps`]) when
//!
//! * the log marks it: a `gap` or `stop` event row lies between the two
//!   samples (the meter went silent or away, or logging stopped and was later
//!   resumed into the same file); or
//! * it is longer than `max_gap_s`: by default 10 x the median of the positive
//!   sampling intervals (unmarked ones), so a meter sampling at 1 Hz tolerates
//!   a missed reading or a few, but not a 10 s hole.
//!
//! With [`Options::bridge_gaps`] gaps are still reported but integrated
//! linearly across anyway (an estimate of the missing energy).
//!
//! **Windows.** [`windows`] cuts the same integral at given times (layer
//! changes, for example) with linear interpolation of the power at each cut,
//! so per-layer measured energy can be set against per-layer predicted energy;
//! windows that cover the whole log add up to [`Integral::energy_j`].
//!
//! **Logs.** [`PowerLog::parse`] ([`crate::power::log`]) reads what the
//! meter logger writes (`time_s,power_w,event`) and also a plain two-column
//! `t,w` CSV, with or without a header line; [`PowerLog::integrate`],
//! [`PowerLog::windows`] and [`PowerLog::layers`] integrate it with its marked
//! gaps.

use super::log::PowerLog;
use crate::error::{Error, Location, Result};
use serde::Serialize;

/// How [`integrate`] treats long intervals.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Options {
    /// Intervals longer than this (s) are gaps (`f64::INFINITY`: none are).
    /// `None`: 10 x the median positive sampling interval.
    pub max_gap_s: Option<f64>,
    /// Integrate across gaps anyway (they are still reported).
    pub bridge_gaps: bool,
}

impl Options {
    /// Check the options: `max_gap_s`, when given, positive (s; infinite:
    /// no threshold) and not NaN. The error is an [`Error::InvalidSetting`]
    /// naming `max_gap_s`. [`integrate`], [`windows`] and the [`PowerLog`]
    /// methods call it first.
    pub fn validate(&self) -> Result<()> {
        match self.max_gap_s {
            Some(g) if g.is_nan() || g <= 0.0 => Err(Error::setting(
                "max_gap_s",
                format!("max_gap_s must be positive (infinite: no threshold), got {g}"),
            )),
            _ => Ok(()),
        }
    }
}

/// The default gap rule: intervals longer than this many median sampling
/// intervals are gaps.
pub const DEFAULT_GAP_FACTOR: f64 = 10.0;

/// An interval without measurements.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Gap {
    /// Time of the last sample before the gap (s).
    pub start_s: f64,
    /// Time of the first sample after it (s).
    pub end_s: f64,
    /// The log marked it (a `gap`/`stop` event); otherwise it was only longer
    /// than the threshold.
    pub marked: bool,
}

/// The result of [`integrate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Integral {
    /// Energy over the integrated intervals (J).
    pub energy_j: f64,
    /// Last sample time minus first (s).
    pub duration_s: f64,
    /// Total length of the integrated intervals (s); `duration_s` less the
    /// gaps (unless they are bridged).
    pub covered_s: f64,
    /// The gaps, in time order.
    pub gaps: Vec<Gap>,
    /// Number of samples.
    pub samples: usize,
    /// The gap threshold that was applied (s; infinite when there was no
    /// positive interval to take a median of).
    pub max_gap_s: f64,
}

impl Integral {
    /// `energy_j` in kWh.
    pub fn energy_kwh(&self) -> f64 {
        self.energy_j / crate::energy::J_PER_KWH
    }

    /// Mean power over the covered time (W; 0 when nothing is covered).
    pub fn mean_power_w(&self) -> f64 {
        if self.covered_s > 0.0 {
            self.energy_j / self.covered_s
        } else {
            0.0
        }
    }
}

/// Where sample `i` came from, for messages.
fn locate(lines: &[usize], i: usize) -> Location {
    match lines.get(i) {
        Some(&l) => Location::Line(l),
        None => Location::Whole,
    }
}

fn sample_error(source: &str, lines: &[usize], i: usize, msg: String) -> Error {
    if lines.is_empty() {
        Error::InvalidArgument(format!("sample {i}: {msg}"))
    } else {
        Error::parse(source, locate(lines, i), msg)
    }
}

/// Check finiteness and order; `lines` (if given) name the rows in errors.
fn validate(samples: &[(f64, f64)], lines: &[usize], source: &str) -> Result<()> {
    for (i, &(t, p)) in samples.iter().enumerate() {
        if !t.is_finite() {
            return Err(sample_error(
                source,
                lines,
                i,
                format!("time {t} is not finite"),
            ));
        }
        if !p.is_finite() {
            return Err(sample_error(
                source,
                lines,
                i,
                format!("power {p} is not finite"),
            ));
        }
        if i > 0 && t < samples[i - 1].0 {
            return Err(sample_error(
                source,
                lines,
                i,
                format!(
                    "time {t} s is earlier than the previous sample's {} s (time stamps must not decrease)",
                    samples[i - 1].0
                ),
            ));
        }
    }
    if samples.len() < 2 {
        let msg = format!(
            "{} sample(s): at least 2 are needed to integrate",
            samples.len()
        );
        return Err(if lines.is_empty() {
            Error::InvalidArgument(msg)
        } else {
            Error::parse(source, Location::Whole, msg)
        });
    }
    let span = samples[samples.len() - 1].0 - samples[0].0;
    if !span.is_finite() {
        let msg = format!(
            "the time span from {} s to {} s overflows",
            samples[0].0,
            samples[samples.len() - 1].0
        );
        return Err(if lines.is_empty() {
            Error::InvalidArgument(msg)
        } else {
            Error::parse(source, Location::Whole, msg)
        });
    }
    Ok(())
}

/// Which intervals are integrated, the gaps, and the threshold used.
struct Plan {
    integrated: Vec<bool>,
    gaps: Vec<Gap>,
    threshold: f64,
}

fn plan(samples: &[(f64, f64)], marked: &[usize], opts: &Options) -> Result<Plan> {
    let n = samples.len().saturating_sub(1);
    let mut is_marked = vec![false; n];
    for &m in marked {
        if m < n {
            is_marked[m] = true;
        }
    }
    opts.validate()?;
    let threshold = match opts.max_gap_s {
        Some(g) => g,
        None => {
            let mut dts: Vec<f64> = (0..n)
                .filter(|&i| !is_marked[i])
                .map(|i| samples[i + 1].0 - samples[i].0)
                .filter(|&d| d > 0.0)
                .collect();
            if dts.is_empty() {
                f64::INFINITY
            } else {
                dts.sort_by(f64::total_cmp);
                let m = dts.len();
                let median = if m % 2 == 1 {
                    dts[m / 2]
                } else {
                    0.5 * (dts[m / 2 - 1] + dts[m / 2])
                };
                DEFAULT_GAP_FACTOR * median
            }
        }
    };
    let mut integrated = vec![true; n];
    let mut gaps = Vec::new();
    for i in 0..n {
        let (t0, t1) = (samples[i].0, samples[i + 1].0);
        let long = t1 - t0 > threshold;
        if is_marked[i] || long {
            gaps.push(Gap {
                start_s: t0,
                end_s: t1,
                marked: is_marked[i],
            });
            integrated[i] = opts.bridge_gaps;
        }
    }
    Ok(Plan {
        integrated,
        gaps,
        threshold,
    })
}

fn integrate_checked(samples: &[(f64, f64)], marked: &[usize], opts: &Options) -> Result<Integral> {
    let plan = plan(samples, marked, opts)?;
    let mut energy = 0.0;
    let mut covered = 0.0;
    for (i, w) in samples.windows(2).enumerate() {
        if plan.integrated[i] {
            let dt = w[1].0 - w[0].0;
            energy += 0.5 * (w[0].1 + w[1].1) * dt;
            covered += dt;
        }
    }
    if !energy.is_finite() {
        return Err(Error::InvalidArgument(format!(
            "the energy overflows ({energy}): powers or times are too large"
        )));
    }
    let first = samples[0].0;
    let last = samples[samples.len() - 1].0;
    Ok(Integral {
        energy_j: energy,
        duration_s: last - first,
        covered_s: covered,
        gaps: plan.gaps,
        samples: samples.len(),
        max_gap_s: plan.threshold,
    })
}

/// Energy of `samples` (`(t_s, p_w)`, time non-decreasing) by the trapezoidal
/// rule (Eq 29), excluding intervals longer than the gap threshold.
///
/// Errors: `InvalidSetting` naming `max_gap_s` for a non-positive or NaN
/// one ([`Options::validate`]); `InvalidArgument`, naming the 0-based
/// sample, for a non-finite value, a decreasing time stamp, fewer than 2
/// samples, a time span that overflows, an energy that overflows.
pub fn integrate(samples: &[(f64, f64)], opts: &Options) -> Result<Integral> {
    opts.validate()?;
    validate(samples, &[], "<memory>")?;
    integrate_checked(samples, &[], opts)
}

/// Energy (J) of `samples` between consecutive `boundaries` (so
/// `boundaries.len() - 1` windows), with the power interpolated linearly at
/// each cut and the gaps of [`integrate`] left out (bridged with
/// `bridge_gaps`). Parts of a window outside the samples contribute nothing.
///
/// Errors: those of [`integrate`]; boundaries that are not finite or decrease,
/// or fewer than 2 of them.
pub fn windows(samples: &[(f64, f64)], boundaries: &[f64], opts: &Options) -> Result<Vec<f64>> {
    opts.validate()?;
    validate(samples, &[], "<memory>")?;
    windows_checked(samples, &[], boundaries, opts)
}

fn windows_checked(
    samples: &[(f64, f64)],
    marked: &[usize],
    boundaries: &[f64],
    opts: &Options,
) -> Result<Vec<f64>> {
    if boundaries.len() < 2 {
        return Err(Error::InvalidArgument(format!(
            "{} window boundaries: at least 2 are needed",
            boundaries.len()
        )));
    }
    for (k, &b) in boundaries.iter().enumerate() {
        if !b.is_finite() {
            return Err(Error::InvalidArgument(format!(
                "boundary {k} ({b}) is not finite"
            )));
        }
        if k > 0 && b < boundaries[k - 1] {
            return Err(Error::InvalidArgument(format!(
                "boundary {k} ({b}) is earlier than boundary {} ({})",
                k - 1,
                boundaries[k - 1]
            )));
        }
    }
    let plan = plan(samples, marked, opts)?;
    let mut out = vec![0.0; boundaries.len() - 1];
    // Sweep: window k and interval i both advance monotonically.
    let mut k = 0;
    for (i, w) in samples.windows(2).enumerate() {
        let ((t0, p0), (t1, p1)) = (w[0], w[1]);
        if !plan.integrated[i] || t1 <= t0 {
            continue;
        }
        while k < out.len() && boundaries[k + 1] <= t0 {
            k += 1;
        }
        let mut j = k;
        while j < out.len() && boundaries[j] < t1 {
            let u = boundaries[j].max(t0);
            let v = boundaries[j + 1].min(t1);
            if v > u {
                let at = |t: f64| p0 + (p1 - p0) * ((t - t0) / (t1 - t0));
                out[j] += 0.5 * (at(u) + at(v)) * (v - u);
            }
            j += 1;
        }
    }
    if let Some(bad) = out.iter().find(|e| !e.is_finite()) {
        return Err(Error::InvalidArgument(format!(
            "a window's energy overflows ({bad})"
        )));
    }
    Ok(out)
}

impl PowerLog {
    /// [`integrate`] with the log's marked gaps. `source` names the log in
    /// errors (which give the line of the offending sample).
    pub fn integrate(&self, opts: &Options, source: &str) -> Result<Integral> {
        opts.validate()?;
        validate(&self.samples, &self.lines, source)?;
        integrate_checked(&self.samples, &self.marked, opts)
    }

    /// [`windows`] with the log's marked gaps.
    pub fn windows(&self, boundaries: &[f64], opts: &Options, source: &str) -> Result<Vec<f64>> {
        opts.validate()?;
        validate(&self.samples, &self.lines, source)?;
        windows_checked(&self.samples, &self.marked, boundaries, opts)
    }
}

/// One layer's measured energy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LayerEnergy {
    /// The layer's index (from the file's `layer` column, else 0-based order).
    pub index: u64,
    /// When the layer started (s).
    pub start_s: f64,
    /// When the next layer started, or the end of the log for the last (s).
    pub end_s: f64,
    /// Measured energy in `[start_s, end_s]` (J).
    pub energy_j: f64,
}

impl PowerLog {
    /// Measured energy per layer, layer `k` running from its start to the
    /// next layer's start and the last one to the end of the log (or to its
    /// own start if the log ends before). Layers starting after the log ends
    /// get 0 J.
    pub fn layers(
        &self,
        starts: &[(u64, f64)],
        opts: &Options,
        source: &str,
    ) -> Result<Vec<LayerEnergy>> {
        opts.validate()?;
        validate(&self.samples, &self.lines, source)?;
        let Some(&(_, last_start)) = starts.last() else {
            return Ok(Vec::new());
        };
        let end = self.samples[self.samples.len() - 1].0.max(last_start);
        let mut bounds: Vec<f64> = starts.iter().map(|&(_, t)| t).collect();
        bounds.push(end);
        let e = windows_checked(&self.samples, &self.marked, &bounds, opts)?;
        Ok(starts
            .iter()
            .enumerate()
            .map(|(k, &(index, start_s))| LayerEnergy {
                index,
                start_s,
                end_s: bounds[k + 1],
                energy_j: e[k],
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_of_two_points() {
        let r = integrate(&[(0.0, 10.0), (2.0, 30.0)], &Options::default()).unwrap();
        assert_eq!(r.energy_j, 40.0);
        assert_eq!(r.covered_s, 2.0);
    }

    #[test]
    fn event_marks_interval() {
        let log = PowerLog::parse(
            "time_s,power_w,event\n0,1,\n1,1,\n1.5,,gap\n1.7,,reconnected\n2,1,\n3,1,\n",
            "t",
        )
        .unwrap();
        assert_eq!(log.marked, vec![1]);
        let r = log.integrate(&Options::default(), "t").unwrap();
        assert_eq!(r.energy_j, 2.0);
        assert_eq!(r.gaps.len(), 1);
        assert!(r.gaps[0].marked);
    }
}
