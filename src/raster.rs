//! 8-bit rasters as PNG: the one PNG writer of morphwatt (layer masks, the
//! report's figures) and the reader that checks what it wrote.
//!
//! Encoded with the `png` crate (the encoder the `image` crate wraps) with
//! fast deflate and adaptive filtering, `image`'s defaults, so the bytes are
//! those `image` would write; `png` alone because nothing here needs image
//! processing, only 8-bit greyscale and RGB files.

use crate::{Error, Result};
use std::io::Cursor;
use std::path::Path;

/// The channels of an 8-bit raster.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channels {
    /// One byte per pixel, 0 black to 255 white.
    Gray,
    /// Three bytes per pixel, red, green, blue.
    Rgb,
}

impl Channels {
    /// Bytes per pixel.
    pub fn bytes(self) -> usize {
        match self {
            Channels::Gray => 1,
            Channels::Rgb => 3,
        }
    }
}

/// A decoded 8-bit raster: `width` x `height` pixels, row-major from the top
/// row, `channels.bytes()` bytes each.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Raster {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Greyscale or RGB.
    pub channels: Channels,
    /// `width * height * channels.bytes()` bytes.
    pub data: Vec<u8>,
}

impl Raster {
    /// The bytes of pixel (`x`, `y`), `y` counted from the top; `None` outside.
    pub fn pixel(&self, x: u32, y: u32) -> Option<&[u8]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let b = self.channels.bytes();
        let i = (y as usize * self.width as usize + x as usize) * b;
        self.data.get(i..i + b)
    }
}

/// The PNG file of a `width` x `height` raster of `channels` (`data` row-major
/// from the top row). Refuses a zero size and a `data` of the wrong length.
pub fn encode(width: u32, height: u32, channels: Channels, data: &[u8]) -> Result<Vec<u8>> {
    let needed = width as usize * height as usize * channels.bytes();
    if width == 0 || height == 0 || data.len() != needed {
        return Err(Error::InvalidArgument(format!(
            "a {width} x {height} {channels:?} raster has {needed} bytes, not {}",
            data.len()
        )));
    }
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, width, height);
    enc.set_color(match channels {
        Channels::Gray => png::ColorType::Grayscale,
        Channels::Rgb => png::ColorType::Rgb,
    });
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    enc.set_filter(png::Filter::Adaptive);
    enc.write_header()
        .and_then(|mut w| {
            w.write_image_data(data)?;
            w.finish()
        })
        .map_err(|e| Error::Internal(format!("PNG encoding: {e}")))?;
    Ok(out)
}

/// Writes the PNG of [`encode`] to `path` (created or truncated).
pub fn write(path: &Path, width: u32, height: u32, channels: Channels, data: &[u8]) -> Result<()> {
    let bytes = encode(width, height, channels, data)?;
    std::fs::write(path, bytes).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Decodes an 8-bit greyscale or RGB PNG (what [`encode`] writes; palette,
/// alpha and 16-bit files are refused). `source_name` names it in errors.
pub fn decode(bytes: &[u8], source_name: &str) -> Result<Raster> {
    let parse = |message: String| Error::Parse {
        source_name: source_name.to_string(),
        location: crate::error::Location::Whole,
        message,
    };
    let mut reader = png::Decoder::new(Cursor::new(bytes))
        .read_info()
        .map_err(|e| parse(format!("not a PNG file: {e}")))?;
    let info = reader.info();
    let (width, height) = (info.width, info.height);
    let channels = match (info.color_type, info.bit_depth) {
        (png::ColorType::Grayscale, png::BitDepth::Eight) => Channels::Gray,
        (png::ColorType::Rgb, png::BitDepth::Eight) => Channels::Rgb,
        (c, d) => {
            return Err(parse(format!(
                "a {c:?} PNG of depth {d:?}, not 8-bit grey or RGB"
            )))
        }
    };
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| parse("the image is too large".into()))?;
    let mut data = vec![0; size];
    let frame = reader
        .next_frame(&mut data)
        .map_err(|e| parse(format!("corrupt PNG data: {e}")))?;
    data.truncate(frame.buffer_size());
    Ok(Raster {
        width,
        height,
        channels,
        data,
    })
}

/// Reads and decodes the PNG file at `path` (see [`decode`]).
pub fn read(path: &Path) -> Result<Raster> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode(&bytes, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_is_encoded_decodes_to_the_same_pixels() {
        // A 7 x 3 gradient in both channel layouts (odd width: no row padding
        // is hidden by a square).
        for channels in [Channels::Gray, Channels::Rgb] {
            let n = 7 * 3 * channels.bytes();
            let data: Vec<u8> = (0..n).map(|i| (i * 37 % 256) as u8).collect();
            let png = encode(7, 3, channels, &data).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
            let back = decode(&png, "mem").unwrap();
            assert_eq!((back.width, back.height, back.channels), (7, 3, channels));
            assert_eq!(back.data, data);
            let b = channels.bytes();
            assert_eq!(back.pixel(6, 2).unwrap(), &data[n - b..]);
            assert_eq!(back.pixel(7, 0), None);
        }
    }

    #[test]
    fn wrong_sizes_and_non_png_bytes_are_refused() {
        assert!(encode(2, 2, Channels::Rgb, &[0; 4])
            .unwrap_err()
            .to_string()
            .contains("12 bytes"));
        assert!(encode(0, 2, Channels::Gray, &[]).is_err());
        let e = decode(b"GIF89a", "x.png").unwrap_err().to_string();
        assert!(e.starts_with("x.png: ") && e.contains("not a PNG"), "{e}");
        // A valid file cut short: the pixel data is missing.
        let png = encode(4, 4, Channels::Gray, &[9; 16]).unwrap();
        assert!(decode(&png[..png.len() - 20], "cut.png").is_err());
    }
}
