//! The committed header must equal what cbindgen generates from the source, and
//! its version constant must match Cargo.toml's ABI constant.
//! Regenerate with: MORPHWATT_BLESS=1 cargo test --test it ffi::header

use std::path::Path;

fn generate() -> String {
    let crate_dir = env!("CARGO_MANIFEST_DIR");
    let config = cbindgen::Config::from_file(Path::new(crate_dir).join("cbindgen.toml"))
        .expect("cbindgen.toml");
    let mut out = Vec::new();
    cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut out);
    String::from_utf8(out).expect("header is UTF-8")
}

#[test]
fn committed_header_matches_the_source() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("include/morphwatt.h");
    let fresh = generate();
    if std::env::var_os("MORPHWATT_BLESS").is_some() {
        std::fs::write(&path, &fresh).expect("write header");
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == fresh,
        "include/morphwatt.h is out of date with src/ffi: run `MORPHWATT_BLESS=1 cargo test --test it ffi::header` and commit it"
    );
}

#[test]
fn header_abi_constant_matches_the_library() {
    let text = generate();
    let want = format!("#define MW_ABI_VERSION {}", morphwatt::ffi::MW_ABI_VERSION);
    assert!(text.contains(&want), "header lacks `{want}`");
    assert_eq!(
        morphwatt::ffi::mw_abi_version(),
        morphwatt::ffi::MW_ABI_VERSION
    );
}

#[test]
fn every_exported_item_is_documented() {
    // A declaration without a comment just above it is an undocumented item.
    let text = generate();
    let lines: Vec<&str> = text.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        let decl = l.starts_with("MwStatus mw_")
            || l.starts_with("void mw_")
            || l.starts_with("const char *mw_")
            || l.starts_with("uint32_t mw_")
            || l.starts_with("#define MW_")
            || l.starts_with("typedef struct");
        if decl && !l.starts_with("#define MW_MUST_USE") {
            let prev = lines[..i]
                .iter()
                .rev()
                .find(|p| !p.trim().is_empty())
                .copied()
                .unwrap_or("");
            let prev_is_attr = prev.starts_with("MW_MUST_USE");
            let doc = if prev_is_attr {
                lines[..i]
                    .iter()
                    .rev()
                    .skip(1)
                    .find(|p| !p.trim().is_empty())
                    .copied()
                    .unwrap_or("")
            } else {
                prev
            };
            assert!(
                doc.trim_start().starts_with("//"),
                "undocumented in header: `{l}`"
            );
        }
    }
}

/// Every name the header defines carries the ABI's prefix (`MW_`, `Mw`, `mw_`,
/// or the include guard): core constants must not leak into C's namespace.
#[test]
fn header_names_are_prefixed() {
    let h = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/include/morphwatt.h"))
        .unwrap();
    let mut bad = Vec::new();
    for line in h.lines() {
        let t = line.trim_start();
        let name = if let Some(rest) = t.strip_prefix("#define ") {
            rest.split_whitespace().next()
        } else if let Some(rest) = t.strip_prefix("typedef struct ") {
            rest.split_whitespace().next()
        } else {
            None
        };
        if let Some(n) = name {
            let ok = n.starts_with("MW_") || n.starts_with("Mw") || n.starts_with("MORPHWATT_H");
            if !ok {
                bad.push(n.to_string());
            }
        }
    }
    assert!(bad.is_empty(), "unprefixed names in morphwatt.h: {bad:?}");
}
