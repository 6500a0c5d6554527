//! The extruded bead: the cross-section a line of width `w` at layer height
//! `d` deposits, and how far apart neighbouring lines lie, as Slic3r and
//! PrusaSlicer model it (their `Flow`): a rectangle with semicircular ends,
//!
//! ```text
//! A = (w - d) d + pi d^2 / 4        (mm^2, the volume per mm of line)
//! s = w - d (1 - pi / 4)            (mm, centre-to-centre spacing)
//! ```
//!
//! so that lines `s` apart overlap where their round sides meet and a solid
//! region of area `S` filled with them holds `S d` of plastic (`A / s = d`).
//! A line no wider than the layer is high is round (`A = pi w^2 / 4`,
//! `s = w`).

/// A bead of width `width_mm` at `height_mm`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bead {
    /// Line width w, mm.
    pub width_mm: f64,
    /// Layer height d, mm.
    pub height_mm: f64,
}

impl Bead {
    /// Cross-section A, mm^2 (the module doc).
    pub fn area_mm2(&self) -> f64 {
        let (w, d) = (self.width_mm, self.height_mm);
        if w <= d {
            std::f64::consts::FRAC_PI_4 * w * w
        } else {
            (w - d) * d + std::f64::consts::FRAC_PI_4 * d * d
        }
    }

    /// Centre-to-centre spacing s of neighbouring lines, mm (the module doc).
    pub fn spacing_mm(&self) -> f64 {
        let (w, d) = (self.width_mm, self.height_mm);
        if w <= d {
            w
        } else {
            w - d * (1.0 - std::f64::consts::FRAC_PI_4)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_at_their_spacing_fill_a_layer_exactly() {
        // A / s = d: the solid fill deposits the layer's volume.
        for (w, d) in [(0.4, 0.2), (0.45, 0.1), (0.8, 0.3)] {
            let b = Bead {
                width_mm: w,
                height_mm: d,
            };
            assert!((b.area_mm2() / b.spacing_mm() - d).abs() < 1e-12);
        }
        // A line no wider than high is round: pi w^2 / 4 at spacing w.
        let round = Bead {
            width_mm: 0.3,
            height_mm: 0.3,
        };
        assert!((round.area_mm2() - std::f64::consts::PI * 0.0225).abs() < 1e-15);
        assert_eq!(round.spacing_mm(), 0.3);
        // PrusaSlicer's figures for a 0.45 mm line at 0.2 mm: spacing
        // 0.45 - 0.2 (1 - pi/4) = 0.40708 mm.
        let b = Bead {
            width_mm: 0.45,
            height_mm: 0.2,
        };
        assert!((b.spacing_mm() - 0.407_079_632_679_489_6).abs() < 1e-12);
    }
}
