"""Picture of a plan: the structure coloured by construction order with step numbers, and the
deformation history of the partial structures beside it (matplotlib, Agg backend, PNG).

Step numbers are 1-based (the first bar built is 1). matplotlib is imported only when drawing.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..errors import ExportError, InputError
from ..model import BarNetwork, Plan, load_document, write_atomic
from .plots import draw_deformation_history

MAX_LABELS = 120  # beyond this many bars, label every k-th step so the numbers stay readable
LABEL_FRACTIONS = (0.5, 0.38, 0.62, 0.26, 0.74, 0.15, 0.85)  # where along its bar a step number may go, first choice first
LEADER_RADII = (1.1, 1.6, 2.2, 3.0, 4.0)  # else this many label sizes beside the bar, with a leader line


def resolve_design_path(plan: Plan, plan_path: str | os.PathLike, design: Optional[str | os.PathLike] = None) -> Path:
    """The design file of a plan: ``design`` if given, else the plan's ``design`` field, taken
    relative to the plan's folder (then to the working directory)."""
    if design is not None:
        return Path(design)
    if not plan.design:
        raise InputError("the plan names no design file: give --design DESIGN.json", where=str(plan_path))
    named = Path(plan.design)
    for cand in ([named] if named.is_absolute() else [Path(plan_path).parent / named, named]):
        if cand.is_file():
            return cand
    raise InputError(f"the plan's design {plan.design!r} is not beside the plan nor in the working directory: "
                     "give --design DESIGN.json", where=f"{plan_path}: $.data.design")


def load_plan_and_design(plan_path: str | os.PathLike,
                         design: Optional[str | os.PathLike] = None) -> tuple[Plan, BarNetwork, Path]:
    """Read a plan and its design (metres), checking the plan only names bars the design has."""
    plan = load_document(plan_path, "Plan")
    dpath = resolve_design_path(plan, plan_path, design)
    net = load_document(dpath, "BarNetwork")
    known = set(net.bar_ids)
    for k, e in enumerate(plan.sequence):
        if e not in known:
            raise InputError(f"element {e} is not a bar of the design {dpath}; is this the plan's design?",
                             where=f"{plan_path}: $.data.sequence[{k}]")
    return plan, net, dpath  # type: ignore[return-value]


def shown_sequence(plan: Plan) -> tuple[list[int], bool]:
    """(elements in build order, partial?) a picture shows: the plan's sequence, or for a failed or
    interrupted plan the deepest partial sequence of its report. The backward search removes
    elements from the complete structure; ``FailureReport.deepest_sequence`` is that removal order
    reversed, i.e. the build order of the last elements (the ones not in it would be built before)."""
    if plan.status in ("failed", "interrupted"):
        deepest = list(plan.report.deepest_sequence) if plan.report is not None else []
        return (deepest or list(plan.sequence)), True
    return list(plan.sequence), False


def deformation_history(plan: Plan) -> tuple[np.ndarray, np.ndarray]:
    """(step numbers 1..n, max deformation in m or NaN) along the shown sequence (``shown_sequence``)."""
    seq, _ = shown_sequence(plan)
    by_element = {s.element: s.max_deformation for s in plan.steps}
    d = [np.nan if by_element.get(e) is None else float(by_element[e]) for e in seq]
    return np.arange(1, len(seq) + 1), np.asarray(d, dtype=float)


def _label_size(text: str, fontsize: float, dpi: float) -> tuple[float, float]:
    """Width and height (px) of a step label with its white box, a little generous (digits ~0.62 em)."""
    pad = 0.15 * fontsize
    return (0.62 * len(text) * fontsize + 2 * pad + 2) * dpi / 72.0, (1.2 * fontsize + 2 * pad + 2) * dpi / 72.0


def place_labels(ax3: Any, bars: list[tuple[int, np.ndarray, np.ndarray]], fontsize: float,
                 fractions: tuple[float, ...] = LABEL_FRACTIONS) -> tuple[dict[int, tuple], list[int]]:
    """Where to write each step number so no two overlap on the drawn 3D axes.

    ``bars``: (step, axis start, axis end) in priority order. A label goes on its bar, at the first
    fraction along it whose box (display pixels, as projected now) is clear of the labels placed
    before; else beside the bar (in one of 8 directions, joined by a leader line); else it
    is left out. Returns (step -> (anchor, text position), both in axes fractions; steps left out).
    """
    from mpl_toolkits.mplot3d import proj3d

    dpi = ax3.figure.dpi
    M = ax3.get_proj()
    to_axes = ax3.transAxes.inverted()
    boxes: list[tuple[float, float, float, float]] = []
    placed: dict[int, tuple] = {}
    dropped: list[int] = []

    def screen(p: np.ndarray) -> np.ndarray:
        x2, y2, _ = proj3d.proj_transform(p[0], p[1], p[2], M)
        return np.asarray(ax3.transData.transform((x2, y2)), dtype=float)

    leaders: list[tuple[np.ndarray, np.ndarray]] = []

    def crosses(seg: tuple[np.ndarray, np.ndarray], box: tuple) -> bool:
        pts = seg[0] + np.linspace(0.0, 1.0, 25)[:, None] * (seg[1] - seg[0])
        return bool(np.any((pts[:, 0] > box[0]) & (pts[:, 0] < box[2]) & (pts[:, 1] > box[1]) & (pts[:, 1] < box[3])))

    def clear(c: np.ndarray, w: float, h: float, anchor: Optional[np.ndarray] = None) -> Optional[tuple]:
        """The label box centred at c when it overlaps no label and no leader, and its own leader
        (to ``anchor``) crosses no label."""
        box = (c[0] - w / 2, c[1] - h / 2, c[0] + w / 2, c[1] + h / 2)
        if not all(box[2] <= o[0] or o[2] <= box[0] or box[3] <= o[1] or o[3] <= box[1] for o in boxes):
            return None
        if any(crosses(seg, box) for seg in leaders):
            return None
        if anchor is not None and any(crosses((c, anchor), o) for o in boxes):
            return None
        return box

    for step, a, b in bars:
        w, h = _label_size(str(step), fontsize, dpi)
        spot = None
        for f in fractions:
            c = screen(a + f * (b - a))
            box = clear(c, w, h)
            if box is not None:
                spot = (box, c, c)
                break
        for r, f, ang in ((r, f, ang) for r in LEADER_RADII for f in fractions for ang in range(0, 360, 45)):
            if spot is not None:
                break
            anchor = screen(a + f * (b - a))
            off = r * np.array([np.cos(np.radians(ang)) * w, np.sin(np.radians(ang)) * h * 1.4])
            box = clear(anchor + off, w, h, anchor)
            if box is not None:
                spot = (box, anchor, anchor + off)
        if spot is None:
            dropped.append(step)
            continue
        boxes.append(spot[0])
        if spot[1] is not spot[2]:
            leaders.append((spot[2], spot[1]))
        placed[step] = (tuple(to_axes.transform(spot[1])), tuple(to_axes.transform(spot[2])))
    return placed, dropped


def fit_up_history(plan: Plan) -> np.ndarray:
    """Fit-up gap (m, NaN when not recorded) at placement of each step of the shown sequence."""
    seq, _ = shown_sequence(plan)
    by_element = {s.element: s.fit_up_gap for s in plan.steps}
    return np.asarray([np.nan if by_element.get(e) is None else float(by_element[e]) for e in seq], dtype=float)


def draw_fit_up(ax: Any, gaps: np.ndarray, compensated: bool = False) -> None:
    """The fit-up gap per step (mm) on the deformation history's axes, with its largest value labelled."""
    has = np.isfinite(gaps)
    if not has.any():
        return
    steps = np.arange(1, len(gaps) + 1)
    label = "fit-up gap at placement" + (" (compensated)" if compensated else "")
    ax.plot(steps[has], gaps[has] * 1e3, color="tab:orange", marker="s", markersize=3, linewidth=0.8, zorder=1,
            label=label, gid="fit-up")
    k = int(np.nanargmax(gaps))
    ax.annotate(f"fit-up {gaps[k] * 1e3:.3g} mm (step {k + 1})", (steps[k], gaps[k] * 1e3), textcoords="offset points",
                xytext=(6, -12), ha="left", fontsize=8, color="tab:orange", gid="fit-up-max")
    lo, hi = ax.get_ylim()
    if gaps[k] * 1e3 > 0.9 * hi:
        ax.set_ylim(lo, 1.2 * gaps[k] * 1e3)
    ax.legend(loc="upper left", fontsize=8)


def render_figure(plan: Plan, network: BarNetwork, title: Optional[str] = None) -> Any:
    """A matplotlib Figure: 3D structure coloured by order (left), deformation history and fit-up gap (right).

    A failed or interrupted plan shows its deepest partial sequence in build order, numbered from
    1 (the first of them to be built), and says it is partial; step numbers that would overlap
    are moved along their bar or left out (the title says how many).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    network = network.in_metres()
    sequence, partial = shown_sequence(plan)
    n = len(sequence)
    position = {e: k for k, e in enumerate(sequence)}
    cmap = matplotlib.colormaps["viridis"]
    fig = Figure(figsize=(12.0, 5.6), dpi=100, layout="constrained")
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    ax3.computed_zorder = False  # step numbers on top of the bars, not depth-sorted behind them

    ends = network.endpoints()
    planned = [b for b in network.bars if b.id in position]
    planned.sort(key=lambda b: position[b.id])
    others = [b for b in network.bars if b.id not in position]
    width = float(np.clip(400.0 / max(len(network.bars), 1), 1.0, 4.0))
    if others:
        segs = [[b.axis.start, b.axis.end] for b in others]
        ax3.add_collection3d(Line3DCollection(segs, colors=[(0.65, 0.65, 0.65, 1.0)], linewidths=width * 0.7,
                                              linestyles="dashed", label="not placed" if not partial else
                                              "not sequenced yet (built before step 1)"))
    if planned:
        segs = [[b.axis.start, b.axis.end] for b in planned]
        cols = [cmap(position[b.id] / max(n - 1, 1)) for b in planned]
        bars3d = Line3DCollection(segs, colors=cols, linewidths=width,
                                  label="partial sequence, build order" if partial else "built")
        bars3d.set_gid("bars")
        ax3.add_collection3d(bars3d)
    for s in network.supports:
        ax3.scatter(*s.point, color="black", marker="^", s=14)
    lo, hi = ends.reshape(-1, 3).min(axis=0), ends.reshape(-1, 3).max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.52 * max(float((hi - lo).max()), 1e-6)
    ax3.set_xlim(centre[0] - half, centre[0] + half)  # a cube: true proportions, flat designs stay readable
    ax3.set_ylim(centre[1] - half, centre[1] + half)
    ax3.set_zlim(centre[2] - half, centre[2] + half)
    ax3.set_box_aspect((1.0, 1.0, 1.0), zoom=1.25)
    ax3.view_init(elev=22, azim=-60)
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    if partial:
        ax3.legend(loc="upper left", fontsize=8)
    if n:
        sm = matplotlib.cm.ScalarMappable(norm=matplotlib.colors.Normalize(1, max(n, 2)), cmap=cmap)
        cb = fig.colorbar(sm, ax=ax3, shrink=0.6, pad=0.08, label="step" + (" of the partial sequence" if partial
                                                                            else ""))
        cb.locator = MaxNLocator(integer=True)
        cb.update_ticks()

    _, d = deformation_history(plan)
    draw_deformation_history(ax2, [None if np.isnan(v) else float(v) for v in d], plan.tolerance,
                             [cmap(k / max(n - 1, 1)) for k in range(n)],
                             empty_note=("a partial plan holds no deformation values" if partial
                                         else "the plan holds no deformation values"))
    draw_fit_up(ax2, fit_up_history(plan), bool(plan.compensate_deflection))
    ax2.set_title("deformation history and fit-up gap", fontsize=10)

    dropped: list[int] = []
    if planned:
        fig.draw_without_rendering()  # lay out the figure so the 3D projection is the one drawn
        fontsize = 8 if n < 60 else 6
        order = sorted(planned, key=lambda b: (position[b.id] not in (0, n - 1), position[b.id]))
        every = max(1, int(np.ceil(n / MAX_LABELS)))
        wanted = [b for b in order if position[b.id] % every == 0 or position[b.id] == n - 1]
        spots, dropped = place_labels(ax3, [(position[b.id] + 1, np.asarray(b.axis.start, float),
                                             np.asarray(b.axis.end, float)) for b in wanted], fontsize)
        for k, (anchor, at) in sorted(spots.items()):
            colour = cmap((k - 1) / max(n - 1, 1))
            leader = None if np.allclose(anchor, at) else {"arrowstyle": "-", "color": colour, "lw": 0.8,
                                                           "shrinkA": 0, "shrinkB": 0}
            label = ax3.annotate(str(k), xy=anchor, xycoords="axes fraction", xytext=at, textcoords="axes fraction",
                                 fontsize=fontsize, ha="center", va="center", gid=f"step-{k}", zorder=5,
                                 arrowprops=leader, bbox={"boxstyle": "round,pad=0.15", "fc": "white",
                                                          "ec": colour, "lw": 0.6, "alpha": 0.85})
            label.set_in_layout(False)
        dropped += [position[b.id] + 1 for b in planned if b not in wanted]
    what = ("partial sequence in build order (1 = built first of them)" if partial
            else "construction order (numbers: step, 1 = first)")
    if dropped:
        what += f"\n{len(dropped)} step number(s) left out where they would overlap"
    ax3.set_title(what, fontsize=10)
    name = network.name or plan.design or "plan"
    if partial:
        head = title or (f"{name}: {plan.status}, PARTIAL: the last {n} of {len(network.bars)} elements "
                         "(deepest partial sequence)")
    else:
        head = title or f"{name}: {plan.status}, {n} of {len(network.bars)} elements placed"
    if title is None and plan.report is not None and plan.report.reason:
        reason = plan.report.reason
        head += "\n" + (reason if len(reason) <= 140 else reason[:137] + "...")
    fig.suptitle(head, fontsize=12)
    return fig


def render_png(plan: Plan, network: BarNetwork, path: str | os.PathLike, dpi: int = 120,
               title: Optional[str] = None) -> None:
    """Draw the plan and write the PNG atomically (deterministic bytes: no software metadata)."""
    if not 20 <= dpi <= 600:
        raise ExportError(f"dpi must be within 20..600, got {dpi}")
    fig = render_figure(plan, network, title)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    write_atomic(path, buf.getvalue())
