//! STL, binary and ASCII. Read vertices are always welded (STL stores each
//! triangle's corners separately); binary files are streamed record by record,
//! so memory stays at the welded mesh plus the weld table.

use super::weld::Welder;
use super::{Mesh, Raw};
use crate::error::{Error, Location, Result};
use std::io::{Read, Write};

const HEADER: u64 = 84;
const RECORD: u64 = 50;

/// Read a binary STL of `len` bytes. The triangle count in the header must agree
/// with the size: `84 + 50 n == len`.
pub(super) fn read_binary(r: &mut impl Read, len: u64, name: &str) -> Result<Raw> {
    let io = |e: std::io::Error| Error::Io {
        path: name.into(),
        source: e,
    };
    if len < HEADER {
        return Err(Error::parse(
            name,
            Location::Byte(len),
            format!("binary STL truncated: {len} bytes, shorter than the 84-byte header"),
        ));
    }
    let mut header = [0u8; HEADER as usize];
    r.read_exact(&mut header).map_err(io)?;
    let n = u32::from_le_bytes([header[80], header[81], header[82], header[83]]) as u64;
    if HEADER + RECORD * n != len {
        return Err(count_mismatch(n, len, name));
    }
    let n = n as usize;
    // A closed triangle mesh has about half as many vertices as triangles. The
    // reservations are bounded (a sparse file can claim 4 billion triangles in
    // a few kilobytes on disk) and the face list grows fallibly per batch, so
    // an impossible size is an error, not an allocation abort.
    let mut welder = Welder::with_capacity(n.min(1 << 22) / 2 + 16);
    let mut faces: Vec<[u32; 3]> = Vec::new();
    const BATCH: usize = 8192;
    let mut buf = vec![0u8; BATCH * RECORD as usize];
    let mut done = 0usize;
    while done < n {
        let k = (n - done).min(BATCH);
        faces.try_reserve(k).map_err(|_| {
            Error::InvalidMesh(format!("out of memory reading {n} triangles from {name}"))
        })?;
        let chunk = &mut buf[..k * RECORD as usize];
        r.read_exact(chunk).map_err(io)?;
        for (j, rec) in chunk.chunks_exact(RECORD as usize).enumerate() {
            let mut f = [0u32; 3];
            for (c, slot) in f.iter_mut().enumerate() {
                let o = 12 + 12 * c;
                let mut p = [0.0f64; 3];
                for (a, v) in p.iter_mut().enumerate() {
                    let b = o + 4 * a;
                    let x = f32::from_le_bytes([rec[b], rec[b + 1], rec[b + 2], rec[b + 3]]);
                    if !x.is_finite() {
                        let at = HEADER + RECORD * (done + j) as u64 + b as u64;
                        return Err(Error::parse(
                            name,
                            Location::Byte(at),
                            format!("triangle {} has a non-finite coordinate ({x})", done + j),
                        ));
                    }
                    *v = x as f64;
                }
                *slot = welder.insert(p);
            }
            faces.push(f);
        }
        done += k;
    }
    if welder.len() > super::MAX_VERTICES {
        return Err(Error::InvalidMesh("too many vertices".into()));
    }
    let mut positions = welder.into_positions();
    positions.shrink_to_fit();
    Ok((positions, faces))
}

/// The error for a binary STL whose triangle count `n` disagrees with its size.
pub(super) fn count_mismatch(n: u64, len: u64, name: &str) -> Error {
    let want = HEADER + RECORD * n;
    let msg = if want > len {
        format!(
            "binary STL truncated: header says {n} triangles ({want} bytes), file has {len} bytes"
        )
    } else {
        format!("binary STL header says {n} triangles ({want} bytes), but the file has {len} bytes")
    };
    Error::parse(name, Location::Byte(80), msg)
}

/// Read an ASCII STL (`solid ... facet normal ... outer loop, 3 x vertex, endloop,
/// endfacet ... endsolid`). Several solids in one file are read as one mesh.
pub(super) fn read_ascii(bytes: &[u8], name: &str) -> Result<Raw> {
    let mut t = Tokens::new(bytes);
    let mut welder = Welder::with_capacity(bytes.len() / 400 + 16);
    let mut faces = Vec::with_capacity(bytes.len() / 250);
    let err = |line: usize, msg: String| Error::parse(name, Location::Line(line), msg);
    let mut solids = 0usize;
    while let Some((tok, line)) = t.next() {
        if tok != b"solid" {
            return Err(err(
                line,
                format!("expected `solid`, found `{}`", show(tok)),
            ));
        }
        solids += 1;
        // The solid's name runs to the end of the line.
        t.skip_line();
        loop {
            let Some((tok, line)) = t.next() else {
                return Err(err(
                    t.last,
                    "file ends inside a solid (no `endsolid`)".into(),
                ));
            };
            match tok {
                b"endsolid" => {
                    t.skip_line();
                    break;
                }
                b"facet" => {
                    t.expect(b"normal", name)?;
                    for _ in 0..3 {
                        t.number(name)?; // normals are recomputed from the vertices
                    }
                    t.expect(b"outer", name)?;
                    t.expect(b"loop", name)?;
                    let mut f = [0u32; 3];
                    for slot in f.iter_mut() {
                        t.expect(b"vertex", name)?;
                        let vline = t.line;
                        let p = [t.number(name)?, t.number(name)?, t.number(name)?];
                        if let Some(bad) = p.iter().find(|x| !x.is_finite()) {
                            return Err(err(
                                vline,
                                format!("non-finite vertex coordinate ({bad})"),
                            ));
                        }
                        *slot = welder.insert(p);
                    }
                    t.expect(b"endloop", name)?;
                    t.expect(b"endfacet", name)?;
                    faces.push(f);
                }
                other => {
                    return Err(err(
                        line,
                        format!("expected `facet` or `endsolid`, found `{}`", show(other)),
                    ))
                }
            }
        }
    }
    if solids == 0 {
        return Err(Error::parse(
            name,
            Location::Whole,
            "no `solid` in ASCII STL",
        ));
    }
    Ok((welder.into_positions(), faces))
}

fn show(tok: &[u8]) -> String {
    let s = String::from_utf8_lossy(&tok[..tok.len().min(40)]).into_owned();
    if tok.len() > 40 {
        s + "..."
    } else {
        s
    }
}

/// Whitespace-separated tokens with line numbers.
struct Tokens<'a> {
    b: &'a [u8],
    i: usize,
    /// Line of the read position.
    line: usize,
    /// Line of the last token returned (where an "ends inside" error points).
    last: usize,
}

impl<'a> Tokens<'a> {
    fn new(b: &'a [u8]) -> Self {
        Tokens {
            b,
            i: 0,
            line: 1,
            last: 1,
        }
    }

    fn next(&mut self) -> Option<(&'a [u8], usize)> {
        while self.i < self.b.len() && self.b[self.i].is_ascii_whitespace() {
            if self.b[self.i] == b'\n' {
                self.line += 1;
            }
            self.i += 1;
        }
        if self.i >= self.b.len() {
            return None;
        }
        let s = self.i;
        while self.i < self.b.len() && !self.b[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
        self.last = self.line;
        Some((&self.b[s..self.i], self.line))
    }

    fn skip_line(&mut self) {
        while self.i < self.b.len() && self.b[self.i] != b'\n' {
            self.i += 1;
        }
    }

    fn expect(&mut self, want: &[u8], name: &str) -> Result<()> {
        match self.next() {
            Some((tok, _)) if tok == want => Ok(()),
            Some((tok, line)) => Err(Error::parse(
                name,
                Location::Line(line),
                format!(
                    "broken facet: expected `{}`, found `{}`",
                    show(want),
                    show(tok)
                ),
            )),
            None => Err(Error::parse(
                name,
                Location::Line(self.last),
                format!("file ends inside a facet (expected `{}`)", show(want)),
            )),
        }
    }

    fn number(&mut self, name: &str) -> Result<f64> {
        match self.next() {
            Some((tok, line)) => std::str::from_utf8(tok)
                .ok()
                .and_then(|s| s.parse::<f64>().ok())
                .ok_or_else(|| {
                    Error::parse(
                        name,
                        Location::Line(line),
                        format!("broken facet: expected a number, found `{}`", show(tok)),
                    )
                }),
            None => Err(Error::parse(
                name,
                Location::Line(self.last),
                "file ends inside a facet (expected a number)",
            )),
        }
    }
}

fn normal_f32(m: &Mesh, f: &[u32; 3]) -> [f32; 3] {
    let n = super::measure::face_normal(m.positions(), f);
    [n[0] as f32, n[1] as f32, n[2] as f32]
}

/// Write binary STL (coordinates rounded to f32, unit face normals).
pub(super) fn write_binary(w: &mut impl Write, m: &Mesh) -> std::io::Result<()> {
    let mut header = [b' '; 80];
    let tag = format!(
        "binary STL written by morphwatt {}",
        env!("CARGO_PKG_VERSION")
    );
    header[..tag.len()].copy_from_slice(tag.as_bytes());
    w.write_all(&header)?;
    let n = u32::try_from(m.face_count()).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "too many triangles for binary STL (u32 count)",
        )
    })?;
    w.write_all(&n.to_le_bytes())?;
    let p = m.positions();
    if let Some(x) = m
        .positions()
        .iter()
        .flatten()
        .find(|x| x.abs() > f32::MAX as f64)
    {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("coordinate {x} is outside the float32 range of binary STL (use OBJ, OFF or ASCII STL)"),
        ));
    }
    let mut rec = [0u8; 50];
    for f in m.faces() {
        let nrm = normal_f32(m, f);
        for (a, v) in nrm.iter().enumerate() {
            rec[4 * a..4 * a + 4].copy_from_slice(&v.to_le_bytes());
        }
        for (c, &i) in f.iter().enumerate() {
            for (a, &x) in p[i as usize].iter().enumerate() {
                let o = 12 + 12 * c + 4 * a;
                rec[o..o + 4].copy_from_slice(&(x as f32).to_le_bytes());
            }
        }
        w.write_all(&rec)?;
    }
    Ok(())
}

/// Write ASCII STL (full f64 precision, shortest round-trip decimals).
pub(super) fn write_ascii(w: &mut impl Write, m: &Mesh) -> std::io::Result<()> {
    writeln!(w, "solid morphwatt")?;
    let p = m.positions();
    for f in m.faces() {
        let n = super::measure::face_normal(p, f);
        writeln!(w, "facet normal {:e} {:e} {:e}", n[0], n[1], n[2])?;
        writeln!(w, " outer loop")?;
        for &i in f {
            let q = p[i as usize];
            writeln!(w, "  vertex {:?} {:?} {:?}", q[0], q[1], q[2])?;
        }
        writeln!(w, " endloop")?;
        writeln!(w, "endfacet")?;
    }
    writeln!(w, "endsolid morphwatt")
}
