"""One scripted episode's trials, both hands and each hand alone, on whichever harness is on
PYTHONPATH: the outcome of each, and how far each hand's fingertip centre lags its commanded
path, and how far its fingers are open (40 mm: open; near 0: closed on nothing), at the end of
the approach (step 80) and of the pull (step 240).  A diagnostic, not
part of the package; it explains the cells that moved between harness 1 and 2 (README here).

Usage: PYTHONPATH=<checkout> python trace_trial.py oracle capping marker-0 10000019"""

import argparse

import numpy as np

from biadapt.tasks import get_task, pull_direction_world
from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.evaluate import Episode, PolicySpec, build_policy
from sim_harness.primitive import PrimitiveConfig, run_primitive
from sim_harness.tasks import get_sim_task

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("policy", help="a scripted policy: oracle | heuristic")
parser.add_argument("task")
parser.add_argument("instance", help="e.g. marker-0")
parser.add_argument("seed", type=int, help="the episode seed")
args = parser.parse_args()
policy_name, task, instance, seed = args.policy, args.task, args.instance, args.seed
env = BimanualEnv(EnvConfig(render=False, dual_check=False))
env.reset(seed=seed, options={"object": instance, "task": task})
actions = build_policy(PolicySpec(policy_name)).act(env, None, Episode(0, instance, task, seed))
cfg = PrimitiveConfig()
pull = get_task(task).pull_distance


def commanded(action, step):
    """Where the fingertip centre is commanded to be after ``step`` steps (straight lines)."""
    forward = action.rotation[:, 0]
    start, grasp = action.point - forward * cfg.standoff, action.point + forward * cfg.insertion
    if step <= cfg.approach_steps:
        return start + (grasp - start) * step / cfg.approach_steps
    k = min(max(step - cfg.approach_steps - cfg.close_steps, 0), cfg.pull_steps) / cfg.pull_steps
    return grasp + pull_direction_world(task, action.rotation) * pull * k


for label, pair in (("both", list(actions)), ("hand 1", [actions[0], None]), ("hand 2", [None, actions[1]])):
    env.sim.restore(env._start_state)
    sim, original, count, lags = env.sim, env.sim.step, [0], {}

    def step(n=1, original=original, count=count, lags=lags, sim=sim, pair=pair):  # this iteration's, bound now
        original(n)
        count[0] += 1
        if count[0] in (cfg.approach_steps, cfg.approach_steps + cfg.close_steps + cfg.pull_steps):
            lags[count[0]] = [
                (
                    round(float(np.linalg.norm(h.tcp_position() - commanded(a, count[0]))) * 1000, 1),
                    round(h.finger_opening() * 1000, 1),
                )
                for h, a in zip(sim.hands, pair, strict=True)
                if a is not None
            ]

    sim.step = step
    outcome = run_primitive(sim, task, pair, env._primitive)
    sim.step = original
    ok = get_sim_task(task).is_success(outcome, env.asset.joint)
    print(
        f"{label:6s} success={ok} valid={outcome.valid} reason={outcome.invalid_reason} joint_delta={outcome.joint_delta:+.3f} "
        f"shift={outcome.object_shift * 100:.1f} cm tilt={outcome.tilt_deg:.1f} deg (lag mm, finger opening mm) per hand at steps {lags}"
    )
