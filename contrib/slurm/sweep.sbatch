#!/usr/bin/env bash
# One task of a sweep's job array: runs this task's shard of the plan (the shard comes
# from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT). Submit it with submit.sh, which
# adds the merge job; by hand:
#   sbatch --array=0-3 contrib/slurm/sweep.sbatch plan.json parts
#SBATCH --job-name=servoscope-sweep
#SBATCH --output=servoscope-sweep-%A_%a.out
#SBATCH --ntasks=1
set -euo pipefail
plan="$1"
parts="${2:-parts}"
servoscope="${SERVOSCOPE:-servoscope}"
mkdir -p "$parts"
"$servoscope" sweep run "$plan" -o "$parts/part_${SLURM_ARRAY_TASK_ID}.csv"
