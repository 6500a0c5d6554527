//! The morphed family of a data set (paper section 4.2): which poses of a
//! rigged hand, and which print settings, by seed.
//!
//! * Poses. The rig's presets along their sequences from open (the
//!   preset at `t = k / steps`, `k = 1..=steps`, and the open hand once),
//!   then random poses: a random convex blend of the presets' joint vectors
//!   (Dirichlet(1) weights), each angle then moved by up to `jitter` of its
//!   range either way and clamped to the rig's limits. Angles drawn
//!   independently over their whole ranges would make fingers pass through
//!   each other; the blend keeps a pose near the grasp space the presets
//!   span, and the jitter leaves it.
//! * Settings. Each sample draws the nozzle set-point T_n (K), its gradient
//!   grad T (K/mm), a factor on every feature speed V_F, and the layer
//!   thickness d (mm), each uniform within its [`Ranges`] bound (Eq 38's
//!   variables); material, printer and every other setting are the data
//!   set's.
//! * Seeding. Sample `i` draws from its own ChaCha8 stream (`seed`, stream
//!   `i`), settings first, then the pose, so a sample does not depend on
//!   how many there are or on which machine computes it.

use crate::energy::model::PrintSettings;
use crate::energy::moves::Speeds;
use crate::grasp::rig::Rig;
use crate::{Error, Result};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

/// Most samples in one data set.
pub const MAX_POSES: usize = 1 << 20;

/// Bounds of the drawn print settings, each `[low, high]` (equal ends fix
/// the setting).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ranges {
    /// Nozzle set-point T_n at the first layer, K.
    pub nozzle_temp_k: [f64; 2],
    /// Set-point change per mm of height, K/mm.
    pub temp_gradient_k_mm: [f64; 2],
    /// Factor on every feature speed of the base settings (1: the base).
    pub speed_factor: [f64; 2],
    /// Layer thickness d, mm.
    pub layer_height_mm: [f64; 2],
}

impl Ranges {
    /// Bounds around `base`: its set-point -+ 10 K, gradients of -+ 0.05
    /// K/mm (-+ 7 K over a 140 mm hand), speeds from 0.7 to 1.3 times the
    /// base, and layers from 0.75 to 1.5 times the base thickness.
    pub fn around(base: &PrintSettings) -> Ranges {
        let t = base.nozzle_temp_k;
        let d = base.layer_height_mm;
        // To the micrometre: 0.75 x 0.2 is 0.15000000000000002 in f64.
        let um = |x: f64| (x * 1e3).round() / 1e3;
        Ranges {
            nozzle_temp_k: [t - 10.0, t + 10.0],
            temp_gradient_k_mm: [-0.05, 0.05],
            speed_factor: [0.7, 1.3],
            layer_height_mm: [um(0.75 * d), um(1.5 * d)],
        }
    }

    /// The bounds by field name, in [`Draw`]'s order.
    pub fn fields(&self) -> [(&'static str, [f64; 2]); 4] {
        [
            ("nozzle_temp_k", self.nozzle_temp_k),
            ("temp_gradient_k_mm", self.temp_gradient_k_mm),
            ("speed_factor", self.speed_factor),
            ("layer_height_mm", self.layer_height_mm),
        ]
    }

    /// Check each bound: finite, low <= high; a speed factor and a layer
    /// thickness above 0. The error names the field.
    pub fn validate(&self) -> Result<()> {
        for (field, [lo, hi]) in self.fields() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(Error::setting(
                    field,
                    format!("the range {lo} to {hi} of {field} must be finite, low <= high"),
                ));
            }
        }
        for (field, lo) in [
            ("speed_factor", self.speed_factor[0]),
            ("layer_height_mm", self.layer_height_mm[0]),
        ] {
            if lo <= 0.0 {
                return Err(Error::setting(
                    field,
                    format!("the range of {field} must stay above 0, starts at {lo}"),
                ));
            }
        }
        Ok(())
    }

    /// The fields of `d` outside these bounds (with a relative slack of
    /// 1e-9), by name.
    pub fn outside(&self, d: &Draw) -> Vec<&'static str> {
        self.fields()
            .iter()
            .zip(d.values())
            .filter(|((_, [lo, hi]), v)| {
                let slack = 1e-9 * (hi - lo).abs().max(lo.abs()).max(hi.abs());
                *v < lo - slack || *v > hi + slack
            })
            .map(|((f, _), _)| *f)
            .collect()
    }
}

/// One sample's print settings as drawn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Draw {
    /// Nozzle set-point at the first layer, K.
    pub nozzle_temp_k: f64,
    /// Set-point change per mm of height, K/mm.
    pub temp_gradient_k_mm: f64,
    /// Factor on every feature speed.
    pub speed_factor: f64,
    /// Layer thickness, mm.
    pub layer_height_mm: f64,
}

impl Draw {
    /// The values in [`Ranges::fields`]' order.
    pub fn values(&self) -> [f64; 4] {
        [
            self.nozzle_temp_k,
            self.temp_gradient_k_mm,
            self.speed_factor,
            self.layer_height_mm,
        ]
    }

    /// What `base` has of these settings: its set-point, gradient and
    /// layer height, and factor 1.
    pub fn of(base: &PrintSettings) -> Draw {
        Draw {
            nozzle_temp_k: base.nozzle_temp_k,
            temp_gradient_k_mm: base.temp_gradient_k_mm,
            speed_factor: 1.0,
            layer_height_mm: base.layer_height_mm,
        }
    }

    /// `base` with these settings: the set-point, gradient and thickness
    /// replaced, every feature speed (not travel) multiplied by the factor.
    pub fn apply(&self, base: &PrintSettings) -> PrintSettings {
        let mut s = *base;
        s.nozzle_temp_k = self.nozzle_temp_k;
        s.temp_gradient_k_mm = self.temp_gradient_k_mm;
        s.layer_height_mm = self.layer_height_mm;
        for v in feature_speeds(&mut s.speeds) {
            *v *= self.speed_factor;
        }
        s
    }
}

/// The nine feature speeds of `sp` (mm/s) in field order: perimeters,
/// external and small perimeters, infill, solid and top solid infill,
/// supports, first layer, skirt. Travel is not a feature speed.
pub fn feature_speeds(sp: &mut Speeds) -> [&mut f64; 9] {
    [
        &mut sp.perimeter_mm_s,
        &mut sp.external_perimeter_mm_s,
        &mut sp.small_perimeter_mm_s,
        &mut sp.infill_mm_s,
        &mut sp.solid_infill_mm_s,
        &mut sp.top_solid_infill_mm_s,
        &mut sp.support_mm_s,
        &mut sp.first_layer_mm_s,
        &mut sp.skirt_mm_s,
    ]
}

/// The values of [`feature_speeds`], mm/s.
pub fn speed_values(sp: &Speeds) -> [f64; 9] {
    let mut c = *sp;
    feature_speeds(&mut c).map(|v| *v)
}

/// How a sample's pose was chosen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PoseKind {
    /// A preset at time `t` of its sequence from open.
    Preset {
        /// The preset's name.
        name: String,
        /// Time along the sequence, 0 to 1.
        t: f64,
    },
    /// A random pose near the presets' grasp space.
    Random,
}

/// One sample of a family: its pose and settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Index in the family, from 0.
    pub index: usize,
    /// How the pose was chosen.
    #[serde(flatten)]
    pub kind: PoseKind,
    /// Joint angles, radians, rig order, within the rig's limits.
    pub angles: Vec<f64>,
    /// The drawn print settings.
    pub settings: Draw,
}

/// Which poses a family holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FamilySpec {
    /// Samples in all (1 to [`MAX_POSES`]).
    pub poses: usize,
    /// The seed of every draw.
    pub seed: u64,
    /// Points along each preset's sequence (0: no preset poses, only
    /// random ones).
    pub preset_steps: usize,
    /// Every sample in this preset's pose (at t = 1), only the settings
    /// drawn: a single-pose data set.
    pub only: Option<String>,
    /// Jitter of a random pose's angles, as a fraction of each joint's
    /// range (0 to 1).
    pub jitter: f64,
}

impl FamilySpec {
    /// `poses` samples by `seed`: 4 points along each preset, the rest
    /// random with a jitter of 0.1.
    pub fn new(poses: usize, seed: u64) -> FamilySpec {
        FamilySpec {
            poses,
            seed,
            preset_steps: 4,
            only: None,
            jitter: 0.1,
        }
    }

    /// Check the counts and the jitter (the error names the field) and that
    /// `rig` has the preset asked for.
    pub fn validate(&self, rig: &Rig) -> Result<()> {
        if self.poses == 0 || self.poses > MAX_POSES {
            return Err(Error::setting(
                "poses",
                format!(
                    "a family of {} poses: it needs 1 to {MAX_POSES}",
                    self.poses
                ),
            ));
        }
        if self.preset_steps > crate::grasp::space::MAX_STEPS {
            return Err(Error::setting(
                "preset_steps",
                format!(
                    "{} steps along a preset is more than {}",
                    self.preset_steps,
                    crate::grasp::space::MAX_STEPS
                ),
            ));
        }
        if !(self.jitter.is_finite() && (0.0..=1.0).contains(&self.jitter)) {
            return Err(Error::setting(
                "jitter",
                format!("jitter {} must be a fraction from 0 to 1", self.jitter),
            ));
        }
        if let Some(name) = &self.only {
            rig.preset(name)?;
        }
        if rig.preset_names().is_empty() && self.only.is_none() {
            return Err(Error::InvalidArgument(format!(
                "rig '{}' has no presets to draw a family from",
                rig.name
            )));
        }
        Ok(())
    }
}

/// A uniform draw in [0, 1) from the top 53 bits of a u64.
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

fn between(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    lo + (hi - lo) * unit(rng)
}

/// The preset poses of `spec`, in order: the open hand (all angles 0), then
/// each preset other than an all-zero one at `t = k / steps`.
fn preset_poses(rig: &Rig, spec: &FamilySpec) -> Result<Vec<(String, f64)>> {
    let mut out = Vec::new();
    if let Some(name) = &spec.only {
        out.push((name.clone(), 1.0));
        return Ok(out);
    }
    if spec.preset_steps == 0 {
        return Ok(out);
    }
    let names = rig.preset_names();
    let open = names
        .iter()
        .find(|n| rig.preset(n).is_ok_and(|q| q.iter().all(|&a| a == 0.0)))
        .copied()
        .unwrap_or(names[0]);
    out.push((open.to_string(), 0.0));
    for name in names {
        if rig.preset(name)?.iter().all(|&a| a == 0.0) {
            continue;
        }
        for k in 1..=spec.preset_steps {
            out.push((name.to_string(), k as f64 / spec.preset_steps as f64));
        }
    }
    Ok(out)
}

/// The samples `range` of the family `spec` of `rig` with settings drawn
/// within `ranges` (all of them: `0..spec.poses`). Sample `i` is the same
/// whatever the range asked for.
///
/// Errors: an invalid spec or ranges ([`FamilySpec::validate`],
/// [`Ranges::validate`]); a range past the family's end.
pub fn samples(
    rig: &Rig,
    spec: &FamilySpec,
    ranges: &Ranges,
    range: std::ops::Range<usize>,
) -> Result<Vec<Sample>> {
    spec.validate(rig)?;
    ranges.validate()?;
    if range.end > spec.poses || range.start > range.end {
        return Err(Error::InvalidArgument(format!(
            "samples {}..{} of a family of {}",
            range.start, range.end, spec.poses
        )));
    }
    let fixed = preset_poses(rig, spec)?;
    let presets: Vec<Vec<f64>> = rig
        .preset_names()
        .iter()
        .map(|n| rig.preset(n))
        .collect::<Result<_>>()?;
    let limits = rig.limits();
    // Each joint's jitter scale: its limits' width, else the presets'
    // spread, else half a radian.
    let widths: Vec<f64> = (0..rig.dof())
        .map(|j| {
            let [lo, hi] = limits[j];
            if (hi - lo).is_finite() {
                return hi - lo;
            }
            let (a, b) = presets
                .iter()
                .fold((0.0f64, 0.0f64), |(a, b), q| (a.min(q[j]), b.max(q[j])));
            if b > a {
                b - a
            } else {
                0.5
            }
        })
        .collect();
    range
        .map(|i| {
            let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
            rng.set_stream(i as u64);
            let settings = Draw {
                nozzle_temp_k: between(&mut rng, ranges.nozzle_temp_k),
                temp_gradient_k_mm: between(&mut rng, ranges.temp_gradient_k_mm),
                speed_factor: between(&mut rng, ranges.speed_factor),
                layer_height_mm: between(&mut rng, ranges.layer_height_mm),
            };
            let preset = if spec.only.is_some() {
                fixed.first()
            } else {
                fixed.get(i)
            };
            let (kind, q) = if let Some((name, t)) = preset {
                (
                    PoseKind::Preset {
                        name: name.clone(),
                        t: *t,
                    },
                    rig.preset_at(name, *t)?,
                )
            } else {
                let w: Vec<f64> = presets
                    .iter()
                    .map(|_| -(1.0 - unit(&mut rng)).ln())
                    .collect();
                let sum: f64 = w.iter().sum();
                let q = (0..rig.dof())
                    .map(|j| {
                        let blend: f64 =
                            presets.iter().zip(&w).map(|(p, wi)| p[j] * wi).sum::<f64>() / sum;
                        let moved = blend + spec.jitter * widths[j] * (2.0 * unit(&mut rng) - 1.0);
                        moved.clamp(limits[j][0], limits[j][1])
                    })
                    .collect();
                (PoseKind::Random, q)
            };
            Ok(Sample {
                index: i,
                kind,
                angles: q,
                settings,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::material;

    fn rig() -> Rig {
        crate::demo::bundled::hand().unwrap().1
    }

    fn base() -> PrintSettings {
        PrintSettings::for_material(&material::resolve("tpu").unwrap())
    }

    #[test]
    fn a_sample_is_the_same_in_any_range() {
        let r = rig();
        let spec = FamilySpec::new(40, 7);
        let ranges = Ranges::around(&base());
        let all = samples(&r, &spec, &ranges, 0..40).unwrap();
        let part = samples(&r, &spec, &ranges, 25..31).unwrap();
        assert_eq!(&all[25..31], &part[..]);
        let other = samples(&r, &FamilySpec::new(40, 8), &ranges, 0..40).unwrap();
        assert_ne!(all[30], other[30]);
    }

    #[test]
    fn presets_come_first_then_random_poses_within_limits() {
        let r = rig();
        let spec = FamilySpec::new(60, 1);
        let ranges = Ranges::around(&base());
        let all = samples(&r, &spec, &ranges, 0..60).unwrap();
        // The open hand, then 4 points along each of the 5 other presets.
        let presets = 1 + 4 * (r.preset_names().len() - 1);
        for s in &all[..presets] {
            assert!(matches!(s.kind, PoseKind::Preset { .. }));
        }
        assert_eq!(
            all[presets - 1].kind,
            PoseKind::Preset {
                name: r.preset_names().last().unwrap().to_string(),
                t: 1.0
            }
        );
        assert_eq!(
            all[presets - 1].angles,
            r.preset(r.preset_names().last().unwrap()).unwrap()
        );
        let limits = r.limits();
        for s in &all[presets..] {
            assert_eq!(s.kind, PoseKind::Random);
            for (a, [lo, hi]) in s.angles.iter().zip(&limits) {
                assert!(a >= lo && a <= hi);
            }
            assert!(ranges.outside(&s.settings).is_empty());
        }
        // Random poses differ from one another.
        assert_ne!(all[presets].angles, all[presets + 1].angles);
    }

    #[test]
    fn drawn_settings_fill_their_ranges() {
        let r = rig();
        let ranges = Ranges::around(&base());
        let all = samples(&r, &FamilySpec::new(400, 3), &ranges, 0..400).unwrap();
        for (k, (_, [lo, hi])) in ranges.fields().iter().enumerate() {
            let v: Vec<f64> = all.iter().map(|s| s.settings.values()[k]).collect();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            // A uniform mean within 4 standard errors of the middle.
            let se = (hi - lo) / 12f64.sqrt() / (v.len() as f64).sqrt();
            assert!((mean - 0.5 * (lo + hi)).abs() < 4.0 * se, "{k}: {mean}");
            assert!(v.iter().all(|x| x >= lo && x <= hi));
        }
    }

    #[test]
    fn a_single_pose_family_and_bad_specs() {
        let r = rig();
        let ranges = Ranges::around(&base());
        let mut spec = FamilySpec::new(5, 1);
        spec.only = Some("claw".into());
        let all = samples(&r, &spec, &ranges, 0..5).unwrap();
        assert!(all.iter().all(|s| s.angles == r.preset("claw").unwrap()));
        assert_ne!(all[0].settings, all[1].settings);
        spec.only = Some("wave".into());
        assert!(samples(&r, &spec, &ranges, 0..5).is_err());
        let e = samples(&r, &FamilySpec::new(0, 1), &ranges, 0..0).unwrap_err();
        assert_eq!(e.setting_name(), Some("poses"));
        let mut bad = ranges;
        bad.layer_height_mm = [0.3, 0.1];
        let e = samples(&r, &FamilySpec::new(3, 1), &bad, 0..3).unwrap_err();
        assert_eq!(e.setting_name(), Some("layer_height_mm"));
        assert!(samples(&r, &FamilySpec::new(3, 1), &ranges, 0..4).is_err());
    }

    #[test]
    fn a_draw_scales_the_feature_speeds() {
        let b = base();
        let d = Draw {
            speed_factor: 0.5,
            ..Draw::of(&b)
        };
        let s = d.apply(&b);
        assert_eq!(s.speeds.infill_mm_s, 0.5 * b.speeds.infill_mm_s);
        assert_eq!(s.travel_speed_mm_s, b.travel_speed_mm_s);
        assert_eq!(Draw::of(&b).apply(&b), b);
    }
}
