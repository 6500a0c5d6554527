#!/usr/bin/env bash
# Slicing speed beside CGAL in one run: the koala scaled to 100 mm tall at 100k, 400k and
# 1.6M faces (peerbench's make_data.py), 500 planes at 0.2 mm (z = zmin + 0.1 + 0.2 k, the
# same planes for both):
#   CGAL 5.5 Polygon_mesh_slicer   (peerbench slice_cgal FILE REPS 0.2: AABB tree build +
#                                   500 slices, in-process, file reading excluded)
#   morphwatt slice FILE --layer-height 0.2 --json   (its `time_s`: slicing with loops
#                                   oriented, file reading excluded)
# Prints each program's median, the polyline / loop counts, and the ratio CGAL / morphwatt.
#
#   benches/peer_slice.sh [WORKDIR]      (default /tmp/morphwatt-peerbench)
#   env: SIZES="100k 400k 1600k"  REPS=3 (CGAL)  MW_REPS=7  NO_BUILD=1  MW=/path/to/morphwatt
# Needs: cmake g++ libcgal-dev, python3 with trimesh (only to make the data once).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
W=${1:-/tmp/morphwatt-peerbench}
PEER=$ROOT/../shared/peerbench
SIZES=${SIZES:-100k 400k 1600k}
REPS=${REPS:-3}
MW_REPS=${MW_REPS:-7}
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
MW=${MW:-$TARGET/release/morphwatt}
L=$W/slice-logs
mkdir -p "$W" "$L"

if [ ! -f "$W/data/koala_1600k.stl" ]; then
  mkdir -p "$W/data"; (cd "$PEER/py" && PEERBENCH_DATA="$W/data" python3 make_data.py)
fi
B=$W/cxx/build-slice
if [ ! -x "$B/slice_cgal" ]; then
  mkdir -p "$W/cxx"; cp "$PEER"/cxx/*.cpp "$PEER"/cxx/*.h "$PEER"/cxx/CMakeLists.txt "$W/cxx/"; chmod -R u+w "$W/cxx"
  cmake -S "$W/cxx" -B "$B" -DCMAKE_BUILD_TYPE=Release >/dev/null
  nice cmake --build "$B" --target slice_cgal -j2 >/dev/null
fi
if [ -z "${NO_BUILD:-}" ]; then
  (cd "$ROOT" && CARGO_TARGET_DIR=$TARGET cargo build --release --bin morphwatt --locked)
fi

median() { sort -g | awk '{a[NR]=$1} END {if (NR % 2) print a[(NR+1)/2]; else print (a[NR/2]+a[NR/2+1])/2}'; }

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //')"
printf '%-7s | %10s %10s | %10s %8s | %8s\n' size cgal_med_s polylines mw_med_s loops ratio
for s in $SIZES; do
  f=$W/data/koala_$s.stl
  "$B/slice_cgal" "$f" "$REPS" 0.2 > "$L/cgal_$s.txt"
  cgal=$(grep '^RESULT cgal_slicer_build+slice ' "$L/cgal_$s.txt" | sed 's/.*med=\([^ ]*\).*/\1/')
  pl=$(grep '^polylines=' "$L/cgal_$s.txt" | sed 's/polylines=\([0-9]*\).*/\1/')
  : > "$L/mw_$s.times"
  for _ in $(seq "$MW_REPS"); do
    "$MW" slice "$f" --layer-height 0.2 --json > "$L/mw_$s.json"
    python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['time_s'])" "$L/mw_$s.json" >> "$L/mw_$s.times"
  done
  mw=$(median < "$L/mw_$s.times")
  loops=$(python3 -c "import json,sys; print(sum(l['loops']+l['open'] for l in json.load(open(sys.argv[1]))['layers']))" "$L/mw_$s.json")
  printf '%-7s | %10s %10s | %10.4f %8s | %7.1fx\n' "$s" "$cgal" "$pl" "$mw" "$loops" "$(python3 -c "print($cgal/$mw)")"
done
