//! Point files: one point per line, the input of the enclosing ellipsoid
//! (`morphwatt mvee`, Eq 5-6) when it is not a mesh.

use crate::error::{Error, Location};
use crate::Result;

/// Parse a point file: one point per line as `x y z` separated by whitespace
/// (commas are accepted as separators too); `#` starts a comment; blank lines
/// are skipped.
///
/// # Errors
/// [`Error::Parse`] naming the 1-based line: a field that is not a number, a
/// line without exactly 3 numbers, or a NaN / infinite coordinate.
pub fn read_points(text: &str) -> Result<Vec<[f64; 3]>> {
    read_points_named(text, "<points>")
}

/// [`read_points`] with a source name (a file name) for the error messages.
///
/// # Errors
/// As [`read_points`].
pub fn read_points_named(text: &str, source_name: &str) -> Result<Vec<[f64; 3]>> {
    let mut out = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("");
        let fields: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        if fields.is_empty() {
            continue;
        }
        let at = Location::Line(k + 1);
        if fields.len() != 3 {
            return Err(Error::parse(
                source_name,
                at,
                format!("expected 3 numbers (x y z), found {} fields", fields.len()),
            ));
        }
        let mut p = [0.0; 3];
        for (i, s) in fields.iter().enumerate() {
            let v: f64 = s
                .parse()
                .map_err(|_| Error::parse(source_name, at, format!("{:?} is not a number", s)))?;
            if !v.is_finite() {
                return Err(Error::parse(
                    source_name,
                    at,
                    format!(
                        "coordinate {} of point {} is {v}, not finite",
                        ["x", "y", "z"][i],
                        out.len()
                    ),
                ));
            }
            p[i] = v;
        }
        out.push(p);
    }
    if out.is_empty() {
        return Err(Error::parse(source_name, Location::Whole, "no points"));
    }
    Ok(out)
}
