"""The deformation-history plot: max deformation of the partial structure after each step.

One drawing for ``barcli render`` (beside the structure) and ``barcli analyze --plot`` (alone).
The x axis counts elements built (step k: the first k elements, 1-based, integer ticks); the
tolerance is a dashed line when the data reaches at least ``1 / LINE_RATIO`` of it, else a text
annotation with the ratio, so a history far below its tolerance is not flattened to zero.
"""

from __future__ import annotations

import io
import os
from typing import Any, Optional, Sequence

import numpy as np

from ..errors import ExportError
from ..model import write_atomic

#: the tolerance is drawn as a line up to this many times the largest deformation, noted beyond
LINE_RATIO = 3.0
X_LABEL = "elements built"
Y_LABEL = "max deformation of the partial structure (mm)"


def draw_deformation_history(ax: Any, deformation: Sequence[Optional[float]], tolerance: Optional[float] = None,
                             colours: Optional[Sequence[Any]] = None, infeasible: Sequence[int] = (),
                             empty_note: str = "the plan holds no deformation values") -> None:
    """Draw on matplotlib axes ``ax``: ``deformation[k]`` (m, None/NaN = unknown) after step k + 1.

    ``tolerance`` m; ``colours``: one marker colour per step (default grey); ``infeasible``:
    1-based steps whose partial structure is not stable (marked x on the axis).
    """
    from matplotlib.ticker import MaxNLocator

    n = len(deformation)
    steps = np.arange(1, n + 1)
    d = np.array([np.nan if v is None else float(v) for v in deformation], dtype=float)
    has = np.isfinite(d)
    top = float(np.max(d[has])) * 1e3 if has.any() else 0.0
    legend = False
    if has.any():
        ax.plot(steps[has], d[has] * 1e3, color="0.3", linewidth=1.0, zorder=1, gid="deformation")
        c = [colours[k - 1] for k in steps[has]] if colours is not None else "0.3"
        ax.scatter(steps[has], d[has] * 1e3, c=c, s=16, zorder=2)
        if tolerance is not None:
            over = has & (d > tolerance * (1 + 1e-9))
            if over.any():
                ax.scatter(steps[over], d[over] * 1e3, facecolors="none", edgecolors="tab:red", s=60, zorder=3,
                           label="over tolerance", gid="over")
                legend = True
        k = int(np.nanargmax(d))
        ax.annotate(f"max {d[k] * 1e3:.3g} mm (step {k + 1})", (steps[k], d[k] * 1e3), textcoords="offset points",
                    xytext=(-10, 8), ha="right", fontsize=8, gid="max")
    elif not len(infeasible):
        ax.text(0.5, 0.5, empty_note, ha="center", va="center", transform=ax.transAxes, gid="empty")
    if infeasible:
        ax.plot(list(infeasible), [0.0] * len(infeasible), "x", color="black", label="not stable", gid="infeasible")
        legend = True
    if tolerance is not None:
        tol_mm = tolerance * 1e3
        if top > 0 and tol_mm > LINE_RATIO * top:  # far below the tolerance: keep the history readable
            # top right: the legend (fit-up, over tolerance, not stable) takes the top left
            ax.text(0.98, 0.97, f"tolerance {tol_mm:g} mm, {tol_mm / top:.0f}x the worst step (off scale)",
                    transform=ax.transAxes, va="top", ha="right", fontsize=8, color="tab:red", gid="tolerance-note")
            ax.set_ylim(0.0, 1.25 * top)
        elif has.any() or infeasible:
            ax.axhline(tol_mm, color="tab:red", linestyle="--", linewidth=1.0, label=f"tolerance {tol_mm:g} mm",
                       gid="tolerance")
            legend = True
            ax.set_ylim(0.0, 1.2 * max(top, tol_mm))  # room above the line and the max label
    elif top > 0:
        ax.set_ylim(0.0, 1.2 * top)
    if legend:
        ax.legend(loc="upper left", fontsize=8)
    ax.set_ylim(bottom=0.0)
    ax.set_xlim(0.5, max(n, 1) + 0.5)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel(Y_LABEL)
    ax.grid(True, alpha=0.3)


def deformation_history_png(path: str | os.PathLike, deformation: Sequence[Optional[float]],
                            tolerance: Optional[float] = None, title: str = "", infeasible: Sequence[int] = (),
                            dpi: int = 120) -> None:
    """The history alone as a PNG, written atomically (deterministic bytes: no software metadata)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    if not 20 <= dpi <= 600:
        raise ExportError(f"dpi must be within 20..600, got {dpi}")
    fig = Figure(figsize=(8.0, 4.0), dpi=100, layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    n = len(deformation)
    cmap = matplotlib.colormaps["viridis"]
    draw_deformation_history(ax, deformation, tolerance, [cmap(k / max(n - 1, 1)) for k in range(n)], infeasible)
    ax.set_title(f"deformation history: {title}" if title else "deformation history", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    write_atomic(path, buf.getvalue())
