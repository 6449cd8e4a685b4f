"""The harness reaches learned models only over HTTP: a real server, real checkpoints."""

import pytest

from client import BiAdaptClient
from sim_harness.evaluate import PolicySpec, evaluate, plan_episodes
from sim_harness.primitive import GripperAction, action_fields
from sim_harness.remote_policy import RemotePolicy

TASK, SPLIT = "uncapping", "novel-unseen"


@pytest.fixture(scope="module")
def served(tmp_path_factory, tiny_server):
    with tiny_server(tmp_path_factory.mktemp("remote"), TASK) as (url, _):
        yield url


@pytest.mark.parametrize("policy", ["ours", "dualafford"])
def test_eval_runs_the_servers_best_action(served, env, policy):
    """Each episode's row is what the served model's top-ranked pair does on that reset."""
    result = evaluate(PolicySpec(policy, served), TASK, SPLIT, 2)
    episodes = plan_episodes(TASK, SPLIT, 2)
    settings = RemotePolicy(PolicySpec(policy, served))  # its k and n_samples
    settings.client.close()
    assert [(r["instance_id"], r["seed"]) for r in result["results"]] == [(e.instance_id, e.seed) for e in episodes]
    with BiAdaptClient(served) as client:
        assert client.checkpoints().active == {TASK: "local-0"}
        for episode, row in zip(episodes, result["results"], strict=True):
            observation = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": TASK})[
                0
            ].robot_view()
            candidates = (
                client.map_observation(observation, TASK, k=settings.k_candidates, seed=episode.seed).candidates()
                if policy == "ours"
                else None
            )
            best = client.propose(
                observation.points, TASK, candidates, n_samples=settings.n_samples, top_k=1, seed=episode.seed
            ).actions[0]
            pair = (GripperAction(best.p1, best.R1), GripperAction(best.p2, best.R2))
            info = env.step(pair)[4]
            assert row == {
                "index": episode.index,
                "instance_id": episode.instance_id,
                "task": TASK,
                "seed": episode.seed,
                **info,
                **action_fields(pair),
            }
    assert (result["successes"], result["valid"]) == (
        sum(r["success"] for r in result["results"]),
        sum(r["valid"] for r in result["results"]),
    )


def test_a_feasible_only_policy_executes_the_best_ranked_pair_the_check_passes(served, env):
    """It asks for the top FEASIBLE_CANDIDATES and executes the first that
    ``client.feasibility`` passes on the episode's observed cloud (the best when none does),
    and the row says which rank it executed and whether any passed."""
    from client.feasibility import first_feasible
    from sim_harness.methods import FEASIBLE_CANDIDATES

    result = evaluate(PolicySpec("dualafford", served, feasible_only=True), TASK, SPLIT, 2)
    settings = RemotePolicy(PolicySpec("dualafford", served))
    settings.client.close()
    picked = []
    with BiAdaptClient(served) as client:
        for episode, row in zip(plan_episodes(TASK, SPLIT, 2), result["results"], strict=True):
            observation = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": TASK})[
                0
            ].robot_view()
            ranked = client.propose(
                observation.points,
                TASK,
                None,
                n_samples=settings.n_samples,
                top_k=FEASIBLE_CANDIDATES,
                seed=episode.seed,
            ).actions
            feasible = first_feasible(ranked, observation.points, TASK)
            picked.append(feasible or 0)
            chosen = ranked[picked[-1]]
            assert (row["p1"], row["p2"]) == (chosen.p1.tolist(), chosen.p2.tolist())
            assert (row["executed_rank"], row["feasible"]) == (picked[-1], feasible is not None)
    assert max(picked) > 0, "no episode passed over its best-ranked pair: the test would not tell"
