//! A real slicer instead of the mesh model: a slicer's command line slices
//! the mesh with the print settings, and the G-code estimate
//! ([`super::gcode`]: the firmware-style planner and the printer's power
//! model) times and prices the G-code it wrote. The number is that of the
//! exact G-code a user would print.
//!
//! Two slicers, one module each for what it is given and how it is run:
//!
//! * [`prusa`]: PrusaSlicer's command line, the settings written as a
//!   PrusaSlicer configuration loaded after the user's own file;
//! * [`cura`]: CuraEngine's command line, the settings passed as Cura
//!   settings (`-s key=value`) over a Cura definition (`.def.json`).
//!
//! What both share, here: the settings are checked first
//! ([`PrintSettings::validate`]) and a part that fits the printer's build
//! volume in no orientation is refused before the slicer runs
//! ([`crate::energy::orient::check`]); the mesh (mm, as it lies) is saved as
//! an STL file in a scratch directory and centred on the bed; the slicer's
//! executable is looked up as `execvp` looks it up, and a missing one is an
//! [`Error::Io`] naming it and how to install it, a slicer that fails (its
//! exit status) or writes no G-code an [`Error::Io`] naming it with the end
//! of its output; and the G-code is estimated with the printer's profile and
//! the material ([`estimate_file`]), then removed unless it is to be kept.

pub mod cura;
mod cura_definition;
pub mod prusa;

pub use cura::{cura_settings, estimate_cura, slice_cura, CuraEngine};
pub use prusa::{estimate_prusa, prusa_ini, slice_prusa, PrusaSlicer};

use super::gcode::{estimate_file, GcodeEstimate, GcodeOptions};
use super::material::{Material, ZERO_CELSIUS_K};
use super::model::PrintSettings;
use super::printer::Printer;
use crate::error::{Error, Result};
use crate::mesh::{Format, Mesh};
use std::io;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A real slicer and how to run it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RealSlicer {
    /// PrusaSlicer's command line.
    Prusa(PrusaSlicer),
    /// CuraEngine's command line.
    Cura(CuraEngine),
}

impl RealSlicer {
    /// The executable it runs (a path, or a name looked up on the PATH).
    pub fn executable(&self) -> &Path {
        match self {
            RealSlicer::Prusa(p) => &p.executable,
            RealSlicer::Cura(c) => &c.executable,
        }
    }

    /// Its short name: `"prusa"` or `"cura"`.
    pub fn name(&self) -> &'static str {
        match self {
            RealSlicer::Prusa(_) => "prusa",
            RealSlicer::Cura(_) => "cura",
        }
    }
}

/// Slice `mesh` (mm, as it lies) with `slicer` at `settings` on `printer`,
/// centred on the bed, into the G-code file `gcode` ([`slice_prusa`],
/// [`slice_cura`]).
///
/// # Errors
/// As the slicer's function.
pub fn slice(
    mesh: &Mesh,
    settings: &PrintSettings,
    material: &Material,
    printer: &Printer,
    slicer: &RealSlicer,
    gcode: &Path,
) -> Result<()> {
    match slicer {
        RealSlicer::Prusa(p) => slice_prusa(mesh, settings, material, printer, p, gcode),
        RealSlicer::Cura(c) => slice_cura(mesh, settings, material, printer, c, gcode),
    }
}

/// Slice `mesh` with `slicer` ([`slice()`]) and estimate the G-code
/// ([`estimate_file`] with `printer`, `material` and `settings.ambient_k`).
/// The G-code is kept at `keep` when given, else written to a scratch file
/// and removed.
///
/// # Errors
/// As [`slice()`] and [`estimate_file`]; the settings are checked first
/// ([`PrintSettings::validate`], [`crate::slice::infill::InfillSettings::validate`]),
/// then the build volume ([`crate::energy::orient::check`]).
pub fn estimate(
    mesh: &Mesh,
    material: &Material,
    printer: &Printer,
    settings: &PrintSettings,
    slicer: &RealSlicer,
    keep: Option<&Path>,
) -> Result<GcodeEstimate> {
    settings.validate(material)?;
    settings.infill.validate()?;
    // The build volume, as the model checks it: a part that fits in no
    // orientation is refused before the slicer runs.
    crate::energy::orient::check(mesh, printer)?;
    let scratch = scratch_dir()?;
    let gcode = match keep {
        Some(p) => p.to_path_buf(),
        None => scratch.path().join("part.gcode"),
    };
    slice(mesh, settings, material, printer, slicer, &gcode)?;
    let opts = GcodeOptions::new(printer.clone(), material.clone(), settings.ambient_k);
    estimate_file(&gcode, &opts)
}

/// A scratch directory, removed when dropped.
fn scratch_dir() -> Result<tempfile::TempDir> {
    tempfile::tempdir().map_err(|source| Error::Io {
        path: std::env::temp_dir(),
        source,
    })
}

/// `mesh` saved as `part.stl` in the scratch directory `dir`.
fn save_stl(mesh: &Mesh, dir: &Path) -> Result<PathBuf> {
    let stl = dir.join("part.stl");
    mesh.save(&stl, Some(Format::Stl))?;
    Ok(stl)
}

/// A set-point (K) in whole degrees C (rounded), as slicers take them.
fn whole_celsius(k: f64) -> String {
    format!("{}", (k - ZERO_CELSIUS_K).round() as i64)
}

/// The bed set-point of `s`, K (the material's when `s` gives none).
fn bed_k(s: &PrintSettings, material: &Material) -> f64 {
    s.bed_temp_k.unwrap_or(material.bed_temp_k)
}

/// Whether `exe` names a file: a path (it has a directory part) that is a
/// file, or a bare name found as a file in a directory of `PATH`, as
/// `execvp` looks it up.
fn on_path_or_file(exe: &Path) -> bool {
    if exe.components().count() != 1 || exe.is_absolute() {
        return exe.is_file();
    }
    std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|d| {
            // An empty entry is the current directory, as for execvp.
            let d = if d.as_os_str().is_empty() {
                PathBuf::from(".")
            } else {
                d
            };
            d.join(exe).is_file()
        })
    })
}

/// Longest line of a program's output shown in an error, characters
/// (CuraEngine echoes its whole command line as one line).
const SHOWN_LINE_CHARS: usize = 300;

/// The last `n` non-blank lines of a program's output, each cut to
/// [`SHOWN_LINE_CHARS`], for an error message.
fn tail(bytes: &[u8], n: usize) -> String {
    let text = String::from_utf8_lossy(bytes);
    let lines: Vec<String> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| match l.char_indices().nth(SHOWN_LINE_CHARS) {
            Some((i, _)) => format!("{} ...", &l[..i]),
            None => l.to_string(),
        })
        .collect();
    if lines.is_empty() {
        return "(it printed nothing)".into();
    }
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// An [`Error::Io`] about the slicer `exe` with `message`.
fn tool_error(exe: &Path, message: String) -> Error {
    Error::Io {
        path: exe.to_path_buf(),
        source: io::Error::other(message),
    }
}

/// Run the slicer command `cmd` (of the program `exe`), which is to write
/// the G-code file `gcode`: its output (stdout, then stderr) when it exited
/// with status 0 and wrote `gcode`. A file already at `gcode` is removed
/// first, so that an old file is never taken for the slicer's.
///
/// # Errors
/// [`Error::Io`] naming `exe`: not found (with `install`, how to install
/// it), cannot be run, failed (its exit status and `shown` of its output)
/// or wrote no G-code (`shown` of its output); [`Error::Io`] naming `gcode`
/// when the old file cannot be removed.
fn run_slicer(
    mut cmd: Command,
    exe: &Path,
    install: &str,
    gcode: &Path,
    shown: fn(&[u8]) -> String,
) -> Result<Vec<u8>> {
    let not_found = || tool_error(exe, format!("not found: {install}"));
    // Looked up first: where spawning cannot report a failed exec (under
    // valgrind, posix_spawn's child just exits 127), a missing program would
    // otherwise read as a slicer that failed and printed nothing.
    if !on_path_or_file(exe) {
        return Err(not_found());
    }
    match std::fs::remove_file(gcode) {
        Err(e) if e.kind() != io::ErrorKind::NotFound => {
            return Err(Error::Io {
                path: gcode.to_path_buf(),
                source: e,
            })
        }
        _ => {}
    }
    let out = cmd.output().map_err(|e| {
        if e.kind() == io::ErrorKind::NotFound {
            not_found()
        } else {
            tool_error(exe, format!("cannot be run: {e}"))
        }
    })?;
    let mut both = out.stdout;
    both.extend_from_slice(&out.stderr);
    if !out.status.success() {
        return Err(tool_error(
            exe,
            format!(
                "failed ({}) slicing the part:\n{}",
                out.status,
                shown(&both)
            ),
        ));
    }
    if !gcode.is_file() {
        return Err(tool_error(
            exe,
            format!("wrote no G-code to {}:\n{}", gcode.display(), shown(&both)),
        ));
    }
    Ok(both)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn executables_are_looked_up_as_execvp_does() {
        // `sh` is on every PATH a test runs with.
        assert!(on_path_or_file(Path::new("sh")));
        assert!(on_path_or_file(Path::new("/bin/sh")));
        assert!(!on_path_or_file(Path::new("no-such-program-morphwatt")));
        assert!(!on_path_or_file(Path::new("/nonexistent/prusa-slicer")));
        // A directory is not a program.
        assert!(!on_path_or_file(Path::new("/tmp")));
        assert!(!on_path_or_file(Path::new("")));
    }

    #[test]
    fn the_tail_of_an_output_is_its_last_lines_each_cut_short() {
        assert_eq!(tail(b"", 3), "(it printed nothing)");
        assert_eq!(tail(b"a\n\n b\nc\nd\n", 2), "c\nd");
        let long = "x".repeat(SHOWN_LINE_CHARS + 50);
        let t = tail(long.as_bytes(), 1);
        assert_eq!(t, format!("{} ...", &long[..SHOWN_LINE_CHARS]));
        // Cut on a character boundary.
        let wide = "é".repeat(SHOWN_LINE_CHARS + 1);
        assert_eq!(
            tail(wide.as_bytes(), 1).chars().count(),
            SHOWN_LINE_CHARS + 4
        );
    }
}
