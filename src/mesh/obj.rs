//! Wavefront OBJ: positions (`v x y z [w]`) and faces (`f` with `i`, `i/t`,
//! `i//n` or `i/t/n` corners, 1-based or negative relative indices; polygons
//! fan-triangulated). Texture and normal indices are checked for syntax and
//! ignored, so they never split a vertex. Groups, objects, materials, smoothing
//! groups, lines and points are skipped. Vertices keep the file's order.
//!
//! Why not `tobj`: it renumbers vertices in first-use order per group, so the
//! file's vertex indices (which users pick morph handles by) are lost and
//! "keep the file's vertices" cannot be honoured; and its errors carry no line
//! number. This reader is one pass over the bytes with `str::parse::<f64>`.

use super::weld::weld_indexed;
use super::{Mesh, Raw};
use crate::error::{Error, Location, Result};
use std::io::Write;

pub(super) fn read(bytes: &[u8], name: &str, weld: bool) -> Result<Raw> {
    let err = |line: usize, msg: String| Error::parse(name, Location::Line(line), msg);
    let mut positions: Vec<[f64; 3]> = Vec::with_capacity(bytes.len() / 64);
    let mut faces: Vec<[u32; 3]> = Vec::with_capacity(bytes.len() / 32);
    let (mut n_vt, mut n_vn) = (0i64, 0i64);
    // Positive indices past the vertices read so far (forward references):
    // checked once the whole file is read. (line, index)
    let mut forward: Vec<(usize, i64)> = Vec::new();
    let mut corner: Vec<u32> = Vec::with_capacity(8);
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = i + 1;
        let text = match std::str::from_utf8(raw) {
            Ok(t) => t,
            // Non-UTF-8 bytes are allowed in comments and names only.
            Err(_) => {
                let t = String::from_utf8_lossy(raw);
                let kw = t.split_whitespace().next().unwrap_or("");
                if matches!(kw, "v" | "f" | "vt" | "vn") {
                    return Err(err(line, format!("`{kw}` line is not valid text")));
                }
                continue;
            }
        };
        let text = text.split('#').next().unwrap_or("");
        let mut words = text.split_ascii_whitespace();
        let Some(kw) = words.next() else { continue };
        match kw {
            "v" => {
                let mut p = [0.0; 3];
                for (k, slot) in p.iter_mut().enumerate() {
                    let Some(tok) = words.next() else {
                        return Err(err(
                            line,
                            format!("bad vertex `{}`: {k} coordinates, 3 needed", text.trim()),
                        ));
                    };
                    *slot = tok.parse::<f64>().map_err(|_| {
                        err(
                            line,
                            format!("bad vertex `{}`: `{tok}` is not a number", text.trim()),
                        )
                    })?;
                    if !slot.is_finite() {
                        return Err(err(line, format!("non-finite vertex coordinate ({tok})")));
                    }
                }
                positions.push(p);
            }
            "vt" => n_vt += 1,
            "vn" => n_vn += 1,
            "f" => {
                corner.clear();
                let nv = positions.len() as i64;
                for tok in words {
                    let mut parts = tok.split('/');
                    let mut resolved = 0u32;
                    for k in 0..3 {
                        let Some(part) = parts.next() else { break };
                        if part.is_empty() {
                            if k == 0 {
                                return Err(err(
                                    line,
                                    format!("bad face index `{tok}`: no vertex index"),
                                ));
                            }
                            continue;
                        }
                        let x: i64 = part.parse().map_err(|_| {
                            err(
                                line,
                                format!("bad face index `{tok}`: `{part}` is not an integer"),
                            )
                        })?;
                        let (count, kind) = match k {
                            0 => (nv, "vertex"),
                            1 => (n_vt, "texture"),
                            _ => (n_vn, "normal"),
                        };
                        if x == 0 {
                            return Err(err(
                                line,
                                format!("face index 0 in `{tok}`: OBJ indices start at 1"),
                            ));
                        }
                        if x < 0 && x < -count {
                            return Err(err(
                                line,
                                format!("face {kind} index {x} in `{tok}` is out of range ({count} {kind}s defined so far)"),
                            ));
                        }
                        if k == 0 {
                            let idx = if x < 0 { count + x } else { x - 1 };
                            if x > 0 && x > count {
                                forward.push((line, x));
                            }
                            if idx >= super::MAX_VERTICES as i64 {
                                return Err(err(
                                    line,
                                    format!("face index {x} exceeds the vertex limit"),
                                ));
                            }
                            resolved = idx as u32;
                        }
                    }
                    if parts.next().is_some() {
                        return Err(err(
                            line,
                            format!("bad face index `{tok}`: more than three parts"),
                        ));
                    }
                    corner.push(resolved);
                }
                if corner.len() < 3 {
                    return Err(err(
                        line,
                        format!("face with {} corners; at least 3 are needed", corner.len()),
                    ));
                }
                for j in 1..corner.len() - 1 {
                    faces.push([corner[0], corner[j], corner[j + 1]]);
                }
            }
            _ => {}
        }
    }
    let nv = positions.len() as i64;
    if let Some(&(line, x)) = forward.iter().find(|&&(_, x)| x > nv) {
        return Err(err(
            line,
            format!("face vertex index {x} is out of range ({nv} vertices in the file)"),
        ));
    }
    if faces.is_empty() {
        return Err(Error::parse(
            name,
            Location::Whole,
            "OBJ has no faces (`f` lines)",
        ));
    }
    if positions.len() > super::MAX_VERTICES {
        return Err(Error::InvalidMesh("too many vertices".into()));
    }
    if weld {
        Ok(weld_indexed(&positions, &faces))
    } else {
        Ok((positions, faces))
    }
}

/// Write OBJ: `v x y z` with shortest round-trip decimals, `f a b c` 1-based.
pub(super) fn write(w: &mut impl Write, m: &Mesh) -> std::io::Result<()> {
    writeln!(w, "# written by morphwatt {}", env!("CARGO_PKG_VERSION"))?;
    writeln!(
        w,
        "# {} vertices, {} triangles",
        m.vertex_count(),
        m.face_count()
    )?;
    for p in m.positions() {
        writeln!(w, "v {:?} {:?} {:?}", p[0], p[1], p[2])?;
    }
    for f in m.faces() {
        writeln!(w, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
    }
    Ok(())
}
