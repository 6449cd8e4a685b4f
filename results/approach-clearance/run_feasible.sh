#!/bin/bash
# The evaluations of compare.md, on seed 0's base networks, novel-seen, the run's episode seed:
#   ours (mapped contacts, Table II's "Ours w/o FA"), 100 episodes a task, feasible-only; its
#     best-ranked rows are the run's committed cell;
#   dualafford (the affordance heads' contacts), 50 episodes a task, feasible-only and
#     best-ranked (the run evaluates no DualAfford cell on novel-seen).
# Needs the run's seed folder (its models/ and support/); a finished evaluation is skipped.
# Usage: bash results/approach-clearance/run_feasible.sh [RUN_SEED_DIR]
set -euo pipefail
run=${1:-runs/paper-cpu-h4/seed-0}
raw=$(dirname "$0")/raw
mkdir -p "$raw"
evaluate() {  # policy cell-name task episodes variant [flags...]
  local policy=$1 cell=$2 task=$3 episodes=$4 variant=$5
  shift 5
  local out=$raw/$cell.$variant.$task.novel-seen.json
  [ -f "$out" ] && return
  biadapt eval --policy "$policy" --checkpoint "$run/models/base-$task" --supporting-set "$run/support" \
    --task "$task" --split novel-seen --episodes "$episodes" --seed 0 "$@" --out "$out.partial"
  mv "$out.partial" "$out"
}
for t in opening closing capping unfolding uncapping; do
  evaluate ours ours.base-b0 "$t" 100 feasible --feasible-only
done
for t in opening closing capping unfolding uncapping; do
  evaluate dualafford dualafford.base-b0 "$t" 50 feasible --feasible-only
  evaluate dualafford dualafford.base-b0 "$t" 50 best-ranked
done
