//! `energy::slicer_config`: a partial PrusaSlicer file gives the settings
//! PrusaSlicer itself resolves from it (`prusa-slicer --load partial.ini
//! --save full.ini`: the full file must map to the same settings), the
//! percentages as PrusaSlicer's documentation defines them, OrcaSlicer's
//! names, and errors that name the file, the line and the key.

use morphwatt::energy::material;
use morphwatt::energy::model::PrintSettings;
use morphwatt::energy::slicer_config::SlicerConfig;
use morphwatt::slice::infill::Pattern;
use morphwatt::Error;

fn settings(text: &str) -> (PrintSettings, Vec<String>) {
    let m = material::resolve("pla").unwrap();
    let mut s = PrintSettings::for_material(&m);
    let notes = SlicerConfig::parse(text, "t.ini")
        .unwrap()
        .apply(&mut s)
        .unwrap();
    (s, notes)
}

#[test]
fn a_partial_file_maps_as_prusaslicer_resolves_it() {
    let dir = tempfile::tempdir().unwrap();
    let partial = dir.path().join("partial.ini");
    let text = "layer_height = 0.15\nperimeters = 4\nfill_density = 35%\nfill_pattern = grid\n\
                external_perimeter_speed = 70%\nsolid_infill_speed = 50%\ninfill_speed = 100\n\
                extrusion_width = 0.5\ntop_solid_layers = 5\nskirts = 2\nretract_length = 0.8\n\
                temperature = 210\nbed_temperature = 60\n";
    std::fs::write(&partial, text).unwrap();
    let full = dir.path().join("full.ini");
    crate::common::prusa_slicer([
        "--load".as_ref(),
        partial.as_os_str(),
        "--save".as_ref(),
        full.as_os_str(),
    ]);
    let (from_partial, _) = settings(text);
    let (from_full, _) = settings(&std::fs::read_to_string(&full).unwrap());
    assert_eq!(from_partial, from_full);
    // And a file with nothing in it is PrusaSlicer's defaults, saved by
    // PrusaSlicer with nothing loaded (but for the filament's temperatures,
    // which an empty file leaves to the material: PrusaSlicer's 200 C is no
    // filament's).
    let empty = dir.path().join("empty.ini");
    crate::common::prusa_slicer(["--save".as_ref(), empty.as_os_str()]);
    let (none, _) = settings("");
    let (mut defaults, _) = settings(&std::fs::read_to_string(&empty).unwrap());
    assert!((defaults.nozzle_temp_k - 473.15).abs() < 1e-9);
    defaults.nozzle_temp_k = none.nozzle_temp_k;
    assert_eq!(none, defaults);
    // PrusaSlicer's documented values for what the partial file set.
    let s = from_partial;
    assert_eq!(s.layer_height_mm, 0.15);
    assert_eq!(s.infill.perimeters, 4);
    assert!((s.infill.density - 0.35).abs() < 1e-12);
    assert_eq!(s.infill.pattern, Pattern::Grid);
    // external_perimeter_speed: % of perimeter_speed (default 60).
    assert!((s.speeds.external_perimeter_mm_s - 42.0).abs() < 1e-9);
    // solid_infill_speed: % of infill_speed; top_solid_infill_speed (15,
    // absolute by default) stays.
    assert!((s.speeds.solid_infill_mm_s - 50.0).abs() < 1e-9);
    assert_eq!(s.speeds.top_solid_infill_mm_s, 15.0);
    assert_eq!(s.infill.line_width, 0.5);
    assert_eq!(s.shells.top_layers, 5);
    assert_eq!(s.skirt.loops, 2);
    assert_eq!(s.retraction.length_mm, 0.8);
    assert!((s.nozzle_temp_k - 483.15).abs() < 1e-9);
    assert_eq!(s.bed_temp_k, Some(333.15));
}

#[test]
fn percentages_auto_widths_lists_and_orca_names() {
    // Widths in % are of the layer height; 0 is 1.125 x the nozzle.
    let (s, _) = settings("layer_height = 0.2\nextrusion_width = 225%\n");
    assert!((s.infill.line_width - 0.45).abs() < 1e-12);
    let (s, _) = settings("nozzle_diameter = 0.6,0.6\nextrusion_width = 0\n");
    assert!((s.infill.line_width - 0.675).abs() < 1e-12);
    // infill_anchor in % is of the infill width (0.45 at the defaults).
    let (s, _) = settings("infill_anchor = 200%\ninfill_anchor_max = 12\n");
    assert!((s.anchors.length_mm - 0.9).abs() < 1e-12);
    assert_eq!(s.anchors.max_mm, 12.0);
    // cooling = 0 turns the slowdown off.
    let (s, _) = settings("cooling = 0\n");
    assert_eq!(s.cooling.slowdown_below_s, 0.0);
    // Supports: PrusaSlicer's threshold is from the horizontal.
    let (s, _) = settings("support_material = 1\nsupport_material_threshold = 55\n");
    assert!((s.supports.unwrap().threshold_deg - 35.0).abs() < 1e-12);
    // OrcaSlicer's names of the same settings.
    let (a, _) = settings("sparse_infill_density = 35%\nwall_loops = 4\nouter_wall_speed = 25\n");
    let (b, _) = settings("fill_density = 35%\nperimeters = 4\nexternal_perimeter_speed = 25\n");
    assert_eq!(a, b);
    // A pattern the model does not draw is said.
    let (_, notes) = settings("fill_pattern = gyroid\n");
    assert!(
        notes
            .iter()
            .any(|n| n.contains("t.ini:1") && n.contains("gyroid")),
        "{notes:?}"
    );
    // An ignored setting that differs from the default is named with its
    // line; one at its default is not.
    let (_, notes) = settings("ironing = 0\nthin_walls = 0\n");
    assert!(
        notes.iter().any(|n| n.contains("thin_walls (line 2)")),
        "{notes:?}"
    );
    assert!(!notes.iter().any(|n| n.contains("ironing")), "{notes:?}");
}

#[test]
fn bad_files_name_the_line_and_the_key() {
    let parse_line = |text: &str| match SlicerConfig::parse(text, "bad.ini") {
        Err(Error::Parse { .. }) => {
            let e = SlicerConfig::parse(text, "bad.ini")
                .unwrap_err()
                .to_string();
            assert!(e.contains("bad.ini"), "{e}");
            e
        }
        other => panic!("{text:?}: {other:?}"),
    };
    let e = parse_line("perimeters = 3\nlayer_heigth = 0.2\n");
    assert!(e.contains("line 2") && e.contains("layer_height"), "{e}");
    let e = parse_line("# ok\nnot a setting\n");
    assert!(e.contains("line 2"), "{e}");
    // A value the model reads that is not a number: the line and the key.
    let m = material::resolve("pla").unwrap();
    let mut s = PrintSettings::for_material(&m);
    let e = SlicerConfig::parse("\n\nperimeters = three\n", "bad.ini")
        .unwrap()
        .apply(&mut s)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.ini") && e.contains("line 3") && e.contains("perimeters"),
        "{e}"
    );
    // A missing file names itself.
    let e = SlicerConfig::read(std::path::Path::new("/nonexistent/p.ini")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/p.ini"), "{e}");
}
