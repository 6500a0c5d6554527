"""FreeCAD glue for morphwatt: FreeCAD meshes in, FreeCAD objects out.

Importable only inside FreeCAD (``freecadcmd`` or the GUI); every function works
headless. All computing happens in libmorphwatt through :mod:`morphwatt`; this
module converts between ``Mesh.Mesh`` (``Topology``: points and facets) and
morphwatt mesh buffers and builds document objects from the results.

Units and ``scale``
-------------------
FreeCAD documents are in millimetres; morphwatt works in the units of its input:
a rig's units for posing and grasp spaces (``data/rigs/hand_webxr_right.rig.json``
is in metres), millimetres for slicing and energy. ``scale`` bridges the two, as
the CLI's ``--scale`` does: *the object's coordinates times ``scale`` are the
library's units*. Geometry handed back to FreeCAD is divided by ``scale`` again,
so it lies on the source object.

- A hand imported straight from ``hand_webxr_right.obj`` keeps the file's numbers
  (metres, shown as a 0.2 mm hand): pose and grasp with ``scale=1``, slice and
  estimate energy with ``scale=1000`` (as ``morphwatt energy --scale 1000``).
- The same hand scaled to 200 mm in FreeCAD: pose and grasp with ``scale=0.001``
  (mm to the rig's metres), slice and estimate with ``scale=1``.

FreeCAD stores mesh points as 32-bit floats, so a mesh that went through a
``Mesh::Feature`` is rounded to about 7 significant digits.
"""

import math
import os
import re

try:
    import FreeCAD
    import Mesh
    import Part
except ImportError as e:  # pragma: no cover - only outside FreeCAD
    raise ImportError("morphwatt_freecad runs inside FreeCAD (freecadcmd or the GUI); "
                      "outside FreeCAD use the morphwatt module directly (%s)" % e) from None

import morphwatt as mw

Vector = FreeCAD.Vector
Matrix = FreeCAD.Matrix

MESH_TYPE = "Mesh::Feature"


# ---------------------------------------------------------------------------
# Selection.

def check_selection(selection):
    """What the GUI calls on the selection: returns ``(obj, None)`` for exactly one
    Mesh object, else ``(None, message)`` with a message for the user (no
    exception, so the GUI shows a dialog instead of a traceback)."""
    sel = list(selection or [])
    if not sel:
        return None, ("morphwatt: nothing is selected. Select one Mesh object (a hand mesh, "
                      "e.g. imported from an OBJ or STL file) and run the macro again.")
    if len(sel) > 1:
        return None, ("morphwatt: %d objects are selected. Select exactly one Mesh object."
                      % len(sel))
    obj = sel[0]
    type_id = getattr(obj, "TypeId", type(obj).__name__)
    is_mesh = hasattr(obj, "isDerivedFrom") and obj.isDerivedFrom(MESH_TYPE)
    if not is_mesh:
        return None, ("morphwatt: '%s' is a %s, not a Mesh object. Select a Mesh object, or "
                      "convert a shape first (Mesh Design workbench: Meshes > Create mesh from "
                      "shape)." % (getattr(obj, "Label", "?"), type_id))
    if obj.Mesh.CountFacets == 0:
        return None, "morphwatt: the mesh '%s' has no triangles." % obj.Label
    return obj, None


def _mesh_of(obj_or_mesh):
    """A ``Mesh.Mesh`` from a Mesh::Feature or a Mesh.Mesh."""
    if isinstance(obj_or_mesh, Mesh.Mesh):
        return obj_or_mesh
    obj, msg = check_selection([obj_or_mesh])
    if msg:
        raise ValueError(msg)
    return obj.Mesh


# ---------------------------------------------------------------------------
# Mesh conversion.

def _check_scale(scale):
    scale = float(scale)
    if not (math.isfinite(scale) and scale > 0.0):
        raise ValueError("scale %r must be a positive finite factor (object units times scale "
                         "= library units, e.g. 1000 for a mesh in metres)" % scale)
    return scale


def to_morphwatt(fc_mesh, scale=1.0, weld=True):
    """A :class:`morphwatt.Mesh` from a FreeCAD ``Mesh.Mesh`` (or Mesh::Feature):
    its ``Topology`` points times ``scale``, and its facets. ``weld`` merges
    coincident points, as the CLI does on load."""
    scale = _check_scale(scale)
    points, facets = _mesh_of(fc_mesh).Topology
    if scale == 1.0:
        flat = [c for p in points for c in (p.x, p.y, p.z)]
    else:
        flat = [c * scale for p in points for c in (p.x, p.y, p.z)]
    return mw.Mesh.from_buffers(flat, facets, weld=weld)


def to_freecad(mw_mesh, scale=1.0):
    """A FreeCAD ``Mesh.Mesh`` from a :class:`morphwatt.Mesh`, coordinates divided
    by ``scale`` (back to object units)."""
    scale = _check_scale(scale)
    v = mw_mesh.vertices_flat()
    pts = [Vector(v[i] / scale, v[i + 1] / scale, v[i + 2] / scale) for i in range(0, len(v), 3)]
    return Mesh.Mesh((pts, mw_mesh.faces()))


def _add_mesh_feature(doc, fc_mesh, name, label):
    feat = doc.addObject(MESH_TYPE, name)
    feat.Mesh = fc_mesh
    feat.Label = label
    return feat


# ---------------------------------------------------------------------------
# Posing.

def slider_range_deg(lower, upper):
    """The whole-degree slider range ``(lo, hi)`` for a joint with limits ``lower``,
    ``upper`` (radians, as :meth:`morphwatt.Rig.limits` gives them): the limits
    rounded to degrees within [-180, 180]; a limit that is not finite (a joint
    without limits has +-inf) becomes -180 or 180."""
    def deg(a, bound):
        a = float(a)
        if not math.isfinite(a):
            return bound
        return max(-180, min(180, int(round(math.degrees(a)))))
    return deg(lower, -180), deg(upper, 180)


def pose_angles(rig, preset=None, angles=None, t=1.0):
    """Joint angles (radians) for a :class:`morphwatt.Rig`: preset ``preset`` at time
    ``t`` of its sequence from open, or the explicit ``angles`` (rig order,
    radians relative to rest) times ``t``, as ``morphwatt pose --angles --t``."""
    if (preset is None) == (angles is None):
        raise ValueError("give either preset (one of %s) or angles (%d values, radians)"
                         % (", ".join(rig.preset_names()), rig.dof))
    if preset is not None:
        return rig.preset(preset, t)
    t = float(t)
    if not 0.0 <= t <= 1.0:
        raise ValueError("t = %r is outside [0, 1]" % t)
    q = [float(a) * t for a in angles]
    if len(q) != rig.dof:
        raise ValueError("the rig has %d joints (%s); %d angles given"
                         % (rig.dof, ", ".join(rig.joint_names()), len(q)))
    return q


def pose_mesh(fc_mesh, rig_path, preset=None, angles=None, t=1.0, scale=1.0, strict=False,
              settings=None):
    """Pose a FreeCAD mesh (in the rig's rest pose and frame; object units times
    ``scale`` = rig units) by ``preset`` or ``angles`` at time ``t``. Returns
    ``(Mesh.Mesh in object units, report dict)``; the report has the pose report
    (volumes in rig units^3), ``angles`` (rad) and ``joints``."""
    with mw.Rig.load(rig_path) as rig, to_morphwatt(fc_mesh, scale) as m, \
            mw.Poser(m, rig, settings) as poser:
        q = pose_angles(rig, preset, angles, t)
        posed, report = poser.pose(q, strict=strict)
        with posed:
            out = to_freecad(posed, scale)
        report["angles"] = q
        report["joints"] = rig.joint_names()
        return out, report


def pose_mesh_object(doc, obj, rig_path, preset=None, angles=None, t=1.0, scale=1.0,
                     strict=False, name="MorphwattPosed"):
    """Pose Mesh object ``obj`` (see :func:`pose_mesh`) into a new Mesh::Feature of
    ``doc``, which is returned; the pose report is in its ``Label2``."""
    fc, report = pose_mesh(_mesh_of(obj), rig_path, preset, angles, t, scale, strict)
    what = preset if preset is not None else "angles"
    feat = _add_mesh_feature(doc, fc, name, "%s_%s_t%g" % (obj.Label, what, t))
    feat.Label2 = ("morphwatt pose: %d clamped, %d iterations, volume %.6g -> %.6g (rig units^3)"
                   % (report["clamped"], report["iterations"], report["volume_before"],
                      report["volume_after"]))
    doc.recompute()
    return feat


# ---------------------------------------------------------------------------
# Grasp space.

def _ellipsoid_in_object_units(e, scale):
    s = scale
    out = dict(e)
    out["center"] = [c / s for c in e["center"]]
    out["semi_axes"] = [a / s for a in e["semi_axes"]]
    out["matrix"] = [a * s * s for a in e["matrix"]]
    out["volume"] = e["volume"] / s ** 3
    return out


def ellipsoid_shape(e):
    """A Part solid for an ellipsoid dict (center, semi_axes, rotation as from
    :meth:`morphwatt.GraspSpace.ellipsoid`): the unit sphere mapped by
    ``x -> R diag(semi_axes) x + center``."""
    r, a, c = e["rotation"], e["semi_axes"], e["center"]
    m = Matrix(r[0] * a[0], r[1] * a[1], r[2] * a[2], c[0],
               r[3] * a[0], r[4] * a[1], r[5] * a[2], c[1],
               r[6] * a[0], r[7] * a[1], r[8] * a[2], c[2],
               0.0, 0.0, 0.0, 1.0)
    return Part.makeSphere(1.0).transformGeometry(m)


def grasp_space(fc_mesh, rig_path, preset=None, steps=4, tolerance=1e-7, include_palm=True,
                scale=1.0):
    """The grasp space of a FreeCAD hand mesh (rest pose; object units times ``scale``
    = rig units) swept from open to ``preset`` (None: every preset) in ``steps``.
    Returns a dict: ``summary`` (centroid, area, volume in rig units), ``ellipsoids``
    (dicts in object units, each with ``pose`` and ``bone``, -1 = palm), ``hull``
    (a Mesh.Mesh in object units)."""
    scale = _check_scale(scale)
    with mw.Rig.load(rig_path) as rig, to_morphwatt(fc_mesh, scale) as m, \
            mw.GraspSpace(m, rig, preset, steps, tolerance, include_palm) as gs:
        ells = [_ellipsoid_in_object_units(e, scale) for e in gs.ellipsoids()]
        with gs.hull() as h:
            hull = to_freecad(h, scale)
        return {"summary": gs.summary(), "ellipsoids": ells, "hull": hull}


def grasp_space_objects(doc, obj, rig_path, preset=None, steps=4, tolerance=1e-7,
                        include_palm=True, scale=1.0, name="MorphwattGrasp"):
    """Add the grasp space of Mesh object ``obj`` to ``doc`` (see :func:`grasp_space`):
    a Part compound of the ellipsoids (one solid each) and the hull as a
    Mesh::Feature. Returns ``{"ellipsoids": Part::Feature, "hull": Mesh::Feature,
    "summary": dict}``."""
    gs = grasp_space(_mesh_of(obj), rig_path, preset, steps, tolerance, include_palm, scale)
    comp = doc.addObject("Part::Feature", name + "Ellipsoids")
    comp.Shape = Part.makeCompound([ellipsoid_shape(e) for e in gs["ellipsoids"]])
    comp.Label = "%s_ellipsoids" % obj.Label
    hull = _add_mesh_feature(doc, gs["hull"], name + "Hull", "%s_grasp_hull" % obj.Label)
    s = gs["summary"]
    hull.Label2 = ("morphwatt grasp space: %d ellipsoids, %d poses, volume %.6g, area %.6g "
                   "(rig units)" % (s["ellipsoids"], s["poses"], s["volume"], s["area"]))
    doc.recompute()
    return {"ellipsoids": comp, "hull": hull, "summary": s}


# ---------------------------------------------------------------------------
# Slicing.

def slice_contours(fc_mesh, layer_height=None, adaptive=None, cusp=None, scale=1.0):
    """Slice a FreeCAD mesh (object units times ``scale`` = mm). ``layer_height``,
    ``adaptive=(d_min, d_max)`` and ``cusp`` are in mm. Returns ``(summary,
    layers)``: the library's summary (mm) and per layer its info dict (mm) with
    ``contours``: a list of (loop info, [(x, y), ...] in object units)."""
    scale = _check_scale(scale)
    with to_morphwatt(fc_mesh, scale) as m, \
            mw.slice_mesh(m, layer_height, adaptive, cusp) as sl:
        layers = []
        for k, info in enumerate(sl.layers()):
            loops = [(li, [(x / scale, y / scale) for x, y in pts]) for li, pts in sl.loops(k)]
            info["contours"] = loops
            layers.append(info)
        return sl.summary(), layers


def slice_object(doc, obj, layer_height=None, adaptive=None, cusp=None, scale=1.0,
                 name="MorphwattSlices"):
    """Slice Mesh object ``obj`` (see :func:`slice_contours`) into a Part::Feature of
    ``doc`` holding a compound of closed wires, one per contour, at each layer's
    cutting-plane height (object units). Returns the feature."""
    scale = _check_scale(scale)
    summary, layers = slice_contours(_mesh_of(obj), layer_height, adaptive, cusp, scale)
    wires = []
    for layer in layers:
        z = layer["z"] / scale
        for _info, pts in layer["contours"]:
            if len(pts) < 3:
                continue
            vs = [Vector(x, y, z) for x, y in pts]
            wires.append(Part.makePolygon(vs + [vs[0]]))
    feat = doc.addObject("Part::Feature", name)
    feat.Shape = Part.makeCompound(wires)
    feat.Label = "%s_layers" % obj.Label
    feat.Label2 = "morphwatt slice: %d layers, %d loops, %d open chains" % (
        summary["layers"], summary["loops"], summary["open_chains"])
    doc.recompute()
    return feat


# ---------------------------------------------------------------------------
# Layer masks.

def layer_mask(fc_mesh, layer=None, resolution=256, layer_height=None, adaptive=None, cusp=None,
               scale=1.0, frame="model", mode="coverage"):
    """Slice a FreeCAD mesh (object units times ``scale`` = mm; ``layer_height``,
    ``adaptive`` and ``cusp`` in mm as in :func:`slice_contours`) and return
    ``(mask, info)``: the :class:`morphwatt.LayerMask` of layer ``layer`` (None:
    the middle layer) at ``resolution`` pixels per side, in mm (``mask.origin``,
    ``mask.pixel``, ``mask.area()`` in mm^2), and the layer's info dict (mm).
    ``frame`` and ``mode`` as in :meth:`morphwatt.Slices.mask`."""
    scale = _check_scale(scale)
    with to_morphwatt(fc_mesh, scale) as m, \
            mw.slice_mesh(m, layer_height, adaptive, cusp) as sl:
        count = sl.summary()["layers"]
        if layer is None:
            layer = count // 2
        elif isinstance(layer, int) and not 0 <= layer < count:
            raise ValueError("layer %d does not exist: the slice has %d layers (0 to %d)"
                             % (layer, count, count - 1))
        mask = sl.mask(layer, resolution, frame, mode)
        return mask, sl.layer(mask.layer)


def mask_object(doc, obj, layer=None, resolution=256, layer_height=None, adaptive=None,
                cusp=None, scale=1.0, frame="model", mode="coverage", folder=None,
                name="MorphwattMask"):
    """Add the mask of one layer of Mesh object ``obj`` (see :func:`layer_mask`) to
    ``doc`` as an Image::ImagePlane: an 8-bit greyscale PNG (white = covered,
    the CLI's ``--masks`` format) lying in the layer's cutting plane over the
    mask's square frame, in object units. The PNG is written to ``folder``
    (None: a temporary folder, removed afterwards) and included in the
    document, so it is saved inside the .FCStd. Returns the feature; its
    ``Label2`` gives the mask area and the layer's section area (mm^2)."""
    import shutil
    import tempfile
    import Image  # noqa: F401 - registers Image::ImagePlane (works headless)

    scale = _check_scale(scale)
    mask, info = layer_mask(_mesh_of(obj), layer, resolution, layer_height, adaptive, cusp,
                            scale, frame, mode)
    tmp = None
    if folder is None:
        folder = tmp = tempfile.mkdtemp(prefix="morphwatt_mask_")
    try:
        png = os.path.join(folder, "%s_layer_%04d.png" % (obj.Name, mask.layer))
        mask.save_png(png)
        feat = doc.addObject("Image::ImagePlane", name)
        feat.ImageFile = png  # PropertyFileIncluded: copied into the document
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
    side = mask.side / scale
    feat.XSize = side
    feat.YSize = side
    cx, cy = mask.center
    feat.Placement = FreeCAD.Placement(Vector(cx / scale, cy / scale, info["z"] / scale),
                                       FreeCAD.Rotation())
    feat.Label = "%s_mask_%04d" % (obj.Label, mask.layer)
    feat.Label2 = format_mask(mask, info)
    doc.recompute()
    return feat


def format_mask(mask, info):
    """One line on :func:`layer_mask`'s result: the layer, its z (mm), the pixels
    and their side (mm), and the mask's area next to the section area (mm^2)."""
    return ("morphwatt mask: layer %d of z %.6g mm, %d x %d %s pixels of %.6g mm (%s frame), "
            "area %.6g mm^2 (section %.6g mm^2)"
            % (mask.layer, info["z"], mask.n, mask.n, mask.mode, mask.pixel, mask.frame,
               mask.area(), info["area"]))


# ---------------------------------------------------------------------------
# Energy.

#: The fields of MwPrintSettings that say who slices, not how: set by
#: :func:`estimate_energy`'s keywords, never by ``overrides``.
BACKEND_FIELDS = ("backend", "slicer_executable", "slicer_config")

#: How the reports name the backends.
BACKEND_LABELS = {"model": "morphwatt model", "prusaslicer": "PrusaSlicer",
                  "curaengine": "CuraEngine"}


def apply_overrides(settings, overrides):
    """Set fields of a :class:`morphwatt.PrintSettings` from a dict (field names as
    in MwPrintSettings: ``layer_height_mm``, ``nozzle_temp_k``, ...; a struct field,
    ``speeds``, ``infill`` or ``shells``, may be a dict of its own fields; and
    ``speed_mm_s`` sets every feature's speed in ``speeds`` at once, the one V_F of
    the paper). Unknown names raise, and so do the backend's fields
    (:data:`BACKEND_FIELDS`: :func:`estimate_energy` takes them by keyword)."""
    names = [n for n, _ in mw.PrintSettings._fields_ if n not in BACKEND_FIELDS]
    for key, value in (overrides or {}).items():
        if key in BACKEND_FIELDS:
            raise ValueError("%s is not a print setting to override: pass backend=, "
                             "slicer_executable= and slicer_config= to estimate_energy" % key)
        if key == "speed_mm_s":
            for sk, _ in type(settings.speeds)._fields_:
                setattr(settings.speeds, sk, value)
            continue
        if key not in names:
            raise ValueError("unknown print setting %r; known: speed_mm_s, %s"
                             % (key, ", ".join(names)))
        current = getattr(settings, key)
        if isinstance(value, dict) and hasattr(type(current), "_fields_"):
            inames = [n for n, _ in type(current)._fields_]
            for ik, iv in value.items():
                if ik not in inames:
                    raise ValueError("unknown %s setting %r; known: %s"
                                     % (key, ik, ", ".join(inames)))
                setattr(current, ik, iv)
        else:
            setattr(settings, key, value)
    return settings


def estimate_energy(obj_or_mesh, material="tpu", printer="mk3s", scale=1.0, overrides=None,
                    per_layer=False, backend="model", slicer_executable=None,
                    slicer_config=None):
    """Estimate printing a Mesh object or Mesh.Mesh (object units times ``scale`` =
    mm; closed) in ``material`` on ``printer`` with the material's default print
    settings changed by ``overrides`` (see :func:`apply_overrides`).

    ``backend`` says who slices: "model" (the mesh model, in-process),
    "prusaslicer" (PrusaSlicer's command line, ``slicer_executable`` or
    ``prusa-slicer`` on the PATH, over the ``slicer_config`` .ini when given:
    the figures of the G-code it writes, as ``morphwatt energy --slicer
    prusa``; ``eq28_time_s`` and ``extrusion_mm`` are then NaN) or
    "curaengine" (the same with CuraEngine, ``CuraEngine`` on the PATH, over
    the Cura definition ``slicer_config``, default Cura's fdmprinter.def.json;
    as ``morphwatt energy --slicer cura``). With "model"
    the slicer's arguments are ignored. A missing executable raises
    :class:`morphwatt.MorphwattError` naming it and how to install it.

    Returns a dict: ``time_s``, ``heat_up_s``, ``print_time_s``, ``eq28_time_s``
    (s), ``extrusion_mm``, ``filament_mm`` (mm), ``volume_mm3``, ``mass_g``,
    ``energy_j`` (J at the wall per line: melting, heat_up, bed, hot_end, heaters,
    motion, idle, total), ``energy_kwh``, ``cost``, ``mean_power_w`` (W),
    ``layers``, ``support_columns``, ``settings`` (the MwPrintSettings used, mm,
    mm/s, K) and with ``per_layer`` ``layer_details`` (one dict per layer)."""
    settings = apply_overrides(mw.print_settings_default(material), overrides)
    if backend == "model":
        slicer_executable = slicer_config = None
    mw.set_backend(settings, backend, slicer_executable or None, slicer_config or None)
    with to_morphwatt(_mesh_of(obj_or_mesh), scale) as m, \
            mw.estimate_energy(m, material, printer, settings) as est:
        s = est.summary()
        report = {k: v for k, v in s.items() if k != "energy"}
        report["energy_j"] = s["energy"]
        report["material"], report["printer"], report["scale"] = material, printer, scale
        report["backend"] = backend
        report["settings"] = settings.to_dict()
        for k in ("slicer_executable", "slicer_config"):
            v = report["settings"][k]
            report["settings"][k] = v.decode("utf-8") if v is not None else None
        report["size_warnings"] = est.warnings()
        if per_layer:
            report["layer_details"] = est.layers()
        return report


def format_energy_report(report):
    """A short text report of :func:`estimate_energy`'s dict (s, mm, g, kJ, kWh)."""
    e = report["energy_j"]
    total = e["total"]
    lines = [
        "morphwatt energy estimate: %s on %s, %d layers (%s)" % (
            report["material"], report["printer"], report["layers"],
            BACKEND_LABELS.get(report.get("backend", "model"), report.get("backend"))),
        "time %.0f s (%.2f h; heat-up %.0f s, printing %.0f s)" % (
            report["time_s"], report["time_s"] / 3600.0, report["heat_up_s"],
            report["print_time_s"]),
        "filament %.0f mm, %.2f g (%.0f mm^3)" % (
            report["filament_mm"], report["mass_g"], report["volume_mm3"]),
    ]
    for key, label in (("melting", "melting"), ("heat_up", "heat-up"), ("bed", "bed"),
                       ("hot_end", "hot end"), ("motion", "motion"), ("idle", "idle")):
        pct = 100.0 * e[key] / total if total > 0 else 0.0
        lines.append("  %-8s %10.1f kJ %6.1f %%" % (label, e[key] / 1e3, pct))
    lines.append("  total    %10.1f kJ = %.4f kWh, mean %.1f W, cost %.4f" % (
        total / 1e3, report["energy_kwh"], report["mean_power_w"], report["cost"]))
    for w in report.get("size_warnings", []):
        # The library says "scale it by F" of the mesh it was given, which this
        # report's scale had already scaled: the option to pass is F times it.
        factors = re.findall(r"scale it by ([0-9.]+)", w)
        hint = (" (%s)" % " or ".join("scale=%g" % (float(f) * report.get("scale", 1.0))
                                      for f in factors) if factors else "")
        lines.append("warning: %s%s" % (w, hint))
    return "\n".join(lines)


def default_rig_dir():
    """data/rigs of a source checkout when this file sits in plugins/freecad, else None."""
    here = os.path.dirname(os.path.abspath(__file__))
    d = os.path.normpath(os.path.join(here, "..", "..", "data", "rigs"))
    return d if os.path.isdir(d) else None
