#!/usr/bin/env bash
# Fill fuzz/corpus/<target>/ (gitignored) from the committed seeds in
# fuzz/seeds/<target>/, plus the small real meshes of tests/data (<= 64 KiB)
# and, for fuzz_rig, the shipped rigs of data/rigs. fuzz_any gets every mesh
# seed. Existing corpus files are kept.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
data="$here/../tests/data"
rigs="$here/../data/rigs"
targets=(fuzz_stl_binary fuzz_stl_ascii fuzz_obj fuzz_off fuzz_any fuzz_morph fuzz_rig fuzz_dh fuzz_points fuzz_slice fuzz_power_log fuzz_gcode fuzz_slicer_config fuzz_learn)
for t in "${targets[@]}"; do mkdir -p "$here/corpus/$t"; done
add() { # add TARGET FILE...
    local t="$1"; shift
    local f
    for f in "$@"; do
        [ -f "$f" ] || continue
        cp -n "$f" "$here/corpus/$t/$(basename "$f")"
        cp -n "$f" "$here/corpus/fuzz_any/$(basename "$f")"
    done
}
for t in fuzz_stl_binary fuzz_stl_ascii fuzz_obj fuzz_off; do
    add "$t" "$here/seeds/$t"/*
done
# Handle, rig, DH, point files, power logs and G-code (not meshes: not copied to fuzz_any).
for t in fuzz_morph fuzz_rig fuzz_dh fuzz_points fuzz_slice fuzz_power_log fuzz_gcode fuzz_slicer_config fuzz_learn; do
    for f in "$here/seeds/$t"/*; do
        [ -f "$f" ] && cp -n "$f" "$here/corpus/$t/$(basename "$f")"
    done
done
# The shipped rigs (kept in data/rigs, not copied into seeds/).
for f in "$rigs"/*.rig.json; do
    [ -f "$f" ] && cp -n "$f" "$here/corpus/fuzz_rig/$(basename "$f")"
done
# Real meshes small enough for -max_len=65536.
for f in "$data"/*.stl "$data"/*.obj "$data"/*.off; do
    [ -f "$f" ] && [ "$(stat -c %s "$f")" -le 65536 ] || continue
    case "$f" in
        *.obj) add fuzz_obj "$f" ;;
        *.off) add fuzz_off "$f" ;;
        *.stl) # ASCII when it starts with "solid" and has no NUL byte early on.
               if head -c 5 "$f" | grep -q '^solid' && [ "$(head -c 512 "$f" | tr -d '\000' | wc -c)" -eq "$(head -c 512 "$f" | wc -c)" ]; then
                   add fuzz_stl_ascii "$f"
               else
                   add fuzz_stl_binary "$f"
               fi ;;
    esac
done
for t in "${targets[@]}"; do
    echo "corpus/$t: $(ls "$here/corpus/$t" | wc -l) files"
done
