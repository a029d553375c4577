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

from typing import Generator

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
    """Extrusion candidates: nozzle orientations (most clearance first) x both directions."""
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
    tally = Tally()
    for o in ctx.samplers.orientations(element, built, ctx.cell.floor_z)[:MAX_ORIENTATIONS]:
        R = o.rotation()
        lift = np.asarray(o.away) * req.approach_distance
        for (p_from, p_to), direction in ends:
            key = choice_key(direction, o.away, (o.yaw,))
            if key in rejected:
                continue
            C = ctx.placed(element, built, direction[0] if bar.nodes is not None else None)  # from the start node
            path = extrusion_poses(C[:3, :3] @ np.asarray(p_from, float) + C[:3, 3],
                                   C[:3, :3] @ np.asarray(p_to, float) + C[:3, 3], R, min(ctx.linear_step, EXTRUDE_STEP))
            starts, why = reach.free_solutions(path[0], check, ignore=(), limit=1, what="nozzle pose at the start node")
            if not starts:
                tally.add(why)
                continue
            q0 = starts[0]
            pre = linear_poses(path[0], lift, ctx.linear_step)  # start -> above the start
            post = linear_poses(path[-1], np.asarray(o.away) * req.retreat_distance, ctx.linear_step)
            if full_motion:
                ext, why = reach.follow(path, q0)
                app = ret = None
                if ext is not None:
                    app, why = reach.follow(pre, q0)
                if app is not None:
                    ret, why = reach.follow(post, ext[-1])
                if ret is None:
                    tally.add(why)
                    continue
                app = app[::-1]
            else:
                q1 = reach.near(path[-1], q0)
                qa = reach.near(pre[-1], q0)
                qr = reach.near(post[-1], q1) if q1 is not None else None
                if q1 is None or qa is None or qr is None:
                    tally.add("no IK at an end pose")
                    continue
                ext, app, ret = [q0, q1], [qa, q0], [q1, qr]
            params = {"tool_axis": [float(v) for v in -np.asarray(o.away)], "tool_yaw": float(o.yaw),
                      "orientation_index": o.index, "choice": key}
            printing = Contact("nozzle", element, printing_from=tuple(float(v) for v in path[0][:3, 3]))
            motions = [Motion("extrude", "approach", app, tool_on=False, contact=nozzle,
                              parameters={"distance": req.approach_distance}),
                       Motion("extrude", "extrude", ext, tool_on=True, contact=printing, parameters=dict(params)),
                       Motion("extrude", "retreat", ret, tool_on=False, extra_obstacles=(element,), contact=nozzle,
                              parameters={"distance": req.retreat_distance})]
            why = ""
            for m in motions:
                why = ctx.collision.check_motion(m, element, None, built, endpoints_only=not full_motion)
                if why:
                    break
            if not why and full_motion:
                for m in motions:
                    why = ctx.collision.verify_motion(m, element, None, built)
                    if why:
                        why = f"fine re-check: {why}"
                        break
            if why:
                tally.add(f"{why}")
                continue
            yield Candidate(motions, direction=direction, parameters=params)
    return tally.summary("nozzle orientations and directions")


EXTRUSION = register_process(Process("extrusion", ("transit", "extrude"), "extruder", candidates,
                                     templates=(EXTRUDE,)))
