//! The `fuzz_points` target: point files and the minimum-volume enclosing
//! ellipsoid (Eq 5-6) of what they hold.

use super::mesh::check_error;
use morphwatt::error::Error;

/// `fuzz_points`: the most points a case solves (more are parsed, not solved).
pub const POINTS_MAX: usize = 2000;
/// `fuzz_points`: the largest coordinate magnitude a case solves. Beyond it the
/// covariance and level computations can overflow (the solver then refuses
/// the points as degenerate, which is allowed but not interesting), so larger
/// inputs are parsed only.
pub const POINTS_MAX_COORD: f64 = 1e6;

/// The `fuzz_points` target: the bytes (lossily UTF-8) as a point file,
/// `read_points_named`. Reading may fail (a parse error names a line inside the
/// input); a successful read gives at least one point, all finite. The
/// precondition of the solve: 4 to [`POINTS_MAX`] points with coordinates at
/// most [`POINTS_MAX_COORD`] in magnitude (this bounds the time of a case).
/// Then `mvee` with tolerance 1e-3 may refuse the points (degenerate:
/// `InvalidArgument`; `Singular` is documented as possible) but must not panic,
/// and on success the ellipsoid is finite, positive definite (positive
/// semi-axes, descending, a finite positive volume, a rotation with det 1),
/// `achieved_tolerance <= 1e-3` unless the iteration budget ran out, and it
/// encloses every point: level `<= 1 + 1e-6`.
pub fn run_points(data: &[u8]) {
    use morphwatt::grasp::ellipsoid::{mvee, MveeSettings};
    use morphwatt::grasp::points::read_points_named;
    let text = String::from_utf8_lossy(data);
    let points = match read_points_named(&text, "<fuzz>") {
        Ok(p) => p,
        Err(e) => {
            assert!(
                matches!(e, Error::Parse { .. }),
                "unexpected points error: {e}"
            );
            check_error(text.as_bytes(), &e);
            return;
        }
    };
    assert!(
        !points.is_empty(),
        "read_points gave no points without an error"
    );
    assert!(
        points.iter().flatten().all(|c| c.is_finite()),
        "a non-finite point was read"
    );
    let big = points.iter().flatten().fold(0.0f64, |m, c| m.max(c.abs()));
    if !(4..=POINTS_MAX).contains(&points.len()) || big > POINTS_MAX_COORD {
        return;
    }
    let settings = MveeSettings {
        tolerance: 1e-3,
        ..MveeSettings::default()
    };
    let report = match mvee(&points, &settings) {
        Ok(r) => r,
        Err(e) => {
            assert!(
                matches!(e, Error::InvalidArgument(_) | Error::Singular(_)),
                "unexpected mvee error: {e}"
            );
            return;
        }
    };
    let e = &report.ellipsoid;
    assert!(
        e.center
            .iter()
            .chain(e.matrix.iter().flatten())
            .all(|x| x.is_finite()),
        "ellipsoid not finite: {e:?}"
    );
    let axes = e.semi_axes();
    assert!(
        axes.iter().all(|a| a.is_finite() && *a > 0.0) && axes[0] >= axes[1] && axes[1] >= axes[2],
        "semi-axes {axes:?} are not positive and descending"
    );
    let volume = e.volume();
    assert!(
        volume.is_finite() && volume > 0.0,
        "volume {volume} of a successful MVEE (semi-axes {axes:?})"
    );
    let r = nalgebra::Matrix3::from_fn(|i, j| e.rotation()[i][j]);
    assert!(
        (r.determinant() - 1.0).abs() <= 1e-9,
        "det R = {}",
        r.determinant()
    );
    if report.iterations < settings.max_iterations {
        assert!(
            report.achieved_tolerance <= settings.tolerance,
            "achieved tolerance {} above {} within the iteration budget",
            report.achieved_tolerance,
            settings.tolerance
        );
    }
    for (i, p) in points.iter().enumerate() {
        let level = e.level(*p);
        assert!(
            level <= 1.0 + 1e-6,
            "point {i} {p:?} is outside the MVEE: level {level} ({} points, {e:?})",
            points.len()
        );
    }
}
