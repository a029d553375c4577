"""Assembly (spatial bar assembly, Huang et al.): per element pick, transfer holding it, place.

Skeleton: transit -> pick -> transfer -> place. A candidate is a grasp (most promising first)
with a place-approach path: the held bar moves into its final pose along the approach path, the
gripper opens and retreats along its own -z; the pick uses the same grasp, at the pick station
(linear approach and retreat) or as a hand-over at home. Needs a gripper.

The place approach is two phases: ``approach`` keeps ``clearance`` to everything, the bars it is
joined to included, and ``insert`` is its last ``insertion_length`` of bar travel, where the held
bar may touch its joined bars at their joints (the contact rule, ``barcli.collision.contact``).
"""

from __future__ import annotations

from typing import Generator, Optional

import numpy as np

from ...collision import Contact
from ...model import bar_frame
from ..cartesian import linear_poses
from ..context import ProcessContext
from ..element_plan import Candidate, choice_key
from ..grasps import Grasp
from ..motions import Motion
from ..scene import Held
from ..tally import Tally, dominant
from ..templates import ActionTemplate, Phase
from .registry import Process, register_process

MAX_GRASPS = 64  # grasps tried per element before giving up
MAX_FINAL_CONFS = 3  # collision-free IK solutions at the final pose tried per grasp
MAX_APPROACHES = 24  # place-approach candidates tried per final configuration
ESCAPE_DISTANCES = (0.15, 0.3)  # m: how far a place-approach start must be able to move out (see can_escape)

PICK = ActionTemplate("pick", holding=True, tool_on=True,
                      parameters=("grasp", "pick_pose", "approach_distance", "retreat_distance"),
                      # handover: one configuration at home (the bar is handed over), a line of length 0
                      phases=(Phase("approach", tool_on=False), Phase("retreat", tool_on=True),
                              Phase("handover", tool_on=True)))
PLACE = ActionTemplate("place", holding=True, tool_on=True, parameters=("grasp", "approach_path", "retreat_distance"),
                       phases=(Phase("approach", tool_on=True),
                               Phase("insert", tool_on=True, may_touch=("joined bars",), builds=True, contact="insert"),
                               Phase("retreat", tool_on=False, may_touch=("element at release",),
                                     first_contact="release")))


def place_candidates(ctx: ProcessContext, element: int, built: frozenset, grasp: Grasp, full_motion: bool,
                     rejected: set) -> Generator[list[Motion], None, str]:
    """Place motions (approach of the held bar into its final pose, release, linear retreat), best first.

    Candidates whose approach start can move further out (``can_escape``) come first, the others
    after all of those.
    """
    req = ctx.request
    bar = ctx.network.bar(element)
    T_final = placed_pose(ctx, element, built)
    T_tcp = grasp.tcp_pose(T_final)
    half = 0.5 * bar.axis.length
    held = Held(element, grasp.T_tcp_bar)
    holding = ctx.checker(built, held)
    # the bars it is joined to may touch it at their joints: the insert phase's contact rule
    inserting = ctx.checker(built, held, Contact("insert", element))
    finals, why = ctx.reach.free_solutions(T_tcp, inserting, ignore=(), limit=MAX_FINAL_CONFS,
                                           what="grasp pose at the final bar pose")
    if not finals:
        return why
    approaches = place_approaches(ctx, element, built, T_final)
    retreat_poses = linear_poses(T_tcp, -T_tcp[:3, 2] * req.retreat_distance, ctx.linear_step)
    tally = Tally()
    stands = built | {element}
    boxed_in: list[list[Motion]] = []
    for q_final in finals:
        # retreat: the bar now stands; the gripper may touch it only where it lets go
        if full_motion:
            confs, why = ctx.reach.follow(retreat_poses, q_final, ctx.checker(stands))
        else:
            q_end = ctx.reach.near(retreat_poses[-1], q_final)
            confs, why = ([q_final, q_end], "") if q_end is not None else (None, "no IK at the retreat end")
        if confs is None:
            tally.add(f"retreat: {why}")
            continue
        retreat = Motion("place", "retreat", confs, held=False, tool_on=False, extra_obstacles=(element,),
                         first_contact=Contact("release", element), parameters={"distance": req.retreat_distance})
        why = ctx.collision.check_motion(retreat, element, grasp.T_tcp_bar, built, endpoints_only=not full_motion,
                                         segments_only=full_motion)
        if not why and full_motion:
            why = ctx.collision.verify_motion(retreat, element, grasp.T_tcp_bar, built)
        if why:
            tally.add(f"retreat: {why}")
            continue
        for ap in approaches[:MAX_APPROACHES]:
            if rejected and choice_key(grasp.index, ap.offset, ap.rotvec) in rejected:
                continue
            app_poses, ins_poses = ctx.samplers.approach_waypoints(ap, T_final, half, req.insertion_length,
                                                                   ctx.linear_step, ctx.angular_step)
            # cheap test first: the approach start on the same branch, IK + collision
            q_start = ctx.reach.near(grasp.tcp_pose(app_poses[0]), q_final)
            if q_start is None:
                tally.add("approach: no IK at the approach start")
                continue
            why = holding.reason(q_start)
            if why:
                tally.add(f"approach start: {why}")
                continue
            tcp_app = [grasp.tcp_pose(P) for P in app_poses]  # the TCP along both, once the start is free
            tcp_ins = [grasp.tcp_pose(P) for P in ins_poses]
            if full_motion:
                back, why = ctx.reach.follow(tcp_ins[::-1], q_final, inserting)
                back_a = None
                if back is not None:
                    # the insertion start also ends the approach (when it has more than that pose), where the
                    # clearance holds; its check below would refuse it after the whole approach: refused now
                    why = holding.reason(back[-1]) if len(tcp_app) > 1 else ""
                    if why:
                        tally.add(f"approach: {why} at the insertion start")
                        continue
                    back_a, why = ctx.reach.follow(tcp_app[::-1], back[-1], holding)
                confs_i = back[::-1] if back is not None else None
                confs = back_a[::-1] if back_a is not None else None
            else:
                q_mid = ctx.reach.near(tcp_ins[0], q_final)
                confs, confs_i = ([q_start, q_mid], [q_mid, q_final]) if q_mid is not None else (None, None)
                why = why or "no IK at the insertion start"
            if confs is None or confs_i is None:
                tally.add(f"approach: {why}")
                continue
            params = {"approach_index": ap.index, "offset": [float(v) for v in ap.offset],
                      "rotation_vector": [float(v) for v in ap.rotvec],
                      "choice": choice_key(grasp.index, ap.offset, ap.rotvec)}
            approach = Motion("place", "approach", confs, held=True, tool_on=True, parameters=params)
            insert = Motion("place", "insert", confs_i, held=True, tool_on=True,
                            contact=Contact("insert", element),
                            parameters={"insertion_length": req.insertion_length, "choice": params["choice"]})
            why = ""
            for m in (approach, insert):
                why = ctx.collision.check_motion(m, element, grasp.T_tcp_bar, built, endpoints_only=not full_motion,
                                                 segments_only=full_motion)
                if why:
                    why = f"{m.phase}: {why}"
                    break
            if why:
                tally.add(why)
                continue
            if full_motion:
                for m in (approach, insert):
                    why = ctx.collision.verify_motion(m, element, grasp.T_tcp_bar, built)
                    if why:
                        break
                if why:
                    tally.add(f"fine re-check: {why}")
                    continue
            # prefer plans the transfer can reach: the approach start has a way further out
            if not full_motion or can_escape(ctx, q_start, q_final, holding):
                yield [approach, insert, retreat]
            else:
                boxed_in.append([approach, insert, retreat])
    for motions in boxed_in:  # approach start boxed in (no free way further out or up): the last resort
        if motions[0].parameters["choice"] not in rejected:
            yield motions
    return tally.summary("place-approach/retreat candidates")


def placed_pose(ctx: ProcessContext, element: int, built: frozenset) -> np.ndarray:
    """The element's final bar pose onto ``built``: its design pose, or compensated (4x4, m)."""
    bar = ctx.network.bar(element)
    return ctx.placed(element, built) @ bar_frame(bar.axis.start, bar.axis.end)


def place_approaches(ctx: ProcessContext, element: int, built: frozenset, T_final: np.ndarray) -> list:
    """Place-approach paths into ``T_final`` (``placed_pose``), sampled against the built neighbours where
    they stand: on their displaced chords, grown, under ``deformed_collision`` (``ctx.standing``)."""
    standing = ctx.standing(built)
    return ctx.samplers.approaches(element, built, standing, T_final if standing is not None else None)


def can_escape(ctx: ProcessContext, q: np.ndarray, q_inner: np.ndarray, check) -> bool:
    """Can the TCP move on from ``q`` away from ``q_inner`` (continuing that line) or straight up,
    by each of ``ESCAPE_DISTANCES``, collision-free? A cheap sign that a transit/transfer can reach ``q``."""
    fk = ctx.reach.kin.fk
    d = fk(q)[:3, 3] - fk(q_inner)[:3, 3]
    dirs = [np.array([0.0, 0.0, 1.0])]
    if np.linalg.norm(d) > 1e-6:
        dirs.insert(0, d / np.linalg.norm(d))
    for u in dirs:
        ok = True
        for h in ESCAPE_DISTANCES:
            qs = ctx.reach.shifted(q, u * h)
            if qs is None or check.reason(qs):
                ok = False
                break
        if ok:
            return True
    return False


def plan_pick(ctx: ProcessContext, element: int, built: frozenset, grasp: Grasp, full_motion: bool
              ) -> tuple[Optional[list[Motion]], str]:
    """Pick at the pick station (linear approach, grasp, linear retreat), or hand-over at home.

    The bar waiting at the station is not an obstacle of the approach (the open gripper is made
    to straddle it); the station's surroundings are the cell's obstacles.
    """
    req = ctx.request
    check_motion, verify_motion = ctx.collision.check_motion, ctx.collision.verify_motion
    T = grasp.T_tcp_bar
    station = ctx.cell.pick_station
    if station is None:
        motion = Motion("pick", "handover", [ctx.home.copy()], held=True, tool_on=True)
        why = check_motion(motion, element, T, built)
        return ([motion], "") if not why else (None, f"hand-over at home: {why}")
    T_tcp = grasp.tcp_pose(station.matrix())
    grasps_q, why = ctx.reach.free_solutions(T_tcp, ctx.checker(built, Held(element, T)), ignore=(),
                                             limit=MAX_FINAL_CONFS, what="grasp pose at the pick station")
    if not grasps_q:
        return None, why
    back = -T_tcp[:3, 2]
    tally = Tally()
    for q_grasp in grasps_q:
        pre = linear_poses(T_tcp, back * req.approach_distance, ctx.linear_step)  # grasp -> pre-grasp
        post = linear_poses(T_tcp, back * req.retreat_distance, ctx.linear_step)
        # both followed outwards from the grasp configuration; the approach is then run backwards
        if full_motion:
            a, why_a = ctx.reach.follow(pre, q_grasp)
            r, why_r = ctx.reach.follow(post, q_grasp)
        else:
            qa, qr = ctx.reach.near(pre[-1], q_grasp), ctx.reach.near(post[-1], q_grasp)
            a, why_a = ([q_grasp, qa], "") if qa is not None else (None, "no IK at the pre-grasp pose")
            r, why_r = ([q_grasp, qr], "") if qr is not None else (None, "no IK at the pick retreat end")
        if a is None or r is None:
            tally.add(f"pick: {why_a or why_r}")
            continue
        approach = Motion("pick", "approach", a[::-1], held=False, tool_on=False,
                          parameters={"distance": req.approach_distance})
        retreat = Motion("pick", "retreat", r, held=True, tool_on=True, parameters={"distance": req.retreat_distance})
        why = (check_motion(approach, element, T, built, endpoints_only=not full_motion)
               or check_motion(retreat, element, T, built, endpoints_only=not full_motion))
        if not why and full_motion:
            why = verify_motion(approach, element, T, built) or verify_motion(retreat, element, T, built)
        if why:
            tally.add(f"pick: {why}")
            continue
        return [approach, retreat], ""
    return None, tally.summary("pick candidates")


def candidates(ctx: ProcessContext, element: int, built: frozenset, full_motion: bool, rejected: set
               ) -> Generator[Candidate, None, str]:
    """Assembly candidates: for each grasp (most promising first), each place with it, then the pick with it."""
    grasps = ctx.samplers.grasps(element)
    if not grasps:
        return "no grasp: the bar has no free stretch clear of its ends and contacts"
    # with the built bars deformed, no approach path means every grasp would fail: known before any IK
    # (at design poses every grasp is still tried, as before)
    if ctx.standing(built) is not None and not place_approaches(ctx, element, built,
                                                                 placed_pose(ctx, element, built)):
        n = len(ctx.samplers.approaches(element, built))
        return ("no place-approach path keeps the clearance to the built bars it is joined to where this partial "
                + (f"structure's sag puts them ({n} would at their design poses)" if n else
                   "structure stands them (none at their design poses either)"))
    tally = Tally()
    for g in grasps[:MAX_GRASPS]:
        places = place_candidates(ctx, element, built, g, full_motion, rejected)
        pick: Optional[list[Motion]] = None
        while True:
            with ctx.stats.timer("place"):
                try:
                    place = next(places)
                except StopIteration as stop:  # no (more) place with this grasp
                    tally.add(dominant(stop.value or ""))
                    break
            if pick is None:
                with ctx.stats.timer("pick"):
                    pick, why = plan_pick(ctx, element, built, g, full_motion)
                if pick is None:
                    tally.add(why)
                    break
            yield Candidate(pick + place, grasp=g, parameters={"grasp_index": g.index,
                                                              "choice": place[0].parameters["choice"]})
    return tally.summary("grasps")


ASSEMBLY = register_process(Process("assembly", ("transit", "pick", "transfer", "place"), "gripper", candidates,
                                    templates=(PICK, PLACE), jaws=True))
