//! Indexed triangle meshes: storage, file formats, validation and measures.
//!
//! A [`Mesh`] is a list of vertex positions (f64, the file's units: mm for
//! printing) and a list of triangles, each three 0-based vertex indices listed
//! counter-clockwise seen from outside. Its invariants, checked by every
//! constructor, are: every coordinate is finite, every index is in range, and
//! there are fewer than 2^31 vertices. Topology (closed, manifold, oriented) is
//! *not* an invariant: it is reported by [`Mesh::validation`].
//!
//! Storage knows nothing of morphing, slicing or energy (OpenMesh's separation).

pub(crate) mod directions;
pub mod generate;
pub(crate) mod hull;
pub mod measure;
pub mod obb;
mod obj;
mod off;
mod stl;
pub mod units;
pub mod validate;
pub mod weld;

use crate::error::{Error, Location, Result};
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, Write};
use std::path::Path;
use std::sync::OnceLock;

pub use measure::{Aabb, Measures};
pub use obb::Obb;
pub use validate::Validation;

/// Largest vertex count a mesh may have (indices are `u32`; edge keys pack two
/// 31-bit indices and an orientation bit into 64 bits).
pub const MAX_VERTICES: usize = (1 << 31) - 1;

/// Bytes read to tell the format (long comment headers fit).
const SNIFF: usize = 64 * 1024;

/// Largest text (OBJ, OFF, ASCII STL) file read; they are parsed in memory.
pub const MAX_TEXT_BYTES: u64 = 8 << 30;

/// Positions and triangles as a reader returns them.
pub(crate) type Raw = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// Mesh file formats morphwatt reads and writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// STL, binary or ASCII (told apart by content when reading); written binary.
    Stl,
    /// ASCII STL (for writing; reading detects it from content).
    StlAscii,
    /// Wavefront OBJ (positions and faces; texture and normal indices ignored).
    Obj,
    /// Object File Format (OFF, COFF, NOFF headers; polygons fan-triangulated).
    Off,
}

impl Format {
    /// The format a file name's extension names (case-insensitive), if any.
    pub fn from_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "stl" => Some(Format::Stl),
            "obj" => Some(Format::Obj),
            "off" => Some(Format::Off),
            _ => None,
        }
    }
}

/// How to read a mesh file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoadOptions {
    /// Weld vertices at exactly the same position (default true). STL is always
    /// welded: it has no shared vertices to keep.
    pub weld: bool,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions { weld: true }
    }
}

/// An indexed triangle mesh (see the module docs for its invariants).
#[derive(Debug)]
pub struct Mesh {
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
    validation: OnceLock<Validation>,
}

impl Clone for Mesh {
    fn clone(&self) -> Self {
        Mesh {
            positions: self.positions.clone(),
            faces: self.faces.clone(),
            validation: self.validation.clone(),
        }
    }
}

impl PartialEq for Mesh {
    fn eq(&self, other: &Self) -> bool {
        self.positions == other.positions && self.faces == other.faces
    }
}

impl Mesh {
    /// A mesh from positions and triangles, checking the invariants.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN or infinite coordinate,
    /// [`Error::IndexOutOfRange`] for an index `>= positions.len()`,
    /// [`Error::InvalidMesh`] for more than [`MAX_VERTICES`] vertices.
    pub fn new(positions: Vec<[f64; 3]>, faces: Vec<[u32; 3]>) -> Result<Mesh> {
        validate::check_invariants(&positions, &faces)?;
        Ok(Mesh {
            positions,
            faces,
            validation: OnceLock::new(),
        })
    }

    /// A mesh from flat buffers: `xyz` holds x, y, z per vertex and `tri` three
    /// indices per triangle. With `weld`, coincident vertices are merged (and
    /// vertices no triangle uses are dropped).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when a length is not a multiple of 3; otherwise
    /// as [`Mesh::new`].
    pub fn from_flat(xyz: &[f64], tri: &[u32], weld: bool) -> Result<Mesh> {
        if !xyz.len().is_multiple_of(3) {
            return Err(Error::InvalidArgument(format!(
                "vertex array length {} is not a multiple of 3",
                xyz.len()
            )));
        }
        if !tri.len().is_multiple_of(3) {
            return Err(Error::InvalidArgument(format!(
                "index array length {} is not a multiple of 3",
                tri.len()
            )));
        }
        let positions: Vec<[f64; 3]> = xyz.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let faces: Vec<[u32; 3]> = tri.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        validate::check_invariants(&positions, &faces)?;
        let (positions, faces) = if weld {
            weld::weld_indexed(&positions, &faces)
        } else {
            (positions, faces)
        };
        Ok(Mesh {
            positions,
            faces,
            validation: OnceLock::new(),
        })
    }

    /// The vertex positions.
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    /// The triangles (counter-clockwise seen from outside when oriented outward).
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// Take the buffers back.
    pub fn into_parts(self) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        (self.positions, self.faces)
    }

    /// The mesh with every coordinate multiplied by `s`: a change of units
    /// (1000 from metres to mm, 25.4 from inches). The mesh itself when `s`
    /// is 1.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] naming `scale` unless `s` is positive and
    /// finite; [`Error::NonFinite`] if a scaled coordinate overflows.
    pub fn scaled(self, s: f64) -> Result<Mesh> {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::setting(
                "scale",
                format!("scale {s} must be a positive finite factor"),
            ));
        }
        if s == 1.0 {
            return Ok(self);
        }
        let (mut p, f) = self.into_parts();
        for v in &mut p {
            *v = v.map(|c| c * s);
        }
        Mesh::new(p, f)
    }

    /// The topology report (computed once, then cached).
    pub fn validation(&self) -> &Validation {
        self.validation
            .get_or_init(|| validate::validate(&self.positions, &self.faces))
    }

    /// Area, volume, centroid, AABB, OBB and the paper's ratios; see [`Measures`].
    pub fn measures(&self) -> Measures {
        measure::measures(self)
    }

    /// Load a mesh file. The format is told by content (OFF header, STL binary
    /// size rule, ASCII `solid`/`facet`), falling back on the extension for OBJ.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read (missing, a directory);
    /// [`Error::Parse`] with the line or byte offset of the first problem;
    /// [`Error::UnsupportedFormat`] when the content is no known format.
    pub fn load(path: impl AsRef<Path>, opts: LoadOptions) -> Result<Mesh> {
        let path = path.as_ref();
        let io_err = |source| Error::Io {
            path: path.to_path_buf(),
            source,
        };
        let name = path.display().to_string();
        let (file, len) = crate::file::open_regular(path, "mesh file")?;
        let mut reader = BufReader::with_capacity(1 << 20, file);
        let mut head = Vec::with_capacity(SNIFF);
        (&mut reader)
            .take(SNIFF as u64)
            .read_to_end(&mut head)
            .map_err(io_err)?;
        reader.rewind().map_err(io_err)?;
        let kind = sniff(&head, len, Format::from_extension(path), &name)?;
        let (positions, faces) = match kind {
            Sniffed::StlBinary => {
                stl::read_binary(&mut reader, len, &name).map_err(|e| io_to(e, path))?
            }
            Sniffed::StlAscii | Sniffed::Obj | Sniffed::Off => {
                if len > MAX_TEXT_BYTES {
                    return Err(Error::InvalidMesh(format!(
                        "{name}: {len} bytes is over the {MAX_TEXT_BYTES}-byte limit for text mesh files"
                    )));
                }
                let mut bytes = Vec::new();
                bytes.try_reserve(len as usize).map_err(|_| {
                    Error::InvalidMesh(format!("{name}: out of memory reading {len} bytes"))
                })?;
                reader.read_to_end(&mut bytes).map_err(io_err)?;
                parse_text(kind, &bytes, &name, opts)?
            }
        };
        Mesh::finish(positions, faces)
    }

    /// Parse a mesh from bytes in memory (format told as in [`Mesh::load`];
    /// `hint` stands in for the extension). Used by fuzzing and by callers that
    /// already hold the file.
    pub fn from_bytes(bytes: &[u8], hint: Option<Format>, opts: LoadOptions) -> Result<Mesh> {
        let name = "<memory>";
        let kind = sniff(
            &bytes[..bytes.len().min(512)],
            bytes.len() as u64,
            hint,
            name,
        )?;
        let (positions, faces) = match kind {
            Sniffed::StlBinary => {
                let mut cur = std::io::Cursor::new(bytes);
                stl::read_binary(&mut cur, bytes.len() as u64, name)?
            }
            _ => parse_text(kind, bytes, name, opts)?,
        };
        Mesh::finish(positions, faces)
    }

    fn finish(positions: Vec<[f64; 3]>, faces: Vec<[u32; 3]>) -> Result<Mesh> {
        if positions.len() > MAX_VERTICES {
            return Err(Error::InvalidMesh(format!(
                "{} vertices exceed the limit of {MAX_VERTICES}",
                positions.len()
            )));
        }
        // Readers check finiteness and index bounds with file locations; this
        // O(n) pass is the constructor's guarantee in release builds too (a
        // reader bug, like the fuzzer's i64::MIN index, must not yield a mesh
        // that later indexes out of bounds).
        validate::check_invariants(&positions, &faces)?;
        Ok(Mesh {
            positions,
            faces,
            validation: OnceLock::new(),
        })
    }

    /// Write the mesh. `format` None means: by the extension of `path`.
    /// STL is written binary unless [`Format::StlAscii`] is asked for; binary STL
    /// stores f32, so coordinates are rounded to single precision. OBJ and OFF
    /// write each coordinate with the shortest decimal that reads back exactly.
    ///
    /// # Errors
    /// [`Error::UnsupportedFormat`] for an unknown extension, [`Error::Io`] when
    /// the file cannot be written.
    pub fn save(&self, path: impl AsRef<Path>, format: Option<Format>) -> Result<()> {
        let path = path.as_ref();
        let format = match format.or_else(|| Format::from_extension(path)) {
            Some(f) => f,
            None => {
                return Err(Error::UnsupportedFormat {
                    source_name: path.display().to_string(),
                    reason: "cannot tell the format from the extension (use .stl, .obj or .off)"
                        .into(),
                })
            }
        };
        let io_err = |source| Error::Io {
            path: path.to_path_buf(),
            source,
        };
        // Write to a temporary file beside the target, then rename: a failed write
        // never leaves a truncated mesh where a good one was.
        let tmp = path.with_file_name(format!(
            ".{}.morphwatt-tmp",
            path.file_name().and_then(|s| s.to_str()).unwrap_or("mesh")
        ));
        let result = (|| {
            let file = File::create(&tmp)?;
            let mut w = BufWriter::with_capacity(1 << 20, file);
            self.write_to(&mut w, format)?;
            w.flush()?;
            w.get_ref().sync_all()?;
            Ok::<(), std::io::Error>(())
        })();
        match result.and_then(|()| std::fs::rename(&tmp, path)) {
            Ok(()) => Ok(()),
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                Err(io_err(e))
            }
        }
    }

    /// Write the mesh in `format` to any writer.
    pub fn write_to(&self, w: &mut impl Write, format: Format) -> std::io::Result<()> {
        match format {
            Format::Stl => stl::write_binary(w, self),
            Format::StlAscii => stl::write_ascii(w, self),
            Format::Obj => obj::write(w, self),
            Format::Off => off::write(w, self),
        }
    }
}

fn io_to(e: Error, path: &Path) -> Error {
    match e {
        Error::Io { source, .. } => Error::Io {
            path: path.to_path_buf(),
            source,
        },
        other => other,
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sniffed {
    StlBinary,
    StlAscii,
    Obj,
    Off,
}

/// Tell the format from the first bytes and the total length.
fn sniff(head: &[u8], len: u64, ext: Option<Format>, name: &str) -> Result<Sniffed> {
    if len == 0 {
        return Err(Error::parse(name, Location::Whole, "file is empty"));
    }
    let head = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
    let trimmed = trim_start(head);
    // OFF: the first token (after comment lines) is OFF, COFF, NOFF, CNOFF,
    // STOFF ... ending in "OFF".
    let first_token: &[u8] = head
        .split(|&b| b == b'\n')
        .map(trim_start)
        .find(|l| !l.is_empty() && !l.starts_with(b"#"))
        .and_then(|l| l.split(|b| b.is_ascii_whitespace()).next())
        .unwrap_or(&[]);
    if first_token.len() <= 8
        && first_token.ends_with(b"OFF")
        && first_token.iter().all(|b| b.is_ascii_uppercase())
    {
        return Ok(Sniffed::Off);
    }
    // Binary STL: 80-byte header, u32 count, 50 bytes per triangle. The size rule
    // wins over a header that happens to start with "solid" (many exporters do that).
    if len >= 84 && head.len() >= 84 {
        let n = u32::from_le_bytes([head[80], head[81], head[82], head[83]]) as u64;
        if 84 + 50 * n == len {
            return Ok(Sniffed::StlBinary);
        }
    }
    let looks_ascii_stl = trimmed.starts_with(b"solid")
        && (trimmed.len() == 5 || trimmed.get(5).is_some_and(|b| b.is_ascii_whitespace()))
        && head.iter().all(|&b| b != 0);
    if looks_ascii_stl {
        return Ok(Sniffed::StlAscii);
    }
    if ext == Some(Format::Stl) {
        if len < 84 {
            return Err(Error::parse(
                name,
                Location::Byte(len),
                format!("binary STL truncated: {len} bytes, shorter than the 84-byte header"),
            ));
        }
        if head.len() >= 84 {
            let n = u32::from_le_bytes([head[80], head[81], head[82], head[83]]) as u64;
            return Err(stl::count_mismatch(n, len, name));
        }
    }
    let text_like = head.iter().all(|&b| b != 0);
    if text_like && (ext == Some(Format::Obj) || looks_like_obj(head)) {
        return Ok(Sniffed::Obj);
    }
    if ext == Some(Format::Off) {
        return Err(Error::parse(
            name,
            Location::Line(1),
            "OFF file does not start with an OFF header",
        ));
    }
    Err(Error::UnsupportedFormat {
        source_name: name.to_string(),
        reason: "content is not STL, OBJ or OFF".into(),
    })
}

fn trim_start(b: &[u8]) -> &[u8] {
    let i = b
        .iter()
        .position(|c| !c.is_ascii_whitespace())
        .unwrap_or(b.len());
    &b[i..]
}

fn looks_like_obj(head: &[u8]) -> bool {
    head.split(|&b| b == b'\n').any(|line| {
        let l = trim_start(line);
        l.starts_with(b"v ")
            || l.starts_with(b"v\t")
            || l.starts_with(b"f ")
            || l.starts_with(b"vn ")
            || l.starts_with(b"vt ")
    })
}

fn parse_text(kind: Sniffed, bytes: &[u8], name: &str, opts: LoadOptions) -> Result<Raw> {
    // A UTF-8 byte-order mark is not part of the first line.
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    match kind {
        Sniffed::StlAscii => stl::read_ascii(bytes, name),
        Sniffed::Obj => obj::read(bytes, name, opts.weld),
        Sniffed::Off => off::read(bytes, name, opts.weld),
        Sniffed::StlBinary => unreachable!("binary STL is not text"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_flat_rejects_bad_lengths_nan_and_range() {
        let tri = [0u32, 1, 2];
        let xyz = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        assert!(Mesh::from_flat(&xyz, &tri, false).is_ok());
        assert!(matches!(
            Mesh::from_flat(&xyz[..8], &tri, false),
            Err(Error::InvalidArgument(_))
        ));
        assert!(matches!(
            Mesh::from_flat(&xyz, &tri[..2], false),
            Err(Error::InvalidArgument(_))
        ));
        let mut bad = xyz;
        bad[4] = f64::NAN;
        assert!(matches!(
            Mesh::from_flat(&bad, &tri, false),
            Err(Error::NonFinite { vertex: 1, .. })
        ));
        assert!(matches!(
            Mesh::from_flat(&xyz, &[0, 1, 3], false),
            Err(Error::IndexOutOfRange {
                face: 0,
                index: 3,
                ..
            })
        ));
    }
}
