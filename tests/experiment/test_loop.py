"""The adaptation loop end to end against a live server: real checkpoint, real physics."""

import json

import pytest

from client import BiAdaptClient
from experiments.adaptation import AdaptConfig, category_episodes
from experiments.cli import run_adapt
from sim_harness.evaluate import PolicySpec, build_policy, run_episode, summarise

TASK, CATEGORY = "uncapping", "marker"


@pytest.fixture(scope="module")
def served(tmp_path_factory, tiny_server):
    with tiny_server(tmp_path_factory.mktemp("loop"), TASK) as running:
        yield running


@pytest.fixture(autouse=True)
def base_version_active_after(served):
    """Whatever a test activated (or failed while activating), the next starts on the base."""
    yield
    url, token = served
    with BiAdaptClient(url, token=token) as client:
        client.activate("local-0")


def test_loop_adapts_and_evaluates(served, env, tmp_path):
    url, token = served
    config = AdaptConfig(
        budget=3, temperature=0.5, top_k=8, k_candidates=2, perturbations=1, orientations=2, n_samples=4, steps=2
    )
    summary = run_adapt(url, token, TASK, CATEGORY, "mapped", config, tmp_path / "loop", episodes=2)

    rows = [json.loads(line) for line in (tmp_path / "loop" / "interactions.jsonl").read_text().splitlines()]
    assert [r["index"] for r in rows] == [0, 1, 2]
    assert all(
        r["instance_id"].startswith("marker-") and r["version"] == "local-0" and 0 <= r["rank"] < r["n_actions"]
        for r in rows
    )
    assert all(r["n_actions"] <= 8 and r["perturbation"] in (0, 1) and r["source_id"] for r in rows)
    written = json.loads((tmp_path / "loop" / "summary.json").read_text())
    assert (
        written == summary["exploration"]
        and written["n"] == 3
        and written["explored"] == sum(r["rank"] > 0 for r in rows)
        and written["top_ranked"] == sum(r["rank"] == 0 for r in rows)
    )
    assert len(list((tmp_path / "loop" / "points").glob("*.npz"))) == 3
    assert summary["base"] == "local-0" and summary["adapted"] == "mapped-uncapping-marker-b3"
    assert summary["active"] == summary["adapted"]  # the active version changed
    assert (tmp_path / "loop" / "bundles" / "mapped-uncapping-marker-b3.tar").stat().st_size > 10_000
    with BiAdaptClient(url, token=token) as client:
        meta = client.checkpoint(summary["adapted"]).checkpoint.meta
        # Each evaluation is its version's: the same episodes, rerun with that version, score the same.
        plan = category_episodes(TASK, "novel-unseen", CATEGORY, 2, config.seed)
        for key, version in (("base_eval", "local-0"), ("adapted_eval", summary["adapted"])):
            client.activate(version)
            episode_rows = [run_episode(env, build_policy(PolicySpec("ours", url)), e) for e in plan]
            assert summary[key] == summarise(episode_rows) and summary[key]["episodes"] == 2, key
    assert meta["adapted_on"] == CATEGORY and meta["n_interactions"] == 3 and meta["parent"] == "local-0"
    # contacts that adapt: each success's observed contacts, and only those, join the version's sources
    successes = sorted(r["index"] for r in rows if r["success"])
    assert sorted(int(p.stem) for p in (tmp_path / "loop" / "sources").glob("*.npz")) == successes
    assert meta["added_sources"] == len(successes) == summary["successes"]


def test_loop_resumes_without_repeating_interactions(served, tmp_path):
    url, token = served
    out = tmp_path / "loop"
    config = AdaptConfig(budget=2, top_k=2, k_candidates=2, n_samples=4, steps=1)
    first = run_adapt(url, token, TASK, CATEGORY, "affordance", config, out)
    before = (out / "interactions.jsonl").read_text()
    again = run_adapt(url, token, TASK, CATEGORY, "affordance", config, out)
    assert (out / "interactions.jsonl").read_text() == before
    assert again["adapted"] == first["adapted"] == "affordance-uncapping-marker-b2"


def test_a_feasible_only_loop_executes_pairs_the_check_passes_on_the_cloud_it_saw(served, tmp_path):
    import numpy as np

    from client.feasibility import FeasibilityCheck

    url, token = served
    out = tmp_path / "loop"
    config = AdaptConfig(budget=3, top_k=8, k_candidates=2, n_samples=4, steps=1, feasible_only=True)
    run_adapt(url, token, TASK, CATEGORY, "mapped", config, out)
    rows = [json.loads(line) for line in (out / "interactions.jsonl").read_text().splitlines()]
    assert all(0 <= r["n_feasible"] <= r["n_actions"] for r in rows)
    for r in rows:
        with np.load(out / "points" / f"{r['index']}.npz") as z:
            cloud = z["points"]
        hands = [(np.array(r["p1"]), np.array(r["R1"])), (np.array(r["p2"]), np.array(r["R2"]))]
        passes = FeasibilityCheck().verdict(hands, cloud, TASK) is None
        assert passes or r["n_feasible"] == 0, f"interaction {r['index']} executed a pair the check refuses"
