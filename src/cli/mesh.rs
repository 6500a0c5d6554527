//! Mesh files: `inspect` (validation and measures), `convert` (between
//! formats, optionally subdivided) and `generate` (analytic test shapes).

use crate::args::out_format;
use crate::output::{emit, ln};
use crate::scale::{warn_size, ScaleArgs};
use clap::ValueEnum;
use morphwatt::mesh::validate::Validation;
use morphwatt::mesh::{generate, LoadOptions, Measures, Mesh};
use morphwatt::{Error, Result};
use serde::Serialize;
use std::path::PathBuf;

/// Load a mesh, validate it and print its measures.
#[derive(clap::Args)]
pub struct InspectArgs {
    /// Mesh file (STL binary/ASCII, OBJ, OFF; told by content).
    mesh: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Keep the file's vertices as they are (no welding; STL is always welded).
    #[arg(long)]
    keep_vertices: bool,
    #[command(flatten)]
    scale: ScaleArgs,
}

/// What `inspect --json` prints: the headline flags, every measure, the
/// whole validation report and its problems in words.
#[derive(Serialize)]
struct Inspection<'a> {
    file: String,
    vertices: usize,
    faces: usize,
    watertight: bool,
    manifold: bool,
    consistently_oriented: bool,
    inward: bool,
    #[serde(flatten)]
    measures: &'a Measures,
    validation: &'a Validation,
    problems: Vec<String>,
}

pub fn run_inspect(a: &InspectArgs) -> Result<()> {
    let m = Mesh::load(
        &a.mesh,
        LoadOptions {
            weld: !a.keep_vertices,
        },
    )?;
    let scale = a.scale.factor(None)?;
    let m = m.scaled(scale)?;
    warn_size(&a.mesh, &m, scale);
    // Refused as the C ABI refuses it (mw_mesh_validate, mw_mesh_measure):
    // a mesh too large to measure in f64 has no figures to print.
    let v = m.validation().checked()?;
    let s = m.measures().checked()?;
    let doc = Inspection {
        file: a.mesh.display().to_string(),
        vertices: v.vertices,
        faces: v.faces,
        watertight: v.watertight,
        manifold: v.manifold,
        consistently_oriented: v.consistently_oriented,
        inward: v.inward,
        measures: &s,
        validation: v,
        problems: v.problems(),
    };
    emit(a.json, &doc, || inspection_text(&doc))
}

fn inspection_text(d: &Inspection) -> String {
    let (v, s) = (d.validation, d.measures);
    let yn = |b: bool| if b { "yes" } else { "no" };
    let p3 = |a: [f64; 3]| format!("{:.6}, {:.6}, {:.6}", a[0], a[1], a[2]);
    let mut t = String::new();
    ln!(t, "{}", d.file);
    let rows: Vec<(&str, String)> = vec![
        ("vertices", v.vertices.to_string()),
        ("faces", v.faces.to_string()),
        ("edges", v.edges.to_string()),
        ("components", v.components.to_string()),
        ("euler characteristic", v.euler_characteristic.to_string()),
        ("watertight", yn(v.watertight).into()),
        ("manifold", yn(v.manifold).into()),
        ("consistently oriented", yn(v.consistently_oriented).into()),
        ("inward facing", yn(v.inward).into()),
        ("area", format!("{:.6}", s.area)),
        ("volume", format!("{:.6}", s.volume)),
        (
            if s.centroid_is_volumetric {
                "centroid (volume)"
            } else {
                "centroid (surface)"
            },
            p3(s.centroid),
        ),
        ("aabb min", p3(s.aabb.min)),
        ("aabb max", p3(s.aabb.max)),
        ("aabb diagonal", format!("{:.6}", s.diagonal)),
        ("obb centre", p3(s.obb.center)),
        ("obb extents", p3(s.obb.extents)),
        ("obb volume", format!("{:.6}", s.obb.volume)),
        (
            "centre of gravity in aabb",
            format!(
                "{:.4}%, {:.4}%, {:.4}%",
                100.0 * s.cog_ratio[0],
                100.0 * s.cog_ratio[1],
                100.0 * s.cog_ratio[2]
            ),
        ),
        (
            "aabb side ratio",
            format!(
                "{:.4} : {:.4} : {:.4}",
                s.extent_ratio[0], s.extent_ratio[1], s.extent_ratio[2]
            ),
        ),
    ];
    for (k, val) in rows {
        ln!(t, "  {k:<28} {val}");
    }
    if !d.problems.is_empty() {
        ln!(t, "  problems:");
        for p in &d.problems {
            ln!(t, "    - {p}");
        }
    }
    t
}

/// Convert a mesh between formats (by the output's extension), optionally
/// midpoint-subdivided N times (4^N faces per face; area and volume unchanged).
#[derive(clap::Args)]
pub struct ConvertArgs {
    /// Input mesh.
    input: PathBuf,
    /// Output mesh (.stl binary, .obj, .off).
    output: PathBuf,
    /// Write ASCII STL instead of binary.
    #[arg(long)]
    ascii: bool,
    /// Subdivision passes.
    #[arg(long, default_value_t = 0)]
    subdivide: u32,
    /// Keep the file's vertices as they are (no welding).
    #[arg(long)]
    keep_vertices: bool,
    #[command(flatten)]
    scale: ScaleArgs,
}

pub fn run_convert(a: &ConvertArgs) -> Result<()> {
    let m = Mesh::load(
        &a.input,
        LoadOptions {
            weld: !a.keep_vertices,
        },
    )?;
    let mut m = m.scaled(a.scale.factor(None)?)?;
    for _ in 0..a.subdivide {
        m = generate::subdivide(&m);
    }
    m.save(&a.output, out_format(&a.output, a.ascii))
}

#[derive(Clone, Copy, ValueEnum)]
enum Shape {
    Box,
    Sphere,
    Torus,
}

/// Write an analytic test shape (known volume and area).
#[derive(clap::Args)]
pub struct GenerateArgs {
    /// Shape.
    shape: Shape,
    /// Output mesh (.stl, .obj, .off).
    output: PathBuf,
    /// Size (mm): box sides "a,b,c"; sphere "r"; torus "R,r".
    #[arg(long, value_delimiter = ',', default_values_t = [10.0])]
    size: Vec<f64>,
    /// Resolution: segments around (sphere, torus).
    #[arg(long, default_value_t = 64)]
    segments: u32,
    /// Write ASCII STL instead of binary.
    #[arg(long)]
    ascii: bool,
}

pub fn run_generate(a: &GenerateArgs) -> Result<()> {
    let size = &a.size;
    let need = |n: usize| -> Result<()> {
        if size.len() != n || size.iter().any(|s| !s.is_finite() || *s <= 0.0) {
            return Err(Error::InvalidArgument(format!(
                "--size needs {n} positive value(s), got {size:?}"
            )));
        }
        Ok(())
    };
    let segments = a.segments;
    let m = match a.shape {
        Shape::Box => {
            need(3)?;
            generate::cuboid([size[0], size[1], size[2]], [0.0; 3])
        }
        Shape::Sphere => {
            need(1)?;
            generate::uv_sphere(size[0], segments.max(6) / 2, segments.max(6))
        }
        Shape::Torus => {
            need(2)?;
            if size[1] >= size[0] {
                return Err(Error::InvalidArgument("torus needs R > r".into()));
            }
            generate::torus(size[0], size[1], segments.max(3), (segments / 2).max(3))
        }
    };
    m.save(&a.output, out_format(&a.output, a.ascii))
}
