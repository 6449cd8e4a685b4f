"""Wall time of scripted episodes under PhysX's global options, interleaved in one process.

Variants: SAPIEN 3's defaults (TGS on, 10 mm contact offset, friction every iteration,
PCM), a 2 mm or 4 mm contact offset, friction in the last iterations only, no PCM.  Each
is set globally before its environment is built (the loaded shapes carry it: checked on
a pen's links and the palm).  Heuristic policy, no rendering, the harness's iterations.

    python results/performance/collection-physics/physx_options.py --episodes 3
"""

from __future__ import annotations

import argparse
import time

import numpy as np

VARIANTS = {
    "default": {},
    "offset-2mm": {"contact_offset": 0.002},
    "offset-4mm": {"contact_offset": 0.004},
    "friction-last-iterations": {"friction_every_iteration": False},
    "no-pcm": {"pcm": False},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--variants",
        default=",".join(VARIANTS),
        help=f"comma-separated, of {', '.join(VARIANTS)}; the first is the reference",
    )
    parser.add_argument("--episodes", type=int, default=3, help="episodes per task")
    parser.add_argument("--tasks", default="uncapping,opening,closing", help="comma-separated tasks")
    args = parser.parse_args()

    import sapien

    from sim_harness.env import BimanualEnv, EnvConfig
    from sim_harness.evaluate import PolicySpec, build_policy
    from sim_harness.physics_check import check_episodes

    names = args.variants.split(",")
    envs = {}
    for name in names:
        variant = VARIANTS[name]
        shape = sapien.physx.PhysxShapeConfig()
        shape.contact_offset, shape.rest_offset = variant.get("contact_offset", 0.01), 0.0
        sapien.physx.set_shape_config(shape)
        scene = sapien.physx.get_scene_config()
        scene.enable_friction_every_iteration = variant.get("friction_every_iteration", True)
        scene.enable_pcm = variant.get("pcm", True)
        sapien.physx.set_scene_config(scene)
        envs[name] = BimanualEnv(EnvConfig(render=False))
    policy = build_policy(PolicySpec("heuristic"))
    seconds: dict = {k: [] for k in names}
    outcomes: dict = {k: [] for k in names}
    for task in args.tasks.split(","):
        for episode in check_episodes(task, args.episodes, 1, ("train-test", "novel-seen")):
            for name in names:
                env = envs[name]
                observation, _ = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": task})
                pair = policy.act(env, observation, episode)
                started = time.perf_counter()
                info = env.step(pair)[4]
                seconds[name].append(time.perf_counter() - started)
                outcomes[name].append((bool(info["success"]), bool(info["valid"])))
    for name in names:
        agree = np.mean([a == b for a, b in zip(outcomes[name], outcomes[names[0]], strict=True)])
        print(
            f"{name}: total {sum(seconds[name]):.1f} s, median {1000 * np.median(seconds[name]):.0f} ms, successes {sum(o[0] for o in outcomes[name])}, same outcome {agree:.2f}"
        )


if __name__ == "__main__":
    main()
