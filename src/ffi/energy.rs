//! C ABI of the energy model: the breakdown struct every energy call fills,
//! material and printer lookup, and the estimate for a mesh + settings.

use super::args::{arg_optional_str, arg_out, arg_ref, arg_str, nth};
use super::boundary::call;
use super::cenum::c_enum;
use super::handle::{release, Handle};
use super::mesh::MwMesh;
use super::print::{Backend, MwPrintSettings};
use super::MwStatus;
use crate::energy::gcode::GcodeEstimate;
use crate::energy::material::{self, Material};
use crate::energy::model::{self, Estimate, PrintSettings};
use crate::energy::orient;
use crate::energy::printer::{self, Printer};
use crate::energy::real_slicer::{self, RealSlicer};
use crate::energy::{Breakdown, J_PER_KWH};
use crate::error::Error;
use crate::mesh::units::{self, SizeWarning};
use crate::mesh::{Aabb, Mesh};
use std::ffi::{c_char, CString};

/// Where a print's energy goes, J at the wall. `total` is the sum of the
/// other lines; `heaters` is `heat_up + bed + hot_end`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwBreakdown {
    /// Heating and melting the extruded filament (Eq 27 at the nozzle temperature).
    pub melting: f64,
    /// Heaters at full power below their set-points.
    pub heat_up: f64,
    /// The bed holding its set-point.
    pub bed: f64,
    /// The hot end holding its set-point.
    pub hot_end: f64,
    /// `heat_up + bed + hot_end`.
    pub heaters: f64,
    /// Stepper motors (holding and moving).
    pub motion: f64,
    /// Electronics and fans.
    pub idle: f64,
    /// Everything.
    pub total: f64,
}

impl From<&Breakdown> for MwBreakdown {
    fn from(b: &Breakdown) -> Self {
        MwBreakdown {
            melting: b.melting_j,
            heat_up: b.heat_up_j,
            bed: b.bed_j,
            hot_end: b.hot_end_j,
            heaters: b.heaters_j(),
            motion: b.motion_j,
            idle: b.idle_j,
            total: b.total_j(),
        }
    }
}

/// A filament material (Eq 27's constants and print defaults). Kelvin,
/// kg/m^3, J/(kg K), J/kg.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwMaterial {
    /// Density rho (kg/m^3).
    pub density_kg_m3: f64,
    /// Specific heat c (J/(kg K)).
    pub specific_heat_j_kg_k: f64,
    /// Melting point T_m (K); for amorphous polymers the flow temperature.
    pub melt_temp_k: f64,
    /// Latent heat X actually absorbed (J/kg); 0 for amorphous polymers.
    pub latent_heat_j_kg: f64,
    /// Glass transition (K).
    pub glass_transition_k: f64,
    /// Typical nozzle temperature (K).
    pub nozzle_temp_k: f64,
    /// Typical bed temperature (K).
    pub bed_temp_k: f64,
}

/// One heater of an `MwPrinter`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwHeater {
    /// Full power (W, DC).
    pub max_power_w: f64,
    /// Heat capacity of what it heats (J/K).
    pub heat_capacity_j_k: f64,
    /// Linearised loss to ambient (W/K).
    pub loss_w_k: f64,
}

/// `MwPrinter.kinematics`: how the printer moves.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwKinematics {
    /// Cartesian with the bed on Y.
    MW_KINEMATICS_BED_SLINGER = 0,
    /// CoreXY with the bed on Z.
    MW_KINEMATICS_COREXY = 1,
}
c_enum!(MwKinematics {
    MW_KINEMATICS_BED_SLINGER,
    MW_KINEMATICS_COREXY
});

/// A printer profile's power model and motion limits. Axes X, Y, Z, E.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwPrinter {
    /// An `MwKinematics` value.
    pub kinematics: u32,
    /// 1 when the build chamber is enclosed.
    pub enclosed: u32,
    /// Heated-bed size X, Y (mm).
    pub bed_size_mm: [f64; 2],
    /// Build height (mm): the build volume is `bed_size_mm` x this.
    pub build_height_mm: f64,
    /// The heated bed.
    pub bed: MwHeater,
    /// The hot end.
    pub hot_end: MwHeater,
    /// Electronics and always-on fans (W, DC).
    pub electronics_w: f64,
    /// Stepper motors holding (W, DC).
    pub motors_hold_w: f64,
    /// Extra motor power while moving (W, DC).
    pub motion_w: f64,
    /// Part-cooling fan at full duty (W, DC).
    pub part_fan_w: f64,
    /// Power-supply efficiency (DC / wall).
    pub psu_efficiency: f64,
    /// Highest feed rate per axis (mm/s).
    pub max_feedrate_mm_s: [f64; 4],
    /// Highest acceleration per axis (mm/s^2).
    pub max_accel_mm_s2: [f64; 4],
    /// Printing, retract and travel accelerations (mm/s^2).
    pub accel_print_mm_s2: f64,
    /// Retract acceleration (mm/s^2).
    pub accel_retract_mm_s2: f64,
    /// Travel acceleration (mm/s^2).
    pub accel_travel_mm_s2: f64,
    /// Classic jerk per axis (mm/s).
    pub jerk_mm_s: [f64; 4],
}

/// A print estimate (opaque). Made by `mw_energy_estimate`, freed by
/// `mw_energy_free`. Immutable: may be read from several threads at once.
pub struct MwEnergyEstimate {
    /// What `mw_energy_summary` gives.
    summary: MwEnergySummary,
    /// What `mw_energy_layer` gives, bottom to top.
    layers: Vec<MwEnergyLayer>,
    /// The size warnings, one per line, for `mw_energy_warnings`.
    warnings: CString,
}

/// `MwEnergySummary.warnings` bit: the part's largest extent is under 5 mm,
/// most often a file in metres or inches read as mm (`mw_energy_warnings`
/// says by which factor to scale it).
pub const MW_WARNING_TOO_SMALL: u32 = 1;
/// `MwEnergySummary.warnings` bit: the part as it is oriented does not fit
/// the printer's build volume (`bed_size_mm` x `build_height_mm`), turned it
/// does (a part that fits in no orientation is refused: the estimate fails
/// with `MW_ERR_INVALID_ARGUMENT` naming both sizes). The name is older
/// than the build height (ABI 3).
pub const MW_WARNING_LARGER_THAN_BED: u32 = 2;

/// Totals of an `MwEnergyEstimate`. With a slicer (`MW_BACKEND_PRUSASLICER`,
/// `MW_BACKEND_CURAENGINE`) they are the G-code estimate's
/// (`mw_gcode_summary` of the G-code the slicer wrote): the fields the
/// G-code does not give are NaN or 0, as said below ("A slicer:").
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwEnergySummary {
    /// Whole job, heat-up included (s): `heat_up_s + print_time_s`.
    pub time_s: f64,
    /// Heat-up before the first layer (s). A slicer: the time waiting
    /// for heaters (`M109`, `M190`; `MwGcodeSummary.heat_wait_s`).
    pub heat_up_s: f64,
    /// Printing: the sum of the layer times (s). A slicer: the G-code's
    /// time without heater waits (`MwGcodeSummary.time_s`, `morphwatt
    /// energy --slicer prusa|cura`'s `time_s`).
    pub print_time_s: f64,
    /// Eq 28 from volume (s). A slicer: NaN.
    pub eq28_time_s: f64,
    /// Extrusion length L_T (mm). A slicer: NaN.
    pub extrusion_mm: f64,
    /// Filament fed (mm).
    pub filament_mm: f64,
    /// Deposited volume (mm^3).
    pub volume_mm3: f64,
    /// Filament mass (g).
    pub mass_g: f64,
    /// Eq 27 at the melting point for the deposited mass (J).
    pub eq27_melting_j: f64,
    /// Total energy (kWh).
    pub energy_kwh: f64,
    /// Cost at the settings' price.
    pub cost: f64,
    /// Mean wall power (W).
    pub mean_power_w: f64,
    /// Layers.
    pub layers: usize,
    /// Support columns. A slicer: 0 (its supports are no columns).
    pub support_columns: usize,
    /// Energy by line (J, wall).
    pub energy: MwBreakdown,
    /// Bounding-box extent of the mesh as estimated (x, y, z), mm.
    pub size_mm: [f64; 3],
    /// `MW_WARNING_*` bits: what is implausible about the part's size. The
    /// estimate stands; show `mw_energy_warnings` to the user.
    pub warnings: u32,
}

/// One layer of an `MwEnergyEstimate`. With a slicer backend, a layer of
/// the G-code (`mw_gcode_layer`), in file order.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct MwEnergyLayer {
    /// Cutting-plane height (mm). A slicer: the layer's Z.
    pub z: f64,
    /// Thickness (mm). A slicer: Z above the previous layer's.
    pub thickness: f64,
    /// Nozzle set-point (K). A slicer: the hot end's set-point where the
    /// layer starts (the room temperature when it is off).
    pub nozzle_temp_k: f64,
    /// Extrusion length (mm). A slicer: NaN.
    pub extrusion_mm: f64,
    /// Travel length (mm). A slicer: NaN.
    pub travel_mm: f64,
    /// Deposited volume (mm^3). A slicer: the filament's volume.
    pub volume_mm3: f64,
    /// Filament fed (mm).
    pub filament_mm: f64,
    /// Layer time (s). A slicer: from this layer's start to the next's.
    pub time_s: f64,
    /// Turning points. A slicer: 0.
    pub turning_points: usize,
    /// Energy of the layer by line (J, wall).
    pub energy: MwBreakdown,
}

/// A material by name or JSON file; NULL is TPU.
///
/// # Safety
/// `name` NULL or a NUL-terminated string.
unsafe fn material_of(name: *const c_char, what: &'static str) -> Result<Material, Error> {
    // SAFETY: contract above.
    match unsafe { arg_optional_str(name, what) }? {
        Some(n) => material::resolve(n),
        None => material::lookup("tpu"),
    }
}

/// A printer by name or JSON file; NULL is the mk3s.
///
/// # Safety
/// `name` NULL or a NUL-terminated string.
unsafe fn printer_of(name: *const c_char) -> Result<Printer, Error> {
    // SAFETY: contract above.
    match unsafe { arg_optional_str(name, "printer") }? {
        Some(n) => printer::resolve(n),
        None => printer::lookup("mk3s"),
    }
}

/// A material by name (`"tpu"`, `"pla"`, `"petg"`, `"abs"`, case-insensitive)
/// or the path of a JSON file holding one.
///
/// Errors: `MW_ERR_NULL_POINTER`; `MW_ERR_INVALID_ARGUMENT` (unknown name:
/// the message lists the built-in ones; a bad value in a file); for a file
/// `MW_ERR_IO` (missing, not a regular file, over 64 MiB) and `MW_ERR_PARSE`
/// (malformed JSON or invalid UTF-8; the message names the line).
///
/// # Safety
/// `name` a NUL-terminated string; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_material_lookup(name: *const c_char, out: *mut MwMaterial) -> MwStatus {
    call("mw_material_lookup", || {
        // SAFETY: contract above.
        let m = material::resolve(unsafe { arg_str(name, "name") }?)?;
        unsafe { arg_out(out, "out") }?.put(MwMaterial {
            density_kg_m3: m.density_kg_m3,
            specific_heat_j_kg_k: m.specific_heat_j_kg_k,
            melt_temp_k: m.melt_temp_k,
            latent_heat_j_kg: m.latent_heat_j_kg,
            glass_transition_k: m.glass_transition_k,
            nozzle_temp_k: m.nozzle_temp_k,
            bed_temp_k: m.bed_temp_k,
        });
        Ok(())
    })
}

/// Eq 27: the energy (J) to heat `volume_mm3` of `material` from `ambient_k`
/// to `melt_k` and melt it, `rho V [c (T_m - T_a) + X]`, into `*out_j`.
///
/// Errors: `MW_ERR_NULL_POINTER`; `MW_ERR_INVALID_ARGUMENT` (a non-finite or
/// negative volume, non-positive temperatures, an unknown material, an energy
/// that overflows).
///
/// # Safety
/// `material` NULL (TPU) or a NUL-terminated string; `out_j` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_melting_energy(
    material: *const c_char,
    volume_mm3: f64,
    melt_k: f64,
    ambient_k: f64,
    out_j: *mut f64,
) -> MwStatus {
    call("mw_melting_energy", || {
        // SAFETY: contract above.
        let m = unsafe { material_of(material, "material") }?;
        let e = material::melting_energy(&m, volume_mm3, melt_k, ambient_k)?;
        // SAFETY: contract above.
        unsafe { arg_out(out_j, "out_j") }?.put(e);
        Ok(())
    })
}

/// A printer profile by name (`"mk3s"`, `"cr10"`, `"corexy"`) or the path of
/// a JSON file holding one.
///
/// Errors: as `mw_material_lookup`; `MW_ERR_INVALID_ARGUMENT` also for a
/// profile value out of range (a `bed_size_mm` that is not positive, ...).
///
/// # Safety
/// `name` a NUL-terminated string; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_printer_lookup(name: *const c_char, out: *mut MwPrinter) -> MwStatus {
    call("mw_printer_lookup", || {
        // SAFETY: contract above.
        let p = printer::resolve(unsafe { arg_str(name, "name") }?)?;
        let h = |h: &printer::Heater| MwHeater {
            max_power_w: h.max_power_w,
            heat_capacity_j_k: h.heat_capacity_j_k,
            loss_w_k: h.loss_w_k,
        };
        let l = &p.limits;
        unsafe { arg_out(out, "out") }?.put(MwPrinter {
            kinematics: match p.kinematics {
                printer::Kinematics::BedSlinger => MwKinematics::MW_KINEMATICS_BED_SLINGER,
                printer::Kinematics::CoreXy => MwKinematics::MW_KINEMATICS_COREXY,
            } as u32,
            enclosed: u32::from(p.enclosed),
            bed_size_mm: p.bed_size_mm,
            build_height_mm: p.build_height_mm,
            bed: h(&p.bed),
            hot_end: h(&p.hot_end),
            electronics_w: p.electronics_w,
            motors_hold_w: p.motors_hold_w,
            motion_w: p.motion_w,
            part_fan_w: p.part_fan_w,
            psu_efficiency: p.psu_efficiency,
            max_feedrate_mm_s: l.max_feedrate_mm_s,
            max_accel_mm_s2: l.max_accel_mm_s2,
            accel_print_mm_s2: l.accel_print_mm_s2,
            accel_retract_mm_s2: l.accel_retract_mm_s2,
            accel_travel_mm_s2: l.accel_travel_mm_s2,
            jerk_mm_s: l.jerk_mm_s,
        });
        Ok(())
    })
}

/// The default settings for `material` (NULL: TPU): 0.2 mm layers,
/// PrusaSlicer 2.5's feature speeds (perimeters 60, external 30, small 15,
/// infill 80, solid 20, top 15, support 60, first layer 30 mm/s), 130 mm/s
/// travel, 3 top and 3 bottom solid layers, regions under 70 mm^2 solid,
/// one skirt loop 6 mm out, 2 mm retraction at 40 mm/s on travels of 2 mm
/// or more, layers under 5 s slowed to it but not below 10 mm/s, the
/// material's temperatures, 22 C room, 1.75 mm filament, triangles at 20 %
/// with 2 perimeters, no supports, 0.30 per kWh; the mesh model as the
/// backend (`MW_BACKEND_MODEL`), `slicer_executable` and `slicer_config`
/// NULL.
///
/// Errors: `MW_ERR_NULL_POINTER` (`out`); `MW_ERR_INVALID_ARGUMENT` (unknown
/// material).
///
/// # Safety
/// `material` NULL or a NUL-terminated string; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_print_settings_default(
    material: *const c_char,
    out: *mut MwPrintSettings,
) -> MwStatus {
    call("mw_print_settings_default", || {
        // SAFETY: contract above.
        let m = unsafe { material_of(material, "material") }?;
        // SAFETY: contract above.
        unsafe { arg_out(out, "out") }?
            .put(MwPrintSettings::of(&PrintSettings::for_material(&m), &m));
        Ok(())
    })
}

/// Estimate printing `mesh` (mm) in `material` (NULL: TPU) on `printer`
/// (NULL: mk3s) with `settings` (NULL: `mw_print_settings_default` for the
/// material): time, filament, and energy by line, per layer and in total.
///
/// `settings->backend` says who slices. `MW_BACKEND_MODEL` (the default):
/// the mesh model, in-process. `MW_BACKEND_PRUSASLICER`: PrusaSlicer's
/// command line (`settings->slicer_executable`, NULL: `prusa-slicer` on the
/// PATH) slices the mesh with these settings over `settings->slicer_config`,
/// centred on the printer's bed, and the G-code estimate of the G-code it
/// wrote fills the same summary and layers (`mw_energy_summary` says which
/// fields the G-code does not give: NaN or 0). The G-code goes to a scratch
/// directory and is removed; `morphwatt energy --slicer prusa --keep-gcode`
/// keeps it. This call then takes seconds, not milliseconds.
/// `MW_BACKEND_CURAENGINE`: the same with CuraEngine's command line
/// (`slicer_executable`, NULL: `CuraEngine` on the PATH) over the Cura
/// definition `slicer_config` (NULL: `fdmprinter.def.json` of Cura's
/// definitions directory, `$MORPHWATT_CURA_DEFS` or
/// `/usr/share/cura/resources/definitions`); `morphwatt energy --slicer cura`
/// gives the same figures.
///
/// Errors: `MW_ERR_NULL_POINTER`; `MW_ERR_INVALID_ARGUMENT` (a setting out
/// of range, named with its unit; an unknown material or printer; a
/// set-point a heater cannot hold; `supports` not 0 or 1; `backend` not an
/// `MwBackend`; a slicer string that is empty or not UTF-8, or set with
/// `MW_BACKEND_MODEL`); `MW_ERR_INVALID_MESH` (an open mesh, or no layers;
/// the model backend). With `MW_BACKEND_PRUSASLICER`: `MW_ERR_IO` naming the
/// executable when it cannot be run (a missing one: "not found: install
/// PrusaSlicer (Debian: `apt-get install prusa-slicer`)"), fails (its exit
/// status and the end of its output) or writes no G-code; `MW_ERR_IO` or
/// `MW_ERR_PARSE` for an unreadable or malformed `slicer_config` (the line).
/// With `MW_BACKEND_CURAENGINE`: the same `MW_ERR_IO` for the executable (a
/// missing one: "not found: install CuraEngine (Debian: `apt-get install
/// cura-engine`)"), also when it prints an `[ERROR]` line; `MW_ERR_IO`
/// naming a missing `slicer_config`, or the missing `fdmprinter.def.json`
/// when Cura's definitions are not found (with how to get them: Debian's
/// `cura` package).
///
/// # Safety
/// `mesh` a live handle; the names NULL or NUL-terminated strings;
/// `settings` NULL or readable, its `slicer_executable` and `slicer_config`
/// NULL or NUL-terminated strings; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_energy_estimate(
    mesh: *const MwMesh,
    material: *const c_char,
    printer: *const c_char,
    settings: *const MwPrintSettings,
    out: *mut *mut MwEnergyEstimate,
) -> MwStatus {
    call("mw_energy_estimate", || {
        // SAFETY: checked by the helpers; contract above.
        let m = unsafe { arg_ref(mesh, "mesh") }?;
        let mat = unsafe { material_of(material, "material") }?;
        let prn = unsafe { printer_of(printer) }?;
        let (s, backend) = if settings.is_null() {
            (PrintSettings::for_material(&mat), Backend::Model)
        } else {
            let c = unsafe { arg_ref(settings, "settings") }?;
            // SAFETY: the strings' contract above.
            (c.settings()?, unsafe { c.backend() }?)
        };
        let out = unsafe { arg_out(out, "out") }?;
        let estimate = match backend {
            Backend::Model => model_estimate(model::estimate(&m.mesh, &mat, &prn, &s)?)?,
            Backend::Slicer(slicer) => slicer_estimate(&m.mesh, &mat, &prn, &s, &slicer)?,
        };
        estimate.give(out);
        Ok(())
    })
}

/// The warnings' text for `mw_energy_warnings`, one per line.
fn warnings_text(warnings: &[SizeWarning]) -> Result<CString, Error> {
    let text: Vec<String> = warnings.iter().map(|w| w.to_string()).collect();
    // A warning's text holds no NUL (it is made of numbers and words).
    CString::new(text.join("\n")).map_err(|_| Error::Internal("a warning holds a NUL byte".into()))
}

/// The handle of the mesh model's estimate.
fn model_estimate(e: Estimate) -> Result<MwEnergyEstimate, Error> {
    let summary = MwEnergySummary {
        time_s: e.time_s,
        heat_up_s: e.heat_up_s,
        print_time_s: e.print_time_s,
        eq28_time_s: e.eq28_time_s,
        extrusion_mm: e.extrusion_mm,
        filament_mm: e.filament_mm,
        volume_mm3: e.volume_mm3,
        mass_g: e.mass_g,
        eq27_melting_j: e.eq27_melting_j,
        energy_kwh: e.energy_kwh,
        cost: e.cost,
        mean_power_w: e.mean_power_w,
        layers: e.layers.len(),
        support_columns: e.support_columns,
        energy: MwBreakdown::from(&e.energy),
        size_mm: e.size_mm,
        warnings: e.warnings.iter().fold(0, |b, w| b | w.bit()),
    };
    let layers = e
        .layers
        .iter()
        .map(|l| MwEnergyLayer {
            z: l.z,
            thickness: l.thickness,
            nozzle_temp_k: l.nozzle_temp_k,
            extrusion_mm: l.extrusion_mm,
            travel_mm: l.travel_mm,
            volume_mm3: l.volume_mm3,
            filament_mm: l.filament_mm,
            time_s: l.time_s,
            turning_points: l.turning_points,
            energy: MwBreakdown::from(&l.energy),
        })
        .collect();
    Ok(MwEnergyEstimate {
        summary,
        layers,
        warnings: warnings_text(&e.warnings)?,
    })
}

/// A real slicer slices `mesh`, the G-code estimate prices it: the handle
/// of the real slice (see `MwEnergySummary` for the fields it leaves NaN or
/// 0). An error naming the executable says which field names it.
fn slicer_estimate(
    mesh: &Mesh,
    material: &Material,
    printer: &Printer,
    s: &PrintSettings,
    slicer: &RealSlicer,
) -> Result<MwEnergyEstimate, Error> {
    // The build volume (as the model's estimate checks it): refused when the
    // part fits in no orientation, a warning when it fits only turned.
    let outside = orient::check(mesh, printer)?;
    let exe = slicer.executable();
    let g =
        real_slicer::estimate(mesh, material, printer, s, slicer, None).map_err(|e| match e {
            Error::Io { path, source } if path == exe => Error::Io {
                path,
                source: std::io::Error::new(
                    source.kind(),
                    format!("{source} (MwPrintSettings.slicer_executable names it)"),
                ),
            },
            other => other,
        })?;
    let size_mm = Aabb::of(mesh.positions()).map_or([0.0; 3], |b| b.extent());
    let warnings: Vec<SizeWarning> = units::check_size(size_mm)
        .into_iter()
        .chain(outside)
        .collect();
    Ok(MwEnergyEstimate {
        summary: gcode_summary(&g, material, s, size_mm, &warnings),
        layers: gcode_layers(&g),
        warnings: warnings_text(&warnings)?,
    })
}

/// The summary of a real slice's G-code estimate `g`: its time with the
/// heater waits as the heat-up, its filament, mass and energy; Eq 27 for
/// its mass; the price and mean power from its energy.
fn gcode_summary(
    g: &GcodeEstimate,
    material: &Material,
    s: &PrintSettings,
    size_mm: [f64; 3],
    warnings: &[SizeWarning],
) -> MwEnergySummary {
    let total = g.energy.total_j();
    let time_s = g.time_s + g.heat_wait_s;
    // Eq 27 with the density the estimate used (the file's, when it gave one).
    let filament = Material {
        density_kg_m3: g.density_kg_m3,
        ..material.clone()
    };
    MwEnergySummary {
        time_s,
        heat_up_s: g.heat_wait_s,
        print_time_s: g.time_s,
        eq28_time_s: f64::NAN,
        extrusion_mm: f64::NAN,
        filament_mm: g.filament_mm,
        volume_mm3: g.volume_mm3,
        mass_g: g.mass_g,
        eq27_melting_j: material::melting_energy_j(
            &filament,
            g.volume_mm3,
            material.melt_temp_k,
            s.ambient_k,
        ),
        energy_kwh: total / J_PER_KWH,
        cost: total / J_PER_KWH * s.price_per_kwh,
        mean_power_w: if time_s > 0.0 { total / time_s } else { 0.0 },
        layers: g.layers.len(),
        support_columns: 0,
        energy: MwBreakdown::from(&g.energy),
        size_mm,
        warnings: warnings.iter().fold(0, |b, w| b | w.bit()),
    }
}

/// The layers of a real slice's G-code estimate: height, time, filament
/// (and its volume) and energy; the thickness from the previous layer's
/// height; what the G-code does not say NaN or 0.
fn gcode_layers(g: &GcodeEstimate) -> Vec<MwEnergyLayer> {
    let area_mm2 = std::f64::consts::PI / 4.0 * g.filament_diameter_mm * g.filament_diameter_mm;
    let mut below = 0.0;
    g.layers
        .iter()
        .map(|l| {
            let thickness = l.z - below;
            if l.z.is_finite() {
                below = l.z;
            }
            MwEnergyLayer {
                z: l.z,
                thickness,
                nozzle_temp_k: l.nozzle_temp_k,
                extrusion_mm: f64::NAN,
                travel_mm: f64::NAN,
                volume_mm3: l.filament_mm * area_mm2,
                filament_mm: l.filament_mm,
                time_s: l.time_s,
                turning_points: 0,
                energy: MwBreakdown::from(&l.energy),
            }
        })
        .collect()
}

/// Totals of `estimate`.
///
/// # Safety
/// `estimate` a live handle; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_energy_summary(
    estimate: *const MwEnergyEstimate,
    out: *mut MwEnergySummary,
) -> MwStatus {
    call("mw_energy_summary", || {
        // SAFETY: checked by the helpers; contract above.
        let e = unsafe { arg_ref(estimate, "estimate") }?;
        unsafe { arg_out(out, "out") }?.put(e.summary);
        Ok(())
    })
}

/// The size warnings of `estimate` as text, one per line, empty when
/// `MwEnergySummary.warnings` is 0: for example "the model is 0.09 x 0.146 x
/// 0.06 units, read as mm; at 0.146 mm across it is too small to print: if it
/// is in metres, scale it by 1000". `*out` points into the estimate: valid,
/// NUL-terminated and unchanged until `mw_energy_free(estimate)`.
///
/// # Safety
/// `estimate` a live handle; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_energy_warnings(
    estimate: *const MwEnergyEstimate,
    out: *mut *const c_char,
) -> MwStatus {
    call("mw_energy_warnings", || {
        // SAFETY: checked by the helpers; contract above.
        let e = unsafe { arg_ref(estimate, "estimate") }?;
        unsafe { arg_out(out, "out") }?.put(e.warnings.as_ptr());
        Ok(())
    })
}

/// Layer `layer` of `estimate`.
///
/// Errors: `MW_ERR_INVALID_ARGUMENT` for a layer past the last.
///
/// # Safety
/// `estimate` a live handle; `out` writable.
#[no_mangle]
#[must_use]
pub unsafe extern "C" fn mw_energy_layer(
    estimate: *const MwEnergyEstimate,
    layer: usize,
    out: *mut MwEnergyLayer,
) -> MwStatus {
    call("mw_energy_layer", || {
        // SAFETY: checked by the helpers; contract above.
        let e = unsafe { arg_ref(estimate, "estimate") }?;
        let l = nth(&e.layers, layer, "layer")?;
        unsafe { arg_out(out, "out") }?.put(*l);
        Ok(())
    })
}

/// Release an estimate. NULL is ignored.
///
/// # Safety
/// `estimate` NULL or a handle from `mw_energy_estimate` not yet freed.
#[no_mangle]
pub unsafe extern "C" fn mw_energy_free(estimate: *mut MwEnergyEstimate) {
    // SAFETY: contract above.
    unsafe { release("mw_energy_free", estimate) }
}
