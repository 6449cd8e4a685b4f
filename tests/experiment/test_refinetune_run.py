"""scripts/refinetune_run.py: a recipe variant of a finished seed reuses exactly the cells no
fine-tuned version answers, the recorded loops without their bundles, and the stages before
adaptation; an exploration variant runs its loops again, so it reuses no adapted cell; a
variant that changes more than the recipe, exploration and cells is refused."""

import dataclasses
import importlib.util
import json
from pathlib import Path

import pytest
import typer

from experiments.cells import adapted_model, planned_cells
from experiments.config import ExperimentConfig, load_config
from experiments.replicates import seed_config

REPO = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location("refinetune_run", REPO / "scripts" / "refinetune_run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_rehearsal_variant_differs_from_paper_cpu_only_in_the_recipe_and_budgets():
    script = _script()
    variant, paper = (
        load_config(REPO / "configs/paper-cpu-rehearsal.json"),
        load_config(REPO / "configs/paper-cpu.json"),
    )
    assert variant.seeds == paper.seeds
    for seed in paper.seeds:
        assert script.comparable(seed_config(variant, seed)) == script.comparable(seed_config(paper, seed))
    assert variant.adapt.rehearsal_weight > 0 and variant.budgets == (0, variant.adapt.budget)


@pytest.mark.parametrize("name", ["epsilon", "greedy-late", "feasible"])
def test_the_exploration_variants_differ_from_paper_cpu_only_in_exploration_and_cells(name):
    script = _script()
    variant = load_config(REPO / f"configs/paper-cpu-explore-{name}.json")
    paper = load_config(REPO / "configs/paper-cpu.json")
    assert script.comparable(variant) == script.comparable(paper)
    assert script.exploration(variant) != script.exploration(paper)
    assert {k: getattr(variant.adapt, k) for k in script.RECIPE_KEYS} == {
        k: getattr(paper.adapt, k) for k in script.RECIPE_KEYS
    }
    assert set(planned_cells(variant)) < set(planned_cells(paper))


def _finished_seed(root: Path, config: ExperimentConfig) -> Path:
    """A seed folder as a finished run leaves it (placeholder weights: the script only copies them)."""
    root.mkdir(parents=True)
    (root / "config.json").write_text(json.dumps(config.to_json()))
    (root / "harness.json").write_text(json.dumps({"version": 4}))
    (root / "stages").mkdir()
    for stage in ("assets", "collect", "train", "supporting-set", "adapt", "evaluate"):
        (root / "stages" / f"{stage}.done").write_text(json.dumps({"stage": stage}))
    for folder in ("models/base-opening", "support/opening"):
        (root / folder).mkdir(parents=True)
        (root / folder / "file.bin").write_bytes(folder.encode())
    for contacts in ("mapped", "affordance"):
        loop = root / "adapt" / contacts / "opening"
        for part in ("points", "bundles"):
            (loop / part).mkdir(parents=True)
        (loop / "interactions.jsonl").write_text('{"index": 0}\n')
        (loop / "points" / "0.npz").write_bytes(b"points")
        (loop / "bundles" / f"{contacts}-opening-b50.tar").write_bytes(b"old recipe")
    (root / "episodes").mkdir()
    for cell in planned_cells(config):
        (root / "episodes" / f"{cell.key}.jsonl").write_text(json.dumps({"index": 0, "cell": cell.key}) + "\n")
    return root


def test_a_prepared_variant_reuses_what_the_recipe_cannot_change(tmp_path):
    script = _script()
    config = seed_config(ExperimentConfig("x", tasks=("opening",), budgets=(0, 5, 50)), 3)  # as a replicate stores it
    source = _finished_seed(tmp_path / "source", config)
    variant = dataclasses.replace(config, name="y", adapt=dataclasses.replace(config.adapt, lr=1e-3, seed=0))
    (tmp_path / "variant.json").write_text(json.dumps({**variant.to_json(), "seed": 0}))
    out = tmp_path / "out"
    script.main(tmp_path / "variant.json", source, out)

    written = load_config(out / "config.json")
    assert written.seed == 3 and written.adapt.seed == 3 and written.adapt.lr == 1e-3  # the source's seed
    copied = {p.name for p in (out / "episodes").iterdir()}
    free = {f"{c.key}.jsonl" for c in planned_cells(written) if adapted_model(c.model) in (None, ("mapped", "sources"))}
    assert copied == free and len(free) < len(planned_cells(written))
    assert "ours.mapped-sources-b50.opening.novel-unseen.jsonl" in copied
    assert "ours.mapped-b50.opening.novel-unseen.jsonl" not in copied
    for name in copied:
        assert (out / "episodes" / name).read_bytes() == (source / "episodes" / name).read_bytes()
    assert sorted(p.name for p in (out / "stages").iterdir()) == sorted(f"{s}.done" for s in script.REUSED_STAGES)
    for contacts in ("mapped", "affordance"):
        loop = out / "adapt" / contacts / "opening"
        assert (loop / "points" / "0.npz").read_bytes() == b"points" and not (loop / "bundles").exists()
    assert (out / "models/base-opening/file.bin").read_bytes() == b"models/base-opening"

    with pytest.raises(typer.BadParameter, match="exists"):
        script.main(tmp_path / "variant.json", source, out)
    other = dataclasses.replace(variant, collect=dataclasses.replace(variant.collect, n_interactions=10))
    (tmp_path / "other.json").write_text(json.dumps(other.to_json()))
    with pytest.raises(typer.BadParameter, match="more than the recipe, exploration and cells: \\['collect'\\]"):
        script.main(tmp_path / "other.json", source, tmp_path / "out2")
    (source / "stages" / "adapt.done").unlink()
    with pytest.raises(typer.BadParameter, match="have not finished"):
        script.main(tmp_path / "variant.json", source, tmp_path / "out3")


def test_an_exploration_variant_runs_its_loops_again_and_reuses_only_unadapted_cells(tmp_path):
    script = _script()
    config = seed_config(ExperimentConfig("x", tasks=("opening",), budgets=(0, 5, 50)), 3)
    source = _finished_seed(tmp_path / "source", config)
    variant = dataclasses.replace(
        config,
        name="greedy",
        table1=(),
        table2=("ours-wo-fa", "ours-wo-ft", "ours-wo-as"),
        budgets=(),
        adapt=dataclasses.replace(config.adapt, greedy_after=10),
    )
    (tmp_path / "variant.json").write_text(json.dumps(variant.to_json()))
    out = tmp_path / "out"
    script.main(tmp_path / "variant.json", source, out)

    assert not (out / "adapt").exists()  # no loop copied: the variant's rule executes other actions
    written = load_config(out / "config.json")
    copied = {p.name for p in (out / "episodes").iterdir()}
    assert copied == {f"{c.key}.jsonl" for c in planned_cells(written) if adapted_model(c.model) is None}
    assert "ours.mapped-sources-b50.opening.novel-unseen.jsonl" not in copied  # its sources come from the loop
    assert "ours.base-b0.opening.novel-seen.jsonl" in copied
