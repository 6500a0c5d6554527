//! The `--scale` option of every command that reads a mesh, one name and one
//! meaning: multiply the file's coordinates by this factor to get mm. Without
//! it a mesh is read as mm, except that a command driven by a rig whose
//! `units` names a unit (`"units": "m"`) scales mesh and rig by that unit's
//! factor and says so. A part whose size is implausible as read (under a few
//! mm, [`units::check_size`]) gets a warning naming the `--scale` that would
//! fix it.

use crate::output::{note, warn};
use morphwatt::grasp::rig::Rig;
use morphwatt::mesh::measure::Aabb;
use morphwatt::mesh::units::{self, SizeWarning};
use morphwatt::{Error, LoadOptions, Mesh, Result};
use std::path::Path;

// No `///`: see `PrintArgs`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct ScaleArgs {
    /// Multiply the mesh's coordinates by this factor to get mm (1000 for a
    /// file in metres, 25.4 in inches, 10 in centimetres). Default 1, or the
    /// factor of the rig's "units" for a command with --rig.
    #[arg(long, allow_hyphen_values = true)]
    pub scale: Option<f64>,
}

impl ScaleArgs {
    /// The factor: `--scale`, else the unit `rig` states (noted on stderr),
    /// else 1. An error for a factor that is not positive and finite.
    pub fn factor(&self, rig: Option<&Rig>) -> Result<f64> {
        if let Some(s) = self.scale {
            if !(s.is_finite() && s > 0.0) {
                return Err(Error::InvalidArgument(format!(
                    "--scale {s} must be a positive finite factor"
                )));
            }
            return Ok(s);
        }
        match rig.and_then(|r| r.unit().map(|u| (r, u))) {
            Some((r, u)) if u.mm() != 1.0 => {
                note(
                    "scale",
                    &format!(
                        "the rig '{}' says its mesh is in {}: scaling mesh and rig by {} to mm \
                         (--scale 1 keeps the file's units)",
                        r.name,
                        u.plural(),
                        u.mm()
                    ),
                );
                Ok(u.mm())
            }
            _ => Ok(1.0),
        }
    }

    /// `path` loaded (welded) and scaled by [`ScaleArgs::factor`] without a
    /// rig, and the factor.
    pub fn load(&self, path: &Path) -> Result<(Mesh, f64)> {
        let s = self.factor(None)?;
        Ok((Mesh::load(path, LoadOptions { weld: true })?.scaled(s)?, s))
    }

    /// The mesh at `path` and `rig`, both scaled by the factor (the rig's unit
    /// by default), so that everything downstream is in mm.
    pub fn load_rigged(&self, path: &Path, rig: Rig) -> Result<(Mesh, Rig, f64)> {
        let s = self.factor(Some(&rig))?;
        let m = Mesh::load(path, LoadOptions { weld: true })?.scaled(s)?;
        let rig = if s == 1.0 { rig } else { rig.scaled(s) };
        Ok((m, rig, s))
    }
}

/// A size warning about a mesh already scaled by `current`, with the
/// `--scale` that would fix it: "..., scale it by 1000 (--scale 1000)". The
/// units it suggests are those of the file (its size before `current`), and
/// the flag is the factor from the file to mm.
pub fn with_flag(w: &SizeWarning, current: f64) -> String {
    let (w, lead) = match w {
        SizeWarning::TooSmall { size, .. } if current != 1.0 => {
            let largest = size.iter().cloned().fold(0.0, f64::max) / current;
            let w = SizeWarning::TooSmall {
                size: *size,
                units: units::plausible_units(largest),
            };
            (w, format!("after --scale {}, ", units::sig(current)))
        }
        other => (other.clone(), String::new()),
    };
    let flags: Vec<String> = w
        .scales()
        .iter()
        .map(|k| format!("--scale {}", units::sig(*k)))
        .collect();
    if flags.is_empty() {
        format!("{lead}{w}")
    } else {
        format!("{lead}{w} ({})", flags.join(" or "))
    }
}

/// Warn on stderr, naming `path`, with each of an estimate's size warnings
/// (about a mesh scaled by `current`).
pub fn warn_all(path: &Path, warnings: &[SizeWarning], current: f64) {
    for w in warnings {
        warn(&format!("{}: {}", path.display(), with_flag(w, current)));
    }
}

/// Warn on stderr, naming `path`, when `mesh`'s size (mm, after the scale
/// `current`) is implausible for a print ([`units::check_size`], without a
/// bed).
pub fn warn_size(path: &Path, mesh: &Mesh, current: f64) {
    if let Some(w) = Aabb::of(mesh.positions()).and_then(|b| units::check_size(b.extent())) {
        warn(&format!("{}: {}", path.display(), with_flag(&w, current)));
    }
}
