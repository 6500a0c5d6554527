#!/bin/bash
# A morphwatt data set as a Slurm job array: task i of n writes shard i/n,
# then `morphwatt dataset merge` joins the shards (docs/dataset.md).
#
#   sbatch --array=0-15 docs/cluster/dataset.sbatch        # 16 shards
#   morphwatt dataset merge $OUT/shard-* --out $OUT/family
#
# Set these in the environment (sbatch passes it on) or edit the defaults:
#SBATCH --job-name=morphwatt-dataset
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --output=morphwatt-dataset-%A_%a.log
set -euo pipefail
MORPHWATT=${MORPHWATT:-morphwatt}
MESH=${MESH:?set MESH to the hand mesh}
RIG=${RIG:?set RIG to its rig file}
OUT=${OUT:?set OUT to a directory for the shards}
POSES=${POSES:-2000}
SEED=${SEED:-1}
# Any other dataset option (settings bounds, --scale, print settings).
EXTRA=${EXTRA:-}
n=${SLURM_ARRAY_TASK_COUNT:?run as a job array: sbatch --array=0-N}
i=${SLURM_ARRAY_TASK_ID:?run as a job array: sbatch --array=0-N}
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-2}
# shellcheck disable=SC2086
"$MORPHWATT" dataset "$MESH" --rig "$RIG" --poses "$POSES" --seed "$SEED" \
  --shard "$i/$n" --out "$OUT/shard-$i" $EXTRA
