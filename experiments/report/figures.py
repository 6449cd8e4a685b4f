"""The report's figures (``table1.png``, ``efficiency.png``), drawn with matplotlib from
``statistics``' summaries."""

from __future__ import annotations

from pathlib import Path

from experiments.cells import EFFICIENCY_METHODS
from experiments.rows import LABELS


def interval_error(summary: dict, interval: str = "ci95") -> list[float]:
    """A summary's interval (Wilson: ``ci95``; bootstrap: ``boot95``) as matplotlib's (below,
    above) error bar; a bound can sit a rounding error on the wrong side of the rate (at 0 or
    100%), which matplotlib refuses."""
    lo, hi = summary[interval]
    return [max(summary["rate"] - lo, 0.0), max(hi - summary["rate"], 0.0)]


def save_figure(fig, labelled_ax, ylabel: str, path: Path, below: bool = False, **legend) -> None:
    """The report's figures end alike: y label on one panel, its legend (matplotlib's
    ``legend`` options) on it or, with ``below``, under all the panels, where long labels
    neither cover a curve nor squeeze the panel; then a PNG."""
    import matplotlib.pyplot as plt

    labelled_ax.set_ylabel(ylabel)
    if below:
        handles, labels = labelled_ax.get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4), fontsize=8, frameon=False)
        fig.tight_layout(rect=(0, 0.1, 1, 1))
    else:
        labelled_ax.legend(fontsize=8, **legend)
        fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def efficiency_figure(s: dict, exp, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks, budgets = exp.config.tasks, list(exp.config.budgets)
    fig, axes = plt.subplots(1, len(tasks), figsize=(3.4 * len(tasks), 3.2), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for method, colour in zip(EFFICIENCY_METHODS, ("#c44e52", "#4c72b0"), strict=True):
            points = s["efficiency"][method][task]
            rates = [p["rate"] for p in points]
            ax.plot(budgets, rates, "o-", color=colour, label=LABELS[method])
            ax.fill_between(  # the interval that speaks for other objects and seeds
                budgets, [p["boot95"][0] for p in points], [p["boot95"][1] for p in points], color=colour, alpha=0.15
            )
            two_hands = [p["rate"] + 100 * p["relabelled"] / p["n"] for p in points]
            ax.plot(budgets, two_hands, ":", color=colour, label=f"{LABELS[method]}, with dual-check relabels")
        ax.set_title(f"{task} (n={points[0]['n']})", fontsize=10)
        ax.set_xlabel("interaction budget")
        ax.set_ylim(0, 100)
    fig.suptitle("Efficiency: unseen instances of novel categories (bands: hierarchical bootstrap 95%)", fontsize=10)
    save_figure(fig, axes[0][0], "success (%)", path, below=True)


def table1_figure(s: dict, exp, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    tasks, methods = exp.config.tasks, list(s["table1"])
    width = 0.8 / len(methods)
    fig, ax = plt.subplots(figsize=(max(1.8 * len(tasks) + 3, 11), 3.6))  # wide enough for the legend
    for k, m in enumerate(methods):
        rates = np.array([s["table1"][m][t]["rate"] for t in tasks])
        err = np.array([interval_error(s["table1"][m][t], "boot95") for t in tasks]).T
        ax.bar(np.arange(len(tasks)) + k * width, rates, width, yerr=err, capsize=3, label=LABELS[m])
    ax.set_xticks(np.arange(len(tasks)) + width * (len(methods) - 1) / 2, tasks)
    ax.set_ylim(0, 135)  # room above the bars for the legend
    ax.set_yticks(range(0, 101, 20))
    ax.set_title("Unseen instances of novel categories (hierarchical bootstrap 95%: seeds, objects, episodes)")
    save_figure(fig, ax, "success rate (%)", path, loc="upper center", ncol=4)
