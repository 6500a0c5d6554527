//! Object File Format: `OFF` (also `COFF`, `NOFF`, `CNOFF`, `STOFF` headers, whose
//! extra per-vertex values are skipped), then `nv nf ne`, `nv` vertex lines and
//! `nf` face lines `k i1 .. ik [colour]`. Polygons are fan-triangulated. Comments
//! (`#` to end of line) are allowed anywhere. Binary OFF is not read.

use super::weld::weld_indexed;
use super::{Mesh, Raw};
use crate::error::{Error, Location, Result};
use std::io::Write;

pub(super) fn read(bytes: &[u8], name: &str, weld: bool) -> Result<Raw> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        Error::parse(
            name,
            Location::Line(line),
            "OFF file is not text (binary OFF is not supported)",
        )
    })?;
    // Logical lines: comments stripped, blank lines skipped, 1-based numbers kept.
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty());
    let err = |line: usize, msg: String| Error::parse(name, Location::Line(line), msg);

    let (hline, header) = lines
        .next()
        .ok_or_else(|| err(1, "empty OFF file".into()))?;
    let mut words = header.split_whitespace();
    let kw = words.next().unwrap_or("");
    if !kw.ends_with("OFF") {
        return Err(err(hline, format!("expected an OFF header, found `{kw}`")));
    }
    if kw.contains('4') || kw.starts_with('n') {
        return Err(err(hline, format!("`{kw}` (non-3D OFF) is not supported")));
    }
    // Extra per-vertex values (normals, colours, texture coordinates) after x y z
    // are skipped; per-face colours after the indices likewise.

    // The counts may follow the keyword on the same line.
    let rest: Vec<&str> = words.collect();
    let (cline, counts): (usize, Vec<&str>) = if rest.is_empty() {
        let (n, l) = lines
            .next()
            .ok_or_else(|| err(hline, "file ends before the vertex and face counts".into()))?;
        (n, l.split_whitespace().collect())
    } else {
        (hline, rest)
    };
    if counts.len() < 2 {
        return Err(err(
            cline,
            "expected `vertex_count face_count [edge_count]`".into(),
        ));
    }
    let parse_count = |s: &str, what: &str| -> Result<usize> {
        s.parse::<usize>().map_err(|_| {
            err(
                cline,
                format!("{what} count `{s}` is not a non-negative integer"),
            )
        })
    };
    let nv = parse_count(counts[0], "vertex")?;
    let nf = parse_count(counts[1], "face")?;
    if nv > super::MAX_VERTICES {
        return Err(err(
            cline,
            format!(
                "vertex count {nv} exceeds the limit {}",
                super::MAX_VERTICES
            ),
        ));
    }
    // Each vertex line holds at least 6 bytes ("0 0 0\n"), each face at least 8:
    // counts the file cannot hold are rejected before any allocation.
    if nv.saturating_mul(6).saturating_add(nf.saturating_mul(8)) > bytes.len().saturating_add(16) {
        return Err(err(
            cline,
            format!(
                "counts say {nv} vertices and {nf} faces, more than a {}-byte file can hold",
                bytes.len()
            ),
        ));
    }

    let mut positions = Vec::with_capacity(nv);
    for i in 0..nv {
        let (n, l) = lines.next().ok_or_else(|| {
            err(
                text.lines().count(),
                format!("file ends after {i} vertices, header says {nv}"),
            )
        })?;
        let mut it = l.split_whitespace();
        let mut p = [0.0; 3];
        for v in p.iter_mut() {
            let tok = it
                .next()
                .ok_or_else(|| err(n, format!("vertex {i} has fewer than 3 coordinates")))?;
            *v = tok
                .parse::<f64>()
                .map_err(|_| err(n, format!("vertex {i}: `{tok}` is not a number")))?;
            if !v.is_finite() {
                return Err(err(
                    n,
                    format!("vertex {i} has a non-finite coordinate ({tok})"),
                ));
            }
        }
        positions.push(p);
    }
    let mut faces = Vec::with_capacity(nf);
    for i in 0..nf {
        let (n, l) = lines.next().ok_or_else(|| {
            err(
                text.lines().count(),
                format!("file ends after {i} faces, header says {nf}"),
            )
        })?;
        let mut it = l.split_whitespace();
        let k_tok = it.next().unwrap_or("");
        let k: usize = k_tok.parse().map_err(|_| {
            err(
                n,
                format!("face {i}: vertex count `{k_tok}` is not an integer"),
            )
        })?;
        if k < 3 {
            return Err(err(
                n,
                format!("face {i} has {k} vertices; at least 3 are needed"),
            ));
        }
        if k > nv {
            return Err(err(
                n,
                format!("face {i} has {k} vertices but the mesh has only {nv}"),
            ));
        }
        let mut idx = Vec::with_capacity(k);
        for _ in 0..k {
            let tok = it
                .next()
                .ok_or_else(|| err(n, format!("face {i} lists fewer than {k} indices")))?;
            let v: u64 = tok.parse().map_err(|_| {
                err(
                    n,
                    format!("face {i}: index `{tok}` is not a non-negative integer"),
                )
            })?;
            if v >= nv as u64 {
                return Err(err(
                    n,
                    format!("face {i}: index {v} out of range ({nv} vertices)"),
                ));
            }
            idx.push(v as u32);
        }
        for j in 1..k - 1 {
            faces.push([idx[0], idx[j], idx[j + 1]]);
        }
    }
    if let Some((n, l)) = lines.next() {
        return Err(err(
            n,
            format!(
                "unexpected data after {nv} vertices and {nf} faces: `{}` (wrong counts?)",
                trunc(l)
            ),
        ));
    }
    if faces.is_empty() {
        return Err(err(cline, "OFF file has no faces".into()));
    }
    if weld {
        Ok(weld_indexed(&positions, &faces))
    } else {
        Ok((positions, faces))
    }
}

fn trunc(s: &str) -> &str {
    match s.char_indices().nth(40) {
        Some((i, _)) => &s[..i],
        None => s,
    }
}

/// Write OFF with shortest round-trip decimals. No comment line: OpenMesh 9
/// reads an OFF file with a comment after the header as an empty mesh.
pub(super) fn write(w: &mut impl Write, m: &Mesh) -> std::io::Result<()> {
    writeln!(w, "OFF")?;
    writeln!(w, "{} {} 0", m.vertex_count(), m.face_count())?;
    for p in m.positions() {
        writeln!(w, "{:?} {:?} {:?}", p[0], p[1], p[2])?;
    }
    for f in m.faces() {
        writeln!(w, "3 {} {} {}", f[0], f[1], f[2])?;
    }
    Ok(())
}
