"""Trace one oracle episode on an imported object: every 20 steps the joint value, both
hands' fingertip centres and finger openings (m per finger; 0.04 is open, near 0 is closed
on nothing).  A diagnostic, not part of the package.

Usage: BIADAPT_CACHE=... PYTHONPATH=. python results/real_oracle/trace_episode.py partnet:Laptop/10101 [opening]"""

import argparse

import numpy as np

from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.evaluate import PolicySpec, build_policy, plan_episodes

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("instance", help="e.g. partnet:Laptop/10101 (imported) or laptop-0")
parser.add_argument("task", nargs="?", default="opening")
args = parser.parse_args()
inst, task = args.instance, args.task
env = BimanualEnv(EnvConfig(render=False, dual_check=False))
pol = build_policy(PolicySpec("oracle"))
e = plan_episodes(task, "x", 1, 0, [inst])[0]
env.reset(seed=e.seed, options={"object": inst, "task": task})
sim = env.sim
orig = sim.step
count = [0]


def step(n=1):
    orig(n)
    count[0] += 1
    i = count[0]
    if i % 20 == 0:
        tcps = [np.round(h.tcp_position(), 3) for h in sim.hands]
        print(
            i,
            "q",
            round(sim.joint_value(), 3),
            "tcp",
            tcps,
            "fingers",
            [round(h.finger_opening(), 4) for h in sim.hands],
        )


sim.step = step
a = pol.act(env, None, e)
print("actions", [np.round(x.point, 3) for x in a])
_, _, _, _, info = env.step(a)
print({k: info[k] for k in ("success", "valid", "invalid_reason", "joint_delta", "object_shift", "tilt_deg")})
