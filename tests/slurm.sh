#!/usr/bin/env bash
# The design-study sweep on a real Slurm: installs Debian's slurm-wlm daemons and munge if
# they are missing, starts a one-node cluster on this machine (munged, slurmctld, slurmd,
# a minimal slurm.conf in a scratch folder), submits the script `knuckle sweep
# --emit-sbatch` writes for a 4-shard array with `sbatch --wait`, waits for its merge
# job, and checks the merged CSV is byte-identical to the single-machine run. Stops
# everything it started, whatever happens. Needs root (apt-get, munge) and the built
# binary: run after `cargo build --release` (CI runs it after the tests).
#
#   bash tests/slurm.sh [path/to/knuckle]
set -euo pipefail
cd "$(dirname "$0")/.."
knuckle=$(realpath "${1:-target/release/knuckle}")
study=fig-5.28
[ -x "$knuckle" ] || { echo "slurm test: no $knuckle; build it first" >&2; exit 1; }

need=()
command -v slurmctld >/dev/null || need+=(slurmctld)
command -v slurmd >/dev/null || need+=(slurmd)
command -v sbatch >/dev/null || need+=(slurm-client)
command -v munged >/dev/null || need+=(munge)
if [ ${#need[@]} -gt 0 ]; then
    echo "slurm test: installing ${need[*]}" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi

scratch=$(mktemp -d /tmp/knuckle-slurm.XXXXXX)
chmod 755 "$scratch"
pids=()
stop() {
    status=$?
    if [ -n "${SLURM_CONF:-}" ]; then
        scancel --user=root >/dev/null 2>&1 || true
    fi
    for pid in "${pids[@]}"; do
        kill "$pid" >/dev/null 2>&1 || true
    done
    for pid in "${pids[@]}"; do
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    done
    if [ $status -ne 0 ]; then
        echo "slurm test: FAILED; logs:" >&2
        tail -n 20 "$scratch"/*.log "$scratch"/out/slurm/* 2>/dev/null >&2 || true
    fi
    rm -rf "$scratch"
    exit $status
}
trap stop EXIT

# munge: its key (created at install), its run directory, the daemon as the munge user.
[ -f /etc/munge/munge.key ] || mungekey --create >/dev/null
mkdir -p /run/munge "$scratch/munge"
chown munge:munge /run/munge "$scratch/munge"
chmod 700 "$scratch/munge"
runuser -u munge -- munged --pid-file="$scratch/munge/munged.pid" --log-file="$scratch/munge/munged.log" \
    --seed-file="$scratch/munge/munged.seed"
for _ in $(seq 50); do [ -s "$scratch/munge/munged.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$scratch/munge/munged.pid")")

host=$(hostname -s)
memory=$(( $(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) - 1024 ))
cpus=$(nproc)
mkdir -p "$scratch/state" "$scratch/spool"
cat > "$scratch/slurm.conf" <<EOF
ClusterName=knuckle
SlurmctldHost=localhost
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=$scratch/state
SlurmdSpoolDir=$scratch/spool
SlurmctldPidFile=$scratch/slurmctld.pid
SlurmdPidFile=$scratch/slurmd.pid
SlurmctldLogFile=$scratch/slurmctld.log
SlurmdLogFile=$scratch/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
SlurmdParameters=config_overrides
DependencyParameters=kill_invalid_depend
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$scratch/slurm.conf"
slurmctld -c -i
for _ in $(seq 50); do [ -s "$scratch/slurmctld.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$scratch/slurmctld.pid")")
slurmd
for _ in $(seq 50); do [ -s "$scratch/slurmd.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$scratch/slurmd.pid")")
for _ in $(seq 100); do
    sinfo -h -o %T 2>/dev/null | grep -q idle && break
    sleep 0.2
done
sinfo -h -o "%N %T %c"

# The reference: the same study on this machine, one run.
"$knuckle" sweep "$study" --out "$scratch/single" --quiet >/dev/null
"$knuckle" sweep "$study" --emit-sbatch "$scratch/sweep.sbatch" --shards 4 --out "$scratch/out"
array=$(sbatch --parsable --wait "$scratch/sweep.sbatch")
echo "slurm test: array job $array done"
merge=$(cat "$scratch/out/slurm/merge.jobid")
for _ in $(seq 600); do
    [ -z "$(squeue -h -j "$merge" 2>/dev/null)" ] && break
    sleep 0.2
done
state=$(scontrol show job "$merge" 2>/dev/null | grep -o 'JobState=[A-Z]*' || echo "JobState=unknown")
echo "slurm test: merge job $merge $state"
[ "$state" = JobState=COMPLETED ]
for k in 1 2 3 4; do
    [ -s "$scratch/out/shards/$study.shard-$k-of-4.csv" ]
    [ -s "$scratch/out/shards/$study.shard-$k-of-4.json" ]
done
cmp "$scratch/single/$study.csv" "$scratch/out/$study.csv"
echo "slurm test: the merged CSV of 4 shards equals the single run ($(wc -l < "$scratch/out/$study.csv") lines)"
