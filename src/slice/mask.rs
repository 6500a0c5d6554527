//! Layer Customised Masks (LCM, paper section 4.1 and Fig 9): a layer's oriented
//! polygons rasterised into an N x N image.
//!
//! * Frame: the model's XY box (the default: the same frame for every layer, so
//!   masks of different layers and poses line up) or the layer's own XY box.
//!   The box is made square (the longer side, centred) so pixels are square;
//!   pixel `(row, col)` covers `[x0 + col s, x0 + (col+1) s] x
//!   [y1 - (row+1) s, y1 - row s]` (row 0 at the top, +y up as in an image).
//! * [`MaskMode::Coverage`]: each pixel holds the exact fraction of its area
//!   inside the layer (signed-area accumulation along each edge, then a running
//!   sum per row; holes, being clockwise, subtract). So the sum of all pixels
//!   times the pixel area equals the layer's area (Eq 31) clipped to the frame,
//!   up to rounding.
//! * [`MaskMode::Binary`]: 1 where the pixel centre is inside (non-zero
//!   winding), else 0.
//!
//! Cost: O(N^2 + edges x pixels they cross); memory N^2 floats per layer.

use crate::slice::{Layer, Slices};
use crate::{Error, Result};
use std::path::Path;

/// Largest mask side accepted (16384^2 floats = 1 GiB).
pub const MAX_RESOLUTION: usize = 16384;

/// How pixels are valued.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MaskMode {
    /// 1 inside (pixel centre), 0 outside.
    Binary,
    /// Fraction of the pixel's area inside, in [0, 1].
    Coverage,
}

/// Which box the mask spans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MaskFrame {
    /// The model's XY box, the same for every layer (default).
    Model,
    /// The layer's own XY box.
    Layer,
}

/// An N x N mask, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Mask {
    /// Side in pixels.
    pub n: usize,
    /// Pixel values, `n * n`, row-major.
    pub pixels: Vec<f32>,
    /// Lower-left corner of the (square) frame, mesh units.
    pub origin: [f64; 2],
    /// Pixel side, mesh units.
    pub pixel: f64,
}

impl Mask {
    /// Sum of the pixels times the pixel area: the masked area (mesh units²).
    pub fn area(&self) -> f64 {
        self.pixels.iter().map(|&v| v as f64).sum::<f64>() * self.pixel * self.pixel
    }

    /// The mask as the 8-bit greyscale PNG the CLI writes (see [`encode_png`]).
    pub fn png(&self) -> Result<Vec<u8>> {
        encode_png(self.n, &self.pixels)
    }

    /// Write [`Mask::png`] to `path` (0 black outside, 255 white inside).
    pub fn save_png(&self, path: &Path) -> Result<()> {
        let bytes = self.png()?;
        std::fs::write(path, bytes).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// The 8-bit grey level of a mask value: `round(clamp(v, 0, 1) * 255)`, the
/// product taken in f32 and halves rounded away from zero (0 black outside,
/// 255 white inside). The one rounding rule of every mask image.
pub fn gray_level(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// The 8-bit greyscale PNG of an `n` x `n` mask (`pixels` row-major, row 0 at
/// the top), each pixel's level by [`gray_level`]: the bytes `morphwatt slice
/// --masks` writes ([`crate::raster::encode`]).
pub fn encode_png(n: usize, pixels: &[f32]) -> Result<Vec<u8>> {
    check_n(n)?;
    if pixels.len() != n * n {
        return Err(Error::InvalidArgument(format!(
            "a {n} x {n} mask has {} pixels, not {}",
            n * n,
            pixels.len()
        )));
    }
    let gray: Vec<u8> = pixels.iter().map(|&v| gray_level(v)).collect();
    // n <= MAX_RESOLUTION, so it fits a u32.
    crate::raster::encode(n as u32, n as u32, crate::raster::Channels::Gray, &gray)
}

/// The square frame `(origin, pixel)` over `[min, max]` for `n` pixels.
fn square_frame(min: [f64; 2], max: [f64; 2], n: usize) -> ([f64; 2], f64) {
    let side = (max[0] - min[0]).max(max[1] - min[1]);
    let side = if side > 0.0 { side } else { 1.0 };
    let cx = 0.5 * (min[0] + max[0]);
    let cy = 0.5 * (min[1] + max[1]);
    ([cx - 0.5 * side, cy - 0.5 * side], side / n as f64)
}

/// Refuse a mask side of 0 or above [`MAX_RESOLUTION`].
pub fn check_n(n: usize) -> Result<()> {
    if n == 0 || n > MAX_RESOLUTION {
        return Err(Error::InvalidArgument(format!(
            "mask resolution {n} must be 1 to {MAX_RESOLUTION}"
        )));
    }
    Ok(())
}

/// Mask of `layer` over the square frame with lower-left `origin` and pixel
/// side `pixel`.
pub fn rasterize(
    layer: &Layer,
    n: usize,
    origin: [f64; 2],
    pixel: f64,
    mode: MaskMode,
) -> Result<Mask> {
    check_n(n)?;
    if !(pixel.is_finite() && pixel > 0.0) {
        return Err(Error::InvalidArgument(format!(
            "pixel size {pixel} must be positive"
        )));
    }
    // Pixel coordinates: u = (x - x0)/s to the right, v = (y1 - y)/s down.
    let top = origin[1] + n as f64 * pixel;
    let to_px = |q: [f64; 2]| [(q[0] - origin[0]) / pixel, (top - q[1]) / pixel];
    let pixels = match mode {
        MaskMode::Coverage => coverage(layer, n, &to_px),
        MaskMode::Binary => binary(layer, n, &to_px),
    };
    Ok(Mask {
        n,
        pixels,
        origin,
        pixel,
    })
}

/// XY bounding box `(min, max)` of some loop points; the unit box when there
/// are none (an empty layer).
fn bbox<'a>(pts: impl Iterator<Item = &'a [f64; 2]>) -> ([f64; 2], [f64; 2]) {
    let (lo, hi) = pts.fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(lo, hi), q| {
            (
                [lo[0].min(q[0]), lo[1].min(q[1])],
                [hi[0].max(q[0]), hi[1].max(q[1])],
            )
        },
    );
    if lo[0].is_finite() {
        (lo, hi)
    } else {
        ([0.0; 2], [1.0; 2])
    }
}

/// The model's XY box: over every loop of every layer (mesh units).
pub fn model_box(slices: &Slices) -> ([f64; 2], [f64; 2]) {
    bbox(
        slices
            .layers
            .iter()
            .flat_map(|l| l.loops.iter().flat_map(|p| p.points.iter())),
    )
}

/// A layer's own XY box (mesh units).
pub fn layer_box(layer: &Layer) -> ([f64; 2], [f64; 2]) {
    bbox(layer.loops.iter().flat_map(|p| p.points.iter()))
}

/// Mask of `layer` over the square frame centred on the box `(min, max)`,
/// whose side is the box's longer side.
pub fn rasterize_in(
    layer: &Layer,
    n: usize,
    bounds: ([f64; 2], [f64; 2]),
    mode: MaskMode,
) -> Result<Mask> {
    check_n(n)?;
    let (origin, pixel) = square_frame(bounds.0, bounds.1, n);
    rasterize(layer, n, origin, pixel, mode)
}

/// Masks of every layer in one frame (`MaskFrame::Model`) or each in its own.
pub fn masks(slices: &Slices, n: usize, frame: MaskFrame, mode: MaskMode) -> Result<Vec<Mask>> {
    use rayon::prelude::*;
    check_n(n)?;
    let all = model_box(slices);
    slices
        .layers
        .par_iter()
        .map(|l| {
            let bounds = match frame {
                MaskFrame::Model => all,
                MaskFrame::Layer => layer_box(l),
            };
            rasterize_in(l, n, bounds, mode)
        })
        .collect()
}

/// Exact area coverage by signed-area accumulation: each edge piece inside a
/// pixel deposits `dv (1 - f)` there and `dv f` in the next pixel to the right,
/// `f` the piece's mean position across the pixel; a running sum along the row
/// then gives the winding-weighted coverage.
fn coverage(layer: &Layer, n: usize, to_px: &dyn Fn([f64; 2]) -> [f64; 2]) -> Vec<f32> {
    let w = n + 2;
    let mut acc = vec![0.0f64; n * w];
    for lp in &layer.loops {
        let m = lp.points.len();
        for i in 0..m {
            let a = to_px(lp.points[i]);
            let b = to_px(lp.points[(i + 1) % m]);
            deposit(&mut acc, n, w, a, b);
        }
    }
    let mut out = vec![0.0f32; n * n];
    for r in 0..n {
        let mut s = 0.0;
        for c in 0..n {
            s += acc[r * w + c];
            // v grows downward, so a counter-clockwise (in +y up) polygon has
            // positive accumulated dv on its left side: coverage is +s.
            out[r * n + c] = s.clamp(0.0, 1.0) as f32;
        }
    }
    out
}

fn deposit(acc: &mut [f64], n: usize, w: usize, a: [f64; 2], b: [f64; 2]) {
    let (v0, v1) = (a[1], b[1]);
    if v0 == v1 {
        return;
    }
    let (vlo, vhi) = (v0.min(v1).max(0.0), v0.max(v1).min(n as f64));
    if vlo >= vhi {
        return;
    }
    let dir = if v1 > v0 { 1.0 } else { -1.0 };
    let x_at = |v: f64| a[0] + (b[0] - a[0]) * (v - v0) / (v1 - v0);
    let r0 = vlo.floor() as usize;
    let r1 = (vhi.ceil() as usize).min(n);
    for r in r0..r1 {
        let (ya, yb) = ((r as f64).max(vlo), ((r + 1) as f64).min(vhi));
        if yb <= ya {
            continue;
        }
        let (xa, xb) = (x_at(ya), x_at(yb));
        let row = &mut acc[r * w..(r + 1) * w];
        // Split the piece at pixel columns; x clamped to [0, n] (area left of
        // the frame lands in column 0, right of it beyond the last column).
        let (xl, xr) = (xa.min(xb), xa.max(xb));
        let dy = (yb - ya) * dir;
        if xr - xl < 1e-300 || xl.floor() == xr.floor() || xr <= 0.0 || xl >= n as f64 {
            let xm = (0.5 * (xa + xb)).clamp(0.0, n as f64);
            put(row, n, xm, dy);
            continue;
        }
        // Walk the columns between xl and xr; dy is split in proportion to x.
        let mut x = xl;
        while x < xr {
            let next = (x.floor() + 1.0).min(xr);
            let part = dy * (next - x) / (xr - xl);
            put(row, n, (0.5 * (x + next)).clamp(0.0, n as f64), part);
            x = next;
        }
    }
}

/// Deposit `dy` for a piece at mean column position `xm` (clamped to [0, n]).
fn put(row: &mut [f64], n: usize, xm: f64, dy: f64) {
    if xm >= n as f64 {
        return; // right of the frame: covers nothing inside it
    }
    let c = xm.floor() as usize;
    let f = xm - c as f64;
    row[c] += dy * (1.0 - f);
    row[c + 1] += dy * f;
}

/// Pixel-centre sampling with the non-zero winding rule.
fn binary(layer: &Layer, n: usize, to_px: &dyn Fn([f64; 2]) -> [f64; 2]) -> Vec<f32> {
    let mut out = vec![0.0f32; n * n];
    let mut hits: Vec<(f64, i32)> = Vec::new();
    let edges: Vec<([f64; 2], [f64; 2])> = layer
        .loops
        .iter()
        .flat_map(|lp| {
            let m = lp.points.len();
            (0..m).map(move |i| (to_px(lp.points[i]), to_px(lp.points[(i + 1) % m])))
        })
        .collect();
    for r in 0..n {
        let v = r as f64 + 0.5;
        hits.clear();
        for &(a, b) in &edges {
            if (a[1] <= v) != (b[1] <= v) {
                let x = a[0] + (v - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                hits.push((x, if b[1] > a[1] { 1 } else { -1 }));
            }
        }
        hits.sort_by(|p, q| p.0.total_cmp(&q.0));
        let mut wind = 0;
        let mut k = 0;
        for c in 0..n {
            let u = c as f64 + 0.5;
            while k < hits.len() && hits[k].0 <= u {
                wind += hits[k].1;
                k += 1;
            }
            if wind != 0 {
                out[r * n + c] = 1.0;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gray_levels_round_half_away_from_zero_in_f32() {
        // 0.5 * 255 = 127.5 exactly in f32: the half goes up. 1/255 and 254/255
        // are the levels 1 and 254; values outside [0, 1] are clamped.
        assert_eq!(gray_level(0.5), 128);
        assert_eq!(gray_level(1.0 / 255.0), 1);
        assert_eq!(gray_level(254.0 / 255.0), 254);
        assert_eq!(gray_level(0.0), 0);
        assert_eq!(gray_level(1.0), 255);
        assert_eq!(gray_level(-3.0), 0);
        assert_eq!(gray_level(7.0), 255);
        // 0.3f32 (0.30000001192...) times 255 is 76.5 after f32 rounding: the
        // half goes up.
        assert_eq!(gray_level(0.3), 77);
    }

    /// The PNG the former encoder (the `image` crate 0.25.10's `PngEncoder`
    /// with its defaults) wrote for the ramp below, read back through
    /// `mw_mask_png` of the library built before the switch to `png`.
    const IMAGE_CRATE_RAMP: &str =
        "89504e470d0a1a0a0000000d4948445200000005000000050800000000a8047939\
        00000029494441547801011e00e1ff000000000d1a002633404d59006673808c9900a6b3bfccd900e6f2ffffff\
        71ee0c771b7513830000000049454e44ae426082";

    #[test]
    fn png_is_what_the_image_crate_wrote_and_decodes_to_the_levels() {
        // A 5 x 5 ramp with values outside [0, 1] at both ends.
        let n = 5;
        let pixels: Vec<f32> = (0..n * n).map(|i| i as f32 / 20.0 - 0.1).collect();
        let png = encode_png(n, &pixels).unwrap();
        let levels: Vec<u8> = pixels.iter().map(|&v| gray_level(v)).collect();
        let hex: String = png.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(hex, IMAGE_CRATE_RAMP.replace(' ', ""));
        let back = crate::raster::decode(&png, "ramp").unwrap();
        assert_eq!((back.width, back.height), (5, 5));
        assert_eq!(back.data, levels);
        let dir = tempfile::tempdir().unwrap();
        let mask = Mask {
            n,
            pixels,
            origin: [0.0; 2],
            pixel: 1.0,
        };
        let saved = dir.path().join("mask.png");
        mask.save_png(&saved).unwrap();
        assert_eq!(std::fs::read(&saved).unwrap(), png);
    }

    #[test]
    fn png_refuses_a_bad_size() {
        assert!(encode_png(0, &[]).is_err());
        assert!(encode_png(MAX_RESOLUTION + 1, &[]).is_err());
        let e = encode_png(3, &[0.0; 8]).unwrap_err().to_string();
        assert!(e.contains("9 pixels, not 8"), "{e}");
    }
}
