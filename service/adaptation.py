"""/adapt: check the trials now, then fine-tune, store and (optionally) activate in the
background, while /map and /propose keep answering from the active version."""

from __future__ import annotations

import time

import numpy as np

from client import schemas
from service import modelapi, validation
from service.engine import Engine
from service.errors import ApiError, bad_input
from service.jobs import JobRunner, JobState, Progress
from service.store import validate_name


def _point(values: list[float], field: str) -> np.ndarray:
    p = np.asarray(values, dtype=np.float64)
    if p.shape != (3,):
        raise bad_input(field, f"a point has 3 coordinates; got {p.shape}")
    return p


def _interactions(trials: list[schemas.InteractionIn], task: str, field: str = "interactions") -> list:
    interaction = modelapi.resolve("Interaction")
    out = []
    for i, rec in enumerate(trials):
        f = f"{field}.{i}."
        out.append(interaction(
            points=validation.cloud(rec.points, f + "points"), task=task,
            p1=_point(rec.p1, f + "p1"), R1=validation.rotation(rec.R1, f + "R1"),
            p2=_point(rec.p2, f + "p2"), R2=validation.rotation(rec.R2, f + "R2"),
            success=rec.success, valid=rec.valid,
        ))
    return out


def start(engine: Engine, runner: JobRunner, req: schemas.AdaptRequest) -> JobState:
    task = validation.task_name(req.task)
    base = engine.model_for(task)
    records = _interactions(req.interactions, task)
    held_out = _interactions(req.validation, task, "validation") if req.validation else None
    finetune, save, load = modelapi.resolve("finetune"), modelapi.resolve("save_checkpoint"), modelapi.resolve("load_checkpoint")
    critic_metrics = modelapi.resolve("critic_metrics")
    recipe = {"regulariser": req.regulariser, "reg_weight": req.reg_weight, "invalid_negatives": req.invalid_negatives,
              "push_weight": req.push_weight}
    name = validate_name(req.name or f"{req.category}-{task}-{time.strftime('%Y%m%d-%H%M%S')}-{time.time_ns() % 10**6:06d}", "name")
    if (engine.store.versions_dir / name).exists():
        raise ApiError(409, f"checkpoint version {name!r} already exists", "name")
    meta = {
        "parent": base.name, "adapted_on": req.category, "n_interactions": len(records),
        "n_successes": int(sum(r.success for r in records)), "n_invalid": int(sum(not r.valid for r in records)),
        "steps": req.steps, "lr": req.lr, "seed": req.seed, **recipe,
    }

    def work(progress: Progress) -> dict:
        model = finetune(base.model, records, steps=req.steps, lr=req.lr, seed=req.seed,
                         progress=lambda step, steps, loss: progress(0.95 * step / max(1, steps)), **recipe)
        trials = {"interactions": records} | ({"validation": held_out} if held_out else {})
        meta["critics"] = {f"{key}_{when}": critic_metrics(m, its, req.seed)  # AUC before / after, per set of trials
                           for key, its in trials.items() for when, m in (("before", base.model), ("after", model))}
        engine.store.create(name, lambda d: save(model, d, meta), check=load)
        if req.activate:
            engine.activate(name)
        return {"version": name, "activated": req.activate}

    labels = {"category": req.category, "task": task, "base_version": base.name}
    return runner.submit(work, labels)


def job_out(engine: Engine, job: JobState) -> schemas.AdaptJobOut:
    return schemas.AdaptJobOut(
        job_id=job.job_id, status=job.status, progress=job.progress, error=job.error,
        category=job.labels["category"], task=job.labels["task"], base_version=job.labels["base_version"],
        result_version=job.result.get("version"), activated=bool(job.result.get("activated", False)),
        version=engine.active().get(job.labels["task"]), active=engine.active(), backbone=engine.backbone_label,
    )
