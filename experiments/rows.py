"""The report's rows, declared once: the key that configs, cell plans and the report's JSON
name a row by, and its label in every table and figure.  A method's row is keyed by its
policy name (``sim_harness.methods``); the variants are this package's: Table II's
ablations and Table I's companions of the same method (``experiments.cells``).

"Ours" is the paper's method (mapped contacts, networks fine-tuned on the budget: the
``ours-wo-as`` row); the ``ours`` row is our extension, which also maps from the loop's
successful contacts ("added sources")."""

from __future__ import annotations

from dataclasses import dataclass

from sim_harness.methods import DUALAFFORD, HEURISTIC, M_WHERE2ACT, OURS


@dataclass(frozen=True)
class Row:
    key: str  # in configs ("table1", "table2"), cell plans and the report's JSON
    label: str  # in the report's tables and figures


HEURISTIC_ROW = Row(HEURISTIC.name, "Heuristic (ground-truth part poses)")  # the paper's rules read the simulator
M_WHERE2ACT_ROW = Row(M_WHERE2ACT.name, "M-Where2Act")
DUALAFFORD_ROW = Row(DUALAFFORD.name, "DualAfford")
OURS_WO_AT_ROW = Row("ours-wo-at", "DualAfford fine-tuned (same budget; Ours w/o AT)")
OURS_WO_AS_ROW = Row("ours-wo-as", "Ours")
OURS_ROW = Row(OURS.name, "Ours + added sources (our extension)")
OURS_WO_FA_ROW = Row("ours-wo-fa", "Ours w/o FA")
OURS_WO_FT_ROW = Row("ours-wo-ft", "Ours w/o fine-tuning, + added sources")
ORACLE_GRASPS_ROW = Row("oracle-grasps", "Oracle: annotated grasps")  # simulator knowledge a robot lacks

ROWS: dict[str, Row] = {
    row.key: row
    for row in (
        HEURISTIC_ROW,
        M_WHERE2ACT_ROW,
        DUALAFFORD_ROW,
        OURS_WO_AT_ROW,
        OURS_WO_AS_ROW,
        OURS_ROW,
        OURS_WO_FA_ROW,
        OURS_WO_FT_ROW,
        ORACLE_GRASPS_ROW,
    )
}
LABELS: dict[str, str] = {key: row.label for key, row in ROWS.items()}  # one label per row key, in every table
