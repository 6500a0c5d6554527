//! Cura's definition files as the CuraEngine backend ([`super::cura`])
//! reads them: where Cura's definitions directory is, the search path
//! CuraEngine is given, and a definition's start and end G-code with Cura's
//! placeholders filled in.
//!
//! A definition (`NAME.def.json`) holds `overrides` of the settings of the
//! definition it `inherits` (by id: `ID.def.json` on the search path), down
//! to `fdmprinter.def.json`, whose `settings` tree holds every setting and
//! its `default_value`. Cura's front end, not CuraEngine, replaces the
//! placeholders of the start and end G-code (`{machine_depth}`,
//! `{material_print_temperature_layer_0}`, `{speed_travel, 0}`) with the
//! settings' values; CuraEngine writes them as they are (`G1 Y{machine_depth}`,
//! which no firmware reads), so the backend fills them in and passes the
//! G-code itself. A value is the one passed to CuraEngine, else the
//! definition chain's `default_value` (the nearest override first), and the
//! aliases Cura's front end adds: `print_temperature`, `print_bed_temperature`,
//! `travel_speed`, `initial_extruder_nr` (0). A placeholder with no value (the
//! front end's `{print_time}`, `{date}`, ...) is left as it is. An override
//! given only as a formula (`"value"`; 14 of Cura 4.13's start and end
//! G-codes) is not evaluated: the inherited `default_value` stands.

use crate::error::{Error, Location, Result};
use std::collections::HashMap;
use std::io;
use std::path::{Path, PathBuf};

/// Cura's generic printer definition, the root of every other.
pub const FDMPRINTER: &str = "fdmprinter.def.json";

/// The environment variable naming Cura's definitions directory (the folder
/// that holds `fdmprinter.def.json`).
pub const CURA_DEFINITIONS_ENV: &str = "MORPHWATT_CURA_DEFS";

/// Where Debian's `cura` package installs Cura's definitions.
pub const CURA_SYSTEM_DEFINITIONS: &str = "/usr/share/cura/resources/definitions";

/// Most definitions a chain may hold (Cura's deepest is 4); more is a loop.
const MAX_CHAIN: usize = 32;

/// Largest definition file read, bytes (`fdmprinter.def.json` is 0.3 MB).
const MAX_DEFINITION_BYTES: u64 = 16 << 20;

/// How to get Cura's definitions, for the error of missing ones.
const INSTALL_DEFINITIONS: &str = "Cura's definitions come with Cura (Debian: \
     `apt-get install cura`; or unpacked without installing it: `apt-get download cura \
     && dpkg-deb -x cura_*.deb DIR`, then \
     MORPHWATT_CURA_DEFS=DIR/usr/share/cura/resources/definitions)";

/// A missing file `path`: an [`Error::Io`] of kind `NotFound` with `why`.
fn not_found(path: PathBuf, why: String) -> Error {
    Error::Io {
        path,
        source: io::Error::new(io::ErrorKind::NotFound, why),
    }
}

/// Cura's definitions directory: `named` when given, else
/// `$MORPHWATT_CURA_DEFS` when set (and not empty), else
/// [`CURA_SYSTEM_DEFINITIONS`] when it holds [`FDMPRINTER`]; `None` when
/// none of them is set or there.
///
/// # Errors
/// [`Error::Io`] naming the missing `fdmprinter.def.json` when a named
/// directory (the argument or the variable) does not hold it.
pub(super) fn definitions_dir(named: Option<&Path>) -> Result<Option<PathBuf>> {
    let named = match named {
        Some(d) => Some((d.to_path_buf(), "named")),
        None => std::env::var_os(CURA_DEFINITIONS_ENV)
            .filter(|v| !v.is_empty())
            .map(|v| (PathBuf::from(v), "from $MORPHWATT_CURA_DEFS")),
    };
    match named {
        Some((dir, how)) => {
            let root = dir.join(FDMPRINTER);
            if root.is_file() {
                Ok(Some(dir))
            } else {
                Err(not_found(
                    root,
                    format!(
                        "not found: the Cura definitions directory ({how}) has no \
                         {FDMPRINTER}; {INSTALL_DEFINITIONS}"
                    ),
                ))
            }
        }
        None => {
            let dir = PathBuf::from(CURA_SYSTEM_DEFINITIONS);
            Ok(dir.join(FDMPRINTER).is_file().then_some(dir))
        }
    }
}

/// The definition CuraEngine is given (`named`, else `fdmprinter.def.json`
/// of `dir`) and its search path: the definition's directory, `dir`, and the
/// `extruders` directory beside each, those that exist, each once.
///
/// # Errors
/// [`Error::Io`] naming a named definition that is no file, or naming
/// `fdmprinter.def.json` when no definition is named and `dir` is `None`
/// (with how to get Cura's definitions).
pub(super) fn definition_and_search(
    named: Option<&Path>,
    dir: Option<&Path>,
) -> Result<(PathBuf, Vec<PathBuf>)> {
    let definition = match (named, dir) {
        (Some(d), _) if d.is_file() => d.to_path_buf(),
        (Some(d), _) => {
            return Err(not_found(
                d.to_path_buf(),
                "not found: no Cura definition (.def.json) file there".into(),
            ))
        }
        (None, Some(dir)) => dir.join(FDMPRINTER),
        (None, None) => {
            return Err(not_found(
                Path::new(CURA_SYSTEM_DEFINITIONS).join(FDMPRINTER),
                format!(
                    "not found: CuraEngine needs Cura's definitions ($MORPHWATT_CURA_DEFS is \
                     not set, and Debian's `cura` package puts them here); \
                     {INSTALL_DEFINITIONS}; or name a printer definition"
                ),
            ))
        }
    };
    let mut search = Vec::new();
    let own = definition.parent().map(Path::to_path_buf);
    for d in own.iter().map(PathBuf::as_path).chain(dir) {
        for p in [d.to_path_buf(), d.join("../extruders")] {
            if p.is_dir() && !search.contains(&p) {
                search.push(p);
            }
        }
    }
    Ok((definition, search))
}

/// One definition file, parsed.
fn read_json(path: &Path) -> Result<serde_json::Value> {
    let text = crate::file::read_text(path, MAX_DEFINITION_BYTES, "Cura definition")?;
    serde_json::from_str(&text).map_err(|e| {
        Error::parse(
            &path.display().to_string(),
            if e.line() > 0 {
                Location::Line(e.line())
            } else {
                Location::Whole
            },
            format!("not a Cura definition (JSON): {e}"),
        )
    })
}

/// The `default_value` of every setting the chain from `definition` up
/// gives: the nearest definition's override first, then the settings tree
/// of the root (`fdmprinter`). Values as text: strings as they are, other
/// JSON values as JSON writes them.
///
/// # Errors
/// [`Error::Io`] or [`Error::Parse`] for a file of the chain;
/// [`Error::Io`] naming a definition it inherits that is on no directory of
/// `search`; [`Error::InvalidArgument`] for a chain longer than
/// [`MAX_CHAIN`] (a loop).
pub(super) fn chain_defaults(
    definition: &Path,
    search: &[PathBuf],
) -> Result<HashMap<String, String>> {
    let mut values = HashMap::new();
    let mut path = definition.to_path_buf();
    for _ in 0..MAX_CHAIN {
        let def = read_json(&path)?;
        if let Some(o) = def.get("overrides").and_then(|o| o.as_object()) {
            for (k, v) in o {
                if let Some(d) = v.get("default_value") {
                    values.entry(k.clone()).or_insert_with(|| text_of(d));
                }
            }
        }
        if let Some(tree) = def.get("settings") {
            tree_defaults(tree, &mut values);
        }
        let Some(parent) = def.get("inherits").and_then(|i| i.as_str()) else {
            return Ok(values);
        };
        let file = format!("{parent}.def.json");
        path = search
            .iter()
            .map(|d| d.join(&file))
            .find(|p| p.is_file())
            .ok_or_else(|| {
                not_found(
                    PathBuf::from(&file),
                    format!(
                        "not found: {} inherits `{parent}`, which is in none of {}",
                        path.display(),
                        search
                            .iter()
                            .map(|d| d.display().to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })?;
    }
    Err(Error::InvalidArgument(format!(
        "{}: more than {MAX_CHAIN} definitions inherit one from another (a loop?)",
        definition.display()
    )))
}

/// The `default_value`s of a `settings` tree (and its `children`), those
/// not in `values` yet.
fn tree_defaults(tree: &serde_json::Value, values: &mut HashMap<String, String>) {
    let Some(obj) = tree.as_object() else { return };
    for (k, v) in obj {
        if let Some(d) = v.get("default_value") {
            values.entry(k.clone()).or_insert_with(|| text_of(d));
        }
        if let Some(c) = v.get("children") {
            tree_defaults(c, values);
        }
    }
}

/// A JSON value as Cura writes it into G-code: a string as it is, anything
/// else as JSON.
fn text_of(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// `gcode` with each `{key}` or `{key, extruder}` Cura knows replaced by
/// `value(key)` (see the module doc); others left as they are.
pub(super) fn fill_placeholders(gcode: &str, value: &dyn Fn(&str) -> Option<String>) -> String {
    let mut out = String::with_capacity(gcode.len());
    let mut rest = gcode;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        let Some(close) = after.find('}') else {
            out.push_str(&rest[open..]);
            return out;
        };
        let inner = &after[..close];
        let key = inner.split(',').next().unwrap_or("").trim();
        let is_key = !key.is_empty() && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        match is_key.then(|| value(key)).flatten() {
            Some(v) => out.push_str(&v),
            None => {
                out.push('{');
                out.push_str(inner);
                out.push('}');
            }
        }
        rest = &after[close + 1..];
    }
    out.push_str(rest);
    out
}

/// The start and end G-code (`machine_start_gcode`, `machine_end_gcode`)
/// of `definition`'s chain with the placeholders filled in from `passed`
/// (the settings given to CuraEngine), then the chain's defaults.
///
/// # Errors
/// As [`chain_defaults`].
pub(super) fn start_end_gcode(
    definition: &Path,
    search: &[PathBuf],
    passed: &[(&'static str, String)],
) -> Result<[(&'static str, String); 2]> {
    let defaults = chain_defaults(definition, search)?;
    let value = |key: &str| -> Option<String> {
        let key = match key {
            "print_temperature" => "material_print_temperature",
            "print_bed_temperature" => "material_bed_temperature",
            "travel_speed" => "speed_travel",
            "initial_extruder_nr" => return Some("0".into()),
            k => k,
        };
        passed
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| v.clone())
            .or_else(|| defaults.get(key).cloned())
    };
    let gcode = |key: &'static str| {
        let text = defaults.get(key).cloned().unwrap_or_default();
        (key, fill_placeholders(&text, &value))
    };
    Ok([gcode("machine_start_gcode"), gcode("machine_end_gcode")])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_are_filled_and_unknown_ones_kept() {
        let value = |k: &str| match k {
            "machine_depth" => Some("210".to_string()),
            "speed_travel" => Some("130".to_string()),
            _ => None,
        };
        assert_eq!(
            fill_placeholders(
                "G1 X0 Y{machine_depth} F{speed_travel, 0}\n;{date} {",
                &value
            ),
            "G1 X0 Y210 F130\n;{date} {"
        );
        assert_eq!(
            fill_placeholders("{ not a key }{}", &value),
            "{ not a key }{}"
        );
    }
}
