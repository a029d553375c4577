"""The Grasshopper round trip on shared cases: gh_bridge export -> barcli validate -> barcli plan
(through gh_bridge's runner, as the Plan component runs it) -> gh_bridge import -> the same bars in
the same places, in the planned order; then the plan's picture and Rhino file."""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

# gh_bridge is not an installed package (it goes to Rhino, not to site-packages): import it from the checkout
_sys.path.insert(0, str(_Path(__file__).resolve().parents[1]))

import json
import math
from pathlib import Path

import numpy as np
import pytest

from gh_bridge.cell import export_robot_cell
from gh_bridge.envelopes import write_json
from gh_bridge.network import export_bar_network
from gh_bridge.plan_view import read_plan
from test_gh_bridge_components import rhino  # noqa: F401  (the stand-in Rhino modules, a fixture)
from gh_bridge.runner import plan_args, python_barcli, run_barcli

# the paper's cell as the reference implementation sets it up (bench/cases/SOURCES.md): table box
# x 0.648-3.087 m, y -5.02 to -0.635 m, top at z 0.004 m; gripper body and fingers (tool0 frame)
TABLE = (((1.8675, -2.8275, -0.048), (1, 0, 0), (0, 1, 0)), (2.439, 4.385, 0.104))
GRIPPER = [(((0, 0, 0.02), (1, 0, 0), (0, 1, 0)), (0.15, 0.15, 0.04)),
           (((0, 0, 0.14), (1, 0, 0), (0, 1, 0)), (0.1, 0.2, 0.2)),
           (((0, 0.0195, 0.305), (1, 0, 0), (0, 1, 0)), (0.04, 0.012, 0.13)),
           (((0, -0.0195, 0.305), (1, 0, 0), (0, 1, 0)), (0.04, 0.012, 0.13))]


def _placed_lines(shared_cases: Path, name: str):
    """The case's bar axes moved into the cell as bench/cases/cases.json says (yaw about the base point)."""
    case = json.loads((shared_cases / f"{name}.json").read_text())
    pl = json.loads((shared_cases / "cases.json").read_text())["cases"][name]["placement"]
    pts = np.array([p for b in case["bars"] for p in (b["start"], b["end"])])
    base = np.array([pts[:, 0].mean(), pts[:, 1].mean(), pts[:, 2].min()])
    target = np.asarray(pl["build_plate_center"]) + [0, 0, case["bars"][0]["radius"] + pl["bottom_buffer"]]
    c, s = math.cos(pl["yaw"]), math.sin(pl["yaw"])
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

    def tr(p):
        return tuple(float(v) for v in R @ (np.asarray(p) - base) + target)

    return case, [(tr(b["start"]), tr(b["end"])) for b in case["bars"]]


@pytest.fixture(scope="module")
def cell_file(tmp_path_factory):
    doc = export_robot_cell(track=True, robot_model="abb_irb4600_40_255_track", obstacles=[TABLE],
                            tool_collision=GRIPPER, floor_z=0.0, name="paper cell from gh_bridge")
    return write_json(str(tmp_path_factory.mktemp("cell") / "cell.json"), doc)


def _round_trip(shared_cases, tmp_path, cell_file, name, no_motion):
    case, lines = _placed_lines(shared_cases, name)
    design = write_json(str(tmp_path / f"{name}.json"), export_bar_network(
        lines, [b["radius"] for b in case["bars"]], grounded=[b["grounded"] for b in case["bars"]], name=name))
    res = run_barcli(["validate", design, cell_file], timeout=120, command=python_barcli())
    assert res.returncode == 0, res.stdout + res.stderr
    plan_path = str(tmp_path / "plan.json")
    progress = []
    res = run_barcli(plan_args(design, cell_file, plan_path, no_motion=no_motion), timeout=300,
                     command=python_barcli(), on_line=lambda s, ln: progress.append(ln))
    assert res.ok, res.summary() + "\n" + "\n".join(res.stderr[-10:])
    assert any("elements" in ln for ln in progress)  # the progress display reached the component
    view = read_plan(plan_path)  # the plan names the design; gh_bridge finds and reads it
    return case, lines, view, plan_path


@pytest.fixture(scope="module")
def planned(shared_cases, tmp_path_factory, cell_file):
    """Round trips, each planned once for this module: 1_exp_tets with motion, the Column without (the
    Short Arch has two bars 0.52 mm apart without a joint: no plan keeps the 1 mm clearance)."""
    cache = {}

    def get(name, no_motion):
        if (name, no_motion) not in cache:
            cache[name, no_motion] = _round_trip(shared_cases, tmp_path_factory.mktemp(name), cell_file, name, no_motion)
        return cache[name, no_motion]

    return get


@pytest.mark.parametrize("name, no_motion", [("1_exp_tets", False), ("SP_column", True)])
def test_round_trip_same_bars_in_planned_order(planned, name, no_motion):
    case, lines, view, _ = planned(name, no_motion)
    n = len(case["bars"])
    assert view.status == "solved" and sorted(view.sequence) == list(range(n))
    # the same bars, in the same places, in the planned order: exactly the exported axes
    assert view.lines_in_order() == [lines[e] for e in view.sequence]
    assert [view.built_after_step(k) for k in range(n)] == [view.sequence[:k + 1] for k in range(n)]
    d = view.deformations()
    assert all(x is not None and 0 <= x <= 0.005 for x in d)  # the Column's tolerance, 5 mm
    if no_motion:
        # --no-motion: only the primitives' end poses, untimed; gh_bridge plays them at 1 s per point
        assert view.segments and all(len(seg.times) <= 2 for seg in view.segments)
        assert view.total_time == pytest.approx(sum(len(seg.times) - 1 for seg in view.segments))
        assert any("untimed" in note for note in view.notes)
        return
    # with motion: the robot configuration at the end of each step is the end of its last trajectory
    assert view.joint_names == ["track", "joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6"]
    assert view.total_time > 1.0
    for seg in view.segments[:10]:
        jv = view.joint_values_at(seg.end)
        assert [jv[nm] for nm in seg.names] == pytest.approx(seg.values[-1], abs=1e-9)
    # the plan's TCP paths (Action.tcp_path): every step's place approach and retreat, no free motion
    per_step: dict = {}
    for step, element, template, pts in view.tcp_paths:
        assert template in ("pick", "place") and len(pts) > 1 and element == view.sequence[step]
        per_step[step] = per_step.get(step, 0) + 1
    assert sorted(per_step) == list(range(n)) and min(per_step.values()) >= 2


def test_plan_import_component_draws_the_tcp_paths_of_a_motion_plan(planned, rhino):
    """Plan Import's TCPPaths output on a plan made by barcli plan with motion: one polyline per
    stored Cartesian path (it was always empty before plans carried them)."""
    from test_gh_bridge_components import _run

    _, _, view, plan_path = planned("1_exp_tets", False)
    out, comp = _run("PlanImport", {"File": plan_path})
    assert not [m for m in comp.messages if m[0] == "error"]
    assert len(out["TCPPaths"]) == len(view.tcp_paths) >= 2 * len(view.sequence)
    first = view.tcp_paths[0][3]
    assert len(out["TCPPaths"][0]) == len(first)
    assert (out["TCPPaths"][0][0].X, out["TCPPaths"][0][0].Z) == pytest.approx((first[0][0], first[0][2]))


def test_real_plan_renders_and_exports_3dm(planned, tmp_path, cell_file):
    """The planned 1_exp_tets as a picture and as a Rhino file; at the end of each place insertion
    the TCP (forward kinematics of the plan's trajectory, in the 3dm) lies on the bar's axis."""
    r3 = pytest.importorskip("rhino3dm")
    import matplotlib.image as mpimg

    from barcli.cli.main import main as barcli_main
    from barcli.export.render import load_plan_and_design
    from barcli.export.rhino import write_3dm
    from barcli.robot import load_cell

    case, lines, view, plan_path = planned("1_exp_tets", False)
    png = tmp_path / "sequence.png"
    assert barcli_main(["render", plan_path, "-o", str(png), "--dpi", "50"]) == 0
    assert mpimg.imread(png).shape[:2] == (280, 600)
    plan, net, _ = load_plan_and_design(plan_path)
    out = tmp_path / "build.3dm"
    write_3dm(plan, net, out)  # no cell: the plan holds its TCP paths
    model = r3.File3dm.Read(str(out))
    layers = {l.Index: l.Name for l in model.Layers}
    assert len(model.Layers) == 1 + len(plan.sequence)
    for k, e in enumerate(plan.sequence):
        layer = f"step {k + 1:03d} (bar {e})"
        objs = [o for o in model.Objects if layers[o.Attributes.LayerIndex] == layer]
        assert [o.Attributes.Name for o in objs if o.Attributes.Name.startswith("bar")] == [f"bar {e}"]
        places = [o.Geometry for o in objs if o.Attributes.Name == "tcp path place insert"]
        assert places, f"no place TCP path in {layer}"
        p, q = (np.asarray(x) for x in lines[e])
        u = (q - p) / np.linalg.norm(q - p)

        def off_axis(pt):
            v = np.array([pt.X, pt.Y, pt.Z]) - p
            return float(np.linalg.norm(v - u * (v @ u)))

        assert min(off_axis(c.Point(c.PointCount - 1)) for c in places) < 1e-6


def test_live_loop_watch_and_plan_import(shared_cases, tmp_path, cell_file):
    """Bar Network Export rewrites the design while `barcli watch` runs (started as the Plan component
    starts barcli); Plan Import's cache sees each new plan: all 6 bars, then the 5 left."""
    import time

    from gh_bridge.plan_view import PlanCache
    from gh_bridge.runner import BackgroundRun

    case, lines = _placed_lines(shared_cases, "1_exp_tets")
    radii = [b["radius"] for b in case["bars"]]
    grounded = [b["grounded"] for b in case["bars"]]
    design = str(tmp_path / "design.json")
    write_json(design, export_bar_network(lines, radii, grounded=grounded))
    plan_path = str(tmp_path / "plan.json")
    job = BackgroundRun(["watch", design, "--cell", cell_file, "-o", plan_path, "--max-runs", "2",
                         "--interval", "0.05"], timeout=120, command=python_barcli())
    cache = PlanCache()

    def wait_for(pred):
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and job.running:
            try:
                view = cache.get(plan_path, design)
                if pred(view):
                    return view
            except Exception:  # noqa: BLE001 - no plan yet
                pass
            time.sleep(0.05)
        view = cache.get(plan_path, design)
        assert pred(view), job.tail()
        return view

    first = wait_for(lambda v: len(v.sequence) == 6)
    assert first.status == "solved" and sorted(first.sequence) == list(range(6))
    drop = next(k for k in reversed(first.sequence) if not grounded[k])  # a late, ungrounded bar
    keep = [k for k in range(6) if k != drop]
    write_json(design, export_bar_network([lines[k] for k in keep], [radii[k] for k in keep],
                                          grounded=[grounded[k] for k in keep], ids=keep))
    second = wait_for(lambda v: v.sequence != first.sequence)
    assert sorted(second.sequence) == keep and drop not in second.bar_lines
    assert [second.bar_lines[e] for e in second.sequence] == [lines[e] for e in second.sequence]
    res = job.wait(60)
    assert res is not None and res.returncode == 0, job.tail()
    assert cache.reloads >= 2


def test_extrusion_round_trip_tcp_follows_each_element(shared_cases, tmp_path):
    """four-frame drawn as an extrusion design, planned with motion in the desk cell: the plan
    brings back the same elements, and each extrude motion's TCP runs from node to node."""
    from barcli.export.rhino import tcp_paths
    from barcli.model import load_document
    from barcli.robot import load_cell

    case = json.loads((shared_cases / "four-frame.json").read_text())
    pts = np.array([p for b in case["bars"] for p in (b["start"], b["end"])])
    base = np.array([pts[:, 0].mean(), pts[:, 1].mean(), pts[:, 2].min()])
    # the desk cell's place for the small frames (robots/README.md): base point at (0.35, 0, 0)
    lines = [tuple(tuple(float(v) for v in np.asarray(p) - base + [0.35, 0, 0]) for p in (b["start"], b["end"]))
             for b in case["bars"]]
    doc = export_bar_network(lines, [b["radius"] for b in case["bars"]], grounded=[b["grounded"] for b in case["bars"]],
                             process="extrusion", name="four-frame")
    design = write_json(str(tmp_path / "design.json"), doc)
    plan_path = str(tmp_path / "plan.json")
    res = run_barcli(plan_args(design, "abb_irb120_3_58/extruder", plan_path), timeout=300, command=python_barcli())
    assert res.ok, res.summary()
    view = read_plan(plan_path)
    assert sorted(view.sequence) == [0, 1, 2, 3]
    assert view.lines_in_order() == [lines[e] for e in view.sequence]
    nodes = {n["id"]: np.asarray(n["point"]["data"]) for n in doc["data"]["nodes"]}
    plan = load_document(plan_path, "Plan")
    paths = tcp_paths(plan, load_cell("abb_irb120_3_58/extruder"))
    extrudes = [a for s in plan.steps for a in s.actions if a.direction is not None]
    assert len(extrudes) == 4
    for step in plan.steps:
        act = next(a for a in step.actions if a.direction is not None)
        pts = [p for t, p in paths[step.element] if t == "extrude"]
        done = [p for p in pts if np.linalg.norm(p[0] - nodes[act.direction[0]]) < 1e-6]
        assert done and np.linalg.norm(done[0][-1] - nodes[act.direction[1]]) < 1e-6
        assert set(act.direction) == set(doc["data"]["bars"][step.element]["nodes"])
