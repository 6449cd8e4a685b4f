"""``biadapt check solvable``: geometric verdicts on real SAPIEN start states, and its output shapes."""

import json
import subprocess
import sys

import pytest

from biadapt.hand import FINGER_HALF, FINGER_STROKE, PALM_HALF
from biadapt.tasks import TASK_NAMES
from sim_harness.primitive import PrimitiveConfig
from sim_harness.solvable import REST_FRACTION, SWEEP_STEP, check_state, rest_motion, summarise


@pytest.fixture(scope="module")
def quiet_env():
    from sim_harness.env import BimanualEnv, EnvConfig

    environment = BimanualEnv(EnvConfig(render=False))
    yield environment
    environment.close()


def _reset_lid(env, fraction: float, instance: str = "box-0") -> None:
    """``instance`` for opening with its lid at ``fraction`` of the joint range."""
    env.reset(seed=1, options={"object": instance, "task": "opening"})
    joint = env.asset.joint
    env.reset(
        seed=1,
        options={
            "object": instance,
            "task": "opening",
            "joint_value": joint.lower + fraction * (joint.upper - joint.lower),
        },
    )


@pytest.mark.scene
def test_a_lid_across_the_base_hands_corridor_blocks_its_early_approach(quiet_env):
    """Lid 45% open: the base hand's top-down approach to the front rim runs into the lid; the
    primitive itself ends that trial as an early contact."""
    from sim_harness.oracle import oracle_actions

    _reset_lid(quiet_env, 0.45)
    verdict = check_state(quiet_env)
    assert not verdict["clear"]
    assert {(b["hand"], b["phase"], b["link"]) for b in verdict["blocked"]} == {("2", "approach-early", "lid")}
    _reset_lid(quiet_env, 0.45)
    info = quiet_env.step(oracle_actions(quiet_env))[4]
    assert info["invalid_reason"] == "early_contact"


@pytest.mark.scene
def test_a_lid_opened_out_of_the_way_leaves_both_corridors_clear(quiet_env):
    _reset_lid(quiet_env, 0.75)
    verdict = check_state(quiet_env)
    assert verdict["clear"] and verdict["blocked"] == []
    # Both hands close on their own parts: the fingers stop short of the middle.
    assert all(0.0 < opening < FINGER_STROKE for pair in verdict["finger_stops"].values() for opening in pair)


@pytest.mark.scene
def test_a_lid_left_part_open_creeps_shut_and_is_not_at_rest(quiet_env):
    """A damped hinge slows a lid's fall but does not hold it: laptop-7's lid at 30% of its range
    falls by more than a tenth of opening's required change within a trial's steps, with no hand
    near it; shut, it lies on its base and stays. The start state is restored after, so the
    measure repeats exactly."""
    from sim_harness.tasks import get_sim_task

    for fraction, at_rest in ((0.3, False), (0.0, True)):
        _reset_lid(quiet_env, fraction, "laptop-7")
        need = get_sim_task("opening").required_change(quiet_env.asset.joint)
        start = quiet_env.sim.joint_value()
        moved = rest_motion(quiet_env)
        assert quiet_env.sim.joint_value() == pytest.approx(start, abs=1e-6)
        assert moved["at_rest"] is at_rest
        assert (abs(moved["joint"]) > REST_FRACTION * need) is not at_rest
        assert rest_motion(quiet_env) == moved
        assert check_state(quiet_env)["at_rest"] is at_rest


@pytest.mark.scene
def test_a_closed_lid_puts_the_hands_into_each_other(quiet_env):
    """Lid shut: the lid hand and the base hand reach for the same front edge."""
    _reset_lid(quiet_env, 0.0)
    hands = [b for b in check_state(quiet_env)["blocked"] if b["hand"] == "1+2"]
    assert hands and all(b["link"].startswith("hand2 ") for b in hands)


def test_sampling_is_dense_enough_to_be_the_sweep_itself():
    """Approach steps are translations along x, shorter than every box's length along x; the
    close and pull sweeps move at most SWEEP_STEP, well under a finger's thickness."""
    config = PrimitiveConfig()
    step = (config.standoff + config.insertion) / config.approach_steps
    assert step < 2 * min(FINGER_HALF[0], PALM_HALF[0])
    assert SWEEP_STEP < 2 * FINGER_HALF[1] / 10
    assert 0 < config.early_contact_steps < config.approach_steps


def test_summary_counts_clear_states_and_their_causes():
    rows = [
        {"task": "opening", "split": "novel-seen", "clear": True, "blocked": [], "at_rest": False},
        {
            "task": "opening",
            "split": "novel-seen",
            "clear": False,
            "blocked": [{"hand": "2", "phase": "approach-early"}, {"hand": "2", "phase": "approach-early"}],
            "at_rest": True,
        },
        {"task": "closing", "split": "novel-seen", "clear": True, "blocked": [], "at_rest": False},
    ]
    report = summarise(rows, ["opening", "closing"], ["novel-seen"])
    assert report["tasks"]["opening"]["novel-seen"] == {
        "clear": 1,
        "episodes": 2,
        "at_rest": 1,
        "blocked_by": {"hand 2 approach-early": 1},
    }
    assert report["min_clear_fraction"] == 0.5
    assert report["min_rest_fraction"] == 0.0  # closing: its one state moves by itself


@pytest.mark.scene
@pytest.mark.subprocess
def test_cli_prints_the_specified_json_and_writes_per_episode_verdicts(tmp_path):
    from sim_harness.evaluate import plan_episodes

    out = tmp_path / "verdicts.jsonl"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "biadapt.cli",
            "check",
            "solvable",
            "--task",
            "uncapping",
            "--split",
            "train-test",
            "--episodes",
            "2",
            "--out",
            str(out),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    summary = json.loads(run.stdout.strip().splitlines()[-1])
    assert set(summary) == {"tasks", "min_clear_fraction", "min_rest_fraction"}
    assert set(summary["tasks"]) == {"uncapping"} and set(summary["tasks"]["uncapping"]) == {"train-test"}
    cell = summary["tasks"]["uncapping"]["train-test"]
    assert set(cell) == {"clear", "episodes", "at_rest"} and cell["episodes"] == 2
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    # The verdicts are eval's episodes: same index, seed and instance, so they join its records.
    assert [(r["index"], r["seed"], r["instance_id"]) for r in rows] == [
        (e.index, e.seed, e.instance_id) for e in plan_episodes("uncapping", "train-test", 2)
    ]
    assert cell["clear"] == sum(r["clear"] for r in rows) and summary["min_clear_fraction"] == cell["clear"] / 2
    assert all(r["clear"] == (r["blocked"] == []) for r in rows)
    assert cell["at_rest"] == sum(r["at_rest"] for r in rows) and summary["min_rest_fraction"] == cell["at_rest"] / 2
    assert all(set(r["moves_by_itself"]) == {"shift", "tilt_deg", "joint"} for r in rows)


@pytest.mark.scene
@pytest.mark.subprocess
def test_cli_refuses_an_unknown_task():
    run = subprocess.run(
        [sys.executable, "-m", "biadapt.cli", "check", "solvable", "--task", "juggling", "--split", "all"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 2 and "juggling" in run.stderr and "Traceback" not in run.stderr
    assert all(name in run.stderr for name in TASK_NAMES)
