//! Multi-scale 3 x 3 convolution features of a Layer Customised Mask (paper
//! Fig 9 c, f, i).
//!
//! Scale 0 is the mask itself; scale `s + 1` is scale `s` average-pooled over
//! 2 x 2 blocks (side `ceil(n / 2)`, pixels past the edge count as 0, so
//! `sum * pixel^2`, the masked area, is the same at every scale). Each scale is
//! convolved with the fixed 3 x 3 kernels of [`KERNELS`] (cross-correlation,
//! as in CNNs: `out[i][j] = sum_{a,b} k[a][b] in[i + a - 1][j + b - 1]`, zero
//! padding, output the size of the input). Rows run downwards (row 0 at the top,
//! +y up), columns to the right (+x).
//!
//! | kernel | weights (rows top to bottom) | responds to |
//! |---|---|---|
//! | `smooth` | `[1 2 1; 2 4 2; 1 2 1] / 16` | binomial (Gaussian) blur; keeps the sum |
//! | `sobel_x` | `[-1 0 1; -2 0 2; -1 0 1]` | d/dx: +4 across a 0 to 1 step to the right |
//! | `sobel_y` | `[1 2 1; 0 0 0; -1 -2 -1]` | d/dy (+y up): +4 across a step upwards |
//! | `laplacian` | `[0 1 0; 1 -4 1; 0 1 0]` | curvature: 0 on flat and linear regions |
//!
//! These are the features the learned predictor (a later issue) takes with
//! `h_n` and the print settings.

use super::mask::Mask;
use crate::{Error, Result};

/// A named 3 x 3 kernel, rows top to bottom.
pub type Kernel = (&'static str, [[f32; 3]; 3]);

/// The kernels applied at every scale (see the module documentation).
pub const KERNELS: [Kernel; 4] = [
    (
        "smooth",
        [
            [1.0 / 16.0, 2.0 / 16.0, 1.0 / 16.0],
            [2.0 / 16.0, 4.0 / 16.0, 2.0 / 16.0],
            [1.0 / 16.0, 2.0 / 16.0, 1.0 / 16.0],
        ],
    ),
    (
        "sobel_x",
        [[-1.0, 0.0, 1.0], [-2.0, 0.0, 2.0], [-1.0, 0.0, 1.0]],
    ),
    (
        "sobel_y",
        [[1.0, 2.0, 1.0], [0.0, 0.0, 0.0], [-1.0, -2.0, -1.0]],
    ),
    (
        "laplacian",
        [[0.0, 1.0, 0.0], [1.0, -4.0, 1.0], [0.0, 1.0, 0.0]],
    ),
];

/// Most scales [`features`] computes (a 16384 mask pools to 1 x 1 after 14).
pub const MAX_SCALES: usize = 16;

/// One scale of the pyramid: the pooled mask and its responses.
#[derive(Clone, Debug, PartialEq)]
pub struct Scale {
    /// Side in pixels.
    pub n: usize,
    /// Pixel side (mesh units): the mask's pixel times 2^scale.
    pub pixel: f64,
    /// The pooled mask, `n * n`, row-major.
    pub pooled: Vec<f32>,
    /// One response map per kernel of [`KERNELS`], in that order, `n * n` each.
    pub maps: Vec<Vec<f32>>,
}

/// The multi-scale features of one mask.
#[derive(Clone, Debug, PartialEq)]
pub struct Features {
    /// Scales 0 (full resolution) and up.
    pub scales: Vec<Scale>,
}

impl Features {
    /// A fixed-length summary: for every scale, then every kernel, the mean
    /// response and the mean absolute response (`4 * 2 * scales` values).
    pub fn summary(&self) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.scales.len() * KERNELS.len() * 2);
        for s in &self.scales {
            for m in &s.maps {
                let n = m.len().max(1) as f64;
                v.push(m.iter().map(|&x| x as f64).sum::<f64>() / n);
                v.push(m.iter().map(|&x| (x as f64).abs()).sum::<f64>() / n);
            }
        }
        v
    }
}

/// 3 x 3 cross-correlation with zero padding (see the module documentation).
pub fn convolve(input: &[f32], n: usize, k: &[[f32; 3]; 3]) -> Vec<f32> {
    let mut out = vec![0f32; n * n];
    for i in 0..n {
        for j in 0..n {
            let mut s = 0f32;
            for (a, row) in k.iter().enumerate() {
                let Some(ii) = (i + a).checked_sub(1).filter(|&r| r < n) else {
                    continue;
                };
                for (b, &w) in row.iter().enumerate() {
                    if let Some(jj) = (j + b).checked_sub(1).filter(|&c| c < n) {
                        s += w * input[ii * n + jj];
                    }
                }
            }
            out[i * n + j] = s;
        }
    }
    out
}

/// 2 x 2 average pooling to side `ceil(n / 2)`, pixels past the edge as 0.
pub fn pool(input: &[f32], n: usize) -> Vec<f32> {
    let m = n.div_ceil(2);
    let mut out = vec![0f32; m * m];
    for i in 0..n {
        for j in 0..n {
            out[(i / 2) * m + j / 2] += 0.25 * input[i * n + j];
        }
    }
    out
}

/// Features of `mask` at `scales` scales (the paper shows three).
///
/// # Errors
/// [`Error::InvalidArgument`] for 0 scales or more than [`MAX_SCALES`], or a
/// mask whose pixel buffer is not `n * n`.
pub fn features(mask: &Mask, scales: usize) -> Result<Features> {
    if scales == 0 || scales > MAX_SCALES {
        return Err(Error::InvalidArgument(format!(
            "scales {scales} must be 1 to {MAX_SCALES}"
        )));
    }
    if mask.pixels.len() != mask.n * mask.n {
        return Err(Error::InvalidArgument(format!(
            "mask has {} pixels, not {} x {}",
            mask.pixels.len(),
            mask.n,
            mask.n
        )));
    }
    let mut out = Vec::with_capacity(scales);
    let (mut cur, mut n, mut pixel) = (mask.pixels.clone(), mask.n, mask.pixel);
    for s in 0..scales {
        if s > 0 {
            cur = pool(&cur, n);
            n = n.div_ceil(2);
            pixel *= 2.0;
        }
        let maps = KERNELS.iter().map(|(_, k)| convolve(&cur, n, k)).collect();
        out.push(Scale {
            n,
            pixel,
            pooled: cur.clone(),
            maps,
        });
    }
    Ok(Features { scales: out })
}
