//! `gcode`: a slicer's G-code file through a firmware-style planner and the
//! printer power model; `--annotate` (PrusaSlicer post-processing) and
//! `--save-energy` (the rewrites) on the same estimate.

use crate::args::{flagged, parse_temperature, print_flagged, Flags};
use crate::output::{emit, ln, warn};
use morphwatt::energy::gcode::annotate::{annotate_file, AnnotateOptions};
use morphwatt::energy::gcode::save::{
    material_of_file, save_energy_file, Figures, Rule, SaveOptions, Saved,
};
use morphwatt::energy::gcode::{estimate_file, GcodeEstimate, GcodeOptions, Junction};
use morphwatt::energy::{BreakdownKj, J_PER_KWH};
use morphwatt::Result;
use serde::Serialize;
use std::path::PathBuf;

/// Estimate a G-code file from any slicer (PrusaSlicer, Cura, OrcaSlicer,
/// Slic3r): print time with firmware-style motion planning (acceleration,
/// jerk, look-ahead), filament length and mass, and energy (heaters,
/// motors, electronics, melting) in total and per layer; beside the
/// slicer's own time estimate. Streams the file.
#[derive(clap::Args)]
pub struct GcodeArgs {
    /// G-code file.
    file: PathBuf,
    /// Printer profile: built-in name (mk3s, cr10, corexy) or a JSON file.
    #[arg(long, default_value = "mk3s")]
    printer: String,
    /// Filament material: built-in name (pla, petg, abs, tpu) or a JSON file.
    /// Default pla; with --save-energy, the file's own filament_type when it
    /// names one of them.
    #[arg(long)]
    material: Option<String>,
    /// Ambient temperature: kelvin, or Celsius with a C (default 22C).
    #[arg(long, value_parser = parse_temperature)]
    ambient: Option<f64>,
    /// Rewrite FILE in place with energy comments: one per layer, a summary
    /// block (`; morphwatt energy_kwh = ...`); an earlier annotation is
    /// replaced, every other byte kept. Atomic. As a PrusaSlicer /
    /// SuperSlicer / OrcaSlicer post-processing script: `morphwatt gcode
    /// --annotate` (the slicer appends the path; SLIC3R_PP_OUTPUT_NAME names
    /// the file in the summary).
    #[arg(long)]
    annotate: bool,
    /// With --annotate: an M117 display message per layer with the energy
    /// so far.
    #[arg(long, requires = "annotate")]
    m117: bool,
    /// Rewrite FILE in place with energy-saving rules, comma-separated and
    /// applied in that order: bed-off-after[:N] (bed off after N layers,
    /// default 3; refused for PETG and ABS), bed-min-after[:N] (bed at the
    /// material's minimum after N layers, default 1), heat-together (bed and
    /// hot end heat at once). Prints each rule's saving, before and after,
    /// from the same estimate. Atomic; every changed or added line is tagged
    /// `; morphwatt save-energy <rule>`, and a second run replaces the first.
    #[arg(long, value_name = "RULES")]
    save_energy: Option<String>,
    /// With --save-energy: print the savings, write nothing.
    #[arg(long, requires = "save_energy", conflicts_with = "annotate")]
    dry_run: bool,
    /// Electricity price per kWh, for the cost line.
    #[arg(long, default_value_t = 0.30)]
    price: f64,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
}

/// The settings fields `gcode`'s errors name, and their flags.
pub const GCODE_FLAGS: Flags = &[
    ("ambient_k", "--ambient"),
    ("price_per_kwh", "--price"),
    ("rules", "--save-energy"),
    ("material", "--material"),
];

/// What `gcode --annotate` changed in the file.
#[derive(Serialize)]
pub(crate) struct AnnotateReport {
    added_lines: usize,
    replaced_lines: usize,
    bytes_before: u64,
    bytes_after: u64,
}

/// One layer of the `gcode` JSON: its z (null when it extrudes nothing),
/// time (s), filament (mm), the hot end's set-point where it starts (K) and
/// energy (kJ).
#[derive(Serialize)]
struct GcodeLayerReport {
    index: usize,
    z: Option<f64>,
    time_s: f64,
    filament_mm: f64,
    nozzle_temp_k: f64,
    energy_kj: f64,
}

/// What `gcode` reports.
#[derive(Serialize)]
pub(crate) struct GcodeReport {
    file: String,
    printer: String,
    material: String,
    slicer: &'static str,
    junction: Junction,
    time_s: f64,
    heat_wait_s: f64,
    slicer_time_s: Option<f64>,
    slicer_filament_mm: Option<f64>,
    filament_mm: f64,
    volume_mm3: f64,
    mass_g: f64,
    filament_diameter_mm: f64,
    density_kg_m3: f64,
    energy_kj: BreakdownKj,
    energy_kwh: f64,
    cost: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    annotated: Option<AnnotateReport>,
    layers: Vec<GcodeLayerReport>,
    lines: u64,
    moves: u64,
    unknown_words: u64,
    truncated: bool,
    warnings: Vec<String>,
    elapsed_s: f64,
}

pub fn run_gcode(a: &GcodeArgs) -> Result<()> {
    let mut opts = GcodeOptions::named(&a.printer, a.material.as_deref().unwrap_or("pla"))?;
    if let Some(k) = a.ambient {
        opts.ambient_k = k;
    }
    let ao = AnnotateOptions {
        estimate: opts.clone(),
        price_per_kwh: a.price,
        m117: a.m117,
        output_name: std::env::var("SLIC3R_PP_OUTPUT_NAME").ok(),
    };
    // The price is checked for both (the cost line), before any reading.
    print_flagged(ao.validate())?;
    if let Some(spec) = &a.save_energy {
        return run_save_energy(a, spec, opts, &ao);
    }
    let t0 = std::time::Instant::now();
    let (e, annotated) = if a.annotate {
        let done = print_flagged(annotate_file(&a.file, &ao))?;
        let r = AnnotateReport {
            added_lines: done.added_lines,
            replaced_lines: done.replaced_lines,
            bytes_before: done.bytes_before,
            bytes_after: done.bytes_after,
        };
        (done.estimate, Some(r))
    } else {
        (estimate_file(&a.file, &opts)?, None)
    };
    let elapsed = t0.elapsed().as_secs_f64();
    for w in &e.warnings {
        warn(w);
    }
    let r = gcode_report(
        a.file.display().to_string(),
        &opts,
        &e,
        a.price,
        elapsed,
        annotated,
    );
    emit(a.json, &r, || gcode_text(&r, &e, a.price))
}

/// The `gcode` summary of `r` (`e` its estimate).
pub(crate) fn gcode_text(r: &GcodeReport, e: &GcodeEstimate, price: f64) -> String {
    let hms = |t: f64| {
        let s = t.round() as u64;
        format!("{}h {:02}m {:02}s", s / 3600, s / 60 % 60, s % 60)
    };
    let mut t = String::new();
    ln!(
        t,
        "file        {} ({}, {} lines)",
        r.file,
        r.slicer,
        r.lines
    );
    match r.slicer_time_s {
        Some(s) => ln!(
            t,
            "time        {} ({:.1} s; slicer says {}, {:+.2}%)",
            hms(r.time_s),
            r.time_s,
            hms(s),
            (r.time_s - s) / s * 100.0
        ),
        None => ln!(t, "time        {} ({:.1} s)", hms(r.time_s), r.time_s),
    }
    ln!(t, "heat wait   {:.1} s", r.heat_wait_s);
    match r.slicer_filament_mm {
        Some(f) => ln!(
            t,
            "filament    {:.1} mm ({:.2} g of {}; slicer says {:.1} mm, {:+.2}%)",
            r.filament_mm,
            r.mass_g,
            r.material,
            f,
            (r.filament_mm - f) / f * 100.0
        ),
        None => ln!(
            t,
            "filament    {:.1} mm ({:.2} g of {})",
            r.filament_mm,
            r.mass_g,
            r.material
        ),
    }
    let b = &e.energy;
    ln!(
        t,
        "energy      {:.1} kJ ({:.4} kWh): heaters {:.1} (heat-up {:.1}, bed {:.1}, hot end {:.1}), melting {:.2}, motion {:.1}, idle {:.1} kJ",
        b.total_j() / 1e3,
        b.total_j() / J_PER_KWH,
        b.heaters_j() / 1e3,
        b.heat_up_j / 1e3,
        b.bed_j / 1e3,
        b.hot_end_j / 1e3,
        b.melting_j / 1e3,
        b.motion_j / 1e3,
        b.idle_j / 1e3
    );
    ln!(
        t,
        "layers      {}; moves {}; unknown words {}{}",
        r.layers.len(),
        r.moves,
        r.unknown_words,
        if r.truncated { "; TRUNCATED" } else { "" }
    );
    ln!(t, "cost        {:.4} (at {} per kWh)", r.cost, price);
    if let Some(x) = &r.annotated {
        ln!(
            t,
            "annotated   {}: {} lines added{}",
            r.file,
            x.added_lines,
            if x.replaced_lines > 0 {
                format!(", {} of an earlier annotation replaced", x.replaced_lines)
            } else {
                String::new()
            }
        );
    }
    t
}

/// The `gcode` report of estimate `e` of `file`.
pub(crate) fn gcode_report(
    file: String,
    opts: &GcodeOptions,
    e: &GcodeEstimate,
    price: f64,
    elapsed_s: f64,
    annotated: Option<AnnotateReport>,
) -> GcodeReport {
    GcodeReport {
        file,
        printer: opts.printer.name.clone(),
        material: opts.material.name.clone(),
        slicer: e.slicer.name(),
        junction: e.junction,
        time_s: e.time_s,
        heat_wait_s: e.heat_wait_s,
        slicer_time_s: e.slicer_time_s,
        slicer_filament_mm: e.slicer_filament_mm,
        filament_mm: e.filament_mm,
        volume_mm3: e.volume_mm3,
        mass_g: e.mass_g,
        filament_diameter_mm: e.filament_diameter_mm,
        density_kg_m3: e.density_kg_m3,
        energy_kj: e.energy.to_kj(),
        energy_kwh: e.energy.total_j() / J_PER_KWH,
        cost: e.energy.total_j() / J_PER_KWH * price,
        annotated,
        layers: e
            .layers
            .iter()
            .map(|l| GcodeLayerReport {
                index: l.index,
                z: l.z.is_finite().then_some(l.z),
                time_s: l.time_s,
                filament_mm: l.filament_mm,
                nozzle_temp_k: l.nozzle_temp_k,
                energy_kj: l.energy.total_j() / 1e3,
            })
            .collect(),
        lines: e.lines,
        moves: e.moves,
        unknown_words: e.unknown_words,
        truncated: e.truncated,
        warnings: e.warnings.clone(),
        elapsed_s,
    }
}

/// Figures of one estimate in the `gcode --save-energy` JSON.
#[derive(Serialize)]
struct FiguresReport {
    energy_kj: BreakdownKj,
    energy_kwh: f64,
    time_s: f64,
    heat_wait_s: f64,
}

impl FiguresReport {
    fn of(f: &Figures) -> Self {
        FiguresReport {
            energy_kj: f.energy.to_kj(),
            energy_kwh: f.energy.total_j() / J_PER_KWH,
            time_s: f.time_s,
            heat_wait_s: f.heat_wait_s,
        }
    }
}

/// What a rule (or all of them) saves: before - after.
#[derive(Serialize)]
struct SavingReport {
    energy_kj: f64,
    energy_kwh: f64,
    percent: f64,
    time_s: f64,
    heat_wait_s: f64,
}

impl SavingReport {
    fn of(before: &Figures, after: &Figures) -> Self {
        let (b, a) = (before.energy.total_j(), after.energy.total_j());
        SavingReport {
            energy_kj: (b - a) / 1e3,
            energy_kwh: (b - a) / J_PER_KWH,
            percent: if b > 0.0 { (b - a) / b * 100.0 } else { 0.0 },
            time_s: before.time_s - after.time_s,
            heat_wait_s: before.heat_wait_s - after.heat_wait_s,
        }
    }
}

/// One rule of the `gcode --save-energy` report.
#[derive(Serialize)]
struct RuleReport {
    rule: String,
    applied: bool,
    note: String,
    changed_lines: usize,
    inserted_lines: usize,
    before: FiguresReport,
    after: FiguresReport,
    saving: SavingReport,
}

/// All rules together.
#[derive(Serialize)]
struct TotalReport {
    before: FiguresReport,
    after: FiguresReport,
    saving: SavingReport,
    cost_before: f64,
    cost_after: f64,
}

/// What `gcode --save-energy` reports.
#[derive(Serialize)]
struct SaveReport {
    file: String,
    printer: String,
    material: String,
    dry_run: bool,
    written: bool,
    reverted_lines: usize,
    bytes_before: u64,
    bytes_after: u64,
    rules: Vec<RuleReport>,
    total: TotalReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    annotated: Option<AnnotateReport>,
    warnings: Vec<String>,
    elapsed_s: f64,
}

/// `gcode --save-energy RULES` (then `--annotate`, if asked, on the
/// result).
fn run_save_energy(
    a: &GcodeArgs,
    spec: &str,
    mut opts: GcodeOptions,
    ao: &AnnotateOptions,
) -> Result<()> {
    let rules = Rule::parse_list(spec).map_err(|e| flagged(e, GCODE_FLAGS))?;
    if a.material.is_none() {
        if let Some(m) = material_of_file(&a.file)? {
            opts.material = m;
        }
    }
    let ao = &AnnotateOptions {
        estimate: opts.clone(),
        ..ao.clone()
    };
    let so = SaveOptions {
        estimate: opts.clone(),
        rules,
        dry_run: a.dry_run,
    };
    let t0 = std::time::Instant::now();
    let saved = save_energy_file(&a.file, &so).map_err(|e| flagged(e, GCODE_FLAGS))?;
    let annotated = if a.annotate {
        let done = print_flagged(annotate_file(&a.file, ao))?;
        Some(AnnotateReport {
            added_lines: done.added_lines,
            replaced_lines: done.replaced_lines,
            bytes_before: done.bytes_before,
            bytes_after: done.bytes_after,
        })
    } else {
        None
    };
    for w in &saved.after.warnings {
        warn(w);
    }
    let r = save_report(a, &opts, &saved, annotated, t0.elapsed().as_secs_f64());
    emit(a.json, &r, || save_text(&r))
}

fn save_report(
    a: &GcodeArgs,
    opts: &GcodeOptions,
    s: &Saved,
    annotated: Option<AnnotateReport>,
    elapsed_s: f64,
) -> SaveReport {
    let before = Figures {
        energy: s.before.energy,
        time_s: s.before.time_s,
        heat_wait_s: s.before.heat_wait_s,
    };
    let after = Figures {
        energy: s.after.energy,
        time_s: s.after.time_s,
        heat_wait_s: s.after.heat_wait_s,
    };
    let kwh = |f: &Figures| f.energy.total_j() / J_PER_KWH;
    SaveReport {
        file: a.file.display().to_string(),
        printer: opts.printer.name.clone(),
        material: opts.material.name.clone(),
        dry_run: a.dry_run,
        written: s.written,
        reverted_lines: s.reverted_lines,
        bytes_before: s.bytes_before,
        bytes_after: s.bytes_after,
        rules: s
            .rules
            .iter()
            .map(|o| RuleReport {
                rule: o.rule.to_string(),
                applied: o.applied,
                note: o.note.clone(),
                changed_lines: o.changed_lines,
                inserted_lines: o.inserted_lines,
                before: FiguresReport::of(&o.before),
                after: FiguresReport::of(&o.after),
                saving: SavingReport::of(&o.before, &o.after),
            })
            .collect(),
        total: TotalReport {
            before: FiguresReport::of(&before),
            after: FiguresReport::of(&after),
            saving: SavingReport::of(&before, &after),
            cost_before: kwh(&before) * a.price,
            cost_after: kwh(&after) * a.price,
        },
        annotated,
        warnings: s.after.warnings.clone(),
        elapsed_s,
    }
}

/// The `gcode --save-energy` summary of `r`.
fn save_text(r: &SaveReport) -> String {
    let hms = |t: f64| {
        let s = t.round() as u64;
        format!("{}h {:02}m {:02}s", s / 3600, s / 60 % 60, s % 60)
    };
    let line = |name: &str, b: &FiguresReport, a: &FiguresReport, s: &SavingReport| {
        format!(
            "{name:<18} {:>9.1} -> {:>9.1} kJ  saves {:>7.1} kJ ({:>5.1} %, {:.4} kWh); time {} -> {}",
            b.energy_kj.total,
            a.energy_kj.total,
            s.energy_kj,
            s.percent,
            s.energy_kwh,
            hms(b.time_s + b.heat_wait_s),
            hms(a.time_s + a.heat_wait_s)
        )
    };
    let mut t = String::new();
    ln!(
        t,
        "save-energy {} ({} on {}; time with heater waits)",
        r.file,
        r.material,
        r.printer
    );
    for x in &r.rules {
        ln!(t, "{}", line(&x.rule, &x.before, &x.after, &x.saving));
        ln!(t, "{:<18} {}", "", x.note);
    }
    ln!(
        t,
        "{}",
        line("total", &r.total.before, &r.total.after, &r.total.saving)
    );
    ln!(
        t,
        "{:<18} cost {:.4} -> {:.4}",
        "",
        r.total.cost_before,
        r.total.cost_after
    );
    let (changed, inserted): (usize, usize) = r.rules.iter().fold((0, 0), |(c, i), x| {
        (c + x.changed_lines, i + x.inserted_lines)
    });
    let undone = if r.reverted_lines > 0 {
        format!(
            " ({} lines of an earlier run undone first)",
            r.reverted_lines
        )
    } else {
        String::new()
    };
    if r.dry_run {
        ln!(t, "dry run     nothing written");
    } else if r.written {
        ln!(
            t,
            "written     {}: {changed} line(s) changed, {inserted} added{undone}",
            r.file
        );
    } else {
        ln!(
            t,
            "unchanged   {}: it already is what these rules make of it",
            r.file
        );
    }
    if let Some(x) = &r.annotated {
        ln!(t, "annotated   {}: {} lines added", r.file, x.added_lines);
    }
    t
}
