"""Re-run one logged episode from its seed and actions, film it, and check it ends as logged.

The harness is deterministic (a fresh scene per reset, the start state from the seed), so the
same object, seed and action pair give the same outcome; a difference means the harness
changed since the log was written, or the log was altered.  A collection's interactions of
one object state share a scene (``sim_harness.collect``), and PhysX's contact caches carry
from one to the next, so interaction ``k`` replays after the state's interactions before it.
Logs it reads: the experiment's
``episodes/<cell>.jsonl``, the adaptation loop's ``interactions.jsonl``, a collection's
``interactions.jsonl`` (rows with ``instance_id``, ``seed`` and the actions ``p1 R1 p2 R2``),
and ``biadapt eval --out`` files.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from sim_harness.jsonl import compressed_path, read_json_lines, stored_path

OUTCOME_KEYS = ("success", "valid", "invalid_reason", "raw_success", "solo1_success", "solo2_success")
MEASURE_KEYS = ("joint_delta", "object_shift", "tilt_deg")
MEASURE_TOLERANCE = 1e-6  # a deterministic re-run repeats them to the last digit; this only absorbs JSON round-off


class ReplayError(ValueError):
    """The log cannot be replayed (no such episode, no actions, no task)."""


def read_episode_rows(path: str | Path) -> list[dict]:
    """Rows of a JSONL log (plain or its ``.jsonl.gz``, as committed logs are), or the
    per-episode results of a ``biadapt eval --out`` JSON file."""
    path = Path(path)
    if stored_path(path) is None:
        raise ReplayError(f"{path}: no such file (nor {compressed_path(path).name})")
    if path.suffix == ".json":
        summaries = json.loads(path.read_text())
        return [row | {"task": row.get("task", s["task"])} for s in summaries.values() for row in s["results"]]
    return read_json_lines(path)


def select_row(rows: list[dict], episode: int, task: str | None = None) -> dict:
    """The row whose ``index`` is ``episode`` (the last copy, as resumed logs read it); rows
    without an index (a collection's) are taken by position."""
    if task is not None:
        rows = [r for r in rows if r.get("task", task) == task]
    if rows and all("index" in r for r in rows):
        by_index = {int(r["index"]): r for r in rows}
        if episode not in by_index:
            raise ReplayError(
                f"no episode with index {episode} (the log has {len(by_index)}: {min(by_index)}-{max(by_index)})"
            )
        return by_index[episode]
    if not 0 <= episode < len(rows):
        raise ReplayError(f"no episode {episode}: the log has {len(rows)} rows")
    return rows[episode]


def interactions_before(rows: list[dict], row: dict) -> list[dict]:
    """A collection record's predecessors in its state's scene (none for an episode: a fresh scene each)."""
    if not isinstance(row["seed"], list):
        return []
    earlier = {r["seed"][1]: r for r in rows if r.get("obs_id") == row.get("obs_id") and r["seed"][1] < row["seed"][1]}
    return [earlier[k] for k in sorted(earlier)]


def replay_seed(row: dict) -> int:
    """The reset seed: an episode's ``seed``, or a collection record's state seed (``[state, k]``)."""
    seed = row["seed"]
    return int(seed[0] if isinstance(seed, list) else seed)


def logged_with_dual_check(row: dict) -> bool:
    """A logged raw success without one-hand results was scored without the dual check."""
    return not (row.get("raw_success") and row.get("solo1_success") is None)


def mismatches(logged: dict, replayed: dict) -> list[tuple[str, object, object]]:
    """(key, logged, replayed) for every outcome the log holds that the replay does not repeat."""
    out = [(k, logged[k], replayed[k]) for k in OUTCOME_KEYS if k in logged and logged[k] != replayed[k]]
    out += [
        (k, logged[k], replayed[k])
        for k in MEASURE_KEYS
        if k in logged and abs(float(logged[k]) - float(replayed[k])) > MEASURE_TOLERANCE
    ]
    return out


def replay_row(row: dict, task: str | None, out: str | Path | None, film=None, before: Sequence[dict] = ()) -> dict:
    """Re-run ``row`` (after the interactions ``before`` it in its scene, unfilmed), filmed to
    ``out`` (an .mp4 path, or a folder for ``video_name``'s) unless None; returns the replayed
    info, the mismatches with the log and the video's path."""
    from sim_harness.env import BimanualEnv, EnvConfig
    from sim_harness.primitive import actions_from_fields
    from sim_harness.recording import FilmSettings, caption_of, record_step, video_name

    task = row.get("task") or task
    if task is None:
        raise ReplayError("the row does not name its task: pass --task")
    try:
        pair, earlier = actions_from_fields(row), [actions_from_fields(r) for r in before]
    except KeyError:
        raise ReplayError(
            "the row holds no actions (p1, R1, p2, R2): logs written before actions were logged cannot be replayed"
        ) from None
    if "instance_id" not in row or "seed" not in row:
        raise ReplayError("the row lacks instance_id or seed")
    seed = replay_seed(row)
    env = BimanualEnv(EnvConfig(dual_check=logged_with_dual_check(row), render=False))
    env.reset(seed=seed, options={"object": row["instance_id"], "task": task})
    for previous in earlier:
        env.step(previous)
    method = f"replay-{row['version']}" if row.get("version") else "replay"
    video = None
    if out is None:
        info = env.step(pair)[4]
    else:
        info, recorder = record_step(
            env, pair, caption_of(task, row["instance_id"], seed, method), film or FilmSettings()
        )
        out = Path(out)
        video = recorder.save(out if out.suffix == ".mp4" else out / video_name(task, row["instance_id"], seed, method))
    return {
        "task": task,
        "instance_id": row["instance_id"],
        "seed": seed,
        "replayed": info,
        "mismatches": mismatches(row, info),
        "video": None if video is None else str(video),
    }
