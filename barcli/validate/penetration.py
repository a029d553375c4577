"""Bars whose solids overlap: joined pairs deeper than the tolerance, crossings, bars along each other,
ends meeting or grazing; a k-d tree prefilter (``barcli.model.crossings.close_pairs``) keeps it
near-linear in the number of bars. Extrusion filaments that cross closer than their diameter fuse
(a warning naming the pair; ``barcli.model.crossings`` lists them for the planner)."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from ..model import segment_segment_distances
from ..model.crossings import close_pairs as candidate_pairs
from ..model.names import process_traits
from .design import DesignView
from .findings import _mm
from .limits import PENETRATION_TOL, PENETRATION_TOL_FRACTION


def _penetration_tol(ri: np.ndarray, rj: np.ndarray) -> np.ndarray:
    return np.minimum(PENETRATION_TOL, PENETRATION_TOL_FRACTION * np.minimum(ri, rj))


def check_penetration(d: DesignView) -> None:
    """Bars whose solids overlap by more than the penetration tolerance.

    Joined pairs: ball joints (extrusion nodes) overlap by construction and are skipped;
    tangent/glue/weld pairs must not overlap deeper than the tolerance. Pairs without a joint:
    a crossing in the middle of both bars is an error; a bar end grazing another bar (its axis
    end stays outside the other's solid) or two bar ends meeting is a warning (odd but plannable).
    For extrusion (a process whose phases make ``nozzle`` contacts: ``ProcessTraits.nozzle``) a crossing
    (or an end printed into another filament) is a warning: the filaments fuse there (the collision rule's ``crossing_contacts`` treats them as touching at the crossing).
    """
    net, bars, P, Q, R, idx, joined = d.net, d.net.bars, d.P, d.Q, d.R, d.idx, d.joined
    n = len(bars)
    if n < 2:
        return
    dup_bars = {j for _, j in d.dup_pairs}
    pairs = candidate_pairs(P, Q, R)
    if len(pairs) == 0:
        return
    ball = [(idx[a], idx[b]) for (a, b), k in joined.items() if net.joints[k].kind == "ball"]
    if ball:  # elements meeting at an extrusion node overlap there by construction
        bk = np.array(ball, dtype=np.int64)
        keys = np.minimum(bk[:, 0], bk[:, 1]) * n + np.maximum(bk[:, 0], bk[:, 1])
        pairs = pairs[~np.isin(pairs[:, 0] * n + pairs[:, 1], keys)]
    i, j = pairs[:, 0], pairs[:, 1]
    dist, s, t = segment_segment_distances(P[i], Q[i], P[j], Q[j])
    pen = R[i] + R[j] - dist
    bad = pen > _penetration_tol(R[i], R[j])
    for a, b, dd, ss, tt, pp in zip(i[bad], j[bad], dist[bad], s[bad], t[bad], pen[bad]):
        a, b = int(a), int(b)
        if a in dup_bars or b in dup_bars:
            continue  # reported as a duplicate
        ia, ib = bars[a].id, bars[b].id
        key = (min(ia, ib), max(ia, ib))
        if key in joined:
            jk = joined[key]
            if net.joints[jk].kind == "ball":
                continue
            d.out.error(f"{d.root}.joints[{jk}]", f"bars {ia} and {ib} are joined but penetrate each other by "
                        f"{_mm(pp)} (axes {_mm(dd)} apart, radii sum {_mm(R[a] + R[b])}); move them apart until "
                        "they just touch.", "bars-penetrate")
            continue
        _unjoined_overlap(d, a, b, dd, ss, tt, pp)


def _unjoined_overlap(d: DesignView, a: int, b: int, dd: float, ss: float, tt: float, pp: float) -> None:
    """Bars a, b (indices) with no joint overlap by pp (m), axes dd apart at parameters ss, tt: how."""
    bars, P, Q, R, L = d.net.bars, d.P, d.Q, d.R, d.L
    ia, ib = bars[a].id, bars[b].id
    path = f"{d.root}.bars[{b}].axis"
    ea = min(ss, 1 - ss) * L[a]
    eb = min(tt, 1 - tt) * L[b]
    zone = R[a] + R[b]
    ua, ub = (P[a] - Q[a]) / max(L[a], 1e-300), (P[b] - Q[b]) / max(L[b], 1e-300)
    if abs(float(ua @ ub)) > 0.9999 and dd < min(R[a], R[b]):
        # (nearly) collinear: how much of their lengths overlap?
        ta = sorted((float((P[a] - P[b]) @ ub), float((Q[a] - P[b]) @ ub)))
        overlap = min(ta[1], L[b]) - max(ta[0], 0.0)
        if overlap > zone:
            d.out.error(path, f"bars {ia} and {ib} lie along each other and overlap over {_mm(overlap)}; "
                        "delete one or shorten them so they meet end to end.", "bars-overlap")
            return
    if ea <= zone and eb <= zone:
        na, nb = _end_node(bars[a], ss), _end_node(bars[b], tt)
        if na is not None and nb is not None and (min(na, nb), max(na, nb)) in d.near_nodes:
            return  # reported once per node pair
        shared = na is not None and na == nb
        why = (f"they share node {na} but no joint joins them: add a ball joint there" if shared else
               "no joint connects them: add a joint if they should be connected, or shorten one")
        d.out.warn(path, f"bars {ia} and {ib} meet at their ends (axes {_mm(dd)} apart, overlapping by "
                   f"{_mm(pp)}); {why}.", "bars-ends-meet")
    elif ea <= zone or eb <= zone:
        end_bar, end_id, side_bar, side_id = (a, ia, b, ib) if ea <= zone else (b, ib, a, ia)
        if dd >= R[side_bar] - _penetration_tol(R[side_bar], R[side_bar]):
            d.out.warn(path, f"the end of bar {end_id} grazes bar {side_id} by {_mm(pp)} (axes {_mm(dd)} "
                       f"apart, radii sum {_mm(R[a] + R[b])}) and no joint joins them; trim bar {end_id} or "
                       "join the two.", "bars-end-overlap")
        elif process_traits(d.net.process).nozzle:
            _fused(d, path, end_id, side_id, dd, pp, R[a] + R[b])
        else:
            fix = (f"if they should meet, split bar {side_id} with a node there and join them; otherwise "
                   f"shorten or move bar {end_id}" if d.net.nodes else f"shorten or move bar {end_id}")
            d.out.error(path, f"the end of bar {end_id} sticks {_mm(R[side_bar] - dd)} into bar {side_id} "
                        f"(axes {_mm(dd)} apart) and no joint joins them; {fix}.", "bars-penetrate")
    elif process_traits(d.net.process).nozzle:
        _fused(d, path, ia, ib, dd, pp, R[a] + R[b])
    else:
        d.out.error(path, f"bars {ia} and {ib} cross through each other: their axes are {_mm(dd)} apart, "
                    f"less than the sum of their radii ({_mm(R[a] + R[b])}), and no joint joins them; move "
                    "one so they clear or just touch.", "bars-penetrate")


def _fused(d: DesignView, path: str, ia: int, ib: int, dd: float, pp: float, diameter: float) -> None:
    """Extrusion elements ia, ib (ids) with no shared node whose axes pass dd (m) apart, closer than
    ``diameter`` (the sum of their radii): the printed filaments fuse there (a warning)."""
    d.out.warn(path, f"elements {ia} and {ib} pass {_mm(dd)} apart without a shared node, closer than the "
               f"filament diameter ({_mm(diameter)}; overlap {_mm(pp)}): printed, they fuse at the crossing (the "
               "planner lets the nozzle tip touch the crossed element there); add a node there if they should "
               "be joined, move one apart if they should not touch.",
               "filaments-fuse")


def _end_node(bar: Any, s: float) -> Optional[int]:
    """The node id at the end of ``bar`` nearer to axis parameter s, if the bar names nodes."""
    if bar.nodes is None:
        return None
    return int(bar.nodes[0] if s < 0.5 else bar.nodes[1])
