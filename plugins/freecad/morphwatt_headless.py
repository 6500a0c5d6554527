"""The MorphWatt macro without a GUI: ``freecadcmd MorphWatt.FCMacro ACTION MESH
key=value...`` (pose, grasp, slice, mask, energy), its ``key=value`` argument
parser and its messages.

Runs inside FreeCAD (``freecadcmd``); every action goes through the tested
functions of :mod:`morphwatt_freecad`. Unknown keys are refused, naming the
valid ones, so a typo never falls back to a default silently.
"""

import FreeCAD

import morphwatt as mw
import morphwatt_freecad as mwfc

USAGE = """MorphWatt macro usage (headless; arguments are key=value, no dashes):
  freecadcmd MorphWatt.FCMacro energy MESH [scale=F] [material=tpu] [printer=mk3s] [SETTING=VALUE...]
      [backend=model|prusaslicer|curaengine] [slicer_executable=EXE] [slicer_config=FILE]
  freecadcmd MorphWatt.FCMacro pose MESH rig=RIG.json (preset=NAME | angles=a,b,...) [t=1] [scale=F] out=OUT.stl
  freecadcmd MorphWatt.FCMacro grasp MESH rig=RIG.json [preset=NAME] [steps=4] [scale=F] [out=HULL.stl]
  freecadcmd MorphWatt.FCMacro slice MESH layer_height_mm=D [scale=F] [out=LAYERS.brep]
  freecadcmd MorphWatt.FCMacro mask MESH layer_height_mm=D [layer=K] [resolution=256]
      [frame=model|layer] [mode=coverage|binary] [scale=F] [out=MASK.png]
scale: object coordinates times scale = the library's units (the rig's for pose and grasp,
mm for slice and energy; 1000 for a mesh in metres). SETTING: a print setting such as
layer_height_mm=0.3, speed_mm_s=40, nozzle_temp_k=503.15 (see morphwatt.PrintSettings).
backend=prusaslicer: PrusaSlicer slices (slicer_executable, default prusa-slicer on the PATH;
slicer_config, a PrusaSlicer .ini under the settings) and the figures are its G-code's.
backend=curaengine: the same with CuraEngine (default CuraEngine on the PATH; slicer_config,
a Cura printer definition .def.json, default Cura's fdmprinter.def.json)."""


def _msg(text):
    if FreeCAD.GuiUp:
        FreeCAD.Console.PrintMessage(text + "\n")
    else:  # freecadcmd: plain stdout (the console would echo it twice)
        print(text, flush=True)


def _err(text):
    if FreeCAD.GuiUp:
        FreeCAD.Console.PrintError(text + "\n")
    else:
        print(text, flush=True)


def parse_args(args):
    """``args`` (``key=value`` words and positional words, no dashes) as
    ``(positional list, {key: value text})``; a later key wins."""
    opts, pos = {}, []
    for a in args:
        if "=" in a:
            k, v = a.split("=", 1)
            opts[k] = v
        else:
            pos.append(a)
    return pos, opts


def _number(v):
    try:
        return int(v)
    except ValueError:
        return float(v)


#: The key=value options each headless action takes (energy also takes every
#: print setting, see valid_keys).
OPTIONS = {
    "energy": ("scale", "material", "printer", "backend", "slicer_executable", "slicer_config"),
    "pose": ("rig", "preset", "angles", "t", "scale", "out"),
    "grasp": ("rig", "preset", "steps", "scale", "out"),
    "slice": ("layer_height_mm", "scale", "out"),
    "mask": ("layer_height_mm", "layer", "resolution", "frame", "mode", "scale", "out"),
}


def valid_keys(action):
    """The ``key=value`` options ``action`` accepts (energy: also every scalar
    MwPrintSettings field, ``speed_mm_s`` for every feature's speed at once, and
    a nested struct's fields dotted: ``speeds.infill_mm_s``, ``shells.top_layers``,
    ``infill.density``)."""
    keys = list(OPTIONS[action])
    if action == "energy":
        keys.append("speed_mm_s")
        for n, t in mw.PrintSettings._fields_:
            if n in mwfc.BACKEND_FIELDS:
                continue  # options of their own, above
            if hasattr(t, "_fields_"):
                keys += ["%s.%s" % (n, f) for f, _ in t._fields_]
            else:
                keys.append(n)
    return keys


def run(args):
    """Run one action on a mesh file (``freecadcmd MorphWatt.FCMacro ACTION MESH
    key=value...``); returns the process status (0 ok, 1 error, 2 usage)."""
    pos, opts = parse_args(args)
    if len(pos) != 2 or pos[0] not in OPTIONS:
        _msg(USAGE)
        return 2
    action, path = pos
    valid = valid_keys(action)
    unknown = [k for k in opts if k not in valid]
    if unknown:
        _err("morphwatt: unknown option%s %s for %s; valid options: %s\n%s"
             % ("s" if len(unknown) > 1 else "", ", ".join(unknown), action,
                ", ".join(valid), USAGE))
        return 2
    try:
        import Mesh
        doc = FreeCAD.newDocument("MorphWatt")
        obj = doc.addObject("Mesh::Feature", "Input")
        obj.Mesh = Mesh.Mesh(path)
        scale = float(opts.pop("scale", 1.0))
        out = opts.pop("out", None)  # never given to energy: rejected above
        ACTIONS[action](doc, obj, opts, scale, out)
        return 0
    except KeyError as e:
        _err("morphwatt: missing argument %s=...\n%s" % (e.args[0], USAGE))
    except (mw.MorphwattError, ValueError, OSError, RuntimeError) as e:
        _err("morphwatt: %s" % e)
    return 1


# One function per action: (document, input Mesh::Feature, the remaining
# options, scale, out path or None). A missing required key raises KeyError.

def _energy(doc, obj, opts, scale, out):
    material = opts.pop("material", "tpu")
    printer = opts.pop("printer", "mk3s")
    backend = opts.pop("backend", "model")
    slicer = {k: opts.pop(k, None) for k in ("slicer_executable", "slicer_config")}
    if backend == "model" and any(slicer.values()):
        raise ValueError("%s go with backend=prusaslicer or backend=curaengine"
                         % " and ".join("%s=" % k for k, v in slicer.items() if v))
    overrides = {}
    for k, v in opts.items():
        if "." in k:
            group, field = k.split(".", 1)
            overrides.setdefault(group, {})[field] = _number(v)
        else:
            overrides[k] = _number(v)
    rep = mwfc.estimate_energy(obj, material, printer, scale, overrides, backend=backend,
                               **slicer)
    _msg(mwfc.format_energy_report(rep))


def _pose(doc, obj, opts, scale, out):
    angles = opts.get("angles")
    if angles is not None:
        angles = [float(a) for a in angles.split(",")]
    feat = mwfc.pose_mesh_object(doc, obj, opts["rig"], opts.get("preset"), angles,
                                 float(opts.get("t", 1.0)), scale)
    _msg(feat.Label2)
    if out:
        feat.Mesh.write(out)
        _msg("wrote %s" % out)


def _grasp(doc, obj, opts, scale, out):
    r = mwfc.grasp_space_objects(doc, obj, opts["rig"], opts.get("preset"),
                                 int(opts.get("steps", 4)), scale=scale)
    _msg(r["hull"].Label2)
    if out:
        r["hull"].Mesh.write(out)
        _msg("wrote %s" % out)


def _mask(doc, obj, opts, scale, out):
    layer = opts.get("layer")
    mask, info = mwfc.layer_mask(obj, None if layer is None else int(layer),
                                 int(opts.get("resolution", 256)),
                                 float(opts["layer_height_mm"]), scale=scale,
                                 frame=opts.get("frame", "model"),
                                 mode=opts.get("mode", "coverage"))
    _msg(mwfc.format_mask(mask, info))
    if out:
        mask.save_png(out)
        _msg("wrote %s" % out)


def _slice(doc, obj, opts, scale, out):
    feat = mwfc.slice_object(doc, obj, layer_height=float(opts["layer_height_mm"]), scale=scale)
    _msg(feat.Label2)
    if out:
        feat.Shape.exportBrep(out)
        _msg("wrote %s" % out)


ACTIONS = {"energy": _energy, "pose": _pose, "grasp": _grasp, "mask": _mask, "slice": _slice}
