"""``barcli check``: a shared case planned end to end is sound; plans broken in each way fail for that reason.

End to end on the shared case ``1_exp_tets`` (6 bars) placed in the paper's cell as
``bench/cases/cases.json`` says: plan -> check (sound) -> RAPID (rapidchecker, read back).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from barcli.cli.main import main
from barcli.export.check import check_plan
from barcli.export.timing import finite_differences, time_trajectory
from barcli.fea import StructuralModel
from barcli.model import Duration, load_document, save_document
from test_export_common import cell_and_kin

CASE = "1_exp_tets"


@pytest.fixture(scope="module")
def planned(shared_cases, tmp_path_factory):
    """(plan, network, paths) of the shared case planned by ``barcli plan`` with motion."""
    from barcli.importers import import_file, place_network

    place = json.loads((shared_cases / "cases.json").read_text())["cases"][CASE]["placement"]
    net = import_file(shared_cases / "raw" / "coop_assembly" / f"{CASE}.json")
    r = max(b.radius for b in net.bars)
    centre = place["build_plate_center"]
    net = place_network(net, (centre[0], centre[1], centre[2] + r + place["bottom_buffer"]),
                        roll=place["roll"], pitch=place["pitch"], yaw=place["yaw"])
    d = tmp_path_factory.mktemp("e2e")
    save_document(net, d / "design.json")
    code = main(["plan", str(d / "design.json"), "--cell", "abb_irb4600_40_255_track", "-o", str(d / "plan.json"),
                 "--quiet", "--seed", "0"])
    assert code == 0
    plan = load_document(d / "plan.json", "Plan")
    return plan, net, d


def _check(plan, net, **kw):
    cell, _ = cell_and_kin()
    return check_plan(plan, net, cell, **kw)


def _with_action(plan, si, ai, **update):
    steps = list(plan.steps)
    acts = list(steps[si].actions)
    acts[ai] = acts[ai].model_copy(update=update)
    steps[si] = steps[si].model_copy(update={"actions": acts})
    return plan.model_copy(update={"steps": steps})


def _with_points(traj, q=None, t=None):
    pts = []
    for k, p in enumerate(traj.points):
        upd = {}
        if q is not None:
            upd["joint_values"] = [float(v) for v in q[k]]
        if t is not None:
            upd["time_from_start"] = Duration.from_seconds(float(t[k]))
        pts.append(p.model_copy(update=upd))
    return traj.model_copy(update={"points": pts})


def _arrays(traj):
    return (np.array([p.joint_values for p in traj.points]),
            np.array([p.time_from_start.seconds for p in traj.points]))


def _longest(plan, template):
    best = None
    for si, s in enumerate(plan.steps):
        for ai, a in enumerate(s.actions):
            if a.template == template and a.trajectory and len(a.trajectory.points) > 3:
                if best is None or len(a.trajectory.points) > best[2]:
                    best = (si, ai, len(a.trajectory.points))
    assert best is not None
    return best[:2]


# ------------------------------------------------------------------------------------------ sound

def test_end_to_end_plan_is_sound_and_its_rapid_passes(planned, repo_root, capsys):
    plan, net, d = planned
    rep = _check(plan, net)
    assert rep.ok, [p.line() for p in rep.problems]
    # the FEA figures are recomputed, not read from the plan: compare with an independent call
    model = StructuralModel.from_network(net)
    worst = max(model.analyze(plan.sequence[:k + 1]).max_displacement for k in range(len(plan.sequence)))
    assert rep.max_deformation == pytest.approx(worst, rel=1e-9)
    assert rep.configurations_checked > 2 * sum(len(a.trajectory.points) for s in plan.steps for a in s.actions
                                                if a.trajectory)
    # every insert phase measured by check's own FK, within the plan's insertion_length (+1 um)
    inserts = [a for s in plan.steps for a in s.actions if (a.parameters or {}).get("phase") == "insert"]
    assert inserts and len(rep.insert_travels) == len(inserts)
    assert max(r["travel_m"] for r in rep.insert_travels) <= plan.insertion_length + 1e-6
    # CLI: exit 0 and a one-line verdict
    assert main(["check", str(d / "plan.json"), "--design", str(d / "design.json"),
                 "--cell", "abb_irb4600_40_255_track"]) == 0
    assert "sound" in capsys.readouterr().out
    # RAPID of the planned case: written, read back equal to the JSON, accepted by rapidchecker
    out = d / "rapid"
    assert main(["export", "rapid", str(d / "plan.json"), "--cell", "abb_irb4600_40_255_track", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "read back" in text
    mods = sorted(out.glob("*.mod"))
    assert len(mods) == len(plan.steps) + 1
    # rapidchecker costs about 30 ms a line: the main module and the first element module (the writer
    # emits every element module from the same code; test_rapid_export checks whole programs)
    res = subprocess.run([sys.executable, "-m", "rapidchecker", str(mods[0]), str(mods[1])], cwd=repo_root,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout
    # and the 3dm of the build (barcli.export.rhino), read back by rhino3dm
    rhino3dm = pytest.importorskip("rhino3dm")
    assert main(["export", "3dm", str(d / "plan.json"), "--design", str(d / "design.json"), "-o",
                 str(d / "build.3dm"), "--cell", "abb_irb4600_40_255_track"]) == 0
    model = rhino3dm.File3dm.Read(str(d / "build.3dm"))
    assert model is not None and len(model.Objects) >= len(plan.steps)


# ----------------------------------------------------------------------------------------- broken

def test_element_twice_and_missing(planned):
    plan, net, _ = planned
    steps = list(plan.steps)
    steps[2] = steps[2].model_copy(update={"element": steps[1].element})
    bad = plan.model_copy(update={"steps": steps})
    rep = _check(bad, net, collisions=False, deformation=False)
    msgs = [p.line() for p in rep.problems if p.kind == "sequence"]
    assert any(f"step 3 (element {steps[1].element})" in m and "built twice (also at step 2)" in m for m in msgs)
    assert any(f"never built: {plan.steps[2].element}" in m for m in msgs)


def test_broken_join(planned):
    plan, net, _ = planned
    si, ai = 2, 2  # a transfer in the middle of the build
    q, t = _arrays(plan.steps[si].actions[ai].trajectory)
    q = q.copy()
    q[0, 2] += 0.01
    bad = _with_action(plan, si, ai, trajectory=_with_points(plan.steps[si].actions[ai].trajectory, q=q))
    rep = _check(bad, net, collisions=False, deformation=False)
    joins = [p for p in rep.problems if p.kind == "join"]
    assert len(joins) == 1 and (joins[0].step, joins[0].action) == (plan.steps[si].index, ai)
    assert "0.01" in joins[0].message and "joint_2" in joins[0].message


def test_joint_limit_exceeded(planned):
    plan, net, _ = planned
    cell, kin = cell_and_kin()
    si, ai = _longest(plan, "transfer")
    tr = plan.steps[si].actions[ai].trajectory
    q, t = _arrays(tr)
    q = q.copy()
    k = len(q) // 2
    q[k, 5] = kin.upper[5] + 0.02  # joint_5 past its upper limit
    rep = _check(_with_action(plan, si, ai, trajectory=_with_points(tr, q=q)), net, collisions=False,
                 deformation=False)
    lim = [p for p in rep.problems if p.kind == "limits"]
    assert len(lim) == 1 and lim[0].step == plan.steps[si].index and "joint_5" in lim[0].message
    assert lim[0].time == pytest.approx(t[k], abs=1e-9)


def test_velocity_limit_exceeded(planned):
    plan, net, _ = planned
    si, ai = _longest(plan, "transfer")
    tr = plan.steps[si].actions[ai].trajectory
    _, t = _arrays(tr)
    rep = _check(_with_action(plan, si, ai, trajectory=_with_points(tr, t=t * 0.7)), net, collisions=False,
                 deformation=False)
    kinds = {(p.kind, p.step, p.action) for p in rep.problems}
    assert ("velocity", plan.steps[si].index, ai) in kinds


def test_acceleration_limit_exceeded_at_legal_speed(planned):
    """Shrink time so accelerations (~1/k^2) exceed their limits while velocities (~1/k) stay legal."""
    plan, net, _ = planned
    _, kin = cell_and_kin()
    for si, s in enumerate(plan.steps):
        for ai, a in enumerate(s.actions):
            if not a.trajectory or len(a.trajectory.points) < 3:
                continue
            q, t = _arrays(a.trajectory)
            v, acc = finite_differences(q, t)
            rv = np.max(np.abs(v) / kin.max_velocity)
            ra = np.max(np.abs(acc) / kin.max_acceleration)
            k = math.sqrt(ra / 1.2)  # accelerations 1.2x over
            if rv < 0.95 * k:
                rep = _check(_with_action(plan, si, ai, trajectory=_with_points(a.trajectory, t=t * k)), net,
                             collisions=False, deformation=False)
                kinds = {(p.kind, p.step, p.action) for p in rep.problems}
                assert ("acceleration", s.index, ai) in kinds
                assert not any(p.kind == "velocity" for p in rep.problems)
                return
    pytest.fail("no action whose velocities stay legal when its accelerations are 1.2x over")


def test_untimed_plan(planned):
    plan, net, _ = planned
    si, ai = _longest(plan, "transfer")
    tr = plan.steps[si].actions[ai].trajectory
    rep = _check(_with_action(plan, si, ai, trajectory=_with_points(tr, t=np.zeros(len(tr.points)))), net,
                 collisions=False, deformation=False)
    assert any(p.kind == "timing" and p.step == plan.steps[si].index for p in rep.problems)


def test_collision_with_the_built_structure(planned):
    """Step k's transit goes through the configuration that placed element k-1: the gripper comes within the
    clearance of it on the way there (the first sample that breaks the rule is reported)."""
    plan, net, _ = planned
    _, kin = cell_and_kin()
    k = 3
    prev = plan.steps[k - 1]
    place = [a for a in prev.actions if a.template == "place" and a.attached is not None][-1]
    q_release = np.array(place.trajectory.points[-1].joint_values)
    ai = next(i for i, a in enumerate(plan.steps[k].actions) if a.template == "transit")
    tr = plan.steps[k].actions[ai].trajectory
    q, _ = _arrays(tr)
    via = tr.model_copy(update={"points": [tr.points[0].model_copy(update={"joint_values": list(map(float, v))})
                                           for v in (q[0], q_release, q[-1])]})
    timed = time_trajectory(via, kin)
    rep = _check(_with_action(plan, k, ai, trajectory=timed), net, deformation=False)
    col = [p for p in rep.problems if p.kind in ("collision", "clearance")]
    assert col, [p.line() for p in rep.problems]
    assert all(p.kind in ("collision", "clearance") for p in rep.problems)  # timing, joins, limits still fine
    assert "phase transit (clear): tool - " in col[0].message
    assert col[0].step == plan.steps[k].index and col[0].action == ai
    assert f"element {prev.element}" in col[0].message
    assert 0 < col[0].time <= timed.points[-1].time_from_start.seconds


def test_held_bar_not_where_the_design_says(planned):
    plan, net, _ = planned
    si = 1
    acts = list(plan.steps[si].actions)
    held = [i for i, a in enumerate(acts) if a.attached is not None]
    g = acts[held[0]].grasp
    moved = g.model_copy(update={"point": (g.point[0] + 0.03, g.point[1], g.point[2])})
    for i in held:  # the same wrong grasp all along: the bar lands 30 mm off its axis
        acts[i] = acts[i].model_copy(update={"grasp": moved})
    steps = list(plan.steps)
    steps[si] = steps[si].model_copy(update={"actions": acts})
    rep = _check(plan.model_copy(update={"steps": steps}), net, deformation=False)
    grasp = [p for p in rep.problems if p.kind == "grasp"]
    assert len(grasp) == 1 and grasp[0].step == plan.steps[si].index and "30.0 mm" in grasp[0].message
    assert grasp[0].action == held[-1]
    # a grasp that changes while held: the bar would slip
    bad = _with_action(plan, si, held[-1], grasp=moved)
    rep = _check(bad, net, collisions=False, deformation=False)
    assert any(p.kind == "grasp" and "changes while the bar is held" in p.message for p in rep.problems)


def test_deformation_over_tolerance_and_unstable_order(planned, capsys):
    plan, net, d = planned
    model = StructuralModel.from_network(net)
    defl = [model.analyze(plan.sequence[:k + 1]).max_displacement for k in range(len(plan.sequence))]
    tol = 0.5 * max(defl)
    rep = _check(plan, net, tolerance=tol, collisions=False)
    over = [p.step for p in rep.problems if p.kind == "deformation"]
    assert over == [plan.steps[k].index for k in range(len(defl)) if defl[k] > tol]
    # CLI: exit 1, a line naming the step
    code = main(["check", str(d / "plan.json"), "--design", str(d / "design.json"), "--cell",
                 "abb_irb4600_40_255_track", "--tolerance", repr(tol), "--no-collisions"])
    err = capsys.readouterr().err
    assert code == 1 and f"step {over[0] + 1} (element {plan.steps[over[0]].element})" in err and "deformation" in err
    code = main(["check", str(d / "plan.json"), "--design", str(d / "design.json"), "--cell",
                 "abb_irb4600_40_255_track", "--tolerance", repr(tol), "--no-collisions", "--format", "json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 1 and doc["sound"] is False
    assert [p["step"] for p in doc["problems"] if p["kind"] == "deformation"] == over
    # a floating first element: build an ungrounded bar first
    grounded = net.grounded_bar_ids()
    floating = next(e for e in plan.sequence if e not in grounded)
    order = [floating] + [e for e in plan.sequence if e != floating]
    by_el = {s.element: s for s in plan.steps}
    steps = [by_el[e].model_copy(update={"index": i}) for i, e in enumerate(order)]
    rep = _check(plan.model_copy(update={"steps": steps, "sequence": order}), net, collisions=False)
    unstable = [p for p in rep.problems if p.kind == "deformation"]
    assert unstable and unstable[0].step == 0 and "not stable" in unstable[0].message


def test_collision_steps_are_finer_than_the_planners():
    from barcli.export.check import DEFAULT_ANGLE_STEP, DEFAULT_RESOLUTION, finer_than_planner
    from barcli.model import Plan

    assert finer_than_planner(Plan(), None, None) == (DEFAULT_RESOLUTION, DEFAULT_ANGLE_STEP)
    from barcli import collision

    assert DEFAULT_RESOLUTION < collision.DEFAULT_RESOLUTION and DEFAULT_ANGLE_STEP < collision.DEFAULT_ANGLE_STEP
    fine = Plan(meta={"collision_resolution": 0.004, "collision_angle_step": math.radians(0.2)})
    assert finer_than_planner(fine, None, None) == pytest.approx((0.002, math.radians(0.1)))
    assert finer_than_planner(fine, 0.003, None)[0] == 0.003  # an explicit value wins


# ------------------------------------------------------------------------------------- TCP paths

def _pybullet_tcp(kin, configs):
    """TCP poses of ``configs`` (kin's joint order) by PyBullet's forward kinematics of the cell's URDF
    (tool0 link state, float32) times the tool's TCP frame: independent of barcli's chain."""
    import tempfile
    import xml.etree.ElementTree as ET
    from pathlib import Path

    import pybullet

    from barcli.robot.urdf import resolved_urdf_element

    assert np.allclose(kin.cell.base_frame.matrix(), np.eye(4))  # the URDF root is the world
    tcp = kin.cell.tool.tcp_frame.matrix()
    out = []
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "robot.urdf"
        f.write_text(ET.tostring(resolved_urdf_element(kin.urdf.path), encoding="unicode"))
        cid = pybullet.connect(pybullet.DIRECT)
        try:
            rid = pybullet.loadURDF(str(f), useFixedBase=True, physicsClientId=cid)
            info = [pybullet.getJointInfo(rid, i, physicsClientId=cid) for i in range(pybullet.getNumJoints(rid, physicsClientId=cid))]
            jidx = {i[1].decode(): i[0] for i in info}
            tool0 = next(i[0] for i in info if i[12].decode() == "tool0")
            for q in configs:
                for name, v in zip(kin.joint_names, q):
                    pybullet.resetJointState(rid, jidx[name], float(v), physicsClientId=cid)
                st = pybullet.getLinkState(rid, tool0, computeForwardKinematics=True, physicsClientId=cid)
                T = np.eye(4)
                T[:3, :3] = np.array(pybullet.getMatrixFromQuaternion(st[5])).reshape(3, 3)
                T[:3, 3] = st[4]
                out.append(T @ tcp)
        finally:
            pybullet.disconnect(cid)
    return np.array(out)


def test_plan_carries_the_tcp_path_of_every_cartesian_action(planned, tmp_path):
    """barcli plan stores Action.tcp_path on pick / place approach / place retreat (the actions the
    timing moves at a TCP speed), none on transit / transfer; every point is the TCP of its trajectory
    point by PyBullet's FK; a place approach ends where the grasp puts the bar on its design axis;
    export 3dm (no --cell) draws one polyline per Cartesian action."""
    r3 = pytest.importorskip("rhino3dm")
    from barcli.export.rhino import write_3dm
    from barcli.export.timing import time_parameterize_plan
    from barcli.model import PlanRequest

    plan, net, d = planned
    _, kin = cell_and_kin()
    cartesian = free = 0
    approaches = 0
    for step in plan.steps:
        for act in step.actions:
            phase = act.parameters.get("phase")
            if act.template in ("transit", "transfer"):
                assert act.tcp_path is None
                free += 1
                continue
            assert act.template in ("pick", "place") and act.tcp_path is not None, (act.template, phase)
            cartesian += 1
            q, _ = _arrays(act.trajectory)
            q = q[:, [act.trajectory.joint_names.index(n) for n in kin.joint_names]]
            assert len(act.tcp_path) == len(q)
            T = _pybullet_tcp(kin, q)
            assert np.abs(np.asarray(act.tcp_path) - T[:, :3, 3]).max() < 1e-6  # float32 of ~2 m
            if act.template == "place" and phase == "insert":
                approaches += 1
                G = act.grasp.matrix()  # bar frame in the TCP frame
                bar = net.bar(step.element)
                p0, p1 = np.asarray(bar.axis.start), np.asarray(bar.axis.end)
                axis = (p1 - p0) / np.linalg.norm(p1 - p0)
                R_bar = T[-1, :3, :3] @ G[:3, :3]  # the bar's frame at the end, its roll about the axis free
                assert abs(abs(R_bar[:, 0] @ axis) - 1.0) < 1e-6
                design = np.eye(4)
                design[:3, :3], design[:3, 3] = R_bar, 0.5 * (p0 + p1)
                expected = (design @ np.linalg.inv(G))[:3, 3]
                assert np.linalg.norm(np.asarray(act.tcp_path[-1]) - expected) < 1e-6
    assert cartesian >= 3 * len(plan.steps) and free >= 2 * len(plan.steps) and approaches == len(plan.steps)
    # re-timing densifies the trajectories: their TCP paths follow
    slow = time_parameterize_plan(plan, kin, PlanRequest(speed_factor=0.5))
    for step in slow.steps:
        for act in step.actions:
            assert (act.tcp_path is None) == (act.template in ("transit", "transfer"))
            if act.tcp_path is not None:
                assert len(act.tcp_path) == len(act.trajectory.points)
    out = tmp_path / "build.3dm"
    write_3dm(plan, net, out)  # no cell: the polylines come from the plan
    model = r3.File3dm.Read(str(out))
    curves = [o.Geometry for o in model.Objects if o.Attributes.Name.startswith("tcp path")]
    stored = [a.tcp_path for s in plan.steps for a in s.actions if a.tcp_path is not None and len(a.tcp_path) > 1]
    assert len(curves) == len(stored) > 0
    for c, path in zip(curves, stored):
        assert c.PointCount == len(path)
        assert np.allclose([[c.Point(i).X, c.Point(i).Y, c.Point(i).Z] for i in range(c.PointCount)], path,
                           atol=1e-12)


def test_stale_tcp_path_is_a_problem(planned):
    """A TCP path that is not the TCP of its trajectory (an edited or re-timed file) would mislead
    Rhino and Grasshopper: check names the action and the point."""
    plan, net, _ = planned
    si, ai = next((si, ai) for si, s in enumerate(plan.steps) for ai, a in enumerate(s.actions)
                  if a.tcp_path is not None and len(a.tcp_path) > 3)
    path = [tuple(p) for p in plan.steps[si].actions[ai].tcp_path]
    path[2] = (path[2][0], path[2][1], path[2][2] + 0.01)
    rep = _check(_with_action(plan, si, ai, tcp_path=path), net, collisions=False, deformation=False)
    tcp = [p for p in rep.problems if p.kind == "tcp path"]
    assert len(tcp) == 1 and tcp[0].step == plan.steps[si].index and tcp[0].action == ai
    assert tcp[0].message == "point 2 is 10 mm from the TCP of its configuration"
    short = _check(_with_action(plan, si, ai, tcp_path=path[:-1]), net, collisions=False, deformation=False)
    assert [p.message for p in short.problems if p.kind == "tcp path"] == [
        f"{len(path) - 1} TCP points for {len(path)} trajectory points"]
    assert not [p for p in _check(plan, net, collisions=False, deformation=False).problems if p.kind == "tcp path"]
