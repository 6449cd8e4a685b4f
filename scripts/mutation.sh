#!/usr/bin/env bash
# Mutation testing (cosmic-ray) of sim_harness/tasks/ and sim_harness/primitive.py with the fast
# tier's harness tests: each mutant (a flipped comparison, a changed number, ...) that no test
# fails on is listed in runs/mutation/report.txt as a survivor. cosmic-ray edits the files in
# place, so it runs in a throwaway copy of this tree (uncommitted edits included): stopping it
# midway never leaves a mutant here. The code that only runs inside a SAPIEN scene (the trial
# loop, the state probe, the contact guard, a hand's motion) is left out: no fast test can reach it (the
# scene tier, tests/harness/test_primitive.py and test_tasks.py, does); MUTATE_SCENE_CODE=1
# includes it.   Usage: bash scripts/mutation.sh [TIME_LIMIT_S (3600)]
set -euo pipefail
if [ "${1:-}" = "-h" ] || [ "${1:-}" = "--help" ]; then sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0; fi
cd "$(dirname "$0")/.."
ROOT="$PWD"
PY="${PY:-.venv/bin/python}"
OUT="$ROOT/runs/mutation"
mkdir -p "$OUT"
WORK="$(mktemp -d "${TMPDIR:-/tmp}/biadapt-mutation-XXXXXX")"
trap 'rm -rf "$WORK"' EXIT
{ git ls-files -z; git ls-files -z --others --exclude-standard; } | grep -zv -e "^\.venv$" -e "^\.vulkan$" \
  | xargs -0 cp --parents -t "$WORK"
ln -s "$ROOT/.venv" "$WORK/.venv"
[ -e "$ROOT/.vulkan" ] && ln -s "$ROOT/.vulkan" "$WORK/.vulkan"
cd "$WORK"
export PYTHONPATH="$WORK"
BIN="$(dirname "$PY")"
"$BIN/cosmic-ray" init scripts/mutation.toml session.sqlite
"$BIN/cr-filter-operators" session.sqlite scripts/mutation.toml
if [ "${MUTATE_SCENE_CODE:-0}" != 1 ]; then
  "$PY" - <<'PYTHON'
import ast
from pathlib import Path

from cosmic_ray.work_db import WorkDB, use_db
from cosmic_ray.work_item import WorkerOutcome, WorkResult

SCENE_ONLY = {"run_primitive", "_run_checked", "_HandPlan.move", "StateProbe", "_ContactGuard"}  # need a scene or a hand


def named(nodes, prefix=""):
    for node in nodes:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            yield prefix + node.name, node
            yield from named(node.body, f"{prefix}{node.name}.")


tree = ast.parse(Path("sim_harness/primitive.py").read_text())
spans = [(min([n.lineno] + [d.lineno for d in n.decorator_list]), n.end_lineno) for name, n in named(tree.body) if name in SCENE_ONLY]
with use_db("session.sqlite", WorkDB.Mode.open) as db:
    for item in list(db.pending_work_items):
        if all(m.module_path.as_posix() == "sim_harness/primitive.py" and any(a <= m.start_pos[0] <= b for a, b in spans)
               for m in item.mutations):
            db.set_result(item.job_id, WorkResult(output="needs a SAPIEN scene", worker_outcome=WorkerOutcome.SKIPPED))
PYTHON
fi
echo "[mutation] baseline: the tests must pass on the unmutated code" >&2
"$BIN/cosmic-ray" baseline scripts/mutation.toml
status=0
timeout "${1:-3600}" "$BIN/cosmic-ray" exec scripts/mutation.toml session.sqlite || status=$?
[ "$status" = 124 ] && echo "[mutation] time limit reached: the report lists the rest as pending" >&2
"$BIN/cr-report" session.sqlite --show-pending > "$OUT/report.txt"
cp session.sqlite "$OUT/session.sqlite"
tail -n 3 "$OUT/report.txt" >&2
echo "[mutation] survivors: grep -B1 -A12 'test outcome: TestOutcome.SURVIVED' $OUT/report.txt" >&2
