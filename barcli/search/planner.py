"""The sequence-and-motion planner: backward search, then transit/transfer, into a Plan document.

``find_construction`` ties the layers together through two typed interfaces: a structural model
(``StructureModel``) and, when robot motion is wanted, ``barcli.motion.Constructability``;
``plan_construction`` writes what it found as a Plan.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..model import BarNetwork, FailureReport, Plan, PlanRequest, Statistics, Step
from ..model.neighbours import point_pairs_within
from ..motion.constructability import Constructability
from .heuristics import HeuristicContext, make_heuristic
from .regression import RegressionSearch, SearchOutcome
from .structure import StructureChecker, StructureModel

MAX_CONNECTION_RETRIES = 50
# an element that could not be built is retried first only once a bar this close (m) was removed
NEAR_DISTANCE = 0.25
NEAR_CHUNK = 20_000  # element pairs compared per numpy pass in near_elements (81 sample pairs each)
# the clock the request's time limit is read on while joining motions (the search keeps its own)
clock: Callable[[], float] = time.perf_counter


@dataclass
class Progress:
    """What a progress display shows."""

    phase: str
    placed: int
    total: int
    states_expanded: int
    backtracks: int
    elapsed: float


@dataclass
class Construction:
    """What the search found: the outcome (sequence, element plans), the actions per step when the
    motions were joined, and the figures of the run (seconds, counts)."""

    outcome: SearchOutcome
    actions_per_step: Optional[list]
    checker: StructureChecker
    search: RegressionSearch
    elements: frozenset
    time_heuristic: float
    time_connections: float
    connection_retries: int
    started: float


def near_elements(network: BarNetwork, distance: float) -> dict[int, frozenset]:
    """For each bar, the bars whose axes pass within ``distance`` (m) of its axis: those with a pair of
    axis samples (9 per axis) within ``distance`` + the sample spacing (so no closer pair is missed).

    Element pairs whose midpoints are close enough are found by a k-d tree, their 81 sample pairs
    compared in numpy chunks: no Python loop over sample pairs, which grew with the square of
    the structure's size (6.5 M for a 400-element tower at 0.25 m).
    """
    ends = network.endpoints()
    ids = [b.id for b in network.bars]
    n_s = 9
    t = np.linspace(0.0, 1.0, n_s)[None, :, None]
    samples = ends[:, :1, :] * (1 - t) + ends[:, 1:, :] * t  # (n, n_s, 3)
    lengths = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)
    spacing = float(np.max(lengths)) / (n_s - 1)
    r = distance + spacing  # closest points lie within spacing/2 of a sample each
    # every sample lies within half its bar's length of the bar's midpoint: a superset of the pairs
    pairs = point_pairs_within(ends.mean(axis=1), r + float(np.max(lengths)))
    close = np.zeros(len(pairs), dtype=bool)
    for k in range(0, len(pairs), NEAR_CHUNK):
        pk = pairs[k:k + NEAR_CHUNK]
        d = samples[pk[:, 0]][:, :, None, :] - samples[pk[:, 1]][:, None, :, :]
        close[k:k + NEAR_CHUNK] = ((d * d).sum(axis=-1) <= r * r).any(axis=(1, 2))
    near: dict[int, set] = {i: set() for i in ids}
    for a, b in pairs[close].tolist():
        near[ids[a]].add(ids[b])
        near[ids[b]].add(ids[a])
    return {i: frozenset(v) for i, v in near.items()}


def find_construction(network: BarNetwork, request: PlanRequest, structure: StructureModel,
                      motion: Optional[Constructability] = None,
                      progress: Optional[Callable[[Progress], None]] = None,
                      should_stop: Optional[Callable[[], bool]] = None) -> Construction:
    """Search a construction sequence (and join its robot motions when ``motion`` is given and
    ``request.motion``); a failed connection forbids that step and the search goes on."""
    t_start = time.perf_counter()
    elements = frozenset(request.elements if request.elements is not None else network.bar_ids)
    checker = StructureChecker(structure, request.tolerance)
    conflicts = motion.contact_conflicts() if motion is not None else {}
    pairs = {e: why for e, why in conflicts.items() if e in elements}
    if pairs:  # no order can place these: say so before any search
        search = RegressionSearch(elements, checker.verdict, lambda e, b: None, lambda c, s: 0.0)
        attempts = {e: 1 for e in pairs}
        outcome = SearchOutcome(False, [], {}, "contact rule", [], attempts, {}, [])
        return Construction(outcome, None, checker, search, elements, 0.0, 0.0, 0, t_start)
    t0 = time.perf_counter()

    def stiffplan_tick(k: int, n: int) -> None:
        if progress:
            progress(Progress("stiffplan", k, n, 0, 0, time.perf_counter() - t0))

    h = make_heuristic(request.heuristic, HeuristicContext(network, checker.stiffness_only, request.seed, elements,
                                                           stiffplan_tick, checker.additions))
    t_heuristic = time.perf_counter() - t0
    full_motion = bool(request.motion)

    def plan_element(e: int, built: frozenset):
        if motion is None:
            return True
        ep = motion.plan_element(e, built, full_motion=full_motion)
        if ep is not None and full_motion and not motion.connect_home(ep, built):
            return None  # rejected: its choice is not offered again for this element
        return ep

    def tick(search: RegressionSearch) -> None:
        if progress:
            progress(Progress("search", len(elements) - len(search.deepest), len(elements),
                              search.stats.states_expanded, search.stats.backtracks, time.perf_counter() - t_start))

    search = RegressionSearch(elements, checker.verdict, plan_element, h, near=near_elements(network, NEAR_DISTANCE)
                              if motion is not None else None,
                              time_limit=max(0.0, request.time_limit - (time.perf_counter() - t_start)),
                              max_backtracks=request.max_backtracks, progress=tick, should_stop=should_stop)
    outcome = search.run()
    actions_per_step: Optional[list] = None
    t_conn = 0.0
    retries = 0
    deadline = t_start + request.time_limit
    out_of_time = False

    def stop_connections() -> bool:
        """The caller's stop, or the request's time limit run out (the search's own limit ends at the same time)."""
        nonlocal out_of_time
        if should_stop is not None and should_stop():
            return True
        out_of_time = out_of_time or clock() > deadline
        return out_of_time

    if outcome.found and motion is not None and full_motion:
        while True:
            t0 = time.perf_counter()
            if progress:
                progress(Progress("motion", len(elements), len(elements), search.stats.states_expanded,
                                  search.stats.backtracks, time.perf_counter() - t_start))
            joined = motion.plan_connections(outcome.sequence, outcome.element_plans, stop_connections)
            t_conn += time.perf_counter() - t0
            if joined.actions is not None:
                actions_per_step = joined.actions
                break
            if joined.interrupted:
                # reported as the search reports them: the user's stop, or the time limit
                outcome = SearchOutcome(False, [], {}, "time limit" if out_of_time else "interrupted",
                                        outcome.removal_order,
                                        outcome.element_attempts, outcome.element_successes, outcome.infeasible_states)
                break
            retries += 1
            if joined.failure is None or retries > MAX_CONNECTION_RETRIES:
                outcome = SearchOutcome(False, [], {}, "transit/transfer failed", outcome.removal_order,
                                        outcome.element_attempts, outcome.element_successes, outcome.infeasible_states)
                break
            # forward step k is removal n-1-k: forbid that removal and search on (the motion planner
            # has rejected the failed element plan, so it offers another one)
            n = len(outcome.removal_order)
            search.ban(outcome.removal_order, n - 1 - int(joined.failure.step))
            outcome = search.run()
            if not outcome.found:
                break
    return Construction(outcome, actions_per_step, checker, search, elements, t_heuristic, t_conn, retries, t_start)


def plan_construction(network: BarNetwork, request: PlanRequest, structure: StructureModel,
                      motion: Optional[Constructability] = None,
                      progress: Optional[Callable[[Progress], None]] = None,
                      should_stop: Optional[Callable[[], bool]] = None, design_name: str = "",
                      cell_name: str = "") -> Plan:
    """Find a construction sequence (and robot motions when ``motion`` is given) as a Plan.

    The plan's ``status`` is ``solved`` or, when no plan was found within the limits,
    ``failed``/``interrupted`` with a ``report`` of what blocked it.
    """
    c = find_construction(network, request, structure, motion, progress, should_stop)
    outcome, search, checker = c.outcome, c.search, c.checker
    full_motion = bool(request.motion)
    counts = motion.counters() if motion is not None else {}
    stats = Statistics(
        wall_time=time.perf_counter() - c.started,
        states_expanded=search.stats.states_expanded,
        backtracks=search.stats.backtracks,
        fea_checks=checker.checks,
        ik_calls=int(counts.get("ik_calls", 0)),
        motion_queries=int(counts.get("motion_queries", 0)),
        time_in={"heuristic": c.time_heuristic, "fea": checker.time, "element_primitives": search.stats.time_element,
                 "transit_transfer": c.time_connections},
        extra={"candidates_popped": search.stats.candidates_popped,
               "structure_rejections": search.stats.structure_rejections,
               "element_rejections": search.stats.element_rejections, "connection_retries": c.connection_retries,
               **({"deformed_structures": int(counts["deformed_structures"])} if "deformed_structures" in counts
                  else {})},
    )
    meta = {}
    if motion is not None:  # barcli check re-checks at half of these
        meta = {"collision_resolution": float(motion.resolution), "collision_angle_step": float(motion.angle_step)}
    plan = Plan(meta=meta, status="solved" if outcome.found else ("interrupted" if outcome.stop_reason == "interrupted"
                                                        else "failed"),
                design=design_name, cell=cell_name, process=request.process, tolerance=request.tolerance,
                clearance=request.clearance, insertion_length=request.insertion_length,
                contact_tolerance=request.contact_tolerance,
                heuristic=request.heuristic, seed=request.seed, motion=full_motion, statistics=stats,
                deformed_collision=bool(request.deformed_collision) if motion is not None else None,
                compensate_deflection=bool(request.compensate_deflection) if motion is not None else None)
    if not outcome.found:
        plan.report = failure_report(outcome, motion, c.elements)
        plan.sequence = list(reversed(outcome.deepest_removal_order))
        return plan
    sequence = outcome.sequence
    steps = []
    built: set[int] = set()
    for k, e in enumerate(sequence):
        built.add(e)
        r = checker.result(frozenset(built))
        ep = outcome.element_plans.get(e)
        if c.actions_per_step is not None:
            actions = list(c.actions_per_step[k])
        else:
            actions = list(ep.actions) if motion is not None and ep is not None else []
        # 12 significant digits: the last ones vary with BLAS summation order from run to run
        steps.append(Step(index=k, element=e, actions=actions,
                          max_deformation=float(f"{float(r.max_displacement):.12g}") if r.feasible else None,
                          max_deformation_node=int(r.node) if r.feasible and r.node is not None else None))
    plan.sequence = sequence
    plan.steps = steps
    return plan


def failure_report(outcome: SearchOutcome, motion: Optional[Constructability], elements: frozenset) -> FailureReport:
    """What a designer needs to fix the design: never-placeable elements, infeasible states, deepest sequence."""
    never = {}
    for e in sorted(elements):
        if outcome.element_attempts.get(e, 0) > 0 and outcome.element_successes.get(e, 0) == 0:
            why = motion.failure_reason(e) if motion is not None else ""
            never[str(e)] = why or "no feasible primitive found"
    reason = {"exhausted": "every construction order was tried and none is feasible",
              "time limit": "time limit reached before a plan was found",
              "backtrack limit": "backtrack limit reached before a plan was found",
              "interrupted": "interrupted by the user",
              "complete structure infeasible": "the complete structure itself exceeds the tolerance or is not "
                                               "supported",
              "transit/transfer failed": "sequence found but a transit/transfer motion failed",
              "contact rule": "the design puts bars that are not joined closer than the clearance: no order can "
                              "place the second of each pair (see unplaceable_elements)"}.get(
                  outcome.stop_reason, outcome.stop_reason)
    return FailureReport(reason=reason, unplaceable_elements=never, infeasible_states=outcome.infeasible_states,
                         deepest_sequence=list(reversed(outcome.deepest_removal_order)))
