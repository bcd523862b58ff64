#!/usr/bin/env bash
# Scale-out checked on a real Slurm: start a single-node cluster from Debian's packages (as
# root; it installs slurm-wlm and munge with apt if they are missing, and says so), submit
# examples/render-array.sbatch as a 4-task array job rendering scenes/cornell-box.json, merge
# the shards, and compare the merge with one run of the same settings bit for bit (the pixel
# rows of the total, every layer and their standard errors). Prints PASS or FAIL and leaves the
# files in target/slurm-check. Usage: tools/slurm-shard-check.sh [SAMPLES]
set -euo pipefail
cd "$(dirname "$0")/.."
samples="${1:-256}"
if [ "$(id -u)" -ne 0 ]; then
  echo "this starts slurmctld, slurmd and munged: run it as root" >&2
  exit 2
fi
if ! command -v slurmctld > /dev/null || ! command -v munged > /dev/null; then
  echo "installing slurm-wlm and munge (Debian packages)"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge > /dev/null
fi
cargo build --release --locked
bin="$(pwd)/target/release"
work="$(pwd)/target/slurm-check"
rm -rf "$work"
mkdir -p "$work/state" "$work/spool" "$work/out"
host="$(hostname -s)"

# munge: a fresh key, the daemon as its own user.
install -d -o munge -g munge -m 700 /etc/munge /var/lib/munge /var/log/munge /run/munge
head -c 1024 /dev/urandom > /etc/munge/munge.key
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
su -s /bin/sh munge -c "munged --force"

memory_mb=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 512 ))
mkdir -p /etc/slurm
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=tprf-check
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
ReturnToService=2
NodeName=$host CPUs=$(nproc) RealMemory=$memory_mb State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES State=UP
CONF
stop() {
  scontrol shutdown > /dev/null 2>&1 || true
  pkill -x munged > /dev/null 2>&1 || true
}
trap stop EXIT
slurmctld
slurmd
for _ in $(seq 1 30); do
  if sinfo -h -o %T 2>/dev/null | grep -q idle; then break; fi
  sleep 1
done
sinfo

began=$(date +%s.%N)
job=$(PATH="$bin:$PATH" SAMPLES="$samples" SEED=7 sbatch --parsable --array=0-3 \
  --chdir="$work" --output="$work/task-%a.log" \
  examples/render-array.sbatch "$(pwd)/scenes/cornell-box.json" "$work/out/cornell")
echo "array job $job submitted"
for _ in $(seq 1 600); do
  if [ -z "$(squeue -h -j "$job" 2>/dev/null)" ]; then break; fi
  sleep 1
done
ended=$(date +%s.%N)
sacct -j "$job" -n -o JobID,State,ExitCode 2>/dev/null || true
ls "$work"/out
"$bin/tprf" merge "$work"/out/cornell-part-*.json -o "$work/merged.json"
"$bin/tprf" render scenes/cornell-box.json --samples "$samples" --seed 7 -o "$work/one.json" > /dev/null
python3 - "$work/one.json" "$work/merged.json" <<'PY'
import json, sys
one, merged = (json.load(open(p)) for p in sys.argv[1:3])
keys = ["total", "total_std_error", "layers", "layer_std_error"]
same = all(one[k] == merged[k] for k in keys)
counts = all(one[a][b] == merged[a][b] for a, b in [("left_out", "paths_cut_past_window"), ("left_out", "paths_at_depth_cap"), ("stats", "paths"), ("stats", "rays")])
print("shards merged from", len(merged["merged_from"]), "tasks;", "rows and errors identical:", same, "; counts identical:", counts)
print("PASS" if same and counts else "FAIL")
sys.exit(0 if same and counts else 1)
PY
awk -v a="$began" -v b="$ended" 'BEGIN { printf "array job wall time: %.1f s\n", b - a }'
