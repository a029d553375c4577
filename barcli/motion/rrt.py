"""RRT-Connect in joint space over plain callables (OMPL 2.x); the only barcli module importing ompl.

``plan_joint_path`` knows nothing about robots or PyBullet: state validity and motion validity are
callables, as in pybullet_planning. A failed query returns ``None`` (with the reason in ``stats``),
never raises. Seeding: OMPL's global seed generator is re-seeded before every query, and the search effort is
counted in iterations, so the same query with the same seed gives the same path.
"""

from __future__ import annotations

import time
from typing import Callable, Optional, Sequence

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

StateFn = Callable[[np.ndarray], bool]
SegmentFn = Callable[[np.ndarray, np.ndarray], bool]

ou.setLogLevel(ou.LOG_ERROR)
ITERATIONS_PER_SECOND = 160  # RRT-Connect iterations granted per nominal second of budget (measured: ~150-180/s
                             # with the PyBullet checker on the IRB 4600 cell; toy spaces run far faster)
_SIMPLIFY_ROUNDS = 4  # vertex reduction + partial shortcut passes; fixed count keeps results deterministic


def _seed_ompl(seed: int) -> None:
    """Re-seed OMPL's RNG seed generator; OMPL logs an error on re-seeding, which is expected here."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)  # OMPL rejects 0
    finally:
        ou.setLogLevel(level)


class _MotionValidator(ob.MotionValidator):
    """OMPL motion validator delegating to ``segment_valid(q1, q2)`` (the collision layer's resolution),
    or, with ``interior``, to ``is_valid`` of each end not ``known`` valid and ``interior(q1, q2)``."""

    def __init__(self, si: ob.SpaceInformation, segment_valid: SegmentFn, dim: int,
                 interior: Optional[SegmentFn] = None, is_valid: Optional[StateFn] = None,
                 known: Optional[set] = None) -> None:
        super().__init__(si)
        self._segment_valid = segment_valid
        self._interior = interior
        self._is_valid = is_valid
        self._known = known
        self._dim = dim
        self.calls = 0

    def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL's name)
        self.calls += 1
        a, b = _to_array(s1, self._dim), _to_array(s2, self._dim)
        if self._interior is None:
            return bool(self._segment_valid(a, b))
        for q in (a, b):  # tree nodes are valid already; a new sample or an interpolated state may not be
            key = q.tobytes()
            if key not in self._known:
                if not self._is_valid(q):
                    return False
                self._known.add(key)
        return bool(self._interior(a, b))


def _to_array(state, dim: int) -> np.ndarray:
    return np.fromiter((state[i] for i in range(dim)), dtype=float, count=dim)


def _set_state(state, q: np.ndarray) -> None:
    for i, v in enumerate(q):
        state[i] = float(v)


def plan_joint_path(
    q_start: Sequence[float],
    q_goal: Sequence[float],
    is_valid: StateFn,
    segment_valid: SegmentFn,
    lower: Sequence[float],
    upper: Sequence[float],
    budget: float = 5.0,
    seed: int = 0,
    *,
    simplify: bool = True,
    range_: Optional[float] = None,
    via: Sequence[Sequence[Sequence[float]]] = (),
    stats: Optional[dict] = None,
    segment_interior: Optional[SegmentFn] = None,
    coarse_interior: Optional[SegmentFn] = None,
) -> Optional[list[np.ndarray]]:
    """A collision-free joint path from ``q_start`` to ``q_goal`` by RRT-Connect, or ``None``.

    ``is_valid(q)`` checks one configuration, ``segment_valid(q1, q2)`` the straight joint-space
    segment between two (both already valid); ``lower``/``upper`` bound the sampling (rad or m per
    joint). ``budget`` (nominal s, an iteration budget rather than a time limit) sets the search
    effort: ``ITERATIONS_PER_SECOND`` x ``budget`` RRT-Connect iterations, and nothing else: no
    wall-clock stop, so the same query gives the same answer on an idle and on a loaded machine
    (a wall-clock stop made ``--reproducible`` plans differ under load). The simplification
    (OMPL's PathSimplifier: vertex reduction and partial
    shortcutting, fixed step counts, so deterministic too) is not counted.
    ``range_`` is RRT-Connect's extension step (joint-space distance); None: OMPL's default.
    ``via``: candidate intermediate configuration lists tried (in order, within the limits) after
    the direct segment and before RRT-Connect, e.g. lifting over a structure; status ``via``.
    ``segment_interior(q1, q2)``: ``segment_valid`` without its two ends, for segments whose ends
    ``is_valid`` has passed already (the start, the goal, via configurations, tree nodes): each
    configuration is then checked once.
    ``coarse_interior(q1, q2)``: a cheaper, coarser ``segment_interior`` for the tree's edges (and the
    simplification): the path it finds is then checked segment by segment with ``segment_interior``
    (or ``segment_valid``), and if one fails, the tree search runs again with that (``coarse_rejected``
    in ``stats``). A query the coarse tree cannot solve fails: its edges pass at least as often.
    ``stats`` (if given) receives ``status``, ``time``, ``states_checked``, ``motions_checked``.
    The returned path starts at ``q_start`` and ends at ``q_goal`` exactly.
    """
    t0 = time.perf_counter()
    qs = np.asarray(q_start, dtype=float)
    qg = np.asarray(q_goal, dtype=float)
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    n = qs.size
    if not (qg.size == lo.size == hi.size == n):
        raise ValueError(f"dimension mismatch: start {qs.size}, goal {qg.size}, bounds {lo.size}/{hi.size}")
    if np.any(hi <= lo):
        raise ValueError("every upper bound must exceed its lower bound")
    out = stats if stats is not None else {}
    out.update(status="", time=0.0, states_checked=0, motions_checked=0)

    def finish(status: str, path: Optional[list[np.ndarray]]) -> Optional[list[np.ndarray]]:
        out["status"] = status
        out["time"] = time.perf_counter() - t0
        return path

    tol = 1e-9
    if np.any(qs < lo - tol) or np.any(qs > hi + tol):
        return finish("start outside joint limits", None)
    if np.any(qg < lo - tol) or np.any(qg > hi + tol):
        return finish("goal outside joint limits", None)
    if not is_valid(qs):
        return finish("start in collision", None)
    if not is_valid(qg):
        return finish("goal in collision", None)
    between = segment_interior or segment_valid  # the ends of these segments are valid already
    if _passes(qs, qg, coarse_interior, between):
        return finish("direct", [qs.copy(), qg.copy()])
    for mids in via:
        pts = [qs] + [np.asarray(m, dtype=float) for m in mids] + [qg]
        if any(np.any(m < lo - tol) or np.any(m > hi + tol) for m in pts[1:-1]):
            continue
        segments = list(zip(pts[:-1], pts[1:]))
        if all(is_valid(m) for m in pts[1:-1]) and all(coarse_interior is None or coarse_interior(a, b)
                                                       for a, b in segments) and all(between(a, b) for a, b in segments):
            return finish("via", [m.copy() for m in pts])

    tree = segment_interior if coarse_interior is None else coarse_interior
    states, status = _tree_search(qs, qg, lo, hi, is_valid, segment_valid, tree, budget, seed, simplify, range_, out)
    if states is not None and coarse_interior is not None:
        if not all(between(a, b) for a, b in zip(states[:-1], states[1:])):
            # the coarse tree's path grazes between its samples: search again at the full spacing
            out["coarse_rejected"] = True
            counts = (out["states_checked"], out["motions_checked"], out["iterations"])
            states, status = _tree_search(qs, qg, lo, hi, is_valid, segment_valid, segment_interior, budget, seed,
                                          simplify, range_, out)
            out["states_checked"] += counts[0]
            out["motions_checked"] += counts[1]
            out["iterations"] += counts[2]
    if states is None:
        return finish(status, None)
    states[0], states[-1] = qs.copy(), qg.copy()
    return finish("solved", states)


def _passes(a: np.ndarray, b: np.ndarray, coarse: Optional[SegmentFn], full: SegmentFn) -> bool:
    """``full(a, b)``, asked only once the cheaper ``coarse(a, b)`` (if any) has passed."""
    return (coarse is None or coarse(a, b)) and full(a, b)


def _tree_search(qs: np.ndarray, qg: np.ndarray, lo: np.ndarray, hi: np.ndarray, is_valid: StateFn,
                 segment_valid: SegmentFn, segment_interior: Optional[SegmentFn], budget: float, seed: int,
                 simplify: bool, range_: Optional[float], out: dict) -> tuple[Optional[list[np.ndarray]], str]:
    """One seeded RRT-Connect search (and simplification) between two valid configurations: its path
    (None on failure) and status; ``out`` gets the counts of states, motions and iterations."""
    n = qs.size
    _seed_ompl(seed)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(min(lo[i], qs[i], qg[i])))
        bounds.setHigh(i, float(max(hi[i], qs[i], qg[i])))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    n_states = [0]
    known = {qs.tobytes(), qg.tobytes()}  # configurations is_valid has passed

    def state_ok(state) -> bool:
        n_states[0] += 1
        q = _to_array(state, n)
        ok = bool(is_valid(q))
        if ok and segment_interior is not None:
            known.add(q.tobytes())
        return ok

    si.setStateValidityChecker(state_ok)
    mv = _MotionValidator(si, segment_valid, n, segment_interior, is_valid, known)
    si.setMotionValidator(mv)
    si.setup()
    start, goal = space.allocState(), space.allocState()
    _set_state(start, qs)
    _set_state(goal, qg)
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(start, goal)
    planner = og.RRTConnect(si)
    if range_ is not None:
        planner.setRange(float(range_))
    planner.setProblemDefinition(pdef)
    planner.setup()
    # deterministic effort: planner iterations from the budget, never the wall clock
    max_iterations = max(1, int(float(budget) * ITERATIONS_PER_SECOND))
    iterations = [0]

    def stop() -> bool:
        iterations[0] += 1
        return iterations[0] > max_iterations

    ptc = ob.PlannerTerminationCondition(stop)
    status = planner.solve(ptc)
    try:
        if not pdef.hasExactSolution():
            return None, f"no path within {budget:g} s ({max_iterations} iterations, {status.asString()})"
        path = pdef.getSolutionPath()
        if simplify:
            ps = og.PathSimplifier(si)
            for _ in range(_SIMPLIFY_ROUNDS):
                changed = ps.reduceVertices(path)
                changed = ps.partialShortcutPath(path) or changed
                if not changed:
                    break
            ps.reduceVertices(path, path.getStateCount() * 4)
        states = [_to_array(s, n) for s in path.getStates()]
    finally:
        out["states_checked"] = n_states[0]
        out["motions_checked"] = mv.calls
        out["iterations"] = iterations[0]
        del mv, planner, pdef, si, ptc
    return states, "solved"
