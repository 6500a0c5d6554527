//! The `fuzz_power_log` target: power logs read and integrated (Eq 29).

use super::mesh::check_error;
use morphwatt::error::Error;

/// The `fuzz_power_log` target: the bytes (lossily UTF-8) as a power log,
/// `PowerLog::parse`, then `integrate` (default gap rule, and bridged) and
/// `windows` cut at the first, middle and last sample times. Parsing may fail
/// with a parse error inside the input; a parsed log has finite samples in
/// non-decreasing time, one line per sample and marked gaps inside it.
/// Integration may fail only with a parse error (fewer than 2 samples) or an
/// invalid-argument error (an overflowing energy); on success the energy is
/// finite, `0 <= covered_s <= duration_s` (bridged: equal), the gaps are at
/// most the intervals, and the windows add up to the energy to rounding.
pub fn run_power_log(data: &[u8]) {
    use morphwatt::power::{Options, PowerLog};
    let text = String::from_utf8_lossy(data);
    let log = match PowerLog::parse(&text, "<fuzz>") {
        Ok(l) => l,
        Err(e) => {
            assert!(
                matches!(e, Error::Parse { .. }),
                "unexpected log error: {e}"
            );
            check_error(text.as_bytes(), &e);
            return;
        }
    };
    let n = log.samples.len();
    assert_eq!(log.lines.len(), n, "one line per sample");
    let lines = text.lines().count().max(1);
    assert!(log.lines.iter().all(|&l| l >= 1 && l <= lines));
    assert!(log
        .samples
        .iter()
        .all(|(t, p)| t.is_finite() && p.is_finite()));
    assert!(log.samples.windows(2).all(|w| w[0].0 <= w[1].0));
    assert!(log.marked.iter().all(|&m| m + 1 < n));
    for bridge in [false, true] {
        let opts = Options {
            max_gap_s: None,
            bridge_gaps: bridge,
        };
        let r = match log.integrate(&opts, "<fuzz>") {
            Ok(r) => r,
            Err(e) => {
                assert!(
                    matches!(e, Error::Parse { .. } | Error::InvalidArgument(_)),
                    "unexpected integrate error: {e}"
                );
                check_error(text.as_bytes(), &e);
                continue;
            }
        };
        assert!(n >= 2, "integrated {n} samples");
        assert!(r.energy_j.is_finite(), "energy {}", r.energy_j);
        assert_eq!(r.samples, n);
        assert!(r.gaps.len() < n);
        // Rounding: covered_s sums differences, duration_s is one difference.
        let tmax = log.samples.iter().map(|s| s.0.abs()).fold(0.0, f64::max);
        let tol = 4.0 * n as f64 * f64::EPSILON * tmax + 1e-12 * r.duration_s;
        assert!(
            r.covered_s >= 0.0 && r.covered_s <= r.duration_s + tol,
            "covered {} of {}",
            r.covered_s,
            r.duration_s
        );
        if bridge {
            assert!(
                (r.covered_s - r.duration_s).abs() <= tol,
                "bridged: covered {} of {}",
                r.covered_s,
                r.duration_s
            );
        }
        let (t0, t1) = (log.samples[0].0, log.samples[n - 1].0);
        let mid = log.samples[n / 2].0;
        match log.windows(&[t0, mid, t1], &opts, "<fuzz>") {
            Ok(w) => {
                assert!(w.iter().all(|e| e.is_finite()));
                // Rounding scale: the integral of |P|.
                let scale: f64 = log
                    .samples
                    .windows(2)
                    .map(|s| 0.5 * (s[0].1.abs() + s[1].1.abs()) * (s[1].0 - s[0].0))
                    .sum();
                if scale.is_finite() {
                    let sum: f64 = w.iter().sum();
                    assert!(
                        (sum - r.energy_j).abs() <= 1e-9 * scale + 1e-300,
                        "windows add up to {sum}, the energy is {} (scale {scale})",
                        r.energy_j
                    );
                }
            }
            Err(e) => assert!(
                matches!(e, Error::InvalidArgument(_)),
                "unexpected windows error: {e}"
            ),
        }
    }
}
