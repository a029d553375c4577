"""Fit-up at placement on a cantilever, planned with motion: the gap is the analytic tip deflection, and
``--compensate`` places the bar that far from its design pose, where ``barcli check`` expects it.

Bar 0 is a steel cantilever whose tip sags w L^4 / 8 EI = 3 mm; bar 1 rests on its tip, glued there.
Real FEA, IK, PyBullet and RRT-Connect; ``barcli check`` recomputes the compensated pose itself.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from barcli import api
from barcli.export.check import check_plan
from barcli.model import Bar, BarNetwork, G_STANDARD, Joint, Line, Material, Section, Support
from barcli.robot import RobotKinematics, load_cell

E = 210e9
STEEL = Material(id="steel", E=E, G=81e9, density=7850.0)
R = 0.01
A, I, _, _ = Section().properties(R)
W = STEEL.density * A * G_STANDARD
TIP_SAG = 0.003
L = (TIP_SAG * 8 * E * I / W) ** 0.25
ROOT = np.array([2.0, -1.5, 0.6])
TIP = ROOT - np.array([L, 0.0, 0.0])
CELL = "abb_irb4600_40_255_track"


def cantilever_with_a_bar_on_its_tip() -> BarNetwork:
    top = TIP + np.array([0.0, 0.0, 2 * R])
    bars = [Bar(id=0, axis=Line(start=tuple(ROOT), end=tuple(TIP)), radius=R, material="steel"),
            Bar(id=1, axis=Line(start=tuple(top - [0, 0.25, 0]), end=tuple(top + [0, 0.25, 0])), radius=R,
                material="steel")]
    return BarNetwork(name="cantilever", materials=[STEEL], bars=bars, supports=[Support(bar=0, point=tuple(ROOT))],
                      joints=[Joint(bars=(0, 1), points=(tuple(TIP), tuple(top)))])


def release_pose(plan, network, element: int) -> np.ndarray:
    """(2, 3) m: the held bar's axis ends at the end of its last held motion (our FK x the plan's grasp)."""
    kin = RobotKinematics.from_cell(load_cell(CELL))
    step = next(s for s in plan.steps if s.element == element)
    act = [a for a in step.actions if a.attached == element][-1]
    q = np.array(act.trajectory.points[-1].joint_values)
    T = kin.fk(q) @ act.grasp.matrix()
    half = 0.5 * network.bar(element).axis.length
    return np.array([T[:3, 3] - half * T[:3, 0], T[:3, 3] + half * T[:3, 0]])


@pytest.fixture(scope="module")
def plans():
    net = cantilever_with_a_bar_on_its_tip()
    req = {"tolerance": 0.02, "time_limit": 120, "rrt_time_limit": 2.0}
    plain = api.plan(net, CELL, req)
    compensated = api.plan(net, CELL, {**req, "compensate_deflection": True})
    return net, plain, compensated


def test_fit_up_gap_is_the_analytic_tip_deflection(plans):
    net, plain, compensated = plans
    assert plain.status == "solved" and plain.sequence == [0, 1]
    analytic = W * L**4 / (8 * E * I)
    assert analytic == pytest.approx(TIP_SAG)
    assert plain.steps[0].fit_up_gap == 0.0
    assert plain.steps[1].fit_up_gap == pytest.approx(analytic, rel=1e-6)
    assert compensated.steps[1].fit_up_gap == pytest.approx(analytic, rel=1e-6)   # the gap of the design pose


def test_compensate_moves_the_release_pose_by_the_tip_deflection(plans):
    net, plain, compensated = plans
    design = np.array([net.bar(1).axis.start, net.bar(1).axis.end])
    at_design = release_pose(plain, net, 1)
    moved = release_pose(compensated, net, 1)
    if np.linalg.norm(at_design[0] - design[1]) < np.linalg.norm(at_design[0] - design[0]):
        at_design = at_design[::-1]
    if np.linalg.norm(moved[0] - design[1]) < np.linalg.norm(moved[0] - design[0]):
        moved = moved[::-1]
    np.testing.assert_allclose(at_design, design, atol=1e-6)
    shift = moved - design
    analytic = W * L**4 / (8 * E * I)
    # one contact: a pure translation by the tip's displacement (down, and a hair along the rod)
    np.testing.assert_allclose(np.linalg.norm(shift, axis=1), analytic, rtol=1e-4)
    assert shift[0, 2] == pytest.approx(-analytic, rel=1e-3)
    # bar 0 is placed on nothing built: at its design pose either way
    np.testing.assert_allclose(np.sort(release_pose(compensated, net, 0), axis=0),
                               np.sort(np.array([ROOT, TIP]), axis=0), atol=1e-6)


def test_check_verifies_the_compensated_pose(plans):
    net, plain, compensated = plans
    cell = load_cell(CELL)
    assert compensated.compensate_deflection is True and plain.compensate_deflection is False
    rep = check_plan(compensated, net, cell)
    assert rep.ok, [p.line() for p in rep.problems]
    assert check_plan(plain, net, cell).ok
    # the plain plan's release at the design pose is 3 mm from where a compensated plan must put it
    claims = plain.model_copy(update={"compensate_deflection": True})
    bad = check_plan(claims, net, cell, collisions=False)
    assert any(p.kind == "grasp" and "compensated" in p.message and p.step == 1 for p in bad.problems), \
        [p.line() for p in bad.problems]


def test_compensated_plan_file_records_what_it_did(plans, tmp_path):
    _, _, compensated = plans
    doc = json.loads(compensated.model_dump_json())
    assert doc["compensate_deflection"] is True
    assert all("max_displacement_near_robot" in s for s in doc["steps"])


def test_displacement_near_robot_is_the_sagged_cantilever(plans):
    """Placing bar 0 the gripper lets go of it: bar 0 sags w L^4 / 8 EI at its tip, right at the robot;
    placing bar 1 on the tip, both bars are next to the robot, sagging as their FEA says."""
    from barcli.fea import StructuralModel

    net, plain, _ = plans
    assert plain.steps[0].max_displacement_near_robot == pytest.approx(W * L**4 / (8 * E * I), rel=1e-6)
    both = StructuralModel.from_network(net).deformed([0, 1])
    worst = max(db.max_displacement for db in both.bars.values())
    assert worst > 1.2 * TIP_SAG
    assert plain.steps[1].max_displacement_near_robot == pytest.approx(worst, rel=1e-9)
    rep = check_plan(plain, net, load_cell(CELL))
    assert [d["max_displacement_near_robot_m"] for d in rep.near_robot] == pytest.approx(
        [s.max_displacement_near_robot for s in plain.steps], rel=1e-9)
    assert rep.max_displacement_near_robot_step == 1


def test_cli_compensate_flag_sets_the_request(tmp_path):
    from barcli.cli.main import main as barcli_main
    from barcli.model import load_document, save_document

    save_document(cantilever_with_a_bar_on_its_tip(), tmp_path / "design.json")
    out = tmp_path / "plan.json"
    args = ["plan", str(tmp_path / "design.json"), "--cell", CELL, "--tolerance", "0.02", "--no-motion", "--quiet"]
    assert barcli_main(args + ["-o", str(out), "--compensate"]) == 0
    assert load_document(out, "Plan").compensate_deflection is True
    assert barcli_main(args + ["-o", str(out)]) == 0
    assert load_document(out, "Plan").compensate_deflection is False


def test_extrusion_compensated_print_starts_at_the_displaced_start_node():
    """A soft two-element cantilever on the desk cell: the second element is printed from where the FEA
    has moved the first one's free end (or, printed the other way, from its own unmoved far node)."""
    from barcli.fea import Compensations, StructuralModel
    from barcli.model import PlanRequest
    from barcli.motion import MotionPlanner

    c = np.array([0.35, 0.0, 0.0])
    pts = [c, c + [0.03, 0.0, 0.015], c + [0.06, 0.0, 0.02]]
    net = BarNetwork.model_validate({
        "process": "extrusion",
        "materials": [{"id": "soft", "E": 4.0e7, "G": 1.6e7, "density": 1200.0}],
        "nodes": [{"id": i, "point": tuple(p)} for i, p in enumerate(pts)],
        "bars": [{"id": i, "axis": {"start": tuple(pts[i]), "end": tuple(pts[i + 1])}, "radius": 0.00075,
                  "material": "soft", "nodes": [i, i + 1]} for i in range(2)],
        "joints": [{"bars": [0, 1], "points": [tuple(pts[1]), tuple(pts[1])], "kind": "ball", "node": 1}],
        "supports": [{"bar": 0, "point": tuple(pts[0])}],
    })
    model = StructuralModel.from_network(net)
    comp = Compensations(model, net, from_node=True)
    u1 = model.deformed([0]).node_displacement(1)
    assert np.linalg.norm(u1) > 2e-4                                  # the soft cantilever's free end sags
    np.testing.assert_allclose(comp(1, {0}, 1)[:3, 3], u1, atol=1e-15)
    np.testing.assert_allclose(comp(1, {0}, 2), np.eye(4), atol=1e-15)  # node 2: nothing built there
    req = PlanRequest(process="extrusion", approach_distance=0.02, retreat_distance=0.02,
                      compensate_deflection=True)
    cell = load_cell("abb_irb120_3_58/extruder")
    seen = set()
    with MotionPlanner(cell, net, req, structure=model, placement=comp) as mp:   # element 0 where it sagged to
        for _ in range(8):
            ep = mp.plan_element(1, frozenset({0}))
            assert ep is not None, mp.failure_reason(1)
            a, b = ep.direction
            ext = [m for m in ep.motions if m.phase == "extrude"][0]
            shift = comp(1, {0}, a)[:3, 3]
            np.testing.assert_allclose(mp.kin.fk(ext.start)[:3, 3], pts[a] + shift, atol=1e-7)
            np.testing.assert_allclose(mp.kin.fk(ext.end)[:3, 3], pts[b] + shift, atol=1e-7)
            seen.add(a)
            if 1 in seen:
                break
            mp.reject(ep)
    assert 1 in seen                                                    # printed from the sagged node at least once
