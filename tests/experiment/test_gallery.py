"""The experiment films its evaluation when asked, and its report shows a gallery: Ours' best and
worst objects at grasp time, and links to the recorded episodes."""

import re

import numpy as np
import pytest
from PIL import Image

from experiments.cells import PAPER_METHOD, table1_cell
from experiments.config import EvalSettings, ExperimentConfig
from experiments.gallery import gallery_markdown
from experiments.pipeline import EpisodeLog, Experiment
from experiments.report import per_instance

pytestmark = [pytest.mark.scene, pytest.mark.subprocess]

pytest.importorskip("imageio")


def test_the_evaluation_stage_records_every_kth_episode_and_the_report_links_them(tmp_path):
    config = ExperimentConfig(
        name="filmed",
        tasks=("uncapping",),
        table1=("heuristic",),
        table2=(),
        budgets=(),
        eval=EvalSettings(episodes=2, efficiency_episodes=1, record_every=2),
    )
    exp = Experiment(config, tmp_path / "run")
    exp.run()
    cell = table1_cell("heuristic", "uncapping", config.adapt.budget)
    first = exp.cell_results(cell, 2)[0]
    (video,) = (exp.dir / "videos" / cell.key).glob("*.mp4")  # episode 0 only
    assert video.name == f"uncapping_{first['instance_id']}_s{first['seed']}_heuristic.mp4"
    report = (exp.results_dir / "tables.md").read_text()
    assert "## Gallery" in report
    (link,) = re.findall(r"\]\(([^)]+\.mp4)\)", report)
    assert (exp.results_dir / link).resolve() == video.resolve()


@pytest.fixture()
def ours_run(tmp_path):
    """A run whose Ours Table I cells (the paper's and ours + added sources) hold real episodes
    (the heuristic's actions, logged as theirs)."""
    from sim_harness.env import BimanualEnv, EnvConfig
    from sim_harness.evaluate import PolicySpec, build_policy, plan_episodes, run_episode

    config = ExperimentConfig(
        name="gallery", tasks=("uncapping",), table1=("ours",), table2=(), budgets=(), eval=EvalSettings(episodes=4)
    )
    exp = Experiment(config, tmp_path / "run")
    cell = table1_cell("ours", "uncapping", config.adapt.budget)
    env, policy = BimanualEnv(EnvConfig(render=False)), build_policy(PolicySpec("heuristic"))
    rows = [run_episode(env, policy, episode) for episode in plan_episodes("uncapping", cell.split, 4, config.seed)]
    for logged in (cell, table1_cell(PAPER_METHOD, "uncapping", config.adapt.budget)):
        log = EpisodeLog(exp.episode_path(logged))
        for row in rows:
            log.append(row)
    return exp, cell


def test_the_gallery_shows_ours_best_and_worst_objects_at_grasp_time(ours_run):
    exp, cell = ours_run
    instances = per_instance(exp)
    counts = instances["uncapping"]["ours"]
    if len({s / n for s, n in counts.values()}) < 2:  # make the objects differ: the first one never succeeds
        rows = exp.cell_results(cell, 4)
        worst = rows[0]["instance_id"]
        log = EpisodeLog(exp.episode_path(cell))
        for row in rows:
            if row["instance_id"] == worst:
                log.append(row | {"success": False})
        instances = per_instance(exp)
        counts = instances["uncapping"]["ours"]
    rate = {i: s / n for i, (s, n) in counts.items()}
    best, worst = max(rate, key=rate.get), min(rate, key=rate.get)

    text = gallery_markdown(exp, exp.results_dir, instances)
    strip = exp.results_dir / "gallery" / "uncapping.png"
    assert f"![uncapping: best {best} ({counts[best][0]}/{counts[best][1]} successes), worst {worst}" in text
    assert "(gallery/uncapping.png)" in text
    image = np.asarray(Image.open(strip))
    assert image.shape[1] == 2 * image.shape[0] * 512 // 288  # two stills of two views each, side by side
    assert image.std() > 10  # a picture, not a blank
    stills = sorted((exp.results_dir / "gallery").glob("uncapping-*.png"))
    assert len(stills) == 2
    kept = [p.stat().st_mtime_ns for p in stills]
    gallery_markdown(exp, exp.results_dir, instances)
    assert [p.stat().st_mtime_ns for p in stills] == kept  # rendered once


def test_the_gallery_says_why_it_has_no_stills_for_rows_without_actions(ours_run):
    exp, cell = ours_run
    log = EpisodeLog(exp.episode_path(cell))
    for row in exp.cell_results(cell, 4):
        log.append({k: v for k, v in row.items() if k not in ("p1", "R1", "p2", "R2")})
    text = gallery_markdown(exp, exp.results_dir, per_instance(exp))
    assert "No stills: Ours' uncapping episodes were logged without their actions" in text
    assert not (exp.results_dir / "gallery").exists()
