//! The physics model of a print from a mesh and print settings: melting energy
//! (Eq 27), print time (Eq 28, from volume and from real toolpaths), and the
//! energy per layer and in total with its breakdown (melting, heat-up, bed,
//! hot end, motion, idle), in kWh and as a cost.
//!
//! The mesh is sliced at the layer height ([`crate::slice`]); each layer's
//! perimeters and infill come from [`crate::slice::infill::toolpaths`], and
//! support columns under overhangs ([`crate::slice::support`]) add a pillar of
//! w x w per column and layer. Per layer k:
//!
//! * which parts of the layer are solid (top and bottom shells, small
//!   regions: [`crate::slice::shells`]), filled at density 1, the rest with
//!   the sparse pattern, the lines joined along the walls as slicers join
//!   them ([`crate::slice::connect`]);
//! * extruded volume `V_k = L_k A` (L_k the extrusion length, A the bead's
//!   cross-section at line width w and thickness d, Slicer's flow model:
//!   [`super::bead`]; the "S_A" of Eq 28), the lines laid at the bead's
//!   spacing;
//! * time `t_k`: the layer's moves as a slicer writes them (each feature at
//!   its speed, travel with retraction, the layer change, the skirt, the
//!   cooling slowdown), timed by the G-code estimator's planner under the
//!   printer's firmware limits ([`super::moves`]); support pillars add `w`
//!   of extrusion per column at the support speed, from and to the jerk
//!   speed. Without acceleration limits this is Eq 28 from the real
//!   toolpath, `sum L_f / V_f + T_k / V_travel` over the features f;
//! * the hot end set to `T_n + grad_T (z_k - z_min)` (the temperature
//!   gradient of Eq 38's parameters, K/mm), and `V_k` melted at it (Eq 27
//!   with T_m = the set nozzle temperature: the filament leaves the nozzle
//!   at it).
//!
//! The printer ([`crate::energy::printer::Machine`]) first heats the bed and
//! hot end from ambient together and waits for both, then runs each layer for
//! `t_k` with the motors moving; its energy is read off per layer.
//!
//! Eq 28's volume form `t_T = r V_T / (S_A V_F)` is reported beside it, with
//! `r` the fraction of the section deposited (the extruded lines' footprint,
//! length times spacing, over the section area), `S_A = A` and `V_F` the
//! print speed averaged over the extrusion length (`L_T / sum L_f / V_f`).

use super::bead::Bead;
use super::gcode::planner::trapezoid_time;
use super::material::Material;
use super::moves::{self, Cooling, LayerMoves, MoveSettings, Retraction, Speeds};
use super::orient;
use super::printer::{Machine, Printer};
use super::start::HeatOrder;
use super::{Breakdown, J_PER_KWH};
use crate::error::{Error, Result};
use crate::mesh::measure::Aabb;
use crate::mesh::units::{self, SizeWarning};
use crate::mesh::Mesh;
use crate::slice::connect::Anchors;
use crate::slice::infill::{self, InfillSettings};
use crate::slice::shells::{self, ShellSettings};
use crate::slice::support::{self, SupportSettings};
use crate::slice::{self, SliceSettings, Slices};
use serde::Serialize;

/// PrusaSlicer's default `fill_angle` (degrees): its sparse and solid lines
/// start from this direction.
const PRUSA_FILL_ANGLE_DEG: f64 = 45.0;

/// Print settings of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrintSettings {
    /// Layer thickness d, mm.
    pub layer_height_mm: f64,
    /// Printing velocity V_F per feature, mm/s.
    pub speeds: Speeds,
    /// Travel speed, mm/s.
    pub travel_speed_mm_s: f64,
    /// Nozzle temperature T_n at the first layer, K.
    pub nozzle_temp_k: f64,
    /// Temperature gradient grad_T: nozzle set-point change per mm of
    /// height, K/mm (0: constant).
    pub temp_gradient_k_mm: f64,
    /// Bed temperature, K; `None` takes the material's.
    pub bed_temp_k: Option<f64>,
    /// Room temperature T_a, K.
    pub ambient_k: f64,
    /// Filament diameter, mm.
    pub filament_diameter_mm: f64,
    /// Infill pattern, density, line width w (the bead's width: lines lie
    /// at its spacing, [`Bead::spacing_mm`]) and perimeters.
    pub infill: InfillSettings,
    /// What is filled solid: top and bottom shells, small regions.
    pub shells: ShellSettings,
    /// How infill lines are joined along the walls.
    pub anchors: Anchors,
    /// Skirt loops around the first layers.
    pub skirt: Skirt,
    /// Retraction on travel.
    pub retraction: Retraction,
    /// The cooling slowdown of fast layers.
    pub cooling: Cooling,
    /// Support columns under overhangs (`None`: no supports).
    pub supports: Option<SupportSettings>,
    /// Electricity price per kWh (any currency), for the cost line.
    pub price_per_kwh: f64,
    /// The order in which the bed and the hot end heat before the first
    /// layer ([`HeatOrder`]).
    pub heat_order: HeatOrder,
}

impl PrintSettings {
    /// Typical settings for `material`: 0.2 mm layers, PrusaSlicer 2.5's
    /// speeds ([`Speeds::prusa`]), 130 mm/s travel, shells
    /// ([`ShellSettings::prusa`]), infill joined along the walls
    /// ([`Anchors::prusa`]), skirt ([`Skirt::prusa`]), retraction
    /// ([`Retraction::prusa`]) and cooling slowdown ([`Cooling::prusa`]),
    /// the material's nozzle and bed temperatures, no gradient, 22 C room,
    /// 1.75 mm filament, the default infill turned to PrusaSlicer's
    /// `fill_angle` of 45 degrees (as the solid lines), no supports, 0.30
    /// per kWh, the bed heated before the hot end ([`HeatOrder::BedFirst`]).
    pub fn for_material(material: &Material) -> Self {
        PrintSettings {
            layer_height_mm: 0.2,
            speeds: Speeds::prusa(),
            travel_speed_mm_s: 130.0,
            nozzle_temp_k: material.nozzle_temp_k,
            temp_gradient_k_mm: 0.0,
            bed_temp_k: None,
            ambient_k: super::printer::DEFAULT_AMBIENT_K,
            filament_diameter_mm: 1.75,
            infill: InfillSettings {
                angle_deg: PRUSA_FILL_ANGLE_DEG,
                ..InfillSettings::default()
            },
            shells: ShellSettings::prusa(),
            anchors: Anchors::prusa(),
            skirt: Skirt::prusa(),
            retraction: Retraction::prusa(),
            cooling: Cooling::prusa(),
            supports: None,
            price_per_kwh: 0.30,
            heat_order: HeatOrder::BedFirst,
        }
    }

    /// Check every setting (positive finite lengths in mm and speeds in
    /// mm/s, temperatures in K above ambient and the nozzle at or above
    /// `material`'s melting point, a finite gradient in K/mm, a shortest
    /// layer time in s and a price >= 0). The error is an
    /// [`Error::InvalidSetting`] naming the field (`layer_height_mm`,
    /// `speed_mm_s`, `nozzle_temp_k`, ...); the message names the setting in
    /// words, with its value and unit. [`estimate`] calls it first.
    pub fn validate(&self, material: &Material) -> Result<()> {
        let pos = [
            (
                "layer_height_mm",
                "layer height",
                self.layer_height_mm,
                "mm",
            ),
            (
                "travel_speed_mm_s",
                "travel speed",
                self.travel_speed_mm_s,
                "mm/s",
            ),
            (
                "filament_diameter_mm",
                "filament diameter",
                self.filament_diameter_mm,
                "mm",
            ),
            ("ambient_k", "ambient temperature", self.ambient_k, "K"),
        ];
        for (field, what, v, unit) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::setting(
                    field,
                    format!("{what} must be a positive finite number, got {v} {unit}"),
                ));
            }
        }
        if !self.temp_gradient_k_mm.is_finite() {
            return Err(Error::setting(
                "temp_gradient_k_mm",
                format!(
                    "temperature gradient must be finite, got {} K/mm",
                    self.temp_gradient_k_mm
                ),
            ));
        }
        self.speeds.validate()?;
        self.shells.validate()?;
        self.anchors.validate()?;
        self.skirt.validate()?;
        self.retraction.validate()?;
        self.cooling.validate()?;
        if !(self.price_per_kwh.is_finite() && self.price_per_kwh >= 0.0) {
            return Err(Error::setting(
                "price_per_kwh",
                format!("price per kWh must be >= 0, got {}", self.price_per_kwh),
            ));
        }
        check_temp(
            "nozzle_temp_k",
            "nozzle",
            self.nozzle_temp_k,
            self.ambient_k,
        )?;
        if self.nozzle_temp_k < material.melt_temp_k {
            return Err(Error::setting(
                "nozzle_temp_k",
                format!(
                    "nozzle temperature {:.1} K is below {}'s melting point {:.1} K",
                    self.nozzle_temp_k, material.name, material.melt_temp_k
                ),
            ));
        }
        if let Some(b) = self.bed_temp_k {
            if !(b.is_finite() && b > 0.0) {
                return Err(Error::setting(
                    "bed_temp_k",
                    format!("bed temperature must be a positive number of kelvin, got {b}"),
                ));
            }
        }
        Ok(())
    }
}

/// A set-point (the settings field `field`) must be a finite absolute
/// temperature above ambient.
fn check_temp(field: &'static str, what: &str, t_k: f64, ambient_k: f64) -> Result<()> {
    if !(t_k.is_finite() && t_k > 0.0) {
        return Err(Error::setting(
            field,
            format!("{what} temperature must be a positive number of kelvin, got {t_k}"),
        ));
    }
    if t_k <= ambient_k {
        return Err(Error::setting(
            field,
            format!(
                "{what} temperature {t_k:.2} K is not above ambient {ambient_k:.2} K \
                 (temperatures are kelvin: 215 C is 488.15 K)"
            ),
        ));
    }
    Ok(())
}

/// One layer of an [`Estimate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LayerEstimate {
    /// Cutting-plane height, mm.
    pub z: f64,
    /// Layer thickness, mm.
    pub thickness: f64,
    /// Nozzle set-point, K.
    pub nozzle_temp_k: f64,
    /// Extrusion length (perimeters, infill, supports), mm.
    pub extrusion_mm: f64,
    /// Travel length, mm.
    pub travel_mm: f64,
    /// Turning points.
    pub turning_points: usize,
    /// Deposited volume, mm^3.
    pub volume_mm3: f64,
    /// Filament fed, mm.
    pub filament_mm: f64,
    /// Layer time, s.
    pub time_s: f64,
    /// Energy of this layer, J (wall); serialized as `energy_kj`, in kJ.
    #[serde(rename = "energy_kj", serialize_with = "Breakdown::serialize_kj")]
    pub energy: Breakdown,
}

/// The model's estimate of a print. Serialized (the CLI's `energy --json`)
/// with its energies in kJ, the unit the CLI prints them in.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    /// Material name.
    pub material: String,
    /// Printer profile name.
    pub printer: String,
    /// Whole job, heat-up included, s.
    pub time_s: f64,
    /// Heat-up before the first layer, s.
    pub heat_up_s: f64,
    /// The order the heaters came up in.
    pub heat_order: HeatOrder,
    /// Printing only (sum of the layer times; Eq 28 from the toolpaths), s.
    pub print_time_s: f64,
    /// Eq 28 from volume: `r V_T / (S_A V_F)`, s.
    pub eq28_time_s: f64,
    /// Extrusion length L_T over all layers, mm.
    pub extrusion_mm: f64,
    /// Filament fed, mm.
    pub filament_mm: f64,
    /// Deposited volume, mm^3.
    pub volume_mm3: f64,
    /// Filament mass, g.
    pub mass_g: f64,
    /// Mesh volume V_T, mm^3.
    pub mesh_volume_mm3: f64,
    /// Eq 27 at the material's melting point for the deposited mass, J (the
    /// paper's figure; the `melting` line uses the nozzle temperature);
    /// serialized as `eq27_melting_kj`, in kJ.
    #[serde(rename = "eq27_melting_kj", serialize_with = "kj")]
    pub eq27_melting_j: f64,
    /// Where the energy goes, J (wall); serialized as `energy_kj`, in kJ
    /// ([`crate::energy::BreakdownKj`]).
    #[serde(rename = "energy_kj", serialize_with = "Breakdown::serialize_kj")]
    pub energy: Breakdown,
    /// Total energy, kWh.
    pub energy_kwh: f64,
    /// Cost at the settings' price per kWh.
    pub cost: f64,
    /// Average wall power over the job, W.
    pub mean_power_w: f64,
    /// Support columns (0 without supports).
    pub support_columns: usize,
    /// Bounding-box extent of the mesh (x, y, z), mm.
    pub size_mm: [f64; 3],
    /// What is implausible about the part's size (in the wrong unit, or
    /// larger than the bed), from [`units::check_size`]; empty when nothing
    /// is. The estimate stands; a caller shows these to the user.
    pub warnings: Vec<SizeWarning>,
    /// Per layer, bottom to top.
    pub layers: Vec<LayerEstimate>,
}

/// `j` joules serialized in kJ.
fn kj<S: serde::Serializer>(j: &f64, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_f64(j / 1e3)
}

/// The heat-up before the first layer of a print in `material` on `printer`
/// with `settings`, as [`estimate`] counts it: its time (s) and wall energy
/// (J). It does not depend on the part.
///
/// Errors: a set-point a heater cannot reach ([`Error::InvalidArgument`]).
pub fn heat_up(
    material: &Material,
    printer: &Printer,
    settings: &PrintSettings,
) -> Result<(f64, f64)> {
    let bed_k = settings.bed_temp_k.unwrap_or(material.bed_temp_k);
    let mut m = Machine::new(printer, settings.ambient_k);
    m.set_fan(0.0);
    let s = settings
        .heat_order
        .heat(&mut m, Some(bed_k), Some(settings.nozzle_temp_k))?;
    Ok((s, m.energy.total_j()))
}

/// Estimate a print of `mesh` (mm) in `material` on `printer` with `settings`.
///
/// Errors: a mesh that is not closed (the slicer reports open chains), no
/// layers ([`Error::InvalidMesh`]); settings out of range, a layer height
/// the mesh cannot be sliced at, a bed or gradient set-point out of range
/// ([`Error::InvalidSetting`] naming the field of `settings`, or of its
/// infill and supports, its message naming the setting and its unit); a
/// set-point a heater cannot reach ([`Error::InvalidArgument`]).
pub fn estimate(
    mesh: &Mesh,
    material: &Material,
    printer: &Printer,
    settings: &PrintSettings,
) -> Result<Estimate> {
    material.validate()?;
    printer.validate()?;
    settings.validate(material)?;
    // The build volume first (before the slicing): refused when the part
    // fits in no orientation, a warning when only turned.
    let outside = orient::check(mesh, printer)?;
    let d = settings.layer_height_mm;
    let slices = slice::slice(mesh, &SliceSettings::uniform(d))
        .map_err(|e| e.renamed("heights", "layer_height_mm"))?;
    if slices.layers.is_empty() {
        return Err(Error::InvalidMesh("the mesh has no layers to print".into()));
    }
    if slices.open_chains() > 0 {
        // Say what is wrong with the mesh itself (as an inspection lists it),
        // not only what the slicer met.
        let problems = mesh.validation().problems();
        let what = if problems.is_empty() {
            "it is not closed where the layers cut it".to_string()
        } else {
            format!("it is not a closed manifold: {}", problems.join(", "))
        };
        return Err(Error::InvalidMesh(format!(
            "{what}; its layer sections have {} open chains, so it has no inside to print \
             (weld the duplicate vertices or repair the mesh, e.g. with admesh or MeshLab)",
            slices.open_chains()
        )));
    }
    let w = settings.infill.line_width;
    let bead = Bead {
        width_mm: w,
        height_mm: d,
    };
    // The walls and lines lie at the bead's spacing; the pattern's lines
    // pass through the centre of the part's bounding box in x and y, as
    // PrusaSlicer's do (`Fill::_infill_direction`), whatever the origin
    // given.
    let origin = Aabb::of(mesh.positions()).map_or([0.0, 0.0], |b| {
        [0.5 * (b.min[0] + b.max[0]), 0.5 * (b.min[1] + b.max[1])]
    });
    let geometry = InfillSettings {
        line_width: bead.spacing_mm(),
        origin,
        ..settings.infill
    };
    let paths = shells::toolpaths(&slices, &geometry, w, &settings.shells, &settings.anchors)?;
    let (columns_per_layer, support_columns) = match &settings.supports {
        Some(s) => {
            let sup = support::supports(mesh, s)?;
            (support::per_layer(&sup, &slices), sup.count)
        }
        None => (vec![0; slices.layers.len()], 0),
    };

    let bed_k = settings.bed_temp_k.unwrap_or(material.bed_temp_k);
    check_temp("bed_temp_k", "bed", bed_k, settings.ambient_k)?;
    let top_k =
        settings.nozzle_temp_k + settings.temp_gradient_k_mm.max(0.0) * (slices.zmax - slices.zmin);
    for (what, h, t) in [
        ("bed", &printer.bed, bed_k),
        ("hot end", &printer.hot_end, top_k),
    ] {
        h.steady_power_w(t, settings.ambient_k).map_err(|e| {
            Error::InvalidArgument(format!("printer '{}' {what}: {e}", printer.name))
        })?;
    }

    let lim = &printer.limits;
    let jerk = lim.jerk_mm_s[0].min(lim.jerk_mm_s[1]);
    // A support pillar: w of extrusion from and to the jerk speed.
    let v_sup = settings
        .speeds
        .support_mm_s
        .min(lim.max_feedrate_mm_s[0])
        .min(lim.max_feedrate_mm_s[1]);
    let pillar_s = trapezoid_time(
        w,
        jerk.min(v_sup),
        v_sup,
        jerk.min(v_sup),
        lim.accel_print_mm_s2,
    );
    let filament_area = std::f64::consts::PI * (settings.filament_diameter_mm / 2.0).powi(2);
    let skirt = skirt_loops(&slices, &settings.skirt, bead.spacing_mm());
    let no_skirt: Vec<Vec<[f64; 2]>> = Vec::new();
    let layer_moves: Vec<LayerMoves> = slices
        .layers
        .iter()
        .zip(&paths)
        .enumerate()
        .map(|(k, (layer, p))| LayerMoves {
            paths: p,
            skirt: if k < settings.skirt.layers {
                &skirt
            } else {
                &no_skirt
            },
            thickness: layer.thickness,
            bead_mm2: Bead {
                width_mm: w,
                height_mm: layer.thickness,
            }
            .area_mm2(),
        })
        .collect();
    let times = moves::layer_times(
        &layer_moves,
        &MoveSettings {
            printer,
            speeds: settings.speeds,
            travel_mm_s: settings.travel_speed_mm_s,
            retraction: settings.retraction,
            cooling: settings.cooling,
            filament_mm2: filament_area,
        },
    );
    let skirt_length: f64 = skirt.iter().map(|c| infill::polyline_length(c)).sum();
    // V_F averaged over the extrusion length (the module doc).
    let sp = &settings.speeds;
    let (mut nominal_s, mut nominal_len) = (0.0, 0.0);
    for p in &paths {
        let walls = p.extrusion_length - p.solid_length - p.infill_length;
        nominal_s += walls / sp.perimeter_mm_s
            + p.solid_length / sp.solid_infill_mm_s
            + p.infill_length / sp.infill_mm_s;
        nominal_len += p.extrusion_length;
    }
    let v_mean = if nominal_s > 0.0 {
        nominal_len / nominal_s
    } else {
        sp.perimeter_mm_s
    };

    let mut m = Machine::new(printer, settings.ambient_k);
    m.set_fan(0.0);
    let heat_up_s = settings
        .heat_order
        .heat(&mut m, Some(bed_k), Some(settings.nozzle_temp_k))?;
    m.set_fan(1.0);

    let mut layers = Vec::with_capacity(slices.layers.len());
    let mut covered_area = 0.0;
    let mut section_area = 0.0;
    for (k, ((layer, p), cols)) in slices
        .layers
        .iter()
        .zip(&paths)
        .zip(&columns_per_layer)
        .enumerate()
    {
        let thickness = layer.thickness;
        let skirt_here = if k < settings.skirt.layers {
            skirt_length
        } else {
            0.0
        };
        let extrusion = p.extrusion_length + *cols as f64 * w + skirt_here;
        let turning = p.turning_points + 2 * cols;
        let volume = extrusion * layer_moves[k].bead_mm2;
        let time = times[k] + *cols as f64 * pillar_s;
        let t_n = settings.nozzle_temp_k + settings.temp_gradient_k_mm * (layer.z - slices.zmin);
        if t_n < material.melt_temp_k {
            return Err(Error::setting(
                "temp_gradient_k_mm",
                format!(
                    "the temperature gradient {} K/mm takes the nozzle to {t_n:.1} K at z = {:.3} mm, \
                     below {}'s melting point {:.1} K",
                    settings.temp_gradient_k_mm, layer.z, material.name, material.melt_temp_k
                ),
            ));
        }
        m.set_hot_end(Some(t_n));
        // A raised set-point is reached while the layer starts; the firmware
        // does not wait for it (M104), so the layer time stands.
        let before = m.energy;
        m.run(time, true);
        m.extrude(material, volume);
        covered_area += p.extrusion_length * bead.spacing_mm();
        section_area += layer.area.max(0.0);
        layers.push(LayerEstimate {
            z: layer.z,
            thickness,
            nozzle_temp_k: t_n,
            extrusion_mm: extrusion,
            travel_mm: p.travel_length,
            turning_points: turning,
            volume_mm3: volume,
            filament_mm: volume / filament_area,
            time_s: time,
            energy: m.energy.since(&before),
        });
    }
    m.set_bed(None);
    m.set_hot_end(None);

    let print_time_s: f64 = layers.iter().map(|l| l.time_s).sum();
    let extrusion_mm: f64 = layers.iter().map(|l| l.extrusion_mm).sum();
    let volume_mm3: f64 = layers.iter().map(|l| l.volume_mm3).sum();
    let mesh_volume_mm3 = mesh.measures().volume.abs();
    let r = if section_area > 0.0 {
        covered_area / section_area
    } else {
        0.0
    };
    let eq28_time_s = r * mesh_volume_mm3 / (bead.area_mm2() * v_mean);
    let eq27_melting_j = super::material::melting_energy_j(
        material,
        volume_mm3,
        material.melt_temp_k,
        settings.ambient_k,
    );
    let energy = m.energy;
    let total = energy.total_j();
    let size_mm = Aabb::of(mesh.positions()).map_or([0.0; 3], |b| b.extent());
    let mut warnings: Vec<SizeWarning> = units::check_size(size_mm).into_iter().collect();
    if let Some(w) = outside {
        warnings.push(w);
    }
    Ok(Estimate {
        material: material.name.clone(),
        printer: printer.name.clone(),
        time_s: m.time_s,
        heat_up_s,
        heat_order: settings.heat_order,
        print_time_s,
        eq28_time_s,
        extrusion_mm,
        filament_mm: volume_mm3 / filament_area,
        volume_mm3,
        mass_g: volume_mm3 * 1e-9 * material.density_kg_m3 * 1e3,
        mesh_volume_mm3,
        eq27_melting_j,
        energy,
        energy_kwh: total / J_PER_KWH,
        cost: total / J_PER_KWH * settings.price_per_kwh,
        mean_power_w: if m.time_s > 0.0 {
            total / m.time_s
        } else {
            0.0
        },
        support_columns,
        size_mm,
        warnings,
        layers,
    })
}

/// Skirt loops around the first layers (PrusaSlicer's names in brackets).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Skirt {
    /// Loops (0: no skirt; `skirts`).
    pub loops: usize,
    /// Gap between the part and the innermost loop, mm (`skirt_distance`).
    pub distance_mm: f64,
    /// Layers with a skirt (`skirt_height`).
    pub layers: usize,
}

/// Most skirt loops accepted.
pub const MAX_SKIRT_LOOPS: usize = 1000;

impl Skirt {
    /// PrusaSlicer 2.5's defaults: one loop 6 mm from the part, on the first
    /// layer.
    pub fn prusa() -> Self {
        Skirt {
            loops: 1,
            distance_mm: 6.0,
            layers: 1,
        }
    }

    /// No skirt.
    pub fn none() -> Self {
        Skirt {
            loops: 0,
            distance_mm: 6.0,
            layers: 0,
        }
    }

    /// Check the loop count (at most [`MAX_SKIRT_LOOPS`]) and a finite
    /// distance >= 0; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if self.loops > MAX_SKIRT_LOOPS {
            return Err(Error::setting(
                "skirt_loops",
                format!(
                    "{} skirt loops is more than the limit {MAX_SKIRT_LOOPS}",
                    self.loops
                ),
            ));
        }
        if !(self.distance_mm.is_finite() && self.distance_mm >= 0.0) {
            return Err(Error::setting(
                "skirt_distance_mm",
                format!(
                    "skirt distance must be a finite number >= 0, got {} mm",
                    self.distance_mm
                ),
            ));
        }
        Ok(())
    }
}

/// The skirt's loops (closed): the convex hull of the first layer offset
/// outward by the distance plus half a line, then a line spacing per loop.
fn skirt_loops(slices: &Slices, skirt: &Skirt, spacing: f64) -> Vec<Vec<[f64; 2]>> {
    if skirt.loops == 0 || skirt.layers == 0 {
        return Vec::new();
    }
    let Some(first) = slices.layers.first() else {
        return Vec::new();
    };
    let pts: Vec<[f64; 2]> = first
        .loops
        .iter()
        .flat_map(|l| l.points.iter().copied())
        .collect();
    let hull = crate::mesh::obb::hull2(pts);
    if hull.len() < 3 {
        return Vec::new();
    }
    let mut out = Vec::new();
    for i in 0..skirt.loops {
        let delta = skirt.distance_mm + (i as f64 + 0.5) * spacing;
        for mut c in crate::slice::polygon::offset(std::slice::from_ref(&hull), delta) {
            c.push(c[0]);
            out.push(c);
        }
    }
    out
}
