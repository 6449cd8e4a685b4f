"""Request and response bodies of the HTTP API, shared by the client and the server.

Pydantic models only (no torch, no fastapi, no httpx): the server validates with them and
the thin client builds them, so neither owns the contract.  Large arrays travel as
:class:`~contract.wire.WireArray`; short vectors and 3x3 matrices as
JSON lists (Python prints floats exactly, so these round-trip too).
"""

from __future__ import annotations

from typing import Annotated, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from biadapt.configuration import REGULARISERS, FinetuneRecipe
from biadapt.tasks import TASK_NAMES
from contract.wire import WireArray

VERSION_NAME_PATTERN = r"^[A-Za-z0-9](\.?[A-Za-z0-9_-])*\.?$"
VERSION_NAME_MAX = 64
"""Checkpoint names: a plain file name of [A-Za-z0-9_.-] (no separators, no leading dot, no
'..'), at most VERSION_NAME_MAX characters."""
JOB_ID_PATTERN = r"^[0-9a-f]{32}$"

RequestedVersion = Annotated[
    str | None,
    Field(
        pattern=VERSION_NAME_PATTERN,
        max_length=VERSION_NAME_MAX,
        description="the checkpoint version that answers (one trained for the request's task); default: the task's active "
        "version. Unknown: 404 naming `version`; another task's: 422",
    ),
]
"""Lets a request name its version, so two users (or evaluations) can use two versions at
once without switching the server-wide active one."""

TaskName = Literal[TASK_NAMES]  # type: ignore[valid-type]
"""The five tasks, exactly: derived from the one vocabulary, ``biadapt.tasks.TASK_NAMES``."""

# Limits on the work one request may ask for (documented in docs/contracts.md; 422 beyond).
MAX_POINTS = 262_144  # rows of a point cloud
MAX_CANDIDATES = 256  # K of /propose's candidates
MAX_N_SAMPLES = 256  # orientations sampled per contact
MAX_PROPOSE_SAMPLES = 8_192  # K * n_samples
MAX_TOP_K = 256
MAX_IMAGE_SIDE = 1024  # pixels, each side of every image
MAX_SOURCES = 16  # explicit /map sources
MAX_ADAPT_SOURCES = 64  # sources one /adapt adds to its task's supporting set
MAX_VERSION_SOURCES = 1024  # sources a version adds in all, its base's included (rounds of /adapt)
MAX_META_BYTES = 64 * 2**10  # a bundle's meta.json
MAX_META_DEPTH = 16  # nesting of meta.json
MAX_INTERACTIONS = 4096

Vec2 = Annotated[list[float], Field(min_length=2, max_length=2)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Mat3 = Annotated[list[Vec3], Field(min_length=3, max_length=3)]


_MaybeWire = TypeVar("_MaybeWire", WireArray, WireArray | None)


def _rows_at_most(wire: _MaybeWire, limit: int, what: str) -> _MaybeWire:
    """A wire array's first axis bounded in the schema (the rest is checked on decoding)."""
    if wire is not None and wire.shape and wire.shape[0] > limit:
        raise ValueError(f"has {wire.shape[0]} {what}; at most {limit}")
    return wire


def _image_at_most(wire: WireArray | None) -> WireArray | None:
    if wire is not None and any(n > MAX_IMAGE_SIDE for n in wire.shape[:2]):
        raise ValueError(f"image of shape {tuple(wire.shape)} is larger than {MAX_IMAGE_SIDE} pixels a side")
    return wire


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Served(BaseModel):
    """What every response says about the models that answer.

    Perception checkpoints are trained per task, so each task has its own active version.
    """

    version: str | None = Field(
        default=None,
        description="the version that answered: the one the request named, else the task's active one (null: none, or no task)",
    )
    active: dict[str, str] = Field(default_factory=dict, description="task -> active checkpoint version")
    backbone: str = Field(description="correspondence backbone as name@version")


DEVICE_FIELD = Field(
    default=None, description="where the networks run (cpu, cuda, ...); null before the server started"
)


class Health(Served):
    status: Literal["ok"]
    device: str | None = DEVICE_FIELD


class Readiness(Served):
    ready: bool
    device: str | None = DEVICE_FIELD
    problems: list[str] = Field(
        description="why not ready, and what was skipped at start (e.g. unreadable active.json entries)"
    )


class ErrorBody(Served):
    error: str = Field(description="what went wrong, naming the field where there is one")
    field: str | None = Field(default=None, description="dotted path of the offending field")


# ---------------------------------------------------------------- /map
class ExplicitSource(_Body):
    """A source image with its two known contact pixels, used instead of the supporting set."""

    rgb: WireArray = Field(description="(H, W, 3) uint8")
    depth: WireArray = Field(description="(H, W) float, metres")
    intrinsics: WireArray = Field(description="(3, 3) float")
    mask: WireArray = Field(
        description="(H, W) uint8 part mask of the demonstration (0 background, 1 base, 2 moving) or bool object mask"
    )
    uv1: Vec2 = Field(description="first gripper's contact pixel (u, v)")
    uv2: Vec2 = Field(description="second gripper's contact pixel (u, v)")
    source_id: str = Field(default="explicit", max_length=128)

    _bounded_images = field_validator("rgb", "depth", "mask")(_image_at_most)


class MapRequest(_Body):
    rgb: WireArray = Field(description="target (H, W, 3) uint8")
    depth: WireArray = Field(description="target (H, W) float, metres along the optical axis, 0 = no hit")
    intrinsics: WireArray = Field(description="(3, 3) float pinhole matrix")
    extrinsics: WireArray = Field(description="(4, 4) float camera-to-world, OpenCV convention")
    mask: WireArray | None = Field(
        default=None,
        description="(H, W) object mask, bool or uint8 0/1 (what a segmenter gives); a part-labelled mask (any value > 1) is "
        "refused with 422: the mapper infers parts itself. Default: every pixel with depth",
    )
    points: WireArray | None = Field(
        default=None,
        description=f"(N, 3) float target cloud, N <= {MAX_POINTS}; default: back-projected from depth inside the mask",
    )
    task: TaskName
    k: int = Field(
        default=5,
        ge=1,
        le=64,
        description="distinct mapped pairs at most (one per source image, suppressed when both contacts lie within nms_radius of a kept pair's)",
    )
    perturbations: int = Field(
        default=0,
        ge=0,
        le=8,
        description="local variants added per mapped pair (on the same surface region); k * (1 + perturbations) <= 64",
    )
    nms_radius: float = Field(default=0.03, ge=0.0, le=0.5, description="metres; 0 keeps every image's pair")
    distinct_by: Literal["image", "instance"] = Field(
        default="image", description="at most one mapped pair per source image or per source instance"
    )
    n_points: int = Field(default=4096, ge=16, le=65536, description="size of the target cloud built from depth")
    seed: int = Field(default=0, ge=0)
    sources: list[ExplicitSource] | None = Field(
        default=None, max_length=MAX_SOURCES, description="explicit sources instead of the supporting set"
    )
    version: RequestedVersion = None  # whose added supporting-set sources /map maps from

    _bounded_images = field_validator("rgb", "depth", "mask")(_image_at_most)

    @field_validator("points")
    @classmethod
    def _bounded_cloud(cls, points: WireArray | None) -> WireArray | None:
        return _rows_at_most(points, MAX_POINTS, "points")


class CandidatePairOut(BaseModel):
    uv1: Vec2
    uv2: Vec2
    p1: Vec3
    p2: Vec3
    point_index1: int
    point_index2: int
    similarity1: float
    similarity2: float
    source_id: str
    perturbation: int = Field(default=0, description="0: the mapped pair; j >= 1: its j-th local perturbation")


class CandidateSpread(BaseModel):
    n_candidates: int
    n_sources: int = Field(description="distinct sources the candidates come from")
    median_distance_m: float | None = Field(
        description="median over candidate pairs of the larger of the two contacts' distances"
    )
    min_distance_m: float | None


class MapResponse(Served):
    pairs: list[CandidatePairOut]
    spread: CandidateSpread | None = None
    points: WireArray | None = Field(
        default=None, description="(N, 3) float32 cloud the pairs index into, when the server built it from depth"
    )


# ---------------------------------------------------------------- /propose
class ProposeRequest(_Body):
    points: WireArray = Field(description=f"(N, 3) float world-frame point cloud, N <= {MAX_POINTS}")
    task: TaskName
    candidates: WireArray | None = Field(
        default=None, description=f"(K, 2, 3) float contact pairs, e.g. from /map; K <= {MAX_CANDIDATES}"
    )
    n_samples: int = Field(
        default=32,
        ge=1,
        le=MAX_N_SAMPLES,
        description=f"orientations sampled per contact; with candidates, K * n_samples <= {MAX_PROPOSE_SAMPLES}",
    )
    top_k: int = Field(default=5, ge=1, le=MAX_TOP_K)
    seed: int = Field(default=0, ge=0)
    orientations: int = Field(
        default=1, ge=1, le=16, description="best first-hand orientations kept per contact (each an action)"
    )
    version: RequestedVersion = None

    @field_validator("points")
    @classmethod
    def _bounded_cloud(cls, points: WireArray) -> WireArray:
        return _rows_at_most(points, MAX_POINTS, "points")

    @field_validator("candidates")
    @classmethod
    def _bounded_candidates(cls, candidates: WireArray | None) -> WireArray | None:
        return _rows_at_most(candidates, MAX_CANDIDATES, "candidates")

    @field_validator("n_samples")
    @classmethod
    def _bounded_work(cls, n_samples: int, info: ValidationInfo) -> int:
        candidates = info.data.get("candidates")
        if candidates is not None and candidates.shape and candidates.shape[0] * n_samples > MAX_PROPOSE_SAMPLES:
            raise ValueError(
                f"{candidates.shape[0]} candidates x {n_samples} samples exceeds {MAX_PROPOSE_SAMPLES}; send fewer of either"
            )
        return n_samples


class ActionOut(BaseModel):
    p1: Vec3
    R1: Mat3
    q1: list[float] = Field(description="R1 as a quaternion (w, x, y, z)")
    p2: Vec3
    R2: Mat3
    q2: list[float]
    pull1: Vec3
    pull2: Vec3
    score1: float
    score2: float
    score: float
    candidate_index: int | None


class ProposeResponse(Served):
    actions: list[ActionOut]


# ---------------------------------------------------------------- /adapt
class InteractionIn(_Body):
    """One trial, as in the dataset's interactions.jsonl, with its observation's points."""

    points: WireArray = Field(description=f"(N, 3) float observation cloud, N <= {MAX_POINTS}")
    p1: Vec3
    R1: Mat3
    p2: Vec3
    R2: Mat3
    success: bool
    valid: bool = Field(
        default=True, description="false: an invalid trial (collision before the pull); it is a failure"
    )

    @field_validator("points")
    @classmethod
    def _bounded_cloud(cls, points: WireArray) -> WireArray:
        return _rows_at_most(points, MAX_POINTS, "points")


class AdaptRequest(_Body):
    category: str = Field(pattern=r"^[A-Za-z0-9_-]{1,64}$")
    task: TaskName
    interactions: list[InteractionIn] = Field(min_length=1, max_length=MAX_INTERACTIONS)
    steps: int = Field(
        default=FinetuneRecipe.steps,
        ge=0,
        le=100_000,
        description="0 keeps the base weights (e.g. to add sources alone)",
    )
    lr: float = Field(default=FinetuneRecipe.lr, gt=0, le=1.0)
    seed: int = Field(default=0, ge=0)
    sources: list[ExplicitSource] | None = Field(
        default=None,
        max_length=MAX_ADAPT_SOURCES,
        description="successful contacts on the novel category (object masks only): the new version adds them, after those "
        "its base added, to the task's supporting set, so /map also maps from them while it is active",
    )
    regulariser: Literal[REGULARISERS] = Field(  # type: ignore[valid-type]
        default=FinetuneRecipe.regulariser,
        description="what holds the weights near the base (models/finetune.py)",
    )
    reg_weight: float = Field(default=FinetuneRecipe.reg_weight, ge=0.0, le=1e6)
    invalid_negatives: bool = Field(
        default=FinetuneRecipe.invalid_negatives,
        description="invalid trials teach the critics as failures (else they are left out)",
    )
    push_weight: float = Field(
        default=FinetuneRecipe.push_weight,
        ge=0.0,
        le=1e6,
        description="how hard the proposals are pushed away from failed orientations",
    )
    rehearsal_weight: float = Field(
        default=FinetuneRecipe.rehearsal_weight,
        ge=0.0,
        le=1e6,
        description="> 0: every step also learns a batch of the base version's stored offline training trials "
        "(its rehearsal sample), with this weight, so the networks keep the task they were trained for; "
        "422 if the base holds none (see `biadapt rehearsal-sample`); 0: off",
    )
    validation: list[InteractionIn] | None = Field(
        default=None,
        max_length=4096,
        description="held-out trials: the critics' AUC on them, before and after, goes into the result's meta",
    )
    name: str | None = Field(
        default=None,
        pattern=VERSION_NAME_PATTERN,
        max_length=VERSION_NAME_MAX,
        description="version name of the result",
    )
    activate: bool = Field(default=True, description="make the result active when training ends")
    base: str | None = Field(
        default=None,
        pattern=VERSION_NAME_PATTERN,
        max_length=VERSION_NAME_MAX,
        description="the version to fine-tune (one trained for the task); default: the task's active version",
    )


JobStatus = Literal["queued", "running", "succeeded", "failed", "interrupted"]
"""``interrupted``: the server stopped (or its worker died) before the job ended; see
``result_version`` for whether it had already stored its version."""


class AdaptJobOut(Served):
    job_id: str
    status: JobStatus
    progress: float = Field(description="0..1")
    category: str
    task: str
    base_version: str
    result_version: str | None = None
    activated: bool = False
    error: str | None = None


# ---------------------------------------------------------------- /checkpoint
class CheckpointInfo(BaseModel):
    name: str
    task: TaskName | None = Field(
        description="the task the checkpoint was trained for (from its meta.json; null: unreadable)"
    )
    is_active: bool
    created: float = Field(description="unix time the version was written")
    rehearsal: bool = Field(
        default=False, description="holds a rehearsal sample of offline trials: /adapt can take rehearsal_weight > 0"
    )
    meta: dict


class CheckpointList(Served):
    versions: list[CheckpointInfo]


class CheckpointOut(Served):
    checkpoint: CheckpointInfo


class SaveRequest(_Body):
    name: str = Field(pattern=VERSION_NAME_PATTERN, max_length=VERSION_NAME_MAX)
    task: TaskName = Field(description="whose active model to store")
    note: str | None = Field(default=None, max_length=1000)
