"""Wall time of scripted trials under solver settings or PhysX options, interleaved in one process.

Each episode is reset and run once per setting, one after the other, so a busy machine slows
every setting alike and the ratios between them hold; outcomes are compared with the first
setting's.  Heuristic policy, no rendering, episodes from train-test and novel-seen.

    python results/performance/collection-physics/trial_cost.py iterations --settings 100/20,50/10,25/5,25/1 --episodes 6 --tasks uncapping,opening,closing
    python results/performance/collection-physics/trial_cost.py physx --episodes 3

``physx`` variants: SAPIEN 3's defaults (TGS on, 10 mm contact offset, friction every
iteration, PCM), a 2 or 4 mm contact offset, friction in the last iterations only, no PCM,
each set globally before its environment is built (the loaded shapes carry it).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

PHYSX_VARIANTS = {
    "default": {},
    "offset-2mm": {"contact_offset": 0.002},
    "offset-4mm": {"contact_offset": 0.004},
    "friction-last-iterations": {"friction_every_iteration": False},
    "no-pcm": {"pcm": False},
}


def solver_envs(settings: str) -> dict:
    from sim_harness.env import BimanualEnv, EnvConfig
    from sim_harness.scene import PhysicsConfig

    envs = {}
    for setting in settings.split(","):
        position, velocity = (int(k) for k in setting.split("/"))
        physics = PhysicsConfig(solver_position_iterations=position, solver_velocity_iterations=velocity)
        envs[setting] = BimanualEnv(EnvConfig(physics=physics, render=False))
    return envs


def physx_envs(variants: str) -> dict:
    import sapien

    from sim_harness.env import BimanualEnv, EnvConfig

    envs = {}
    for name in variants.split(","):
        variant = PHYSX_VARIANTS[name]
        shape = sapien.physx.PhysxShapeConfig()
        shape.contact_offset, shape.rest_offset = variant.get("contact_offset", 0.01), 0.0
        sapien.physx.set_shape_config(shape)
        scene = sapien.physx.get_scene_config()
        scene.enable_friction_every_iteration = variant.get("friction_every_iteration", True)
        scene.enable_pcm = variant.get("pcm", True)
        sapien.physx.set_scene_config(scene)
        envs[name] = BimanualEnv(EnvConfig(render=False))
    return envs


def time_trials(envs: dict, tasks: list[str], episodes: int, seed: int) -> None:
    from sim_harness.evaluate import PolicySpec, build_policy
    from sim_harness.physics_check import check_episodes

    policy = build_policy(PolicySpec("heuristic"))
    seconds: dict = {name: [] for name in envs}
    outcomes: dict = {name: [] for name in envs}
    for task in tasks:
        for episode in check_episodes(task, episodes, seed, ("train-test", "novel-seen")):
            for name, env in envs.items():
                observation, _ = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": task})
                pair = policy.act(env, observation, episode)
                started = time.perf_counter()
                info = env.step(pair)[4]
                seconds[name].append(time.perf_counter() - started)
                outcomes[name].append((bool(info["success"]), bool(info["valid"])))
    first = next(iter(envs))
    for name in envs:
        agree = np.mean([a == b for a, b in zip(outcomes[name], outcomes[first], strict=True)])
        print(
            f"{name}: median trial {1000 * np.median(seconds[name]):.0f} ms, total {sum(seconds[name]):.1f} s"
            f" ({sum(seconds[first]) / sum(seconds[name]):.2f}x the first's speed),"
            f" successes {sum(o[0] for o in outcomes[name])}, same outcome as the first {agree:.2f}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    modes = parser.add_subparsers(dest="mode", required=True)
    iterations = modes.add_parser("iterations", help="solver iteration counts")
    iterations.add_argument("--settings", default="100/20,50/10,25/5,25/1", help="position/velocity, comma-separated")
    physx = modes.add_parser("physx", help="PhysX's global options")
    physx.add_argument("--variants", default=",".join(PHYSX_VARIANTS), help=f"of {', '.join(PHYSX_VARIANTS)}")
    for mode, tasks, episodes in (
        (iterations, "uncapping,opening,closing", 6),
        (physx, "uncapping,opening,closing", 3),
    ):
        mode.add_argument("--episodes", type=int, default=episodes, help="episodes per task")
        mode.add_argument("--tasks", default=tasks, help="comma-separated tasks")
        mode.add_argument("--seed", type=int, default=1, help="seed of the episode lists")
    args = parser.parse_args()
    envs = solver_envs(args.settings) if args.mode == "iterations" else physx_envs(args.variants)
    time_trials(envs, args.tasks.split(","), args.episodes, args.seed)


if __name__ == "__main__":
    main()
