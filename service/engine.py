"""What the server holds in memory: one loaded model per task (its active version, with the
supporting-set sources that version added, if any), the correspondence backbone and the
supporting sets.

Requests take a reference to a task's ``Loaded`` once and use it to the end, so swapping in
a new version (a single dict assignment, after the new model is fully loaded) never mixes
versions within a request and never blocks readers.  A request may also name a version that
is not active (``version`` on /map and /propose); the last few of those stay loaded.
"""

from __future__ import annotations

import logging
import shutil
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from biadapt.checkpoint_layout import REHEARSAL_FILE, SUPPORT_DIR
from biadapt.digest import digest
from biadapt.lru import Lru
from contract.bundle import OPTIONAL_FILES
from service import modelapi
from service.batching import FeatureBatcher
from service.errors import ApiError, unavailable
from service.settings import ServiceSettings
from service.store import VersionInfo, VersionStore

log = logging.getLogger("biadapt.service")

# Targets whose correspondence description is kept (service.inference.map_contacts): an
# evaluation maps one start state at a time per worker, for every version in turn.
DESCRIPTIONS_KEPT = 8
# Clouds whose PointNet++ grouping (sampling and neighbour searches: about half of a
# /propose on one CPU thread, results/performance/propose-grouping/) is kept: it depends on
# the points and the layout only, and every version proposes on one start state in turn.
GROUPINGS_KEPT = 8


def load_model(path, what: str, field: str, device: str = "cpu") -> Any:
    """``load_checkpoint`` on ``path``, onto ``device``; a failure is a 422 saying what is wrong
    with the checkpoint, without the server's paths (those, and the traceback, go to the log)."""
    try:
        return modelapi.resolve("load_checkpoint")(path, device=device)
    except ApiError:
        raise
    except Exception as err:  # a broken checkpoint must not take the server down (logged with its traceback)
        log.warning("%s at %s cannot be loaded", what, path, exc_info=True)
        reason = str(err).replace(f"checkpoint {path}", "checkpoint").replace(str(path), "<checkpoint>")
        raise ApiError(422, f"{what} cannot be loaded: {reason}", field) from None


def load_rehearsal(path: Path, what: str, field: str, task: str) -> Any:
    """A version's rehearsal sample (``models.rehearsal``; None when it holds none), checked
    to load and to be of ``task``; a 422 saying what is wrong otherwise."""
    if not (path / REHEARSAL_FILE).is_file():
        return None
    try:
        sample = modelapi.resolve("load_rehearsal")(path)
    except ApiError:
        raise
    except Exception as err:  # logged with its traceback; the answer names no server path
        log.warning("%s: its rehearsal sample cannot be loaded", what, exc_info=True)
        raise ApiError(422, f"{what}: its rehearsal sample cannot be loaded ({type(err).__name__})", field) from None
    if sample.task != task:
        raise ApiError(422, f"{what}: its rehearsal sample is for {sample.task!r}, its weights for {task!r}", field)
    return sample


def load_version_dir(path: Path, what: str, field: str, device: str = "cpu") -> tuple[Any, Any]:
    """A version's model (on ``device``) and the supporting-set sources it added (``support/``;
    None when it added none), each checked as ``load_model`` checks the weights."""
    model = load_model(path, what, field, device)
    if not (path / SUPPORT_DIR).is_dir():
        return model, None
    try:
        added = modelapi.resolve("SupportingSet").load(path / SUPPORT_DIR)
    except ApiError:
        raise
    except Exception as err:  # a broken supporting set must not take the server down (logged with its traceback)
        log.warning("%s: its support/ cannot be loaded", what, exc_info=True)
        raise ApiError(
            422, f"{what}: its added supporting-set sources cannot be loaded ({type(err).__name__})", field
        ) from None
    if added.task != model.task:
        raise ApiError(422, f"{what}: its added sources are for {added.task!r}, its weights for {model.task!r}", field)
    added.root = None  # a committed version is not written to: their features stay in memory
    return model, added


def check_imported_dir(path: Path, what: str, field: str) -> None:
    """What an imported version must pass before it is committed: it loads as a served
    version does, and so does its rehearsal sample (read only by /adapt, so not on every load)."""
    model, _ = load_version_dir(path, what, field)
    load_rehearsal(path, what, field, model.task)


def resolve_device(name: str, amp: bool) -> str:
    """The torch device ``name`` (auto | cpu | cuda) resolves to, as text; a ValueError saying
    why when it cannot be had (``cuda`` without one, ``amp`` off CUDA)."""
    device = modelapi.resolve("resolve_device")(name)
    modelapi.resolve("check_amp")(device, amp)
    return str(device)


@dataclass(frozen=True)
class Loaded:
    name: str
    task: str
    model: Any  # models.PerceptionModel
    added_sources: Any = None  # models.correspondence.SupportingSet the version adds to its task's, or None


class Engine:
    def __init__(self, settings: ServiceSettings, store: VersionStore):
        self.settings = settings
        self.store = store
        self._loaded: dict[str, Loaded] = {}
        self._activation = threading.Lock()
        self._backbone: Any = None
        self.backbone_error: str | None = None
        self._supporting: dict[str, Any] = {}
        self._supporting_lock = threading.Lock()
        self._extended: dict[tuple[str, str], Any] = {}  # (task, version) -> supporting set + the version's sources
        self._named: Lru[tuple[str, float], Loaded] = Lru(
            settings.versions_kept
        )  # (name, created) -> a named, inactive version
        self.map_answers: Lru[tuple, Any] = Lru(settings.map_answers_kept)  # see service.inference.map_contacts
        self.descriptions: Lru[str, Any] = Lru(DESCRIPTIONS_KEPT)
        self.groupings: Lru[str, Any] = Lru(GROUPINGS_KEPT)
        self.start_problems: list[str] = []  # what start() skipped, shown by /readyz
        self.device: str | None = None  # where the networks run, resolved by start()
        self.batcher = (
            FeatureBatcher(settings.batch_window_ms / 1000, settings.max_batch) if settings.propose_batching else None
        )

    def start(self) -> None:
        """Resolve the device (a device that cannot be had stops the start, with the reason),
        then load the backbone and every task's active version; their failures are logged
        and reported by /readyz instead of stopping the server."""
        self.device = resolve_device(self.settings.device, self.settings.amp)
        try:
            self._backbone = modelapi.resolve("get_backbone")(self.settings.backbone)
        except Exception as err:  # any backbone failure is a readiness problem (logged with its traceback)
            log.warning("backbone %s unavailable", self.settings.backbone, exc_info=True)
            self.backbone_error = getattr(err, "message", None) or "it could not be loaded (see the server log)"
        usable, skipped = self.store.read_pointer()
        for task, name in usable.items():
            try:
                self._loaded[task] = self._load(name)
            except ApiError as err:
                skipped.append(f"active version {name} for {task} not loaded: {err.message}")
        for problem in skipped:
            log.warning("%s", problem)
        self.start_problems = skipped

    # -- state
    @property
    def backbone_label(self) -> str:
        return self._backbone.label if self._backbone is not None else f"{self.settings.backbone}@unavailable"

    @property
    def backbone(self) -> Any:
        if self._backbone is None:
            raise unavailable(f"backbone {self.settings.backbone!r}: {self.backbone_error}")
        return self._backbone

    def active(self) -> dict[str, str]:
        return {task: loaded.name for task, loaded in sorted(self._loaded.items())}

    def point_features_for(self, model: Any) -> Callable[[Any], Any]:
        """``model``'s backbone pass for /propose: the batcher's where batching is on, else
        one that reuses a kept grouping of the same cloud (the same features, bit for bit)."""
        if self.batcher is not None:
            return self.batcher.features_for(model)

        def features(xyz: Any) -> Any:
            key = digest(xyz.detach().cpu().numpy(), str(xyz.device), repr(model.cfg.backbone))
            return model.point_features(xyz, self.groupings.get_or_compute(key, lambda: model.group(xyz)))

        return features

    def model_for(self, task: str, version: str | None = None, field: str = "version") -> Loaded:
        """The version that answers a request for ``task``: ``version`` if it names one, else the task's active version
        (errors about the named one name the request's ``field``)."""
        loaded = self.answering(task, version, field)
        if loaded is None:
            raise ApiError(
                503,
                f"not available: no active checkpoint for task {task!r}; import or adapt one, then POST /checkpoint/{{name}}/activate",
                "task",
            )
        return loaded

    def save_active(self, name: str, task: str, note: str | None) -> VersionInfo:
        """Store ``task``'s active model again as ``name``, with what its version holds beside
        the weights (the sources it added, its rehearsal sample), so that the copy maps and
        adapts as its original does."""
        loaded = self.model_for(task)
        original = self.store.get(loaded.name)
        meta = {
            **{k: v for k, v in original.meta.items() if k not in ("task", "config", "format", "code_version")},
            "saved_from": loaded.name,
            "note": note,
        }

        def write(directory: Path) -> None:
            modelapi.resolve("save_checkpoint")(loaded.model, directory, meta)
            for rel in OPTIONAL_FILES:
                if (original.path / rel).is_file():
                    (directory / rel).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(original.path / rel, directory / rel)

        return self.store.create(name, write, check=modelapi.resolve("load_checkpoint"))

    def answering(self, task: str, version: str | None = None, field: str = "version") -> Loaded | None:
        """As ``model_for``, but None when no version is named and the task has none active."""
        if version is None:
            return self._loaded.get(task)
        loaded = next(
            (active for active in self._loaded.values() if active.name == version), None
        ) or self._named_version(version, field)
        if loaded.task != task:
            raise ApiError(
                422, f"{field}: version {version!r} is a {loaded.task} checkpoint; the request is for {task}", field
            )
        return loaded

    def _named_version(self, name: str, field: str) -> Loaded:
        try:
            key = (name, self.store.get(name).created)  # a deleted and re-imported name is loaded again
            return self._named.get_or_compute(key, lambda: self._load(name))
        except ApiError as err:  # the store's errors are about "name"; here the field is the request's
            raise ApiError(err.status, f"{field}: {err.message}", field) from None

    # -- changing the active version
    def _load(self, name: str) -> Loaded:
        info = self.store.get(name)
        if info.task is None:
            raise ApiError(422, f"checkpoint {name!r} names no valid task in its meta.json", "name")
        model, added = load_version_dir(info.path, f"checkpoint {name!r}", "name", self.device or "cpu")
        if model.task != info.task:
            raise ApiError(
                422, f"checkpoint {name!r} says task {info.task!r} but its weights are for {model.task!r}", "name"
            )
        return Loaded(name, info.task, model, added)

    def activate(self, name: str) -> Loaded:
        """Load fully, then write the pointer, then swap: a failure at any step leaves the
        previous version active."""
        with self._activation:
            loaded = self._load(name)
            self.store.set_active(loaded.task, name)
            self._loaded[loaded.task] = loaded
            return loaded

    # -- supporting sets, one per task, loaded on first use
    def sources_for(self, task: str, loaded: Loaded | None) -> Any:
        """What /map maps from for ``task``: the task's supporting set plus the sources that
        ``loaded`` (the version answering, by default the active one) added, so activating or
        rolling back a version switches its contacts with its weights."""
        if loaded is None or loaded.added_sources is None:
            return self.supporting_set(task)
        try:
            base = self.supporting_set(task)
        except ApiError:
            return loaded.added_sources  # no supporting set configured: the version's own sources alone
        with self._supporting_lock:
            key = (task, loaded.name)
            if key not in self._extended:
                kept = set(self.active().values()) | {name for name, _ in self._named.keys()}
                for stale in [
                    k for k in self._extended if k[1] not in kept
                ]:  # versions no longer active or named lately
                    del self._extended[stale]
                self._extended[key] = base.extended(loaded.added_sources)
            return self._extended[key]

    def supporting_set(self, task: str) -> Any:
        with self._supporting_lock:
            if task not in self._supporting:
                root = self.settings.supporting_set_dir
                if root is None or not (root / task).is_dir():
                    raise unavailable(
                        f"no supporting set for task {task!r} (set BIADAPT_SUPPORTING_SET_DIR to a folder holding {task}/); or send explicit sources"
                    )
                cls = modelapi.resolve("SupportingSet")
                try:
                    self._supporting[task] = cls.load(root / task)
                except (OSError, ValueError, KeyError):
                    log.exception("the supporting set in %s cannot be loaded", root / task)
                    raise unavailable(
                        f"the supporting set for task {task!r} cannot be loaded (see the server log)"
                    ) from None
            return self._supporting[task]
