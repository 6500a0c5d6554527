//! Wavefront OBJ through `tobj`: positions (`v`) and faces (`f`, polygons
//! fan-triangulated); texture and normal indices are parsed and ignored, so they
//! never split a vertex. Groups and objects are merged into one mesh.
//!
//! `tobj` reports what went wrong but not where; when it fails (or a coordinate
//! is not finite) a small scan of the text finds the first offending line, so
//! errors name the line.

use super::weld::Welder;
use super::Mesh;
use crate::error::{Error, Location, Result};
use std::io::Write;

pub(super) fn read(bytes: &[u8], name: &str, weld: bool) -> Result<(Vec<[f64; 3]>, Vec<[u32; 3]>)> {
    let opts = tobj::LoadOptions {
        single_index: false,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let mut cursor = std::io::Cursor::new(bytes);
    let loaded = tobj::load_obj_buf(&mut cursor, &opts, |_| Ok(Default::default()));
    let models = match loaded {
        Ok((models, _materials)) => models,
        Err(e) => return Err(locate(bytes, name, &e.to_string())),
    };
    let total_faces: usize = models.iter().map(|m| m.mesh.indices.len() / 3).sum();
    let total_pos: usize = models.iter().map(|m| m.mesh.positions.len() / 3).sum();
    if total_faces == 0 {
        return Err(Error::parse(name, Location::Whole, "OBJ has no faces (`f` lines)"));
    }
    let mut faces = Vec::with_capacity(total_faces);
    let positions = if weld {
        let mut welder = Welder::with_capacity(total_pos);
        for m in &models {
            let p = &m.mesh.positions;
            let mut local = Vec::with_capacity(p.len() / 3);
            for c in p.chunks_exact(3) {
                let q = [c[0], c[1], c[2]];
                if let Some(bad) = q.iter().find(|x| !x.is_finite()) {
                    return Err(non_finite(bytes, name, *bad));
                }
                local.push(welder.insert(q));
            }
            for t in m.mesh.indices.chunks_exact(3) {
                faces.push([local[t[0] as usize], local[t[1] as usize], local[t[2] as usize]]);
            }
        }
        welder.into_positions()
    } else {
        let mut positions = Vec::with_capacity(total_pos);
        for m in &models {
            let base = positions.len() as u32;
            for c in m.mesh.positions.chunks_exact(3) {
                let q = [c[0], c[1], c[2]];
                if let Some(bad) = q.iter().find(|x| !x.is_finite()) {
                    return Err(non_finite(bytes, name, *bad));
                }
                positions.push(q);
            }
            for t in m.mesh.indices.chunks_exact(3) {
                faces.push([base + t[0], base + t[1], base + t[2]]);
            }
        }
        positions
    };
    if positions.len() > super::MAX_VERTICES {
        return Err(Error::InvalidMesh("too many vertices".into()));
    }
    Ok((positions, faces))
}

fn lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &str)> {
    bytes
        .split(|&b| b == b'\n')
        .enumerate()
        .map(|(i, l)| (i + 1, std::str::from_utf8(l).unwrap_or("\u{fffd}").trim()))
}

fn non_finite(bytes: &[u8], name: &str, value: f64) -> Error {
    for (n, l) in lines(bytes) {
        if let Some(rest) = l.strip_prefix("v ").or_else(|| l.strip_prefix("v\t")) {
            if rest
                .split_whitespace()
                .take(3)
                .any(|t| t.parse::<f64>().map(|x| !x.is_finite()).unwrap_or(false))
            {
                return Error::parse(name, Location::Line(n), format!("non-finite vertex coordinate ({value})"));
            }
        }
    }
    Error::parse(name, Location::Whole, format!("non-finite vertex coordinate ({value})"))
}

/// Find the first line that explains tobj's error `what`.
fn locate(bytes: &[u8], name: &str, what: &str) -> Error {
    let total_v = lines(bytes).filter(|(_, l)| is_kw(l, "v")).count();
    let (mut nv, mut nvt, mut nvn) = (0i64, 0i64, 0i64);
    for (n, l) in lines(bytes) {
        let mut words = l.split_whitespace();
        let Some(kw) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        match kw {
            "v" => {
                nv += 1;
                if rest.len() < 3 || rest.iter().take(3).any(|t| t.parse::<f64>().is_err()) {
                    return Error::parse(name, Location::Line(n), format!("bad vertex `{l}`: {what}"));
                }
            }
            "vt" => nvt += 1,
            "vn" => {
                nvn += 1;
                if rest.len() < 3 || rest.iter().take(3).any(|t| t.parse::<f64>().is_err()) {
                    return Error::parse(name, Location::Line(n), format!("bad normal `{l}`: {what}"));
                }
            }
            "f" => {
                for tok in &rest {
                    for (k, part) in tok.split('/').enumerate() {
                        if part.is_empty() {
                            continue;
                        }
                        let Ok(x) = part.parse::<i64>() else {
                            return Error::parse(name, Location::Line(n), format!("bad face index `{tok}`: {what}"));
                        };
                        let (count, limit, kind) = match k {
                            0 => (nv, total_v as i64, "vertex"),
                            1 => (nvt, i64::MAX, "texture"),
                            _ => (nvn, i64::MAX, "normal"),
                        };
                        if x == 0 {
                            return Error::parse(
                                name,
                                Location::Line(n),
                                format!("face index 0 in `{tok}`: OBJ indices start at 1"),
                            );
                        }
                        if (x < 0 && -x > count) || (x > 0 && k == 0 && x > limit) {
                            return Error::parse(
                                name,
                                Location::Line(n),
                                format!(
                                    "face {kind} index {x} in `{tok}` is out of range ({} {kind}s defined)",
                                    if x < 0 { count } else { limit }
                                ),
                            );
                        }
                        if k > 2 {
                            return Error::parse(name, Location::Line(n), format!("bad face index `{tok}`"));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Error::parse(name, Location::Whole, what.to_string())
}

fn is_kw(l: &str, kw: &str) -> bool {
    l.split_whitespace().next() == Some(kw)
}

/// Write OBJ: `v x y z` with shortest round-trip decimals, `f a b c` 1-based.
pub(super) fn write(w: &mut impl Write, m: &Mesh) -> std::io::Result<()> {
    writeln!(w, "# written by morphwatt {}", env!("CARGO_PKG_VERSION"))?;
    writeln!(w, "# {} vertices, {} triangles", m.vertex_count(), m.face_count())?;
    for p in m.positions() {
        writeln!(w, "v {:?} {:?} {:?}", p[0], p[1], p[2])?;
    }
    for f in m.faces() {
        writeln!(w, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
    }
    Ok(())
}
