"""The correspondence figure: source with its contact stars; target with the mapped stars
over the similarity heat-map (the maximum of the two contacts' maps, on the object)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

STAR_COLORS = ("#ff2d55", "#34c759")


def correspondence_figure(
    source_rgb,
    source_uv: np.ndarray,
    target_rgb,
    target_uv: np.ndarray,
    maps: np.ndarray,
    target_mask: np.ndarray,
    path: str | Path,
    title: str = "",
) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(9, 4.8))
    ax_s.imshow(source_rgb)
    ax_s.set_title("source")
    ax_t.imshow(target_rgb)
    heat = np.where(target_mask, maps.max(axis=0), np.nan)
    im = ax_t.imshow(heat, cmap="jet", alpha=0.55)
    ax_t.set_title("target: mapped contacts + similarity")
    for i, color in enumerate(STAR_COLORS[: len(source_uv)]):
        for ax, uv in ((ax_s, source_uv[i]), (ax_t, target_uv[i])):
            ax.scatter([uv[0]], [uv[1]], marker="*", s=260, c=color, edgecolors="white", linewidths=1.2, zorder=3)
    for ax in (ax_s, ax_t):
        ax.set_axis_off()
    fig.colorbar(im, ax=ax_t, fraction=0.046, pad=0.02, label="cosine similarity")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
