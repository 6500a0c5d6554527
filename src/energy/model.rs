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
//! * extruded volume `V_k = L_k w d` (L_k the extrusion length, w the line
//!   width, d the layer thickness: a rectangular bead, the "S_A" of Eq 28);
//! * time `t_k`: every path of the layer (perimeters, then infill, in print
//!   order) run at the print speed V_F and every travel jump between them at
//!   the travel speed, each with trapezoidal acceleration at the printer's
//!   print acceleration a; at a vertex where the heading turns from unit
//!   direction u to u' the speed is limited to `J / |u' - u|` (classic jerk J,
//!   the printer's XY jerk: the speed change across the corner stays within
//!   J), paths start and end at J, and a forward and a backward pass make
//!   every segment reachable (the firmware planners' look-ahead). Without
//!   acceleration limits this is `L_k / V_F + T_k / V_travel`, Eq 28 from the
//!   real toolpath. Support pillars add `w` of extrusion and two turning
//!   points per column at the print speed. A layer faster than the shortest
//!   layer time is slowed to it (as slicers do for cooling);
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
//! `r` the fraction of the section deposited (perimeters and infill over the
//! section area) and `S_A = w d`.

use super::material::Material;
use super::printer::{Machine, Printer};
use super::{Breakdown, J_PER_KWH};
use crate::error::{Error, Result};
use crate::mesh::measure::Aabb;
use crate::mesh::units::{self, SizeWarning};
use crate::mesh::Mesh;
use crate::slice::infill::{self, InfillSettings};
use crate::slice::support::{self, SupportSettings};
use crate::slice::{self, SliceSettings};
use serde::Serialize;

/// Print settings of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrintSettings {
    /// Layer thickness d, mm.
    pub layer_height_mm: f64,
    /// Printing velocity V_F, mm/s.
    pub speed_mm_s: f64,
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
    /// Infill pattern, density, line width and perimeters.
    pub infill: InfillSettings,
    /// Support columns under overhangs (`None`: no supports).
    pub supports: Option<SupportSettings>,
    /// Shortest layer time, s: faster layers are slowed to it so that they
    /// cool (PrusaSlicer's `slowdown_below_layer_time`, default 5 s; Cura's
    /// minimum layer time). 0 turns it off.
    pub min_layer_time_s: f64,
    /// Electricity price per kWh (any currency), for the cost line.
    pub price_per_kwh: f64,
}

impl PrintSettings {
    /// Typical settings for `material`: 0.2 mm layers at 50 mm/s, 150 mm/s
    /// travel, the material's nozzle and bed temperatures, no gradient,
    /// 22 C room, 1.75 mm filament, the default infill, no supports, 5 s
    /// shortest layer time, 0.30 per kWh.
    pub fn for_material(material: &Material) -> Self {
        PrintSettings {
            layer_height_mm: 0.2,
            speed_mm_s: 50.0,
            travel_speed_mm_s: 150.0,
            nozzle_temp_k: material.nozzle_temp_k,
            temp_gradient_k_mm: 0.0,
            bed_temp_k: None,
            ambient_k: super::printer::DEFAULT_AMBIENT_K,
            filament_diameter_mm: 1.75,
            infill: InfillSettings::default(),
            supports: None,
            min_layer_time_s: 5.0,
            price_per_kwh: 0.30,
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
            ("speed_mm_s", "speed", self.speed_mm_s, "mm/s"),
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
        if !(self.min_layer_time_s.is_finite() && self.min_layer_time_s >= 0.0) {
            return Err(Error::setting(
                "min_layer_time_s",
                format!(
                    "shortest layer time must be >= 0, got {} s",
                    self.min_layer_time_s
                ),
            ));
        }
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
    let paths = infill::toolpaths(&slices, &settings.infill)?;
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

    let w = settings.infill.line_width;
    let v = settings.speed_mm_s;
    let lim = &printer.limits;
    let v = v
        .min(lim.max_feedrate_mm_s[0])
        .min(lim.max_feedrate_mm_s[1]);
    let v_travel = settings
        .travel_speed_mm_s
        .min(lim.max_feedrate_mm_s[0])
        .min(lim.max_feedrate_mm_s[1]);
    let jerk = lim.jerk_mm_s[0].min(lim.jerk_mm_s[1]);
    let motion = Motion {
        accel: lim.accel_print_mm_s2,
        travel_accel: lim.accel_travel_mm_s2,
        jerk,
    };
    // A support pillar: w of extrusion from and to the jerk speed.
    let pillar_s = motion.segment_time(w, v, jerk.min(v), jerk.min(v), lim.accel_print_mm_s2);
    let filament_area = std::f64::consts::PI * (settings.filament_diameter_mm / 2.0).powi(2);

    let mut m = Machine::new(printer, settings.ambient_k);
    m.set_bed(Some(bed_k));
    m.set_hot_end(Some(settings.nozzle_temp_k));
    m.set_fan(0.0);
    m.wait_bed(false)?;
    m.wait_hot_end(false)?;
    let heat_up_s = m.time_s;
    m.set_fan(1.0);

    let mut layers = Vec::with_capacity(slices.layers.len());
    let mut covered_area = 0.0;
    let mut section_area = 0.0;
    for ((layer, p), cols) in slices.layers.iter().zip(&paths).zip(&columns_per_layer) {
        let thickness = layer.thickness;
        let extrusion = p.extrusion_length + *cols as f64 * w;
        let turning = p.turning_points + 2 * cols;
        let volume = extrusion * w * thickness;
        let time = (motion.layer_time(p, v, v_travel) + *cols as f64 * pillar_s)
            .max(settings.min_layer_time_s);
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
        covered_area += p.extrusion_length * w;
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
    let eq28_time_s = r * mesh_volume_mm3 / (w * d * v);
    let eq27_melting_j = super::material::melting_energy_j(
        material,
        volume_mm3,
        material.melt_temp_k,
        settings.ambient_k,
    );
    let energy = m.energy;
    let total = energy.total_j();
    let size_mm = Aabb::of(mesh.positions()).map_or([0.0; 3], |b| b.extent());
    let warnings = units::check_size(size_mm, Some(printer.bed_size_mm))
        .into_iter()
        .collect();
    Ok(Estimate {
        material: material.name.clone(),
        printer: printer.name.clone(),
        time_s: m.time_s,
        heat_up_s,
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

/// Accelerations and jerk of the toolpath timing.
struct Motion {
    accel: f64,
    travel_accel: f64,
    jerk: f64,
}

impl Motion {
    /// Time of one straight segment of `len` mm entered at `v0` and left at
    /// `v1` (both at most `v`), cruising at `v` mm/s, accelerating at `a`:
    /// the trapezoid, or the triangle when it is too short to cruise, s.
    fn segment_time(&self, len: f64, v: f64, v0: f64, v1: f64, a: f64) -> f64 {
        if len <= 0.0 {
            return 0.0;
        }
        let d_acc = (v * v - v0 * v0) / (2.0 * a);
        let d_dec = (v * v - v1 * v1) / (2.0 * a);
        if d_acc + d_dec <= len {
            (v - v0) / a + (v - v1) / a + (len - d_acc - d_dec) / v
        } else {
            let peak = ((2.0 * a * len + v0 * v0 + v1 * v1) / 2.0).sqrt();
            (peak - v0) / a + (peak - v1) / a
        }
    }

    /// Time along a polyline at cruise speed `v`: junction speeds from the
    /// jerk rule, then a forward and a backward pass, then the trapezoids, s.
    fn path_time(&self, pts: &[[f64; 2]], v: f64, a: f64, speeds: &mut Vec<f64>) -> f64 {
        let seg = |i: usize| {
            let (p, q) = (pts[i], pts[i + 1]);
            let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
            let l = (dx * dx + dy * dy).sqrt();
            (
                l,
                if l > 0.0 {
                    [dx / l, dy / l]
                } else {
                    [0.0, 0.0]
                },
            )
        };
        let n = pts.len();
        if n < 2 {
            return 0.0;
        }
        let start = self.jerk.min(v);
        // speeds[i]: speed at vertex i.
        speeds.clear();
        speeds.push(start);
        let mut prev = seg(0);
        for i in 1..n - 1 {
            let cur = seg(i);
            let du = ((cur.1[0] - prev.1[0]).powi(2) + (cur.1[1] - prev.1[1]).powi(2)).sqrt();
            let vj = if du > 1e-12 {
                (self.jerk / du).min(v)
            } else {
                v
            };
            speeds.push(vj.max(start.min(vj)));
            prev = cur;
        }
        speeds.push(start);
        for i in 0..n - 1 {
            let l = seg(i).0;
            let reach = (speeds[i] * speeds[i] + 2.0 * a * l).sqrt();
            if speeds[i + 1] > reach {
                speeds[i + 1] = reach;
            }
        }
        for i in (0..n - 1).rev() {
            let l = seg(i).0;
            let reach = (speeds[i + 1] * speeds[i + 1] + 2.0 * a * l).sqrt();
            if speeds[i] > reach {
                speeds[i] = reach;
            }
        }
        (0..n - 1)
            .map(|i| self.segment_time(seg(i).0, v, speeds[i], speeds[i + 1], a))
            .sum()
    }

    /// One layer: its paths in print order and the travel jumps between them, s.
    fn layer_time(&self, p: &infill::LayerPaths, v: f64, v_travel: f64) -> f64 {
        let mut speeds = Vec::new();
        let mut t = 0.0;
        let mut at: Option<[f64; 2]> = None;
        let vt0 = self.jerk.min(v_travel);
        for path in p.paths() {
            if let (Some(a), Some(b)) = (at, path.first()) {
                let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                t += self.segment_time(l, v_travel, vt0, vt0, self.travel_accel);
            }
            t += self.path_time(path, v, self.accel, &mut speeds);
            at = path.last().copied();
        }
        t
    }
}
