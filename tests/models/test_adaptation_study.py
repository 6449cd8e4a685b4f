"""The offline recipe study (``biadapt adaptation-study``) on a tiny seed folder of real files:
a saved checkpoint, the synthetic offline dataset as the task's training data, and a loop log
written by the loop's own ``InteractionLog`` on novel-seen instance ids."""

import json
import shutil

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from biadapt.cli import build_app
from experiments.adaptation import InteractionLog, exploration_summary
from experiments.adaptation_study import Recipe, StudyConfig, _fit, _scores, find_loops
from models import load_checkpoint, save_checkpoint
from models.networks import PerceptionModel
from models.ranking import critic_metrics

from models_synthetic import small_config

SEEN = ["box-4", "box-5", "box-10"]  # opening's novel-seen instances (splits.json)


def write_seed_folder(root, synthetic_dir, instances=SEEN):
    """models/base-opening, data/opening and adapt/mapped/opening (12 interactions, one
    invalid); adapt/affordance/opening is an unfinished loop (no summary.json)."""
    shutil.copytree(synthetic_dir, root / "data" / "opening")
    torch.manual_seed(0)
    save_checkpoint(PerceptionModel(small_config()).eval(), root / "models" / "base-opening", {})
    trials = [json.loads(line) for line in (synthetic_dir / "interactions.jsonl").read_text().splitlines()]
    log, rows = InteractionLog(root / "adapt" / "mapped" / "opening"), []
    for i in range(12):
        t = trials[(i * 5) % len(trials)]  # both outcomes, several observations
        with np.load(synthetic_dir / "observations" / f"{t['obs_id']}.npz") as z:
            points = z["points"]
        row = {
            "index": i,
            "instance_id": instances[i % len(instances)],
            "rank": i % 4,
            **{k: t[k] for k in ("p1", "R1", "p2", "R2")},
            "success": bool(t["success"]) and i != 5,
            "valid": i != 5,
        }
        log.append(row, points)
        rows.append(row)
    (log.dir / "summary.json").write_text(json.dumps(exploration_summary(rows)))
    InteractionLog(root / "adapt" / "affordance" / "opening")
    return rows


def test_study_reports_in_sample_and_leave_one_instance_out(synthetic_dir, tmp_path):
    torch.set_num_threads(1)
    rows = write_seed_folder(tmp_path / "seed-0", synthetic_dir)
    out = tmp_path / "study"
    args = ["adaptation-study", "--run", str(tmp_path / "seed-0"), "--out", str(out), "--steps", "3", "--lr", "1e-3"]
    result = CliRunner().invoke(
        build_app(), [*args, "--regularisers", "anchor,rehearsal", "--bootstrap", "100", "--json"]
    )
    assert result.exit_code == 0, result.output
    assert {p.name for p in out.iterdir()} == {"config.json", "results.json", "table.md"}
    summary = json.loads((out / "results.json").read_text())
    (loop,) = summary["loops"]
    assert loop["counts"] == {
        "n": 12,
        "successes": sum(r["success"] for r in rows),
        "invalid": 1,
        "top_ranked": 3,
        "instances": 3,
    }
    assert summary["skipped"] == ["affordance/opening: no summary.json (loop unfinished)"]
    assert set(loop["recipes"]) == {"anchor-w1-s3-lr0.001", "rehearsal-w1-s3-lr0.001"}
    assert "mapped / opening: n=12" in (out / "table.md").read_text()

    # The base's AUC is the one /adapt records; a held-out fold is the fit without its instance.
    config = StudyConfig(steps=(3,), lrs=(1e-3,), regularisers=("anchor",))
    (found,), _ = find_loops(tmp_path / "seed-0", config)
    base = load_checkpoint(tmp_path / "seed-0" / "models" / "base-opening")
    assert loop["base"]["score"]["auc"] == pytest.approx(critic_metrics(base, found.interactions)["score_auc"])
    fold = [i for i, r in enumerate(rows) if r["instance_id"] == "box-5"]
    train = [it for i, it in enumerate(found.interactions) if i not in fold]
    fitted = _fit(base, train, Recipe(3, 1e-3, "anchor", 1.0), config, None)
    expected = _scores(fitted, [found.interactions[i] for i in fold], config.seed)["score"]
    held = np.array(loop["recipes"]["anchor-w1-s3-lr0.001"]["held_out_scores"]["score"])
    np.testing.assert_allclose(held[fold], expected, rtol=1e-5)
    assert not np.allclose(held, loop["base_scores"]["score"])  # the fits moved the scores
    pairs = sum((r["success"] and not q["success"]) for r in rows for q in rows if r["instance_id"] == q["instance_id"])
    same = loop["recipes"]["anchor-w1-s3-lr0.001"]["same_instance"]
    assert same["pairs"] == pairs > 0 and 0 <= same["auc"] <= 1


def test_study_refuses_loops_off_the_seen_instances_and_bad_grids(synthetic_dir, tmp_path):
    write_seed_folder(tmp_path, synthetic_dir, instances=["box-4", "box-0"])  # box-0 is novel-unseen
    with pytest.raises(ValueError, match="not novel-seen"):
        find_loops(tmp_path, StudyConfig())
    with pytest.raises(ValueError, match="regularisers"):
        StudyConfig(regularisers=("dropout",))
    result = CliRunner().invoke(build_app(), ["adaptation-study", "--run", str(tmp_path), "--out", "x", "--lr", "fast"])
    assert result.exit_code != 0 and "comma-separated float" in result.output
