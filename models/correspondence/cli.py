"""Commands: `biadapt map`, `biadapt supporting-set build`, `biadapt eval-correspondence`,
`biadapt bench map`.  Weights for dinov2/dift come from BIADAPT_DINOV2_PATH/BIADAPT_DIFT_PATH."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer
from rich.console import Console
from rich.progress import track
from rich.table import Table

from models.correspondence.backbone import BACKBONE_NAMES, WeightsNotFoundError, get_backbone

console = Console(stderr=True)
DEFAULT_SPLITS = Path(__file__).resolve().parents[2] / "sim_harness" / "assets" / "splits.json"


def _uv(text: str) -> np.ndarray:
    try:
        u, v = (int(round(float(x))) for x in text.split(","))
    except ValueError:
        raise typer.BadParameter(f"expected a pixel as U,V, got {text!r}") from None
    return np.array([u, v])


def _available_backbones(names: list[str]) -> tuple[list, dict[str, str]]:
    """Backbones that load here, and why the others did not."""
    loaded, skipped = [], {}
    for name in names:
        try:
            loaded.append(get_backbone(name))
        except WeightsNotFoundError as err:
            skipped[name] = str(err)
            console.print(f"[yellow]skipping {name}[/]: {err}")
    return loaded, skipped


def map_command(
    target: Path = typer.Argument(..., exists=True, help="target observation .npz"),
    supporting_set: Path = typer.Option(None, "--set", help="supporting set folder"),
    source: Path = typer.Option(None, help="an explicit source observation .npz (instead of --set)"),
    uv1: str = typer.Option(None, help="source contact 1 as U,V (with --source)"),
    uv2: str = typer.Option(None, help="source contact 2 as U,V (with --source)"),
    task: str = typer.Option(None, help="task (checked against the set's)"),
    backbone: str = typer.Option("geometric", help=f"one of {', '.join(BACKBONE_NAMES)}"),
    k: int = typer.Option(8, min=1, help="distinct mapped pairs at most (one per source image)"),
    nms_radius: float = typer.Option(
        0.03, min=0.0, help="metres: a pair whose two contacts lie this near a kept pair's is dropped"
    ),
    perturbations: int = typer.Option(0, min=0, help="local variants added per mapped pair"),
    show: Path = typer.Option(None, help="write the correspondence figure (PNG) here"),
    as_json: bool = typer.Option(False, "--json"),
):
    """Map contact points from the supporting set (or one source) onto a target observation."""
    from biadapt.observation import Observation
    from models.correspondence.mapping import map_contacts, match_sources
    from models.correspondence.supporting_set import Source, SupportingSet

    if (supporting_set is None) == (source is None):
        raise typer.BadParameter("give exactly one of --set or --source (with --uv1 and --uv2)")
    tgt = Observation.load(target)
    if source is not None:
        if not (uv1 and uv2):
            raise typer.BadParameter("--source needs --uv1 and --uv2")
        sources = [Source.from_observation(Observation.load(source), _uv(uv1), _uv(uv2), source.stem)]
    else:
        sources = SupportingSet.load(supporting_set)
    bb = get_backbone(backbone)
    pairs = map_contacts(bb, tgt, sources, task=task, k=k, nms_radius=nms_radius, perturbations=perturbations)
    table = Table("source", "global", "uv1", "sim1", "uv2", "sim2", title=f"{len(pairs)} candidate pairs ({bb.label})")
    for p in pairs:
        table.add_row(
            p.source_id,
            f"{p.global_similarity:.3f}",
            str(p.uv1.tolist()),
            f"{p.similarity1:.3f}",
            str(p.uv2.tolist()),
            f"{p.similarity2:.3f}",
        )
    console.print(table)
    if show is not None:
        from models.correspondence.supporting_set import compute_source_features
        from models.correspondence.visualize import correspondence_figure

        src_list = sources.sources if isinstance(sources, SupportingSet) else sources
        best = next(s for s in src_list if s.source_id == pairs[0].source_id)
        m = match_sources(bb, tgt, compute_source_features(bb, [best]), k=1)[0]
        correspondence_figure(
            best.rgb,
            np.stack([best.uv1, best.uv2]),
            tgt.rgb,
            m.uv,
            m.full_maps(tgt.depth.shape),
            tgt.mask,
            show,
            title=f"{best.source_id} -> {target.stem} ({bb.label})",
        )
        console.print(f"figure written to {show}")
    if as_json:
        print(json.dumps({"backbone": bb.label, "pairs": [p.to_json() for p in pairs]}))


def build_set_command(
    data: list[Path] = typer.Option(..., "--data", exists=True, help="offline dataset folder(s)"),
    task: str = typer.Option(..., help="task"),
    out: Path = typer.Option(..., help="output folder"),
    max_sources: int = typer.Option(None, help="seeded subsample of at most this many sources"),
    seed: int = typer.Option(0),
    backbone: list[str] = typer.Option(["geometric"], help="backbones whose features to cache now"),
):
    """Build a supporting set from the successful interactions of TASK."""
    from models.correspondence.supporting_set import SupportingSet

    ss = SupportingSet.build(data, task, max_sources=max_sources, seed=seed)
    ss.save(out)
    for bb in _available_backbones(backbone)[0]:
        n_images = len({s.obs_key for s in ss.sources})
        with console.status(f"{bb.label}: features of {n_images} images"):
            ss.features(bb)
    console.print(f"{len(ss)} sources of {ss.task} ({len({s.category for s in ss.sources})} categories) -> {out}")


def eval_command(
    obs: list[Path] = typer.Option(
        None, "--obs", help="folders of observation .npz with keypoints (searched recursively)"
    ),
    splits: Path = typer.Option(
        DEFAULT_SPLITS, help="splits file: training/novel categories per task, instances per split"
    ),
    synthetic: bool = typer.Option(False, help="use synthetic scissors->pliers observations instead"),
    backbone: list[str] = typer.Option(
        list(BACKBONE_NAMES), help="backbones to try (those without weights are skipped)"
    ),
    targets: int = typer.Option(12, help="novel-category targets per task"),
    target_split: str = typer.Option(
        "novel-unseen", help="targets' split: novel-unseen (the test) or novel-seen (validation: tune here)"
    ),
    candidates: int = typer.Option(8, help="training-category sources offered to retrieval per target"),
    seed: int = typer.Option(0),
    as_json: bool = typer.Option(False, "--json"),
):
    """PCK@0.1 of keypoints mapped from training to novel categories, per family, side by side."""
    from models.correspondence.evaluation import EvalConfig, evaluate_pck, load_keypoint_observations, load_splits

    if synthetic:
        from models.correspondence.synthetic import synthetic_observation

        rng = np.random.default_rng(seed)
        by_cat = {
            c: [
                synthetic_observation(
                    c,
                    angle=rng.uniform(0, 2 * np.pi),
                    opening=rng.uniform(0.2, 0.8),
                    tilt=tuple(rng.uniform(-0.3, 0.3, 2)),
                    seed=i,
                )
                for i in range(6)
            ]
            for c in ("syn-scissors", "syn-pliers")
        }
        transfer, instances = {"unfolding": {"train": ["syn-scissors"], "novel": ["syn-pliers"]}}, None
    elif obs:
        by_cat = load_keypoint_observations(obs)
        if not splits.exists():
            raise typer.BadParameter(f"splits file {splits} not found: pass --splits")
        transfer, instances = load_splits(splits)
    else:
        raise typer.BadParameter("give --obs DIR... or --synthetic")
    if target_split not in ("novel-unseen", "novel-seen"):
        raise typer.BadParameter(
            f"expected novel-unseen or novel-seen, got {target_split!r}", param_hint="--target-split"
        )
    config = EvalConfig(
        transfer, instances, targets_per_task=targets, candidates=candidates, seed=seed, target_split=target_split
    )
    console.print("observations: " + ", ".join(f"{c} {len(v)}" for c, v in sorted(by_cat.items())))
    backbones, skipped = _available_backbones(backbone)
    with console.status(f"retrieving and matching for {targets} targets per task"):
        result = evaluate_pck(by_cat, backbones, config)
    result["skipped"] = skipped
    for fam, scores in result["families"].items():
        table = Table("method", "PCK@0.1", "keypoints", title=fam)
        for m, v in scores.items():
            table.add_row(m, "-" if v is None else f"{v:.3f}", str(result["n_keypoints"][m].get(fam, 0)))
        console.print(table)
    if as_json:
        print(json.dumps(result))


def bench_map_command(
    supporting_set: Path = typer.Option(None, "--set", help="supporting set folder (default: synthetic)"),
    target: Path = typer.Option(None, help="target observation .npz (with --set)"),
    backbone: list[str] = typer.Option(["geometric"], help="backbones to time"),
    n_sources: int = typer.Option(16),
    repeats: int = typer.Option(10),
    seed: int = typer.Option(0),
    as_json: bool = typer.Option(False, "--json"),
):
    """Time mapping one target with N cached sources (p50, peak RSS, PCK@0.1)."""
    import torch

    from biadapt.observation import Observation
    from models.correspondence.bench import SYNTHETIC_CONTACTS, BenchConfig, bench_map, synthetic_case
    from models.correspondence.supporting_set import SupportingSet

    torch.set_num_threads(1)
    config = BenchConfig(n_sources=n_sources, repeats=repeats, seed=seed)
    if supporting_set is not None:
        if target is None:
            raise typer.BadParameter("--set needs --target")
        ss, tgt, names = SupportingSet.load(supporting_set), Observation.load(target), None
        ss.sources = ss.sources[:n_sources]
    else:
        (tgt, ss), names = synthetic_case(config), SYNTHETIC_CONTACTS
    backbones, skipped = _available_backbones(backbone)
    results = []
    for bb in track(backbones, description="benchmarking", console=console):
        results.append(bench_map(bb, tgt, ss, config, names))
        console.print(results[-1])
    results += [{"backend": name, "skipped": why} for name, why in skipped.items()]
    if as_json:
        print(json.dumps(results[0] if len(results) == 1 else {"results": results}))


def register(app: typer.Typer, bench: typer.Typer) -> None:
    app.command("map")(map_command)
    sets = typer.Typer(help="Supporting sets of successful interactions.", no_args_is_help=True)
    sets.command("build")(build_set_command)
    app.add_typer(sets, name="supporting-set")
    app.command("eval-correspondence")(eval_command)
    bench.command("map")(bench_map_command)
