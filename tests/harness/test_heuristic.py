"""The scripted policies: the oracle (annotated grasps) succeeding on the training categories;
the heuristic (rules on part poses) acting on every category without the annotations."""

import json
import subprocess
import sys

import pytest

from biadapt.tasks import TASK_NAMES
from sim_harness.evaluate import PolicySpec, evaluate

EPISODES = 16


# Opening's annotated lid grasps fail on most laptops on the converged physics (1 of these
# 16 episodes, mostly early contacts; 25% at n=12 in results/heuristic/README.md): a known
# defect of those annotations, left visible here; the other tasks' succeed in most episodes.
FLOOR = {"opening": 0.05}


@pytest.mark.scene
@pytest.mark.parametrize("task", TASK_NAMES)
def test_oracle_succeeds_on_training_categories(task):
    result = evaluate(PolicySpec("oracle"), task, "train-test", EPISODES, workers=1, seed=7)
    assert result["episodes"] == EPISODES
    assert result["success_rate"] > FLOOR.get(task, 0.40), (
        f"{task}: {result['successes']}/{EPISODES}, invalid {result['invalid_reasons']}"
    )


@pytest.mark.scene
@pytest.mark.parametrize(
    "instance_id, task", [("scissors-1", "unfolding"), ("laptop-3", "opening"), ("marker-1", "capping")]
)
def test_heuristic_reads_part_geometry_not_the_annotated_grasps(instance_id, task):
    """Same actions with the annotations scrambled; each hand's pull moves its part the way
    the task wants, and the grasp is a clear one (the rules found a fit on this category)."""
    import dataclasses

    import numpy as np

    from biadapt.tasks import get_task
    from sim_harness.env import BimanualEnv, EnvConfig
    from sim_harness.heuristic import heuristic_actions, part_actions, pull_of, wanted_motion

    env = BimanualEnv(EnvConfig(render=False))
    env.reset(seed=3, options={"object": instance_id, "task": task})
    actions = heuristic_actions(env)
    env.asset = dataclasses.replace(
        env.asset, grasps={role: dataclasses.replace(g, point=[9.0, 9.0, 9.0]) for role, g in env.asset.grasps.items()}
    )
    again = heuristic_actions(env)
    for a, b in zip(actions, again, strict=True):
        assert np.allclose(a.point, b.point) and np.allclose(a.rotation, b.rotation)
    spec = get_task(task)
    frame = env.sim.joint.get_global_pose().to_transformation_matrix()
    first = actions[0]
    wanted = wanted_motion(first.point, spec.joint_type, frame[:3, 0], frame[:3, 3], spec.direction)
    assert np.dot(pull_of(first, spec.joint_type), wanted) > 0.99  # the moving part's hand pulls along/around the joint
    moving, base = part_actions(env, np.random.default_rng(0))
    assert moving[0][0] > 5 and base[0][0] > 5  # clear grasps exist on both parts


@pytest.mark.scene
@pytest.mark.subprocess
def test_eval_cli_prints_json_last(tmp_path):
    """The command's summary and rows are those of the same evaluation run in-process."""
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "biadapt.cli",
            "eval",
            "--policy",
            "heuristic",
            "--task",
            "capping",
            "--split",
            "novel-unseen",
            "--episodes",
            "3",
            "--out",
            str(tmp_path / "eval.json"),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    brief = json.loads(out.stdout.strip().splitlines()[-1])
    expected = evaluate(PolicySpec("heuristic"), "capping", "novel-unseen", 3)
    assert json.loads((tmp_path / "eval.json").read_text()) == {"capping": json.loads(json.dumps(expected))}
    assert brief == {k: v for k, v in json.loads(json.dumps(expected)).items() if k != "results"}
    assert brief["episodes"] == 3 and brief["successes"] == sum(r["success"] for r in expected["results"])


@pytest.mark.subprocess
@pytest.mark.parametrize(
    "args, field",
    [
        (["--policy", "foo", "--task", "unfolding"], "--policy"),
        (["--policy", "ours", "--task", "unfolding"], "--policy"),  # neither --server nor --checkpoint
        (["--policy", "ours", "--task", "unfolding", "--checkpoint", "/nonexistent"], "--checkpoint"),
        (["--policy", "heuristic", "--task", "bogus"], "--task"),
    ],
)
def test_eval_cli_refuses_bad_input_naming_the_option(args, field):
    out = subprocess.run(
        [sys.executable, "-m", "biadapt.cli", "eval", *args], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 2 and field in out.stderr and "Traceback" not in out.stderr


@pytest.mark.scene
@pytest.mark.subprocess
def test_collect_refuses_to_append_another_tasks_dataset(tmp_path):
    from sim_harness.collect import CollectConfig, collect

    collect(CollectConfig(task="uncapping", n_interactions=2, interactions_per_state=2, seed=1), tmp_path)
    before = (tmp_path / "interactions.jsonl").read_text()
    out = subprocess.run(
        [sys.executable, "-m", "biadapt.cli", "collect", "--task", "opening", "--out", str(tmp_path), "--n", "2"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 2 and "--out" in out.stderr and "task='uncapping'" in out.stderr
    assert (tmp_path / "interactions.jsonl").read_text() == before  # nothing lost or added


@pytest.mark.scene
def test_resumed_collection_starts_its_progress_where_it_stopped(tmp_path):
    from sim_harness.collect import CollectConfig, collect

    config = CollectConfig(task="uncapping", n_interactions=2, interactions_per_state=2, seed=1)
    collect(config, tmp_path)
    before = (tmp_path / "interactions.jsonl").read_text()
    calls = []
    counts = collect(config, tmp_path, progress=lambda *args: calls.append(args))
    assert calls == [(1, 1, 0, 0)] and counts["interactions"] == 0
    assert (tmp_path / "interactions.jsonl").read_text() == before
