//! OpenSCAD's language as the generated files need it: names that may be
//! modules and variables (identifiers, not keywords, built-ins or the library's
//! `morphwatt_` namespace), numbers that round-trip, and string literals that no
//! text can end early.

use crate::{Error, Result};
use std::fmt::Write as _;

/// OpenSCAD's reserved words (2021.01), which cannot name a module or variable.
const KEYWORDS: [&str; 16] = [
    "module",
    "function",
    "if",
    "else",
    "for",
    "let",
    "assert",
    "echo",
    "each",
    "true",
    "false",
    "undef",
    "include",
    "use",
    "intersection_for",
    "assign",
];

/// OpenSCAD's built-in modules and functions (2021.01). A generated module
/// with one of these names would shadow it in every design that `use`s the
/// file (and `import` would call itself), so they are refused as names.
const BUILTINS: [&str; 80] = [
    // modules
    "cube",
    "sphere",
    "cylinder",
    "polyhedron",
    "square",
    "circle",
    "polygon",
    "text",
    "import",
    "surface",
    "projection",
    "linear_extrude",
    "rotate_extrude",
    "translate",
    "rotate",
    "scale",
    "resize",
    "mirror",
    "multmatrix",
    "color",
    "offset",
    "hull",
    "minkowski",
    "union",
    "difference",
    "intersection",
    "render",
    "children",
    "group",
    "parent_module",
    "import_stl",
    "import_off",
    "import_dxf",
    "dxf_linear_extrude",
    "dxf_rotate_extrude",
    // functions
    "abs",
    "sign",
    "sin",
    "cos",
    "tan",
    "acos",
    "asin",
    "atan",
    "atan2",
    "floor",
    "round",
    "ceil",
    "ln",
    "len",
    "log",
    "pow",
    "sqrt",
    "exp",
    "min",
    "max",
    "norm",
    "cross",
    "concat",
    "lookup",
    "str",
    "chr",
    "ord",
    "search",
    "version",
    "version_num",
    "rands",
    "is_undef",
    "is_bool",
    "is_num",
    "is_string",
    "is_list",
    "is_function",
    "dxf_dim",
    "dxf_cross",
    "roof",
    "fill",
    "textmetrics",
    "fontmetrics",
    "object",
    "has_key",
];

/// The prefix of `plugins/openscad/morphwatt.scad`'s own modules and
/// functions, refused as a generated name so the two cannot clash.
const LIBRARY_PREFIX: &str = "morphwatt_";

/// Whether `name` is a keyword, a built-in or in the library's namespace.
fn reserved(name: &str) -> Option<&'static str> {
    if KEYWORDS.contains(&name) {
        Some("it is an OpenSCAD keyword")
    } else if BUILTINS.contains(&name) {
        Some("it is an OpenSCAD built-in module or function, which it would shadow")
    } else if name.starts_with(LIBRARY_PREFIX) {
        Some("names starting with morphwatt_ belong to plugins/openscad/morphwatt.scad")
    } else {
        None
    }
}

/// An OpenSCAD value, as a generated variable holds it.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// `undef` (an absent parameter: no preset when angles were given).
    Undef,
    /// `true` / `false`.
    Bool(bool),
    /// A number; must be finite.
    Num(f64),
    /// An integer (a count).
    Int(i64),
    /// A string; any text (escaped when written).
    Str(String),
    /// A list `[a, b, ...]`.
    List(Vec<Value>),
}

impl Value {
    /// A list of numbers.
    pub fn nums(v: &[f64]) -> Value {
        Value::List(v.iter().map(|&x| Value::Num(x)).collect())
    }

    /// A list of strings.
    pub fn strs<S: AsRef<str>>(v: &[S]) -> Value {
        Value::List(
            v.iter()
                .map(|s| Value::Str(s.as_ref().to_string()))
                .collect(),
        )
    }

    /// The value as OpenSCAD source text.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a NaN or infinite number (OpenSCAD has no
    /// literal for them), naming `what`.
    pub fn to_scad(&self, what: &str) -> Result<String> {
        Ok(match self {
            Value::Undef => "undef".to_string(),
            Value::Bool(b) => b.to_string(),
            Value::Num(x) => number(*x, what)?,
            Value::Int(i) => i.to_string(),
            Value::Str(s) => string_literal(s),
            Value::List(v) => {
                let items: Result<Vec<String>> = v.iter().map(|x| x.to_scad(what)).collect();
                format!("[{}]", items?.join(", "))
            }
        })
    }
}

/// A number as an OpenSCAD literal that reads back to the same `f64`: Rust's
/// shortest round-trip form (`0.1`, `1e-7`, `1e16`, `-2.5`), which is valid
/// OpenSCAD number syntax.
///
/// # Errors
/// [`Error::InvalidArgument`] for NaN or an infinity, naming `what`.
pub fn number(x: f64, what: &str) -> Result<String> {
    if !x.is_finite() {
        return Err(Error::InvalidArgument(format!(
            "{what} = {x} cannot be written to OpenSCAD: numbers must be finite"
        )));
    }
    Ok(format!("{x:?}"))
}

/// `s` as an OpenSCAD string literal, quotes included. `"` and `\` are
/// escaped; newline, carriage return and tab become `\n`, `\r`, `\t`; other
/// control characters become `\xHH` (OpenSCAD silently drops a raw newline in a
/// string). NUL, which OpenSCAD strings cannot hold, becomes U+FFFD. Other
/// characters are written as UTF-8, which OpenSCAD reads.
pub fn string_literal(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\0' => out.push('\u{FFFD}'),
            c if (c as u32) < 0x20 || c as u32 == 0x7f => {
                let _ = write!(out, "\\x{:02x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Check that `name` can name the generated module and its variables: ASCII
/// letters, digits and `_`, not starting with a digit, not an OpenSCAD
/// keyword, at most 64 characters (it is also the stem of the file names).
///
/// # Errors
/// [`Error::InvalidSetting`] naming `name`, saying which rule it breaks.
pub fn check_name(name: &str) -> Result<()> {
    let bad = |why: &str| {
        Err(Error::setting(
            "name",
            format!("name {name:?} cannot name an OpenSCAD module: {why}"),
        ))
    };
    if name.is_empty() {
        return bad("it is empty");
    }
    if name.len() > 64 {
        return bad("it is longer than 64 characters");
    }
    if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return bad("use only ASCII letters, digits and _");
    }
    if name.as_bytes()[0].is_ascii_digit() {
        return bad("it starts with a digit");
    }
    if let Some(why) = reserved(name) {
        return bad(why);
    }
    Ok(())
}

/// A valid module name made from a file stem: characters other than ASCII
/// letters, digits and `_` become `_`, a leading digit or a keyword gets a
/// `part_` prefix, an empty stem gives `part`, and it is cut to 64 characters.
pub fn name_from_stem(stem: &str) -> String {
    let mut n: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if n.is_empty() {
        return "part".to_string();
    }
    if n.as_bytes()[0].is_ascii_digit() || reserved(&n).is_some() {
        n.insert_str(0, "part_");
    }
    n.truncate(64);
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_are_escaped_so_no_text_ends_the_literal() {
        assert_eq!(string_literal("power"), "\"power\"");
        assert_eq!(string_literal("a\"b"), "\"a\\\"b\"");
        assert_eq!(string_literal("a\\"), "\"a\\\\\"");
        assert_eq!(string_literal("a\nb\r\tc"), "\"a\\nb\\r\\tc\"");
        assert_eq!(string_literal("\u{1}\u{7f}"), "\"\\x01\\x7f\"");
        assert_eq!(string_literal("a\0b"), "\"a\u{FFFD}b\"");
        assert_eq!(string_literal("é😀"), "\"é😀\"");
        // A trailing backslash must not escape the closing quote: after the
        // opening quote, quotes only appear escaped, and the last one is bare.
        let s = string_literal("x\\\"); cube(100); //\n");
        let inner = &s[1..s.len() - 1];
        let mut chars = inner.chars();
        while let Some(c) = chars.next() {
            assert!(c != '"' && c != '\n', "unescaped {c:?} in {s}");
            if c == '\\' {
                assert!(chars.next().is_some(), "dangling backslash in {s}");
            }
        }
        assert!(s.ends_with("//\\n\""));
    }

    #[test]
    fn numbers_round_trip_and_non_finite_is_an_error() {
        for x in [0.0, -0.0, 0.1, 1e-7, 1e16, -2.5, 123.0, f64::MAX, 5e-324] {
            let t = number(x, "x").unwrap();
            assert_eq!(t.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{t}");
            assert!(!t.contains("inf") && !t.contains("NaN"));
        }
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = number(x, "hand_t").unwrap_err().to_string();
            assert!(e.contains("hand_t") && e.contains("finite"), "{e}");
        }
        let v = Value::List(vec![Value::Num(1.0), Value::Num(f64::NAN)]);
        assert!(v.to_scad("hand_angles_deg").is_err());
        assert_eq!(
            Value::List(vec![Value::Undef, Value::Bool(true), Value::strs(&["a"])])
                .to_scad("v")
                .unwrap(),
            "[undef, true, [\"a\"]]"
        );
    }

    #[test]
    fn names_are_identifiers() {
        for ok in ["hand", "hand_power", "_x", "H2"] {
            check_name(ok).unwrap();
        }
        for bad in [
            "", "2hand", "hand-1", "ha nd", "module", "if", "x\"y", "é", "$fn",
        ] {
            assert!(check_name(bad).is_err(), "{bad:?} accepted");
        }
        assert!(check_name(&"a".repeat(65)).is_err());
        assert_eq!(name_from_stem("hand_webxr_right"), "hand_webxr_right");
        assert_eq!(name_from_stem("my hand.v2"), "my_hand_v2");
        assert_eq!(name_from_stem("3d-hand"), "part_3d_hand");
        assert_eq!(name_from_stem("module"), "part_module");
        // Built-ins would shadow OpenSCAD's own (`import` would recurse), and
        // the library's prefix is its own.
        for b in [
            "import",
            "cube",
            "children",
            "render",
            "translate",
            "len",
            "morphwatt_part",
        ] {
            assert!(check_name(b).is_err(), "{b:?} accepted");
            assert_eq!(name_from_stem(b), format!("part_{b}"));
        }
        assert!(check_name("cube2").is_ok());
        assert_eq!(name_from_stem(""), "part");
        for s in ["x y", "1", "use", "ü", &"b".repeat(80)] {
            check_name(&name_from_stem(s)).unwrap();
        }
    }
}
