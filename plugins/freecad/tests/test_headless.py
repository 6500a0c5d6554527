"""Headless test of the FreeCAD adapter against the morphwatt CLI.

Run inside FreeCAD (an uncaught exception in a script *file* exits 0, so use -c):

    MORPHWATT_LIB=target/release/libmorphwatt.so MORPHWATT_CLI=target/release/morphwatt \
    freecadcmd -c "__file__='plugins/freecad/tests/test_headless.py'; exec(open(__file__).read())"

Each check compares what the adapter gives inside FreeCAD with what
`morphwatt pose|grasp-space|slice|energy --json` gives on the same input (the
FreeCAD mesh, which is 32-bit, written out at full precision), plus the error
paths a user meets: bad selection, library missing, ABI mismatch. Prints
"MORPHWATT_FREECAD_TEST PASS" as its last line when every check passed, and
exits with status 1 (SystemExit) otherwise.
"""

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

_HERE = os.path.dirname(os.path.abspath(__file__))
PLUGIN = os.path.dirname(_HERE)
REPO = os.path.normpath(os.path.join(PLUGIN, "..", ".."))
sys.path.insert(0, PLUGIN)

import FreeCAD  # noqa: E402
import Mesh  # noqa: E402
import numpy as np  # noqa: E402 - FreeCAD's Python has numpy

import morphwatt as mw  # noqa: E402
import morphwatt_freecad as mwfc  # noqa: E402

HAND = os.path.join(REPO, "tests", "data", "hand_webxr_right.obj")
RIG = os.path.join(REPO, "data", "rigs", "hand_webxr_right.rig.json")
CLI = os.environ.get("MORPHWATT_CLI") or os.path.join(REPO, "target", "release", "morphwatt")

_failures = []
_checks = [0]


def check(cond, what):
    _checks[0] += 1
    if cond:
        print("MORPHWATT_FREECAD_TEST ok   %s" % what)
    else:
        print("MORPHWATT_FREECAD_TEST FAIL %s" % what)
        _failures.append(what)


def rel(a, b):
    scale = max(abs(a), abs(b))
    return 0.0 if scale == 0.0 else abs(a - b) / scale


def close(a, b, tol, what):
    check(rel(a, b) <= tol, "%s: %r vs %r (rel %.3g <= %g)" % (what, a, b, rel(a, b), tol))


def cli(*args):
    out = subprocess.run([CLI] + [str(a) for a in args], check=False, capture_output=True,
                         text=True)
    if out.returncode != 0:
        raise RuntimeError("%s %s failed (%d): %s" % (CLI, " ".join(map(str, args)),
                                                      out.returncode, out.stderr))
    return json.loads(out.stdout)


def max_dev(a, b):
    """Largest |a_i - b_i| of two flat coordinate lists of equal length."""
    return max(abs(x - y) for x, y in zip(a, b))


def expect_raises(exc_type, fn, needles, what):
    try:
        fn()
    except exc_type as e:
        text = str(e)
        missing = [n for n in needles if n not in text]
        check(not missing, "%s: %s message %r names %s" % (what, exc_type.__name__, text, needles))
        return e
    except Exception as e:  # the wrong kind: the user would see a traceback
        check(False, "%s: expected %s, got %s: %s" % (what, exc_type.__name__, type(e).__name__, e))
        return None
    check(False, "%s: expected %s, nothing raised" % (what, exc_type.__name__))
    return None


def _cube(side):
    """An axis-aligned cube [0, side]^3 (mm): 8 points, 12 outward triangles."""
    pts = [(x * side, y * side, z * side) for z in (0, 1) for y in (0, 1) for x in (0, 1)]
    tri = [(0, 2, 1), (1, 2, 3), (4, 5, 6), (5, 7, 6), (0, 1, 4), (1, 5, 4),
           (2, 6, 3), (3, 6, 7), (0, 4, 2), (2, 4, 6), (1, 3, 5), (3, 7, 5)]
    return pts, tri


def _read_gray_png_bytes(data):
    """(side, grey bytes row by row) of an 8-bit greyscale, square, non-interlaced
    PNG (the CLI's masks), undoing the five PNG row filters."""
    import struct
    import zlib
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, size = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            w, h, depth, color, _c, _f, interlace = struct.unpack(">IIBBBBB", body)
            assert (depth, color, interlace) == (8, 0, 0) and w == h, (depth, color, w, h)
            size = w
        elif kind == b"IDAT":
            idat += body
    raw, out, prev = zlib.decompress(idat), bytearray(), bytearray(size)
    for r in range(size):
        f, line = raw[r * (size + 1)], bytearray(raw[r * (size + 1) + 1:(r + 1) * (size + 1)])
        for i in range(size):
            a = line[i - 1] if i else 0
            b, c = prev[i], (prev[i - 1] if i else 0)
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        out += line
        prev = line
    return size, bytes(out)


def _read_gray_png(path):
    with open(path, "rb") as f:
        return _read_gray_png_bytes(f.read())


def sl_mask_bytes(mesh_path, layer, layer_height=2.0, n=64):
    """The grey levels of ``layer``'s n x n coverage mask of the mesh file (wrapper)."""
    with mw.Mesh.load(mesh_path) as m, mw.slice_mesh(m, layer_height) as sl:
        return sl.mask(layer, n).gray_bytes()


def _loaded_library(stem):
    """The path of a shared library this process has mapped whose name starts with
    ``stem`` (e.g. libm.so), from /proc/self/maps; None if there is none."""
    try:
        with open("/proc/self/maps") as f:
            for line in f:
                path = line.split()[-1]
                if os.path.basename(path).startswith(stem) and os.path.isfile(path):
                    return path
    except OSError:
        pass
    return None


def main():
    check(os.path.isfile(CLI), "CLI binary exists at %s (set MORPHWATT_CLI)" % CLI)
    tmp = tempfile.mkdtemp(prefix="mw_freecad_")
    try:
        run(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run(tmp):
    print("MORPHWATT_FREECAD_TEST library %s, version %s" % (mw.library().path, mw.version()))
    doc = FreeCAD.newDocument("MorphwattTest")
    hand = doc.addObject("Mesh::Feature", "Hand")
    hand.Mesh = Mesh.Mesh(HAND)
    n_points = hand.Mesh.CountPoints

    # The FreeCAD mesh (32-bit points) at full precision, for the CLI.
    hand_f32 = os.path.join(tmp, "hand_f32.obj")
    with mwfc.to_morphwatt(hand) as m:
        check(m.vertex_count == n_points and m.face_count == hand.Mesh.CountFacets,
              "FreeCAD mesh -> morphwatt keeps %d points, %d facets" % (m.vertex_count, m.face_count))
        pts = [c for p in hand.Mesh.Topology[0] for c in (p.x, p.y, p.z)]
        check(m.vertices_flat() == pts, "buffers carry FreeCAD's coordinates exactly")
        v = m.validate()
        check(v["watertight"] and v["manifold"], "the hand is closed and manifold")
        close(m.measure()["volume"], hand.Mesh.Volume, 1e-6, "volume: morphwatt vs FreeCAD")
        m.save(hand_f32)
    with mw.Mesh.load(hand_f32, keep_vertices=True) as back:
        check(back.vertices_flat() == pts, "OBJ written for the CLI round-trips exactly")

    # ---------------- pose ----------------
    with mw.Rig.load(RIG) as rig:
        check(rig.dof == 20 and len(rig.joint_names()) == 20, "webxr rig has 20 joints")
        check("power" in rig.preset_names(), "rig presets include power")
        lim = rig.limits()
        check(len(lim) == 20 and all(lo <= 0.0 <= hi for lo, hi in lim), "limits contain rest")
    for t in (1.0, 0.5):
        out = os.path.join(tmp, "cli_power_%g.obj" % t)
        # --scale 1: the CLI would scale the metre rig to mm; the macro's
        # scale=1 keeps the rig's units.
        ref = cli("pose", hand_f32, "--rig", RIG, "--preset", "power", "--t", t, "--scale", 1,
                  "--out", out, "--json")["poses"][0]
        with mw.Mesh.load(out, keep_vertices=True) as cm:
            cli_v, cli_f = cm.vertices_flat(), cm.faces_flat()
        diag = math.dist(hand.Mesh.BoundBox.getPoint(0), hand.Mesh.BoundBox.getPoint(6))
        # The wrapper in doubles: the same result as the CLI.
        with mw.Rig.load(RIG) as rig, mwfc.to_morphwatt(hand) as m, mw.Poser(m, rig) as poser:
            q = rig.preset("power", t)
            close(max(abs(a - b) for a, b in zip(q, ref["angles"])) + 1.0, 1.0, 1e-12,
                  "t=%g: preset angles equal the CLI's" % t)
            posed, rep = poser.pose(q)
            with posed:
                dev = max_dev(posed.vertices_flat(), cli_v)
                check(posed.faces_flat() == cli_f, "t=%g: posed faces equal the CLI's" % t)
                check(dev <= 1e-9 * diag, "t=%g: wrapper vertices = CLI (max dev %.3g, diag %.3g)"
                      % (t, dev, diag))
                close(rep["volume_after"], ref["volume_after"], 1e-9, "t=%g: posed volume" % t)
                close(rep["volume_before"], ref["volume_before"], 1e-9, "t=%g: rest volume" % t)
                check(rep["clamped"] == len(ref["clamped"]) and rep["iterations"] == ref["iterations"],
                      "t=%g: clamped %d and iterations %d match" % (t, rep["clamped"],
                                                                    rep["iterations"]))
        # The FreeCAD feature: the same, rounded to FreeCAD's 32-bit points.
        feat = mwfc.pose_mesh_object(doc, hand, RIG, preset="power", t=t)
        check(feat.TypeId == "Mesh::Feature" and feat.Mesh.CountPoints == n_points,
              "t=%g: pose_mesh_object adds a Mesh::Feature of %d points" % (t, n_points))
        fpts = [c for p in feat.Mesh.Topology[0] for c in (p.x, p.y, p.z)]
        dev = max_dev(fpts, cli_v)
        check(dev <= 1e-6 * diag, "t=%g: feature points = CLI to float32 (max dev %.3g)" % (t, dev))
        close(feat.Mesh.Volume, ref["volume_after"], 1e-5, "t=%g: feature volume vs CLI" % t)
        check(feat.Mesh.isSolid(), "t=%g: posed feature is a closed solid mesh" % t)
        moved = max_dev(fpts, [c for p in hand.Mesh.Topology[0] for c in (p.x, p.y, p.z)])
        check(moved > 0.01 * diag, "t=%g: the pose moved the fingers (%.3g m)" % (t, moved))

    # Joint slider ranges (degrees), including joints without limits (+-inf).
    inf = float("inf")
    for lo, hi, want in ((-inf, inf, (-180, 180)), (-0.5, inf, (-29, 180)),
                         (-inf, 1.0, (-180, 57)), (-10.0, 10.0, (-180, 180)),
                         (-0.3490658503988659, 1.6580627893946132, (-20, 95))):
        got = mwfc.slider_range_deg(lo, hi)
        check(got == want, "slider range of limits (%r, %r) rad: %s deg" % (lo, hi, got))

    # Explicit angles = the preset's angles.
    with mw.Rig.load(RIG) as rig:
        q = rig.preset("power", 1.0)
    a_mesh, _ = mwfc.pose_mesh(hand.Mesh, RIG, angles=q)
    p_mesh, _ = mwfc.pose_mesh(hand.Mesh, RIG, preset="power")
    check(a_mesh.Topology[0] == p_mesh.Topology[0], "angles=preset's angles pose the same")

    # ---------------- grasp space ----------------
    ref = cli("grasp-space", hand_f32, "--rig", RIG, "--preset", "power", "--scale", 1, "--json")
    gs = mwfc.grasp_space_objects(doc, hand, RIG, preset="power")
    s = gs["summary"]
    check(s["ellipsoids"] == len(ref["ellipsoids"]) and s["poses"] == ref["poses"],
          "grasp: %d ellipsoids over %d poses, as the CLI" % (s["ellipsoids"], s["poses"]))
    close(s["volume"], ref["volume"], 1e-9, "grasp: hull volume")
    close(s["area"], ref["area"], 1e-9, "grasp: hull area")
    check(max_dev(s["centroid"], ref["centroid"]) <= 1e-12, "grasp: hull centroid")
    check((s["hull_vertices"], s["hull_faces"]) == (ref["hull"]["vertices"], ref["hull"]["faces"]),
          "grasp: hull size %d vertices, %d faces" % (s["hull_vertices"], s["hull_faces"]))
    with mw.Rig.load(RIG) as rig, mwfc.to_morphwatt(hand) as m, \
            mw.GraspSpace(m, rig, "power") as space:
        ells = space.ellipsoids()
    worst = max(rel(e["volume"], r["volume"]) for e, r in zip(ells, ref["ellipsoids"]))
    check(worst <= 1e-9, "grasp: every ellipsoid volume = CLI (worst rel %.3g)" % worst)
    worst = max(max_dev(e["center"], r["center"]) for e, r in zip(ells, ref["ellipsoids"]))
    check(worst <= 1e-12, "grasp: every ellipsoid centre = CLI (worst %.3g m)" % worst)
    check([e["pose"] for e in ells] == [r["pose"] for r in ref["ellipsoids"]],
          "grasp: ellipsoid pose order")
    check(sum(1 for e in ells if e["bone"] == -1) == 1, "grasp: one palm ellipsoid")
    solids = gs["ellipsoids"].Shape.Solids
    check(len(solids) == len(ref["ellipsoids"]), "grasp: %d Part ellipsoid solids" % len(solids))
    worst = max(rel(sh.Volume, r["volume"]) for sh, r in zip(solids, ref["ellipsoids"]))
    check(worst <= 2e-3, "grasp: Part solid volumes = CLI volumes (OCC integration, rel %.3g)"
          % worst)
    worst = max(max_dev(list(sh.CenterOfMass), r["center"]) / max(r["semi_axes"])
                for sh, r in zip(solids, ref["ellipsoids"]))
    check(worst <= 1e-3, "grasp: Part solid centres at the ellipsoid centres (rel %.3g)" % worst)
    close(gs["hull"].Mesh.Volume, ref["volume"], 1e-5, "grasp: hull Mesh::Feature volume")

    # ---------------- slice (scale 1000: metres -> mm) ----------------
    hand_mm = os.path.join(tmp, "hand_mm.obj")
    with mwfc.to_morphwatt(hand, scale=1000.0) as m:
        m.save(hand_mm)
    ref = cli("slice", hand_mm, "--layer-height", 2.0, "--json", "--points")
    summary, layers = mwfc.slice_contours(hand.Mesh, layer_height=2.0, scale=1000.0)
    check(summary["layers"] == len(ref["layers"]) == len(layers),
          "slice: %d layers, as the CLI" % summary["layers"])
    check(all(len(l["contours"]) == r["loops"] for l, r in zip(layers, ref["layers"])),
          "slice: loops per layer match")
    worst = max(rel(l["area"], r["area"]) for l, r in zip(layers, ref["layers"]))
    check(worst <= 1e-9, "slice: layer areas (mm^2) = CLI (worst rel %.3g)" % worst)
    worst = max(abs(l["z"] - r["z"]) for l, r in zip(layers, ref["layers"]))
    check(worst <= 1e-9, "slice: layer heights = CLI")

    def perimeter(points):
        return sum(math.dist(points[i], points[(i + 1) % len(points)]) for i in range(len(points)))

    cli_len = sum(perimeter(p["points"]) for r in ref["layers"] for p in r["polygons"])
    feat = mwfc.slice_object(doc, hand, layer_height=2.0, scale=1000.0)
    wires = feat.Shape.Wires
    check(len(wires) == sum(r["loops"] for r in ref["layers"]),
          "slice: one closed wire per loop (%d)" % len(wires))
    check(all(w.isClosed() for w in wires), "slice: every wire is closed")
    close(feat.Shape.Length * 1000.0, cli_len, 1e-6, "slice: total contour length (mm)")
    zs = sorted({round(w.BoundBox.ZMin * 1000.0, 6) for w in wires})
    check(abs(zs[0] - ref["layers"][0]["z"]) < 1e-3, "slice: wires sit at the cutting planes")

    # ---------------- layer masks (Eq 31: coverage is exact up to float32) ----------------
    mask, info = mwfc.layer_mask(hand.Mesh, layer_height=2.0, scale=1000.0, resolution=256)
    check(mask.n == 256 and len(mask.pixels) == 256 * 256 and info["loops"] >= 1,
          "mask: the middle layer (%d) as 256 x 256 pixels" % mask.layer)
    check(all(-1e-6 <= v <= 1.0 + 1e-6 for v in mask.pixels), "mask: coverage in [0, 1]")
    close(mask.area(), info["area"], 1e-5, "mask: pixels x pixel area = the section area (mm^2)")
    close(mask.area(), layers[mask.layer]["area"], 1e-5,
          "mask: area = slice_contours' layer area")
    arr = mask.to_numpy()
    check(arr.shape == (256, 256) and abs(float(arr.sum(dtype=np.float64)) * mask.pixel ** 2
                                          - mask.area()) <= 1e-9 * mask.area(),
          "mask: to_numpy() is the same (256, 256) mask")
    with mw.Mesh.load(hand_mm) as mm_mesh, mw.slice_mesh(mm_mesh, 2.0) as sl:
        worst = max(rel(sl.mask(k, 64).area(), l["area"]) for k, l in enumerate(sl.layers()))
        check(worst <= 1e-5, "mask: every layer's 64 x 64 coverage area = its area (rel %.3g)"
              % worst)
        mid = sl.summary()["layers"] // 2
        own = sl.mask(mid, 64, frame="layer")
        model = sl.mask(mid, 64)
        check(own.side < model.side and own.frame == "layer" and model.frame == "model",
              "mask: the layer frame is smaller than the model frame")
        close(own.area(), sl.layer(mid)["area"], 1e-5, "mask: layer-frame coverage area")
        binary = sl.mask(mid, 64, mode=mw.MW_MASK_BINARY)
        check(set(binary.pixels) <= {0.0, 1.0} and binary.mode == "binary",
              "mask: binary pixels are 0 or 1")
        expect_raises(mw.MorphwattError, lambda: sl.mask(10 ** 6, 8),
                      ["mw_slices_mask", "MW_ERR_INVALID_ARGUMENT"], "mask: no such layer")
        expect_raises(ValueError, lambda: sl.mask(0, 0), ["resolution", "16384"],
                      "mask: resolution 0")
        expect_raises(ValueError, lambda: sl.mask(0, -4), ["resolution", "-4"],
                      "mask: resolution -4")
        expect_raises(ValueError, lambda: sl.mask(0, 8, frame="box"), ["frame", "model", "layer"],
                      "mask: unknown frame")
        expect_raises(ValueError, lambda: sl.mask(0, 8, mode=7), ["mode", "coverage", "binary"],
                      "mask: unknown mode")
        # The CLI's PNGs: the same grey levels, pixel for pixel.
        png_dir = os.path.join(tmp, "masks")
        cli("slice", hand_mm, "--layer-height", 2.0, "--masks", png_dir, "--resolution", 64,
            "--json")
        names = sorted(os.listdir(png_dir))
        check(len(names) == sl.summary()["layers"], "mask: the CLI wrote %d PNGs" % len(names))
        bad = [n for k, n in enumerate(names)
               if _read_gray_png(os.path.join(png_dir, n)) != (64, sl.mask(k, 64).gray_bytes())]
        check(not bad, "mask: every layer's grey levels = the CLI's PNG (differ: %s)" % bad[:5])
        check(_read_gray_png(os.path.join(png_dir, names[mid]))
              == _read_gray_png_bytes(sl.mask(mid, 64).png_bytes()),
              "mask: png_bytes() decodes to the CLI's PNG")
        with open(os.path.join(png_dir, names[mid]), "rb") as f:
            cli_png = f.read()
        check(sl.mask(mid, 64).png_bytes() == cli_png,
              "mask: png_bytes() is the CLI's PNG file byte for byte (mw_mask_png)")
    # The FreeCAD object: an image plane in the layer's plane over the mask's frame.
    plane = mwfc.mask_object(doc, hand, layer_height=2.0, scale=1000.0, resolution=64)
    check(plane.TypeId == "Image::ImagePlane" and os.path.isfile(plane.ImageFile),
          "mask_object adds an Image::ImagePlane with its PNG (%s)" % plane.ImageFile)
    check(_read_gray_png(plane.ImageFile) == (64, sl_mask_bytes(hand_mm, mid)),
          "mask_object's PNG = the wrapper's mask of that layer (= the CLI's, above)")
    close(plane.XSize.Value * 1000.0, model.side, 1e-9, "mask_object: plane side = frame side (mm)")
    close(plane.Placement.Base.z * 1000.0, info["z"], 1e-9, "mask_object: plane at the layer's z")
    close(plane.Placement.Base.x * 1000.0, model.center[0], 1e-9,
          "mask_object: plane centred on the frame")
    check("area" in plane.Label2 and "section" in plane.Label2, "mask_object: Label2 %r"
          % plane.Label2)
    keep = os.path.join(tmp, "kept")
    os.makedirs(keep)
    mwfc.mask_object(doc, hand, layer=3, layer_height=2.0, scale=1000.0, resolution=16,
                     folder=keep, mode="binary")
    check(os.listdir(keep) == ["Hand_layer_0003.png"], "mask_object keeps the PNG in folder=")
    expect_raises(ValueError, lambda: mwfc.layer_mask(hand, layer=999, layer_height=2.0,
                                                      scale=1000.0),
                  ["layer 999", "layers"], "mask: layer beyond the slice")

    # ---------------- energy (scale 1000) ----------------
    # On the CR-10 (300 x 300 x 400 mm), where the hand (77 x 212 x 146 mm) fits as
    # it is: on the MK3S's 210 mm side the CLI turns it (--orient fit) and the
    # library estimates it as it is, with a warning.
    ref = cli("energy", hand_f32, "--scale", 1000, "--layer-height", 0.3, "--printer", "cr10",
              "--json")
    check(ref["placement"]["moved"] is False, "energy: the hand fits the CR-10 as it is")
    rep = mwfc.estimate_energy(hand, printer="cr10", scale=1000.0,
                               overrides={"layer_height_mm": 0.3}, per_layer=True)
    check(rep["layers"] == len(ref["layers"]) == len(rep["layer_details"]),
          "energy: %d layers" % rep["layers"])
    for key in ("time_s", "heat_up_s", "print_time_s", "filament_mm", "mass_g", "volume_mm3",
                "extrusion_mm", "energy_kwh", "cost", "mean_power_w"):
        close(rep[key], ref[key], 1e-9, "energy: %s" % key)
    for key in ("melting", "heat_up", "bed", "hot_end", "heaters", "motion", "idle", "total"):
        close(rep["energy_j"][key] / 1e3, ref["energy_kj"][key], 1e-9, "energy: %s (kJ)" % key)
    worst = max(rel(l["energy"]["total"] / 1e3, r["energy_kj"]["total"])
                for l, r in zip(rep["layer_details"], ref["layers"]))
    check(worst <= 1e-9, "energy: per-layer totals = CLI (worst rel %.3g)" % worst)
    close(sum(l["time_s"] for l in rep["layer_details"]), rep["print_time_s"], 1e-9,
          "energy: layer times add up to print_time_s")
    # Struct layouts: lookups against the documented values.
    tpu = mw.material_lookup("tpu")
    close(rep["mass_g"], tpu.density_kg_m3 * rep["volume_mm3"] * 1e-6, 1e-9,
          "energy: mass = TPU density x deposited volume")
    mk3s = mw.printer_lookup("mk3s")
    check(list(mk3s.bed_size_mm) == [250.0, 210.0] and mk3s.build_height_mm == 210.0
          and mk3s.bed.max_power_w == 220.0
          and mk3s.kinematics == 0 and 0.0 < mk3s.psu_efficiency <= 1.0,
          "printer mk3s: 250 x 210 mm bed, 210 mm high, of 220 W, bed-slinger (%s)" % mk3s.to_dict())
    d = mw.print_settings_default("tpu")
    # PrusaSlicer 2.5's defaults (its --help-fff): perimeters 60, infill 80 mm/s,
    # travel 130 mm/s, 3 top and 3 bottom solid layers, one skirt loop, 2 mm
    # retraction, slowdown below 5 s to no less than 10 mm/s.
    check((d.layer_height_mm, d.speeds.perimeter_mm_s, d.speeds.infill_mm_s,
           d.travel_speed_mm_s, d.filament_diameter_mm, d.min_layer_time_s,
           d.min_print_speed_mm_s, d.shells.top_layers, d.shells.bottom_layers, d.skirt_loops,
           d.retract_length_mm, d.price_per_kwh, d.infill.pattern, d.infill.density,
           d.infill.line_width, d.infill.perimeters, d.supports)
          == (0.2, 60.0, 80.0, 130.0, 1.75, 5.0, 10.0, 3, 3, 1, 2.0, 0.30,
              mw.MW_INFILL_TRIANGLES, 0.2, 0.4, 2, 0)
          and d.nozzle_temp_k == tpu.nozzle_temp_k, "default print settings as documented")
    check(rep["settings"]["layer_height_mm"] == 0.3, "energy: the override reached the settings")
    text = mwfc.format_energy_report(rep)
    check("kWh" in text and "hot end" in text and "filament" in text, "energy: text report")
    print(text)
    expect_raises(ValueError, lambda: mwfc.estimate_energy(hand, overrides={"speed": 3}),
                  ["speed", "speed_mm_s"], "energy: unknown setting")
    expect_raises(mw.MorphwattError,
                  lambda: mwfc.estimate_energy(hand, scale=1000.0, material="wood"),
                  ["wood", "MW_ERR_INVALID_ARGUMENT"], "energy: unknown material")
    expect_raises(ValueError, lambda: mwfc.estimate_energy(hand, scale=-1), ["scale"],
                  "energy: negative scale")

    # ---------------- energy with PrusaSlicer as the backend ----------------
    # The real slicer through MwPrintSettings.backend: the figures of the
    # G-code it writes, as `morphwatt energy --slicer prusa` gives them. On a
    # box: PrusaSlicer slices in parallel, and on the hand two runs differ by
    # about 6e-7 in time; a box's G-code is the same every run.
    box_pts, box_tri = _cube(20.0)
    box = doc.addObject("Mesh::Feature", "Box20")
    box.Mesh = Mesh.Mesh(([FreeCAD.Vector(*p) for p in box_pts], box_tri))
    box_stl = os.path.join(tmp, "box20.stl")
    with mwfc.to_morphwatt(box) as m:
        m.save(box_stl)
    ref_p = cli("energy", box_stl, "--material", "pla", "--slicer", "prusa", "--json")
    rep_p = mwfc.estimate_energy(box, material="pla", per_layer=True, backend="prusaslicer")
    check(rep_p["backend"] == "prusaslicer"
          and rep_p["layers"] == len(ref_p["layers"]) == len(rep_p["layer_details"]) > 40,
          "PrusaSlicer backend: %d layers, the G-code's" % rep_p["layers"])
    close(rep_p["print_time_s"], ref_p["time_s"], 1e-9, "PrusaSlicer backend: print time = CLI's")
    close(rep_p["heat_up_s"], ref_p["heat_wait_s"], 1e-9, "PrusaSlicer backend: heater waits")
    close(rep_p["time_s"], ref_p["time_s"] + ref_p["heat_wait_s"], 1e-9,
          "PrusaSlicer backend: whole job")
    for key in ("filament_mm", "mass_g", "energy_kwh", "cost"):
        close(rep_p[key], ref_p[key], 1e-9, "PrusaSlicer backend: %s" % key)
    for key in ("melting", "heat_up", "bed", "hot_end", "motion", "idle", "total"):
        close(rep_p["energy_j"][key] / 1e3, ref_p["energy_kj"][key], 1e-9,
              "PrusaSlicer backend: %s (kJ)" % key)
    worst = max(rel(l["energy"]["total"] / 1e3, r["energy_kj"])
                for l, r in zip(rep_p["layer_details"], ref_p["layers"]))
    check(worst <= 1e-9, "PrusaSlicer backend: per-layer energy = CLI (worst rel %.3g)" % worst)
    check(math.isnan(rep_p["eq28_time_s"]) and math.isnan(rep_p["extrusion_mm"]),
          "PrusaSlicer backend: the model-only figures are NaN")
    check(rep_p["settings"]["backend"] == mw.MW_BACKEND_PRUSASLICER
          and rep_p["settings"]["slicer_executable"] is None
          and rep["settings"]["backend"] == mw.MW_BACKEND_MODEL,
          "PrusaSlicer backend: the settings name it, the model's the model")
    rep_m = mwfc.estimate_energy(box, material="pla")
    print("20 mm PLA cube: model %.0f s, %.1f kJ; PrusaSlicer's G-code %.0f s, %.1f kJ" % (
        rep_m["time_s"], rep_m["energy_j"]["total"] / 1e3, rep_p["time_s"],
        rep_p["energy_j"]["total"] / 1e3))
    text = mwfc.format_energy_report(rep_p)
    check("(PrusaSlicer)" in text and "kWh" in text, "PrusaSlicer backend: the report says so")
    missing = os.path.join(tmp, "no-such-prusa-slicer")
    expect_raises(mw.MorphwattError,
                  lambda: mwfc.estimate_energy(hand, scale=1000.0, backend="prusaslicer",
                                               slicer_executable=missing),
                  [missing, "not found", "apt-get install prusa-slicer", "MW_ERR_IO"],
                  "PrusaSlicer backend: a missing executable")

    # ---------------- energy with CuraEngine as the backend ----------------
    # The same through MW_BACKEND_CURAENGINE, over Cura's fdmprinter.def.json
    # ($MORPHWATT_CURA_DEFS, which tests/run sets, else the cura package's).
    cura_def = os.path.join(os.environ.get("MORPHWATT_CURA_DEFS")
                            or "/usr/share/cura/resources/definitions", "fdmprinter.def.json")
    check(os.path.isfile(cura_def), "Cura's definition is there (%s)" % cura_def)
    ref_c = cli("energy", box_stl, "--material", "pla", "--slicer", "cura", "--definition",
                cura_def, "--json")
    rep_c = mwfc.estimate_energy(box, material="pla", per_layer=True, backend="curaengine",
                                 slicer_config=cura_def)
    check(rep_c["backend"] == "curaengine"
          and rep_c["layers"] == len(ref_c["layers"]) == len(rep_c["layer_details"]) > 40,
          "CuraEngine backend: %d layers, the G-code's" % rep_c["layers"])
    close(rep_c["print_time_s"], ref_c["time_s"], 1e-9, "CuraEngine backend: print time = CLI's")
    for key in ("filament_mm", "mass_g", "energy_kwh", "cost"):
        close(rep_c[key], ref_c[key], 1e-9, "CuraEngine backend: %s" % key)
    check(rep_c["settings"]["backend"] == mw.MW_BACKEND_CURAENGINE
          and rep_c["settings"]["slicer_config"] == cura_def,
          "CuraEngine backend: the settings name it and its definition")
    print("20 mm PLA cube: CuraEngine's G-code %.0f s, %.1f kJ" % (
        rep_c["time_s"], rep_c["energy_j"]["total"] / 1e3))
    check("(CuraEngine)" in mwfc.format_energy_report(rep_c),
          "CuraEngine backend: the report says so")
    missing_cura = os.path.join(tmp, "no-such-CuraEngine")
    expect_raises(mw.MorphwattError,
                  lambda: mwfc.estimate_energy(hand, scale=1000.0, backend="curaengine",
                                               slicer_executable=missing_cura),
                  [missing_cura, "not found", "apt-get install cura-engine", "MW_ERR_IO"],
                  "CuraEngine backend: a missing executable")
    expect_raises(ValueError, lambda: mwfc.estimate_energy(hand, scale=1000.0, backend="cura"),
                  ["cura", "model", "prusaslicer", "curaengine"], "energy: unknown backend")
    expect_raises(ValueError,
                  lambda: mwfc.estimate_energy(hand, overrides={"slicer_executable": "x"}),
                  ["slicer_executable", "estimate_energy"], "energy: backend as an override")

    # ---------------- the error paths a user meets ----------------
    box = doc.addObject("Part::Box", "Box")
    doc.recompute()
    obj, msg = mwfc.check_selection([])
    check(obj is None and "nothing is selected" in msg, "selection: none -> message %r" % msg)
    obj, msg = mwfc.check_selection([box])
    check(obj is None and "not a Mesh object" in msg and "Part::Box" in msg,
          "selection: a Part box -> message %r" % msg)
    obj, msg = mwfc.check_selection([hand, box])
    check(obj is None and "exactly one" in msg, "selection: two objects -> message")
    obj, msg = mwfc.check_selection([hand])
    check(obj is hand and msg is None, "selection: one mesh -> the mesh")
    expect_raises(ValueError, lambda: mwfc.pose_mesh_object(doc, box, RIG, preset="power"),
                  ["not a Mesh object"], "pose of a Part box")
    expect_raises(mw.MorphwattError, lambda: mwfc.pose_mesh(hand.Mesh, RIG, preset="wave"),
                  ["wave", "power"], "pose: unknown preset names the known ones")
    expect_raises(ValueError, lambda: mwfc.pose_mesh(hand.Mesh, RIG), ["preset", "angles"],
                  "pose: neither preset nor angles")
    expect_raises(ValueError, lambda: mwfc.pose_mesh(hand.Mesh, RIG, angles=[0.1] * 3),
                  ["20 joints", "3 angles"], "pose: wrong angle count")
    e = expect_raises(mw.MorphwattError, lambda: mw.Rig.load(os.path.join(tmp, "none.json")),
                      ["mw_rig_load", "MW_ERR_IO"], "rig: missing file")
    check(e is not None and e.status == 4 and e.message, "rig: status 4 and the library's text")
    expect_raises(mw.MorphwattError,
                  lambda: mw.Mesh.from_buffers([(0, 0, 0), (1, 0, 0), (0, float("nan"), 0)],
                                               [(0, 1, 2)]),
                  ["MW_ERR_NON_FINITE"], "mesh: NaN coordinate")
    expect_raises(mw.MorphwattError,
                  lambda: mw.Mesh.from_buffers([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 7)]),
                  ["MW_ERR_INDEX_OUT_OF_RANGE"], "mesh: face index out of range")
    expect_raises(ValueError, lambda: mw.Mesh.from_buffers([(0, 0)], []), ["triples"],
                  "mesh: a point of two coordinates")
    # numpy buffers and flat sequences, as the from_buffers docstring promises.
    cube_pts, cube_tri = _cube(10.0)
    with mw.Mesh.from_buffers(cube_pts, cube_tri) as ref_cube:
        ref_v, ref_f = ref_cube.vertices_flat(), ref_cube.faces_flat()
    for label, pts_in, tri_in in (
            ("flat numpy int64 faces", cube_pts, np.array(cube_tri, dtype=np.int64).ravel()),
            ("(n, 3) numpy int32 faces", cube_pts, np.array(cube_tri, dtype=np.int32)),
            ("numpy float32 points, uint32 faces", np.array(cube_pts, dtype=np.float32),
             np.array(cube_tri, dtype=np.uint32)),
            ("flat Python lists", [c for p in cube_pts for c in p],
             [i for t in cube_tri for i in t])):
        try:
            with mw.Mesh.from_buffers(pts_in, tri_in) as cm:
                same = cm.vertices_flat() == ref_v and cm.faces_flat() == ref_f
                check(same and abs(cm.measure()["volume"] - 1000.0) < 1e-9,
                      "mesh from %s: the same cube of 1000 mm^3" % label)
        except Exception as e:  # noqa: BLE001 - the failure to report
            check(False, "mesh from %s: %s: %s" % (label, type(e).__name__, e))
    expect_raises(ValueError, lambda: mw.Mesh.from_buffers(cube_pts, [(0, 1, -2)] + cube_tri[1:]),
                  ["faces", "-2", "negative"], "mesh: negative face index")
    expect_raises(ValueError, lambda: mw.Mesh.from_buffers(cube_pts, [(0, 1, 2.5)] + cube_tri[1:]),
                  ["faces", "2.5", "integer"], "mesh: fractional face index")
    # Negative indices and counts where the C function takes size_t: a ValueError
    # naming the argument, not a wrap-around to 18446744073709551615.
    with mw.Mesh.from_buffers(cube_pts, cube_tri) as cm, mw.slice_mesh(cm, 1.0) as sl:
        check(sl.layer(np.int64(0))["area"] > 0, "slices: a numpy integer layer index works")
        expect_raises(ValueError, lambda: sl.layer(-1), ["layer", "-1", "non-negative"],
                      "slices: layer(-1)")
        expect_raises(ValueError, lambda: sl.loop(0, -1), ["index", "-1"], "slices: loop(0, -1)")
        expect_raises(ValueError, lambda: sl.loops(-3), ["layer", "-3"], "slices: loops(-3)")
        expect_raises(ValueError, lambda: sl.layer(1.5), ["layer", "1.5", "integer"],
                      "slices: layer(1.5)")
        with mw.estimate_energy(cm) as est:
            expect_raises(ValueError, lambda: est.layer(-1), ["index", "-1"], "energy: layer(-1)")
    with mw.Rig.load(RIG) as rig, mwfc.to_morphwatt(hand) as m:
        expect_raises(ValueError, lambda: mw.GraspSpace(m, rig, "power", steps=-1),
                      ["steps", "-1", "non-negative"], "grasp: steps=-1")
        with mw.GraspSpace(m, rig, "power", steps=1) as space:
            expect_raises(ValueError, lambda: space.ellipsoid(-1), ["index", "-1"],
                          "grasp: ellipsoid(-1)")
    with mw.Rig.load(RIG) as rig, mwfc.to_morphwatt(hand) as m, \
            mw.GraspSpace(m, rig, "power") as space:
        fit = space.fit(m.vertices())
        with space.hull() as h:
            hull_fit = space.fit(h.vertices())
        far = space.fit([(1.0, 1.0, 1.0)])
    # The hull is inscribed in the ellipsoids (sampled), so a few surface
    # vertices of the rest hand may poke out by a fraction of a millimetre.
    check(fit["total"] == n_points and fit["fraction"] > 0.95 and fit["max_outside"] < 1e-3,
          "grasp: the rest hand lies in its grasp space up to the hull's sampling (%s)" % fit)
    check(hull_fit["fraction"] == 1.0 and far["inside"] == 0 and far["max_outside"] > 0.5,
          "grasp: fit counts hull vertices in, a point 1 m away out")
    m = mwfc.to_morphwatt(hand)
    m.close()
    m.close()
    expect_raises(ValueError, lambda: m.vertex_count, ["closed"], "mesh: use after close")

    # Library not found / ABI mismatch (fresh loads; the shared instance stays).
    saved_env = os.environ.get("MORPHWATT_LIB")
    try:
        missing = os.path.join(tmp, "nowhere", "libmorphwatt.so")
        os.environ["MORPHWATT_LIB"] = missing
        expect_raises(mw.LibraryNotFoundError, mw.load_library,
                      ["MORPHWATT_LIB=" + missing, "no such file"], "library: MORPHWATT_LIB missing")
        del os.environ["MORPHWATT_LIB"]
        loader = sys.modules["_morphwatt_lib"]  # where the search reads the name
        saved_name = loader.LIB_NAME
        loader.LIB_NAME = "libmorphwatt_not_installed.so"
        try:
            expect_raises(mw.LibraryNotFoundError, mw.load_library,
                          ["MORPHWATT_LIB (not set)", PLUGIN, "find_library", "set MORPHWATT_LIB"],
                          "library: searched places listed")
        finally:
            loader.LIB_NAME = saved_name
        os.environ["MORPHWATT_LIB"] = mw.library().path
        saved_abi = loader.ABI_VERSION
        loader.ABI_VERSION = 99
        try:
            expect_raises(mw.AbiMismatchError, mw.load_library,
                          ["ABI version %d" % saved_abi, "version 99"], "library: ABI mismatch")
        finally:
            loader.ABI_VERSION = saved_abi
        check(mw.load_library().path == mw.library().path, "library: loads again when restored")
        # A shared library that is not morphwatt (libm): a clear error, not a bare
        # AttributeError about an undefined symbol.
        libm = _loaded_library("libm.so")
        check(libm is not None, "a libm to load as a non-morphwatt library (%s)" % libm)
        if libm:
            os.environ["MORPHWATT_LIB"] = libm
            expect_raises(mw.AbiMismatchError, mw.load_library,
                          ["not a morphwatt library", libm, "mw_abi_version"],
                          "library: MORPHWATT_LIB=libm")
    finally:
        if saved_env is None:
            os.environ.pop("MORPHWATT_LIB", None)
        else:
            os.environ["MORPHWATT_LIB"] = saved_env

    # The macro, headless: usage without arguments, a report with them.
    macro = os.path.join(PLUGIN, "MorphWatt.FCMacro")
    fc = shutil.which("freecadcmd") or "/usr/bin/freecadcmd"
    out = subprocess.run([fc, macro], capture_output=True, text=True, stdin=subprocess.DEVNULL)
    check("MorphWatt macro usage" in out.stdout, "macro headless without arguments prints usage")
    out = subprocess.run([fc, macro, "energy", hand_f32, "scale=1000", "printer=cr10",
                          "layer_height_mm=0.3"],
                         capture_output=True, text=True, stdin=subprocess.DEVNULL)
    total_line = "total %.1f kJ" % ref["energy_kj"]["total"]
    check(total_line in " ".join(out.stdout.split()),
          "macro headless energy prints %r" % total_line)
    # The backend through the macro: a missing executable is a message naming it.
    out = subprocess.run([fc, macro, "energy", hand_f32, "scale=1000", "backend=prusaslicer",
                          "slicer_executable=" + missing], capture_output=True, text=True,
                         stdin=subprocess.DEVNULL)
    check(out.returncode == 1 and missing in out.stdout
          and "apt-get install prusa-slicer" in out.stdout
          and "Traceback" not in out.stdout + out.stderr,
          "macro headless energy backend=prusaslicer with a missing slicer: status 1 and "
          "a message naming it (%r)" % out.stdout[-300:])
    out = subprocess.run([fc, macro, "energy", hand_f32, "scale=1000",
                          "slicer_executable=/usr/bin/prusa-slicer"], capture_output=True,
                         text=True, stdin=subprocess.DEVNULL)
    check(out.returncode == 1 and "backend=prusaslicer" in out.stdout,
          "macro headless slicer_executable= without backend=prusaslicer is refused (%r)"
          % out.stdout[-200:])
    out = subprocess.run([fc, macro, "pose", hand_f32, "preset=bogus", "rig=" + RIG],
                         capture_output=True, text=True, stdin=subprocess.DEVNULL)
    check("bogus" in out.stdout and "Traceback" not in out.stdout + out.stderr,
          "macro headless bad preset: message, no traceback")
    # The macro's mask action writes the CLI's PNG of that layer.
    png = os.path.join(tmp, "macro_mask.png")
    # The hand in metres without scale= is estimated, with a warning that says
    # which scale= fixes it (issue 19: never a silent wrong unit).
    out = subprocess.run([fc, macro, "energy", hand_f32, "layer_height_mm=0.05"],
                         capture_output=True, text=True, stdin=subprocess.DEVNULL)
    check(out.returncode == 0 and "warning:" in out.stdout
          and "if it is in metres, scale it by 1000 (scale=1000)" in out.stdout,
          "macro headless energy of a hand in metres warns with scale=1000 (%r)"
          % out.stdout[-300:])
    check("warning" not in subprocess.run(
        [fc, macro, "energy", hand_f32, "scale=1000", "printer=cr10", "layer_height_mm=0.6"],
        capture_output=True, text=True, stdin=subprocess.DEVNULL).stdout,
        "macro headless energy of the scaled hand on the CR-10: no warning")
    # On the MK3S it is 2 mm too long as it is: the build-volume warning.
    mk3s_out = subprocess.run(
        [fc, macro, "energy", hand_f32, "scale=1000", "layer_height_mm=0.6"],
        capture_output=True, text=True, stdin=subprocess.DEVNULL).stdout
    check("turned it would" in " ".join(mk3s_out.split()),
          "macro headless energy of the scaled hand on the MK3S: the build-volume warning (%r)"
          % mk3s_out[-300:])
    out = subprocess.run([fc, macro, "mask", hand_mm, "layer_height_mm=2", "layer=%d" % mid,
                          "resolution=64", "out=" + png], capture_output=True, text=True,
                         stdin=subprocess.DEVNULL)
    check(out.returncode == 0 and os.path.isfile(png)
          and _read_gray_png(png) == _read_gray_png(os.path.join(png_dir, names[mid]))
          and "area" in out.stdout,
          "macro headless mask writes the CLI's PNG of layer %d (%r)" % (mid, out.stdout[-200:]))
    out = subprocess.run([fc, macro, "mask", hand_mm, "layer_height_mm=2", "layer=9999"],
                         capture_output=True, text=True, stdin=subprocess.DEVNULL)
    check(out.returncode == 1 and "layer 9999" in out.stdout and "Traceback" not in out.stdout,
          "macro headless mask of a missing layer: status 1 and a message")
    # Unknown key=value options fail for every action, naming the key and the
    # valid ones (a typo must not silently fall back to a default).
    for action, args, bad, valid in (
            ("slice", ["layer_height_mm=2", "layer_hieght=5", "scal=1000"],
             ["layer_hieght", "scal"], ["layer_height_mm", "scale", "out"]),
            # The old name of slice's and mask's layer height is refused, naming
            # the one name every action uses now.
            ("slice", ["layer_height=2"], ["layer_height"], ["layer_height_mm"]),
            ("pose", ["rig=" + RIG, "preset=power", "tt=0.5"], ["tt"], ["rig", "preset", "t"]),
            ("grasp", ["rig=" + RIG, "step=2"], ["step"], ["steps", "preset"]),
            ("energy", ["scale=1000", "speed=40"], ["speed"], ["speed_mm_s", "material"]),
            ("energy", ["scale=1000", "out=/tmp/x.txt"], ["out"], ["layer_height_mm"]),
            ("mask", ["layer_height_mm=2", "resolutoin=8"], ["resolutoin"],
             ["resolution", "frame"])):
        out = subprocess.run([fc, macro, action, hand_f32] + args, capture_output=True,
                             text=True, stdin=subprocess.DEVNULL)
        text = out.stdout + out.stderr
        line = [l for l in text.splitlines() if l.startswith("morphwatt: unknown option")]
        missing = [w for w in bad + valid if not line or w not in line[0]]
        check(out.returncode != 0 and not missing and "Traceback" not in text
              and "wrote" not in text,
              "macro headless %s %s: status %d, message names %s (missing %s): %r"
              % (action, " ".join(args[-1:]), out.returncode, bad + valid, missing,
                 text[-300:]))
    FreeCAD.closeDocument(doc.Name)


main()
if _failures:
    print("MORPHWATT_FREECAD_TEST FAILED %d of %d checks" % (len(_failures), _checks[0]))
    for f in _failures:
        print("MORPHWATT_FREECAD_TEST   failed: %s" % f)
    raise SystemExit(1)
print("MORPHWATT_FREECAD_TEST PASS (%d checks)" % _checks[0])
