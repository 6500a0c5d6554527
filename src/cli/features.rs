//! The slicer-feature flags of the print settings: speed per feature, solid
//! shells, skirt, retraction and the cooling slowdown, named as
//! PrusaSlicer's command line names them (`--perimeter-speed`,
//! `--top-solid-layers`, ...). Each defaults to the library's
//! (`PrintSettings::for_material`, PrusaSlicer 2.5's defaults); a flag given
//! overrides it. `--speed V` sets every feature's speed at once, and a
//! feature's own flag wins over it. Their settings fields and flags are in
//! `args::PRINT_FLAGS`.

use morphwatt::energy::model::PrintSettings;
use morphwatt::energy::moves::Speeds;

// No `///` on the struct: a doc comment on a flattened group would replace
// the subcommand's own description.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct FeatureArgs {
    /// One print speed V_F for every feature (mm/s); without it each feature
    /// has PrusaSlicer's default speed (perimeters 60, external 30, small
    /// 15, infill 80, solid 20, top 15, support 60, first layer 30).
    #[arg(long)]
    pub speed: Option<f64>,
    /// Inner walls (mm/s).
    #[arg(long)]
    pub perimeter_speed: Option<f64>,
    /// The outermost wall (mm/s).
    #[arg(long)]
    pub external_perimeter_speed: Option<f64>,
    /// Closed walls shorter than 2 pi 6.5 mm (mm/s).
    #[arg(long)]
    pub small_perimeter_speed: Option<f64>,
    /// Sparse infill (mm/s).
    #[arg(long)]
    pub infill_speed: Option<f64>,
    /// Solid infill (mm/s).
    #[arg(long)]
    pub solid_infill_speed: Option<f64>,
    /// Top surfaces (mm/s).
    #[arg(long)]
    pub top_solid_infill_speed: Option<f64>,
    /// Support columns (mm/s).
    #[arg(long)]
    pub support_material_speed: Option<f64>,
    /// Every print move of the first layer (mm/s).
    #[arg(long)]
    pub first_layer_speed: Option<f64>,
    /// The skirt above the first layer (mm/s).
    #[arg(long)]
    pub skirt_speed: Option<f64>,
    /// Solid layers under top surfaces [default: 3].
    #[arg(long)]
    pub top_solid_layers: Option<usize>,
    /// Solid layers over bottom surfaces [default: 3].
    #[arg(long)]
    pub bottom_solid_layers: Option<usize>,
    /// Least top shell thickness (mm) [default: 0].
    #[arg(long)]
    pub top_solid_min_thickness: Option<f64>,
    /// Least bottom shell thickness (mm) [default: 0].
    #[arg(long)]
    pub bottom_solid_min_thickness: Option<f64>,
    /// Sparse regions smaller than this are filled solid (mm^2; 0: none)
    /// [default: 70].
    #[arg(long)]
    pub solid_infill_below_area: Option<f64>,
    /// Direction of the infill lines, as PrusaSlicer's fill_angle: the
    /// sparse pattern's first family and the solid lines (degrees; solid
    /// lines +90 every other layer) [default: 45].
    #[arg(long, allow_hyphen_values = true)]
    pub fill_angle: Option<f64>,
    /// A free infill line end follows the wall this far (mm; 0: no anchors)
    /// [default: 2.4].
    #[arg(long)]
    pub infill_anchor: Option<f64>,
    /// Infill line ends are joined along the wall up to this length (mm; 0:
    /// not joined) [default: 50].
    #[arg(long)]
    pub infill_anchor_max: Option<f64>,
    /// Skirt loops around the first layer (0: none) [default: 1].
    #[arg(long)]
    pub skirts: Option<usize>,
    /// Gap between the part and the skirt (mm) [default: 6].
    #[arg(long)]
    pub skirt_distance: Option<f64>,
    /// Layers with a skirt [default: 1].
    #[arg(long)]
    pub skirt_height: Option<usize>,
    /// Filament pulled back before a travel (mm; 0: no retraction)
    /// [default: 2].
    #[arg(long)]
    pub retract_length: Option<f64>,
    /// Retraction speed of the filament (mm/s) [default: 40].
    #[arg(long)]
    pub retract_speed: Option<f64>,
    /// Travels shorter than this do not retract (mm) [default: 2].
    #[arg(long)]
    pub retract_before_travel: Option<f64>,
    /// Z-hop while retracted (mm) [default: 0].
    #[arg(long)]
    pub retract_lift: Option<f64>,
    /// Layers estimated faster than this are slowed down (s; 0: off;
    /// PrusaSlicer's --slowdown-below-layer-time) [default: 5].
    #[arg(long, alias = "slowdown-below-layer-time")]
    pub min_layer_time: Option<f64>,
    /// The slowdown slows no print move below this (mm/s) [default: 10].
    #[arg(long)]
    pub min_print_speed: Option<f64>,
}

impl FeatureArgs {
    /// Set the fields of `s` whose flags were given.
    pub fn apply(&self, s: &mut PrintSettings) {
        if let Some(v) = self.speed {
            s.speeds = Speeds::uniform(v);
        }
        let sp = &mut s.speeds;
        for (flag, field) in [
            (self.perimeter_speed, &mut sp.perimeter_mm_s),
            (
                self.external_perimeter_speed,
                &mut sp.external_perimeter_mm_s,
            ),
            (self.small_perimeter_speed, &mut sp.small_perimeter_mm_s),
            (self.infill_speed, &mut sp.infill_mm_s),
            (self.solid_infill_speed, &mut sp.solid_infill_mm_s),
            (self.top_solid_infill_speed, &mut sp.top_solid_infill_mm_s),
            (self.support_material_speed, &mut sp.support_mm_s),
            (self.first_layer_speed, &mut sp.first_layer_mm_s),
            (self.skirt_speed, &mut sp.skirt_mm_s),
            (
                self.top_solid_min_thickness,
                &mut s.shells.top_min_thickness_mm,
            ),
            (
                self.bottom_solid_min_thickness,
                &mut s.shells.bottom_min_thickness_mm,
            ),
            (
                self.solid_infill_below_area,
                &mut s.shells.solid_below_area_mm2,
            ),
            (self.fill_angle, &mut s.shells.solid_angle_deg),
            (self.infill_anchor, &mut s.anchors.length_mm),
            (self.infill_anchor_max, &mut s.anchors.max_mm),
            (self.skirt_distance, &mut s.skirt.distance_mm),
            (self.retract_length, &mut s.retraction.length_mm),
            (self.retract_speed, &mut s.retraction.speed_mm_s),
            (self.retract_before_travel, &mut s.retraction.min_travel_mm),
            (self.retract_lift, &mut s.retraction.lift_mm),
            (self.min_layer_time, &mut s.cooling.slowdown_below_s),
            (self.min_print_speed, &mut s.cooling.min_speed_mm_s),
        ] {
            if let Some(v) = flag {
                *field = v;
            }
        }
        // PrusaSlicer's fill_angle turns the sparse and the solid lines.
        if let Some(a) = self.fill_angle {
            s.infill.angle_deg = a;
        }
        for (flag, field) in [
            (self.top_solid_layers, &mut s.shells.top_layers),
            (self.bottom_solid_layers, &mut s.shells.bottom_layers),
            (self.skirts, &mut s.skirt.loops),
            (self.skirt_height, &mut s.skirt.layers),
        ] {
            if let Some(v) = flag {
                *field = v;
            }
        }
    }
}
