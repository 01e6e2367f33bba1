#!/bin/bash
# One block of a sharded graph build (the distance and transition stage), as a task
# of a Slurm job array: array task T writes PARTS/part-T.mgpart (its shard index and
# count are stored inside the part). Submit it with
# the merge as its dependency through deploy/slurm/submit-build.sh.
#
#   sbatch --array=0-(N-1) deploy/slurm/build-shard.sbatch PARTS BVH_DIR_OR_FILES... [-- BUILD_FLAGS...]
#
# BUILD_FLAGS (e.g. --fps 30 --threshold 0.04) must be the same for every shard; the
# merge refuses parts built from other inputs or parameters.
#SBATCH --job-name=mograph-build-shard
#SBATCH --cpus-per-task=2
#SBATCH --output=mograph-build-shard-%A_%a.out
set -euo pipefail
if [ "$#" -lt 2 ]; then
  echo "usage: sbatch --array=0-(N-1) $0 PARTS BVH_DIR_OR_FILES... [-- BUILD_FLAGS...]" >&2
  exit 2
fi
parts="$1"; shift
bvh=()
while [ "$#" -gt 0 ] && [ "$1" != "--" ]; do bvh+=("$1"); shift; done
[ "${1:-}" = "--" ] && shift
mkdir -p "$parts"
# --shard env: the index and count from SLURM_ARRAY_TASK_ID / _COUNT (/ _MIN / _STEP).
exec "${MOGRAPH:-mograph}" build --bvh "${bvh[@]}" --shard env --out "$parts/part-$SLURM_ARRAY_TASK_ID.mgpart" "$@"
