//! `MwMesh`: load, build, inspect, validate, measure and save meshes from C.

use super::args::{arg_out, arg_path, arg_ref, arg_slice, check_flags, copy_out};
use super::boundary::call;
use super::cenum::c_enum;
use super::handle::{release, Handle};
use super::MwStatus;
use crate::error::Error;
use crate::mesh::{Format, LoadOptions, Mesh};
use std::ffi::c_char;

/// An immutable indexed triangle mesh (opaque). Make one with `mw_mesh_load`
/// or `mw_mesh_from_buffers`; release it with `mw_mesh_free`. Immutable: may
/// be read from several threads at once.
pub struct MwMesh {
    pub(crate) mesh: Mesh,
}

/// `mw_mesh_load` flag: keep the file's vertices as they are (do not weld
/// vertices at the same position). STL is always welded.
pub const MW_LOAD_KEEP_VERTICES: u32 = 1;
/// `mw_mesh_from_buffers` flag: weld vertices at exactly the same position
/// (and drop vertices no triangle uses).
pub const MW_BUFFERS_WELD: u32 = 2;

/// File formats for `mw_mesh_save` (passed as `uint32_t`).
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwFormat {
    /// Choose by the path's extension: `.stl` (binary), `.obj`, `.off`.
    MW_FORMAT_AUTO = 0,
    /// Binary STL (coordinates rounded to 32-bit floats).
    MW_FORMAT_STL = 1,
    /// ASCII STL (full double precision).
    MW_FORMAT_STL_ASCII = 2,
    /// Wavefront OBJ (full double precision).
    MW_FORMAT_OBJ = 3,
    /// OFF (full double precision).
    MW_FORMAT_OFF = 4,
}
c_enum!(MwFormat {
    MW_FORMAT_AUTO,
    MW_FORMAT_STL,
    MW_FORMAT_STL_ASCII,
    MW_FORMAT_OBJ,
    MW_FORMAT_OFF
});

/// The validation report of a mesh (see `mw_mesh_validate`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwValidation {
    /// Number of vertices.
    pub vertices: usize,
    /// Number of triangles.
    pub faces: usize,
    /// Vertices with a NaN or infinite coordinate (always 0 for a loaded mesh).
    pub non_finite_vertices: usize,
    /// Indices past the vertex array (always 0 for a loaded mesh).
    pub out_of_range_indices: usize,
    /// Triangles with a repeated vertex index.
    pub repeated_index_faces: usize,
    /// Zero-area triangles (repeated index or collinear corners).
    pub degenerate_faces: usize,
    /// Vertices no proper triangle (three distinct indices) uses.
    pub unreferenced_vertices: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges with one triangle (open mesh).
    pub boundary_edges: usize,
    /// Edges with three or more triangles.
    pub non_manifold_edges: usize,
    /// Vertices whose triangles form several fans.
    pub non_manifold_vertices: usize,
    /// Two-triangle edges traversed in the same direction by both.
    pub inconsistent_edges: usize,
    /// Connected pieces.
    pub components: usize,
    /// V - E + F over used vertices.
    pub euler_characteristic: i64,
    /// Signed volume (units^3); negative when a closed mesh faces inward.
    pub signed_volume: f64,
    /// Every edge has exactly two triangles.
    pub watertight: bool,
    /// No non-manifold edge or vertex.
    pub manifold: bool,
    /// Neighbouring triangles agree on orientation.
    pub consistently_oriented: bool,
    /// Closed, consistent and of negative volume (normals point inward).
    pub inward: bool,
}

/// The measures of a mesh (see `mw_mesh_measure`). Lengths in the mesh's
/// units (mm for printing), areas in units^2, volumes in units^3.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwMeasures {
    /// Surface area.
    pub area: f64,
    /// Signed volume (meaningful for closed meshes).
    pub volume: f64,
    /// Volume centroid (closed meshes) or area-weighted surface centroid.
    pub centroid: [f64; 3],
    /// True when `centroid` is the volume centroid.
    pub centroid_is_volumetric: bool,
    /// AABB lower corner.
    pub aabb_min: [f64; 3],
    /// AABB upper corner.
    pub aabb_max: [f64; 3],
    /// AABB diagonal length.
    pub diagonal: f64,
    /// OBB centre.
    pub obb_center: [f64; 3],
    /// OBB unit axes, row-major: axis k is `obb_axes[3k..3k+3]`, right-handed.
    pub obb_axes: [f64; 9],
    /// OBB full side lengths along the axes, decreasing.
    pub obb_extents: [f64; 3],
    /// OBB volume.
    pub obb_volume: f64,
    /// Centroid position in the AABB per axis, as a fraction (paper 5.2).
    pub cog_ratio: [f64; 3],
    /// AABB sides over the longest side (paper 5.2).
    pub extent_ratio: [f64; 3],
}

/// Hand a new mesh to C through `out`.
pub(crate) fn give(out: super::args::Out<*mut MwMesh>, mesh: Mesh) {
    MwMesh { mesh }.give(out);
}

/// Load a mesh file (STL binary or ASCII, OBJ, OFF; the format is told by
/// content). Vertices at the same position are welded unless `flags` holds
/// `MW_LOAD_KEEP_VERTICES`. On success `*out` receives a new handle.
///
/// Errors: `MW_ERR_NULL_POINTER` (path or out NULL), `MW_ERR_IO` (missing file,
/// directory), `MW_ERR_PARSE` (message names the line or byte offset),
/// `MW_ERR_UNSUPPORTED_FORMAT`, `MW_ERR_INVALID_ARGUMENT` (unknown flags).
///
/// # Safety
/// `path` must be NULL or a NUL-terminated string; `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mesh_load(
    path: *const c_char,
    flags: u32,
    out: *mut *mut MwMesh,
) -> MwStatus {
    call("mw_mesh_load", || {
        // SAFETY: checked by the helpers; contract above.
        let path = unsafe { arg_path(path, "path") }?;
        let out = unsafe { arg_out(out, "out") }?;
        check_flags(flags, MW_LOAD_KEEP_VERTICES, "mw_mesh_load")?;
        let opts = LoadOptions {
            weld: flags & MW_LOAD_KEEP_VERTICES == 0,
        };
        give(out, Mesh::load(path, opts)?);
        Ok(())
    })
}

/// Build a mesh from caller buffers: `xyz` holds `xyz_len` doubles (x, y, z per
/// vertex, so a multiple of 3), `tri` holds `tri_len` vertex indices (three per
/// triangle, counter-clockwise seen from outside). The data is copied. With
/// `MW_BUFFERS_WELD` in `flags`, coincident vertices are welded.
///
/// Errors: `MW_ERR_NULL_POINTER` (a NULL buffer with non-zero length, or out
/// NULL), `MW_ERR_INVALID_ARGUMENT` (length not a multiple of 3, misaligned
/// pointer, unknown flags), `MW_ERR_NON_FINITE`, `MW_ERR_INDEX_OUT_OF_RANGE`.
///
/// # Safety
/// `xyz` must point to `xyz_len` doubles and `tri` to `tri_len` uint32 (either
/// may be NULL when its length is 0); `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mesh_from_buffers(
    xyz: *const f64,
    xyz_len: usize,
    tri: *const u32,
    tri_len: usize,
    flags: u32,
    out: *mut *mut MwMesh,
) -> MwStatus {
    call("mw_mesh_from_buffers", || {
        // SAFETY: checked by the helpers; contract above.
        let xyz = unsafe { arg_slice(xyz, xyz_len, "xyz") }?;
        let tri = unsafe { arg_slice(tri, tri_len, "tri") }?;
        let out = unsafe { arg_out(out, "out") }?;
        check_flags(flags, MW_BUFFERS_WELD, "mw_mesh_from_buffers")?;
        give(
            out,
            Mesh::from_flat(xyz, tri, flags & MW_BUFFERS_WELD != 0)?,
        );
        Ok(())
    })
}

/// Write the number of vertices to `*out`.
///
/// # Safety
/// `mesh` NULL or a live handle; `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mesh_vertex_count(mesh: *const MwMesh, out: *mut usize) -> MwStatus {
    call("mw_mesh_vertex_count", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        unsafe { arg_out(out, "out") }?.put(m.mesh.vertex_count());
        Ok(())
    })
}

/// Write the number of triangles to `*out`.
///
/// # Safety
/// `mesh` NULL or a live handle; `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mesh_face_count(mesh: *const MwMesh, out: *mut usize) -> MwStatus {
    call("mw_mesh_face_count", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        unsafe { arg_out(out, "out") }?.put(m.mesh.face_count());
        Ok(())
    })
}

/// Copy the vertex coordinates (x, y, z per vertex: `3 * vertex_count`
/// doubles) into `buf` of capacity `len` doubles. When `needed` is not NULL it
/// receives the number of doubles required, on success and on
/// `MW_ERR_BUFFER_TOO_SMALL` (so a first call with `buf = NULL, len = 0` asks
/// for the size); on any other error nothing is written.
///
/// # Safety
/// `mesh` NULL or a live handle; `buf` NULL or `len` writable doubles; `needed`
/// NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mesh_copy_vertices(
    mesh: *const MwMesh,
    buf: *mut f64,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_mesh_copy_vertices", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let flat = m.mesh.positions().as_flattened();
        unsafe { copy_out(flat, buf, len, needed, "buf") }
    })
}

/// Copy the triangle indices (three 0-based vertex indices per triangle:
/// `3 * face_count` values) into `buf` of capacity `len`; `needed` as in
/// `mw_mesh_copy_vertices`.
///
/// # Safety
/// `mesh` NULL or a live handle; `buf` NULL or `len` writable uint32; `needed`
/// NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mesh_copy_faces(
    mesh: *const MwMesh,
    buf: *mut u32,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_mesh_copy_faces", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let flat = m.mesh.faces().as_flattened();
        unsafe { copy_out(flat, buf, len, needed, "buf") }
    })
}

/// Copy the unit face normals (x, y, z per triangle, right-hand rule on the
/// corner order; zero for a zero-area triangle) into `buf` of capacity `len`
/// doubles; `needed` as in `mw_mesh_copy_vertices`.
///
/// # Safety
/// As `mw_mesh_copy_vertices`.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mesh_copy_face_normals(
    mesh: *const MwMesh,
    buf: *mut f64,
    len: usize,
    needed: *mut usize,
) -> MwStatus {
    call("mw_mesh_copy_face_normals", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let normals = crate::mesh::measure::face_normals(&m.mesh);
        unsafe { copy_out(normals.as_flattened(), buf, len, needed, "buf") }
    })
}

/// Fill `*out` with the mesh's validation report (computed once per handle).
///
/// Errors: `MW_ERR_NULL_POINTER`; `MW_ERR_INVALID_MESH` when the signed
/// volume overflows (coordinates beyond about 1e100).
///
/// # Safety
/// `mesh` NULL or a live handle; `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mesh_validate(mesh: *const MwMesh, out: *mut MwValidation) -> MwStatus {
    call("mw_mesh_validate", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let out = unsafe { arg_out(out, "out") }?;
        let v = m.mesh.validation().checked()?;
        out.put(MwValidation {
            vertices: v.vertices,
            faces: v.faces,
            non_finite_vertices: v.non_finite_vertices,
            out_of_range_indices: v.out_of_range_indices,
            repeated_index_faces: v.repeated_index_faces,
            degenerate_faces: v.degenerate_faces,
            unreferenced_vertices: v.unreferenced_vertices,
            edges: v.edges,
            boundary_edges: v.boundary_edges,
            non_manifold_edges: v.non_manifold_edges,
            non_manifold_vertices: v.non_manifold_vertices,
            inconsistent_edges: v.inconsistent_edges,
            components: v.components,
            euler_characteristic: v.euler_characteristic,
            signed_volume: v.signed_volume,
            watertight: v.watertight,
            manifold: v.manifold,
            consistently_oriented: v.consistently_oriented,
            inward: v.inward,
        });
        Ok(())
    })
}

/// Fill `*out` with the mesh's measures: area, signed volume, centroid, AABB,
/// diagonal, oriented (minimum-volume) box, and the paper's ratios.
///
/// Errors: `MW_ERR_NULL_POINTER`; `MW_ERR_INVALID_MESH` when a measure
/// overflows f64 (coordinates beyond about 1e77: the area and the centroid's
/// moments).
///
/// # Safety
/// `mesh` NULL or a live handle; `out` NULL or writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mesh_measure(mesh: *const MwMesh, out: *mut MwMeasures) -> MwStatus {
    call("mw_mesh_measure", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let out = unsafe { arg_out(out, "out") }?;
        let s = m.mesh.measures().checked()?;
        out.put(MwMeasures {
            area: s.area,
            volume: s.volume,
            centroid: s.centroid,
            centroid_is_volumetric: s.centroid_is_volumetric,
            aabb_min: s.aabb.min,
            aabb_max: s.aabb.max,
            diagonal: s.diagonal,
            obb_center: s.obb.center,
            obb_axes: *s.obb.axes.as_flattened().first_chunk().expect("9 values"),
            obb_extents: s.obb.extents,
            obb_volume: s.obb.volume,
            cog_ratio: s.cog_ratio,
            extent_ratio: s.extent_ratio,
        });
        Ok(())
    })
}

/// Save the mesh to `path` in `format` (an `MwFormat` value). The file is
/// written to a temporary name and renamed, so a failed save never leaves a
/// truncated file in place of a good one.
///
/// Errors: `MW_ERR_NULL_POINTER`, `MW_ERR_UNSUPPORTED_FORMAT` (unknown format
/// value, or `MW_FORMAT_AUTO` with an unknown extension), `MW_ERR_IO`.
///
/// # Safety
/// `mesh` NULL or a live handle; `path` NULL or a NUL-terminated string.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_mesh_save(
    mesh: *const MwMesh,
    path: *const c_char,
    format: u32,
) -> MwStatus {
    call("mw_mesh_save", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let path = unsafe { arg_path(path, "path") }?;
        let format = match MwFormat::try_from(format) {
            Ok(MwFormat::MW_FORMAT_AUTO) => None,
            Ok(MwFormat::MW_FORMAT_STL) => Some(Format::Stl),
            Ok(MwFormat::MW_FORMAT_STL_ASCII) => Some(Format::StlAscii),
            Ok(MwFormat::MW_FORMAT_OBJ) => Some(Format::Obj),
            Ok(MwFormat::MW_FORMAT_OFF) => Some(Format::Off),
            Err(e) => {
                return Err(Error::UnsupportedFormat {
                    source_name: path.display().to_string(),
                    reason: e.describe("format"),
                })
            }
        };
        m.mesh.save(&path, format)
    })
}

/// Release a mesh handle. NULL is ignored. The handle must not be used after.
///
/// # Safety
/// `mesh` must be NULL or a handle from morphwatt not yet freed.
#[no_mangle]
pub unsafe extern "C" fn mw_mesh_free(mesh: *mut MwMesh) {
    // SAFETY: contract above.
    unsafe { release("mw_mesh_free", mesh) }
}
