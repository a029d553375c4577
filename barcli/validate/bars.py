"""Bars of a design: unique ids, known materials, sizes in metres (the millimetre hint), no duplicates."""

from __future__ import annotations

import math

import numpy as np

from ..model.neighbours import point_pairs_within
from .design import DesignView
from .findings import _mm
from .limits import _MM_HINT, _SMALL_HINT, MAX_COORD, MAX_LENGTH, MAX_RADIUS, MIN_LENGTH, MIN_RADIUS, NODE_TOL
from .materials import check_material_ref


def check_bars(d: DesignView) -> None:
    """Each bar: its own id (fills ``d.idx``), a known material, a length and radius a bar can have."""
    out, root, bars, P, Q, R, L, idx = d.out, d.root, d.net.bars, d.P, d.Q, d.R, d.L, d.idx
    # bars worth a closer look (vectorised screen; the loop below words the findings)
    far_all = np.maximum(np.abs(P).max(axis=1, initial=0.0), np.abs(Q).max(axis=1, initial=0.0))
    odd = (far_all > MAX_COORD) | (L < MIN_LENGTH) | (L > MAX_LENGTH) | (L < 2 * R) | (R > MAX_RADIUS) \
        | (R < MIN_RADIUS) | np.array([b.section.kind == "tube" for b in bars], dtype=bool)
    for k, b in enumerate(bars):
        p = f"{root}.bars[{k}]"
        if b.id in idx:
            out.error(f"{p}.id", f"bar id {b.id} is used twice (also bars[{idx[b.id]}]); give every bar its "
                      "own id.", "bar-duplicate-id")
        else:
            idx[b.id] = k
        if b.material not in d.mat_ids:
            check_material_ref(d, b.material, f"{p}.material", f"bar {b.id}")
        if odd[k]:
            _check_bar_size(d, k)


def _check_bar_size(d: DesignView, k: int) -> None:
    """Bar k is far out, very long, thick or thin, a stub, or a tube with too thick a wall."""
    out, b, p, L = d.out, d.net.bars[k], f"{d.root}.bars[{k}]", d.L
    far = float(max(np.abs(d.P[k]).max(), np.abs(d.Q[k]).max()))
    if far > MAX_COORD:
        out.error(f"{p}.axis", f"bar {b.id} reaches {far:.4g} m from the origin, beyond {MAX_COORD:g} m; "
                  f"{_MM_HINT}.", "size-absurd")
    if L[k] < MIN_LENGTH:
        out.error(f"{p}.axis", f"bar {b.id} has zero length (its axis start and end coincide); "
                  "give it two distinct end points or delete it.", "bar-zero-length")
    elif L[k] > MAX_LENGTH:
        out.error(f"{p}.axis", f"bar {b.id} is {L[k]:.4g} m long, more than {MAX_LENGTH:g} m; {_MM_HINT}.",
                  "size-absurd")
    elif L[k] < 2 * b.radius:
        out.warn(f"{p}.axis", f"bar {b.id} is {_mm(L[k])} long, shorter than its diameter "
                 f"({_mm(2 * b.radius)}): a stub rather than a bar; check its end points.", "bar-degenerate")
    if b.radius > MAX_RADIUS:
        out.error(f"{p}.radius", f"bar {b.id} has radius {b.radius:.4g} m, more than {MAX_RADIUS:g} m; "
                  f"{_MM_HINT}.", "size-absurd")
    elif b.radius < MIN_RADIUS:
        out.error(f"{p}.radius", f"bar {b.id} has radius {_mm(b.radius)}, below {_mm(MIN_RADIUS)}; "
                  f"{_SMALL_HINT}", "size-absurd")
    if b.section.kind == "tube" and b.section.wall_thickness is not None \
            and b.section.wall_thickness > b.radius * (1 + 1e-9):
        out.error(f"{p}.section.wall_thickness", f"bar {b.id}'s tube wall ({_mm(b.section.wall_thickness)}) "
                  f"is thicker than its radius ({_mm(b.radius)}); use a solid section or a thinner wall.",
                  "section-wall")


def check_duplicate_bars(d: DesignView) -> None:
    """Bars with the same two axis ends (either way round, to NODE_TOL) lie on top of each other (fills
    ``d.dup_pairs``)."""
    bars, P, Q = d.net.bars, d.P, d.Q
    if len(bars) < 2:
        return
    canon = np.where(_lex_less(P, Q)[:, None], np.hstack([P, Q]), np.hstack([Q, P]))
    for i, j in point_pairs_within(canon, NODE_TOL * math.sqrt(2)).tolist():
        i, j = min(i, j), max(i, j)
        d.dup_pairs.add((i, j))
        d.out.error(f"{d.root}.bars[{j}].axis", f"bar {bars[j].id} lies on top of bar {bars[i].id} (same axis "
                    "end points): delete the duplicate.", "bar-duplicate")


def _lex_less(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Row-wise: is P lexicographically <= Q (rounded to NODE_TOL)? Orders a bar's two ends canonically."""
    a, b = np.round(P / NODE_TOL), np.round(Q / NODE_TOL)
    less = np.zeros(len(P), bool)
    decided = np.zeros(len(P), bool)
    for ax in range(3):
        lt, gt = a[:, ax] < b[:, ax], a[:, ax] > b[:, ax]
        less |= ~decided & lt
        decided |= lt | gt
    return less | ~decided
