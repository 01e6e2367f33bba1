#!/bin/bash
# Joins the parts of a sharded build into one graph file (runs after every task of
# the build-shard array succeeded: --dependency=afterok:ARRAY_JOB_ID).
#
#   sbatch --dependency=afterok:JOB deploy/slurm/build-merge.sbatch PARTS GRAPH
#SBATCH --job-name=mograph-build-merge
#SBATCH --cpus-per-task=2
#SBATCH --output=mograph-build-merge-%j.out
set -euo pipefail
if [ "$#" -ne 2 ]; then
  echo "usage: sbatch --dependency=afterok:JOB $0 PARTS GRAPH" >&2
  exit 2
fi
shopt -s nullglob
parts=("$1"/part-*.mgpart)
if [ "${#parts[@]}" -eq 0 ]; then
  echo "build-merge: no part-*.mgpart in $1" >&2
  exit 1
fi
exec "${MOGRAPH:-mograph}" build --merge "${parts[@]}" --out "$2"
