//! The `morphwatt` command line.

use clap::{Parser, Subcommand, ValueEnum};
use morphwatt::mesh::{generate, Format, LoadOptions, Mesh};
use morphwatt::morph::{Constraint, Handles, Method, MorphSettings, Morpher, WeightScheme};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "morphwatt",
    version,
    about = "Morph, slice and estimate the print energy of soft, biomimetic meshes"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// The main job: pose the bundled hand through a grasp, sweep its grasp
    /// space, slice it with masks, infill and supports, estimate the energy of
    /// every pose layer by layer, and write an HTML report with plots.
    Demo(DemoArgs),
    /// Load a mesh, validate it and print its measures.
    Inspect {
        /// Mesh file (STL binary/ASCII, OBJ, OFF; told by content).
        mesh: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Keep the file's vertices as they are (no welding; STL is always welded).
        #[arg(long)]
        keep_vertices: bool,
    },
    /// Convert a mesh between formats (by the output's extension), optionally
    /// midpoint-subdivided N times (4^N faces per face; area and volume unchanged).
    Convert {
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
    },
    /// Deform a mesh: move handle vertices, keep fixed ones, and let the rest
    /// follow by Laplacian editing or ARAP (factorised once per handle set).
    Morph {
        /// Mesh file. Handle indices are its vertices in file order (OBJ, OFF are
        /// not welded unless --weld; STL is always welded).
        mesh: PathBuf,
        /// Handle file: {"fixed":[i,...], "moved":[{"index":i,"position":[x,y,z]},...],
        /// "roi":[...]} (roi optional: all vertices).
        #[arg(long)]
        handles: PathBuf,
        /// Output mesh (.stl, .obj, .off); same vertices and faces, moved.
        #[arg(long)]
        out: PathBuf,
        /// Deformation method.
        #[arg(long, value_enum, default_value = "arap")]
        method: MethodArg,
        /// Edge weights (cotan: clamped cotangent; gauss: the paper's Eq 14).
        #[arg(long, value_enum, default_value = "cotan")]
        weights: WeightsArg,
        /// ARAP iterations (most).
        #[arg(long, default_value_t = 10)]
        iterations: u32,
        /// ARAP: stop early when the relative energy change is below this.
        #[arg(long, default_value_t = 0.0)]
        tolerance: f64,
        /// Hold moved handles softly, with this weight (Eq 15), instead of exactly.
        #[arg(long)]
        soft: Option<f64>,
        /// Weld coincident vertices of OBJ/OFF input first (changes the indices).
        #[arg(long)]
        weld: bool,
        /// Print JSON instead of a summary.
        #[arg(long)]
        json: bool,
    },
    /// Minimum-volume enclosing ellipsoid (Eq 5-11) of a mesh's vertices or of
    /// a point file.
    Mvee {
        /// Input: a point file (.xyz, .txt, .pts, .csv: one "x y z" per line,
        /// whitespace or commas, '#' comments) or a mesh (STL, OBJ, OFF; its
        /// vertices). Other extensions: loaded as a mesh, and read as a point
        /// file if the content is no mesh format.
        input: PathBuf,
        /// Certified volume tolerance: vol(E) <= (1 + tol) vol(MVEE), as CGAL's eps.
        #[arg(long, default_value_t = 1e-7)]
        tol: f64,
        /// Print JSON instead of a summary.
        #[arg(long)]
        json: bool,
    },
    /// Pose a hand mesh by its rig: bones follow the finger kinematics, the skin
    /// over the joints follows by the morph (ARAP). Angles are relative to the
    /// rest pose; angles outside the joint limits are clamped (with a warning)
    /// unless --strict.
    Pose(PoseArgs),
    /// The flexible grasping space of a hand: the convex hull of the bones'
    /// minimum-volume ellipsoids swept from open to a preset (or every preset),
    /// with its centroid, area and volume; optionally whether an object fits.
    GraspSpace(GraspArgs),
    /// Slice a mesh into layers of closed, oriented polygons (uniform layer
    /// height, cut at mid-layer): per layer z, h_n (Eq 30), the signed section
    /// area (Eq 31) and the loops; with --infill, perimeters and infill
    /// toolpaths and per layer their length L_T, travel and turning points.
    Slice(SliceArgs),
    /// Per-layer geometric error between two meshes (Eq 4): both cut by the
    /// planes of the first one's layers, the largest xy distance between their
    /// contours at each plane (symmetric Hausdorff), e.g. a design against its
    /// morphed or scanned print.
    LayerError(LayerErrorArgs),
    /// Estimate a G-code file from any slicer (PrusaSlicer, Cura, OrcaSlicer,
    /// Slic3r): print time with firmware-style motion planning (acceleration,
    /// jerk, look-ahead), filament length and mass, and energy (heaters,
    /// motors, electronics, melting) in total and per layer; beside the
    /// slicer's own time estimate. Streams the file.
    Gcode(GcodeArgs),
    /// Predict a print's time, filament and energy from a mesh (mm) and print
    /// settings (Eq 27-28 and the printer power model): slices it, lays
    /// perimeters, infill and optional supports, heats the bed and hot end, and
    /// runs each layer; the energy is broken down into melting, heat-up, bed,
    /// hot end, motion and idle, per layer and in total.
    Energy(EnergyArgs),
    /// Log a live power meter on a serial port to an append-only CSV file
    /// (`time_s,power_w,event`): PZEM-004T (Modbus-RTU), SCPI analysers, or
    /// streamed `timestamp,watts` lines. An unplugged or silent meter becomes
    /// a `gap` row and is reopened with back-off (`reconnected` when it
    /// answers again); Ctrl-C ends cleanly with a `stop` row. Counters go to
    /// stderr at the end.
    Meter(MeterArgs),
    /// Total energy of a power log by trapezoidal integration (Eq 29), with
    /// gaps left out and reported; with --layers, the measured energy per
    /// layer.
    Integrate(IntegrateArgs),
    /// Write an analytic test shape (known volume and area).
    Generate {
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
    },
    /// Forward kinematics and the geometric Jacobian of a DH chain (Eq 17-20):
    /// the base-to-tip transform, frames 0..=n, the 6 x n Jacobian in the base
    /// frame (linear-velocity rows first, then angular), and the joints outside
    /// their limits (reported, not clamped).
    Fk {
        /// DH file: {"joints":[{"a","alpha","d","theta","type":"revolute"|"prismatic",
        /// "limits"?:[lo,hi],"name"?}], "convention"?:"standard"|"modified",
        /// "base"?:[16 row-major], "tool"?:[16 row-major]}.
        #[arg(long)]
        dh: PathBuf,
        /// Joint variables, one per joint (radians, or length units for
        /// prismatic joints), comma-separated: --q 0.1,-0.2,0.3.
        #[arg(
            long,
            value_delimiter = ',',
            allow_hyphen_values = true,
            required = true
        )]
        q: Vec<f64>,
        /// Print JSON instead of a summary.
        #[arg(long)]
        json: bool,
    },
    /// The OpenSCAD adapter: pose a hand mesh by its rig (as `pose`; or take
    /// any mesh as it is, without --rig), scale it to the output units (mm),
    /// and write OUT/NAME.stl, optionally the grasp-space hull
    /// OUT/NAME_hull.stl (as `grasp-space`), and OUT/NAME.scad: the
    /// parameters as OpenSCAD variables and modules NAME() and NAME_hull()
    /// that import() the files. `openscad -o part.stl OUT/NAME.scad` renders
    /// the part; `use <OUT/NAME.scad>` gives the modules.
    Scad(ScadArgs),
}

#[derive(Clone, Copy, ValueEnum)]
enum MethodArg {
    Laplacian,
    Arap,
}

#[derive(Clone, Copy, ValueEnum)]
enum WeightsArg {
    Uniform,
    Cotan,
    Gauss,
}

#[derive(Clone, Copy, ValueEnum)]
enum Shape {
    Box,
    Sphere,
    Torus,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli.cmd) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("morphwatt: error: {e}");
            ExitCode::from(1)
        }
    }
}

fn out_format(path: &std::path::Path, ascii: bool) -> Option<Format> {
    match Format::from_extension(path) {
        Some(Format::Stl) if ascii => Some(Format::StlAscii),
        f => f,
    }
}

fn run(cmd: Cmd) -> morphwatt::Result<()> {
    match cmd {
        Cmd::Demo(a) => demo_cmd(&a),
        Cmd::GraspSpace(a) => grasp_space(&a),
        Cmd::Slice(a) => slice_cmd(&a),
        Cmd::LayerError(a) => layer_error(&a),
        Cmd::Energy(a) => energy_cmd(&a),
        Cmd::Gcode(a) => gcode_cmd(&a),
        Cmd::Meter(a) => meter_cmd(&a),
        Cmd::Integrate(a) => integrate_cmd(&a),
        Cmd::Pose(a) => pose(&a),
        Cmd::Scad(a) => scad_cmd(&a),
        Cmd::Fk { dh, q, json } => fk(&dh, &q, json),
        Cmd::Morph {
            mesh,
            handles,
            out,
            method,
            weights,
            iterations,
            tolerance,
            soft,
            weld,
            json,
        } => {
            let settings = MorphSettings {
                method: match method {
                    MethodArg::Laplacian => Method::Laplacian,
                    MethodArg::Arap => Method::Arap,
                },
                weights: match weights {
                    WeightsArg::Uniform => WeightScheme::Uniform,
                    WeightsArg::Cotan => WeightScheme::Cotangent,
                    WeightsArg::Gauss => WeightScheme::Gauss,
                },
                constraint: soft.map_or(Constraint::Hard, Constraint::Soft),
                iterations,
                tolerance,
            };
            morph(&mesh, &handles, &out, &settings, weld, json)
        }
        Cmd::Inspect {
            mesh,
            json,
            keep_vertices,
        } => {
            let m = Mesh::load(
                &mesh,
                LoadOptions {
                    weld: !keep_vertices,
                },
            )?;
            inspect(&mesh, &m, json);
            Ok(())
        }
        Cmd::Convert {
            input,
            output,
            ascii,
            subdivide,
            keep_vertices,
        } => {
            let mut m = Mesh::load(
                &input,
                LoadOptions {
                    weld: !keep_vertices,
                },
            )?;
            for _ in 0..subdivide {
                m = generate::subdivide(&m);
            }
            m.save(&output, out_format(&output, ascii))
        }
        Cmd::Mvee { input, tol, json } => mvee(&input, tol, json),
        Cmd::Generate {
            shape,
            output,
            size,
            segments,
            ascii,
        } => {
            let need = |n: usize| -> morphwatt::Result<()> {
                if size.len() != n || size.iter().any(|s| !s.is_finite() || *s <= 0.0) {
                    return Err(morphwatt::Error::InvalidArgument(format!(
                        "--size needs {n} positive value(s), got {size:?}"
                    )));
                }
                Ok(())
            };
            let m = match shape {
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
                        return Err(morphwatt::Error::InvalidArgument(
                            "torus needs R > r".into(),
                        ));
                    }
                    generate::torus(size[0], size[1], segments.max(3), (segments / 2).max(3))
                }
            };
            m.save(&output, out_format(&output, ascii))
        }
    }
}

#[derive(clap::Args)]
struct DemoArgs {
    /// Folder for the report (index.html, PNG figures, report.json, the posed
    /// meshes as STL); created if missing.
    #[arg(long, default_value = "morphwatt-demo")]
    out: PathBuf,
    /// The rig preset the grasp sequence ends in.
    #[arg(long, default_value = "power")]
    preset: String,
    /// Poses after the open hand (the sequence has STEPS + 1 poses).
    #[arg(long, default_value_t = 4)]
    steps: usize,
    /// Filament: a built-in name (tpu, pla, petg, abs) or a JSON file.
    #[arg(long, default_value = "tpu")]
    material: String,
    /// Printer: a built-in name (mk3s, cr10, corexy) or a JSON file.
    #[arg(long, default_value = "mk3s")]
    printer: String,
    /// Layer height, mm.
    #[arg(long, default_value_t = 0.2)]
    layer_height: f64,
    /// Side of the layer masks, pixels.
    #[arg(long, default_value_t = 96)]
    mask_resolution: usize,
    /// Your own hand mesh instead of the bundled one (needs --rig), in the
    /// rig's rest pose, frame and units.
    #[arg(long, requires = "rig")]
    mesh: Option<PathBuf>,
    /// The rig of --mesh (JSON, format morphwatt-rig).
    #[arg(long, requires = "mesh")]
    rig: Option<PathBuf>,
    /// Factor from the rig's units to mm (the bundled hand is in metres).
    #[arg(long, default_value_t = 1000.0)]
    scale: f64,
    /// Leave the palm's ellipsoid out of the grasp space.
    #[arg(long)]
    no_palm: bool,
    /// Print the report's figures as JSON on stdout.
    #[arg(long)]
    json: bool,
}

fn demo_cmd(a: &DemoArgs) -> morphwatt::Result<()> {
    use indicatif::{ProgressBar, ProgressStyle};
    use morphwatt::demo::{self, DemoSettings};
    let material = morphwatt::energy::material::resolve(&a.material)?;
    let printer = morphwatt::energy::printer::resolve(&a.printer)?;
    let mut s = DemoSettings::new(material, printer);
    s.preset = a.preset.clone();
    s.steps = a.steps;
    s.scale = a.scale;
    s.print.layer_height_mm = a.layer_height;
    s.mask_resolution = a.mask_resolution;
    s.include_palm = !a.no_palm;
    // Hidden when stderr is not a terminal (CI logs, pipes).
    let bar = ProgressBar::new(demo::step_count(&s) as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30.cyan/blue} {pos}/{len} [{elapsed}] {msg}")
            .expect("a valid progress template")
            .progress_chars("=> "),
    );
    let mut progress = |p: demo::Progress| {
        bar.set_position(p.done as u64);
        bar.set_message(p.message);
    };
    let t0 = std::time::Instant::now();
    let result = match (&a.mesh, &a.rig) {
        (Some(m), Some(r)) => {
            let rig = morphwatt::grasp::rig::Rig::load(r)?;
            let mesh = Mesh::load(m, LoadOptions { weld: true })?;
            demo::run(&mesh, rig, &m.display().to_string(), &s, &mut progress)
        }
        _ => demo::run_bundled(&s, &mut progress),
    };
    let d = match result {
        Ok(d) => d,
        Err(e) => {
            bar.abandon();
            return Err(e);
        }
    };
    bar.set_message("writing the report");
    let w = demo::report::write(&d, &a.out)?;
    bar.finish_and_clear();
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&demo::report::to_json(&d)).expect("JSON of plain values")
        );
        return Ok(());
    }
    for p in &d.poses {
        let e = &p.estimate;
        println!(
            "t = {:.2}: {} layers, {:.2} h, {:.1} g, {:.1} kJ ({:.3} kWh)",
            p.t,
            p.layers,
            e.time_s / 3600.0,
            e.mass_g,
            e.energy.total_j() / 1e3,
            e.energy_kwh
        );
    }
    println!(
        "grasp space: {:.1} cm3 over {} ellipsoids",
        d.space.volume_mm3 / 1e3,
        d.space.ellipsoids.len()
    );
    println!(
        "report: {} ({:.1} s)",
        w.index.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn inspect(path: &std::path::Path, m: &Mesh, json: bool) {
    let v = m.validation();
    let s = m.measures();
    if json {
        let out = serde_json::json!({
            "file": path.display().to_string(),
            "vertices": v.vertices,
            "faces": v.faces,
            "watertight": v.watertight,
            "manifold": v.manifold,
            "consistently_oriented": v.consistently_oriented,
            "inward": v.inward,
            "area": s.area,
            "volume": s.volume,
            "centroid": s.centroid,
            "centroid_is_volumetric": s.centroid_is_volumetric,
            "aabb": { "min": s.aabb.min, "max": s.aabb.max },
            "diagonal": s.diagonal,
            "obb": { "center": s.obb.center, "extents": s.obb.extents, "axes": s.obb.axes, "volume": s.obb.volume },
            "cog_ratio": s.cog_ratio,
            "extent_ratio": s.extent_ratio,
            "validation": v,
            "problems": v.problems(),
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&out).expect("JSON of plain numbers")
        );
        return;
    }
    let yn = |b: bool| if b { "yes" } else { "no" };
    let p3 = |a: [f64; 3]| format!("{:.6}, {:.6}, {:.6}", a[0], a[1], a[2]);
    println!("{}", path.display());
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
        println!("  {k:<28} {val}");
    }
    let problems = v.problems();
    if !problems.is_empty() {
        println!("  problems:");
        for p in problems {
            println!("    - {p}");
        }
    }
}

fn morph(
    mesh_path: &std::path::Path,
    handles_path: &std::path::Path,
    out: &std::path::Path,
    settings: &MorphSettings,
    weld: bool,
    json: bool,
) -> morphwatt::Result<()> {
    let mesh = Mesh::load(mesh_path, LoadOptions { weld })?;
    let text = std::fs::read_to_string(handles_path).map_err(|e| morphwatt::Error::Io {
        path: handles_path.to_path_buf(),
        source: e,
    })?;
    let (handles, targets) = Handles::from_json(&text, &handles_path.display().to_string())?;
    let mut morpher = Morpher::new(&mesh, &handles, settings)?;
    let outcome = morpher.solve(&targets)?;
    let volume_before = morphwatt::mesh::measure::signed_volume(mesh.positions(), mesh.faces());
    let volume_after = morphwatt::mesh::measure::signed_volume(&outcome.positions, mesh.faces());
    let deformed = Mesh::new(outcome.positions, mesh.faces().to_vec())?;
    deformed.save(out, out_format(out, false))?;
    let setup = morpher.setup();
    if json {
        let doc = serde_json::json!({
            "mesh": mesh_path.display().to_string(),
            "out": out.display().to_string(),
            "method": settings.method.name(),
            "weights": settings.weights.name(),
            "constraint": match settings.constraint {
                Constraint::Hard => serde_json::json!("hard"),
                Constraint::Soft(w) => serde_json::json!({"soft": w}),
            },
            "vertices": mesh.vertex_count(),
            "unknowns": setup.unknowns,
            "fixed": handles.fixed.len(),
            "moved": handles.moved.len(),
            "energy": outcome.energy,
            "arap_energy": outcome.arap_energy,
            "iterations": outcome.iterations,
            "max_displacement": outcome.max_displacement,
            "volume_before": volume_before,
            "volume_after": volume_after,
            "matrix_nnz": setup.matrix_nnz,
            "factor_nnz": setup.factor_nnz,
            "timing": {
                "setup_s": setup.setup_s,
                "factorize_s": setup.factorize_s,
                "solve_s": outcome.solve_s,
                "global_s": outcome.global_s,
                "local_s": outcome.local_s,
            },
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).expect("JSON of plain values")
        );
    } else {
        println!(
            "{}: {} vertices, {} unknowns, {} {} ({} iterations)",
            out.display(),
            mesh.vertex_count(),
            setup.unknowns,
            settings.method.name(),
            settings.weights.name(),
            outcome.iterations
        );
        println!("energy (Eq 15)     {:.6e}", outcome.energy);
        if let Some(e) = outcome.arap_energy.last() {
            println!("ARAP energy        {e:.6e}");
        }
        println!("max displacement   {:.6}", outcome.max_displacement);
        println!("volume before      {volume_before:.6}");
        println!("volume after       {volume_after:.6}");
        println!(
            "time: setup {:.3} s, factorise {:.3} s, solve {:.3} s",
            setup.setup_s, setup.factorize_s, outcome.solve_s
        );
    }
    Ok(())
}

fn fk(dh: &std::path::Path, q: &[f64], json: bool) -> morphwatt::Result<()> {
    use morphwatt::grasp::kinematics::{Chain, Convention, LimitPolicy};
    let chain = Chain::load(dh)?;
    if q.len() != chain.dof() {
        return Err(morphwatt::Error::InvalidArgument(format!(
            "--q has {} values but {} has {} joints",
            q.len(),
            dh.display(),
            chain.dof()
        )));
    }
    let frames = chain.fk(q)?;
    let jac = chain.jacobian(q)?;
    let (_, outside) = chain.check_limits(q, LimitPolicy::Clamp)?;
    let n = chain.dof();
    let rows = |m: &nalgebra::Matrix4<f64>| -> Vec<[f64; 4]> {
        (0..4)
            .map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)], m[(r, 3)]])
            .collect()
    };
    let jac_rows: Vec<Vec<f64>> = (0..6)
        .map(|r| (0..n).map(|c| jac[(r, c)]).collect())
        .collect();
    let convention = match chain.convention {
        Convention::Standard => "standard",
        Convention::Modified => "modified",
    };
    if json {
        let doc = serde_json::json!({
            "dh": dh.display().to_string(),
            "convention": convention,
            "dof": n,
            "q": q,
            "tip": rows(&frames[n + 1]),
            "frames": frames[..=n].iter().map(rows).collect::<Vec<_>>(),
            "jacobian": jac_rows,
            "outside_limits": outside,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).expect("JSON of plain numbers")
        );
        return Ok(());
    }
    println!("{}: {n} joints, {convention} DH", dh.display());
    let tip = &frames[n + 1];
    println!(
        "tip position       {:.6}, {:.6}, {:.6}",
        tip[(0, 3)],
        tip[(1, 3)],
        tip[(2, 3)]
    );
    println!("tip transform (base to tip)");
    for r in rows(tip) {
        println!(
            "  {:>12.6} {:>12.6} {:>12.6} {:>12.6}",
            r[0], r[1], r[2], r[3]
        );
    }
    println!("jacobian (6 x {n}, base frame; vx vy vz wx wy wz)");
    for (name, r) in ["vx", "vy", "vz", "wx", "wy", "wz"].iter().zip(&jac_rows) {
        let cells: Vec<String> = r.iter().map(|v| format!("{v:>12.6}")).collect();
        println!("  {name} {}", cells.join(" "));
    }
    if !outside.is_empty() {
        println!("outside their limits: joints {outside:?}");
    }
    Ok(())
}

/// The points of `path`: a point file by extension, else a mesh's vertices,
/// else (content no mesh format) a point file.
fn load_points(path: &std::path::Path) -> morphwatt::Result<Vec<[f64; 3]>> {
    use morphwatt::grasp::points::read_points_named;
    let read_text = || {
        std::fs::read_to_string(path).map_err(|e| morphwatt::Error::Io {
            path: path.to_path_buf(),
            source: e,
        })
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("xyz" | "txt" | "pts" | "csv")) {
        return read_points_named(&read_text()?, &path.display().to_string());
    }
    match Mesh::load(path, LoadOptions { weld: false }) {
        Ok(m) => Ok(m.into_parts().0),
        Err(morphwatt::Error::UnsupportedFormat { .. }) => {
            read_points_named(&read_text()?, &path.display().to_string())
        }
        Err(e) => Err(e),
    }
}

fn mvee(path: &std::path::Path, tol: f64, json: bool) -> morphwatt::Result<()> {
    use morphwatt::grasp::ellipsoid::{mvee, MveeSettings};
    let points = load_points(path)?;
    let settings = MveeSettings {
        tolerance: tol,
        ..MveeSettings::default()
    };
    let t0 = std::time::Instant::now();
    let rep = mvee(&points, &settings)?;
    let time_s = t0.elapsed().as_secs_f64();
    let e = &rep.ellipsoid;
    let (axes, rot, angles, volume) = (e.semi_axes(), e.rotation(), e.angles(), e.volume());
    if json {
        let doc = serde_json::json!({
            "input": path.display().to_string(),
            "center": e.center,
            "matrix": e.matrix,
            "semi_axes": axes,
            "rotation": rot,
            "angles": angles,
            "volume": volume,
            "tolerance": tol,
            "achieved_tolerance": rep.achieved_tolerance,
            "max_level": rep.max_level,
            "iterations": rep.iterations,
            "rounds": rep.rounds,
            "points": points.len(),
            "hull_points": rep.hull_points,
            "working_set": rep.working_set,
            "support": rep.support,
            "time_s": time_s,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).expect("JSON of plain values")
        );
    } else {
        let p3 = |a: [f64; 3]| format!("{:.6}, {:.6}, {:.6}", a[0], a[1], a[2]);
        println!(
            "{}: {} points, {} after the hull prefilter, {} on the ellipsoid",
            path.display(),
            points.len(),
            rep.hull_points,
            rep.support
        );
        println!("centre             {}", p3(e.center));
        println!("semi-axes          {}", p3(axes));
        println!(
            "angles (deg)       {}  (R = Rz Ry Rx)",
            p3(angles.map(f64::to_degrees))
        );
        println!("volume             {volume:.6}");
        println!(
            "tolerance          {:.3e} achieved (asked {tol:.1e}), {} iterations, {} rounds",
            rep.achieved_tolerance, rep.iterations, rep.rounds
        );
        println!("time               {time_s:.3} s");
    }
    if rep.achieved_tolerance > tol {
        eprintln!(
            "morphwatt: warning: the iteration limit was reached at tolerance {:.3e} (asked {tol:.1e}); the ellipsoid still encloses every point",
            rep.achieved_tolerance
        );
    }
    Ok(())
}

#[derive(clap::Args)]
struct PoseArgs {
    /// Hand mesh, in the rig's rest pose, frame and units (welded on load).
    mesh: PathBuf,
    /// Rig file (JSON, format morphwatt-rig; see data/rigs/).
    #[arg(long)]
    rig: PathBuf,
    /// Named preset (open, claw, capisce, power, pinch, tripod, ...).
    #[arg(long, conflicts_with = "angles", required_unless_present = "angles")]
    preset: Option<String>,
    /// Joint angles a,b,... in rig order (radians; degrees with --degrees).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    angles: Option<Vec<f64>>,
    /// --angles are in degrees.
    #[arg(long, requires = "angles")]
    degrees: bool,
    /// Time along the sequence from open (0) to the pose (1).
    #[arg(long, default_value_t = 1.0)]
    t: f64,
    /// Write the whole sequence open -> pose in STEPS steps: OUT gets a
    /// _000, _001, ... suffix (STEPS + 1 meshes).
    #[arg(long)]
    steps: Option<usize>,
    /// Output mesh (.stl, .obj, .off).
    #[arg(long)]
    out: PathBuf,
    /// Refuse angles outside the joint limits instead of clamping them.
    #[arg(long)]
    strict: bool,
    /// ARAP iterations (most; stops early at relative change 1e-4).
    #[arg(long, default_value_t = 10)]
    iterations: u32,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

fn numbered(path: &std::path::Path, k: usize) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let name = match path.extension() {
        Some(e) => format!("{stem}_{k:03}.{}", e.to_string_lossy()),
        None => format!("{stem}_{k:03}"),
    };
    path.with_file_name(name)
}

/// The joint target of `--preset` or `--angles` (radians; degrees with
/// `--degrees`), checked once against the rig's limits so a bad angle fails
/// before any work: `--strict` refuses it, otherwise it is clamped with a
/// warning per joint. Returns the target and the policy to pose with.
fn joint_target(
    rig: &morphwatt::grasp::rig::Rig,
    preset: &Option<String>,
    angles: &Option<Vec<f64>>,
    degrees: bool,
    strict: bool,
) -> morphwatt::Result<(Vec<f64>, morphwatt::grasp::kinematics::LimitPolicy)> {
    use morphwatt::grasp::kinematics::LimitPolicy;
    let target = match (preset, angles) {
        (Some(p), _) => rig.preset(p)?,
        (None, Some(q)) if degrees => q.iter().map(|v| v.to_radians()).collect(),
        (None, Some(q)) => q.clone(),
        (None, None) => {
            return Err(morphwatt::Error::InvalidArgument(
                "--rig needs --preset NAME or --angles a,b,...".into(),
            ))
        }
    };
    let policy = if strict {
        LimitPolicy::Error
    } else {
        LimitPolicy::Clamp
    };
    let (_, clamped) = rig.check_angles(&target, policy)?;
    let names = rig.joint_names();
    for &j in &clamped {
        eprintln!(
            "morphwatt: warning: joint {} ({}) clamped to its limits {:?}",
            j,
            names[j],
            rig.limits()[j]
        );
    }
    Ok((target, policy))
}

fn pose(a: &PoseArgs) -> morphwatt::Result<()> {
    use morphwatt::grasp::pose::{PoseSettings, Poser};
    use morphwatt::grasp::rig::Rig;
    use std::time::Instant;
    let rig = Rig::load(&a.rig)?;
    let (target, policy) = joint_target(&rig, &a.preset, &a.angles, a.degrees, a.strict)?;
    if !(0.0..=1.0).contains(&a.t) {
        return Err(morphwatt::Error::InvalidArgument(format!(
            "--t {} is outside [0, 1]",
            a.t
        )));
    }
    if let Some(n) = a.steps {
        if n == 0 || n > morphwatt::grasp::space::MAX_STEPS {
            return Err(morphwatt::Error::InvalidArgument(format!(
                "--steps {n}: a sequence needs 1 to {} steps",
                morphwatt::grasp::space::MAX_STEPS
            )));
        }
    }
    let names = rig.joint_names();
    let m = Mesh::load(&a.mesh, LoadOptions { weld: true })?;
    let t0 = Instant::now();
    let mut settings = PoseSettings {
        limits: policy,
        ..PoseSettings::default()
    };
    if a.iterations == 0 {
        return Err(morphwatt::Error::InvalidArgument(
            "--iterations must be at least 1".into(),
        ));
    }
    settings.morph.iterations = a.iterations;
    let mut poser = Poser::new(&m, rig, &settings)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let times: Vec<f64> = match a.steps {
        Some(n) => (0..=n).map(|k| a.t * k as f64 / n as f64).collect(),
        None => vec![a.t],
    };
    let mut poses = Vec::new();
    for (k, &t) in times.iter().enumerate() {
        let q: Vec<f64> = target.iter().map(|v| v * t).collect();
        let posed = poser.pose(&q)?;
        let path = if a.steps.is_some() {
            numbered(&a.out, k)
        } else {
            a.out.clone()
        };
        posed.mesh.save(&path, out_format(&path, false))?;
        let v = posed.mesh.validation();
        // Relative change; undefined (null) for a mesh of zero signed volume.
        let change =
            (posed.volume_before != 0.0).then(|| posed.volume_after / posed.volume_before - 1.0);
        poses.push(serde_json::json!({
            "out": path.display().to_string(),
            "t": t,
            "angles": posed.angles,
            "clamped": posed.clamped,
            "iterations": posed.morph.iterations,
            "arap_energy": posed.morph.arap_energy.last(),
            "volume_before": posed.volume_before,
            "volume_after": posed.volume_after,
            "volume_change": change,
            "closed": v.watertight,
            "manifold": v.manifold,
            "solve_s": posed.morph.solve_s,
        }));
        if !a.json {
            println!(
                "{}: t = {t:.3}, {} iterations, volume {:.6e} -> {:.6e} ({}), closed {}, {:.3} s",
                path.display(),
                posed.morph.iterations,
                posed.volume_before,
                posed.volume_after,
                change.map_or("n/a".to_string(), |c| format!("{:+.2}%", 100.0 * c)),
                v.watertight,
                posed.morph.solve_s
            );
        }
    }
    let b = poser.binding();
    if a.json {
        let doc = serde_json::json!({
            "rig": poser.rig().name,
            "preset": a.preset,
            "joints": names,
            "bound": b.moved.len(),
            "fixed": b.fixed.len(),
            "free": b.free_count(),
            "setup_s": setup_s,
            "poses": poses,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).expect("JSON of plain values")
        );
    } else {
        println!(
            "binding: {} vertices bound to bones, {} fixed with the palm, {} free; bind + factorise {setup_s:.3} s",
            b.moved.len(),
            b.fixed.len(),
            b.free_count()
        );
    }
    Ok(())
}

#[derive(clap::Args)]
struct GraspArgs {
    /// Hand mesh, in the rig's rest pose, frame and units (welded on load).
    mesh: PathBuf,
    /// Rig file (JSON, format morphwatt-rig).
    #[arg(long)]
    rig: PathBuf,
    /// Sweep open -> this preset (default: every preset of the rig).
    #[arg(long)]
    preset: Option<String>,
    /// Poses per sequence after open.
    #[arg(long, default_value_t = 4)]
    steps: usize,
    /// Leave the palm's ellipsoid out of the hull.
    #[arg(long)]
    no_palm: bool,
    /// Cover each bone by several ellipsoids until each meets this envelope
    /// error, vol(E)/vol(hull of its points) - 1 (default: one per bone).
    #[arg(long)]
    envelope: Option<f64>,
    /// MVEE tolerance (relative volume excess).
    #[arg(long, default_value_t = 1e-7)]
    tol: f64,
    /// Write the hull mesh here (.stl, .obj, .off).
    #[arg(long)]
    hull: Option<PathBuf>,
    /// Write every ellipsoid, as one mesh, here.
    #[arg(long)]
    ellipsoids: Option<PathBuf>,
    /// An object to test against the space: a mesh or an xyz point file
    /// (in the hand's frame and units); reports the fraction inside.
    #[arg(long)]
    object: Option<PathBuf>,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

fn grasp_space(a: &GraspArgs) -> morphwatt::Result<()> {
    use morphwatt::grasp::ellipsoid::MveeSettings;
    use morphwatt::grasp::rig::Rig;
    use morphwatt::grasp::space::{GraspSpace, SpaceSettings};
    use std::time::Instant;
    let t0 = Instant::now();
    let rig = Rig::load(&a.rig)?;
    let m = Mesh::load(&a.mesh, LoadOptions { weld: true })?;
    let settings = SpaceSettings {
        mvee: MveeSettings {
            tolerance: a.tol,
            ..MveeSettings::default()
        },
        include_palm: !a.no_palm,
        envelope: a.envelope,
        ..SpaceSettings::default()
    };
    let space = GraspSpace::of_rig(&m, &rig, a.preset.as_deref(), a.steps, &settings)?;
    let elapsed = t0.elapsed().as_secs_f64();
    if let Some(p) = &a.hull {
        space.hull.save(p, out_format(p, false))?;
    }
    if let Some(p) = &a.ellipsoids {
        let (mut pos, mut tri) = (Vec::new(), Vec::new());
        for e in &space.ellipsoids {
            let em = e.ellipsoid.to_mesh(2);
            let off = pos.len() as u32;
            pos.extend_from_slice(em.positions());
            tri.extend(em.faces().iter().map(|f| f.map(|i| i + off)));
        }
        Mesh::new(pos, tri)?.save(p, out_format(p, false))?;
    }
    let fit = match &a.object {
        Some(p) => Some(space.fit(&load_points(p)?)?),
        None => None,
    };
    let bones = rig.bone_names();
    if a.json {
        let ell: Vec<serde_json::Value> = space
            .ellipsoids
            .iter()
            .map(|e| {
                serde_json::json!({
                    "pose": e.pose,
                    "bone": e.bone.map_or("palm".to_string(), |b| bones[b].clone()),
                    "center": e.ellipsoid.center,
                    "matrix": e.ellipsoid.matrix,
                    "semi_axes": e.ellipsoid.semi_axes(),
                    "angles": e.ellipsoid.angles(),
                    "volume": e.ellipsoid.volume(),
                })
            })
            .collect();
        let doc = serde_json::json!({
            "rig": rig.name,
            "preset": a.preset,
            "poses": space.ellipsoids.iter().map(|e| e.pose).max().map_or(0, |p| p + 1),
            "ellipsoids": ell,
            "centroid": space.centroid,
            "area": space.area,
            "volume": space.volume,
            "hull": { "vertices": space.hull.vertex_count(), "faces": space.hull.face_count() },
            "fit": fit.map(|f| serde_json::json!({
                "inside": f.inside, "total": f.total, "fraction": f.fraction,
                "max_outside": f.max_outside,
            })),
            "time_s": elapsed,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).expect("JSON of plain values")
        );
    } else {
        println!(
            "grasp space of {} ({} ellipsoids): volume {:.6e}, area {:.6e}, centroid [{:.6}, {:.6}, {:.6}]",
            rig.name,
            space.ellipsoids.len(),
            space.volume,
            space.area,
            space.centroid[0],
            space.centroid[1],
            space.centroid[2]
        );
        if let Some(f) = fit {
            println!(
                "object: {} of {} points inside ({:.2}%), farthest outside {:.6}",
                f.inside,
                f.total,
                100.0 * f.fraction,
                f.max_outside
            );
        }
        println!("time {elapsed:.3} s");
    }
    Ok(())
}

#[derive(clap::Args)]
struct GcodeArgs {
    /// G-code file.
    file: PathBuf,
    /// Printer profile: built-in name (mk3s, cr10, corexy) or a JSON file.
    #[arg(long, default_value = "mk3s")]
    printer: String,
    /// Filament material: built-in name (pla, petg, abs, tpu) or a JSON file.
    #[arg(long, default_value = "pla")]
    material: String,
    /// Ambient temperature: kelvin, or Celsius with a C (default 22C).
    #[arg(long, value_parser = parse_temperature)]
    ambient: Option<f64>,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct SliceArgs {
    /// Mesh file (welded on load).
    mesh: PathBuf,
    /// Uniform layer height d (mesh units, > 0, at most the model's height).
    #[arg(
        long,
        required_unless_present = "adaptive",
        conflicts_with = "adaptive"
    )]
    layer_height: Option<f64>,
    /// Adaptive layers from the surface slope, DMIN,DMAX thick (mesh units).
    #[arg(long, value_delimiter = ',', value_name = "DMIN,DMAX")]
    adaptive: Option<Vec<f64>>,
    /// With --adaptive, the cusp-height tolerance (default DMIN: never a worse
    /// stair step than uniform DMIN layers).
    #[arg(long, requires = "adaptive")]
    cusp: Option<f64>,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// With --json, include every loop's points (x, y).
    #[arg(long)]
    points: bool,
    /// Write one PNG mask per layer here (layer_0000.png, ...).
    #[arg(long)]
    masks: Option<PathBuf>,
    /// Mask side N (pixels); the paper uses 32.
    #[arg(long, default_value_t = 32)]
    resolution: usize,
    /// Mask frame: the model's XY box (the same for every layer) or each
    /// layer's own.
    #[arg(long, value_enum, default_value = "model")]
    mask_frame: MaskFrameArg,
    /// Binary masks (pixel centre inside) instead of exact area coverage.
    #[arg(long)]
    binary: bool,
    /// With --json, each layer's multi-scale 3 x 3 convolution features (Fig 9)
    /// of its mask at --resolution over this many scales: the mean and mean
    /// |response| per scale and kernel (smooth, sobel_x, sobel_y, laplacian).
    #[arg(long, value_name = "SCALES")]
    features: Option<usize>,
    /// Vertical support columns under overhangs (counts, lengths; per layer
    /// with --json).
    #[arg(long)]
    supports: bool,
    /// With --supports, the overhang threshold (degrees from vertical, 0 to 90).
    #[arg(long, requires = "supports", default_value_t = 45.0)]
    support_angle: f64,
    /// Toolpaths of every layer with this infill pattern (perimeters first);
    /// the pattern lines are spaced k W 100 / P apart for k line families
    /// (lines 1, grid 2, triangles and trihexagon 3), as Cura does.
    #[arg(long, value_enum)]
    infill: Option<InfillArg>,
    /// Infill density P in percent, 0 < P <= 100, as slicers write it.
    #[arg(long, requires = "infill", default_value_t = 20.0)]
    density: f64,
    /// Direction of the first infill line family (degrees from +x).
    #[arg(long, requires = "infill", default_value_t = 0.0)]
    infill_angle: f64,
    /// Extrusion line width W (mesh units).
    #[arg(long, requires = "infill", default_value_t = 0.4)]
    line_width: f64,
    /// Perimeter shells around each layer's region.
    #[arg(long, requires = "infill", default_value_t = 2)]
    perimeters: usize,
}

#[derive(Clone, Copy, ValueEnum)]
enum InfillArg {
    Lines,
    Grid,
    Triangles,
    Trihexagon,
}

#[derive(Clone, Copy, ValueEnum)]
enum MaskFrameArg {
    Model,
    Layer,
}

fn slice_cmd(a: &SliceArgs) -> morphwatt::Result<()> {
    use morphwatt::slice::{slice, SliceSettings};
    use std::time::Instant;
    let m = Mesh::load(&a.mesh, LoadOptions { weld: true })?;
    let t0 = Instant::now();
    let s = slice(
        &m,
        &match (&a.adaptive, a.layer_height) {
            (Some(r), _) if r.len() == 2 => {
                SliceSettings::adaptive(r[0], r[1], a.cusp.unwrap_or(r[0]))
            }
            (Some(r), _) => {
                return Err(morphwatt::Error::InvalidArgument(format!(
                    "--adaptive takes DMIN,DMAX (two numbers), not {} values",
                    r.len()
                )))
            }
            (None, Some(d)) => SliceSettings::uniform(d),
            (None, None) => unreachable!("clap requires --layer-height or --adaptive"),
        },
    )?;
    let elapsed = t0.elapsed().as_secs_f64();
    let sup = if a.supports {
        use morphwatt::slice::support::{per_layer, supports, SupportSettings};
        let t1 = Instant::now();
        let st = SupportSettings {
            threshold_deg: a.support_angle,
            bed_z: None,
        };
        let sp = supports(&m, &st)?;
        let pl = per_layer(&sp, &s);
        Some((sp, pl, t1.elapsed().as_secs_f64()))
    } else {
        None
    };
    let mut mask_s = None;
    let mut feats: Option<Vec<Vec<f64>>> = None;
    if a.masks.is_some() || a.features.is_some() {
        use morphwatt::slice::mask::{masks, MaskFrame, MaskMode};
        let t1 = Instant::now();
        let frame = match a.mask_frame {
            MaskFrameArg::Model => MaskFrame::Model,
            MaskFrameArg::Layer => MaskFrame::Layer,
        };
        let mode = if a.binary {
            MaskMode::Binary
        } else {
            MaskMode::Coverage
        };
        let ms = masks(&s, a.resolution, frame, mode)?;
        mask_s = Some(t1.elapsed().as_secs_f64());
        if let Some(scales) = a.features {
            use rayon::prelude::*;
            feats = Some(
                ms.par_iter()
                    .map(|m| morphwatt::slice::features::features(m, scales).map(|f| f.summary()))
                    .collect::<morphwatt::Result<_>>()?,
            );
        }
        if let Some(dir) = &a.masks {
            std::fs::create_dir_all(dir).map_err(|source| morphwatt::Error::Io {
                path: dir.clone(),
                source,
            })?;
            for (k, m) in ms.iter().enumerate() {
                m.save_png(&dir.join(format!("layer_{k:04}.png")))?;
            }
        }
    }
    let mut paths = None;
    if let Some(p) = a.infill {
        use morphwatt::slice::infill::{toolpaths, InfillSettings, Pattern};
        if !(a.density > 0.0 && a.density <= 100.0) {
            return Err(morphwatt::Error::InvalidArgument(format!(
                "--density {} must be a percentage in (0, 100]",
                a.density
            )));
        }
        let settings = InfillSettings {
            pattern: match p {
                InfillArg::Lines => Pattern::Lines,
                InfillArg::Grid => Pattern::Grid,
                InfillArg::Triangles => Pattern::Triangles,
                InfillArg::Trihexagon => Pattern::Trihexagon,
            },
            density: a.density / 100.0,
            angle_deg: a.infill_angle,
            line_width: a.line_width,
            perimeters: a.perimeters,
        };
        let t1 = Instant::now();
        let t = toolpaths(&s, &settings)?;
        paths = Some((settings, t, t1.elapsed().as_secs_f64()));
    }
    let open = s.open_chains();
    if open > 0 {
        eprintln!(
            "morphwatt: warning: {open} section chains do not close (the mesh is open or non-manifold); they are reported as open polylines"
        );
    }
    if a.json {
        let layers: Vec<serde_json::Value> = s
            .layers
            .iter()
            .enumerate()
            .map(|(k, l)| {
                let mut v = serde_json::json!({
                    "z": l.z,
                    "thickness": l.thickness,
                    "h_n": l.h_n,
                    "area": l.area,
                    "loops": l.loops.len(),
                    "holes": l.loops.iter().filter(|p| p.depth % 2 == 1).count(),
                    "open": l.open.len(),
                });
                if let Some((_, t, _)) = &paths {
                    let p = &t[k];
                    v["extrusion_length"] = p.extrusion_length.into();
                    v["infill_length"] = p.infill_length.into();
                    v["travel_length"] = p.travel_length.into();
                    v["turning_points"] = p.turning_points.into();
                    v["perimeters"] = p.perimeters.len().into();
                    v["infill_segments"] = p.infill.len().into();
                }
                if a.points {
                    v["polygons"] = serde_json::json!(l
                        .loops
                        .iter()
                        .map(|p| serde_json::json!({"area": p.area, "depth": p.depth, "points": p.points}))
                        .collect::<Vec<_>>());
                }
                v
            })
            .collect();
        let mut doc = serde_json::json!({
            "zmin": s.zmin,
            "zmax": s.zmax,
            "layer_height": s.layer_height,
            "layers": layers,
            "open_chains": open,
            "time_s": elapsed,
            "mask_time_s": mask_s,
        });
        if let Some((sp, pl, t)) = &sup {
            doc["support"] = serde_json::json!({
                "count": sp.count,
                "bottom": sp.bottom,
                "non_bottom": sp.non_bottom,
                "length": sp.length,
            });
            doc["support_time_s"] = serde_json::json!(t);
            for (l, n) in doc["layers"].as_array_mut().into_iter().flatten().zip(pl) {
                l["supports"] = serde_json::json!(n);
            }
        }
        if let Some(fs) = &feats {
            for (l, f) in doc["layers"].as_array_mut().into_iter().flatten().zip(fs) {
                l["features"] = serde_json::json!(f);
            }
        }
        if let Some((settings, t, time)) = &paths {
            let tot = totals(t);
            doc["infill"] = serde_json::json!({
                "pattern": settings.pattern.name(),
                "density": settings.density,
                "angle_deg": settings.angle_deg,
                "line_width": settings.line_width,
                "perimeters": settings.perimeters,
                "spacing": settings.spacing(),
            });
            doc["totals"] = serde_json::json!({
                "extrusion_length": tot.0,
                "infill_length": tot.1,
                "travel_length": tot.2,
                "turning_points": tot.3,
            });
            doc["infill_time_s"] = (*time).into();
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).expect("JSON of plain values")
        );
    } else {
        let loops: usize = s.layers.iter().map(|l| l.loops.len()).sum();
        println!(
            "{}: {} layers of {} (z {:.4} to {:.4}), {loops} loops, {open} open chains, {:.3} s",
            a.mesh.display(),
            s.layers.len(),
            s.layer_height,
            s.zmin,
            s.zmax,
            elapsed
        );
        if let Some((sp, _, t)) = &sup {
            println!(
                "supports: {} columns ({} bottom, {} non-bottom), length min {:.4} max {:.4} mean {:.4} median {:.4} sum {:.4}, {t:.3} s",
                sp.count,
                sp.bottom,
                sp.non_bottom,
                sp.length.min,
                sp.length.max,
                sp.length.mean,
                sp.length.median,
                sp.length.sum
            );
        }
        if let Some(t) = mask_s {
            println!(
                "masks: {} x {} per layer in {t:.3} s",
                a.resolution, a.resolution
            );
        }
        if let Some((settings, t, time)) = &paths {
            let (e, i, tr, n) = totals(t);
            println!(
                "toolpaths ({} {}%, {} perimeters, line width {}): extruded {e:.3} (infill {i:.3}), travel {tr:.3}, {n} turning points, {time:.3} s",
                settings.pattern,
                100.0 * settings.density,
                settings.perimeters,
                settings.line_width
            );
        }
    }
    Ok(())
}

#[derive(clap::Args)]
struct LayerErrorArgs {
    /// The reference mesh (its layers define the planes).
    reference: PathBuf,
    /// The mesh compared with it (same units and placement).
    other: PathBuf,
    /// Layer height d (mesh units).
    #[arg(long)]
    layer_height: f64,
    /// Sampling step along the contours (mesh units; the error is low by at
    /// most half of it). Default: a thousandth of the reference's bounding-box
    /// diagonal.
    #[arg(long)]
    step: Option<f64>,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

fn layer_error(a: &LayerErrorArgs) -> morphwatt::Result<()> {
    use morphwatt::slice::deviation::layer_deviation;
    use morphwatt::slice::SliceSettings;
    let ra = Mesh::load(&a.reference, LoadOptions { weld: true })?;
    let rb = Mesh::load(&a.other, LoadOptions { weld: true })?;
    let t0 = std::time::Instant::now();
    let ls = layer_deviation(&ra, &rb, &SliceSettings::uniform(a.layer_height), a.step)?;
    let elapsed = t0.elapsed().as_secs_f64();
    let worst = ls.iter().filter_map(|l| l.error.map(|e| (e, l.z))).fold(
        None,
        |m: Option<(f64, f64)>, (e, z)| match m {
            Some((me, _)) if me >= e => m,
            _ => Some((e, z)),
        },
    );
    let missing = ls.iter().filter(|l| l.error.is_none()).count();
    if a.json {
        let layers: Vec<serde_json::Value> = ls
            .iter()
            .map(|l| {
                serde_json::json!({
                    "z": l.z, "error": l.error, "at": l.at,
                    "chains_reference": l.chains_a, "chains_other": l.chains_b,
                })
            })
            .collect();
        let doc = serde_json::json!({
            "layers": layers,
            "max_error": worst.map(|w| w.0),
            "max_error_z": worst.map(|w| w.1),
            "missing_layers": missing,
            "time_s": elapsed,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).expect("JSON of plain values")
        );
    } else {
        match worst {
            Some((e, z)) => println!(
                "{} layers: largest contour error {e:.6} at z = {z:.4}; {missing} layers where only one mesh has a contour; {elapsed:.3} s",
                ls.len()
            ),
            None => println!(
                "{} layers: the meshes share no layer with contours on both sides",
                ls.len()
            ),
        }
    }
    Ok(())
}

/// (extrusion, infill, travel, turning points) over all layers.
fn totals(t: &[morphwatt::slice::infill::LayerPaths]) -> (f64, f64, f64, usize) {
    t.iter().fold((0.0, 0.0, 0.0, 0), |a, l| {
        (
            a.0 + l.extrusion_length,
            a.1 + l.infill_length,
            a.2 + l.travel_length,
            a.3 + l.turning_points,
        )
    })
}

/// A temperature: kelvin (`488.15`, `488.15K`) or Celsius with a suffix
/// (`215C`).
fn parse_temperature(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let (num, celsius) = match t.char_indices().last() {
        Some((i, 'C' | 'c')) => (&t[..i], true),
        Some((i, 'K' | 'k')) => (&t[..i], false),
        _ => (t, false),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a temperature (kelvin, or Celsius as 215C)"))?;
    if !v.is_finite() {
        return Err(format!("'{s}' is not a finite temperature"));
    }
    if !celsius && v < 150.0 {
        return Err(format!(
            "'{s}' would be {v} K, colder than anything a printer meets; \
             temperatures are kelvin unless marked: write {v}C for Celsius"
        ));
    }
    Ok(if celsius {
        morphwatt::energy::material::celsius(v)
    } else {
        v
    })
}

#[derive(clap::Args)]
struct EnergyArgs {
    /// Mesh file in mm (welded on load; must be closed).
    mesh: PathBuf,
    /// Material: tpu, pla, petg, abs, or a JSON file with one material.
    #[arg(long, default_value = "tpu")]
    material: String,
    /// Printer profile: mk3s, cr10, corexy, or a JSON file with one printer.
    #[arg(long, default_value = "mk3s")]
    printer: String,
    /// Layer thickness d (mm).
    #[arg(long, default_value_t = 0.2)]
    layer_height: f64,
    /// Printing velocity V_F (mm/s).
    #[arg(long, default_value_t = 50.0)]
    speed: f64,
    /// Travel speed (mm/s).
    #[arg(long, default_value_t = 150.0)]
    travel_speed: f64,
    /// Nozzle temperature T_n: kelvin (493.15) or Celsius with a C (220C);
    /// default the material's.
    #[arg(long, value_parser = parse_temperature)]
    nozzle_temp: Option<f64>,
    /// Bed temperature, kelvin or Celsius with a C; default the material's.
    #[arg(long, value_parser = parse_temperature)]
    bed_temp: Option<f64>,
    /// Temperature gradient: nozzle set-point change per mm of height (K/mm).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    temp_gradient: f64,
    /// Room temperature, kelvin or Celsius with a C.
    #[arg(long, value_parser = parse_temperature, default_value = "22C")]
    ambient: f64,
    /// Filament diameter (mm).
    #[arg(long, default_value_t = 1.75)]
    filament_diameter: f64,
    /// Infill pattern: lines, grid, triangles, trihexagon.
    #[arg(long, default_value = "triangles")]
    infill: String,
    /// Infill density in percent (0 < P <= 100).
    #[arg(long, default_value_t = 20.0)]
    density: f64,
    /// Extrusion line width (mm).
    #[arg(long, default_value_t = 0.4)]
    line_width: f64,
    /// Perimeter shells.
    #[arg(long, default_value_t = 2)]
    perimeters: usize,
    /// Print support columns under overhangs steeper than --support-angle.
    #[arg(long)]
    supports: bool,
    /// Overhang threshold for --supports (degrees from vertical).
    #[arg(long, default_value_t = 45.0)]
    support_angle: f64,
    /// Electricity price per kWh, for the cost line.
    #[arg(long, default_value_t = 0.30)]
    price: f64,
    /// Shortest layer time (s): faster layers are slowed to it; 0 turns it off.
    #[arg(long, default_value_t = 5.0)]
    min_layer_time: f64,
    /// Scale the mesh by this factor first (1000 for a mesh in metres).
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

fn energy_cmd(a: &EnergyArgs) -> morphwatt::Result<()> {
    use morphwatt::energy::{material, model, printer};
    use morphwatt::slice::infill::{InfillSettings, Pattern};
    let mat = material::resolve(&a.material)?;
    let prn = printer::resolve(&a.printer)?;
    if !(a.density > 0.0 && a.density <= 100.0) {
        return Err(morphwatt::Error::InvalidArgument(format!(
            "--density {} must be in (0, 100] percent",
            a.density
        )));
    }
    let mut s = model::PrintSettings::for_material(&mat);
    s.layer_height_mm = a.layer_height;
    s.speed_mm_s = a.speed;
    s.travel_speed_mm_s = a.travel_speed;
    if let Some(t) = a.nozzle_temp {
        s.nozzle_temp_k = t;
    }
    s.bed_temp_k = a.bed_temp;
    s.temp_gradient_k_mm = a.temp_gradient;
    s.ambient_k = a.ambient;
    s.filament_diameter_mm = a.filament_diameter;
    s.infill = InfillSettings {
        pattern: a.infill.parse::<Pattern>()?,
        density: a.density / 100.0,
        angle_deg: 0.0,
        line_width: a.line_width,
        perimeters: a.perimeters,
    };
    s.supports = a
        .supports
        .then_some(morphwatt::slice::support::SupportSettings {
            threshold_deg: a.support_angle,
            bed_z: None,
        });
    s.price_per_kwh = a.price;
    s.min_layer_time_s = a.min_layer_time;
    let mut m = Mesh::load(&a.mesh, LoadOptions { weld: true })?;
    if a.scale != 1.0 {
        if !(a.scale.is_finite() && a.scale > 0.0) {
            return Err(morphwatt::Error::InvalidArgument(format!(
                "--scale {} must be a positive finite factor",
                a.scale
            )));
        }
        let (p, f) = m.into_parts();
        m = Mesh::new(p.iter().map(|v| v.map(|c| c * a.scale)).collect(), f)?;
    }
    let e = model::estimate(&m, &mat, &prn, &s)?;
    if a.json {
        let layers: Vec<_> = e
            .layers
            .iter()
            .map(|l| {
                serde_json::json!({
                    "z": l.z, "thickness": l.thickness, "nozzle_temp_k": l.nozzle_temp_k,
                    "extrusion_mm": l.extrusion_mm, "travel_mm": l.travel_mm,
                    "turning_points": l.turning_points, "volume_mm3": l.volume_mm3,
                    "filament_mm": l.filament_mm, "time_s": l.time_s,
                    "energy_kj": l.energy.to_kj_json(),
                })
            })
            .collect();
        let v = serde_json::json!({
            "mesh": a.mesh.display().to_string(),
            "material": e.material, "printer": e.printer,
            "time_s": e.time_s, "heat_up_s": e.heat_up_s, "print_time_s": e.print_time_s,
            "eq28_time_s": e.eq28_time_s, "extrusion_mm": e.extrusion_mm,
            "filament_mm": e.filament_mm, "volume_mm3": e.volume_mm3, "mass_g": e.mass_g,
            "mesh_volume_mm3": e.mesh_volume_mm3, "eq27_melting_kj": e.eq27_melting_j / 1e3,
            "energy_kj": e.energy.to_kj_json(), "energy_kwh": e.energy_kwh, "cost": e.cost,
            "mean_power_w": e.mean_power_w, "support_columns": e.support_columns,
            "layers": layers,
        });
        println!("{v}");
    } else {
        let b = &e.energy;
        let total = b.total_j();
        let pct = |x: f64| if total > 0.0 { 100.0 * x / total } else { 0.0 };
        println!(
            "{}: {} on {}, {} layers",
            a.mesh.display(),
            e.material,
            e.printer,
            e.layers.len()
        );
        println!(
            "time {:.0} s ({:.2} h; heat-up {:.0} s), filament {:.0} mm, {:.2} g",
            e.time_s,
            e.time_s / 3600.0,
            e.heat_up_s,
            e.filament_mm,
            e.mass_g
        );
        for (name, j) in [
            ("melting", b.melting_j),
            ("heat-up", b.heat_up_j),
            ("bed", b.bed_j),
            ("hot end", b.hot_end_j),
            ("motion", b.motion_j),
            ("idle", b.idle_j),
        ] {
            println!("  {name:<8} {:>10.1} kJ  {:>5.1} %", j / 1e3, pct(j));
        }
        println!(
            "  total    {:>10.1} kJ = {:.4} kWh, mean {:.1} W, cost {:.4}",
            total / 1e3,
            e.energy_kwh,
            e.mean_power_w,
            e.cost
        );
    }
    Ok(())
}

#[derive(Clone, Copy, ValueEnum)]
enum ProtocolArg {
    /// PZEM-004T v3.0, Modbus-RTU (9600 8N1).
    Pzem,
    /// SCPI power analyser: a query line, one reply line in W.
    Scpi,
    /// The meter pushes `timestamp,watts` lines.
    Csv,
}

#[derive(clap::Args)]
struct MeterArgs {
    /// Serial device (e.g. /dev/ttyUSB0).
    #[arg(long)]
    port: String,
    /// The meter's protocol.
    #[arg(long, value_enum)]
    protocol: ProtocolArg,
    /// The log file (appended to; created with a header when new or empty).
    #[arg(long)]
    out: PathBuf,
    /// Poll period, s (PZEM, SCPI; the CSV stream sets its own pace).
    #[arg(long, default_value_t = 1.0)]
    interval: f64,
    /// Stop after this many samples.
    #[arg(long)]
    samples: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// Baud rate.
    #[arg(long, default_value_t = 9600)]
    baud: u32,
    /// PZEM slave address: 0xF8 (general) or 1-247; decimal or 0x hex.
    #[arg(long, default_value = "0xF8")]
    address: String,
    /// SCPI query line.
    #[arg(long, default_value = morphwatt::power::DEFAULT_SCPI_QUERY)]
    query: String,
    /// Read timeout per poll, s.
    #[arg(long, default_value_t = 1.0)]
    timeout: f64,
    /// Consecutive timeouts after which the meter counts as silent (a gap).
    #[arg(long, default_value_t = 3)]
    silent_after: u32,
}

fn seconds(v: f64, what: &str) -> morphwatt::Result<std::time::Duration> {
    if !(0.0..1e9).contains(&v) {
        return Err(morphwatt::Error::InvalidArgument(format!(
            "{what} must be a non-negative number of seconds, got {v}"
        )));
    }
    Ok(std::time::Duration::from_secs_f64(v))
}

fn parse_address(s: &str) -> morphwatt::Result<u8> {
    let t = s.trim();
    let v = match t.strip_prefix("0x").or_else(|| t.strip_prefix("0X")) {
        Some(h) => u8::from_str_radix(h, 16),
        None => t.parse::<u8>(),
    };
    v.map_err(|_| {
        morphwatt::Error::InvalidArgument(format!(
            "--address `{s}` is not a byte (decimal or 0x hex)"
        ))
    })
}

fn meter_cmd(a: &MeterArgs) -> morphwatt::Result<()> {
    use morphwatt::power::{Logger, MeterOptions, Protocol};
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let protocol = match a.protocol {
        ProtocolArg::Pzem => Protocol::Pzem {
            address: parse_address(&a.address)?,
        },
        ProtocolArg::Scpi => Protocol::Scpi {
            query: a.query.clone(),
        },
        ProtocolArg::Csv => Protocol::Csv,
    };
    let mut opts = MeterOptions::new(&a.port, protocol);
    opts.baud = a.baud;
    opts.interval = seconds(a.interval, "--interval")?;
    opts.timeout = seconds(a.timeout, "--timeout")?;
    opts.samples = a.samples;
    opts.duration = a.duration.map(|d| seconds(d, "--duration")).transpose()?;
    opts.silent_after = a.silent_after.max(1);
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)).map_err(|e| {
        morphwatt::Error::InvalidArgument(format!("cannot install the Ctrl-C handler: {e}"))
    })?;
    let mut logger = Logger::open(opts, &a.out, stop)?;
    eprintln!(
        "morphwatt meter: logging {} to {} (Ctrl-C to stop)",
        a.port,
        a.out.display()
    );
    let result = logger.run();
    eprintln!("morphwatt meter: {}", logger.counters());
    result.map(|_| ())
}

#[derive(clap::Args)]
struct IntegrateArgs {
    /// Power log: the meter's `time_s,power_w,event` CSV, or plain `t,w` rows.
    log: PathBuf,
    /// Intervals longer than this (s) are gaps (default: 10 x the median
    /// sampling interval).
    #[arg(long)]
    max_gap: Option<f64>,
    /// Integrate linearly across gaps (they are still reported).
    #[arg(long)]
    bridge_gaps: bool,
    /// Layer start times: one time (s) per line, or CSV `layer,time_s`.
    #[arg(long, conflicts_with = "gcode")]
    layers: Option<PathBuf>,
    /// The printed G-code: its layers (start times from the estimate, from
    /// --start on) are measured in the log and set beside the energy the
    /// estimate predicts for each.
    #[arg(long)]
    gcode: Option<PathBuf>,
    /// With --gcode, when the job started, in the log's time (default: the
    /// log's first sample).
    #[arg(long, requires = "gcode", allow_hyphen_values = true)]
    start: Option<f64>,
    /// With --gcode, the printer profile of the prediction.
    #[arg(long, requires = "gcode", default_value = "mk3s")]
    printer: String,
    /// With --gcode, the material of the prediction.
    #[arg(long, requires = "gcode", default_value = "pla")]
    material: String,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// Measured against predicted energy per layer: the G-code estimate's layers,
/// started at `start` plus the estimate's time before its first layer.
fn measured_vs_predicted(
    log: &morphwatt::power::PowerLog,
    opts: &morphwatt::power::Options,
    source: &str,
    gcode: &std::path::Path,
    start: Option<f64>,
    printer: &str,
    material: &str,
) -> morphwatt::Result<serde_json::Value> {
    use morphwatt::energy::gcode::{estimate_file, GcodeOptions};
    let e = estimate_file(gcode, &GcodeOptions::named(printer, material)?)?;
    let t0 = match start {
        Some(t) if t.is_finite() => t,
        Some(t) => {
            return Err(morphwatt::Error::InvalidArgument(format!(
                "--start {t} is not a finite time"
            )))
        }
        None => log.samples.first().map_or(0.0, |s| s.0),
    };
    let layer_time: f64 = e.layers.iter().map(|l| l.time_s).sum();
    let prelude = (e.time_s + e.heat_wait_s - layer_time).max(0.0);
    let mut at = t0 + prelude;
    let mut starts = Vec::with_capacity(e.layers.len());
    for l in &e.layers {
        starts.push((l.index as u64, at));
        at += l.time_s;
    }
    // Each layer from its start to the next one's; the last to the predicted
    // end of the job (not the end of the log: idling afterwards is no layer).
    let mut bounds: Vec<f64> = starts.iter().map(|s| s.1).collect();
    bounds.push(at);
    let measured = if starts.is_empty() {
        Vec::new()
    } else {
        log.windows(&bounds, opts, source)?
    };
    let rows: Vec<serde_json::Value> = measured
        .iter()
        .zip(&e.layers)
        .enumerate()
        .map(|(k, (m, p))| {
            let predicted = p.energy.total_j();
            serde_json::json!({
                "index": p.index, "z": p.z, "start_s": bounds[k], "end_s": bounds[k + 1],
                "measured_j": m, "predicted_j": predicted,
                "relative_error": if predicted > 0.0 { m / predicted - 1.0 } else { f64::NAN },
            })
        })
        .collect();
    Ok(serde_json::json!({
        "gcode": gcode.display().to_string(),
        "start_s": t0,
        "first_layer_s": t0 + prelude,
        "predicted_energy_j": e.energy.total_j(),
        "predicted_time_s": e.time_s + e.heat_wait_s,
        "layers": rows,
    }))
}

fn integrate_cmd(a: &IntegrateArgs) -> morphwatt::Result<()> {
    use morphwatt::power::{read_layer_times, Options, PowerLog};
    let source = a.log.display().to_string();
    let log = PowerLog::load(&a.log)?;
    let opts = Options {
        max_gap_s: a.max_gap,
        bridge_gaps: a.bridge_gaps,
    };
    let r = log.integrate(&opts, &source)?;
    let layers = match &a.layers {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| morphwatt::Error::Io {
                path: p.clone(),
                source,
            })?;
            let starts = read_layer_times(&text, &p.display().to_string())?;
            Some(log.layers(&starts, &opts, &source)?)
        }
        None => None,
    };
    let compared = match &a.gcode {
        Some(g) => Some(measured_vs_predicted(
            &log,
            &opts,
            &source,
            g,
            a.start,
            &a.printer,
            &a.material,
        )?),
        None => None,
    };
    if a.json {
        let mut doc = serde_json::json!({
            "file": source,
            "energy_j": r.energy_j,
            "energy_kwh": r.energy_kwh(),
            "duration_s": r.duration_s,
            "covered_s": r.covered_s,
            "samples": r.samples,
            "mean_power_w": r.mean_power_w(),
            "max_gap_s": r.max_gap_s,
            "bridged": a.bridge_gaps,
            "gaps": r.gaps,
            "torn_rows": log.torn,
        });
        if let Some(l) = &layers {
            doc["layers"] = serde_json::json!(l);
        }
        if let Some(c) = &compared {
            doc["predicted"] = c.clone();
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).expect("JSON of plain values")
        );
    } else {
        println!(
            "{source}: {:.3} J ({:.6} kWh) over {:.3} s ({:.3} s covered, {} samples, mean {:.3} W)",
            r.energy_j,
            r.energy_kwh(),
            r.duration_s,
            r.covered_s,
            r.samples,
            r.mean_power_w()
        );
        for g in &r.gaps {
            println!(
                "  gap {:.3} .. {:.3} s ({:.3} s, {}{})",
                g.start_s,
                g.end_s,
                g.end_s - g.start_s,
                if g.marked {
                    "marked in the log"
                } else {
                    "longer than the threshold"
                },
                if a.bridge_gaps {
                    ", bridged"
                } else {
                    ", not integrated"
                }
            );
        }
        if let Some(l) = &layers {
            for e in l {
                println!(
                    "  layer {:>4}: {:.3} .. {:.3} s  {:.3} J",
                    e.index, e.start_s, e.end_s, e.energy_j
                );
            }
        }
        if let Some(c) = &compared {
            println!(
                "  predicted from {}: {:.3} J over {:.3} s; per layer measured / predicted:",
                c["gcode"].as_str().unwrap_or(""),
                c["predicted_energy_j"].as_f64().unwrap_or(f64::NAN),
                c["predicted_time_s"].as_f64().unwrap_or(f64::NAN)
            );
            for r in c["layers"].as_array().into_iter().flatten() {
                let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
                println!(
                    "  layer {:>4}: {:.3} .. {:.3} s  {:.3} J measured, {:.3} J predicted ({:+.1} %)",
                    r["index"],
                    f("start_s"),
                    f("end_s"),
                    f("measured_j"),
                    f("predicted_j"),
                    100.0 * f("relative_error")
                );
            }
        }
    }
    Ok(())
}

fn gcode_cmd(a: &GcodeArgs) -> morphwatt::Result<()> {
    use morphwatt::energy::gcode::{estimate_file, GcodeOptions};
    let mut opts = GcodeOptions::named(&a.printer, &a.material)?;
    if let Some(k) = a.ambient {
        opts.ambient_k = k;
    }
    let t0 = std::time::Instant::now();
    let e = estimate_file(&a.file, &opts)?;
    let elapsed = t0.elapsed().as_secs_f64();
    for w in &e.warnings {
        eprintln!("morphwatt: warning: {w}");
    }
    if a.json {
        let layers: Vec<serde_json::Value> = e
            .layers
            .iter()
            .map(|l| {
                serde_json::json!({
                    "index": l.index,
                    "z": if l.z.is_finite() { Some(l.z) } else { None },
                    "time_s": l.time_s,
                    "filament_mm": l.filament_mm,
                    "energy_kj": l.energy.total_j() / 1e3,
                })
            })
            .collect();
        let doc = serde_json::json!({
            "file": a.file.display().to_string(),
            "printer": opts.printer.name,
            "material": opts.material.name,
            "slicer": e.slicer.name(),
            "junction": e.junction,
            "time_s": e.time_s,
            "heat_wait_s": e.heat_wait_s,
            "slicer_time_s": e.slicer_time_s,
            "slicer_filament_mm": e.slicer_filament_mm,
            "filament_mm": e.filament_mm,
            "volume_mm3": e.volume_mm3,
            "mass_g": e.mass_g,
            "filament_diameter_mm": e.filament_diameter_mm,
            "density_kg_m3": e.density_kg_m3,
            "energy_kj": e.energy.to_kj_json(),
            "energy_kwh": e.energy.total_j() / morphwatt::energy::J_PER_KWH,
            "layers": layers,
            "lines": e.lines,
            "moves": e.moves,
            "unknown_words": e.unknown_words,
            "truncated": e.truncated,
            "warnings": e.warnings,
            "elapsed_s": elapsed,
        });
        println!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
        return Ok(());
    }
    let hms = |t: f64| {
        let s = t.round() as u64;
        format!("{}h {:02}m {:02}s", s / 3600, s / 60 % 60, s % 60)
    };
    println!(
        "file        {} ({}, {} lines)",
        a.file.display(),
        e.slicer.name(),
        e.lines
    );
    match e.slicer_time_s {
        Some(s) => println!(
            "time        {} ({:.1} s; slicer says {}, {:+.2}%)",
            hms(e.time_s),
            e.time_s,
            hms(s),
            (e.time_s - s) / s * 100.0
        ),
        None => println!("time        {} ({:.1} s)", hms(e.time_s), e.time_s),
    }
    println!("heat wait   {:.1} s", e.heat_wait_s);
    match e.slicer_filament_mm {
        Some(f) => println!(
            "filament    {:.1} mm ({:.2} g of {}; slicer says {:.1} mm, {:+.2}%)",
            e.filament_mm,
            e.mass_g,
            opts.material.name,
            f,
            (e.filament_mm - f) / f * 100.0
        ),
        None => println!(
            "filament    {:.1} mm ({:.2} g of {})",
            e.filament_mm, e.mass_g, opts.material.name
        ),
    }
    let b = &e.energy;
    println!(
        "energy      {:.1} kJ ({:.4} kWh): heaters {:.1} (heat-up {:.1}, bed {:.1}, hot end {:.1}), melting {:.2}, motion {:.1}, idle {:.1} kJ",
        b.total_j() / 1e3,
        b.total_j() / morphwatt::energy::J_PER_KWH,
        b.heaters_j() / 1e3,
        b.heat_up_j / 1e3,
        b.bed_j / 1e3,
        b.hot_end_j / 1e3,
        b.melting_j / 1e3,
        b.motion_j / 1e3,
        b.idle_j / 1e3
    );
    println!(
        "layers      {}; moves {}; unknown words {}{}",
        e.layers.len(),
        e.moves,
        e.unknown_words,
        if e.truncated { "; TRUNCATED" } else { "" }
    );
    Ok(())
}

#[derive(clap::Args)]
struct ScadArgs {
    /// Mesh file (STL, OBJ, OFF; welded on load). With --rig: a hand in the
    /// rig's rest pose, frame and units.
    mesh: PathBuf,
    /// Rig file (JSON, format morphwatt-rig; see data/rigs/). Without it the
    /// mesh is written as it is (scaled).
    #[arg(long)]
    rig: Option<PathBuf>,
    /// Named preset (open, claw, capisce, power, pinch, tripod, ...).
    #[arg(long, conflicts_with = "angles", requires = "rig")]
    preset: Option<String>,
    /// Joint angles a,b,... in rig order (radians; degrees with --degrees).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        requires = "rig"
    )]
    angles: Option<Vec<f64>>,
    /// --angles are in degrees.
    #[arg(long, requires = "angles")]
    degrees: bool,
    /// Time along the sequence from open (0) to the pose (1; the default).
    #[arg(long)]
    t: Option<f64>,
    /// Factor from the mesh's units to the output units: OpenSCAD and
    /// slicers work in mm, so 1000 for a rig in metres (hand_webxr_right).
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Also write the grasp-space hull swept from open to the pose:
    /// NAME_hull.stl and module NAME_hull().
    #[arg(long, requires = "rig")]
    hull: bool,
    /// Hull: poses of the sweep after open (default 4).
    #[arg(long)]
    steps: Option<usize>,
    /// Hull: leave the palm's ellipsoid out.
    #[arg(long, requires = "hull")]
    no_palm: bool,
    /// Refuse angles outside the joint limits instead of clamping them.
    #[arg(long, requires = "rig")]
    strict: bool,
    /// ARAP iterations (most; stops early at relative change 1e-4).
    #[arg(long, default_value_t = 10)]
    iterations: u32,
    /// Module name and file stem (ASCII letters, digits, _; default: the
    /// mesh file's stem made into one).
    #[arg(long)]
    name: Option<String>,
    /// Output folder (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// `a` quoted for a POSIX shell (as it is when it needs no quotes).
fn shell_quote(a: &str) -> String {
    let plain = !a.is_empty()
        && a.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./,=:+@%".contains(c));
    if plain {
        a.to_string()
    } else {
        format!("'{}'", a.replace('\'', r"'\''"))
    }
}

/// This process's command line, quoted for a POSIX shell.
fn shell_command_line() -> String {
    std::env::args_os()
        .enumerate()
        .map(|(i, a)| {
            if i == 0 {
                "morphwatt".to_string()
            } else {
                shell_quote(&a.to_string_lossy())
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn scad_cmd(a: &ScadArgs) -> morphwatt::Result<()> {
    use morphwatt::grasp::pose::{PoseSettings, Poser};
    use morphwatt::grasp::rig::Rig;
    use morphwatt::grasp::space::{GraspSpace, SpaceSettings, MAX_STEPS};
    use morphwatt::scad::{self, Part, Value};
    let bad = |m: String| Err(morphwatt::Error::InvalidArgument(m));
    let name = match &a.name {
        Some(n) => {
            scad::check_name(n)?;
            n.clone()
        }
        None => scad::name_from_stem(
            &a.mesh
                .file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
        ),
    };
    if !(a.scale.is_finite() && a.scale > 0.0) {
        return bad(format!(
            "--scale {} must be a positive finite factor",
            a.scale
        ));
    }
    if a.rig.is_none() && a.t.is_some() {
        return bad("--t needs --rig (it is the time along a pose sequence)".into());
    }
    if !a.hull && a.steps.is_some() {
        return bad("--steps needs --hull (it is the hull's sweep)".into());
    }
    let t = a.t.unwrap_or(1.0);
    if !(0.0..=1.0).contains(&t) {
        return bad(format!("--t {t} is outside [0, 1]"));
    }
    let steps = a.steps.unwrap_or(4);
    if steps == 0 || steps > MAX_STEPS {
        return bad(format!(
            "--steps {steps}: a sequence needs 1 to {MAX_STEPS} steps"
        ));
    }
    if a.iterations == 0 {
        return bad("--iterations must be at least 1".into());
    }
    let s3 = a.scale.powi(3);
    let mut params: Vec<(String, Value)> =
        vec![("source".into(), Value::Str(a.mesh.display().to_string()))];
    let mut summary = serde_json::json!({});
    let (part, hull) = match &a.rig {
        None => (Mesh::load(&a.mesh, LoadOptions { weld: true })?, None),
        Some(rig_path) => {
            let rig = Rig::load(rig_path)?;
            let (target, policy) = joint_target(&rig, &a.preset, &a.angles, a.degrees, a.strict)?;
            let names = rig.joint_names();
            let m = Mesh::load(&a.mesh, LoadOptions { weld: true })?;
            let mut settings = PoseSettings {
                limits: policy,
                ..PoseSettings::default()
            };
            settings.morph.iterations = a.iterations;
            let q: Vec<f64> = target.iter().map(|v| v * t).collect();
            let mut poser = Poser::new(&m, rig, &settings)?;
            let posed = poser.pose(&q)?;
            // The hull is swept from open to the pose written (clamped angles).
            let hull = if a.hull {
                let poses: Vec<Vec<f64>> = (0..=steps)
                    .map(|k| {
                        let f = k as f64 / steps as f64;
                        posed.angles.iter().map(|v| v * f).collect()
                    })
                    .collect();
                let ss = SpaceSettings {
                    include_palm: !a.no_palm,
                    ..SpaceSettings::default()
                };
                Some(GraspSpace::sweep(&m, poser.rig(), poser.binding(), &poses, &ss)?.hull)
            } else {
                None
            };
            let rig = poser.rig();
            let degrees: Vec<f64> = posed.angles.iter().map(|v| v.to_degrees()).collect();
            let clamped_names: Vec<&str> =
                posed.clamped.iter().map(|&j| names[j].as_str()).collect();
            params.extend([
                ("rig".to_string(), Value::Str(rig.name.clone())),
                (
                    "rig_file".into(),
                    Value::Str(rig_path.display().to_string()),
                ),
                ("rig_units".into(), Value::Str(rig.units.clone())),
                (
                    "preset".into(),
                    a.preset.clone().map_or(Value::Undef, Value::Str),
                ),
                ("t".into(), Value::Num(t)),
                ("joints".into(), Value::strs(&names)),
                ("angles_deg".into(), Value::nums(&degrees)),
                ("clamped".into(), Value::strs(&clamped_names)),
                ("rest_volume".into(), Value::Num(posed.volume_before * s3)),
            ]);
            if a.hull {
                params.push(("hull_steps".into(), Value::Int(steps as i64)));
                params.push(("hull_palm".into(), Value::Bool(!a.no_palm)));
            }
            summary = serde_json::json!({
                "rig": rig.name,
                "preset": a.preset,
                "t": t,
                "joints": names,
                "angles": posed.angles,
                "clamped": posed.clamped,
                "iterations": posed.morph.iterations,
                "rest_volume": posed.volume_before * s3,
            });
            (posed.mesh, hull)
        }
    };
    let w = scad::write_part(
        &a.out,
        &Part {
            name: name.clone(),
            mesh: &part,
            hull: hull.as_ref(),
            scale: a.scale,
            params,
            command: Some(shell_command_line()),
        },
    )?;
    if a.json {
        let file = |f: &scad::MeshFile, p: &std::path::Path| {
            serde_json::json!({
                "path": p.display().to_string(),
                "faces": f.faces,
                "volume": f.volume,
                "area": f.area,
                "bbox": f.bbox,
                "closed": f.closed,
            })
        };
        summary["name"] = name.into();
        summary["scad"] = w.scad.display().to_string().into();
        summary["scale"] = a.scale.into();
        summary["mesh"] = file(&w.mesh, &w.mesh_path);
        summary["hull"] = match (&w.hull, &w.hull_path) {
            (Some(h), Some(p)) => file(h, p),
            _ => serde_json::Value::Null,
        };
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).expect("JSON of plain values")
        );
    } else {
        println!(
            "{}: module {name}() imports {} ({} faces, volume {:.6e}, area {:.6e}, closed {})",
            w.scad.display(),
            w.mesh.file,
            w.mesh.faces,
            w.mesh.volume,
            w.mesh.area,
            w.mesh.closed
        );
        if let Some(h) = &w.hull {
            println!(
                "{}: module {name}_hull() imports {} ({} faces, volume {:.6e}, area {:.6e})",
                w.scad.display(),
                h.file,
                h.faces,
                h.volume,
                h.area
            );
        }
        // Not NAME.stl: run from the output folder, that would overwrite the
        // part the module imports.
        println!(
            "render: openscad -o {} {}",
            shell_quote(&format!("{name}_render.stl")),
            shell_quote(&w.scad.display().to_string())
        );
    }
    Ok(())
}
