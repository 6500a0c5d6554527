// morphwatt.scad: OpenSCAD helpers for the parts `morphwatt scad` writes.
//
//   use <plugins/openscad/morphwatt.scad>
//   use <build/hand/hand.scad>          // written by: morphwatt scad ... --out build/hand
//   morphwatt_check(hand_info()) morphwatt_on_bed(hand_info()) hand();
//   morphwatt_ghost() hand_hull();      // the grasp space, previewed, not exported
//
// Lengths are in the units the files were written in: the mesh's units times
// the --scale given to `morphwatt scad` (mm for a metre rig with --scale 1000).
// Everything morphwatt computes (posing, the grasp-space hull, volumes) is done
// by morphwatt; this file only draws, places and checks what it wrote.
//
// Missing files: OpenSCAD (2021.01) cannot test whether a file exists. A
// missing mesh makes it print
//   WARNING: Can't open import file '<path>', import() at line N
// and draw nothing for that import. Exporting a design whose only object is
// missing fails (exit status 1: the top-level object is empty), but in a larger
// design the export succeeds without the part. Run
//   openscad --hardwarnings -o out.stl design.scad
// to make every warning, this one included, fail the export. The generated
// modules echo the file they import, its expected face count and volume, and
// the command that regenerates it, just before the import, so the warning comes
// with the fix.

// The version of this library (1).
function morphwatt_library_version() = 1;

// The value stored under `key` in a NAME_info() list, or undef.
function morphwatt_get(info, key) =
    let (hits = [for (p = info) if (is_list(p) && p[0] == key) p[1]])
    len(hits) > 0 ? hits[0] : undef;

// Check that `info` is the NAME_info() of a file written by `morphwatt scad`
// in a format this library reads, echo what it describes, and draw the
// children. Fails (assert) on anything else, e.g. a hand-edited or foreign list.
module morphwatt_check(info) {
    assert(is_list(info) && morphwatt_get(info, "format") == "morphwatt-scad",
           "morphwatt_check: expected the NAME_info() of a file written by `morphwatt scad`");
    version = morphwatt_get(info, "format_version");
    assert(version == 1,
           str("morphwatt_check: format version ", version, " is not 1: update plugins/openscad/morphwatt.scad"));
    volume = morphwatt_get(info, "volume");
    scale = morphwatt_get(info, "scale");
    assert(is_num(volume) && is_num(scale) && scale > 0,
           "morphwatt_check: the info list has no numeric volume and scale");
    echo(str("morphwatt: ", morphwatt_get(info, "file"), ": ",
             morphwatt_get(info, "faces"), " faces, volume ", volume,
             ", area ", morphwatt_get(info, "area"), ", scale ", scale,
             ", closed ", morphwatt_get(info, "closed"),
             ", preset ", morphwatt_get(info, "preset"),
             ", t ", morphwatt_get(info, "t")));
    children();
}

// Move the children so that the part described by `info` rests on z = 0;
// with center = true, also centre its bounding box on x = y = 0.
module morphwatt_on_bed(info, center = false) {
    bbox = morphwatt_get(info, "bbox");
    assert(is_list(bbox) && len(bbox) == 2, "morphwatt_on_bed: the info list has no bbox");
    lo = bbox[0];
    hi = bbox[1];
    translate(center ? [-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]] : [0, 0, -lo[2]])
        children();
}

// Draw the children as a transparent background (OpenSCAD's % modifier):
// shown in the preview, left out of renders and exports, e.g. a grasp-space
// hull around its hand.
module morphwatt_ghost() {
    %children();
}

// Import a mesh file written by morphwatt, scaled by `scale`.
// Path rule: OpenSCAD resolves a relative import() path beside the file that
// contains the import(), which is this library, not your design. Pass an
// absolute path here, or call the generated module NAME(), whose paths are
// relative to NAME.scad.
module morphwatt_part(file, scale = 1, convexity = 10) {
    assert(is_string(file) && len(file) > 0, "morphwatt_part: file must be a non-empty string");
    assert(is_num(scale) && scale > 0, str("morphwatt_part: scale ", scale, " must be a positive number"));
    echo(str("morphwatt: importing ", file, " (a WARNING \"Can't open import file\" below means it is missing)"));
    scale(scale) import(file, convexity = convexity);
}

// A mesh file (a grasp-space hull) as a transparent background: previewed,
// not exported. Same path rule as morphwatt_part().
module morphwatt_hull(file, scale = 1, convexity = 10) {
    morphwatt_ghost() morphwatt_part(file, scale, convexity);
}
