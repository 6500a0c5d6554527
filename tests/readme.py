#!/usr/bin/env python3
"""Run the shell commands of README.md and of the docs (docs/cli.md, the adapters'
READMEs) as a new user types them, on a copy of the checkout, and fail on the
first that fails; then compile and run docs/c-api.md's C programs.

    tests/readme.py MORPHWATT_BIN [LOG]

Every line of those documents' shell blocks (indented blocks and ```sh fences; a
trailing backslash continues a line, a here-document is one command) must be
listed in DOCS below, by the start of its text, as run or not, with the reason
(a synopsis, an output shown, a command that needs a device, or one another
stage of tests/run runs): a command added to a document and not classified here
fails the test, so the documents cannot drift from what runs.

The commands run in order, one shell per document (as a user following it in
one terminal: `M=...` or an `export` in one block is seen by the next), in a copy of the checkout's files (git ls-files: tracked and
untracked, not ignored) with HOME in that copy, so that nothing is written to
the checkout or the user's home. Stand-ins: ``cargo`` on the PATH is a shim that
gives the binaries tests/run already built (MORPHWATT_BIN and the library beside
it) instead of building them again with the release profile: ``cargo run
--release -- ARGS`` runs MORPHWATT_BIN ARGS, ``cargo build --release`` puts the
built files in target/release, ``cargo install --locked --path .`` copies the
CLI to ~/.cargo/bin; and ``morphwatt`` on the PATH is MORPHWATT_BIN, as after
an install. The release build itself is tested by tests/run's build stages (the
same source, another profile).

LOG (default: stdout) receives each command and what it printed: the record of
the documents on a fresh clone.
"""

import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# (start of the command, None to run it, or the reason it is not run here), per
# document, in the order the documents run. A synopsis, an output or a file's
# content shown in a code block is listed with the reason too.
SYNOPSIS = "a synopsis of the command's options, not a command"
OUTPUT = "what a command prints, not a command"
USAGE = 2  # run it; it prints its usage and exits with status 2, as documented
DOCS = {
    "README.md": [
        ("tests/run", "this is tests/run"),
        ("cargo run --release -- dataset", None),
        ("cargo run --release -- train", None),
        ("cargo run --release -- predict", None),
        ("cargo run --release -- demo", None),
        ("cargo build --release", None),
        ("cargo install --locked --path .", None),
        ("cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DMORPHWATT_BUILD_TESTS=ON",
         "tests/run's CMake stage runs this build and every ctest with the ci profile"),
        ("ctest --test-dir build", "tests/run's ctest stage runs every ctest"),
        ("cmake -S . -B build -DCMAKE_BUILD_TYPE=Release && cmake --build build -j2",
         "tests/run's CMake stage builds the package (with the ci profile)"),
        ("cmake --install build --prefix",
         "tests/run's install stage installs the package and checks bin/morphwatt"),
        ("cmake -S examples/c -B build-example",
         "tests/run's install stage builds examples/c with find_package"),
        ("LD_LIBRARY_PATH=install/lib build-example/print_energy",
         "tests/run's install stage runs print_energy (shared) on the same box"),
        ("build-example/print_energy_static",
         "tests/run's install stage runs print_energy_static on the same box"),
        ("PKG_CONFIG_PATH=install/lib/pkgconfig cc",
         "tests/run's install stage builds and runs print_energy by pkg-config"),
        ("M=~/.local/share/FreeCAD/Macro", None),
        ("cp plugins/freecad/MorphWatt.FCMacro", None),
        ("freecadcmd $M/MorphWatt.FCMacro", None),
        ("MORPHWATT_LIB=target/release/libmorphwatt.so freecadcmd", None),
        ("cargo run --release -- scad", None),
        ("openscad --hardwarnings -o build/hand_on_bed.stl", None),
        ("cargo run --release -- generate box", None),
        ("cargo run --release -- energy", None),
        ("mkdir -p build", None),
        ("cargo run --release -- pose", None),
        ("cargo run --release -- grasp-space", None),
        ("morphwatt gcode --annotate --m117", "a line for PrusaSlicer's settings, not a command"),
        ("prusa-slicer --export-gcode", None),
        ('grep "; morphwatt energy_kwh"', None),
        ("morphwatt gcode --save-energy", None),
    ],
    "docs/cli.md": [
        ("morphwatt demo [OPTIONS]", SYNOPSIS),
        ("morphwatt demo --out", None),
        ("$ morphwatt inspect bad.obj", OUTPUT),
        ("morphwatt: error:", OUTPUT),
        ('{"fixed"', "the content of a --handles file"),
        ("morphwatt meter", "needs a power meter on a serial port"),
        ("# ... print; Ctrl-C when done ...", "a comment of the meter example"),
        ("morphwatt integrate print.csv", "needs the power log the meter wrote"),
        ("morphwatt dataset [OPTIONS]", SYNOPSIS),
        ("morphwatt dataset merge [--json]", SYNOPSIS),
        ("morphwatt dataset tests/data/hand_webxr_right.obj", None),
        ("morphwatt dataset merge build/shard-1", None),
        ("morphwatt train [OPTIONS]", SYNOPSIS),
        ("morphwatt train build/family4", None),
        ("morphwatt predict [OPTIONS]", SYNOPSIS),
        ("morphwatt predict build/model4.safetensors", None),
        ("morphwatt gcode print.gcode", "needs a slicer's G-code file (print.gcode)"),
        ("morphwatt generate box", None),
        ("morphwatt generate torus", None),
        ("morphwatt pose tests/", None),
        ("morphwatt grasp-space tests/", None),
        ("morphwatt slice build/", None),
        ("morphwatt energy tests/", None),
        ("mkdir -p build && printf 'layer_height", None),
        ("morphwatt scad tests/", None),
        (re.compile(r"morphwatt [a-z-]+ \[OPTIONS\]"), SYNOPSIS),
    ],
    "plugins/openscad/README.md": [
        ("morphwatt scad MESH", SYNOPSIS),
        ("[--", SYNOPSIS),
        ("morphwatt scad tests/", None),
        ("openscad --hardwarnings -o build/hand_on_bed.stl", None),
        ("WARNING: Can't open import file", OUTPUT),
        ("ECHO:", OUTPUT),
    ],
    "plugins/freecad/README.md": [
        ("cargo build --release", None),
        ("M=~/.local/share/FreeCAD/Macro", None),
        ("mkdir -p $M", None),
        ("cp plugins/freecad/MorphWatt.FCMacro", None),
        ("export MORPHWATT_LIB=", None),
        ("cat > /tmp/mw_fc_example.py", None),
        ("freecadcmd -c \"exec(open('/tmp/mw_fc_example.py')", None),
        ("freecadcmd plugins/freecad/MorphWatt.FCMacro # usage", USAGE),
        ("freecadcmd plugins/freecad/MorphWatt.FCMacro", None),
        ("python3 tools/gen_ctypes.py", None),
        ("MORPHWATT_LIB=$PWD/target/release/libmorphwatt.so MORPHWATT_CLI=",
         "ctest's freecad_headless runs this test"),
    ],
}

CARGO_SHIM = r'''#!/bin/sh
# tests/readme.py's stand-in for cargo: the binaries tests/run built.
set -e
case "$*" in
  "run --release -- "*) shift 3; exec "$MW_BIN" "$@" ;;
  "build --release")
    mkdir -p target/release
    cp "$MW_BIN" "$MW_LIBDIR/libmorphwatt.so" "$MW_LIBDIR/libmorphwatt.a" target/release/ ;;
  "install --locked --path .")
    mkdir -p "$HOME/.cargo/bin"; cp "$MW_BIN" "$HOME/.cargo/bin/morphwatt"
    echo "  Installed $HOME/.cargo/bin/morphwatt (tests/readme.py's cargo shim)" ;;
  *) echo "tests/readme.py: the cargo shim does not know 'cargo $*'" >&2; exit 2 ;;
esac
'''


def blocks(text):
    """The shell blocks of a Markdown text, each a list of its commands
    (continuation lines joined)."""
    lines = text.splitlines()
    raw, i, fence = [], 0, None
    prev_blank = True
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            if fence is None:
                fence = line[3:].strip()
                raw.append([])
            else:
                fence = None
            i += 1
            prev_blank = False
            continue
        if fence is not None:
            if fence in ("sh", "bash", "shell"):
                raw[-1].append(line)
            i += 1
            continue
        if line.startswith("    ") and prev_blank and not line.lstrip().startswith(("-", "*")):
            # An indented code block: until the first non-indented, non-blank line.
            raw.append([])
            while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
                raw[-1].append(lines[i][4:])
                i += 1
            prev_blank = True
            continue
        prev_blank = not line.strip()
        i += 1
    result = []
    for block in raw:
        cmds, cur, heredoc = [], "", None
        for l in block:
            if heredoc is not None:
                # A here-document: its lines as they are, until the terminator.
                cmds[-1] += "\n" + l
                if l.strip() == heredoc:
                    heredoc = None
                continue
            if not l.strip() and not cur:
                continue
            cur += l.rstrip()
            if cur.endswith("\\"):
                cur = cur[:-1] + " "
                continue
            if cur.count('"') % 2 == 1:
                # A double-quoted string that goes on to the next line.
                cur += "\n"
                continue
            cmds.append(cur if "\n" in cur else " ".join(cur.split()))
            m = re.search(r"<<-?'?([A-Za-z_]+)'?", cur)
            heredoc = m.group(1) if m else None
            cur = ""
        if cur or heredoc is not None:
            # An open quote or here-document at the end of a block: say so rather
            # than drop the lines.
            raise SystemExit("tests/readme.py: a block ends inside a quote or a "
                             "here-document: %r" % (cur or cmds[-1])[:200])
        if cmds:
            result.append(cmds)
    return result


def c_blocks(text):
    """The ```c blocks of a Markdown text that are whole programs (have main)."""
    out, cur = [], None
    for line in text.splitlines():
        if cur is None and line.strip() == "```c":
            cur = []
        elif cur is not None and line.startswith("```"):
            if any("int main(" in l for l in cur):
                out.append("\n".join(cur) + "\n")
            cur = None
        elif cur is not None:
            cur.append(line)
    return out


def c_examples(mw_bin, work, log):
    """Compile and run every whole program of docs/c-api.md (C99, warnings as
    errors) on a 20 x 30 x 10 mm box, the bundled rig and its hand."""
    with open(os.path.join(ROOT, "docs", "c-api.md")) as f:
        progs = c_blocks(f.read())
    libdir = os.path.dirname(mw_bin)
    box = os.path.join(work, "box.stl")
    subprocess.run([mw_bin, "generate", "box", "--size", "20,30,10", box], check=True,
                   capture_output=True)
    args = [box, os.path.join(ROOT, "data", "rigs", "hand_webxr_right.rig.json"),
            os.path.join(ROOT, "tests", "data", "hand_webxr_right.obj")]
    env = dict(os.environ, LD_LIBRARY_PATH=libdir)
    for k, prog in enumerate(progs):
        src = os.path.join(work, "example_%d.c" % k)
        exe = os.path.join(work, "example_%d" % k)
        with open(src, "w") as f:
            f.write(prog)
        cc = subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic",
                             "-I", os.path.join(ROOT, "include"), src, "-o", exe,
                             "-L", libdir, "-lmorphwatt", "-lm"],
                            capture_output=True, text=True)
        run = cc.returncode == 0 and subprocess.run(
            [exe] + args, capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL)
        first = prog.strip().splitlines()
        print("docs/c-api.md example %d:\n%s" % (k, (cc.stdout + cc.stderr) if cc.returncode
                                                  else run.stdout + run.stderr), file=log)
        if cc.returncode != 0 or run.returncode != 0:
            print("tests/readme.py: docs/c-api.md example %d (%d lines) %s:\n%s"
                  % (k, len(first), "does not compile" if cc.returncode else
                     "failed (exit %d)" % run.returncode,
                     (cc.stderr if cc.returncode else run.stdout + run.stderr)[-3000:]),
                  file=sys.stderr)
            return 1
    print("tests/readme.py: %d examples of docs/c-api.md compiled and ran" % len(progs))
    return 0


def classify(doc, cmd):
    for start, reason in DOCS[doc]:
        if cmd.startswith(start) if isinstance(start, str) else start.match(cmd):
            return True, reason
    return False, None


def main():
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    mw_bin = os.path.abspath(sys.argv[1])
    log = open(sys.argv[2], "w") if len(sys.argv) > 2 else sys.stdout
    docs = []
    for doc in DOCS:
        with open(os.path.join(ROOT, doc)) as f:
            docs.append((doc, blocks(f.read())))
    unknown = ["%s: %s" % (d, c.splitlines()[0]) for d, bl in docs for b in bl for c in b
               if not classify(d, c)[0]]
    if unknown:
        print("tests/readme.py: commands not classified in DOCS:\n  "
              + "\n  ".join(unknown), file=sys.stderr)
        return 1
    work = tempfile.mkdtemp(prefix="morphwatt-readme-")
    try:
        files = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=ROOT, check=True, capture_output=True).stdout.decode().split("\0")
        clone = os.path.join(work, "morphwatt")
        for rel in filter(None, files):
            src = os.path.join(ROOT, rel)
            if not os.path.isfile(src):
                continue  # deleted in the work tree
            dst = os.path.join(clone, rel)
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            shutil.copy2(src, dst)
        shim = os.path.join(work, "shim")
        os.makedirs(shim)
        with open(os.path.join(shim, "cargo"), "w") as f:
            f.write(CARGO_SHIM)
        os.chmod(os.path.join(shim, "cargo"), 0o755)
        home = os.path.join(work, "home")
        os.makedirs(home)
        env = dict(os.environ, HOME=home, MW_BIN=mw_bin,
                   MW_LIBDIR=os.path.dirname(mw_bin),
                   PATH=shim + os.pathsep + os.path.join(home, ".cargo", "bin")
                   + os.pathsep + os.environ.get("PATH", ""))
        env.pop("MORPHWATT_LIB", None)
        env.pop("CARGO_TARGET_DIR", None)
        # `morphwatt` itself on the PATH, for the docs that use the installed CLI.
        os.symlink(mw_bin, os.path.join(shim, "morphwatt"))
        ran = skipped = 0
        for doc, bl in docs:
            # One shell per document, as a user following it in one terminal:
            # a variable set or exported in one block is seen by the next.
            script = ["set -e -o pipefail"]
            for block in bl:
                for cmd in block:
                    _, reason = classify(doc, cmd)
                    if reason == USAGE:
                        script.append("echo %s" % shlex.quote("%s: $ %s" % (doc, cmd)))
                        script.append("{ %s; } || [ $? = 2 ]" % cmd.split(" #")[0])
                        ran += 1
                        continue
                    if reason is not None:
                        script.append("echo %s" % shlex.quote(
                            "%s: $ %s\n(not run here: %s)" % (doc, cmd, reason)))
                        skipped += 1
                        continue
                    script.append("echo %s" % shlex.quote("%s: $ %s" % (doc, cmd.splitlines()[0])))
                    # In braces with its own exit: `set -e` ignores a failure
                    # before the last command of an `a && b` list.
                    script.append("{ %s\n} || exit $?" % cmd)
                    ran += 1
            p = subprocess.run(["bash", "-c", "\n".join(script)], cwd=clone, env=env,
                               stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
            text = p.stdout.rstrip()
            print("%s\n(%s: exit %d)\n" % (text, doc, p.returncode), file=log)
            log.flush()
            # freecadcmd ends with status 0 after an exception in a macro: its
            # report counts as a failure too.
            crashed = [w for w in ("Traceback", "Exception while processing", "panicked")
                       if w in text]
            if p.returncode != 0 or crashed:
                print("tests/readme.py: a command of %s failed (exit %d%s):\n%s"
                      % (doc, p.returncode, ", " + crashed[0] if crashed else "", text[-3000:]),
                      file=sys.stderr)
                return 1
        print("tests/readme.py: %d commands of %s ran as written, %d are not commands or are "
              "left to tests/run's other stages" % (ran, ", ".join(DOCS), skipped))
        return c_examples(mw_bin, work, log)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
