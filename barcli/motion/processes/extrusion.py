"""Extrusion (spatial extrusion of a frame, Huang et al. / Garrett et al.): per element one linear print.

Skeleton: transit -> extrude. A candidate is a nozzle orientation (in a cone away from the built
structure) and a direction along the element: linear approach to the start node along the nozzle
axis, the extrusion at constant orientation, linear retreat from the end node. Needs an extruder.

All three phases are ``nozzle`` phases of the contact rule (``barcli.collision.contact``): only the
cell's nozzle tip may touch the element being printed (the part printed so far stands) and the
elements meeting at its current node; every other part of the tool and robot keeps ``clearance``
from every element, the one just printed included, during the print and the retreat.
"""

from __future__ import annotations

from typing import Generator, Optional

import numpy as np

from ...collision import Contact
from ..cartesian import linear_poses
from ..context import ProcessContext
from ..element_plan import Candidate, choice_key
from ..extrude import extrusion_poses
from ..motions import Motion
from ..tally import Tally
from ..templates import ActionTemplate, Phase
from .registry import Process, register_process

MAX_ORIENTATIONS = 64  # extrusion nozzle orientations tried per element
EXTRUDE_STEP = 0.005  # m, at most, between waypoints along the element

EXTRUDE = ActionTemplate("extrude", tool_on=True, parameters=("direction", "tool_axis", "tool_yaw"),
                         phases=(Phase("approach", tool_on=False, contact="nozzle"),
                                 Phase("extrude", speed_cap="extrusion_speed", tool_on=True, builds=True,
                                       traces=True, contact="nozzle"),
                                 Phase("retreat", tool_on=False, contact="nozzle")))


def candidates(ctx: ProcessContext, element: int, built: frozenset, full_motion: bool, rejected: set
               ) -> Generator[Candidate, None, str]:
    """Extrusion candidates: nozzle orientations (most clearance first) x both directions.

    A candidate found to fail whatever is built (``_doomed``: every IK solution of its start pose
    breaks the rule by itself, robot self-collision, an obstacle, the floor, or its Cartesian path has
    no IK) is remembered in ``ctx.memo`` by element, choice and placement and skipped with the same
    reason later, without showing the scene: an element all of whose candidates are doomed fails
    at once.
    """
    req = ctx.request
    bar = ctx.network.bar(element)
    if bar.nodes is None:
        ends = [((bar.axis.start, bar.axis.end), (0, 1)), ((bar.axis.end, bar.axis.start), (1, 0))]
    else:
        a, b = bar.nodes
        ends = [((bar.axis.start, bar.axis.end), (a, b)), ((bar.axis.end, bar.axis.start), (b, a))]
    nozzle = Contact("nozzle", element)
    check = ctx.checker(built, contact=nozzle)
    reach = ctx.reach
    doomed: dict = ctx.memo.setdefault(DOOMED, {})
    tally = Tally()
    for o in ctx.samplers.orientations(element, built, ctx.cell.floor_z)[:MAX_ORIENTATIONS]:
        R = None
        lift = np.asarray(o.away) * req.approach_distance
        for (p_from, p_to), direction in ends:
            key = choice_key(direction, o.away, (o.yaw,))
            if key in rejected:
                continue
            C = ctx.placed(element, built, direction[0] if bar.nodes is not None else None)  # from the start node
            memo_key = (element, key, np.round(C, 12).tobytes(), full_motion)
            why = doomed.get(memo_key)
            if why:
                tally.add(why)
                continue
            if R is None:
                R = o.rotation()
            path = extrusion_poses(C[:3, :3] @ np.asarray(p_from, float) + C[:3, 3],
                                   C[:3, :3] @ np.asarray(p_to, float) + C[:3, 3], R, min(ctx.linear_step, EXTRUDE_STEP))
            pre = linear_poses(path[0], lift, ctx.linear_step)  # start -> above the start
            post = linear_poses(path[-1], np.asarray(o.away) * req.retreat_distance, ctx.linear_step)
            starts, why = reach.free_solutions(path[0], check, ignore=(), limit=1, what="nozzle pose at the start node")
            if not starts:
                tally.add(why)
                if memo_key not in doomed:
                    doomed[memo_key] = why if _doomed(ctx, check, path, pre, post, full_motion, None) else ""
                continue
            q0 = starts[0]
            ext, app, ret, why = _configurations(reach, path, pre, post, q0, full_motion)
            if ext is None:
                tally.add(why)
                if memo_key not in doomed:
                    doomed[memo_key] = why if _doomed(ctx, check, path, pre, post, full_motion, q0) else ""
                continue
            params = {"tool_axis": [float(v) for v in -np.asarray(o.away)], "tool_yaw": float(o.yaw),
                      "orientation_index": o.index, "choice": key}
            printing = Contact("nozzle", element, printing_from=tuple(float(v) for v in path[0][:3, 3]))
            motions = [Motion("extrude", "approach", app, tool_on=False, contact=nozzle,
                              parameters={"distance": req.approach_distance}),
                       Motion("extrude", "extrude", ext, tool_on=True, contact=printing, parameters=dict(params)),
                       Motion("extrude", "retreat", ret, tool_on=False, extra_obstacles=(element,), contact=nozzle,
                              parameters={"distance": req.retreat_distance})]
            why = _first_failure(ctx, motions, element, built, full_motion)
            if why:
                tally.add(f"{why}")
                if memo_key not in doomed and any(check.fixed(q, ask=False) for q in app + ext + ret):
                    doomed[memo_key] = why if _doomed(ctx, check, path, pre, post, full_motion, q0) else ""
                continue
            yield Candidate(motions, direction=direction, parameters=params)
    return tally.summary("nozzle orientations and directions")


DOOMED = "extrusion: candidates failing whatever is built"  # ctx.memo key


def _configurations(reach, path: list, pre: list, post: list, q0: np.ndarray, full_motion: bool) -> tuple:
    """(extrusion, approach, retreat configurations, "") from ``q0`` at the start node, on one IK branch
    (only the ends without ``full_motion``), or (None, None, None, why): IK alone, no collision checks."""
    if full_motion:
        ext, why = reach.follow(path, q0)
        app = ret = None
        if ext is not None:
            app, why = reach.follow(pre, q0)
        if app is not None:
            ret, why = reach.follow(post, ext[-1])
        if ret is None:
            return None, None, None, why
        return ext, app[::-1], ret, ""
    q1 = reach.near(path[-1], q0)
    qa = reach.near(pre[-1], q0)
    qr = reach.near(post[-1], q1) if q1 is not None else None
    if q1 is None or qa is None or qr is None:
        return None, None, None, "no IK at an end pose"
    return [q0, q1], [qa, q0], [q1, qr], ""


def _doomed(ctx: ProcessContext, check, path: list, pre: list, post: list, full_motion: bool,
            failed: Optional[np.ndarray]) -> bool:
    """Does the candidate fail in every partial structure? Whatever is built, the generator starts from
    the first IK solution of the start pose that is free there; the candidate fails everywhere when each
    solution breaks the rule by itself at the start (``SceneChecker.fixed``), or has no IK along one of
    its Cartesian paths, or one of their configurations breaks the rule by itself (every
    configuration of every phase is a ``nozzle`` one). ``failed``: a solution already known so."""
    for q in ctx.reach.ordered_solutions(path[0]):
        if failed is not None and q is failed:
            continue
        if check.fixed(q):
            continue
        ext, app, ret, _ = _configurations(ctx.reach, path, pre, post, q, full_motion)
        if ext is None or any(check.fixed(c) for c in app + ext + ret):
            continue
        return False
    return True


def _first_failure(ctx: ProcessContext, motions: list[Motion], element: int, built: frozenset,
                   full_motion: bool) -> str:
    """Why a candidate's motions are not free ("" if they are), the cheap tests first: per scene (the
    partial structure, then with the element just printed standing too) every configuration, then
    the segments, then (full motion) the fine re-check, the scene shown last first."""
    col = ctx.collision
    scenes = [[m for m in motions if not m.extra_obstacles], [m for m in motions if m.extra_obstacles]]
    for group in scenes:
        for m in group:
            why = col.check_motion(m, element, None, built, endpoints_only=True)
            if why:
                return why
        if full_motion:
            for m in group:
                why = col.check_motion(m, element, None, built, segments_only=True)
                if why:
                    return why
    if full_motion:
        for m in scenes[1] + scenes[0]:
            why = col.verify_motion(m, element, None, built)
            if why:
                return f"fine re-check: {why}"
    return ""


EXTRUSION = register_process(Process("extrusion", ("transit", "extrude"), "extruder", candidates,
                                     templates=(EXTRUDE,)))
