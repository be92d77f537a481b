#!/usr/bin/env bash
# Sweeps on a real Slurm: installs Debian's slurm-wlm and munge where missing, writes
# a single-node slurm.conf for this host (all its CPUs, one partition) in a private
# folder, starts munged, slurmctld and slurmd, and submits `vibrogrind sweep slurm`
# for a small plan in 4 array tasks. One task is killed with scancel while it runs
# and submitted again; the merge job runs after both. The merged table must equal a
# local unsharded run of the same plan (all but the wall times). Every daemon it
# started is stopped at the end. Needs root. About two minutes.
# Usage: scripts/slurm-check.sh   (honours CARGO_TARGET_DIR)
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi
cargo build --release --quiet
bin=$(realpath "${CARGO_TARGET_DIR:-target}/release/vibrogrind")

work=$(mktemp -d /tmp/vibrogrind-slurm.XXXXXX)
started=()
cleanup() {
  for p in "${started[@]}"; do kill "$p" 2>/dev/null || true; done
  sleep 1
  for p in "${started[@]}"; do kill -9 "$p" 2>/dev/null || true; done
}
trap cleanup EXIT

# munge: a key if there is none, and a daemon of our own on a private socket.
if [ ! -s /etc/munge/munge.key ]; then
  mkdir -p /etc/munge
  dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
  chmod 400 /etc/munge/munge.key
fi
socket="$work/munge.socket"
munged --force --socket="$socket" --pid-file="$work/munged.pid" \
  --log-file="$work/munged.log" --seed-file="$work/munge.seed"
started+=("$(cat "$work/munged.pid")")

host=$(hostname -s)
cpus=$(nproc)
mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 * 8 / 10 ))
mkdir -p "$work/state" "$work/spool"
export SLURM_CONF="$work/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=vibrogrind-check
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=check Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -f "$SLURM_CONF" -i
sleep 1
started+=("$(cat "$work/slurmctld.pid")")
slurmd -f "$SLURM_CONF"
sleep 1
started+=("$(cat "$work/slurmd.pid")")
for _ in $(seq 1 60); do
  sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)' && break
  sleep 1
done
sinfo

# A plan of 16 points of 30 s simulated each: a task runs for several seconds.
cat >"$work/scene.toml" <<EOF
extends = "$PWD/scenes/paper-vibratory.toml"
t_end_s = 30.0
EOF
cat >"$work/plan.toml" <<EOF
base = "scene.toml"
compute = ["metrics", "beta"]
[[axes]]
path = "exciter.frequency_hz"
values = [100.0, 140.0, 200.0, 250.0]
[[axes]]
path = "exciter.displacement_amplitude_um"
values = [3.0, 6.0, 9.0, 12.0]
EOF
out="$work/out"
"$bin" sweep slurm "$work/plan.toml" --out "$out" --tasks 4 --cpus-per-task 1 --partition check
array=$(sbatch --parsable "$out/sweep.sbatch")
echo "slurm-check: array job $array"
# Kill task 2 once it runs, then submit it again.
for _ in $(seq 1 120); do
  state=$(squeue -h -j "${array}_2" -o %T 2>/dev/null || true)
  [ "$state" = "RUNNING" ] && break
  sleep 0.5
done
[ "$state" = "RUNNING" ] || { echo "slurm-check: task 2 never ran ($state)"; exit 1; }
sleep 1
scancel "${array}_2"
echo "slurm-check: cancelled task ${array}_2 while it ran"
again=$(sbatch --parsable --array=2 "$out/sweep.sbatch")
merge=$(sbatch --parsable --dependency=afterany:$array:$again "$out/merge.sbatch")
echo "slurm-check: task 2 again as $again, merge job $merge"
for _ in $(seq 1 600); do
  squeue -h -j "$merge" 2>/dev/null | grep -q . || break
  sleep 1
done
cat "$out"/logs/merge-*.out
[ -s "$out/merged.csv" ] || { echo "slurm-check: the merge job wrote no table"; exit 1; }

# The same plan locally, unsharded, against the cluster's table.
"$bin" sweep "$work/plan.toml" --out "$work/local" >/dev/null
"$bin" sweep merge "$work/local" --csv "$work/local.csv" >/dev/null
python3 - "$out/merged.csv" "$work/local.csv" <<'EOF'
import csv, sys
def rows(f):
    r = list(csv.DictReader(open(f)))
    for row in r:
        row.pop("wall_s")
    return r
a, b = rows(sys.argv[1]), rows(sys.argv[2])
assert len(a) == 16, len(a)
assert a == b, "the cluster's table differs from the local run"
print(f"slurm-check: the merged table of {len(a)} points equals the local run (all but wall time)")
EOF
echo "slurm-check: passed"
