"""Heuristics that order candidate removals in the backward search (lower h: removed first), in a registry.

A heuristic is made once per search by its factory from a ``HeuristicContext`` and is then a
function ``h(candidate, state)`` of the element about to be removed and the partial structure
it is removed from (``state - {candidate}`` stays built), so it may depend on the search state.

- ``z``: EuclideanDist of the paper: elements farther from the ground are removed first
  (built last), h(e) = -z of the element's axis midpoint.
- ``stiffplan``: a stiffness-only construction sequence S is precomputed by a greedy forward
  search (each step adds the connected element that keeps the partial structure stiffest);
  h(e) = -index of e in S, so S's last elements are removed first. Where the structural model
  can estimate every addition of a step from one factorisation (``StructuralModel.additions``),
  only the candidates within a relative window of the best estimate are solved in full, which
  decide the step by the same bits as solving every candidate in full does.
- ``dijkstra``: state-dependent, after the online Dijkstra priority of Garrett, Huang, Lozano-Perez &
  Mueller, *Scalable and probabilistically complete planning for robotic spatial extrusion* (RSS
  2020): h(e, P) = -(graph distance of e from the ground through the partial structure P), the
  distance summed over the contact graph's edges between bar midpoints (m), recomputed per state;
  the element farthest from the ground along what still stands is removed first, so what remains
  stays connected to its supports by short paths.
- ``random``: a seeded random permutation, for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Optional, Sequence

import numpy as np

from ..model import BarNetwork
from ..model.names import HEURISTIC_NAMES

# check(P) -> (feasible, max_displacement_m)
StructureCheck = Callable[[frozenset], tuple[bool, float]]
# additions(P, candidates) -> {e: estimated max displacement (m) of P + e, None: undecided}, or None
AdditionsEstimate = Callable[[frozenset, Sequence[int]], Optional[dict[int, Optional[float]]]]
#: candidates whose estimate is within this relative window of the best full result are solved in full
WINDOW = 1e-9
#: ... and the window is at least this many times the largest relative difference of an estimate from
#: its full solve seen so far in the sequence (1e-13 on extrusion frames, up to 1e-6 on the arches)
WINDOW_SAFETY = 100.0
#: h(candidate, state): lower is removed first (built later)
Heuristic = Callable[[int, frozenset], float]


@dataclass(frozen=True)
class HeuristicContext:
    """What a heuristic factory may use: the design, a stiffness check of partial structures, the
    request's seed, the elements to plan, a progress callback ``(k, n)`` for long set-ups, and
    estimates of one-element additions to a partial structure (``StructureChecker.additions``)."""

    network: BarNetwork
    stiffness: StructureCheck
    seed: int = 0
    elements: Optional[frozenset] = None
    progress: Optional[Callable[[int, int], None]] = None
    additions: Optional[AdditionsEstimate] = None


HeuristicFactory = Callable[[HeuristicContext], Heuristic]
HEURISTICS: dict[str, HeuristicFactory] = {}


def register_heuristic(name: str, factory: HeuristicFactory) -> HeuristicFactory:
    """Add (or replace) a heuristic; ``factory(ctx)`` returns ``h(candidate, state) -> float``. Its name
    becomes one a plan request may use (``barcli.model.names``)."""
    HEURISTICS[name] = factory
    HEURISTIC_NAMES.register(name)
    return factory


def make_heuristic(name: str, ctx: HeuristicContext) -> Heuristic:
    """The registered heuristic ``name`` for one search; ValueError naming the known ones otherwise."""
    if name not in HEURISTICS:
        raise ValueError(f"unknown heuristic {name!r} ({', '.join(HEURISTICS)})")
    return HEURISTICS[name](ctx)


def by_table(table: dict[int, float]) -> Heuristic:
    """A state-independent heuristic from a table of h per element (0 for elements not in it)."""
    return lambda e, state: table.get(e, 0.0)


def z_heuristic(network: BarNetwork) -> dict[int, float]:
    """h(e) = -(midpoint height of e), metres."""
    return {b.id: -float(b.axis.midpoint[2]) for b in network.bars}


class GroundDistance:
    """Graph distance (m) of every element of a partial structure from the ground through that structure:
    shortest paths over the contact graph (edges between joined bars, weighted by the distance of their
    axis midpoints), from the grounded bars (distance 0). Elements it does not reach get inf. The last
    state asked is cached (the search asks for every candidate of one state in a row)."""

    def __init__(self, network: BarNetwork) -> None:
        import scipy.sparse as sp

        self.ids = [b.id for b in network.bars]
        self.index = {b: i for i, b in enumerate(self.ids)}
        mid = np.array([b.axis.midpoint for b in network.bars], dtype=float)
        rows, cols = [], []
        for a, nbs in network.neighbours().items():
            for b in nbs:
                rows.append(self.index[a])
                cols.append(self.index[b])
        w = np.linalg.norm(mid[rows] - mid[cols], axis=1) if rows else np.zeros(0)
        w = np.maximum(w, 1e-9)                  # csgraph reads an explicit 0 as "no edge"
        n = len(self.ids)
        self.graph = sp.csr_matrix((w, (rows, cols)), shape=(n, n))
        self.grounded = np.array(sorted(self.index[b] for b in network.grounded_bar_ids() if b in self.index),
                                 dtype=np.int64)
        self._last: tuple[Optional[frozenset], dict[int, float]] = (None, {})

    def __call__(self, state: frozenset) -> dict[int, float]:
        """Element id -> distance (m) from the ground through ``state``."""
        if self._last[0] == state:
            return self._last[1]
        from scipy.sparse.csgraph import dijkstra

        idx = np.array(sorted(self.index[e] for e in state), dtype=np.int64)
        sub = self.graph[idx][:, idx]
        src = np.nonzero(np.isin(idx, self.grounded))[0]
        if len(src):
            d = dijkstra(sub, directed=False, indices=src, min_only=True)
        else:
            d = np.full(len(idx), np.inf)
        out = {self.ids[int(i)]: float(v) for i, v in zip(idx, d)}
        self._last = (state, out)
        return out


def dijkstra_heuristic(network: BarNetwork) -> Heuristic:
    """h(e, P) = -(ground distance of e through P), m: the farthest element is removed first."""
    dist = GroundDistance(network)
    return lambda e, state: -dist(state).get(e, np.inf)


def random_heuristic(network: BarNetwork, seed: int) -> dict[int, float]:
    rng = np.random.default_rng(seed)
    ids = [b.id for b in network.bars]
    perm = rng.permutation(len(ids))
    return {ids[i]: float(perm[i]) for i in range(len(ids))}


def stiffness_sequence(network: BarNetwork, check: StructureCheck, elements: Optional[Iterable[int]] = None,
                       progress: Optional[Callable[[int, int], None]] = None,
                       additions: Optional[AdditionsEstimate] = None) -> list[int]:
    """Greedy forward stiffness-only sequence: at each step add the element, joined to what is built
    (or grounded), whose addition gives the smallest max deformation; infeasible additions last.

    Ties break on lower midpoint height, then on id, so the result is deterministic. With
    ``additions`` the step's candidates are estimated at once and only those that may be the best
    are checked (``check``): the same sequence as checking every candidate, far fewer checks.
    """
    todo = set(network.bar_ids if elements is None else elements)
    neighbours = network.neighbours()
    grounded = network.grounded_bar_ids()
    zmid = {b.id: float(b.axis.midpoint[2]) for b in network.bars}
    built: set[int] = set()
    seq: list[int] = []
    total = len(todo)
    seen = 0.0       # largest relative difference of an estimate from its check so far

    def key_of(e: int) -> tuple:
        ok, disp = check(frozenset(built | {e}))
        return (0 if ok else 1, disp if np.isfinite(disp) else np.inf, zmid[e], e)

    while todo:
        frontier = sorted(e for e in todo if e in grounded or neighbours[e] & built) or sorted(todo)
        est = additions(frozenset(built), frontier) if additions is not None else None
        if est is None:
            best_key = min(key_of(e) for e in frontier)
        else:
            best_key, seen = _best_by_estimates(frontier, est, key_of, seen)
        best = best_key[3]
        seq.append(best)
        built.add(best)
        todo.discard(best)
        if progress:
            progress(len(seq), total)
    return seq


def _best_by_estimates(frontier: list[int], est: dict, key_of: Callable[[int], tuple],
                       seen: float) -> tuple[tuple, float]:
    """The smallest check key of a step, checking the undecided candidates and those whose estimate
    lies within the window of the best check so far (in the estimates' order); and ``seen`` updated.

    A candidate left out has an estimate above (1 + w) times a checked feasible displacement, so
    its own check could only beat that one if its estimate were off by more than w, and w is
    WINDOW_SAFETY times the largest difference seen. An estimate of a feasible addition that its
    check finds infeasible voids the step's estimates: every candidate is checked.
    """
    keys = {e: key_of(e) for e in frontier if est.get(e) is None}
    ranked = sorted((est[e], e) for e in frontier if est.get(e) is not None)
    best = min(keys.values()) if keys else None
    for d, e in ranked:
        w = max(WINDOW, WINDOW_SAFETY * seen)
        if best is not None and best[0] == 0 and d > best[1] * (1.0 + w):
            break
        k = key_of(e)
        keys[e] = k
        if k[0] == 1:
            keys.update({x: key_of(x) for x in frontier if x not in keys})
            return min(keys.values()), seen
        if k[1] > 0.0:
            seen = max(seen, abs(d - k[1]) / k[1])
        best = k if best is None or k < best else best
    return best, seen


def stiffplan_heuristic(sequence: list[int]) -> dict[int, float]:
    """h(e) = -index of e in the stiffness-only sequence."""
    return {e: -float(i) for i, e in enumerate(sequence)}


register_heuristic("stiffplan", lambda ctx: by_table(stiffplan_heuristic(
    stiffness_sequence(ctx.network, ctx.stiffness, ctx.elements, ctx.progress, ctx.additions))))
register_heuristic("z", lambda ctx: by_table(z_heuristic(ctx.network)))
register_heuristic("random", lambda ctx: by_table(random_heuristic(ctx.network, ctx.seed)))
register_heuristic("dijkstra", lambda ctx: dijkstra_heuristic(ctx.network))
