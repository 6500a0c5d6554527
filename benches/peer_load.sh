#!/usr/bin/env bash
# Foundation speed goal, side by side with the peers in one run:
# load + weld + validate + measure the 1.6M-face koala binary STL (80 MB).
#
#   benches/peer_load.sh [WORKDIR]      (default /tmp/morphwatt-peerbench)
#
# Builds ../shared/peerbench's load_om and load_cgal in WORKDIR, writes the
# peer data with its make_data.py (needs: pip install trimesh numpy scipy),
# then runs, on the same file:
#   1. the peers' own in-process timers (read only; CGAL also area + volume),
#   2. morphwatt's criterion bench (in-process: load, validate, measure, OBB),
#   3. hyperfine over whole commands (process start included), and
#   4. peak RSS of each command (/usr/bin/time).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
W=${1:-/tmp/morphwatt-peerbench}
PEER=$ROOT/../shared/peerbench
mkdir -p "$W"
if [ ! -x "$W/cxx/build/load_cgal" ]; then
  rm -rf "$W/cxx" "$W/py"; cp -r "$PEER/cxx" "$PEER/py" "$W/"; chmod -R u+w "$W"
  cmake -S "$W/cxx" -B "$W/cxx/build" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$W/cxx/build" --target load_om load_cgal -j2 >/dev/null
fi
F=$W/data/koala_1600k.stl
if [ ! -f "$F" ]; then
  # make_data.py reads ../../data/meshes relative to itself and writes ./data
  mkdir -p "$W/data" "$W/../data"; ln -sfn "$ROOT/../shared/data/meshes" "$W/../data/meshes"
  (cd "$W" && python3 py/make_data.py >/dev/null)
fi
cargo build --release --manifest-path "$ROOT/Cargo.toml" >/dev/null 2>&1
MW=$ROOT/target/release/morphwatt
echo "# machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "# file: $F ($(stat -c %s "$F") bytes)"
echo "## peers, in-process (5 runs each)"
"$W/cxx/build/load_om" "$F" 5 | grep RESULT
"$W/cxx/build/load_cgal" "$F" 5 | grep RESULT
echo "## morphwatt, in-process (criterion)"
MORPHWATT_BENCH_MESH=$F cargo bench --manifest-path "$ROOT/Cargo.toml" --bench load 2>/dev/null | grep -E "^foundation|time:"
echo "## whole commands (hyperfine)"
hyperfine -N -w 1 -r 10 \
  -n "morphwatt inspect --json (load+weld+validate+measure+OBB)" "$MW inspect --json $F" \
  -n "openmesh read_mesh" "$W/cxx/build/load_om $F 1" \
  -n "cgal read+area+volume" "$W/cxx/build/load_cgal $F 1"
echo "## peak memory (max RSS, KB)"
for c in "$MW inspect --json $F" "$W/cxx/build/load_om $F 1" "$W/cxx/build/load_cgal $F 1"; do
  /usr/bin/time -f "%M KB  $c" $c >/dev/null
done
