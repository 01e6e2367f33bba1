#!/bin/bash
# Submits a sharded graph build: an array of N shard tasks and a merge that starts
# only when all of them succeeded. Prints the two job ids ("ARRAY MERGE").
#
#   deploy/slurm/submit-build.sh N PARTS GRAPH BVH_DIR_OR_FILES... [-- BUILD_FLAGS...]
#
# Extra sbatch options (partition, account, time) come from SBATCH_* environment
# variables, which sbatch reads itself (e.g. SBATCH_PARTITION=batch).
set -euo pipefail
if [ "$#" -lt 4 ]; then
  echo "usage: $0 N PARTS GRAPH BVH_DIR_OR_FILES... [-- BUILD_FLAGS...]" >&2
  exit 2
fi
n="$1" parts="$2" graph="$3"; shift 3
case "$n" in ''|*[!0-9]*|0) echo "submit-build: N must be a positive integer, got '$n'" >&2; exit 2;; esac
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
array=$(sbatch --parsable --array="0-$((n - 1))" "$here/build-shard.sbatch" "$parts" "$@")
array="${array%%;*}"
merge=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes "$here/build-merge.sbatch" "$parts" "$graph")
echo "$array ${merge%%;*}"
