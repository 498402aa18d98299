#!/usr/bin/env bash
# Figures of a farm bake (BENCHMARKS.md, "Farm bakes"): the one-machine bake
# of a scene against the same bake as N shards and a merge, run (1) by hand
# one after another, which separates the work each shard repeats from the
# work that is split, and (2) through `paintbake farm --slurm` on a
# one-node Slurm cluster started on this machine (scripts/slurm-local.sh),
# which adds the scheduling.  Wall and CPU seconds of every step (GNU time).
#
#   bench/farm/farm_bench.sh PAINTBAKE SCENE.json [N]      (N = 4)
#
# The Slurm part is skipped when slurm-wlm and munge are missing.
set -euo pipefail
PB=$(realpath "$1")
SCENE=$(realpath "$2")
N=${3:-4}
HERE=$(cd "$(dirname "$0")" && pwd)
TMP=$(mktemp -d "${TMPDIR:-/tmp}/pb-farm-bench.XXXXXX")
CLUSTER=""
cleanup() {
    [ -z "$CLUSTER" ] || bash "$HERE/../../scripts/slurm-local.sh" stop "$CLUSTER" >/dev/null 2>&1 || true
    rm -rf "$TMP"
}
trap cleanup EXIT
[ -x /usr/bin/time ] || { echo "needs GNU time (/usr/bin/time, Debian package time)" >&2; exit 1; }

# timed NAME CMD...: prints "NAME wall_s cpu_s" (user + system, children included).
timed() {
    local name=$1
    shift
    /usr/bin/time -f "%e %U %S" -o "$TMP/time" "$@" >"$TMP/last" 2>&1 ||
        { cat "$TMP/last" >&2; exit 1; }
    awk -v n="$name" '{ printf "%-22s %8.2f %8.2f\n", n, $1, $2 + $3 }' "$TMP/time"
}

echo "# uptime: $(uptime)"
echo "# step                   wall_s    cpu_s"
timed "plain (2 threads)" "$PB" bake "$SCENE" -o "$TMP/plain" --threads 2 --quiet
timed "plain (1 thread)" "$PB" bake "$SCENE" -o "$TMP/plain1" --threads 1 --quiet
# a shard with (almost) no quads: what every shard repeats
timed "shard 0/1000 (fixed)" "$PB" bake "$SCENE" -o "$TMP/tiny" --shard 0/1000 --threads 1 --quiet
dirs=()
for ((i = 0; i < N; i++)); do
    timed "shard $i/$N (1 thread)" "$PB" bake "$SCENE" -o "$TMP/s$i" --shard "$i/$N" --threads 1 --quiet
    dirs+=("$TMP/s$i")
done
timed "merge (2 threads)" "$PB" merge "${dirs[@]}" -o "$TMP/merged" --threads 2 --quiet
diff -r "$TMP/plain" "$TMP/merged" >/dev/null && echo "# merged = plain, byte for byte" ||
    { echo "merged differs from plain" >&2; exit 1; }
echo "# bytes: plain $(du -sb "$TMP/plain" | cut -f1), shards $(du -scb "${dirs[@]}" | tail -1 | cut -f1)"

if ! command -v slurmctld >/dev/null 2>&1 && [ ! -x /usr/sbin/slurmctld ]; then
    echo "# Slurm not installed: farm part skipped"
    exit 0
fi
CLUSTER=$(bash "$HERE/../../scripts/slurm-local.sh" start)
# shellcheck disable=SC1091
source "$CLUSTER/env"
t0=$(date +%s.%N)
"$PB" farm "$SCENE" -o "$TMP/farm" --slurm --tasks "$N" >"$TMP/farm.out"
merge=$(sed -n 's/^farm: shard_job=[0-9]* merge_job=\([0-9]*\)$/\1/p' "$TMP/farm.out")
while squeue --noheader --format=%F | grep -qx "$merge"; do sleep 0.05; done
t1=$(date +%s.%N)
diff -r "$TMP/plain" "$TMP/farm" >/dev/null && echo "# farm = plain, byte for byte" ||
    { echo "farm bake differs from plain" >&2; exit 1; }
awk -v a="$t0" -v b="$t1" -v n="$N" 'BEGIN { printf "%-22s %8.2f        -\n", "farm --slurm " n " tasks", b - a }'
# the timeline in slurmctld's log: submission, each start and end, ms resolution
echo "# slurmctld timeline (s after the shard job's submission):"
awk '/_slurm_rpc_submit_batch_job|Allocate JobId|Started JobId|_job_complete: .* done/ {
        t = substr($1, 2, 23); split(t, d, "T"); split(d[2], h, ":")
        s = h[1] * 3600 + h[2] * 60 + h[3]; if (t0 == "") t0 = s
        sub(/^\[[^]]*\] /, ""); printf "  %7.2f  %s\n", s - t0, $0 }' "$CLUSTER/slurmctld.log"
