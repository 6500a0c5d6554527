//! The OpenSCAD adapter's library side: a mesh (a posed hand, or any part) and
//! an optional grasp-space hull written as binary STL files beside a generated
//! `NAME.scad` file that `import()`s them.
//!
//! OpenSCAD (2021.01) has no plugin interface, so the adapter is files: the
//! `morphwatt scad` command poses the mesh and computes the hull with the rest
//! of the crate, then [`write_part`] writes
//!
//! * `DIR/NAME.stl`: the part, scaled by `scale` (binary STL, f32);
//! * `DIR/NAME_hull.stl`: the hull, scaled the same way (when given);
//! * `DIR/NAME.scad`: OpenSCAD variables `NAME_*` echoing the parameters and
//!   measures, a function `NAME_info()` returning them as `[key, value]` pairs,
//!   the modules `NAME()` and (with a hull) `NAME_hull()`, and a guarded
//!   top-level call.
//!
//! `use <NAME.scad>` gives the modules and `NAME_info()` only (OpenSCAD does not
//! run a used file's top-level statements, and its variables stay private);
//! `openscad -o out.stl NAME.scad` renders the part, with the hull as a `%`
//! background that previews but is not exported; `include <NAME.scad>` followed
//! by `NAME_render = false;` includes the variables without drawing anything.
//! `import()` paths are file names relative to the `.scad` file (OpenSCAD
//! resolves them beside the file that contains the `import()`), so the folder
//! can be moved as a whole.
//!
//! Units: the files hold the mesh's coordinates times `scale`: for a rig in
//! metres (`hand_webxr_right.rig.json`) 1000, which `morphwatt scad` takes from
//! the rig's `units` by itself, so the files are in millimetres, the unit
//! OpenSCAD users and slicers expect. `NAME_volume` and `NAME_area` are measured
//! on the scaled mesh (units cubed and squared: mm³ and mm² for a part in mm).
//!
//! Every user-supplied text (rig name, preset name, joint names, paths) goes into
//! an escaped OpenSCAD string literal ([`string_literal`], with the names and
//! numbers in the `language` submodule), never into a comment,
//! so no parameter can change the meaning of the file. Numbers must be finite.
//!
//! OpenSCAD cannot test whether a file exists. A missing STL makes it print
//! `WARNING: Can't open import file '...'` and draw nothing for that import;
//! `NAME()` echoes what it imports, the expected face count and volume, and the
//! command that regenerates the files just before, so the warning comes with the
//! fix. Exporting a file whose only object is missing exits with status 1
//! (the top-level object is empty); in a larger scene only
//! `openscad --hardwarnings` turns the warning into a failure.

mod language;

pub use language::{check_name, name_from_stem, number, string_literal, Value};

use crate::mesh::{Format, Mesh};
use crate::{Error, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The `NAME_format` value of a generated file.
pub const SCAD_FORMAT: &str = "morphwatt-scad";

/// The `NAME_format_version` of the files this version writes (1). Not
/// `pub`: cbindgen would put a public integer constant in the C header.
pub(crate) const SCAD_FORMAT_VERSION: u32 = 1;

/// `mesh` with every coordinate multiplied by `scale`.
///
/// # Errors
/// [`Error::InvalidSetting`] naming `scale` unless it is positive and
/// finite, or if it takes a coordinate beyond the float32 range of STL;
/// [`Error::NonFinite`] if a scaled coordinate overflows.
pub fn scaled(mesh: &Mesh, scale: f64) -> Result<Mesh> {
    let out = mesh.clone().scaled(scale)?;
    let largest = out
        .positions()
        .iter()
        .flat_map(|p| p.iter())
        .fold(0.0f64, |m, c| m.max(c.abs()));
    if largest > f32::MAX as f64 {
        return Err(Error::setting(
            "scale",
            format!(
                "scale {scale} makes the largest coordinate {largest:.3e}, beyond the float32 \
                 range of the binary STL files OpenSCAD imports"
            ),
        ));
    }
    Ok(out)
}

/// What [`module_text`] needs to know about one written mesh file.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshFile {
    /// The file name, relative to the `.scad` file (`NAME.stl`).
    pub file: String,
    /// Faces in the file.
    pub faces: usize,
    /// Signed volume of the scaled mesh (output units cubed).
    pub volume: f64,
    /// Area of the scaled mesh (output units squared).
    pub area: f64,
    /// Axis-aligned bounds `[min, max]` of the scaled mesh (output units).
    pub bbox: [[f64; 3]; 2],
    /// Every edge has two faces.
    pub closed: bool,
}

impl MeshFile {
    /// The measures of `mesh` (already scaled) stored as `file`.
    pub fn of(mesh: &Mesh, file: &str) -> MeshFile {
        let m = mesh.measures();
        MeshFile {
            file: file.to_string(),
            faces: mesh.face_count(),
            volume: m.volume,
            area: m.area,
            bbox: [m.aabb.min, m.aabb.max],
            closed: mesh.validation().watertight,
        }
    }
}

/// A part to write: the mesh (in its own units), the factor to the output
/// units, an optional hull, and the parameters to echo.
#[derive(Clone, Debug)]
pub struct Part<'a> {
    /// Module name, also the file stem (see [`check_name`]).
    pub name: String,
    /// The mesh, in its own (the rig's) units.
    pub mesh: &'a Mesh,
    /// The grasp-space hull, in the same units, if any.
    pub hull: Option<&'a Mesh>,
    /// Factor from the mesh's units to the output units (1000: m to mm).
    pub scale: f64,
    /// Parameters echoed as `NAME_key = value;` in this order (`rig`,
    /// `preset`, `t`, `angles_deg`, `joints`, ...). Keys are ASCII letters,
    /// digits and `_`, and must not repeat or clash with the generated ones.
    pub params: Vec<(String, Value)>,
    /// The command that regenerates the files, echoed when the part is drawn.
    pub command: Option<String>,
}

/// What [`write_part`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The `.scad` file.
    pub scad: PathBuf,
    /// The part's STL file.
    pub mesh_path: PathBuf,
    /// The part's measures (scaled).
    pub mesh: MeshFile,
    /// The hull's STL file, if any.
    pub hull_path: Option<PathBuf>,
    /// The hull's measures (scaled), if any.
    pub hull: Option<MeshFile>,
}

/// Keys [`module_text`] generates itself (parameters may not reuse them).
const GENERATED: [&str; 18] = [
    "format",
    "format_version",
    "morphwatt_version",
    "file",
    "scale",
    "faces",
    "volume",
    "area",
    "bbox",
    "closed",
    "hull_file",
    "hull_faces",
    "hull_volume",
    "hull_area",
    "hull_bbox",
    "command",
    "render",
    "info",
];

/// The text of `NAME.scad` for a part stored as `mesh` (and `hull`), scaled
/// by `scale`, with the parameters `params` and the regenerating `command`.
///
/// # Errors
/// [`Error::InvalidSetting`] for a bad name ([`check_name`]);
/// [`Error::InvalidArgument`] for a bad or repeated parameter key, or a
/// non-finite number.
pub fn module_text(
    name: &str,
    mesh: &MeshFile,
    hull: Option<&MeshFile>,
    scale: f64,
    params: &[(String, Value)],
    command: Option<&str>,
) -> Result<String> {
    check_name(name)?;
    let mut seen: Vec<&str> = Vec::new();
    for (k, _) in params {
        let ok = !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok || GENERATED.contains(&k.as_str()) || seen.contains(&k.as_str()) {
            return Err(Error::InvalidArgument(format!(
                "OpenSCAD parameter key {k:?} is empty, not made of ASCII letters, digits and _, repeated, or generated by morphwatt"
            )));
        }
        seen.push(k);
    }
    let bbox = |b: &[[f64; 3]; 2]| Value::List(vec![Value::nums(&b[0]), Value::nums(&b[1])]);
    let mut vars: Vec<(String, Value, &str)> = vec![
        ("format".into(), Value::Str(SCAD_FORMAT.into()), ""),
        (
            "format_version".into(),
            Value::Int(SCAD_FORMAT_VERSION.into()),
            "",
        ),
        (
            "morphwatt_version".into(),
            Value::Str(env!("CARGO_PKG_VERSION").into()),
            "",
        ),
        (
            "file".into(),
            Value::Str(mesh.file.clone()),
            "relative to this file",
        ),
        (
            "scale".into(),
            Value::Num(scale),
            "mesh units -> output units",
        ),
        ("faces".into(), Value::Int(mesh.faces as i64), ""),
        (
            "volume".into(),
            Value::Num(mesh.volume),
            "output units^3 (mm^3 for a part in mm)",
        ),
        ("area".into(), Value::Num(mesh.area), "output units^2"),
        ("bbox".into(), bbox(&mesh.bbox), "[min, max], output units"),
        ("closed".into(), Value::Bool(mesh.closed), ""),
    ];
    match hull {
        Some(h) => {
            vars.push(("hull_file".into(), Value::Str(h.file.clone()), ""));
            vars.push(("hull_faces".into(), Value::Int(h.faces as i64), ""));
            vars.push(("hull_volume".into(), Value::Num(h.volume), "output units^3"));
            vars.push(("hull_area".into(), Value::Num(h.area), "output units^2"));
            vars.push(("hull_bbox".into(), bbox(&h.bbox), ""));
        }
        None => vars.push(("hull_file".into(), Value::Undef, "no hull written")),
    }
    for (k, v) in params {
        vars.push((k.clone(), v.clone(), ""));
    }
    vars.push((
        "command".into(),
        command.map_or(Value::Undef, |c| Value::Str(c.into())),
        "regenerates these files",
    ));

    let mut s = String::new();
    let n = name;
    // Comments hold only the validated name: user text goes into literals.
    let _ = writeln!(
        s,
        "// {n}.scad: written by morphwatt {} (`morphwatt scad`); regenerate rather than edit.",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        s,
        "//   use <{n}.scad>          modules {n}(){} and function {n}_info() only",
        if hull.is_some() {
            format!(", {n}_hull()")
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        s,
        "//   openscad -o out.stl {n}.scad   renders {n}(){}",
        if hull.is_some() {
            format!(" ({n}_hull() is a % background: previewed, not exported)")
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        s,
        "//   include <{n}.scad> then {n}_render = false;   variables, nothing drawn"
    );
    s.push('\n');
    for (k, v, note) in &vars {
        let what = format!("{n}_{k}");
        let _ = write!(s, "{what} = {};", v.to_scad(&what)?);
        if !note.is_empty() {
            let _ = write!(s, "  // {note}");
        }
        s.push('\n');
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "// Every variable above as [key, value] pairs (variables of a used file are private)."
    );
    let pairs: Vec<String> = vars
        .iter()
        .map(|(k, _, _)| format!("[{}, {n}_{k}]", string_literal(k)))
        .collect();
    let _ = writeln!(s, "function {n}_info() = [\n  {}\n];", pairs.join(",\n  "));
    s.push('\n');
    let module = |s: &mut String, module: &str, f: &MeshFile, what: &str| -> Result<()> {
        let fname = string_literal(&f.file);
        let _ = writeln!(s, "// The {what}, as written by morphwatt (output units).");
        let _ = writeln!(s, "module {module}() {{");
        let _ = writeln!(
            s,
            "  echo(str(\"morphwatt: {module}() imports \", {fname}, \" ({} faces, volume \", {}, \"); if OpenSCAD warns it can't open that file, regenerate it: \", {n}_command));",
            f.faces,
            number(f.volume, &format!("{module} volume"))?
        );
        let _ = writeln!(s, "  import({fname}, convexity = 10);");
        let _ = writeln!(s, "}}");
        Ok(())
    };
    module(&mut s, n, mesh, "part")?;
    if let Some(h) = hull {
        s.push('\n');
        module(&mut s, &format!("{n}_hull"), h, "grasp-space hull")?;
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "// Drawn when this file is opened or exported; never by use <{n}.scad>."
    );
    let _ = writeln!(s, "{n}_render = true;");
    let _ = writeln!(s, "if ({n}_render) {{");
    let _ = writeln!(s, "  {n}();");
    if hull.is_some() {
        let _ = writeln!(s, "  %{n}_hull();");
    }
    let _ = writeln!(s, "}}");
    Ok(s)
}

/// Write `DIR/NAME.stl`, `DIR/NAME_hull.stl` (with a hull) and `DIR/NAME.scad`
/// (last, so a failed write never leaves a `.scad` without its meshes). `dir`
/// is created if missing. Each file is written to a temporary name and renamed.
///
/// # Errors
/// As [`module_text`] and [`scaled`]; [`Error::Io`] naming the folder or file
/// that cannot be created or written.
pub fn write_part(dir: &Path, part: &Part<'_>) -> Result<Written> {
    check_name(&part.name)?;
    let mesh = scaled(part.mesh, part.scale)?;
    let hull = part.hull.map(|h| scaled(h, part.scale)).transpose()?;
    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    if !dir.is_dir() {
        return Err(Error::Io {
            path: dir.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::NotADirectory, "not a directory"),
        });
    }
    let n = &part.name;
    let mesh_name = format!("{n}.stl");
    let mesh_path = dir.join(&mesh_name);
    mesh.save(&mesh_path, Some(Format::Stl))?;
    let mesh_file = MeshFile::of(&mesh, &mesh_name);
    let (hull_path, hull_file) = match &hull {
        Some(h) => {
            let hn = format!("{n}_hull.stl");
            let p = dir.join(&hn);
            h.save(&p, Some(Format::Stl))?;
            (Some(p), Some(MeshFile::of(h, &hn)))
        }
        None => (None, None),
    };
    let text = module_text(
        n,
        &mesh_file,
        hull_file.as_ref(),
        part.scale,
        &part.params,
        part.command.as_deref(),
    )?;
    let scad = dir.join(format!("{n}.scad"));
    let tmp = dir.join(format!(".{n}.scad.morphwatt-tmp"));
    let io = |source| Error::Io {
        path: scad.clone(),
        source,
    };
    if let Err(e) = std::fs::write(&tmp, text).and_then(|()| std::fs::rename(&tmp, &scad)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(Written {
        scad,
        mesh_path,
        mesh: mesh_file,
        hull_path,
        hull: hull_file,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate;

    fn file(name: &str) -> MeshFile {
        MeshFile {
            file: name.into(),
            faces: 12,
            volume: 6000.0,
            area: 2200.0,
            bbox: [[-5.0, -10.0, -15.0], [5.0, 10.0, 15.0]],
            closed: true,
        }
    }

    #[test]
    fn the_text_has_variables_modules_and_a_guarded_call() {
        let params = vec![
            ("rig".to_string(), Value::Str("webxr \"right\"".into())),
            ("preset".to_string(), Value::Str("zq\nzq".into())),
            ("t".to_string(), Value::Num(0.5)),
            ("angles_deg".to_string(), Value::nums(&[10.0, -20.5])),
        ];
        let hull = file("hand_hull.stl");
        let t = module_text(
            "hand",
            &file("hand.stl"),
            Some(&hull),
            1000.0,
            &params,
            Some("morphwatt scad \"x\""),
        )
        .unwrap();
        for line in [
            "hand_format = \"morphwatt-scad\";",
            "hand_format_version = 1;",
            "hand_faces = 12;",
            "hand_file = \"hand.stl\";",
            "hand_scale = 1000.0;",
            "hand_volume = 6000.0;",
            "hand_bbox = [[-5.0, -10.0, -15.0], [5.0, 10.0, 15.0]];",
            "hand_closed = true;",
            "hand_hull_file = \"hand_hull.stl\";",
            "hand_rig = \"webxr \\\"right\\\"\";",
            "hand_preset = \"zq\\nzq\";",
            "hand_t = 0.5;",
            "hand_angles_deg = [10.0, -20.5];",
            "hand_command = \"morphwatt scad \\\"x\\\"\";",
            "module hand() {",
            "  import(\"hand.stl\", convexity = 10);",
            "module hand_hull() {",
            "  import(\"hand_hull.stl\", convexity = 10);",
            "hand_render = true;",
            "if (hand_render) {",
            "  hand();",
            "  %hand_hull();",
            "  [\"preset\", hand_preset],",
        ] {
            assert!(
                t.lines().any(|l| l.starts_with(line)),
                "no line {line:?} in\n{t}"
            );
        }
        // Braces and brackets balance outside string literals; every
        // statement line outside them ends a statement.
        let (mut depth, mut in_str, mut esc) = (0i32, false, false);
        for c in t
            .lines()
            .filter(|l| !l.starts_with("//"))
            .flat_map(|l| l.chars().chain(['\n']))
        {
            if in_str {
                assert!(c != '\n', "newline inside a string literal");
                match (esc, c) {
                    (true, _) => esc = false,
                    (false, '\\') => esc = true,
                    (false, '"') => in_str = false,
                    _ => {}
                }
                continue;
            }
            match c {
                '"' => in_str = true,
                '{' | '[' | '(' => depth += 1,
                '}' | ']' | ')' => depth -= 1,
                _ => {}
            }
            assert!(depth >= 0);
        }
        assert!(!in_str && depth == 0);
        // The parameters' text appears only inside literals, never in comments.
        assert!(!t
            .lines()
            .filter(|l| l.trim_start().starts_with("//"))
            .any(|l| l.contains("webxr") || l.contains("zq")));
    }

    #[test]
    fn without_a_hull_there_is_no_hull_module() {
        let t = module_text("box", &file("box.stl"), None, 2.0, &[], None).unwrap();
        assert!(t.contains("box_hull_file = undef;"));
        assert!(t.contains("box_command = undef;"));
        assert!(!t.contains("module box_hull"));
        assert!(!t.contains("%box_hull"));
        assert!(t.contains("module box() {"));
    }

    #[test]
    fn bad_keys_and_numbers_are_refused() {
        let f = file("p.stl");
        for key in ["", "a-b", "volume", "render", "x y"] {
            let p = vec![(key.to_string(), Value::Num(1.0))];
            assert!(
                module_text("p", &f, None, 1.0, &p, None).is_err(),
                "{key:?}"
            );
        }
        let twice = vec![
            ("t".to_string(), Value::Num(1.0)),
            ("t".to_string(), Value::Num(2.0)),
        ];
        assert!(module_text("p", &f, None, 1.0, &twice, None).is_err());
        let nan = vec![("t".to_string(), Value::Num(f64::NAN))];
        let e = module_text("p", &f, None, 1.0, &nan, None).unwrap_err();
        assert!(e.to_string().contains("p_t"), "{e}");
        assert!(module_text("2p", &f, None, 1.0, &[], None).is_err());
    }

    #[test]
    fn write_part_scales_the_mesh_and_measures_the_scaled_one() {
        let dir = tempfile::tempdir().unwrap();
        let m = generate::cuboid([1.0, 2.0, 3.0], [0.0; 3]);
        let part = Part {
            name: "b".into(),
            mesh: &m,
            hull: Some(&m),
            scale: 10.0,
            params: vec![],
            command: None,
        };
        let w = write_part(&dir.path().join("sub"), &part).unwrap();
        assert!((w.mesh.volume - 6000.0).abs() < 1e-9);
        assert!((w.mesh.area - 2200.0).abs() < 1e-9);
        assert_eq!(w.mesh.bbox, [[-5.0, -10.0, -15.0], [5.0, 10.0, 15.0]]);
        let back = Mesh::load(&w.mesh_path, Default::default()).unwrap();
        assert!((back.measures().volume - 6000.0).abs() < 1e-9);
        assert!(w.hull_path.as_ref().unwrap().ends_with("b_hull.stl"));
        let text = std::fs::read_to_string(&w.scad).unwrap();
        assert!(text.contains("b_volume = 6000.0;"));
        for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let p = Part {
                scale: s,
                ..part.clone()
            };
            assert!(write_part(dir.path(), &p).is_err());
        }
        // A file where the folder should be.
        let f = dir.path().join("file");
        std::fs::write(&f, "x").unwrap();
        let e = write_part(&f, &part).unwrap_err();
        assert!(
            matches!(e, Error::Io { .. }) && e.to_string().contains("file"),
            "{e}"
        );
    }
}
