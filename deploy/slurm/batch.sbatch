#!/bin/bash
# Batch synthesis over a JSON-lines file as a Slurm job array: task I of N runs the
# jobs k with k mod N = I (mograph batch reads SLURM_ARRAY_TASK_ID / _COUNT / _MIN /
# _STEP itself). All tasks write into the same OUT folder; a rerun of the same array
# skips what is complete, so a requeued or failed task is simply submitted again.
#
#   sbatch --array=0-3 deploy/slurm/batch.sbatch GRAPH JOBS.jsonl OUT
#
# MOGRAPH (default: mograph on PATH) is the binary; GRAPH, JOBS.jsonl and OUT must be
# on a file system every node sees. The task fails (exit 3) when one of its jobs
# failed; OUT/log.shard-I-of-N.jsonl says which and why.
#SBATCH --job-name=mograph-batch
#SBATCH --cpus-per-task=2
#SBATCH --output=mograph-batch-%A_%a.out
set -euo pipefail
if [ "$#" -ne 3 ]; then
  echo "usage: sbatch --array=0-(N-1) $0 GRAPH JOBS.jsonl OUT" >&2
  exit 2
fi
exec "${MOGRAPH:-mograph}" batch --graph "$1" --jobs "$2" --out "$3"
