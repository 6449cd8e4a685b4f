"""The cells an experiment evaluates.

What is evaluated (every cell is a method x task x split, on a fixed seeded episode list):

* Table I, on ``novel-unseen``: heuristic; m-where2act and dualafford (their base checkpoints,
  contacts from the affordance heads, no adaptation); ours (mapped contacts, adapted).  A
  config's ``dualafford`` and ``ours`` bring Table II's cells of the same method beside them
  (``table1_rows``): DualAfford fine-tuned on the same budget (``ours-wo-at``) and the
  paper's method (``ours-wo-as``: mapped contacts and fine-tuned networks, no added sources;
  ``ours`` also maps from the loop's successful contacts, our extension).
* Table II, on ``novel-seen`` / ``novel-unseen``: ours w/o AT (affordance contacts,
  fine-tuned on the same budget: DualAfford fine-tuned, since the Perception Module is
  DualAfford's collaborative network), ours w/o FA (mapped contacts, base), ours; and,
  to attribute the adaptation's gain, ours with only its fine-tuned networks (``ours-wo-as``:
  without the added sources) and ours with only its added sources (``ours-wo-ft``: the
  base networks mapping from the supporting set plus the loop's successes).  Its
  "Train" column is one number shared by the three rows, as in the paper: the base model
  on ``train-test`` with contacts mapped from the supporting set, the method's own
  inference path (adaptation is per novel category, so it does not apply there).
* Efficiency: ours and DualAfford fine-tuned on the first b interactions, b in ``budgets``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from biadapt.tasks import get_task
from experiments.adaptation import ADAPTED_PARTS, CONTACT_SOURCES, adapted_name
from experiments.rows import (
    DUALAFFORD_ROW,
    ORACLE_GRASPS_ROW,
    OURS_ROW,
    OURS_WO_AS_ROW,
    OURS_WO_AT_ROW,
    OURS_WO_FA_ROW,
    OURS_WO_FT_ROW,
)
from sim_harness.methods import DUALAFFORD, HEURISTIC, M_WHERE2ACT, METHODS, ORACLE, OURS

if TYPE_CHECKING:
    from experiments.config import ExperimentConfig

TABLE1_METHODS = tuple(m.name for m in (HEURISTIC, M_WHERE2ACT, DUALAFFORD, OURS))
# Rows that read simulator knowledge a robot lacks: reported below a rule, never as a method.
TABLE1_ORACLES = (ORACLE_GRASPS_ROW.key,)  # each object's annotated grasps (the `oracle` policy)
TABLE2_VARIANTS = tuple(row.key for row in (OURS_WO_AT_ROW, OURS_WO_FA_ROW, OURS_ROW, OURS_WO_AS_ROW, OURS_WO_FT_ROW))
TABLE2_SPLITS = ("train-test", "novel-seen", "novel-unseen")
EFFICIENCY_METHODS = (OURS.name, DUALAFFORD.name)
# Table I's rows a config's method brings: the same method's cells of Table II beside it.
TABLE1_COMPANIONS = {
    DUALAFFORD.name: (DUALAFFORD_ROW.key, OURS_WO_AT_ROW.key),
    OURS.name: (OURS_WO_AS_ROW.key, OURS_ROW.key),
}
PAPER_METHOD = OURS_WO_AS_ROW.key  # the paper's Ours: mapped contacts, fine-tuned networks, no added sources
PAPER_TABLE1 = {
    PAPER_METHOD: [70.00, 67.00, 61.62, 61.12, 59.00],
    DUALAFFORD_ROW.key: [33.50, 21.90, 19.60, 25.50, 35.00],
}
PAPER_TASK_ORDER = ("unfolding", "opening", "uncapping", "closing", "capping")


@dataclass(frozen=True)
class Cell:
    """One evaluated combination.  ``policy`` says where contacts come from (``ours``:
    /map; ``dualafford`` / ``m-where2act``: affordance heads; ``heuristic`` / ``oracle``: no server);
    ``model`` which checkpoint answers: ``base`` (collaborative), ``m2a``, or one adapted on
    ``mapped`` / ``affordance`` interactions with ``budget`` of them (``mapped-weights`` /
    ``mapped-sources``: only that part of the adaptation, see ``ADAPTED_PARTS``)."""

    policy: str
    model: str
    budget: int
    task: str
    split: str

    @property
    def key(self) -> str:
        return f"{self.policy}.{self.model}-b{self.budget}.{self.task}.{self.split}"


def table1_rows(methods: tuple[str, ...], add_sources: bool = True) -> tuple[str, ...]:
    """Table I's rows for a config's ``table1``: each method, with its ``TABLE1_COMPANIONS``
    (without added sources, ``ours`` already is the paper's method: it stands alone)."""
    companions = TABLE1_COMPANIONS if add_sources else TABLE1_COMPANIONS | {OURS.name: (OURS.name,)}
    return tuple(dict.fromkeys(row for m in methods for row in companions.get(m, (m,))))


def table1_cell(method: str, task: str, budget: int) -> Cell:
    """A Table I row's cell; a Table II variant's row is that variant's ``novel-unseen`` cell."""
    if method in TABLE2_VARIANTS:
        return table2_cell(method, task, "novel-unseen", budget)
    if method == ORACLE_GRASPS_ROW.key:
        return Cell(ORACLE.name, "none", 0, task, "novel-unseen")
    # The scripted ones answer alone; the rest is their base network.
    m = METHODS[method]
    return Cell(method, "none" if m.scripted else m.network, 0, task, "novel-unseen")


def table2_cell(variant: str, task: str, split: str, budget: int) -> Cell:
    ours, dualafford = OURS.name, DUALAFFORD.name
    if split == "train-test":  # before any adaptation: one cell shared by the rows
        return Cell(ours, "base", 0, task, split)
    return {
        OURS_WO_AT_ROW.key: Cell(dualafford, "affordance", budget, task, split),
        OURS_WO_FA_ROW.key: Cell(ours, "base", 0, task, split),
        OURS_ROW.key: Cell(ours, "mapped", budget, task, split),
        OURS_WO_AS_ROW.key: Cell(ours, "mapped-weights", budget, task, split),
        OURS_WO_FT_ROW.key: Cell(ours, "mapped-sources", budget, task, split),
    }[variant]


def efficiency_cell(method: str, task: str, budget: int) -> Cell:
    if budget == 0:
        return Cell(method, "base", 0, task, "novel-unseen")
    contacts = METHODS[method].contacts
    if contacts is None:
        raise ValueError(f"{method} is scripted: it has no efficiency curve (no interactions to adapt on)")
    return Cell(method, contacts, budget, task, "novel-unseen")


def planned_cells(config: ExperimentConfig) -> dict[Cell, int]:
    """Every cell the config asks for, with the episodes it needs (shared cells: the most).
    In evaluation order: the tables' cells of every task first, then the curves' points."""
    cells: dict[Cell, int] = {}

    def want(cell: Cell, n: int) -> None:
        cells[cell] = max(n, cells.get(cell, 0))

    b, n, n_eff = config.adapt.budget, config.eval.episodes, config.eval.efficiency_episodes
    for task in config.tasks:
        for method in table1_rows(config.table1, config.adapt.add_sources):
            want(table1_cell(method, task, b), n)
        for variant in config.table2:
            for split in TABLE2_SPLITS:
                want(table2_cell(variant, task, split, b), n)
    for task in config.tasks:
        for method in EFFICIENCY_METHODS:
            for budget in config.budgets:
                want(efficiency_cell(method, task, budget), n_eff)
    return cells


def adapted_model(model: str) -> tuple[str, str] | None:
    """A cell's model as (contact source, adapted part), or None when it is not adapted."""
    contacts, _, part = model.partition("-")
    return (contacts, part or "all") if contacts in CONTACT_SOURCES and (part or "all") in ADAPTED_PARTS else None


def adaptations_needed(config: ExperimentConfig) -> dict[tuple[str, str], set[tuple[int, str]]]:
    """(contact source, task) -> the (budget, part) versions to adapt."""
    out: dict[tuple[str, str], set[tuple[int, str]]] = {}
    for cell in planned_cells(config):
        if (adapted := adapted_model(cell.model)) is not None:
            out.setdefault((adapted[0], cell.task), set()).add((cell.budget, adapted[1]))
    return out


def novel_categories(task: str) -> tuple[str, ...]:
    from sim_harness.assets.splits import load_splits

    return load_splits().tasks[get_task(task).name].novel


def version_for(cell: Cell, episode) -> str | None:
    """The checkpoint that answers ``episode`` of ``cell`` (None: no server involved)."""
    if cell.model == "none":
        return None
    if cell.model in ("base", "m2a"):
        return f"{cell.model}-{cell.task}"
    from sim_harness.assets import category_of

    category = category_of(episode.instance_id)
    if category not in novel_categories(cell.task):
        raise ValueError(f"cell {cell.key}: adapted models answer only novel categories, not {episode.instance_id}")
    adapted = adapted_model(cell.model)
    if adapted is None:
        raise ValueError(f"cell {cell.key}: unknown model {cell.model!r}")
    contacts, part = adapted
    return adapted_name(contacts, cell.task, cell.budget, part=part)
