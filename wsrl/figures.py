"""What every figure stage shares: the headless matplotlib backend, the step axis, atomic saving."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before pyplot: figures are files, there is no screen
import matplotlib.pyplot as plt
import matplotlib.ticker

from wsrl.io import writing

STEPS = matplotlib.ticker.FuncFormatter(lambda x, _: f"{x / 1000:g}k")  # environment steps, in thousands


def save_figure(fig, path: str | Path) -> None:
    """Write `fig` as a PNG atomically and close it."""
    with writing(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
