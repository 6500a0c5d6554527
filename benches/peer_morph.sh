#!/usr/bin/env bash
# Morph speed goal, side by side with the peers in one run: ARAP deformation with the
# peerbench constraint set (fixed = lowest 10% of the vertices by z; handle = top 10%,
# rotated 30 degrees about y through its centroid and moved 10% of the height along x),
# 10 iterations, ROI = the whole mesh, on the same OFF files for all three:
#   CGAL 5.5 Surface_mesh_deformation<ORIGINAL_ARAP>  (peerbench deform_cgal FILE ARAP REPS)
#   libigl 2.6 arap_precomputation + arap_solve        (peerbench deform_igl.py FILE REPS)
#   morphwatt morph --method arap --weights cotan --iterations 10 --json (its `timing`)
# plus morphwatt's Laplacian (--method laplacian --weights uniform) and the peak RSS of
# one run of each at 200k and 800k vertices.
#
#   benches/peer_morph.sh [WORKDIR]      (default /tmp/morphwatt-peerbench)
#   env: SIZES="armadillo_30k koala_100k bunny_240k koala_400k koala_1600k" (the default)
#        REPS=3 (<= 200k vertices)  BIG_REPS=1 (koala_1600k)  RSS_SIZES="koala_400k koala_1600k"
#        NO_BUILD=1 (use target/release/morphwatt as it is)  DATA_ONLY=1 (stop after the inputs)
#
# Needs: cmake g++ libcgal-dev libeigen3-dev; pip install trimesh numpy scipy libigl (the
# python3 on PATH, or IGL_PY=/path/to/python). Builds peerbench's deform_cgal in
# WORKDIR/cxx/build-deform, writes the peer data with make_data.py (koala_100k = 50k
# vertices, koala_400k = 200k, koala_1600k = 800k, midpoint subdivisions) and, beside it,
# armadillo_30k (14.6k vertices) and bunny_240k (bunny_closed subdivided once, 120k), all
# scaled to 100 mm tall. Handles come from a numpy copy of deform_cgal's rule (the same as
# tests/cpp/arap_cgal handles). Raw outputs go to WORKDIR/morph-logs.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
W=${1:-/tmp/morphwatt-peerbench}
PEER=$ROOT/../shared/peerbench
SIZES=${SIZES:-armadillo_30k koala_100k bunny_240k koala_400k koala_1600k}
REPS=${REPS:-3}
BIG_REPS=${BIG_REPS:-1}
RSS_SIZES=${RSS_SIZES:-koala_400k koala_1600k}
PY=${PY:-python3}
IGL_PY=${IGL_PY:-$PY}
ITER=10
L=$W/morph-logs
mkdir -p "$W" "$L"

# ---- peers: deform_cgal (own build dir: WORKDIR/cxx/build may belong to peer_load.sh)
B=$W/cxx/build-deform
if [ ! -x "$B/deform_cgal" ]; then
  mkdir -p "$W/cxx"; cp "$PEER"/cxx/*.cpp "$PEER"/cxx/*.h "$PEER"/cxx/CMakeLists.txt "$W/cxx/"; chmod -R u+w "$W/cxx"
  cmake -S "$W/cxx" -B "$B" -DCMAKE_BUILD_TYPE=Release >/dev/null
  nice cmake --build "$B" --target deform_cgal -j2 >/dev/null
fi
if [ ! -f "$W/py/deform_igl.py" ]; then
  mkdir -p "$W/py"; cp "$PEER"/py/*.py "$W/py/"; chmod -R u+w "$W/py"
fi
"$IGL_PY" -c "import igl, numpy" 2>/dev/null || { echo "peer_morph.sh: $IGL_PY has no libigl: pip install libigl (or set IGL_PY)" >&2; exit 1; }

# ---- data
if [ ! -f "$W/data/koala_1600k.off" ]; then
  # make_data.py reads ../../data/meshes relative to itself and writes ./data
  mkdir -p "$W/data" "$W/../data"; ln -sfn "$ROOT/../shared/data/meshes" "$W/../data/meshes"
  (cd "$W" && "$PY" py/make_data.py >/dev/null)
fi
for s in $SIZES; do
  [ -f "$W/data/$s.off" ] && continue
  case $s in
    armadillo_30k) src=armadillo.obj; sub=0 ;;
    bunny_240k) src=bunny_closed.obj; sub=1 ;;
    *) echo "peer_morph.sh: no rule to make $W/data/$s.off" >&2; exit 1 ;;
  esac
  # make_data.py's scaling (z extent 100, min z = 0, xy centred), then midpoint subdivision
  "$PY" - "$ROOT/../shared/data/meshes/$src" "$sub" "$W/data/$s.off" <<'EOF'
import sys, numpy as np, trimesh
m = trimesh.load(sys.argv[1], process=False)
v = np.asarray(m.vertices, dtype=np.float64); f = np.asarray(m.faces)
lo, hi = v.min(0), v.max(0); c = (lo + hi) / 2
v = (v - [c[0], c[1], lo[2]]) * (100.0 / (hi[2] - lo[2]))
for _ in range(int(sys.argv[2])):
    v, f = trimesh.remesh.subdivide(v, f)
trimesh.Trimesh(v, f, process=False).export(sys.argv[3])
EOF
done

# ---- handles: H.json per file, deform_cgal's rule (0-based indices in the OFF's order)
for s in $SIZES; do
  [ -f "$W/data/$s.handles.json" ] && continue
  "$PY" - "$W/data/$s.off" "$W/data/$s.handles.json" <<'EOF'
import sys, json, numpy as np, trimesh
V = np.asarray(trimesh.load(sys.argv[1], process=False).vertices, dtype=np.float64)
z = V[:, 2]; zs = np.sort(z); H = zs[-1] - zs[0]
p10, p90 = zs[len(zs) // 10], zs[(len(zs) * 9) // 10]
fixed = np.nonzero(z < p10)[0]; handle = np.nonzero(z > p90)[0]
c = V[handle].mean(0); a = np.radians(30); ca, sa = np.cos(a), np.sin(a)
d = V[handle] - c
tgt = np.stack([c[0] + ca * d[:, 0] + sa * d[:, 2] + 0.1 * H, V[handle, 1], c[2] - sa * d[:, 0] + ca * d[:, 2]], 1)
with open(sys.argv[2], "w") as f:
    json.dump({"fixed": [int(i) for i in fixed],
               "moved": [{"index": int(i), "position": [float(x) for x in p]} for i, p in zip(handle, tgt)]}, f)
EOF
done

[ "${DATA_ONLY:-0}" = 1 ] && { echo "data and handles in $W/data"; exit 0; }

# ---- morphwatt
[ "${NO_BUILD:-0}" = 1 ] || cargo build --release --manifest-path "$ROOT/Cargo.toml" --bin morphwatt >/dev/null 2>&1 || true
MW=$ROOT/target/release/morphwatt
HAVE_MW=1
"$MW" morph --help >/dev/null 2>&1 || { HAVE_MW=0; echo "# WARNING: $MW has no 'morph' subcommand: morphwatt columns are n/a" >&2; }

MW_STAMP=$(stat -c '%y %s' "$MW" 2>/dev/null || echo none)
med() {  # med FILE LABEL-PREFIX : the med= of the first RESULT line whose label starts with it
  grep -m1 "^RESULT $2" "$1" | sed -E 's/.* med=([0-9.eE+-]+).*/\1/'
}
mw_json_med() {  # mw_json_med FIELD|setup+factorize|total FILES... : median of timing.FIELD or of a sum
  "$PY" - "$@" <<'EOF'
import sys, json, statistics
field, files = sys.argv[1], sys.argv[2:]
vals = []
for p in files:
    t = json.load(open(p))["timing"]
    if field == "total": vals.append(t["setup_s"] + t["factorize_s"] + t["solve_s"])
    elif field == "setup+factorize": vals.append(t["setup_s"] + t["factorize_s"])
    else: vals.append(t[field])
print(f"{statistics.median(vals):.4f}")
EOF
}

echo "# machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "# binary $MW: $MW_STAMP"
echo "# morphwatt $(git -C "$ROOT" rev-parse --short HEAD)$(git -C "$ROOT" diff --quiet HEAD -- src Cargo.toml 2>/dev/null || echo '+dirty'); CGAL 5.5 (Debian), libigl $("$IGL_PY" -c 'import importlib.metadata as m; print(m.version("libigl"))')"
declare -A T
for s in $SIZES; do
  F=$W/data/$s.off; HJ=$W/data/$s.handles.json
  r=$REPS; [ "$s" = koala_1600k ] && r=$BIG_REPS
  nv=$(sed -n '2p' "$F" | awk '{print $1}')
  echo "## $s: $nv vertices, $r reps"
  "$B/deform_cgal" "$F" ARAP "$r" > "$L/$s.cgal.txt"
  grep -v '^RESULT' "$L/$s.cgal.txt" || true
  (cd "$W/py" && "$IGL_PY" deform_igl.py "$F" "$r" default) > "$L/$s.igl.txt"
  grep -v '^RESULT' "$L/$s.igl.txt" || true
  T[$s.cp]=$(med "$L/$s.cgal.txt" cgal_deform_preprocess)
  T[$s.cd]=$(med "$L/$s.cgal.txt" cgal_deform_deform10)
  T[$s.ct]=$(med "$L/$s.cgal.txt" "cgal_deform_total")
  T[$s.ip]=$(med "$L/$s.igl.txt" igl_arap_precomputation)
  T[$s.is]=$(med "$L/$s.igl.txt" igl_arap_solve10)
  T[$s.it]=$(med "$L/$s.igl.txt" igl_arap_total)
  for k in mf ms mt lf ls; do T[$s.$k]=n/a; done
  if [ $HAVE_MW = 1 ]; then
    arap=(); lap=()
    for i in $(seq 1 "$r"); do
      "$MW" morph "$F" --handles "$HJ" --method arap --weights cotan --iterations $ITER --json \
        --out "$L/$s.mw.off" > "$L/$s.mw.arap.$i.json"
      arap+=("$L/$s.mw.arap.$i.json")
      "$MW" morph "$F" --handles "$HJ" --method laplacian --weights uniform --json \
        --out "$L/$s.mw.lap.off" > "$L/$s.mw.lap.$i.json"
      lap+=("$L/$s.mw.lap.$i.json")
    done
    "$PY" -c "import json,sys; j=json.load(open(sys.argv[1])); print('morphwatt arap: energy', j['energy'], 'iterations', j['iterations'], 'max_displacement', j['max_displacement'], 'volume', j['volume_before'], '->', j['volume_after'], 'timing', j['timing'])" "${arap[0]}"
    T[$s.mf]=$(mw_json_med setup+factorize "${arap[@]}")
    T[$s.ms]=$(mw_json_med solve_s "${arap[@]}")
    T[$s.mt]=$(mw_json_med total "${arap[@]}")
    T[$s.lf]=$(mw_json_med factorize_s "${lap[@]}")
    T[$s.ls]=$(mw_json_med solve_s "${lap[@]}")
  fi
  T[$s.nv]=$nv
done

echo
echo "## ARAP, 10 iterations, medians in seconds (in-process timers, file I/O excluded)"
echo
echo "| mesh | vertices | CGAL preprocess | CGAL deform10 | CGAL total | libigl precomp | libigl solve10 | libigl total | morphwatt setup+factorize | morphwatt 10 ARAP iters | morphwatt total | best peer / morphwatt | morphwatt Laplacian factorize | Laplacian solve |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
for s in $SIZES; do
  ratio=$("$PY" -c "import sys
a,b,m=sys.argv[1:4]
try: print(f'{min(float(a),float(b))/float(m):.2f}x')
except Exception: print('n/a')" "${T[$s.ct]}" "${T[$s.it]}" "${T[$s.mt]}")
  echo "| $s | ${T[$s.nv]} | ${T[$s.cp]} | ${T[$s.cd]} | ${T[$s.ct]} | ${T[$s.ip]} | ${T[$s.is]} | ${T[$s.it]} | ${T[$s.mf]} | ${T[$s.ms]} | ${T[$s.mt]} | $ratio | ${T[$s.lf]} | ${T[$s.ls]} |"
done
echo
echo "CGAL total = setup (ctor + ROI + control vertices) + preprocess + deform(10); libigl total ="
echo "arap_precomputation + arap_solve (max_iter 10); morphwatt total = setup_s + factorize_s + solve_s."

echo
echo "## peak memory of one whole run (max RSS; wall time includes load, and for CGAL 3 extra deform(1))"
for s in $RSS_SIZES; do
  case " $SIZES " in *" $s "*) ;; *) continue ;; esac
  F=$W/data/$s.off; HJ=$W/data/$s.handles.json
  cmds=("$B/deform_cgal $F ARAP 1" "$IGL_PY $W/py/deform_igl.py $F 1 default")
  [ $HAVE_MW = 1 ] && cmds+=("$MW morph $F --handles $HJ --method arap --weights cotan --iterations $ITER --json --out $L/$s.mw.off"
                             "$MW morph $F --handles $HJ --method laplacian --weights uniform --json --out $L/$s.mw.lap.off")
  for c in "${cmds[@]}"; do
    (cd "$W/py" && /usr/bin/time -f "%M KB  %e s" -o "$L/time.txt" $c >/dev/null)
    echo "$s: $(cat "$L/time.txt")  ${c/#$ROOT\//}"
  done
done
/usr/bin/time -f "%M KB  %e s" -o "$L/time.txt" "$IGL_PY" -c "import igl, numpy"
echo "baseline: $(cat "$L/time.txt")  $IGL_PY -c 'import igl, numpy' (the interpreter's share of the libigl RSS)"
[ "$(stat -c '%y %s' "$MW" 2>/dev/null || echo none)" = "$MW_STAMP" ] ||
  echo "# WARNING: $MW was rebuilt during this run: its figures may mix two builds"
echo "# end: load $(cut -d' ' -f1-3 /proc/loadavg)"
