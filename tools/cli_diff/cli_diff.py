#!/usr/bin/env python3
"""Run every `morphwatt` subcommand with an old and a new binary on the same
inputs and compare what they print and write.

    cli_diff.py OLD_BIN NEW_BIN

Each case runs in its own working folder per binary (WORK/old, WORK/new) with
the same relative output paths, so paths printed in the outputs are equal.
`--json` outputs are parsed and compared value by value after the deliberate
format changes listed in CHANGES.md are applied to the old output (the
`estimate` mapping of the demo's JSON) and wall-clock timings are dropped;
human text is compared line by line (timings masked where a command prints
them); written files are compared byte for byte; refused inputs by exit status
and message. The summary ends with one line per outcome; the exit status is 1
when anything differs beyond the documented changes.

Inputs: the meshes of ../shared/data/meshes (beside the repository, or
/work/shared/data/meshes), else tests/data; the rigs of data/rigs; a G-code
file sliced by prusa-slicer when it is installed (else a synthetic one); a
synthetic power log; a socat pty pair for `meter` when socat is installed.
Environment: CLI_DIFF_WORK (the scratch folder, default a new temporary one),
CLI_DIFF_QUICK=1 (three meshes instead of all).
"""

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))


def find_meshes():
    for d in (os.path.join(REPO, "..", "shared", "data", "meshes"),
              "/work/shared/data/meshes",
              os.path.join(REPO, "tests", "data")):
        if os.path.isdir(d) and any(f.endswith((".obj", ".stl", ".off")) for f in os.listdir(d)):
            return os.path.abspath(d)
    sys.exit("no mesh folder found")


# ---------------------------------------------------------------- running

class Side:
    """One binary and its working folder."""

    def __init__(self, name, binary, work):
        self.name, self.binary = name, binary
        self.cwd = os.path.join(work, name)
        os.makedirs(self.cwd, exist_ok=True)

    def run(self, args, timeout=900):
        t0 = time.time()
        p = subprocess.run([self.binary] + [str(a) for a in args], cwd=self.cwd,
                           capture_output=True, timeout=timeout)
        return p.returncode, p.stdout.decode("utf-8", "replace"), \
            p.stderr.decode("utf-8", "replace"), time.time() - t0

    def path(self, rel):
        return os.path.join(self.cwd, rel)


# ---------------------------------------------------------------- normalising

def drop(doc, paths):
    """`doc` without the keys at `paths` ("a.b", "list[].key")."""
    for p in paths:
        _drop(doc, p.split("."))
    return doc


def _drop(node, parts):
    if not parts or node is None:
        return
    head, rest = parts[0], parts[1:]
    if head.endswith("[]"):
        key = head[:-2]
        items = node.get(key) if key else node
        for it in items or []:
            _drop(it, rest) if rest else None
        return
    if not isinstance(node, dict) or head not in node:
        return
    if rest:
        _drop(node[head], rest)
    else:
        del node[head]


def kj_of_joules(b):
    """An old `Breakdown` JSON (J, `*_j` keys) as the new `energy_kj` object,
    with the same floating-point operations as `Breakdown::to_kj`."""
    heaters = b["heat_up_j"] + b["bed_j"] + b["hot_end_j"]
    total = b["melting_j"] + heaters + b["motion_j"] + b["idle_j"]
    return {"melting": b["melting_j"] / 1e3, "heat_up": b["heat_up_j"] / 1e3,
            "bed": b["bed_j"] / 1e3, "hot_end": b["hot_end_j"] / 1e3,
            "heaters": heaters / 1e3, "motion": b["motion_j"] / 1e3,
            "idle": b["idle_j"] / 1e3, "total": total / 1e3}


def estimate_in_kj(e):
    """CHANGES.md 3: a serialized `model::Estimate` of the old binary with its
    energies in kJ under the new keys."""
    if e is None or "energy" not in e:
        return e
    e["energy_kj"] = kj_of_joules(e.pop("energy"))
    if "eq27_melting_j" in e:
        v = e.pop("eq27_melting_j")
        e["eq27_melting_kj"] = None if v is None else v / 1e3
    for layer in e.get("layers", []):
        if "energy" in layer:
            layer["energy_kj"] = kj_of_joules(layer.pop("energy"))
    return e


def demo_mapping(doc):
    for p in doc.get("poses", []):
        estimate_in_kj(p.get("estimate"))
    return doc


def differences(a, b, path="", out=None, limit=8):
    """Where two parsed JSON values differ: [(path, old, new)]."""
    out = [] if out is None else out
    if len(out) >= limit:
        return out
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a:
                out.append((f"{path}.{k}", "<missing>", short(b[k])))
            elif k not in b:
                out.append((f"{path}.{k}", short(a[k]), "<missing>"))
            else:
                differences(a[k], b[k], f"{path}.{k}", out, limit)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append((f"{path}[]", f"{len(a)} items", f"{len(b)} items"))
        for i, (x, y) in enumerate(zip(a, b)):
            differences(x, y, f"{path}[{i}]", out, limit)
    elif a != b or type(a) is not type(b) and not (isinstance(a, (int, float)) and isinstance(b, (int, float))):
        out.append((path or ".", short(a), short(b)))
    return out


def short(v):
    s = json.dumps(v)
    return s if len(s) < 80 else s[:77] + "..."


def padded_layers(text):
    """layer index padded (CHANGES.md 9)"""
    return re.sub(r"^  layer (\d+): (.* J measured, )", lambda m: f"  layer {int(m.group(1)):>4}: {m.group(2)}",
                  text, flags=re.M)


TIMES = re.compile(r"\d+\.\d+ s\b")


def mask_times(text):
    return TIMES.sub("<t> s", text)


# ---------------------------------------------------------------- the cases

class Diff:
    def __init__(self, old, new, work):
        self.old, self.new, self.work = old, new, work
        self.rows = []   # (outcome, case, detail)

    def note(self, outcome, case, detail=""):
        self.rows.append((outcome, case, detail))
        print(f"{outcome:<10} {case}" + (f"\n           {detail}" if detail else ""), flush=True)

    def both(self, args, **kw):
        return self.old.run(args, **kw), self.new.run(args, **kw)

    def json_case(self, name, args, timing=(), mapping=None, changes=None, files=()):
        """Compare the `--json` of `args` (timing keys dropped, `mapping`
        applied to the old document) and then the `files` written."""
        (so, oo, eo, to), (sn, on, en, tn) = self.both(args)
        if so != 0 or sn != 0:
            if so == sn:
                self.note("same" if eo.strip() == en.strip() else "DIFFERENT", name,
                          f"both exit {so}" + ("" if eo.strip() == en.strip() else f": old {eo.strip()!r}, new {en.strip()!r}"))
            else:
                self.note("DIFFERENT", name, f"exit {so} -> {sn}: {eo.strip()[:200]!r} / {en.strip()[:200]!r}")
            return None
        try:
            a, b = json.loads(oo), json.loads(on)
        except ValueError as e:
            self.note("DIFFERENT", name, f"not JSON: {e}")
            return None
        drop(a, timing)
        drop(b, timing)
        applied = []
        if mapping is not None:
            a = mapping(a)
            applied.append(changes or "mapping")
        if not on.startswith("{\n") and not on.startswith("[\n"):
            self.note("DIFFERENT", name, "new --json is not pretty-printed")
            return None
        if not (oo.startswith("{\n") or oo.startswith("[\n")):
            applied.append("compact -> pretty (CHANGES.md 1)")
        d = differences(a, b)
        if d:
            self.note("DIFFERENT", name, "; ".join(f"{p}: {x} -> {y}" for p, x, y in d))
        else:
            self.note("same*" if applied else "same", name, ", ".join(applied))
        self.files_case(name, files)
        return b

    def text_case(self, name, args, timings=False, files=(), old_mapping=None):
        (so, oo, eo, _), (sn, on, en, _) = self.both(args)
        if timings:
            oo, on = mask_times(oo), mask_times(on)
        if old_mapping:
            oo = old_mapping(oo)
        if so != sn:
            self.note("DIFFERENT", name, f"exit {so} -> {sn}: {en.strip()[:300]!r}")
        elif oo != on:
            ol, nl = oo.splitlines(), on.splitlines()
            first = next((i for i, (x, y) in enumerate(zip(ol, nl)) if x != y), min(len(ol), len(nl)))
            self.note("DIFFERENT", name, f"line {first + 1}: {ol[first:first + 1]} -> {nl[first:first + 1]}")
        elif so != 0:
            self.note("same" if eo == en else "DIFFERENT", name, f"both exit {so}")
        else:
            self.note("same*" if old_mapping else "same", name, "text" + (" (timings masked)" if timings else "")
                      + (f", {old_mapping.__doc__.strip()}" if old_mapping else ""))
        self.files_case(name, files)

    def files_case(self, name, files):
        for f in files:
            po, pn = self.old.path(f), self.new.path(f)
            if not os.path.exists(po) or not os.path.exists(pn):
                self.note("DIFFERENT", f"{name}: file {f}", f"old {os.path.exists(po)}, new {os.path.exists(pn)}")
            elif open(po, "rb").read() != open(pn, "rb").read():
                self.note("DIFFERENT", f"{name}: file {f}", "bytes differ")
            else:
                self.note("same", f"{name}: file {f}", "bytes")

    def refused(self, name, args, expect_change=None, documented=None):
        """A refused input: the same exit status, and the new message the old
        one (CHANGES.md 5: a flag named at the end, or moved there from the
        front of a library message), unless the change is `documented`."""
        (so, _, eo, _), (sn, _, en, _) = self.both(args)
        eo, en = eo.strip(), en.strip()
        if so == 0 and sn == 0:
            self.note("DIFFERENT", name, "accepted by both: not a refused input")
        elif so == 0 or sn == 0:
            self.note("DIFFERENT", name, f"accepted by one: exit {so} -> {sn}")
        elif expect_change and (so, sn) == expect_change:
            self.note("same*", name, f"exit {so} -> {sn} (documented); new: {en.splitlines()[0] if en else ''}")
        elif so != sn:
            self.note("DIFFERENT", name, f"exit {so} -> {sn}: {en[:200]!r}")
        elif eo == en:
            self.note("same", name, f"exit {so}")
        elif re.fullmatch(re.escape(eo) + r" \(--[a-z-]+\)", en):
            self.note("same*", name, f"exit {so}, flag named: {en[len(eo):].strip()} (CHANGES.md 5)")
        elif flag_moved(eo) == en:
            self.note("same*", name, f"exit {so}, flag moved to the end (CHANGES.md 5)")
        elif documented:
            self.note("same*", name, f"exit {so}, message reworded (CHANGES.md {documented})")
        else:
            self.note("changed", name, f"exit {so}: {eo!r} -> {en!r}")


def flag_moved(message):
    """CHANGES.md 5: `invalid argument: --flag X ...` as the new
    `invalid argument: flag X ... (--flag)`."""
    m = re.match(r"(.*invalid argument: )--([a-z-]+) (.*)", message, re.S)
    return f"{m.group(1)}{m.group(2)} {m.group(3)} (--{m.group(2)})" if m else None


# ---------------------------------------------------------------- inputs

def vertices_of_obj(path):
    out = []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                out.append([float(x) for x in line.split()[1:4]])
    return out


def synthetic_gcode(path):
    """A PrusaSlicer-like file: 10 layers of a 20 mm square with perimeter and
    a zig-zag, heaters set and waited for, the slicer's own estimates."""
    lines = ["; generated by PrusaSlicer 2.5.0+linux-x64 on 2024-01-01 at 00:00:00 UTC",
             "M140 S60", "M104 S215", "M190 S60", "M109 S215", "G28", "G90", "M83",
             "G1 Z0.2 F600"]
    e = 0.0
    for k in range(10):
        z = 0.2 * (k + 1)
        lines += [";LAYER_CHANGE", f";Z:{z:.1f}", f"G1 Z{z:.1f} F600"]
        pts = [(0, 0), (20, 0), (20, 20), (0, 20), (0, 0)]
        lines.append("G1 X0 Y0 F9000")
        for x, y in pts[1:]:
            lines.append(f"G1 X{x} Y{y} E0.8 F1800")
        for i in range(1, 20, 2):
            lines.append(f"G1 X{i} Y0.5 F9000")
            lines.append(f"G1 X{i} Y19.5 E0.7 F2400")
        e += 1
    lines += ["M104 S0", "M140 S0", "M84",
              "; filament used [mm] = 150.0",
              "; estimated printing time (normal mode) = 2m 30s"]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def power_log(path, layers_path):
    """1 Hz samples over 200 s with a marked gap and a long unmarked hole,
    and layer start times every 20 s."""
    rows = ["time_s,power_w,event"]
    t = 1000.0
    for i in range(200):
        if i == 60:
            rows.append(f"{t:.3f},,gap")
            t += 5
            rows.append(f"{t:.3f},,reconnected")
        if i == 120:
            t += 30
        rows.append(f"{t:.3f},{150 + 40 * ((i // 7) % 3) + 0.25 * i:.3f},")
        t += 1.0
    rows.append(f"{t:.3f},,stop")
    with open(path, "w") as f:
        f.write("\n".join(rows) + "\n")
    with open(layers_path, "w") as f:
        f.write("layer,time_s\n" + "".join(f"{k},{1000 + 20 * k}\n" for k in range(8)))


def dh_chain(path):
    json.dump({"convention": "standard", "joints": [
        {"a": 0.0, "alpha": 1.5707963267948966, "d": 0.1, "theta": 0.0, "type": "revolute",
         "limits": [-1.0, 1.0], "name": "base"},
        {"a": 0.4, "alpha": 0.0, "d": 0.0, "theta": 0.0, "type": "revolute", "name": "shoulder"},
        {"a": 0.3, "alpha": 0.0, "d": 0.0, "theta": 0.0, "type": "revolute", "limits": [-0.5, 0.5]},
        {"a": 0.0, "alpha": 0.0, "d": 0.05, "theta": 0.0, "type": "prismatic", "limits": [0, 0.2]}]},
        open(path, "w"))


def handles(mesh, path):
    v = vertices_of_obj(mesh)
    order = sorted(range(len(v)), key=lambda i: v[i][2])
    lo, hi = v[order[0]][2], v[order[-1]][2]
    h = hi - lo
    fixed = [i for i in order if v[i][2] < lo + 0.15 * h]
    moved = [{"index": i, "position": [v[i][0] + 0.05 * h, v[i][1], v[i][2] + 0.1 * h]}
             for i in order[-5:]]
    json.dump({"fixed": fixed, "moved": moved}, open(path, "w"))


def meter_case(d):
    """`meter --protocol csv` on a socat pty pair fed 6 samples (and a garbage
    line): the logs compared without their (host clock) stop row times."""
    if shutil.which("socat") is None:
        d.note("skipped", "meter --protocol csv", "socat not installed")
        return
    logs = {}
    for side in (d.old, d.new):
        a, b = side.path("pty_a"), side.path("pty_b")
        soc = subprocess.Popen(["socat", f"pty,raw,echo=0,link={a}", f"pty,raw,echo=0,link={b}"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(100):
            if os.path.exists(a) and os.path.exists(b):
                break
            time.sleep(0.05)
        log = side.path("meter.csv")
        if os.path.exists(log):
            os.remove(log)
        meter = subprocess.Popen([side.binary, "meter", "--port", a, "--protocol", "csv",
                                  "--samples", "6", "--out", "meter.csv", "--timeout", "1"],
                                 cwd=side.cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)

        def push():
            time.sleep(0.5)
            with open(b, "w") as f:
                for i in range(8):
                    f.write(f"{2000 + 0.5 * i},{20 + 1.25 * i}\n" + ("not a sample\n" if i == 2 else ""))
                    f.flush()
                    time.sleep(0.1)
        th = threading.Thread(target=push)
        th.start()
        try:
            out, err = meter.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            meter.kill()
            out, err = meter.communicate()
        th.join()
        soc.terminate()
        soc.wait()
        logs[side.name] = (meter.returncode, open(log).read() if os.path.exists(log) else "",
                           err.decode())
    (so, lo, eo), (sn, ln, en) = logs["old"], logs["new"]
    if so != sn or lo != ln:
        d.note("DIFFERENT", "meter --protocol csv", f"exit {so} -> {sn}; logs {'equal' if lo == ln else 'differ'}")
    else:
        d.note("same", "meter --protocol csv", f"exit {so}, log of {lo.count(chr(10))} rows, stderr "
               + ("equal" if eo == en else "differs"))


def broken_pipe(d, mesh):
    """`inspect MESH` into a pipe whose reader is gone (CHANGES.md 6)."""
    for side in (d.old, d.new):
        r, w = os.pipe()
        os.close(r)
        p = subprocess.run([side.binary, "inspect", mesh], stdout=w, stderr=subprocess.PIPE)
        os.close(w)
        err = p.stderr.decode()
        side.pipe = (p.returncode, "panicked" in err)
    (so, po), (sn, pn) = d.old.pipe, d.new.pipe
    outcome = "same*" if (sn, pn) == (0, False) else "DIFFERENT"
    d.note(outcome, "inspect into a closed pipe",
           f"old: exit {so}{', panicked' if po else ''}; new: exit {sn}{', panicked' if pn else ''} (CHANGES.md 6)")


def help_texts(d):
    """Every `--help`: not compared as a pass/fail (the flags of the shared
    groups are new on some commands), the differences listed in help.diff."""
    cmds = ["", "demo", "inspect", "convert", "morph", "mvee", "pose", "grasp-space", "slice",
            "layer-error", "gcode", "energy", "meter", "integrate", "generate", "fk", "scad"]
    import difflib
    report = []
    for c in cmds:
        args = ([c] if c else []) + ["--help"]
        (_, oo, _, _), (_, on, _, _) = d.both(args)
        if oo != on:
            diff = list(difflib.unified_diff(oo.splitlines(), on.splitlines(),
                                             f"old {c or 'morphwatt'}", f"new {c or 'morphwatt'}", lineterm="", n=0))
            report += diff
            body = [l for l in diff if not l.startswith(("+++", "---", "@@"))]
            added = [l[1:].split()[0] for l in body if l.startswith("+") and l[1:].strip().startswith("--")]
            removed = [l[1:].split()[0] for l in body if l.startswith("-") and l[1:].strip().startswith("--")]
            gone = sorted(set(removed) - set(added))
            new = sorted(set(added) - set(removed))
            d.note("help", f"{c or 'morphwatt'} --help",
                   f"{len(diff)} diff lines; new flags {new or 'none'}; flags gone {gone or 'none'}")
        else:
            d.note("same", f"{c or 'morphwatt'} --help")
    with open(os.path.join(d.work, "help.diff"), "w") as f:
        f.write("\n".join(report) + "\n")


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    old_bin, new_bin = (os.path.abspath(p) for p in sys.argv[1:3])
    for b in (old_bin, new_bin):
        if not os.access(b, os.X_OK):
            sys.exit(f"not an executable: {b}")
    work = os.environ.get("CLI_DIFF_WORK") or tempfile.mkdtemp(prefix="cli_diff.")
    work = os.path.abspath(work)
    for s in ("old", "new", "in"):
        shutil.rmtree(os.path.join(work, s), ignore_errors=True)
    d = Diff(Side("old", old_bin, work), Side("new", new_bin, work), work)
    inp = os.path.join(work, "in")
    os.makedirs(inp)
    meshes_dir = find_meshes()
    meshes = sorted(os.path.join(meshes_dir, f) for f in os.listdir(meshes_dir)
                    if f.endswith((".obj", ".stl", ".off")))
    if os.environ.get("CLI_DIFF_QUICK") == "1":
        keep = ("torus.obj", "hand_webxr_right.obj", "softfinger_cable.stl")
        meshes = [m for m in meshes if os.path.basename(m) in keep]
    print(f"old {old_bin}\nnew {new_bin}\nmeshes {meshes_dir} ({len(meshes)})\nwork {work}\n", flush=True)
    rig = os.path.join(REPO, "data", "rigs", "hand_webxr_right.rig.json")
    hand = next((m for m in meshes if m.endswith("hand_webxr_right.obj")),
                os.path.join(REPO, "data", "meshes", "hand_webxr_right.obj"))
    torus = next((m for m in meshes if m.endswith("torus.obj")), meshes[0])

    # Measures of every mesh (from the new binary) to pick layer heights.
    info = {}
    for m in meshes:
        s, out, _, _ = d.new.run(["inspect", "--json", m])
        if s == 0:
            info[m] = json.loads(out)

    # ---- mesh: inspect, convert, generate
    for m in meshes:
        b = os.path.basename(m)
        d.json_case(f"inspect --json {b}", ["inspect", "--json", m])
        d.text_case(f"inspect {b}", ["inspect", m])
    d.json_case("inspect --json --keep-vertices torus", ["inspect", "--json", "--keep-vertices", torus])
    for ext, extra in (("stl", []), ("obj", []), ("off", []), ("stl", ["--ascii"])):
        name = f"conv{'_ascii' if extra else ''}.{ext}"
        d.text_case(f"convert torus -> {name}", ["convert", torus, name] + extra, files=[name])
    d.text_case("convert --subdivide 1", ["convert", hand, "sub.obj", "--subdivide", "1"], files=["sub.obj"])
    for shape, size in (("box", "10,20,30"), ("sphere", "7"), ("torus", "10,3")):
        d.text_case(f"generate {shape}", ["generate", shape, f"{shape}.stl", "--size", size, "--segments", "24"],
                    files=[f"{shape}.stl"])
    subprocess.run([new_bin, "generate", "box", os.path.join(inp, "box.stl"), "--size", "20,20,10"], check=True)

    # ---- mvee
    for m in meshes:
        b = os.path.basename(m)
        d.json_case(f"mvee --json {b}", ["mvee", "--json", m], timing=["time_s"])
    d.text_case("mvee torus", ["mvee", torus], timings=True)
    pts = os.path.join(inp, "points.xyz")
    with open(pts, "w") as f:
        f.write("# a few points\n" + "".join(f"{i % 3} {i % 5 * 0.5} {i % 7 * 0.25}\n" for i in range(40)))
    d.json_case("mvee --json points.xyz --tol 1e-9", ["mvee", "--json", pts, "--tol", "1e-9"], timing=["time_s"])

    # ---- slice, layer-error
    slice_timing = ["time_s", "mask_time_s", "support_time_s", "infill_time_s"]
    for m, v in info.items():
        b = os.path.basename(m)
        h = (v["aabb"]["max"][2] - v["aabb"]["min"][2]) / 30
        d.json_case(f"slice --json {b}", ["slice", m, "--layer-height", repr(h), "--json"], timing=slice_timing)
    tz = info.get(torus)
    th = (tz["aabb"]["max"][2] - tz["aabb"]["min"][2]) / 12 if tz else 0.1
    d.json_case("slice torus --supports --infill grid --points --features 2 --masks",
                ["slice", torus, "--layer-height", repr(th), "--json", "--supports", "--support-angle", "40",
                 "--infill", "grid", "--density", "30", "--line-width", repr(th), "--points",
                 "--features", "2", "--masks", "masks", "--resolution", "16"],
                timing=slice_timing, files=[f"masks/layer_{k:04d}.png" for k in range(3)])
    d.json_case("slice torus --adaptive --cusp", ["slice", torus, "--adaptive", f"{th / 4!r},{th!r}",
                                                   "--cusp", repr(th / 3), "--json"], timing=slice_timing)
    d.text_case("slice torus --infill trihexagon --supports (text)",
                ["slice", torus, "--layer-height", repr(th), "--infill", "trihexagon", "--line-width",
                 repr(th), "--supports", "--masks", "m2"], timings=True)
    sub = os.path.join(inp, "sub.obj")
    subprocess.run([new_bin, "convert", hand, sub, "--subdivide", "1"], check=True)
    hz = info.get(hand)
    hh = (hz["aabb"]["max"][2] - hz["aabb"]["min"][2]) / 20 if hz else 0.005
    d.json_case("layer-error hand vs subdivided", ["layer-error", hand, sub, "--layer-height", repr(hh), "--json"],
                timing=["time_s"])
    d.text_case("layer-error (text)", ["layer-error", hand, sub, "--layer-height", repr(hh)], timings=True)

    # ---- energy (closed meshes, scaled to 40 mm), gcode
    closed = [m for m, v in info.items() if v["watertight"]]
    for m in closed[:6]:
        v = info[m]
        ext = max(a - b for a, b in zip(v["aabb"]["max"], v["aabb"]["min"]))
        d.json_case(f"energy --json {os.path.basename(m)}",
                    ["energy", m, "--scale", repr(40 / ext), "--layer-height", "0.4", "--json"])
    if closed:
        m = closed[0]
        v = info[m]
        ext = max(a - b for a, b in zip(v["aabb"]["max"], v["aabb"]["min"]))
        args = ["energy", m, "--scale", repr(30 / ext), "--layer-height", "0.3", "--material", "pla",
                "--printer", "cr10", "--supports", "--support-angle", "50", "--infill", "grid", "--density",
                "15", "--nozzle-temp", "225C", "--bed-temp", "333.15", "--temp-gradient", "0.05", "--speed",
                "40", "--travel-speed", "120", "--perimeters", "3", "--line-width", "0.45", "--price", "0.2",
                "--min-layer-time", "8", "--ambient", "20C", "--filament-diameter", "1.75"]
        d.json_case(f"energy --json (every print flag) {os.path.basename(m)}", args + ["--json"])
        d.text_case(f"energy (text) {os.path.basename(m)}", args)
    gcode = os.path.join(inp, "part.gcode")
    if shutil.which("prusa-slicer"):
        p = subprocess.run(["prusa-slicer", "--export-gcode", "--output", gcode, os.path.join(inp, "box.stl")],
                           capture_output=True)
        if p.returncode != 0:
            synthetic_gcode(gcode)
    else:
        synthetic_gcode(gcode)
    synth = os.path.join(inp, "synthetic.gcode")
    synthetic_gcode(synth)
    for g in (gcode, synth):
        b = os.path.basename(g)
        d.json_case(f"gcode --json {b}", ["gcode", g, "--json"], timing=["elapsed_s"])
        d.text_case(f"gcode {b}", ["gcode", g, "--printer", "corexy", "--material", "petg", "--ambient", "25C"])

    # ---- power: integrate, meter
    log, layers = os.path.join(inp, "power.csv"), os.path.join(inp, "layers.csv")
    power_log(log, layers)
    d.json_case("integrate --json", ["integrate", log, "--json"])
    d.json_case("integrate --json --layers --max-gap 3", ["integrate", log, "--layers", layers, "--max-gap", "3",
                                                          "--json"])
    d.json_case("integrate --json --bridge-gaps --gcode", ["integrate", log, "--bridge-gaps", "--gcode", synth,
                                                           "--start", "1002", "--json"])
    d.text_case("integrate --layers (text)", ["integrate", log, "--layers", layers])
    d.text_case("integrate --gcode (text)", ["integrate", log, "--gcode", synth], old_mapping=padded_layers)
    meter_case(d)

    # ---- morph, fk, pose
    hjson = os.path.join(inp, "handles.json")
    handles(torus, hjson)
    morph_timing = ["timing"]
    d.json_case("morph --json arap torus", ["morph", torus, "--handles", hjson, "--out", "m1.obj", "--json"],
                timing=morph_timing, files=["m1.obj"])
    d.json_case("morph --json laplacian gauss soft", ["morph", torus, "--handles", hjson, "--out", "m2.off",
                                                      "--method", "laplacian", "--weights", "gauss", "--soft", "5",
                                                      "--json"], timing=morph_timing, files=["m2.off"])
    d.json_case("morph --json arap uniform --tolerance", ["morph", torus, "--handles", hjson, "--out", "m3.stl",
                                                          "--weights", "uniform", "--iterations", "4",
                                                          "--tolerance", "1e-3", "--json"],
                timing=morph_timing, files=["m3.stl"])
    d.text_case("morph (text)", ["morph", torus, "--handles", hjson, "--out", "m4.obj"], timings=True)
    dh = os.path.join(inp, "chain.json")
    dh_chain(dh)
    d.json_case("fk --json", ["fk", "--dh", dh, "--q", "0.3,-0.2,0.7,0.1", "--json"])
    d.text_case("fk (text)", ["fk", "--dh", dh, "--q", "1.5,-0.2,0.1,0.1"])
    pose_timing = ["setup_s", "poses[].solve_s"]
    d.json_case("pose --json --preset power --steps 2", ["pose", hand, "--rig", rig, "--preset", "power",
                                                        "--steps", "2", "--out", "p.stl", "--json"],
                timing=pose_timing, files=[f"p_{k:03d}.stl" for k in range(3)])
    dof = len(json.load(open(rig)).get("joints", [])) or 1
    s, out, _, _ = d.new.run(["pose", hand, "--rig", rig, "--preset", "power", "--out", "probe.stl", "--json"])
    if s == 0:
        dof = len(json.loads(out)["joints"])
    angles = ",".join(str(5 * (i % 4) - 2) for i in range(dof))
    d.json_case("pose --json --angles --degrees --t 0.5", ["pose", hand, "--rig", rig, "--angles", angles,
                                                          "--degrees", "--t", "0.5", "--iterations", "5",
                                                          "--out", "q.obj", "--json"],
                timing=pose_timing, files=["q.obj"])
    d.text_case("pose (text)", ["pose", hand, "--rig", rig, "--preset", "pinch", "--steps", "1", "--out", "r.off"],
                timings=True)

    # ---- grasp-space
    if hz:
        c = hz["centroid"]
        obj = os.path.join(inp, "object.xyz")
        with open(obj, "w") as f:
            for i in range(27):
                dx = [((i // 9) - 1) * 0.01, ((i // 3) % 3 - 1) * 0.01, (i % 3 - 1) * 0.01]
                f.write(" ".join(repr(c[k] + dx[k]) for k in range(3)) + "\n")
        d.json_case("grasp-space --json --preset power --steps 2 --hull --ellipsoids --object",
                    ["grasp-space", hand, "--rig", rig, "--preset", "power", "--steps", "2", "--hull", "g.stl",
                     "--ellipsoids", "e.stl", "--object", obj, "--json"], timing=["time_s"],
                    files=["g.stl", "e.stl"])
    d.json_case("grasp-space --json every preset --no-palm", ["grasp-space", hand, "--rig", rig, "--steps", "1",
                                                               "--no-palm", "--json"], timing=["time_s"])
    d.text_case("grasp-space (text)", ["grasp-space", hand, "--rig", rig, "--preset", "claw", "--steps", "1"],
                timings=True)

    # ---- scad
    d.json_case("scad --json rig --hull", ["scad", hand, "--rig", rig, "--preset", "power", "--scale", "1000",
                                           "--hull", "--steps", "2", "--name", "hand", "--out", "s1", "--json"],
                files=["s1/hand.scad", "s1/hand.stl", "s1/hand_hull.stl"])
    d.json_case("scad --json --angles --t --strict", ["scad", hand, "--rig", rig, "--angles", angles, "--degrees",
                                                      "--t", "0.25", "--strict", "--out", "s2", "--json"],
                files=["s2/hand_webxr_right.scad", "s2/hand_webxr_right.stl"])
    d.json_case("scad --json no rig", ["scad", torus, "--scale", "2", "--name", "t2", "--out", "s3", "--json"],
                files=["s3/t2.scad", "s3/t2.stl"])
    d.text_case("scad (text)", ["scad", torus, "--out", "s4"], files=["s4/torus.scad"])

    # ---- demo (CHANGES.md 3: the estimate's energies in kJ)
    demo_timing = ["setup_s", "poses[].seconds", "grasp_space.seconds"]
    d.json_case("demo --json --steps 1", ["demo", "--out", "demo1", "--steps", "1", "--mask-resolution", "32",
                                          "--json"], timing=demo_timing, mapping=demo_mapping,
                changes="estimate energy in kJ (CHANGES.md 3)",
                files=["demo1/pose_00.stl", "demo1/pose_01.stl", "demo1/grasp_space_hull.stl",
                       "demo1/masks.png", "demo1/energy_per_layer.png"])
    ro, rn = d.old.path("demo1/report.json"), d.new.path("demo1/report.json")
    if os.path.exists(ro) and os.path.exists(rn):
        a, b = demo_mapping(drop(json.load(open(ro)), demo_timing)), drop(json.load(open(rn)), demo_timing)
        diff = differences(a, b)
        d.note("DIFFERENT" if diff else "same*", "demo1/report.json",
               "; ".join(f"{p}: {x} -> {y}" for p, x, y in diff) or "estimate energy in kJ (CHANGES.md 3)")
    d.text_case("demo (text) --preset pinch --steps 1 --no-palm", ["demo", "--out", "demo2", "--preset", "pinch",
                                                                   "--steps", "1", "--no-palm",
                                                                   "--mask-resolution", "16"], timings=True)

    # ---- refused inputs: the same exit status, the message kept
    missing = os.path.join(inp, "missing.obj")
    box = os.path.join(inp, "box.stl")
    bad = [
        ("inspect a missing file", ["inspect", missing]),
        ("generate torus R <= r", ["generate", "torus", "x.stl", "--size", "3,5"]),
        ("generate box --size 1", ["generate", "box", "x.stl", "--size", "1"]),
        ("morph --soft 0", ["morph", torus, "--handles", hjson, "--out", "x.obj", "--soft", "0"]),
        ("morph --iterations 0", ["morph", torus, "--handles", hjson, "--out", "x.obj", "--iterations", "0"]),
        ("morph --tolerance -1", ["morph", torus, "--handles", hjson, "--out", "x.obj", "--tolerance=-1"]),
        ("mvee --tol 0", ["mvee", torus, "--tol", "0"]),
        ("fk --q wrong count", ["fk", "--dh", dh, "--q", "0.1"]),
        ("pose --t 2", ["pose", hand, "--rig", rig, "--preset", "power", "--t", "2", "--out", "x.stl"]),
        ("pose --steps 0", ["pose", hand, "--rig", rig, "--preset", "power", "--steps", "0", "--out", "x.stl"]),
        ("pose --iterations 0", ["pose", hand, "--rig", rig, "--preset", "power", "--iterations", "0",
                                 "--out", "x.stl"]),
        ("pose --strict out of limits", ["pose", hand, "--rig", rig, "--angles",
                                         ",".join(["3"] * dof), "--strict", "--out", "x.stl"]),
        ("pose --degrees without --angles", ["pose", hand, "--rig", rig, "--degrees", "--out", "x.stl"]),
        ("pose unknown preset", ["pose", hand, "--rig", rig, "--preset", "fist", "--out", "x.stl"]),
        ("grasp-space --steps 0", ["grasp-space", hand, "--rig", rig, "--steps", "0"]),
        ("slice --layer-height 0", ["slice", torus, "--layer-height", "0"]),
        ("slice --layer-height 1e6", ["slice", torus, "--layer-height", "1e6"]),
        ("slice --adaptive 3 values", ["slice", torus, "--adaptive", "1,2,3"]),
        ("slice --adaptive max < min", ["slice", torus, "--adaptive", "2,1"]),
        ("slice --cusp 0", ["slice", torus, "--adaptive", "0.1,0.5", "--cusp", "0"]),
        ("slice --support-angle 95", ["slice", torus, "--layer-height", "0.5", "--supports", "--support-angle",
                                      "95"]),
        ("slice --density 0", ["slice", torus, "--layer-height", "0.5", "--infill", "grid", "--density", "0"]),
        ("slice --line-width 0", ["slice", torus, "--layer-height", "0.5", "--infill", "grid", "--line-width",
                                  "0"]),
        ("slice --infill unknown", ["slice", torus, "--layer-height", "0.5", "--infill", "honeycomb"]),
        ("slice --resolution 0", ["slice", torus, "--layer-height", "0.5", "--masks", "mm", "--resolution", "0"]),
        ("layer-error --step 0", ["layer-error", hand, sub, "--layer-height", "0.01", "--step", "0"]),
        ("energy --layer-height 0", ["energy", box, "--layer-height", "0"]),
        ("energy --speed -5", ["energy", box, "--speed=-5"]),
        ("energy --nozzle-temp below melting", ["energy", box, "--material", "pla", "--nozzle-temp", "100C"]),
        ("energy --nozzle-temp 215 (kelvin?)", ["energy", box, "--nozzle-temp", "215"]),
        ("energy --bed-temp below ambient", ["energy", box, "--bed-temp", "10C"]),
        ("energy --density 150", ["energy", box, "--density", "150"]),
        ("energy --perimeters 20000", ["energy", box, "--perimeters", "20000"]),
        ("energy --support-angle 0", ["energy", box, "--supports", "--support-angle", "0"]),
        ("energy --price -1", ["energy", box, "--price=-1"]),
        ("energy --min-layer-time -1", ["energy", box, "--min-layer-time=-1"]),
        ("energy --scale 0", ["energy", box, "--scale", "0"]),
        ("energy --material unknown", ["energy", box, "--material", "wood"]),
        ("energy --printer unknown", ["energy", box, "--printer", "nope"]),
        ("energy an open mesh", ["energy", next((m for m in meshes if m.endswith("_open.obj")), torus)]),
        ("gcode a missing file", ["gcode", missing + ".gcode"]),
        ("integrate a missing log", ["integrate", missing + ".csv"]),
        ("integrate --start nan", ["integrate", log, "--gcode", synth, "--start", "nan"]),
        ("meter --address 300", ["meter", "--port", "/dev/null", "--protocol", "pzem", "--address", "300",
                                 "--out", "x.csv"]),
        ("meter --interval -1", ["meter", "--port", "/dev/null", "--protocol", "csv", "--interval=-1",
                                 "--out", "x.csv"]),
        ("scad --name module", ["scad", box, "--name", "module", "--out", "x"]),
        ("scad --name 2x", ["scad", box, "--name", "2x", "--out", "x"]),
        ("scad --scale 0", ["scad", box, "--scale", "0", "--out", "x"]),
        ("scad --scale 1e300", ["scad", box, "--scale", "1e300", "--out", "x"]),
        ("scad --t without --rig", ["scad", box, "--t", "0.5", "--out", "x"]),
        ("scad --steps without --hull", ["scad", hand, "--rig", rig, "--preset", "power", "--steps", "2",
                                         "--out", "x"]),
        ("scad --preset without --rig", ["scad", box, "--preset", "power", "--out", "x"]),
        ("scad --strict without --rig", ["scad", box, "--strict", "--out", "x"]),
        ("scad --rig without a target", ["scad", hand, "--rig", rig, "--out", "x"]),
        ("scad --no-palm without --hull", ["scad", hand, "--rig", rig, "--preset", "power", "--no-palm",
                                           "--out", "x"]),
        ("demo --steps 0", ["demo", "--out", "dx", "--steps", "0"]),
        ("demo --scale 0", ["demo", "--out", "dx", "--scale", "0"]),
        ("demo --mask-resolution 1", ["demo", "--out", "dx", "--mask-resolution", "1"]),
        ("demo --layer-height 0", ["demo", "--out", "dx", "--layer-height", "0"]),
        ("demo --mesh without --rig", ["demo", "--out", "dx", "--mesh", hand]),
        ("demo unknown preset", ["demo", "--out", "dx", "--preset", "fist", "--steps", "1"]),
    ]
    for name, args in bad:
        d.refused(name, args)
    # CHANGES.md 8: clap names the --preset|--angles group in pose's messages.
    d.refused("pose without a target", ["pose", hand, "--rig", rig, "--out", "x.stl"], documented=8)
    d.refused("pose --preset and --angles", ["pose", hand, "--rig", rig, "--preset", "power", "--angles", "0",
                                             "--out", "x.stl"], documented=8)
    # CHANGES.md 4: energy --infill is a value enum (clap refuses, status 2).
    d.refused("energy --infill unknown", ["energy", box, "--infill", "honeycomb"], expect_change=(1, 2))
    broken_pipe(d, torus)
    help_texts(d)

    # ---- summary
    counts = {}
    for o, _, _ in d.rows:
        counts[o] = counts.get(o, 0) + 1
    print("\nsummary: " + ", ".join(f"{n} {o}" for o, n in sorted(counts.items())), flush=True)
    print("  same: identical; same*: identical after a documented change (CHANGES.md);")
    print("  changed: a refused input's message reworded (listed above); help: --help text")
    print(f"  differs (see {os.path.join(work, 'help.diff')}); DIFFERENT: a regression")
    return 1 if counts.get("DIFFERENT") else 0


if __name__ == "__main__":
    sys.exit(main())
