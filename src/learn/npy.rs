//! NumPy `.npy` arrays (format 1.0, C order, little-endian) in memory, for
//! the data set's files (`numpy.load` reads them), through the `npyz` crate.

use crate::{Error, Result};
use npyz::WriterBuilder;

/// The `.npy` bytes of `data` with `shape` (whose product is `data.len()`).
pub fn to_bytes<T: npyz::AutoSerialize + Clone>(shape: &[usize], data: &[T]) -> Result<Vec<u8>> {
    if shape.iter().product::<usize>() != data.len() {
        return Err(Error::Internal(format!(
            "an array of shape {shape:?} given {} values",
            data.len()
        )));
    }
    let mut bytes = Vec::new();
    let io = |e: std::io::Error| Error::Internal(format!("writing an npy array: {e}"));
    let shape: Vec<u64> = shape.iter().map(|&n| n as u64).collect();
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&shape)
        .writer(&mut bytes)
        .begin_nd()
        .map_err(io)?;
    w.extend(data.iter().cloned()).map_err(io)?;
    w.finish().map_err(io)?;
    Ok(bytes)
}

/// The array in `bytes` (named `name` in errors) with its shape, refused
/// unless its element type is `T` and its shape is `shape` (`None`: any
/// length along that axis).
pub fn from_bytes<T: npyz::Deserialize>(
    bytes: &[u8],
    name: &str,
    shape: &[Option<usize>],
) -> Result<(Vec<usize>, Vec<T>)> {
    let bad = |m: String| Error::InvalidArgument(format!("{name}: {m}"));
    check_header(bytes).map_err(bad)?;
    let f = npyz::NpyFile::new(bytes).map_err(|e| bad(format!("not an npy array ({e})")))?;
    let got: Vec<usize> = f.shape().iter().map(|&n| n as usize).collect();
    let fits = got.len() == shape.len()
        && got
            .iter()
            .zip(shape)
            .all(|(g, s)| s.is_none_or(|s| s == *g));
    if !fits {
        return Err(bad(format!("shape {got:?}, expected {shape:?}")));
    }
    // The header's shape must fit the bytes there are, before anything is
    // allocated for it.
    let need = got
        .iter()
        .try_fold(std::mem::size_of::<T>(), |a, &n| a.checked_mul(n));
    if need.is_none_or(|n| n > bytes.len()) {
        return Err(bad(format!(
            "shape {got:?} needs more than the file's {} bytes",
            bytes.len()
        )));
    }
    let dtype = f.dtype();
    let data = f.into_vec::<T>().map_err(|e| {
        bad(format!(
            "element type {dtype:?} unreadable as expected ({e})"
        ))
    })?;
    Ok((got, data))
}

/// The header of an npy file is a Python dict literal; `npyz` parses it
/// with a general literal parser whose time grows exponentially with nested
/// brackets (a 389-byte header of `[[[[...` took over 30 s). Refuse, before
/// that parser, any header but the flat form NumPy writes: `{'descr': ...,
/// 'fortran_order': ..., 'shape': (...), }`, ASCII, one brace pair, one
/// pair of parentheses, no brackets, at most 64 KiB.
fn check_header(bytes: &[u8]) -> std::result::Result<(), String> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err("not an npy array (no \\x93NUMPY magic)".into());
    }
    let (len, start): (usize, usize) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(format!("npy format version {v} is not 1, 2 or 3")),
    };
    let header = bytes
        .get(start..start.saturating_add(len))
        .ok_or("the npy header runs past the end of the file")?;
    let count = |c: u8| header.iter().filter(|&&b| b == c).count();
    let flat = len <= 65536
        && header.is_ascii()
        && count(b'{') == 1
        && count(b'}') == 1
        && count(b'(') == 1
        && count(b')') == 1
        && count(b'[') == 0
        && count(b']') == 0;
    if !flat {
        return Err("the npy header is not the flat dict NumPy writes".into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_round_trip_and_wrong_shapes_or_types_are_refused() {
        let a: Vec<f32> = (0..6).map(|i| i as f32 * 0.5).collect();
        let b = to_bytes(&[2, 3], &a).unwrap();
        // The npy magic and version 1.0.
        assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
        let (shape, back) = from_bytes::<f32>(&b, "a.npy", &[None, Some(3)]).unwrap();
        assert_eq!((shape, back), (vec![2, 3], a.clone()));
        assert!(from_bytes::<f32>(&b, "a.npy", &[None, Some(4)]).is_err());
        assert!(from_bytes::<f64>(&b, "a.npy", &[None, Some(3)]).is_err());
        assert!(from_bytes::<f32>(&b[..b.len() - 1], "a.npy", &[None, Some(3)]).is_err());
        assert!(from_bytes::<f32>(b"not npy", "a.npy", &[None]).is_err());
        assert!(to_bytes(&[2, 2], &a).is_err());
    }
}
