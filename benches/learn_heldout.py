#!/usr/bin/python3
"""A trained model against the physics model on held-out poses (BENCHMARKS.md,
"Learning the energy"): every kept pose of a data set written with --keep-meshes
is predicted by `morphwatt predict` at the settings it drew, and compared with its
physics labels.

    morphwatt dataset HAND --rig RIG --poses 10 --seed 99 --preset-steps 0 \\
        --keep-meshes --out /tmp/heldout
    benches/learn_heldout.py target/release/morphwatt MODEL /tmp/heldout

Prints per pose the physics and predicted totals (kJ) and the relative error,
then the median and worst error of the totals and the per-layer R^2 and mean
absolute error. Needs numpy (Debian's python3-numpy).
"""
import json
import subprocess
import sys

import numpy as np

FLAGS = ["--perimeter-speed", "--external-perimeter-speed", "--small-perimeter-speed",
         "--infill-speed", "--solid-infill-speed", "--top-solid-infill-speed",
         "--support-material-speed", "--first-layer-speed", "--skirt-speed"]


def main(binary, model, d):
    m = json.load(open(d + "/manifest.json"))
    errors, ys, ps = [], [], []
    for s in m["samples"]:
        if "mesh" not in s["files"]:
            sys.exit(f"{d}: written without --keep-meshes")
        st = s["settings"]
        cmd = [binary, "predict", model, d + "/" + s["files"]["mesh"]["name"], "--json",
               "--material", m["material"], "--printer", m["printer"],
               "--nozzle-temp", repr(st["nozzle_temp_k"]),
               "--temp-gradient", repr(st["temp_gradient_k_mm"]),
               "--layer-height", repr(st["layer_height_mm"])]
        for flag, v in zip(FLAGS, m["speeds_mm_s"]):
            cmd += [flag, repr(v * st["speed_factor"])]
        p = json.loads(subprocess.run(cmd, capture_output=True, check=True).stdout)
        y = np.load(d + "/" + s["files"]["labels"]["name"])[:, 0]
        pe = np.array([layer["energy_j"] for layer in p["layers"]])
        ys.append(y)
        ps.append(pe)
        errors.append(p["total_kj"] * 1e3 / s["total_j"] - 1)
        print(f'{s["index"]:4d} {s["total_j"] / 1e3:9.1f} {p["total_kj"]:9.1f} '
              f'{100 * errors[-1]:+6.2f} %{"  extrapolated" if p["extrapolated"] else ""}')
    y, pe = np.concatenate(ys), np.concatenate(ps)
    r2 = 1 - ((y - pe) ** 2).sum() / ((y - y.mean()) ** 2).sum()
    e = np.abs(errors)
    print(f"total energy: median {100 * np.median(e):.2f} %, worst {100 * e.max():.2f} %; "
          f"per layer R^2 {r2:.4f}, MAE {np.abs(y - pe).mean():.1f} J")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
