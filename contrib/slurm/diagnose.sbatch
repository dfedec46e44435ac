#!/usr/bin/env bash
# One task of a diagnosis's job array: screens this task's shard of the plan's candidates
# (the shard comes from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT). Submit it with
# submit_diagnosis.sh, which adds the merge job; by hand:
#   sbatch --array=0-3 contrib/slurm/diagnose.sbatch plan.json parts
#SBATCH --job-name=servoscope-diagnose
#SBATCH --output=servoscope-diagnose-%A_%a.out
#SBATCH --ntasks=1
set -euo pipefail
plan="$1"
parts="${2:-parts}"
servoscope="${SERVOSCOPE:-servoscope}"
mkdir -p "$parts"
"$servoscope" diagnose run "$plan" -o "$parts/part_${SLURM_ARRAY_TASK_ID}.json"
