"""Choose the geometric backbone's defaults on validation data, then report them on the test.

Each named variant is a backbone name plus config overrides; every variant runs the PCK
evaluation of `biadapt eval-correspondence` on the same targets.  Run it on the validation
split (`--target-split novel-seen`: novel-category instances that only adaptation sees,
rendered from other seeds than the test views) to choose; run the chosen rows on the test
(`novel-unseen`) once, to report.

    python scripts/correspondence_sweep.py --obs cache/corr_test --obs cache/corr_val --target-split novel-seen \\
        --out results/correspondence/validation_sweep.json
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

from models.correspondence.cli import DEFAULT_SPLITS

# name -> (backbone, config overrides), each spelled out in full so that changing a default
# does not change a row; "as committed" = the old default, which read ground-truth parts.
AS_COMMITTED = {"part_scale": 0.3, "boundary_scale": 0.5, "pose_weight": 1.0, "normal_scale": 1.0}
VARIANTS: dict[str, tuple[str, dict]] = {
    "gtparts as committed (part 0.3, boundary 0.5)": ("geometric-gtparts", AS_COMMITTED),
    "gtparts boundary 0.2": ("geometric-gtparts", {**AS_COMMITTED, "boundary_scale": 0.2}),
    "gtparts boundary 1.0": ("geometric-gtparts", {**AS_COMMITTED, "boundary_scale": 1.0}),
    "no parts": ("geometric", {**AS_COMMITTED, "part_inference": "none"}),
    "no parts, pose 0.5": ("geometric", {**AS_COMMITTED, "part_inference": "none", "pose_weight": 0.5}),
    "no parts, normal 0.5": ("geometric", {**AS_COMMITTED, "part_inference": "none", "normal_scale": 0.5}),
    "colour parts, part 0.3, boundary 0.5": ("geometric", {**AS_COMMITTED, "part_inference": "color"}),
    "colour parts, part 0.3, boundary 0.2": (
        "geometric",
        {**AS_COMMITTED, "part_inference": "color", "boundary_scale": 0.2},
    ),
    "colour parts, part 0.3, boundary 1.0": (
        "geometric",
        {**AS_COMMITTED, "part_inference": "color", "boundary_scale": 1.0},
    ),
    "colour parts, part 0.6, boundary 0.5": (
        "geometric",
        {**AS_COMMITTED, "part_inference": "color", "part_scale": 0.6},
    ),
    "colour parts, no part cue, boundary 0.5": (
        "geometric",
        {**AS_COMMITTED, "part_inference": "color", "part_scale": None},
    ),
    "colour parts, part 0.3, no boundary cue": (
        "geometric",
        {**AS_COMMITTED, "part_inference": "color", "boundary_scale": None},
    ),
    # what ships: the backbones' own defaults (chosen from the rows above on novel-seen)
    "default": ("geometric", {}),
    "gtparts oracle at the default scales": ("geometric-gtparts", {}),
}


def main(
    obs: list[Path] = typer.Option(..., "--obs", help="folders of keypoint observations (`biadapt render-views`)"),
    target_split: str = typer.Option(
        "novel-seen", help="novel-seen (validation: choose here) or novel-unseen (test: report only)"
    ),
    variant: list[str] = typer.Option(None, help="only these variants (default: all)"),
    targets: int = typer.Option(18, help="novel-category targets per task"),
    seed: int = typer.Option(0),
    out: Path = typer.Option(..., help="JSON file: per variant, its backbone, config and the evaluation's raw output"),
) -> None:
    from rich.progress import track

    from models.correspondence.backbone import get_backbone
    from models.correspondence.evaluation import EvalConfig, evaluate_pck, load_keypoint_observations, load_splits

    names = variant or list(VARIANTS)
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        raise typer.BadParameter(f"unknown variant(s) {unknown}; known: {list(VARIANTS)}", param_hint="--variant")
    if target_split not in ("novel-seen", "novel-unseen"):
        raise typer.BadParameter("expected novel-seen or novel-unseen", param_hint="--target-split")
    transfer, instances = load_splits(DEFAULT_SPLITS)
    by_cat = load_keypoint_observations(obs)
    config = EvalConfig(transfer, instances, targets_per_task=targets, seed=seed, target_split=target_split)
    rows = {}
    for name in track(names, description=f"variants on {target_split}"):
        backbone, overrides = VARIANTS[name]
        result = evaluate_pck(by_cat, [get_backbone(backbone, **overrides)], config)
        rows[name] = {"backbone": backbone, "config": overrides, "families": result["families"], "raw": result}
        typer.echo(f"{name}: " + ", ".join(f"{f} {v[backbone]:.3f}" for f, v in result["families"].items()), err=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        json.dumps(
            {
                "target_split": target_split,
                "targets_per_task": targets,
                "seed": seed,
                "obs": [str(o) for o in obs],
                "variants": rows,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    typer.run(main)
