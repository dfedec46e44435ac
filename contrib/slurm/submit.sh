#!/usr/bin/env bash
# Submits a sweep plan to Slurm: an array job of TASKS shards, then a merge job that
# runs only when every shard succeeded (--dependency=afterok). Prints the merge job's id.
#   servoscope sweep MODEL --data step.csv --samples 1000 --dist 'beta=normal(1.2e9,5%)' --plan plan.json
#   contrib/slurm/submit.sh plan.json 16 table.csv
# SERVOSCOPE names the binary (default: servoscope on the PATH); extra sbatch options
# (partition, time limit) go in SBATCH_OPTIONS.
set -euo pipefail
if [ $# -lt 3 ]; then
    echo "usage: $0 PLAN TASKS TABLE [PARTS_DIR]" >&2
    exit 2
fi
plan="$1" tasks="$2" table="$3" parts="${4:-parts}"
here="$(cd "$(dirname "$0")" && pwd)"
servoscope="${SERVOSCOPE:-servoscope}"
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_OPTIONS:-} --array="0-$((tasks - 1))" \
    "$here/sweep.sbatch" "$plan" "$parts")
array="${array%%;*}"
# shellcheck disable=SC2086
sbatch --parsable ${SBATCH_OPTIONS:-} --job-name=servoscope-merge \
    --output=servoscope-merge-%j.out --dependency="afterok:$array" \
    --wrap="'$servoscope' sweep merge '$plan' '$parts'/part_*.csv -o '$table'"
