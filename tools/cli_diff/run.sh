#!/bin/sh
# Compare every `morphwatt` subcommand of two binaries on the shared meshes:
#   tools/cli_diff/run.sh OLD_BIN NEW_BIN
# --json outputs are compared as parsed JSON after the deliberate format
# changes of tools/cli_diff/CHANGES.md (wall-clock timings left out), human
# text line by line, written files byte for byte, refused inputs by status
# and message. Exit status 1 when anything differs beyond CHANGES.md.
# CLI_DIFF_WORK=DIR keeps the outputs there; CLI_DIFF_QUICK=1 uses 3 meshes.
set -eu
if [ $# -ne 2 ]; then
  echo "usage: $0 OLD_BIN NEW_BIN" >&2
  exit 2
fi
exec python3 "$(dirname "$0")/cli_diff.py" "$1" "$2"
