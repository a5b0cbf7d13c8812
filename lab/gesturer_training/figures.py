"""A figure of detections: camera images with each class's detection box, symbol and score."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


def detection_figure(images: Sequence[np.ndarray], models: dict, path: str | Path, columns: int = 3) -> Path:
    """Detect on each (H, W, 3) uint8 image and draw the results into one PNG at ``path``.

    Solid boxes clear the class threshold (the detector's output); dashed ones are the best
    proposal of a class that did not (shown for insight, not reported as detections).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    from agents.gesturer.perception.detector import detect

    rows = int(np.ceil(len(images) / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.4 * rows), squeeze=False)
    colours = plt.get_cmap("tab10")
    for k, ax in enumerate(axes.ravel()):
        ax.axis("off")
        if k >= len(images):
            continue
        result = detect(images[k], models)
        ax.imshow(images[k])
        for c, symbol in enumerate(models):
            proposals = result.proposals.get(symbol) or []
            if not proposals:
                continue
            top = proposals[0]
            if not top.above_threshold and top.score < models[symbol].threshold - 0.3:
                continue
            x0, y0, x1, y1 = top.box_px
            style = "-" if top.above_threshold else "--"
            ax.add_patch(
                Rectangle(
                    (x0, y0), x1 - x0, y1 - y0, fill=False, linestyle=style, edgecolor=colours(c % 10), linewidth=1.5
                )
            )
            ax.text(
                x0,
                y0 - 2,
                f"{symbol} {top.score:.2f}",
                color="white",
                fontsize=7,
                bbox={"facecolor": colours(c % 10), "alpha": 0.8, "pad": 1, "linewidth": 0},
            )
        ax.set_title(f"image {k + 1}", fontsize=8)
    fig.suptitle(
        "GA detector: solid = detection above the class threshold, dashed = best proposal below it", fontsize=9
    )
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
