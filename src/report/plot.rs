//! The report's figures as PNG files: line charts, stacked bars, orthographic
//! views of a mesh, and mask montages. Drawn with plotters into an RGB buffer
//! (text with the bundled DejaVu Sans, `data/fonts/`, so no system font is
//! needed) and written by [`crate::raster`].

use crate::mesh::Mesh;
use crate::raster::{self, Channels};
use crate::slice::mask::Mask;
use crate::{Error, Result};
use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

const FONT: &[u8] = include_bytes!("../../data/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

fn register_font() -> Result<()> {
    static OK: OnceLock<bool> = OnceLock::new();
    if *OK.get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok()) {
        Ok(())
    } else {
        Err(Error::Internal("the bundled font does not parse".into()))
    }
}

fn draw_err(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Internal(format!("drawing {what}: {e}"))
}

/// Render `draw` on a `w x h` white canvas and save it as PNG at `path`.
fn render(
    path: &Path,
    (w, h): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<()>,
) -> Result<()> {
    register_font()?;
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(&root)?;
        root.present().map_err(|e| draw_err("the canvas", e))?;
    }
    raster::write(path, w, h, Channels::Rgb, &buf)
}

/// The `i`-th colour of a palette that tells neighbours apart.
pub fn colour(i: usize) -> RGBColor {
    const C: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = C[i % C.len()];
    RGBColor(r, g, b)
}

/// A tick label for `v` on an axis spanning `span`: no more decimals than
/// the span needs.
fn tick(v: f64, span: f64) -> String {
    let d = if span >= 20.0 {
        0
    } else if span >= 2.0 {
        1
    } else {
        (2.0 - span.max(1e-12).log10().floor()).clamp(2.0, 9.0) as usize
    };
    format!("{v:.d$}")
}

/// A named polyline of a line chart.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// Points `(x, y)`, in order.
    pub points: Vec<(f64, f64)>,
}

fn span(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return None;
    }
    let pad = if hi > lo {
        0.03 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1.0)
    };
    Some((lo - pad, hi + pad))
}

/// A line chart of `series` (at least one point among them; non-finite
/// points are left out) with axis titles, saved as a PNG of `size` pixels.
pub fn line_chart(
    path: &Path,
    size: (u32, u32),
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[Series],
) -> Result<()> {
    let pts = || series.iter().flat_map(|s| s.points.iter());
    let (Some(xr), Some(yr)) = (span(pts().map(|p| p.0)), span(pts().map(|p| p.1))) else {
        return Err(Error::InvalidArgument(format!(
            "line chart {title:?} has no finite points"
        )));
    };
    render(path, size, |root| {
        let e = |x| draw_err(title, x);
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FAMILY, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style((FAMILY, 13))
            .x_label_formatter(&|v| tick(*v, xr.1 - xr.0))
            .y_label_formatter(&|v| tick(*v, yr.1 - yr.0))
            .draw()
            .map_err(e)?;
        for (i, s) in series.iter().enumerate() {
            let c = colour(i);
            chart
                .draw_series(LineSeries::new(
                    s.points
                        .iter()
                        .copied()
                        .filter(|p| p.0.is_finite() && p.1.is_finite()),
                    c.stroke_width(2),
                ))
                .map_err(e)?
                .label(s.name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(e)?;
        Ok(())
    })
}

/// Stacked bars: one bar per category, one coloured part per entry of
/// `parts` (`(name, value per category)`, values >= 0), saved as a PNG.
pub fn stacked_bars(
    path: &Path,
    size: (u32, u32),
    title: &str,
    y_desc: &str,
    categories: &[String],
    parts: &[(String, Vec<f64>)],
) -> Result<()> {
    let n = categories.len();
    if n == 0 || parts.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "bar chart {title:?} needs categories and parts"
        )));
    }
    if let Some((name, v)) = parts.iter().find(|(_, v)| v.len() != n) {
        return Err(Error::InvalidArgument(format!(
            "bar chart {title:?}: part {name:?} has {} values for {n} categories",
            v.len()
        )));
    }
    if let Some((name, _)) = parts
        .iter()
        .find(|(_, v)| v.iter().any(|x| !(x.is_finite() && *x >= 0.0)))
    {
        return Err(Error::InvalidArgument(format!(
            "bar chart {title:?}: part {name:?} has a negative or non-finite value"
        )));
    }
    let top = (0..n)
        .map(|i| parts.iter().map(|(_, v)| v[i]).sum::<f64>())
        .fold(0.0, f64::max);
    let top = if top > 0.0 { top * 1.25 } else { 1.0 };
    render(path, size, |root| {
        let e = |x| draw_err(title, x);
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FAMILY, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((0..n - 1).into_segmented(), 0.0..top)
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .y_desc(y_desc)
            .label_style((FAMILY, 13))
            .y_label_formatter(&|v| tick(*v, top))
            .x_labels(n)
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) | SegmentValue::Exact(i) => {
                    categories.get(*i).cloned().unwrap_or_default()
                }
                SegmentValue::Last => String::new(),
            })
            .draw()
            .map_err(e)?;
        let mut base = vec![0.0; n];
        for (k, (name, v)) in parts.iter().enumerate() {
            let c = colour(k);
            let bars: Vec<_> = (0..n)
                .map(|i| {
                    let r = Rectangle::new(
                        [
                            (SegmentValue::Exact(i), base[i]),
                            (SegmentValue::Exact(i + 1), base[i] + v[i]),
                        ],
                        c.filled(),
                    );
                    base[i] += v[i];
                    r
                })
                .collect();
            chart
                .draw_series(bars.into_iter().map(|mut r| {
                    r.set_margin(0, 0, 12, 12);
                    r
                }))
                .map_err(e)?
                .label(name.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()));
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(e)?;
        Ok(())
    })
}

/// Three orthographic views (top XY, front XZ, side YZ) at one scale: the
/// triangles of `hull` filled translucent, `points` as grey dots and
/// `markers` as red dots (all mm), saved as a PNG.
pub fn views(
    path: &Path,
    size: (u32, u32),
    title: &str,
    hull: &Mesh,
    points: &[[f64; 3]],
    markers: &[[f64; 3]],
) -> Result<()> {
    let all = || {
        hull.positions()
            .iter()
            .chain(points)
            .chain(markers)
            .filter(|p| p.iter().all(|c| c.is_finite()))
    };
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in all() {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    if !lo[0].is_finite() {
        return Err(Error::InvalidArgument(format!(
            "views {title:?}: nothing to draw"
        )));
    }
    let side = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max).max(1e-9) * 1.08;
    let mid: [f64; 3] = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
    let range = |a: usize| (mid[a] - side / 2.0)..(mid[a] + side / 2.0);
    render(path, size, |root| {
        let e = |x| draw_err(title, x);
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(title, (FAMILY, 20)).map_err(e)?;
        let panels = root.split_evenly((1, 3));
        for (panel, (ax, ay, name)) in panels.iter().zip([
            (0, 1, "top (x, y)"),
            (0, 2, "front (x, z)"),
            (1, 2, "side (y, z)"),
        ]) {
            let mut chart = ChartBuilder::on(panel)
                .caption(name, (FAMILY, 15))
                .margin(8)
                .x_label_area_size(28)
                .y_label_area_size(44)
                .build_cartesian_2d(range(ax), range(ay))
                .map_err(e)?;
            chart
                .configure_mesh()
                .label_style((FAMILY, 11))
                .x_labels(4)
                .y_labels(4)
                .draw()
                .map_err(e)?;
            let p = hull.positions();
            chart
                .draw_series(hull.faces().iter().map(|f| {
                    Polygon::new(
                        f.iter()
                            .map(|&v| (p[v as usize][ax], p[v as usize][ay]))
                            .collect::<Vec<_>>(),
                        RGBColor(31, 119, 180).mix(0.06).filled(),
                    )
                }))
                .map_err(e)?;
            chart
                .draw_series(
                    points
                        .iter()
                        .map(|q| Circle::new((q[ax], q[ay]), 1, RGBColor(90, 90, 90).filled())),
                )
                .map_err(e)?;
            chart
                .draw_series(
                    markers
                        .iter()
                        .map(|q| Circle::new((q[ax], q[ay]), 2, RGBColor(214, 39, 40).filled())),
                )
                .map_err(e)?;
        }
        Ok(())
    })
}

/// A montage of masks: one row per entry of `rows`, tiles side by side with a
/// 4-pixel gap, white on black as the masks' coverage (every mask of a row
/// must have the same side; rows may differ). Saved as a grey PNG.
pub fn montage(path: &Path, rows: &[Vec<&Mask>]) -> Result<()> {
    let gap = 4usize;
    let tile = rows
        .iter()
        .flat_map(|r| r.iter())
        .map(|m| m.n)
        .max()
        .ok_or_else(|| Error::InvalidArgument("a montage needs at least one mask".into()))?;
    let cols = rows.iter().map(|r| r.len()).max().unwrap_or(0);
    let w = cols * tile + (cols + 1) * gap;
    let h = rows.len() * tile + (rows.len() + 1) * gap;
    let mut img = vec![128u8; w * h];
    for (r, row) in rows.iter().enumerate() {
        for (c, m) in row.iter().enumerate() {
            if m.pixels.len() != m.n * m.n {
                return Err(Error::InvalidArgument(format!(
                    "mask {r},{c} has {} pixels for side {}",
                    m.pixels.len(),
                    m.n
                )));
            }
            let x0 = gap + c * (tile + gap);
            let y0 = gap + r * (tile + gap);
            for y in 0..tile {
                for x in 0..tile {
                    // Nearest-neighbour resampling for masks smaller than the tile.
                    let v = m.pixels[(y * m.n / tile) * m.n + x * m.n / tile];
                    let g = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                    img[(y0 + y) * w + x0 + x] = g;
                }
            }
        }
    }
    let size = |v: usize| {
        u32::try_from(v)
            .map_err(|_| Error::InvalidArgument(format!("a montage {w} x {h} pixels is too large")))
    };
    raster::write(path, size(w)?, size(h)?, Channels::Gray, &img)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(path: &Path) -> raster::Raster {
        raster::read(path).unwrap()
    }

    /// The RGB triples of an RGB raster.
    fn rgb(img: &raster::Raster) -> impl Iterator<Item = [u8; 3]> + '_ {
        assert_eq!(img.channels, Channels::Rgb);
        img.data.chunks_exact(3).map(|p| [p[0], p[1], p[2]])
    }

    #[test]
    fn charts_are_drawn_in_colour_where_the_data_is() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("l.png");
        let s = Series {
            name: "a".into(),
            points: (0..50)
                .map(|i| (i as f64, (i as f64 / 5.0).sin()))
                .collect(),
        };
        line_chart(&p, (400, 300), "t", "x", "y", &[s]).unwrap();
        let img = png(&p);
        assert_eq!((img.width, img.height), (400, 300));
        // The first palette colour appears (the line), and text was drawn (dark pixels).
        let c = colour(0);
        assert!(rgb(&img).any(|q| q == [c.0, c.1, c.2]));
        assert!(rgb(&img).filter(|q| q.iter().all(|&v| v < 60)).count() > 100);
        let none = Series {
            name: "n".into(),
            points: vec![(f64::NAN, 1.0)],
        };
        assert!(line_chart(&p, (400, 300), "t", "x", "y", &[none]).is_err());
    }

    #[test]
    fn stacked_bars_check_their_input() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("b.png");
        let cats = vec!["a".to_string(), "b".to_string()];
        stacked_bars(
            &p,
            (400, 300),
            "t",
            "kJ",
            &cats,
            &[("x".into(), vec![1.0, 2.0]), ("y".into(), vec![0.5, 0.0])],
        )
        .unwrap();
        let img = png(&p);
        let c = colour(1);
        assert!(rgb(&img).any(|q| q == [c.0, c.1, c.2]));
        let short = stacked_bars(&p, (400, 300), "t", "kJ", &cats, &[("x".into(), vec![1.0])]);
        assert!(short.unwrap_err().to_string().contains("1 values for 2"));
        let neg = stacked_bars(
            &p,
            (400, 300),
            "t",
            "kJ",
            &cats,
            &[("x".into(), vec![1.0, -1.0])],
        );
        assert!(neg.is_err());
    }

    #[test]
    fn a_montage_places_each_mask_in_its_tile() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.png");
        let full = Mask {
            n: 8,
            pixels: vec![1.0; 64],
            origin: [0.0; 2],
            pixel: 1.0,
        };
        let empty = Mask {
            pixels: vec![0.0; 64],
            ..full.clone()
        };
        montage(&p, &[vec![&full, &empty]]).unwrap();
        let img = png(&p);
        assert_eq!(img.channels, Channels::Gray);
        assert_eq!((img.width, img.height), (2 * 8 + 3 * 4, 8 + 2 * 4));
        assert_eq!(img.pixel(4, 4), Some(&[255][..]));
        assert_eq!(img.pixel(4 + 8 + 4, 4), Some(&[0][..]));
        assert_eq!(img.pixel(0, 0), Some(&[128][..]));
        assert!(montage(&p, &[]).is_err());
    }
}
