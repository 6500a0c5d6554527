#!/usr/bin/env python3
"""How far the mesh model (`morphwatt energy MESH`) is from what a real slicer prints:
each case is sliced by PrusaSlicer, its G-code timed by `morphwatt gcode` (within
0.5 % of PrusaSlicer's own estimate, BENCHMARKS.md "G-code estimate"), and the same
mesh estimated by `morphwatt energy` at the same settings. Issue 18's baseline.

    python3 benches/slicer_gap.py [--morphwatt BIN] [--prusa prusa-slicer] [--json]

Both sides get the same layer height (also the first layer's), perimeters, infill
pattern and density, line width, temperatures, travel speed and the same firmware
limits (the `mk3s` profile's, read from data/printers/mk3s.json and written into
PrusaSlicer's G-code as its M201-M205). Three setting sets per mesh:

* plain: one speed for every feature, no solid top or bottom layers, no solid
  infill of small regions, no skirt, no retraction, no cooling slowdown, on both
  sides (the features switched off, to see the walls and infill alone).
* one-speed: PrusaSlicer's defaults for solid layers (3 + 3), small regions
  (70 mm^2), skirt, retraction and cooling slowdown, and the model's (the same
  defaults), one speed for every feature.
* defaults: as one-speed with each side's default speed per feature (the model's
  are PrusaSlicer 2.5's): the gap a user meets who prints with the slicer's
  defaults.

Printed per case: time, filament and energy of the mesh model over those of the
G-code (1.000 = the same). Machine and material: the `mk3s` profile and PLA for both
(the same printer power model, so the energy ratio shows the time and filament
gaps, not two power models).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

LAYER = 0.2
WIDTH = 0.4
SPEED = 40.0
TRAVEL = 150.0
NOZZLE_C = 215
BED_C = 60
PERIMETERS = 2
MODES = ("plain", "one-speed", "defaults")
DENSITY = 20
# morphwatt's infill pattern -> PrusaSlicer's name for it.
PATTERN = ("triangles", "triangles")

# Every feature's speed, so that "one speed" means one speed in PrusaSlicer.
SPEED_KEYS = ["perimeter-speed", "external-perimeter-speed", "small-perimeter-speed",
              "infill-speed", "solid-infill-speed", "top-solid-infill-speed",
              "gap-fill-speed", "bridge-speed", "first-layer-speed",
              "support-material-speed", "support-material-interface-speed"]


def meshes(bin_, work):
    """(name, path, --scale for morphwatt and PrusaSlicer) of the cases."""
    out = []
    for shape, size in (("box", "30,20,15"), ("sphere", "15"), ("torus", "15,5")):
        p = os.path.join(work, shape + ".stl")
        subprocess.run([bin_, "generate", shape, p, "--size", size], check=True,
                       capture_output=True)
        out.append((shape, p, 1.0))
    data = os.path.join(ROOT, "tests", "data")
    out.append(("softfinger_cable", os.path.join(data, "softfinger_cable.stl"), 1.0))
    out.append(("torus_obj_x10", os.path.join(data, "torus.obj"), 10.0))
    out.append(("webxr_hand_open", os.path.join(data, "hand_webxr_right.obj"), 1000.0))
    return out


def machine_limits():
    """PrusaSlicer's machine-limit options for the mk3s profile (normal,silent)."""
    with open(os.path.join(ROOT, "data", "printers", "mk3s.json")) as f:
        lim = json.load(f)["limits"]
    out = []
    for i, ax in enumerate("xyze"):
        out += ["--machine-max-feedrate-" + ax, "%g,%g" % ((lim["max_feedrate_mm_s"][i],) * 2),
                "--machine-max-acceleration-" + ax, "%g,%g" % ((lim["max_accel_mm_s2"][i],) * 2),
                "--machine-max-jerk-" + ax, "%g,%g" % ((lim["jerk_mm_s"][i],) * 2)]
    for key, name in (("accel_print_mm_s2", "extruding"), ("accel_retract_mm_s2", "retracting"),
                      ("accel_travel_mm_s2", "travel")):
        out += ["--machine-max-acceleration-" + name, "%g,%g" % ((lim[key],) * 2)]
    return out + ["--machine-limits-usage", "emit_to_gcode"]


def prusa_args(mode):
    a = ["--layer-height", str(LAYER), "--first-layer-height", str(LAYER),
         "--perimeters", str(PERIMETERS), "--fill-density", "%d%%" % DENSITY,
         "--fill-pattern", PATTERN[1], "--extrusion-width", str(WIDTH),
         "--first-layer-extrusion-width", str(WIDTH),
         "--temperature", str(NOZZLE_C), "--first-layer-temperature", str(NOZZLE_C),
         "--bed-temperature", str(BED_C), "--first-layer-bed-temperature", str(BED_C),
         "--travel-speed", str(TRAVEL), "--filament-diameter", "1.75",
         "--bed-shape", "0x0,250x0,250x210,0x210", "--gcode-flavor", "marlin2"]
    a += machine_limits()
    if mode != "defaults":
        for k in SPEED_KEYS:
            a += ["--" + k, str(SPEED)]
    if mode == "plain":
        a += ["--top-solid-layers", "0", "--bottom-solid-layers", "0",
              "--top-solid-min-thickness", "0", "--bottom-solid-min-thickness", "0",
              "--skirts", "0", "--retract-length", "0", "--slowdown-below-layer-time", "0",
              "--solid-infill-below-area", "0"]
    return a


def model_args(mode):
    a = []
    if mode != "defaults":
        a += ["--speed", str(SPEED)]
    if mode == "plain":
        a += ["--top-solid-layers", "0", "--bottom-solid-layers", "0",
              "--solid-infill-below-area", "0", "--skirts", "0", "--retract-length", "0",
              "--min-layer-time", "0"]
    return a


def run_json(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError("%s failed: %s" % (" ".join(cmd), p.stderr.strip()[-500:]))
    return json.loads(p.stdout)


def case(bin_, prusa, name, mesh, scale, mode, work):
    gcode = os.path.join(work, "%s_%s.gcode" % (name, mode))
    cmd = [prusa, "--export-gcode", "--center", "125,105", "--scale", str(scale)]
    cmd += prusa_args(mode) + ["-o", gcode, mesh]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0 or not os.path.isfile(gcode):
        raise RuntimeError("prusa-slicer failed on %s: %s" % (name, (p.stdout + p.stderr)[-500:]))
    g = run_json([bin_, "gcode", gcode, "--printer", "mk3s", "--material", "pla", "--json"])
    m = run_json([bin_, "energy", mesh, "--scale", str(scale), "--material", "pla",
                  "--printer", "mk3s", "--layer-height", str(LAYER),
                  "--travel-speed", str(TRAVEL), "--nozzle-temp", "%dC" % NOZZLE_C,
                  "--bed-temp", "%dC" % BED_C, "--infill", PATTERN[0],
                  "--density", str(DENSITY), "--line-width", str(WIDTH),
                  "--perimeters", str(PERIMETERS), "--json"] + model_args(mode))
    return {
        "case": name, "mode": mode,
        "gcode_time_s": g["time_s"], "model_time_s": m["print_time_s"],
        "gcode_filament_mm": g["filament_mm"], "model_filament_mm": m["filament_mm"],
        "gcode_energy_kj": g["energy_kj"]["total"], "model_energy_kj": m["energy_kj"]["total"],
        "slicer_time_s": g.get("slicer_time_s"),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--morphwatt", default=os.path.join(ROOT, "target", "release", "morphwatt"))
    ap.add_argument("--prusa", default="prusa-slicer")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--only", help="comma-separated case names to run (default: all)")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as work:
        only = set(a.only.split(",")) if a.only else None
        for name, mesh, scale in meshes(a.morphwatt, work):
            if only is not None and name not in only:
                continue
            for mode in MODES:
                rows.append(case(a.morphwatt, a.prusa, name, mesh, scale, mode, work))
    if a.json:
        print(json.dumps(rows, indent=1))
        return 0
    print("| case | settings | G-code time (s) | model / G-code: time | filament | energy |")
    print("|---|---|---:|---:|---:|---:|")
    for r in rows:
        print("| %s | %s | %.0f | %.3f | %.3f | %.3f |" % (
            r["case"], r["mode"], r["gcode_time_s"], r["model_time_s"] / r["gcode_time_s"],
            r["model_filament_mm"] / r["gcode_filament_mm"],
            r["model_energy_kj"] / r["gcode_energy_kj"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
