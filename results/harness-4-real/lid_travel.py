"""A diagnostic, not part of the package: where a lid's turn comes from in the oracle's trials.
Per episode of a cell (seed 0): the change needed and made, the lid grip's radius r from the
hinge and atan(0.1 / r) (the most a 0.10 m straight pull turns the lid with the base held
still), how far the lid hand's fingertip centre travelled during the pull and settle, how far
it slipped in the lid's frame, and how far the base moved.

Usage: [BIADAPT_SPLITS=configs/splits-real.json] PYTHONPATH=. python results/harness-4-real/lid_travel.py opening train-test 4
"""

import argparse

import numpy as np

from sim_harness.assets.instances import load_instance
from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.evaluate import PolicySpec, build_policy, plan_episodes
from sim_harness.primitive import run_primitive
from sim_harness.tasks import get_sim_task

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("task", help="opening or closing")
parser.add_argument("split")
parser.add_argument("n", type=int)
parser.add_argument("--policy", default="oracle")
args = parser.parse_args()

env = BimanualEnv(EnvConfig(render=False, dual_check=False))
policy = build_policy(PolicySpec(args.policy))


def trace(episode) -> str:
    asset = load_instance(episode.instance_id)
    env.reset(seed=episode.seed, options={"object": asset, "task": args.task})
    sim = env.sim
    actions = policy.act(env, None, episode)
    sim.restore(env._start_state)
    q0 = sim.joint_value()
    lid = next(link for link in sim.loaded_object().get_links() if link.name == asset.moving_link)
    (joint,) = sim.loaded_object().get_active_joints()
    marks, steps = {}, {}

    def on_step(phase: str) -> None:
        steps[phase] = steps.get(phase, 0) + 1
        if (phase, steps[phase]) in (("pull", 1), ("settle", 30)):
            tcp = sim.hands[0].tcp_position()
            in_lid = np.linalg.inv(lid.entity_pose.to_transformation_matrix()) @ np.append(tcp, 1.0)
            marks[phase] = (in_lid[:3], tcp, np.asarray(sim.base_link.entity_pose.p).copy(), sim.joint_value())

    outcome = run_primitive(sim, args.task, list(actions), env._primitive, on_step=on_step)
    if "settle" not in marks:
        return f"{episode.instance_id} invalid: {outcome.invalid_reason}"
    (lid0, tcp0, base0, _), (lid1, tcp1, base1, q1) = marks["pull"], marks["settle"]
    frame = joint.get_global_pose().to_transformation_matrix()
    axis, origin = frame[:3, 0], frame[:3, 3]
    arm = tcp0 - origin
    r = float(np.linalg.norm(arm - (arm @ axis) * axis))
    need = get_sim_task(args.task).required_change(asset.joint)
    return (
        f"{episode.instance_id:24s} need {need:.3f} turned {q1 - q0:+.3f} r {r:.3f} atan(0.1/r) {np.arctan(0.1 / r):.3f} "
        f"travel {np.linalg.norm(tcp1 - tcp0):.3f} slip {np.linalg.norm(lid1 - lid0):.3f} "
        f"base moved {np.linalg.norm(base1 - base0):.3f}"
    )


for episode in plan_episodes(args.task, args.split, args.n, 0, None):
    print(trace(episode), flush=True)
