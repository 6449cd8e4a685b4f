"""Wall time of scripted episodes at several solver iteration counts, interleaved in one process.

Each episode is reset and run once per setting, one after the other, so a busy machine slows
every setting alike and the ratios between them hold; the outcomes are compared with the
first setting's.  Heuristic policy, no rendering; episodes from train-test and novel-seen.

    python results/performance/collection-physics/solver_cost.py --settings 100/20,50/10,25/5 --episodes 4
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--settings",
        default="100/20,50/10,25/5,25/1,12/2",
        help="position/velocity iterations, comma-separated; the first is the reference",
    )
    parser.add_argument("--episodes", type=int, default=4, help="episodes per task")
    parser.add_argument("--tasks", default="uncapping,opening", help="comma-separated tasks")
    parser.add_argument("--seed", type=int, default=1, help="seed of the episode lists")
    args = parser.parse_args()

    from sim_harness.env import BimanualEnv, EnvConfig
    from sim_harness.evaluate import PolicySpec, build_policy
    from sim_harness.physics_check import check_episodes
    from sim_harness.scene import PhysicsConfig

    settings = [tuple(int(k) for k in s.split("/")) for s in args.settings.split(",")]
    policy = build_policy(PolicySpec("heuristic"))
    envs = {
        s: BimanualEnv(
            EnvConfig(
                physics=PhysicsConfig(solver_position_iterations=s[0], solver_velocity_iterations=s[1]), render=False
            )
        )
        for s in settings
    }
    seconds: dict = {s: [] for s in settings}
    outcomes: dict = {s: [] for s in settings}
    for task in args.tasks.split(","):
        for episode in check_episodes(task, args.episodes, args.seed, ("train-test", "novel-seen")):
            for s in settings:
                env = envs[s]
                observation, _ = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": task})
                pair = policy.act(env, observation, episode)
                started = time.perf_counter()
                info = env.step(pair)[4]
                seconds[s].append(time.perf_counter() - started)
                outcomes[s].append((bool(info["success"]), bool(info["valid"])))
    reference = settings[0]
    for s in settings:
        agree = np.mean([a == b for a, b in zip(outcomes[s], outcomes[reference], strict=True)])
        ratio = sum(seconds[reference]) / sum(seconds[s])
        print(
            f"{s[0]}/{s[1]}: median trial {1000 * np.median(seconds[s]):.0f} ms, total {sum(seconds[s]):.1f} s"
            f" ({ratio:.2f}x the first's speed), successes {sum(o[0] for o in outcomes[s])}, same outcome as the first {agree:.2f}"
        )


if __name__ == "__main__":
    main()
