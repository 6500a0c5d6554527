//! C form of the energy model's print settings (`MwPrintSettings` and the
//! structs it holds), and its conversions to and from
//! [`crate::energy::model::PrintSettings`]: the one place the two meet; and
//! the backend that slices (`MwBackend`, the mesh model, PrusaSlicer or
//! CuraEngine).

use super::args::{arg_enum, arg_optional_str};
use super::cenum::c_enum;
use super::slice::{infill_of, infill_to_c, MwInfillSettings};
use crate::energy::material::Material;
use crate::energy::model::{PrintSettings, Skirt};
use crate::energy::moves::{Cooling, Retraction, Speeds};
use crate::energy::real_slicer::{CuraEngine, PrusaSlicer, RealSlicer};
use crate::energy::start::HeatOrder;
use crate::error::Error;
use crate::slice::connect::Anchors;
use crate::slice::shells::ShellSettings;
use crate::slice::support::SupportSettings;
use std::ffi::c_char;
use std::path::PathBuf;

/// `MwPrintSettings.backend`: who slices the mesh for `mw_energy_estimate`.
#[repr(u32)]
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MwBackend {
    /// morphwatt's mesh model: PrusaSlicer's rules reproduced in-process
    /// (fast, no slicer needed; the default).
    MW_BACKEND_MODEL = 0,
    /// PrusaSlicer's command line slices the mesh with these settings, and
    /// the G-code estimate (`mw_gcode_estimate`'s) times and prices the
    /// G-code it wrote: the figures of the exact G-code a user would print.
    MW_BACKEND_PRUSASLICER = 1,
    /// CuraEngine's command line slices the mesh with these settings over a
    /// Cura definition (`slicer_config`; NULL: `fdmprinter.def.json` of
    /// Cura's definitions directory, `$MORPHWATT_CURA_DEFS` or
    /// `/usr/share/cura/resources/definitions`), and the G-code estimate
    /// times and prices the G-code it wrote.
    MW_BACKEND_CURAENGINE = 2,
}
c_enum!(MwBackend {
    MW_BACKEND_MODEL,
    MW_BACKEND_PRUSASLICER,
    MW_BACKEND_CURAENGINE
});

/// Print speed per feature (mm/s), PrusaSlicer's features.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MwSpeeds {
    /// Inner walls.
    pub perimeter_mm_s: f64,
    /// The outermost wall.
    pub external_perimeter_mm_s: f64,
    /// Closed walls shorter than 2 pi 6.5 mm.
    pub small_perimeter_mm_s: f64,
    /// Sparse infill.
    pub infill_mm_s: f64,
    /// Solid infill.
    pub solid_infill_mm_s: f64,
    /// Top surfaces.
    pub top_solid_infill_mm_s: f64,
    /// Support columns.
    pub support_mm_s: f64,
    /// Every print move of the first layer.
    pub first_layer_mm_s: f64,
    /// The skirt above the first layer.
    pub skirt_mm_s: f64,
}

/// What is filled solid.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MwShellSettings {
    /// Solid layers under a top surface.
    pub top_layers: usize,
    /// Solid layers over a bottom surface.
    pub bottom_layers: usize,
    /// Least top shell thickness (mm); 0: by count alone.
    pub top_min_thickness_mm: f64,
    /// Least bottom shell thickness (mm); 0: by count alone.
    pub bottom_min_thickness_mm: f64,
    /// Sparse regions smaller than this are solid (mm^2); 0: none.
    pub solid_below_area_mm2: f64,
    /// Direction of the solid lines on even layers (degrees; odd layers +90).
    pub solid_angle_deg: f64,
}

/// Settings of `mw_energy_estimate`. Lengths mm, speeds mm/s, temperatures
/// K, times s. Start from `mw_print_settings_default` and change fields.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct MwPrintSettings {
    /// Layer thickness d (mm).
    pub layer_height_mm: f64,
    /// Printing velocity V_F per feature (mm/s).
    pub speeds: MwSpeeds,
    /// Travel speed (mm/s).
    pub travel_speed_mm_s: f64,
    /// Nozzle temperature T_n at the first layer (K).
    pub nozzle_temp_k: f64,
    /// Nozzle set-point change per mm of height (K/mm).
    pub temp_gradient_k_mm: f64,
    /// Bed temperature (K); 0 or NaN: the material's.
    pub bed_temp_k: f64,
    /// Room temperature T_a (K).
    pub ambient_k: f64,
    /// Filament diameter (mm).
    pub filament_diameter_mm: f64,
    /// Layers estimated faster than this are slowed down (s); 0: off.
    pub min_layer_time_s: f64,
    /// The slowdown slows no print move below this (mm/s).
    pub min_print_speed_mm_s: f64,
    /// Electricity price per kWh (any currency).
    pub price_per_kwh: f64,
    /// Perimeters and infill; `line_width` is the bead's width.
    pub infill: MwInfillSettings,
    /// Solid top and bottom shells and small regions.
    pub shells: MwShellSettings,
    /// A free infill line end follows the wall this far (mm); 0: no anchors.
    pub infill_anchor_mm: f64,
    /// Infill line ends are joined along the wall up to this length (mm); 0:
    /// not joined.
    pub infill_anchor_max_mm: f64,
    /// Skirt loops; 0: none.
    pub skirt_loops: usize,
    /// Gap between the part and the skirt (mm).
    pub skirt_distance_mm: f64,
    /// Layers with a skirt.
    pub skirt_layers: usize,
    /// Filament pulled back before a travel (mm); 0: no retraction.
    pub retract_length_mm: f64,
    /// Retract and deretract speed (mm/s).
    pub retract_speed_mm_s: f64,
    /// Travels shorter than this do not retract (mm).
    pub retract_min_travel_mm: f64,
    /// Z-hop while retracted (mm); 0: none.
    pub retract_lift_mm: f64,
    /// 1: support columns under overhangs; 0: none.
    pub supports: u32,
    /// Overhang threshold for supports (degrees from vertical).
    pub support_angle_deg: f64,
    /// An `MwBackend` value: who slices (`MW_BACKEND_MODEL` by default).
    /// Unknown values are `MW_ERR_INVALID_ARGUMENT` naming the field.
    pub backend: u32,
    /// The slicer's executable, a path or a name looked up on the PATH:
    /// with `MW_BACKEND_PRUSASLICER` PrusaSlicer's (NULL: `prusa-slicer` on
    /// the PATH), with `MW_BACKEND_CURAENGINE` CuraEngine's (NULL:
    /// `CuraEngine` on the PATH). UTF-8, NUL-terminated, read during the
    /// call only (not kept). Must be NULL with `MW_BACKEND_MODEL`.
    pub slicer_executable: *const c_char,
    /// With `MW_BACKEND_PRUSASLICER`: a PrusaSlicer configuration file
    /// (.ini) loaded before these settings, which win for the keys they
    /// set (layer height, speeds, shells, temperatures, ...); its other keys
    /// (first layer, seams, ...) are printed as PrusaSlicer would. NULL:
    /// PrusaSlicer's defaults. With `MW_BACKEND_CURAENGINE`: a Cura printer
    /// definition (.def.json) these settings are passed over, the same way;
    /// NULL: Cura's `fdmprinter.def.json`. UTF-8, NUL-terminated, read
    /// during the call only. Must be NULL with `MW_BACKEND_MODEL`.
    pub slicer_config: *const c_char,
}

/// Who slices, decoded from an `MwPrintSettings`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Backend {
    /// The mesh model.
    Model,
    /// A slicer's command line, then the G-code estimate.
    Slicer(RealSlicer),
}

impl MwPrintSettings {
    /// The C form of `s`; the bed temperature written as `material`'s when
    /// `s` leaves it to the material.
    pub(crate) fn of(s: &PrintSettings, material: &Material) -> Self {
        let sp = &s.speeds;
        let sh = &s.shells;
        MwPrintSettings {
            layer_height_mm: s.layer_height_mm,
            speeds: MwSpeeds {
                perimeter_mm_s: sp.perimeter_mm_s,
                external_perimeter_mm_s: sp.external_perimeter_mm_s,
                small_perimeter_mm_s: sp.small_perimeter_mm_s,
                infill_mm_s: sp.infill_mm_s,
                solid_infill_mm_s: sp.solid_infill_mm_s,
                top_solid_infill_mm_s: sp.top_solid_infill_mm_s,
                support_mm_s: sp.support_mm_s,
                first_layer_mm_s: sp.first_layer_mm_s,
                skirt_mm_s: sp.skirt_mm_s,
            },
            travel_speed_mm_s: s.travel_speed_mm_s,
            nozzle_temp_k: s.nozzle_temp_k,
            temp_gradient_k_mm: s.temp_gradient_k_mm,
            bed_temp_k: s.bed_temp_k.unwrap_or(material.bed_temp_k),
            ambient_k: s.ambient_k,
            filament_diameter_mm: s.filament_diameter_mm,
            min_layer_time_s: s.cooling.slowdown_below_s,
            min_print_speed_mm_s: s.cooling.min_speed_mm_s,
            price_per_kwh: s.price_per_kwh,
            infill: infill_to_c(&s.infill),
            shells: MwShellSettings {
                top_layers: sh.top_layers,
                bottom_layers: sh.bottom_layers,
                top_min_thickness_mm: sh.top_min_thickness_mm,
                bottom_min_thickness_mm: sh.bottom_min_thickness_mm,
                solid_below_area_mm2: sh.solid_below_area_mm2,
                solid_angle_deg: sh.solid_angle_deg,
            },
            infill_anchor_mm: s.anchors.length_mm,
            infill_anchor_max_mm: s.anchors.max_mm,
            skirt_loops: s.skirt.loops,
            skirt_distance_mm: s.skirt.distance_mm,
            skirt_layers: s.skirt.layers,
            retract_length_mm: s.retraction.length_mm,
            retract_speed_mm_s: s.retraction.speed_mm_s,
            retract_min_travel_mm: s.retraction.min_travel_mm,
            retract_lift_mm: s.retraction.lift_mm,
            supports: u32::from(s.supports.is_some()),
            support_angle_deg: s
                .supports
                .map_or(SupportSettings::default().threshold_deg, |x| {
                    x.threshold_deg
                }),
            backend: MwBackend::MW_BACKEND_MODEL as u32,
            slicer_executable: std::ptr::null(),
            slicer_config: std::ptr::null(),
        }
    }

    /// The backend: the code checked, the strings checked for UTF-8 (an
    /// empty one is an error; NULL is the default), and the slicer's strings
    /// refused with the model, which would ignore them.
    ///
    /// # Safety
    /// `slicer_executable` and `slicer_config` NULL or NUL-terminated strings.
    pub(crate) unsafe fn backend(&self) -> Result<Backend, Error> {
        let backend: MwBackend = arg_enum(self.backend, "settings.backend")?;
        // SAFETY: contract above.
        let exe =
            unsafe { arg_optional_str(self.slicer_executable, "settings.slicer_executable") }?;
        // SAFETY: contract above.
        let config = unsafe { arg_optional_str(self.slicer_config, "settings.slicer_config") }?;
        match backend {
            MwBackend::MW_BACKEND_MODEL => {
                for (given, field) in [
                    (exe.is_some(), "settings.slicer_executable"),
                    (config.is_some(), "settings.slicer_config"),
                ] {
                    if given {
                        return Err(Error::InvalidArgument(format!(
                            "{field} is set but settings.backend is MW_BACKEND_MODEL, which \
                             does not run a slicer: set it to NULL, or the backend to \
                             MW_BACKEND_PRUSASLICER or MW_BACKEND_CURAENGINE"
                        )));
                    }
                }
                Ok(Backend::Model)
            }
            MwBackend::MW_BACKEND_PRUSASLICER => {
                let mut slicer = PrusaSlicer {
                    config: config.map(PathBuf::from),
                    ..PrusaSlicer::default()
                };
                if let Some(e) = exe {
                    slicer.executable = PathBuf::from(e);
                }
                Ok(Backend::Slicer(RealSlicer::Prusa(slicer)))
            }
            MwBackend::MW_BACKEND_CURAENGINE => {
                let mut slicer = CuraEngine {
                    definition: config.map(PathBuf::from),
                    ..CuraEngine::default()
                };
                if let Some(e) = exe {
                    slicer.executable = PathBuf::from(e);
                }
                Ok(Backend::Slicer(RealSlicer::Cura(slicer)))
            }
        }
    }

    /// The library's settings (checked later by the estimate); an unknown
    /// infill pattern or a `supports` other than 0 or 1 is an error here.
    pub(crate) fn settings(&self) -> Result<PrintSettings, Error> {
        let c = self;
        let sp = &c.speeds;
        let sh = &c.shells;
        Ok(PrintSettings {
            layer_height_mm: c.layer_height_mm,
            speeds: Speeds {
                perimeter_mm_s: sp.perimeter_mm_s,
                external_perimeter_mm_s: sp.external_perimeter_mm_s,
                small_perimeter_mm_s: sp.small_perimeter_mm_s,
                infill_mm_s: sp.infill_mm_s,
                solid_infill_mm_s: sp.solid_infill_mm_s,
                top_solid_infill_mm_s: sp.top_solid_infill_mm_s,
                support_mm_s: sp.support_mm_s,
                first_layer_mm_s: sp.first_layer_mm_s,
                skirt_mm_s: sp.skirt_mm_s,
            },
            travel_speed_mm_s: c.travel_speed_mm_s,
            nozzle_temp_k: c.nozzle_temp_k,
            temp_gradient_k_mm: c.temp_gradient_k_mm,
            bed_temp_k: if c.bed_temp_k.is_nan() || c.bed_temp_k == 0.0 {
                None
            } else {
                Some(c.bed_temp_k)
            },
            ambient_k: c.ambient_k,
            filament_diameter_mm: c.filament_diameter_mm,
            infill: infill_of(&c.infill)?,
            shells: ShellSettings {
                top_layers: sh.top_layers,
                bottom_layers: sh.bottom_layers,
                top_min_thickness_mm: sh.top_min_thickness_mm,
                bottom_min_thickness_mm: sh.bottom_min_thickness_mm,
                solid_below_area_mm2: sh.solid_below_area_mm2,
                solid_angle_deg: sh.solid_angle_deg,
            },
            anchors: Anchors {
                length_mm: c.infill_anchor_mm,
                max_mm: c.infill_anchor_max_mm,
            },
            skirt: Skirt {
                loops: c.skirt_loops,
                distance_mm: c.skirt_distance_mm,
                layers: c.skirt_layers,
            },
            retraction: Retraction {
                length_mm: c.retract_length_mm,
                speed_mm_s: c.retract_speed_mm_s,
                min_travel_mm: c.retract_min_travel_mm,
                lift_mm: c.retract_lift_mm,
            },
            cooling: Cooling {
                slowdown_below_s: c.min_layer_time_s,
                min_speed_mm_s: c.min_print_speed_mm_s,
            },
            supports: match c.supports {
                0 => None,
                1 => Some(SupportSettings {
                    threshold_deg: c.support_angle_deg,
                    bed_z: None,
                }),
                other => {
                    return Err(Error::InvalidArgument(format!(
                        "supports must be 0 or 1, got {other}"
                    )))
                }
            },
            price_per_kwh: c.price_per_kwh,
            // Not in the C struct (ABI 5): PrusaSlicer's and CuraEngine's
            // own order, as the mesh model's default.
            heat_order: HeatOrder::BedFirst,
        })
    }
}
