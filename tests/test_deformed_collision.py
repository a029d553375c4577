"""Clearance to the deformed partial structure: a cantilever whose tip sags 3 mm, real FEA and PyBullet.

The cantilever's tip deflection is the analytic w L^4 / 8 EI; a held bar slides 2 mm under the
undeformed tip: free against the design, a collision against where the FEA puts the tip.
"""

from __future__ import annotations

import numpy as np
import pytest

from barcli.collision import CollisionWorld, DeformedPoses
from barcli.export.check import deformed_poses
from barcli.fea import StructuralModel
from barcli.model import Bar, BarNetwork, G_STANDARD, Line, Material, PlanRequest, Section, Support, bar_frame
from barcli.motion import MotionPlanner
from barcli.motion.cartesian import linear_poses
from barcli.motion.grasps import grasp_transform
from barcli.motion.motions import Motion
from barcli.robot import load_cell

E = 210e9
STEEL = Material(id="steel", E=E, G=81e9, density=7850.0)
R = 0.01                                   # m, solid steel rod
A, I, _, _ = Section().properties(R)
W = STEEL.density * A * G_STANDARD         # N/m
TIP_SAG = 0.003                            # m, wanted: the length follows from w L^4 / 8 EI
L = (TIP_SAG * 8 * E * I / W) ** 0.25      # ~1.13 m
ROOT = np.array([2.0, -1.5, 0.6])          # fixed end; the rod points at the robot (-x)
TIP = ROOT - np.array([L, 0.0, 0.0])
GAP = 0.002                                # m, held bar's surface under the undeformed tip's
HELD_Z = ROOT[2] - 2 * R - GAP
HELD_X = TIP[0] + 0.003                    # just inside the tip
HELD_LEN = 0.6
GRASP_OFFSET = -0.2                        # m from the held bar's midpoint, on the side away from the tip


def cantilever() -> BarNetwork:
    """Bar 0: the cantilever; bar 1: a loose bar, held by the robot."""
    bars = [Bar(id=0, axis=Line(start=tuple(ROOT), end=tuple(TIP)), radius=R, material="steel"),
            Bar(id=1, axis=Line(start=(HELD_X, -1.2 - HELD_LEN, HELD_Z), end=(HELD_X, -1.2, HELD_Z)), radius=R,
                material="steel")]
    return BarNetwork(materials=[STEEL], bars=bars, supports=[Support(bar=0, point=tuple(ROOT))])


def slide_under_tip(mp: MotionPlanner):
    """Joint path of the robot sliding bar 1 along its axis (+y) under the tip, and its grasp."""
    T_grasp = grasp_transform(GRASP_OFFSET, 0.0, False)
    far_end = lambda y: bar_frame((HELD_X, y - HELD_LEN, HELD_Z), (HELD_X, y, HELD_Z))  # noqa: E731
    T0 = far_end(TIP[1] - 0.08) @ np.linalg.inv(T_grasp)      # far end short of the tip ...
    poses = linear_poses(T0, np.array([0.0, 0.16, 0.0]), 0.005)  # ... to 8 cm past it
    q0 = None
    for q in mp.kin.ik(poses[0]):
        q0 = q
        break
    assert q0 is not None, "no IK at the start of the slide"
    configs, why = mp.reach.follow(poses, q0)
    assert configs is not None, why
    return Motion("transfer", "transfer", configs, held=True, tool_on=True), T_grasp


def test_the_cantilever_sags_by_the_analytic_tip_deflection():
    shape = StructuralModel.from_network(cantilever()).deformed([0])
    u = shape.displacement(0, TIP)
    assert -u[2] == pytest.approx(W * L**4 / (8 * E * I), rel=1e-6)
    assert -u[2] == pytest.approx(TIP_SAG, rel=1e-9)
    # the collision body of the sagged bar contains its deformed axis and is no wider than needed
    (pose,) = DeformedPoses(StructuralModel.from_network(cantilever()), cantilever())([0]).values()
    np.testing.assert_allclose(pose.end, TIP + u, atol=1e-12)
    assert 0.1 * TIP_SAG < pose.grow < 0.25 * TIP_SAG          # a cubic curve strays ~15 % of its tip from the chord


@pytest.mark.parametrize("deformed", [True, False])
def test_a_path_2mm_under_the_undeformed_tip_collides_only_with_the_sagged_tip(deformed):
    net = cantilever()
    model = StructuralModel.from_network(net)
    cell = load_cell("abb_irb4600_40_255_track")
    req = PlanRequest(deformed_collision=deformed)
    with MotionPlanner(cell, net, req, structure=model) as mp:
        motion, T_grasp = slide_under_tip(mp)
        why = mp.check_motion(motion, 1, T_grasp, {0})
        if deformed:
            assert "held element 1 vs element 0" in why or "element 0" in why, why
        else:
            assert why == ""
        # the robot and the held bar miss everything else: nothing built, the path is free either way
        assert mp.check_motion(motion, 1, T_grasp, set()) == ""


def test_barcli_check_own_deformed_bodies_see_the_sagged_tip_too():
    """The checker's own poses (81 stations, not the planner's code) find the same collision."""
    net = cantilever()
    model = StructuralModel.from_network(net)
    cell = load_cell("abb_irb4600_40_255_track")
    with MotionPlanner(cell, net, PlanRequest(deformed_collision=False), structure=model) as mp:
        motion, T_grasp = slide_under_tip(mp)
    with CollisionWorld(cell, net) as world:
        world.attach(1, T_grasp)
        world.set_built([0])
        assert all(world.is_free(q) for q in motion.configs)
        poses = deformed_poses(model, net, [0])
        world.set_built([0], poses)
        assert not all(world.is_free(q) for q in motion.configs)
        world.set_built([0], poses, design_too=True)
        assert not all(world.is_free(q) for q in motion.configs)
        world.set_built([0])                                   # back at the design pose: free again
        assert all(world.is_free(q) for q in motion.configs)


def test_barcli_check_finds_the_collision_with_the_sagged_tip_in_a_plan():
    """A plan whose transfer slides bar 1 2 mm under the undeformed tip: barcli check (its own FEA and
    bodies) reports the collision with element 0 at that step, whatever the plan says it was made with."""
    from barcli.export.check import check_plan
    from barcli.model import Action, Frame, JointTrajectory, JointTrajectoryPoint, Plan, Step
    from barcli.motion.templates import TEMPLATES  # noqa: F401  (the built-in templates)

    net = cantilever()
    model = StructuralModel.from_network(net)
    cell = load_cell("abb_irb4600_40_255_track")
    with MotionPlanner(cell, net, PlanRequest(deformed_collision=False), structure=model) as mp:
        motion, T_grasp = slide_under_tip(mp)
        names = list(mp.joint_names)
    points = [JointTrajectoryPoint(joint_values=[float(v) for v in q], time_from_start={"secs": k})
              for k, q in enumerate(motion.configs)]
    transfer = Action(template="transfer", trajectory=JointTrajectory(joint_names=names, points=points),
                      grasp=Frame.from_matrix(T_grasp), attached=1, tool_on=True, parameters={"phase": "transfer"})
    for recorded in (False, True, None):
        plan = Plan(sequence=[0, 1], tolerance=0.01, deformed_collision=recorded,
                    steps=[Step(index=0, element=0), Step(index=1, element=1, actions=[transfer])])
        rep = check_plan(plan, net, cell, deformation=False)
        # (under the contact rule the bar breaks the 1 mm clearance first, on its way under the tip)
        hits = [p for p in rep.problems if p.kind in ("collision", "clearance")]
        assert len(hits) == 1 and hits[0].step == 1 and "held element 1" in hits[0].message \
            and "element 0" in hits[0].message, [p.line() for p in rep.problems]
        assert hits[0].time > 0.0                       # not at the start: where the bar reaches the tip


def test_bar_poses_of_every_bar_of_an_arch_agree_with_its_chord_bar_by_bar():
    """The poses made for all bars at once (one displacement operator per design) against each bar's own
    ``DeformedStructure.chord`` (displaced ends, deviation, tilt: computed point by point in barcli.fea)."""
    from barcli.examples import tet_chain_arch

    net = tet_chain_arch(n_tets=3, span=0.8, width=0.15)
    model = StructuralModel.from_network(net)
    part = sorted(b.id for b in net.bars)[:9]
    poses = DeformedPoses(model, net)(part)
    shape = model.deformed(part)
    assert sorted(poses) == part
    sagged = 0.0
    for b in part:
        ch, bar, pose = shape.chord(b), net.bar(b), poses[b]
        np.testing.assert_allclose(pose.start, ch.start, atol=1e-15)
        np.testing.assert_allclose(pose.end, ch.end, atol=1e-15)
        stretch = max(0.0, 0.5 * (np.linalg.norm(ch.end - ch.start) - bar.axis.length))
        # (chord takes the tilt through arccos, good to ~1e-12 m here)
        assert pose.grow == pytest.approx(ch.deviation + stretch + bar.radius * np.sin(ch.tilt), rel=0, abs=1e-12)
        for j, slack in pose.joint_slack.items():        # the joint's contact point moved by (slack - grow)
            side = net.joints[j].bars.index(b)
            p = np.asarray(net.joints[j].points[side])
            assert slack - pose.grow == pytest.approx(np.linalg.norm(shape.displacement(b, p)), rel=1e-9, abs=1e-15)
        sagged = max(sagged, float(np.linalg.norm(ch.end - np.asarray(bar.axis.end))))
    assert sagged > 2e-6                                 # the partial arch does sag (m)
