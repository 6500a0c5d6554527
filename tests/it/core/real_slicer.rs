//! `energy::real_slicer::cura`: every setting the CuraEngine backend passes
//! is one of Cura's, of the type Cura's definition gives it (a number, a
//! whole number, true / false, one of the enum's options, a list of whole
//! numbers), read
//! from Cura's own `fdmprinter.def.json` ([`cura_defs`]); a misspelt key
//! would be silently ignored by CuraEngine. With several printers,
//! materials and settings, supports and no skirt among them.

use crate::common::cura_defs;
use morphwatt::energy::material;
use morphwatt::energy::model::PrintSettings;
use morphwatt::energy::printer;
use morphwatt::energy::real_slicer::cura_settings;
use morphwatt::slice::infill::Pattern;
use morphwatt::slice::support::SupportSettings;
use std::collections::HashMap;

/// Every setting of a Cura definition's `settings` tree, by key.
fn flatten(tree: &serde_json::Value, out: &mut HashMap<String, serde_json::Value>) {
    for (k, v) in tree.as_object().unwrap() {
        out.insert(k.clone(), v.clone());
        if let Some(children) = v.get("children") {
            flatten(children, out);
        }
    }
}

#[test]
fn every_setting_the_cura_backend_passes_is_a_cura_setting_of_its_type() {
    let path = cura_defs().join("fdmprinter.def.json");
    let def: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut known = HashMap::new();
    flatten(&def["settings"], &mut known);
    assert!(
        known.len() > 500,
        "{} settings in {}",
        known.len(),
        path.display()
    );
    let mut cases = Vec::new();
    for (mat, prn) in [("pla", "mk3s"), ("tpu", "cr10"), ("petg", "corexy")] {
        let m = material::resolve(mat).unwrap();
        let p = printer::resolve(prn).unwrap();
        let mut s = PrintSettings::for_material(&m);
        cases.push((s, m.clone(), p.clone()));
        s.infill.pattern = Pattern::Trihexagon;
        s.supports = Some(SupportSettings::default());
        s.skirt.loops = 0;
        s.retraction.lift_mm = 0.4;
        cases.push((s, m, p));
    }
    let mut checked = 0;
    for (s, m, p) in &cases {
        for (k, v) in cura_settings(s, m, p) {
            let d = known
                .get(k)
                .unwrap_or_else(|| panic!("{k} is no setting of {}", path.display()));
            let ty = d["type"].as_str().unwrap();
            let ok = match ty {
                "float" => v.parse::<f64>().is_ok_and(f64::is_finite),
                "int" => v.parse::<i64>().is_ok(),
                "bool" => v == "true" || v == "false",
                "enum" => d["options"].get(&v).is_some(),
                "[int]" => {
                    v.starts_with('[')
                        && v.ends_with(']')
                        && v[1..v.len() - 1]
                            .split(',')
                            .all(|x| x.trim().parse::<i64>().is_ok())
                }
                other => panic!("{k}: type {other} not checked here"),
            };
            assert!(ok, "{k} = {v:?} is not a Cura {ty}");
            checked += 1;
        }
    }
    assert!(checked > 400, "{checked}");
}
