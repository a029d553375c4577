"""The phase-aware contact rule (issue 13): real PyBullet, real IK, the real motion planner and checker.

Independent truth: analytic distances between bar axes (capsules), the exact closest points of
``barcli check``'s world against the planner's inflated shapes, and plans made before the rule.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from barcli.collision import Contact, ContactRule, CollisionWorld
from barcli.export.check import check_plan
from barcli.model import (Bar, BarNetwork, Joint, Line, Material, Node, PlanRequest, bar_frame, load_document,
                          parse_document, segment_segment_distances)
from barcli.motion import MotionPlanner
from barcli.motion.approach import ApproachPath
from barcli.motion.cartesian import linear_poses
from barcli.motion.extrude import ToolOrientation
from barcli.motion.motions import Motion
from barcli.motion.scene import Held, Scene
from barcli.motion.templates import TEMPLATES
from barcli.robot import RobotKinematics, load_cell

DATA = Path(__file__).parent / "data"
MAT = Material(id="wood", E=10.5e9, G=3.6e9, density=611.8)
R = 0.013
A = ((1.2, -0.3, 0.8), (1.2, 0.3, 0.8))  # along y, built
Z_B = 0.8 + 2 * R  # bar B rests on A, crossing it along x: a tangent joint at (1.2, 0, .)
B = ((1.0, 0.0, Z_B), (1.4, 0.0, Z_B))
T_GRASP = np.linalg.inv(np.array([[1.0, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]))  # TCP z down


def tangent_pair() -> BarNetwork:
    return BarNetwork(materials=[MAT], bars=[Bar(id=0, axis=Line(start=A[0], end=A[1]), radius=R, material="wood"),
                                             Bar(id=1, axis=Line(start=B[0], end=B[1]), radius=R, material="wood")],
                      joints=[Joint(bars=(0, 1), points=((1.2, 0.0, 0.8), (1.2, 0.0, Z_B)))])


@pytest.fixture(scope="module")
def cell():
    return load_cell("abb_irb4600_40_255")


def _bar_config(kin, p0, p1, q_ref=None):
    """A configuration holding bar B (grasp ``T_GRASP``) with its axis at p0-p1."""
    T_tcp = bar_frame(np.asarray(p0), np.asarray(p1)) @ np.linalg.inv(T_GRASP)
    if q_ref is not None:
        return kin.ik_closest(T_tcp, q_ref)
    return kin.ik(T_tcp)[0]


def _gap(p0, p1, q0, q1, r=2 * R) -> float:
    return float(segment_segment_distances(p0, p1, q0, q1)[0]) - r


def test_transfer_into_a_joined_bars_joint_zone_is_rejected(cell) -> None:
    """The held bar 0.3 mm inside the bar it is joined to, 5 mm from its final pose and at the joint: the
    old touch-by-design rule (1 mm deep anywhere in the joint zone, every phase) accepted that transfer
    goal; now a transfer keeps clearance from every built bar, joined ones included, so it has no path.
    At 1.5 mm above the same spot it is planned, and every configuration keeps the clearance."""
    net = tangent_pair()
    with MotionPlanner(cell, net, PlanRequest(rrt_time_limit=1.0)) as mp:
        kin = mp.kin
        lifted = [np.array(p) + [0, 0, 0.12] for p in B]
        q_from = _bar_config(kin, *lifted)
        inside = [np.array(p) + [0.005, 0, -0.0003] for p in B]
        assert _gap(*inside, *A) == pytest.approx(-0.0003, abs=1e-9)  # overlapping, within the joint zone
        q_in = _bar_config(kin, *inside, q_ref=q_from)
        scene = Scene(frozenset({0}), Held(1, T_GRASP))
        assert not mp.collision.checker(scene).is_free(q_in)
        assert mp.plan_transit(q_from, q_in, {0}, T_GRASP, element=1) is None
        # the same spot as the last stretch of an insertion (contact allowed by design): no deeper than the
        # design's own overlap (0) + contact_tolerance, so 0.3 mm is still refused; 0.04 mm is allowed
        inserting = mp.collision.checker(Scene(frozenset({0}), Held(1, T_GRASP), Contact("insert", 1)))
        assert not inserting.is_free(q_in)
        touching = [np.array(p) + [0.005, 0, -0.00004] for p in B]
        assert inserting.is_free(_bar_config(kin, *touching, q_ref=q_from))
        # 1.5 mm clear of the joined bar: a transfer there exists and keeps >= 1 mm all along
        above = [np.array(p) + [0.005, 0, 0.0015] for p in B]
        q_above = _bar_config(kin, *above, q_ref=q_from)
        path = mp.plan_transit(q_from, q_above, {0}, T_GRASP, element=1)
        assert path is not None
    with CollisionWorld(cell, net, kinematics=kin, exact=True) as exact:
        exact.set_built([0])
        exact.attach(1, T_GRASP)
        worst = min(p.distance for q in path for p in exact.distances(q) if p.kind == "clearance")
        assert worst >= 0.001 - 1e-9
        # the held bar's exact distance agrees with the analytic capsule gap at the goal
        near = [p for p in exact.distances(q_above) if {p.a, p.b} == {"held element 1", "element 0"}]
        assert near and near[0].distance == pytest.approx(0.0015, abs=2e-6)


def _axis_slide(mp, req: PlanRequest, grasp_T: np.ndarray, release) -> tuple[list, int]:
    """Configurations (start first) of the slide of B along its own axis onto its release pose
    ``release``, built the way the process builds approaches, and how many are its approach phase."""
    x = np.array(B[1]) - np.array(B[0])
    x /= np.linalg.norm(x)
    slide = ApproachPath(0, -req.approach_distance * x, np.zeros(3))
    T_final = bar_frame(np.asarray(B[0]), np.asarray(B[1]))
    app_poses, ins_poses = slide.split_poses(T_final, 0.2, req.insertion_length)
    tcp = [P @ np.linalg.inv(grasp_T) for P in app_poses + ins_poses[1:]]
    confs, why = mp.reach.follow(tcp[::-1], release)
    assert confs is not None, why
    return confs[::-1], len(app_poses)


def test_sliding_approach_is_rejected_and_a_separating_approach_is_found(cell) -> None:
    """Placing B on A: sliding in along B's own axis keeps the bars touching for the whole approach, so
    its approach phase (before the last insertion_length) breaks the clearance and is refused; the
    planner finds an approach that leaves A by >= clearance within the last insertion_length of travel."""
    net = tangent_pair()
    req = PlanRequest()
    with MotionPlanner(cell, net, req) as mp:
        ep = mp.plan_element(1, frozenset({0}))
        assert ep is not None, mp.failure_reason(1)
        place = [m for m in ep.motions if m.template == "place"]
        assert [m.phase for m in place] == ["approach", "insert", "retreat"]
        app, ins = place[0], place[1]
        grasp_T = ep.grasp_T
        x = np.array(B[1]) - np.array(B[0])
        x /= np.linalg.norm(x)
        offset = np.asarray(app.parameters["offset"])
        rot = np.asarray(app.parameters["rotation_vector"])
        # not a slide along the axis: the offset leaves the contact (its normal is +z), or the bar turns
        assert abs(offset @ x) < 0.99 * np.linalg.norm(offset) or np.linalg.norm(rot) > 0

        def axis_at(q):
            T = mp.kin.fk(q) @ grasp_T
            return T[:3, 3] - 0.2 * T[:3, 0], T[:3, 3] + 0.2 * T[:3, 0]

        # independent truth: capsule gaps by our own FK of the planned configurations
        assert _gap(*axis_at(ins.configs[0]), *A) >= req.clearance - 1e-9
        assert min(_gap(*axis_at(q), *A) for q in app.configs) >= req.clearance - 1e-9
        travel = max(np.linalg.norm(a - b) for a, b in zip(axis_at(ins.configs[0]), axis_at(ins.configs[-1])))
        assert travel <= req.insertion_length + 1e-6
        assert abs(_gap(*axis_at(ins.configs[-1]), *A)) < 1e-6  # it ends touching A, at its design pose
        # the slide along the axis, built the way the process builds approaches, is refused in its approach phase
        confs, n_app = _axis_slide(mp, req, grasp_T, ins.configs[-1])
        slide_app = Motion("place", "approach", confs[:n_app], held=True, tool_on=True)
        slide_ins = Motion("place", "insert", confs[n_app - 1:], held=True, tool_on=True, contact=Contact("insert", 1))
        assert _gap(*axis_at(confs[n_app - 1]), *A) == pytest.approx(0.0, abs=1e-6)  # still touching there
        why = mp.check_motion(slide_app, 1, grasp_T, {0})
        assert "held element 1 vs element 0" in why or "element 0 vs held element 1" in why, why
        assert mp.check_motion(slide_ins, 1, grasp_T, {0}) == ""  # the insertion itself may touch
        assert TEMPLATES["place"].phase("insert").contact == "insert"
        assert TEMPLATES["place"].phase("approach").contact == "clear"


def _timed(motions, names, element, grasp_T, phases=None):
    """Plan actions of motions, one second per configuration (slow enough for every joint limit)."""
    from barcli.model import Action, Frame, JointTrajectory, JointTrajectoryPoint

    out = []
    for k, m in enumerate(motions):
        pts = [JointTrajectoryPoint(joint_values=[float(v) for v in q], time_from_start={"secs": i})
               for i, q in enumerate(m.configs)]
        out.append(Action(template=m.template, trajectory=JointTrajectory(joint_names=list(names), points=pts),
                          grasp=Frame.from_matrix(grasp_T) if m.held else None, attached=element if m.held else None,
                          tool_on=m.tool_on, parameters={"phase": phases[k] if phases else m.phase}))
    return out


def _pair_plan(actions, req):
    from barcli.model import Plan, Step

    return Plan(sequence=[0, 1], tolerance=0.01, clearance=req.clearance, insertion_length=req.insertion_length,
                contact_tolerance=req.contact_tolerance, deformed_collision=False,
                steps=[Step(index=0, element=0), Step(index=1, element=1, actions=actions)])


def test_check_rejects_an_insert_phase_longer_than_insertion_length(cell) -> None:
    """The 70 mm slide along B's own axis, all of it labelled ``insert``: the insert rule lets the held bar
    touch A all along, so only the insertion length tells it apart; ``barcli check`` measures, by its own
    FK, 70 mm of held-bar travel to the release pose against the 10 mm allowed and says so. The planner's
    own approach + insert of the same bar passes, its insert travelling at most insertion_length."""
    net = tangent_pair()
    req = PlanRequest()
    with MotionPlanner(cell, net, req) as mp:
        ep = mp.plan_element(1, frozenset({0}))
        assert ep is not None, mp.failure_reason(1)
        place = [m for m in ep.motions if m.template == "place"]
        grasp_T = ep.grasp_T
        confs, _ = _axis_slide(mp, req, grasp_T, place[1].configs[-1])
        names = list(mp.joint_names)
    assert req.approach_distance == pytest.approx(0.07) and req.insertion_length == pytest.approx(0.01)
    whole = Motion("place", "insert", confs, held=True, tool_on=True, contact=Contact("insert", 1))
    report = check_plan(_pair_plan(_timed([whole], names, 1, grasp_T), req), net, cell, deformation=False)
    assert report.kinds() == {"insertion"}, [p.line() for p in report.problems]  # the contacts themselves pass
    (bad,) = report.problems
    assert (bad.step, bad.element, bad.action, bad.template, bad.time) == (1, 1, 0, "place", 0.0)
    assert "phase insert (insert): held element 1 travels 70.000 mm" in bad.message, bad.message
    assert "insertion_length 10.000 mm" in bad.message
    assert bad.line().startswith("step 2 (element 1), action 0 place")
    (rec,) = report.insert_travels
    assert rec["travel_m"] == pytest.approx(0.07, abs=1e-6) and rec["allowed_m"] == pytest.approx(0.01)
    # the plan's recorded insertion_length is the one checked: 8 cm allows the 7 cm slide
    wide = _pair_plan(_timed([whole], names, 1, grasp_T), req).model_copy(update={"insertion_length": 0.08})
    assert check_plan(wide, net, cell, deformation=False).ok
    # the planner's own place motions (approach, insert, retreat) pass, the insert within 10 mm (+1 um)
    report = check_plan(_pair_plan(_timed(place, names, 1, grasp_T), req), net, cell, deformation=False)
    assert report.ok, [p.line() for p in report.problems]
    (rec,) = report.insert_travels
    assert rec["phase"] == "insert" and 0.005 < rec["travel_m"] <= req.insertion_length + 1e-6


LIFT = 0.05  # m: the printed line stands this far above the floor, so no tool part meets the floor


def _extrusion_line(z: float = LIFT) -> BarNetwork:
    from barcli.model import Support
    p0, p1 = (0.35, -0.05, z), (0.35, 0.05, z)
    mat = Material(id="pla", E=3.5e9, G=1.3e9, density=1250.0)
    return BarNetwork(process="extrusion", materials=[mat],
                      nodes=[Node(id=0, point=p0), Node(id=1, point=p1)],
                      bars=[Bar(id=0, axis=Line(start=p0, end=p1), radius=0.00075, material="pla", nodes=(0, 1))],
                      supports=[Support(bar=0, point=p0)])


def test_extrusion_retreat_whose_heater_sweeps_the_printed_element_is_rejected() -> None:
    """Printing along +y with the hot-end leant 60 deg back over the printed element: at the end node the
    heater block sits in the element just printed and leaves it within the first centimetre of the
    retreat. The old rule ignored the element there (first configuration and segment); now only the
    nozzle tip may touch it, so the retreat is refused for the tool against the printed element. The line
    stands 5 cm above the floor, so nothing else is hit: without the printed element the same retreat
    is accepted."""
    cell = load_cell("abb_irb120_3_58/extruder")
    net = _extrusion_line()
    with MotionPlanner(cell, net, PlanRequest(process="extrusion")) as mp:
        kin = mp.kin
        d = np.array([0.0, 1.0, 0.0])
        away = np.cos(np.radians(60.0)) * np.array([0, 0, 1.0]) - np.sin(np.radians(60.0)) * d
        o = ToolOrientation(0, away, 0.0)
        T_end = np.eye(4)
        T_end[:3, :3] = o.rotation()
        T_end[:3, 3] = (0.35, 0.05, LIFT)
        q_end = kin.ik(T_end)[0]
        confs, why = mp.reach.follow(linear_poses(T_end, away * 0.07, 0.01), q_end)
        assert confs is not None, why
        ph = TEMPLATES["extrude"].phase("retreat")
        assert ph.contact == "nozzle"
        retreat = Motion("extrude", "retreat", confs, extra_obstacles=(0,), contact=Contact(ph.contact, 0))
        why = mp.check_motion(retreat, 0, None, set())
        assert why.startswith("tool vs element 0") and "configuration 0/" in why, why
        # the tool against the printed element is its only collision: nothing meets the floor
        assert mp.collision.world.collisions(confs[0]) == [("tool", "element 0")]
        # the same retreat with the printed element absent is accepted
        absent = Motion("extrude", "retreat", confs, extra_obstacles=(), contact=Contact(ph.contact, 0))
        assert mp.check_motion(absent, 0, None, set()) == ""
        # the heater leaves the element within the first segment: the rest of the retreat is clear, which is
        # all the old rule looked at
        rest = Motion("extrude", "retreat", confs[1:], extra_obstacles=(0,), contact=Contact(ph.contact, 0))
        assert mp.check_motion(rest, 0, None, set()) == ""
    # independent measure: the exact world puts the heater's box inside the printed element at the end node
    # (1.3 mm deep), and no floor pair comes within its 10 mm measuring range
    with CollisionWorld(cell, net, exact=True) as exact:
        exact.set_built([0])
        exact.set_contact(Contact("nozzle", 0))
        pairs = exact.distances(q_end)
        tool = [p for p in pairs if p.a == "tool" and p.b == "element 0"]
        assert tool and tool[0].distance < 0 and tool[0].violates
        assert not [p for p in pairs if "floor" in (p.a, p.b)]


def test_plan_made_under_the_old_rule_fails_check_with_step_phase_bodies_and_depth() -> None:
    """A plan of 1_exp_tets made by barcli before the rule (commit edb36c5, stored in tests/data) records
    no clearance: it is checked with the defaults and fails where its place approaches slide into the
    joined bars, each problem naming the step, the phase, the two bodies and the depth or gap."""
    plan = parse_document(json.loads(gzip.decompress((DATA / "old_rule_1_exp_tets.plan.json.gz").read_bytes())))[1]
    net = load_document(DATA / "old_rule_1_exp_tets.design.json", "BarNetwork")
    assert plan.clearance is None
    cell = load_cell("abb_irb4600_40_255_track")
    report = check_plan(plan, net, cell, deformation=False)
    assert not report.ok
    assert report.contact_rule == {**ContactRule().as_dict(), "recorded": False}
    bad = [p for p in report.problems if p.kind in ("collision", "clearance")]
    assert len(bad) >= 3
    first = bad[0]
    assert first.step is not None and first.template == "place"
    assert "phase approach (clear)" in first.message and "held element" in first.message
    assert " mm deep" in first.message or " mm apart" in first.message
    line = first.line()
    assert line.startswith(f"step {first.step + 1} (element {first.element})")
    # the per-step minimum clearance says the same: below 1 mm where the problems are
    low = {c["step"]: c["min_clearance_m"] for c in report.clearances}
    assert all(low[p.step] is not None and low[p.step] < 0.001 for p in bad)


def test_segment_checks_while_printing_agree_with_their_samples_one_by_one() -> None:
    """The planner checks a segment of a print by its samples in one pass (the part printed so far set
    from batched FK of the samples); each answer must be the one of asking every sample on its own. The
    hot-end leant 60 deg back over the line it prints: once 5 mm are printed its heater dips into them, so
    the first centimetre of the print has free and blocked segments, and pieces switch on inside a segment."""
    cell = load_cell("abb_irb120_3_58/extruder")
    net = _extrusion_line()
    start = (0.35, -0.05, LIFT)
    with MotionPlanner(cell, net, PlanRequest(process="extrusion")) as mp:
        d = np.array([0.0, 1.0, 0.0])
        away = np.cos(np.radians(60.0)) * np.array([0, 0, 1.0]) - np.sin(np.radians(60.0)) * d
        T0 = np.eye(4)
        T0[:3, :3] = ToolOrientation(0, away, 0.0).rotation()
        T0[:3, 3] = start
        confs, why = mp.reach.follow(linear_poses(T0, d * 0.01, 0.002), mp.kin.ik(T0)[0])
        assert confs is not None, why
    res, ang = 0.0004, np.radians(0.2)
    with CollisionWorld(cell, net) as w:
        w.set_built([])
        printing = Contact("nozzle", 0, printing_from=start)
        got, one_by_one, steps = [], [], []
        # last segment first: what was printed at the configuration checked before is never what a
        # segment's samples see
        for a, b in reversed(list(zip(confs, confs[1:]))):
            w.set_contact(printing)  # a new scene each time: nothing known about the segment
            got.insert(0, w.segment_free(a, b, res, ang))
            n = w.segment_steps(a, b, res, ang)
            steps.append(n)
            one_by_one.insert(0, all(w.is_free(a + (b - a) * (k / n)) for k in range(n + 1)))
        assert got == one_by_one
        assert got[:2] == [True, True] and got[2:] == [False] * 3, got
        assert min(steps) >= 5  # pieces 2 mm long, samples 0.4 mm apart: pieces switch on inside a segment
