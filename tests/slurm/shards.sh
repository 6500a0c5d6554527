#!/bin/bash
# The data set's shards through a real Slurm (single node, started here
# without systemd): docs/cluster/dataset.sbatch as a 4-task job array, the
# shards merged, and the merged set compared byte for byte with one run
# without --shard. Usage: tests/slurm/shards.sh MORPHWATT_BINARY
# Needs root and Debian's slurmctld, slurmd and slurm-client (tests/run
# installs them).
set -euo pipefail
BIN=$(readlink -f "$1")
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
W=$(mktemp -d /tmp/morphwatt-slurm.XXXXXX)
export SLURM_CONF="$W/slurm.conf"
cat > "$SLURM_CONF" <<CONF
ClusterName=morphwatt
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/none
CredType=cred/none
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/slurmctld.pid
SlurmdPidFile=$W/slurmd.pid
SlurmctldLogFile=$W/slurmctld.log
SlurmdLogFile=$W/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MailProg=/bin/true
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 RealMemory=2000 State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
mkdir -p "$W/state" "$W/spool" "$W/out"
cleanup() {
  scontrol shutdown >/dev/null 2>&1 || true
  sleep 1
  pkill -f "slurmctld -D -f $SLURM_CONF" 2>/dev/null || true
  pkill -f "slurmd -D -f $SLURM_CONF" 2>/dev/null || true
  rm -rf "$W"
}
trap cleanup EXIT
slurmctld -D -f "$SLURM_CONF" > "$W/ctld.out" 2>&1 &
slurmd -D -f "$SLURM_CONF" > "$W/d.out" 2>&1 &
for _ in $(seq 1 150); do
  [ "$(sinfo -h -o %T 2>/dev/null)" = idle ] && break
  sleep 0.2
done
[ "$(sinfo -h -o %T 2>/dev/null)" = idle ] || { tail -20 "$W"/*.log >&2; echo "slurm: the node did not come up" >&2; exit 1; }

MESH="$ROOT/data/meshes/hand_webxr_right.obj"
RIG="$ROOT/data/rigs/hand_webxr_right.rig.json"
EXTRA="--scale 150"
POSES=9
SEED=3
job=$(cd "$W/out" && MORPHWATT="$BIN" MESH="$MESH" RIG="$RIG" OUT="$W/out" POSES=$POSES SEED=$SEED \
  EXTRA="$EXTRA" sbatch --parsable --array=0-3 --cpus-per-task=1 --mem=500M "$ROOT/docs/cluster/dataset.sbatch")
echo "slurm: job array $job submitted"
for _ in $(seq 1 600); do
  [ -z "$(squeue -h -j "$job" 2>/dev/null)" ] && break
  sleep 0.2
done
for i in 0 1 2 3; do
  state=$(scontrol show job "${job}_$i" 2>/dev/null | grep -o 'JobState=[A-Z]*' | head -1 || true)
  if [ ! -f "$W/out/shard-$i/manifest.json" ]; then
    cat "$W"/out/*.log >&2 || true
    echo "slurm: task $i wrote no shard ($state)" >&2
    exit 1
  fi
done
"$BIN" dataset merge "$W"/out/shard-3 "$W"/out/shard-1 "$W"/out/shard-0 "$W"/out/shard-2 --out "$W/merged"
# shellcheck disable=SC2086
"$BIN" dataset "$MESH" --rig "$RIG" --poses $POSES --seed $SEED --out "$W/single" $EXTRA
diff -r "$W/merged" "$W/single"
echo "slurm: 4 array tasks merged to the single run, byte for byte ($(ls "$W/merged" | wc -l) files)"
