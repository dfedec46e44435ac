#!/usr/bin/env bash
# Submits a diagnosis plan to Slurm: an array job of TASKS shards of its candidates, then
# a merge job that concludes the diagnosis when every shard succeeded
# (--dependency=afterok) and writes its JSON and report. Prints the merge job's id.
#   servoscope diagnose MODEL --data a.csv b.csv --plan plan.json
#   contrib/slurm/submit_diagnosis.sh plan.json 8 diagnosis.json
# The merge job's output file (servoscope-diagnose-merge-JOBID.out) holds the verdict.
# SERVOSCOPE names the binary (default: servoscope on the PATH); extra sbatch options
# (partition, time limit) go in SBATCH_OPTIONS.
set -euo pipefail
if [ $# -lt 3 ]; then
    echo "usage: $0 PLAN TASKS DIAGNOSIS_JSON [PARTS_DIR]" >&2
    exit 2
fi
plan="$1" tasks="$2" json="$3" parts="${4:-parts}"
here="$(cd "$(dirname "$0")" && pwd)"
servoscope="${SERVOSCOPE:-servoscope}"
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_OPTIONS:-} --array="0-$((tasks - 1))" \
    "$here/diagnose.sbatch" "$plan" "$parts")
array="${array%%;*}"
# shellcheck disable=SC2086
sbatch --parsable ${SBATCH_OPTIONS:-} --job-name=servoscope-diagnose-merge \
    --output=servoscope-diagnose-merge-%j.out --dependency="afterok:$array" \
    --wrap="'$servoscope' diagnose merge '$plan' '$parts'/part_*.json --json '$json'"
