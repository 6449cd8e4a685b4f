"""/adapt: check the trials now, then fine-tune and store in a worker process, and activate
(optionally) in the server, while /map and /propose keep answering from the active version."""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from biadapt.checkpoint_layout import REHEARSAL_FILE, SUPPORT_DIR
from contract import schemas
from service import modelapi, validation
from service.engine import Engine, load_model, load_rehearsal, load_version_dir
from service.errors import ApiError
from service.inference import explicit_sources
from service.jobs import JobRunner, JobState, Progress
from service.store import VersionStore, validate_name


def _interactions(trials: list[schemas.InteractionIn], task: str, field: str = "interactions") -> list:
    interaction = modelapi.resolve("Interaction")
    out = []
    for i, rec in enumerate(trials):
        f = f"{field}.{i}."
        out.append(
            interaction(
                points=validation.cloud(rec.points, f + "points"),
                task=task,
                p1=validation.point(rec.p1, f + "p1"),
                R1=validation.rotation(rec.R1, f + "R1"),
                p2=validation.point(rec.p2, f + "p2"),
                R2=validation.rotation(rec.R2, f + "R2"),
                success=rec.success,
                valid=rec.valid,
            )
        )
    return out


@dataclass(frozen=True)
class FinetuneWork:
    """One fine-tuning job, as the worker process receives it (pickled): it loads the base
    version from the store, fine-tunes, and commits the result there."""

    store_root: str
    base_version: str
    name: str
    records: list  # models.data.Interaction, checked
    steps: int
    lr: float
    seed: int
    meta: dict
    recipe: dict  # models.finetune's regulariser, reg_weight, invalid_negatives, push_weight
    validation: list | None = None  # held-out trials: the critics' AUC on them goes into meta
    sources: list | None = None  # models.correspondence.Source: the base's added sources, then the request's
    device: str = "cpu"  # where the worker fine-tunes (the server's resolved device)
    amp: bool = False  # bf16 autocast while fine-tuning (CUDA only)
    rehearsal_weight: float = 0.0  # > 0: rehearse the base version's stored offline trials

    def __call__(self, progress: Progress) -> dict:
        finetune = modelapi.resolve("finetune")
        critic_metrics = modelapi.resolve("critic_metrics")
        store = VersionStore(self.store_root, sweep=False)
        base_dir = store.get(self.base_version).path
        base = load_model(base_dir, f"checkpoint {self.base_version!r}", "task", self.device)
        rehearsal = (
            load_rehearsal(base_dir, f"checkpoint {self.base_version!r}", "rehearsal_weight", base.task)
            if self.rehearsal_weight > 0
            else None
        )
        model = finetune(
            base,
            self.records,
            steps=self.steps,
            lr=self.lr,
            seed=self.seed,
            progress=lambda step, steps, loss: progress(0.95 * step / max(1, steps)),
            amp=self.amp,
            rehearsal=rehearsal,
            rehearsal_weight=self.rehearsal_weight,
            **self.recipe,
        )
        trials = {"interactions": self.records} | ({"validation": self.validation} if self.validation else {})
        meta = self.meta | {
            "critics": {
                f"{key}_{when}": critic_metrics(m, its, self.seed)  # AUC before / after, per set
                for key, its in trials.items()
                for when, m in (("before", base), ("after", model))
            }
        }
        store.create(
            self.name,
            lambda d: self._write(model, d, meta, base_dir),
            check=lambda d: load_version_dir(d, "the result", "task"),
        )
        return {"version": self.name, "activated": False}

    def _write(self, model, directory: Path, meta: dict, base_dir: Path) -> None:
        """The weights and meta, the base's rehearsal sample (inherited, as added sources are)
        and the added sources."""
        modelapi.resolve("save_checkpoint")(model, directory, meta)
        if (base_dir / REHEARSAL_FILE).is_file():
            shutil.copyfile(base_dir / REHEARSAL_FILE, directory / REHEARSAL_FILE)
        if self.sources:
            modelapi.resolve("SupportingSet")(model.task, self.sources).save(directory / SUPPORT_DIR)


def _added_sources(base, req: schemas.AdaptRequest) -> list:
    """The result's added sources: those its base added, then the request's (checked now),
    named after the category so /map's answers say where a contact came from."""
    inherited = list(base.added_sources.sources) if base.added_sources is not None else []
    new = explicit_sources(req.sources, "sources", object_masks_only=True) if req.sources else []
    for i, src in enumerate(new):
        src.source_id = src.obs_key = f"{req.category}:{len(inherited) + i}:{src.source_id}"
        src.category = req.category
    if len(inherited) + len(new) > schemas.MAX_VERSION_SOURCES:
        raise ApiError(
            422,
            f"a version adds at most {schemas.MAX_VERSION_SOURCES} sources; its base already added {len(inherited)}",
            "sources",
        )
    return inherited + new


def start(engine: Engine, runner: JobRunner, req: schemas.AdaptRequest) -> JobState:
    task = validation.task_name(req.task)
    base = engine.model_for(task, req.base, "base")
    records = _interactions(req.interactions, task)
    held_out = _interactions(req.validation, task, "validation") if req.validation else None
    sources = _added_sources(base, req)
    if req.rehearsal_weight > 0 and not engine.store.get(base.name).has_rehearsal:
        raise ApiError(
            422,
            f"rehearsal_weight > 0 needs a rehearsal sample, and version {base.name!r} holds none "
            "(add one to its checkpoint folder with `biadapt rehearsal-sample`, then import it again)",
            "rehearsal_weight",
        )
    recipe = {
        "regulariser": req.regulariser,
        "reg_weight": req.reg_weight,
        "invalid_negatives": req.invalid_negatives,
        "push_weight": req.push_weight,
    }
    name = validate_name(
        req.name or f"{req.category}-{task}-{time.strftime('%Y%m%d-%H%M%S')}-{time.time_ns() % 10**6:06d}", "name"
    )
    if (engine.store.versions_dir / name).exists():
        raise ApiError(409, f"checkpoint version {name!r} already exists", "name")
    meta = {
        "parent": base.name,
        "adapted_on": req.category,
        "n_interactions": len(records),
        "n_successes": int(sum(r.success for r in records)),
        "n_invalid": int(sum(not r.valid for r in records)),
        "steps": req.steps,
        "lr": req.lr,
        "seed": req.seed,
        **recipe,
        "rehearsal_weight": req.rehearsal_weight,
        "added_sources": len(sources),
        "sources_from_request": len(req.sources or []),
    }
    work = FinetuneWork(
        str(engine.store.root),
        base.name,
        name,
        records,
        req.steps,
        req.lr,
        req.seed,
        meta,
        recipe,
        held_out,
        sources,
        device=engine.device or "cpu",
        amp=engine.settings.amp,
        rehearsal_weight=req.rehearsal_weight,
    )

    def finish(result: dict) -> dict:
        if req.activate:
            engine.activate(result["version"])
        return {**result, "activated": req.activate}

    labels = {"category": req.category, "task": task, "base_version": base.name, "version": name}
    return runner.submit(work, labels, finish)


def job_out(engine: Engine, job: JobState) -> schemas.AdaptJobOut:
    result_version = job.result.get("version")
    if (
        result_version is None
        and job.status == "interrupted"
        and (engine.store.versions_dir / job.labels["version"]).is_dir()
    ):
        result_version = job.labels["version"]  # stored just before the interruption
    return schemas.AdaptJobOut(
        job_id=job.job_id,
        status=job.status,
        progress=job.progress,
        error=job.error,
        category=job.labels["category"],
        task=job.labels["task"],
        base_version=job.labels["base_version"],
        result_version=result_version,
        activated=bool(job.result.get("activated", False)),
        version=engine.active().get(job.labels["task"]),
        active=engine.active(),
        backbone=engine.backbone_label,
    )
