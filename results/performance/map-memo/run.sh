#!/usr/bin/env bash
# The evaluation stage of one small copy of a run, once per (name, checkout) in the order given,
# each on a fresh copy of the template; wall and CPU seconds (the whole invocation, children
# included, as /usr/bin/time counts them) go to WORK_DIR/NAME.time.
#   bash results/performance/map-memo/run.sh TEMPLATE_DIR WORK_DIR NAME=CHECKOUT [NAME=CHECKOUT ...]
# TEMPLATE_DIR: a run folder whose stages up to adapt are done, with its own config.json.
set -euo pipefail
template=$1 work=$2
shift 2
mkdir -p "$work"
for spec in "$@"; do
  name=${spec%%=*} code=${spec#*=}
  run="$work/$name"
  rm -rf "$run" && cp -a "$template" "$run"
  uptime > "$run.load-start"
  PYTHONPATH=$code OMP_WAIT_POLICY=PASSIVE /usr/bin/time -f "wall %e user %U sys %S" -o "$run.time" \
    "$code/.venv/bin/biadapt" experiment --config "$run/config.json" --run-dir "$run" > "$run.log" 2>&1
  uptime > "$run.load-end"
done
