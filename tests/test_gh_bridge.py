"""gh_bridge logic (pure Python): network and cell export against barcli's model and the shared
cases, plan import on a hand-made Plan, and the subprocess runner."""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

# gh_bridge is not an installed package (it goes to Rhino, not to site-packages): import it from the checkout
_sys.path.insert(0, str(_Path(__file__).resolve().parents[1]))

import json
import math
import random
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from barcli.cli.main import main as barcli_main
from barcli.importers import import_file
from barcli.model import (Action, Duration, JointTrajectory, JointTrajectoryPoint, Plan, Step, dumps_document,
                          parse_document, segment_segment_distance, to_document)
from gh_bridge.cell import GRIPPER_TCP_Z_M, export_robot_cell, obj_text, write_robot_cell
from gh_bridge.colours import VIRIDIS, order_colours, ramp
from gh_bridge.contacts import detect_contacts, merge_nodes
from gh_bridge.envelopes import dumps, write_json
from gh_bridge.geometry import closest_points_segments
from gh_bridge.network import ExportInputError, export_bar_network, joint_overlaps
from gh_bridge.plan_view import PlanCache, PlanReadError, read_plan
from gh_bridge.runner import BackgroundRun, plan_args, python_barcli, run_barcli

ASSEMBLY = ["1_exp_tets", "2_tets", "3_tets", "4_tets", "IA_Arch_subset_4_tets", "IT_arch", "SP_arch", "SP_column",
            "topopt_vault_tiny_S10"]
EXTRUSION = ["four-frame", "simple_frame", "topopt-101_tiny", "klein_bottle_trail", "topopt-100", "C_shape"]
# The vault is not tangent: its contacts are 30-100 mm connector segments between bar ends
# (bench/cases/SOURCES.md), the largest gap beyond r1 + r2 is 74 mm and the nearest
# non-contact pair is 110 mm apart, so a 90 mm tolerance finds exactly its contacts.
TOLERANCE = {"topopt_vault_tiny_S10": 0.09}
# 2/3/4_tets: bars 3 and 6 overlap by 2.41 mm (axes 3.93 mm apart, radii sum 6.34 mm) with no
# contact in the file; geometry says they touch, so the export joins them and validate rejects it.
OVERLAPPING = {"2_tets": {(3, 6)}, "3_tets": {(3, 6)}, "4_tets": {(3, 6)}}


def _case(shared_cases: Path, name: str) -> dict:
    return json.loads((shared_cases / f"{name}.json").read_text())


def _export_case(case: dict, **kw) -> dict:
    bars = case["bars"]
    return export_bar_network([(b["start"], b["end"]) for b in bars], [b["radius"] for b in bars],
                              grounded=[b["grounded"] for b in bars], process=case["process"], name=case["name"],
                              tolerance=TOLERANCE.get(case["name"]), **kw)


# -- geometry --------------------------------------------------------------------------------

def test_closest_points_agree_with_barcli_numpy_segment_distance():
    rng = random.Random(7)
    worst = 0.0
    for _ in range(2000):
        p1, q1, p2, q2 = ([rng.uniform(-1, 1) for _ in range(3)] for _ in range(4))
        d, c1, c2, s, t = closest_points_segments(p1, q1, p2, q2)
        d_ref, s_ref, t_ref = segment_segment_distance(p1, q1, p2, q2)
        worst = max(worst, abs(d - d_ref))
        assert math.dist(c1, c2) == pytest.approx(d, abs=1e-15)
        assert math.dist(c1, np.add(p1, s * np.subtract(q1, p1))) < 1e-12
    assert worst < 1e-12


def test_closest_points_analytic_cases():
    # skew perpendicular axes: x axis at z=0 and a y-parallel segment at x=0.3, z=0.2
    d, c1, c2, s, t = closest_points_segments((0, 0, 0), (1, 0, 0), (0.3, -1, 0.2), (0.3, 1, 0.2))
    assert d == pytest.approx(0.2, abs=1e-15) and c1 == pytest.approx((0.3, 0, 0)) and c2 == pytest.approx((0.3, 0, 0.2))
    assert (s, t) == pytest.approx((0.3, 0.5))
    # parallel, overlapping over x in [0.4, 1]: the joint goes to the middle of the overlap, x = 0.7
    d, c1, c2, _, _ = closest_points_segments((0, 0, 0), (1, 0, 0), (0.4, 0.05, 0), (1.6, 0.05, 0))
    assert d == pytest.approx(0.05) and c1 == pytest.approx((0.7, 0, 0)) and c2 == pytest.approx((0.7, 0.05, 0))
    # collinear end to end: they meet at the shared end
    d, c1, c2, _, _ = closest_points_segments((0, 0, 0), (1, 0, 0), (2, 0, 0), (1, 0, 0))
    assert d == 0.0 and c1 == pytest.approx((1, 0, 0)) and c2 == pytest.approx((1, 0, 0))
    # parallel without overlap: nearest ends, 0.5 apart along x and 0.1 across
    d, c1, c2, _, _ = closest_points_segments((0, 0, 0), (1, 0, 0), (1.5, 0.1, 0), (2.5, 0.1, 0))
    assert c1 == pytest.approx((1, 0, 0)) and c2 == pytest.approx((1.5, 0.1, 0)) and d == pytest.approx(math.hypot(0.5, 0.1))


def test_detect_contacts_sweep_equals_all_pairs():
    rng = random.Random(3)
    segs, radii = [], []
    for _ in range(150):
        p = [rng.uniform(0, 1) for _ in range(3)]
        segs.append((tuple(p), tuple(c + rng.uniform(-0.3, 0.3) for c in p)))
        radii.append(rng.uniform(0.005, 0.03))
    found = {(i, j) for i, j, *_ in detect_contacts(segs, radii, 0.01)}
    brute = {(i, j) for i in range(150) for j in range(i + 1, 150)
             if segment_segment_distance(*segs[i], *segs[j])[0] <= radii[i] + radii[j] + 0.01}
    assert found == brute and len(found) > 20


def test_merge_nodes_tolerance():
    pts = [(0, 0, 0), (1e-6, 0, 0), (0, 0, 2e-5), (1, 1, 1), (1, 1, 1 + 9e-6)]
    nodes, idx = merge_nodes(pts, 1e-5)
    assert idx == [0, 0, 1, 2, 2] and nodes[0] == (0, 0, 0) and nodes[2] == (1, 1, 1)


# -- network export on the shared cases -----------------------------------------------------

@pytest.mark.parametrize("name", ASSEMBLY + EXTRUSION)
def test_export_matches_shared_contacts_and_barcli_model(shared_cases, name, tmp_path):
    case = _case(shared_cases, name)
    doc = _export_case(case)
    kind, model = parse_document(doc)
    assert kind == "BarNetwork"
    assert dumps(doc) == dumps_document(model), "gh_bridge must write what barcli itself would write"
    got = {tuple(j["bars"]): j for j in doc["data"]["joints"]}
    ref = {tuple(c["bars"]): c for c in case["contacts"]}
    assert set(got) - set(ref) == OVERLAPPING.get(name, set())
    assert set(ref) <= set(got)
    # the neutral files are rounded to 1e-6 m, so closest points of the rounded axes differ from
    # the file's (rounded) points by rounding only; the full-precision check is the next test
    worst = max(math.dist(a["data"], b) for k in ref for a, b in zip(got[k]["points"], ref[k]["points"]))
    assert worst < 2e-6
    assert {s["bar"] for s in doc["data"]["supports"]} == {b["id"] for b in case["bars"] if b["grounded"]}
    path = write_json(str(tmp_path / f"{name}.json"), doc)
    code = barcli_main(["validate", path])
    assert code == (1 if name in OVERLAPPING else 0)


def test_overlapping_joint_is_reported(shared_cases, capsys, tmp_path):
    doc = _export_case(_case(shared_cases, "2_tets"))
    over = joint_overlaps(doc)
    assert [(a, b) for a, b, _ in over] == [(3, 6)]
    assert over[0][2] == pytest.approx(2.41e-3, abs=0.01e-3)
    barcli_main(["validate", write_json(str(tmp_path / "t.json"), doc)])
    cap = capsys.readouterr()
    assert "$.data.joints[13]: bars 3 and 6 are joined but penetrate each other by 2.41 mm" in cap.out + cap.err


@pytest.mark.parametrize("name", ["SP_arch", "IT_arch", "SP_column", "1_exp_tets", "topopt_vault_tiny_S10"])
def test_contact_points_full_precision_against_raw_files(shared_cases, name):
    """From the raw coop_assembly files (mm, full precision): same pairs, points within 1e-9 m."""
    net = import_file(shared_cases / "raw" / "coop_assembly" / f"{name}.json")
    doc = export_bar_network([(b.axis.start, b.axis.end) for b in net.bars], [b.radius for b in net.bars],
                             grounded=[b.id in net.grounded_bar_ids() for b in net.bars],
                             tolerance=TOLERANCE.get(name))
    got = {tuple(j["bars"]): j["points"] for j in doc["data"]["joints"]}
    ref = {j.bars: j.points for j in net.joints}
    assert set(got) == set(ref)
    worst = max(math.dist(a["data"], b) for k in ref for a, b in zip(got[k], ref[k]))
    assert worst < 1e-9
    # the support convention: lower axis end, connector of one radius
    sup = {s.bar: s for s in net.supports}
    for s in doc["data"]["supports"]:
        assert math.dist(s["point"]["data"], sup[s["bar"]].point) < 1e-12
        assert s["connector_length"] == pytest.approx(sup[s["bar"]].connector_length)


def test_extrusion_nodes_match_file(shared_cases):
    case = _case(shared_cases, "topopt-101_tiny")
    doc = _export_case(case)
    nodes = {n["id"]: n["point"]["data"] for n in doc["data"]["nodes"]}
    file_nodes = {n["id"]: n["point"] for n in case["nodes"]}
    for j, c in zip(sorted(doc["data"]["joints"], key=lambda j: j["bars"]), sorted(case["contacts"], key=lambda c: c["bars"])):
        assert j["bars"] == c["bars"] and j["kind"] == "ball"
        assert nodes[j["node"]] == file_nodes[c["node"]]
    assert len(doc["data"]["nodes"]) == case["meta"]["n_nodes"]


def test_millimetres_give_the_same_network_in_metres(shared_cases):
    case = _case(shared_cases, "SP_arch")
    m = _export_case(case)
    mm_case = dict(case, bars=[dict(b, start=[c * 1e3 for c in b["start"]], end=[c * 1e3 for c in b["end"]],
                                    radius=b["radius"] * 1e3) for b in case["bars"]])
    mm = _export_case(mm_case, units="mm")
    assert mm["data"]["units"] == "mm" and mm["data"]["meta"]["joint_tolerance"] == pytest.approx(1e-2)
    _, net_m = parse_document(m)
    _, net_mm = parse_document(mm)  # the loader converts to metres
    assert [j.bars for j in net_mm.joints] == [j.bars for j in net_m.joints]
    assert np.abs(net_mm.endpoints() - net_m.endpoints()).max() < 1e-12
    worst = max(math.dist(a, b) for ja, jb in zip(net_mm.joints, net_m.joints) for a, b in zip(ja.points, jb.points))
    assert worst < 1e-9


def test_ground_height_and_materials():
    # a tripod of three bars leaning on a top bar, feet at z = 0 and z = 0.001
    r = 0.01
    top = ((0.0, 0.0, 1.0), (0.3, 0.0, 1.0))
    legs = [((-0.2, -0.2, 0.0), (0.0, 0.0, 1.0 - 2 * r)), ((0.5, -0.2, 0.001), (0.3, 0.0, 1.0 - 2 * r)),
            ((0.15, 0.4, 0.5), (0.15, 0.0, 1.0 - 2 * r))]
    doc = export_bar_network([top] + legs, r, ground_height=0.002, material="wood")
    data = doc["data"]
    assert [s["bar"] for s in data["supports"]] == [1, 2]
    assert data["supports"][1]["point"]["data"] == [0.5, -0.2, 0.001]
    assert data["supports"][0]["connector_length"] == r
    assert [j["bars"] for j in data["joints"]] == [[0, 1], [0, 2], [0, 3]]
    assert data["joints"][2]["points"][0]["data"] == pytest.approx([0.15, 0.0, 1.0])  # on the top bar, above leg 3
    assert [m["id"] for m in data["materials"]] == ["wood", "glue"]
    assert data["materials"][0]["density"] == pytest.approx(6000 / 9.80665)
    parse_document(doc)
    no_connector = export_bar_network([top] + legs, r, ground_height=0.002, ground_connector=False)
    assert {s["connector_length"] for s in no_connector["data"]["supports"]} == {0.0}
    custom = export_bar_network([top] + legs, r, grounded=[False, True, True, False],
                                material={"id": "steel", "E": 210e9, "poisson": 0.3, "density": 7850})
    _, net = parse_document(custom)
    assert net.material("steel").shear_modulus == pytest.approx(210e9 / 2.6)


@pytest.mark.parametrize("kwargs, message", [
    ({"lines": [((0, 0, 0), (0, 0, 0))]}, "bar 0: zero length"),
    ({"radii": [-1.0]}, "bar 0: radius must be positive"),
    ({"radii": [0.01, 0.02, 0.03]}, "radii: 3 values for 2 bars"),
    ({"grounded": None}, "no bar is grounded"),
    ({"units": "in"}, "units must be 'm' or 'mm'"),
    ({"lines": [((0, 0, 0), (1, 0))]}, "bar 0: needs a start and an end point"),
    ({"material": "unobtainium"}, "unknown material 'unobtainium'"),
])
def test_export_errors_name_the_input(kwargs, message):
    args = {"lines": [((0, 0, 0), (1, 0, 0)), ((0, 0, 0.02), (0, 1, 0.02))], "radii": [0.01], "grounded": [True]}
    args.update(kwargs)
    with pytest.raises((ExportInputError, ValueError), match=message.replace("(", r"\(").replace(")", r"\)")):
        export_bar_network(args.pop("lines"), args.pop("radii"), **args)


# -- robot cell export ----------------------------------------------------------------------

def test_cell_export_validates_and_is_what_barcli_writes(tmp_path):
    table = (((1.8675, -2.8275, -0.1), (1, 0, 0), (0, 1, 0)), (2.439, 4.385, 0.208))
    doc = export_robot_cell(((0, 0, 0), (1, 0, 0), (0, 1, 0)), track=True, obstacles=[table],
                            pick_plane=((1.0, 1.0, 0.5), (1, 1, 0), (0, 0, 1)), name="ECL")
    _, cell = parse_document(doc)
    assert dumps(doc) == dumps_document(cell)
    assert cell.track.axis == (0.0, -1.0, 0.0) and cell.track.stroke == (0.0, 3.6)
    assert cell.tool.kind == "gripper" and cell.tool.tcp_frame.point == (0.0, 0.0, GRIPPER_TCP_Z_M)
    assert cell.obstacles[0].size == (2.439, 4.385, 0.208)
    assert cell.pick_station.xaxis == pytest.approx((math.sqrt(0.5), math.sqrt(0.5), 0.0))
    assert barcli_main(["validate", write_json(str(tmp_path / "cell.json"), doc)]) == 0


def test_cell_export_millimetres_and_track_line():
    doc = export_robot_cell(((100, 200, 0), (0, 1, 0), (-1, 0, 0)), track=((0, 0, 0), (3000, 0, 0)), units="mm",
                            tool="extruder", tcp=150.0, obstacles=[(((0, 0, 500), (1, 0, 0), (0, 1, 0)), (100, 200, 300))],
                            floor_z=-10)
    _, cell = parse_document(doc)
    assert cell.base_frame.point == pytest.approx((0.1, 0.2, 0.0)) and cell.base_frame.xaxis == (0.0, 1.0, 0.0)
    assert cell.track.axis == (1.0, 0.0, 0.0) and cell.track.stroke == pytest.approx((0.0, 3.0))
    assert cell.tool.tcp_frame.point == pytest.approx((0, 0, 0.15))
    assert cell.obstacles[0].size == pytest.approx((0.1, 0.2, 0.3)) and cell.obstacles[0].frame.point == pytest.approx((0, 0, 0.5))
    assert cell.floor_z == pytest.approx(-0.01)


@pytest.mark.parametrize("kwargs, message", [
    ({"tool": "welder"}, "tool must be 'gripper' or 'extruder'"),
    ({"track": ((0, 0, 0), (0, 0, 0))}, "track: the track line has zero length"),
    ({"obstacles": [(((0, 0, 0), (1, 0, 0), (0, 1, 0)), (1, 0, 1))]}, r"obstacles\[0\]: size needs 3 positive"),
    ({"base_plane": ((0, 0, 0), (1, 0, 0), (2, 0, 0))}, "base_plane: needs a plane"),
    ({"robot_model": None}, "give a catalog robot model"),
])
def test_cell_export_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        export_robot_cell(**kwargs)


# -- plan import ----------------------------------------------------------------------------

def _traj(names, rows):
    return JointTrajectory(joint_names=names, points=[
        JointTrajectoryPoint(joint_values=v, time_from_start=Duration.from_seconds(t)) for t, v in rows])


def _hand_plan() -> Plan:
    """Order 2, 0, 1. Clock: transit 0-1 s, place 1-3 s, dwell 3-6 s, transit 6-6.5 s."""
    return Plan(status="solved", design="design.json", sequence=[2, 0, 1], steps=[
        Step(index=0, element=2, max_deformation=1e-4, fit_up_gap=0.0, actions=[
            Action(template="transit", trajectory=_traj(["track", "j1"], [(0.0, [0.0, 0.0]), (1.0, [0.5, 1.0])])),
            Action(template="place", trajectory=_traj(["j1"], [(0.0, [1.0]), (2.0, [2.0])]),
                   tcp_path=[(0.0, 0.0, 0.0), (0.0, 0.0, 0.1), (0.0, 0.1, 0.1)])]),
        Step(index=1, element=0, max_deformation=2.5e-4, fit_up_gap=1.5e-4, actions=[
            Action(template="dwell", duration=3.0),
            Action(template="transit", trajectory=_traj(["track", "j1"], [(0.0, [0.5, 2.0]), (0.5, [1.0, 0.0])]))]),
        Step(index=2, element=1, max_deformation=3e-4),
    ])


def test_plan_import_order_steps_and_joint_values():
    view = read_plan(to_document(_hand_plan()))
    assert view.sequence == [2, 0, 1] and view.n_steps == 3
    assert [view.built_after_step(k) for k in (-1, 0, 1, 2)] == [[], [2], [2, 0], [2, 0, 1]]
    assert [view.element_of_step(k) for k in range(3)] == [2, 0, 1]
    assert view.deformations() == [1e-4, 2.5e-4, 3e-4]
    assert view.total_time == pytest.approx(6.5)
    assert view.step_time(0) == (0.0, 3.0) and view.step_time(1) == (3.0, 6.5) and view.step_time(2) == (6.5, 6.5)
    expect = {-1.0: (0.0, 0.0), 0.5: (0.25, 0.5), 1.0: (0.5, 1.0), 2.0: (0.5, 1.5), 4.0: (0.5, 2.0),
              6.25: (0.75, 1.0), 100.0: (1.0, 0.0)}
    for t, (track, j1) in expect.items():
        jv = view.joint_values_at(t)
        assert jv == pytest.approx({"track": track, "j1": j1}), t
    assert view.configuration_at(2.0) == (["track", "j1"], pytest.approx([0.5, 1.5]))
    assert view.tcp_paths == [(0, 2, "place", [(0.0, 0.0, 0.0), (0.0, 0.0, 0.1), (0.0, 0.1, 0.1)])]
    # colours by order: first and last at the ramp ends, a bar the plan does not place is grey
    assert view.colour(2) == VIRIDIS[0] and view.colour(1) == VIRIDIS[-1] and view.colour(0) == ramp(0.5)
    assert view.colour(99) == (160, 160, 160)


def test_plan_import_without_motion_says_so():
    plan = Plan(status="solved", motion=False, sequence=[1, 0],
                steps=[Step(index=0, element=1), Step(index=1, element=0)])
    view = read_plan(to_document(plan))
    assert view.joint_values_at(1.0) == {} and view.tcp_paths == []
    assert any("no TCP paths" in n for n in view.notes) and any("no trajectories" in n for n in view.notes)


def test_plan_import_reads_design_beside_plan_and_cache(tmp_path):
    lines = [((0, 0, 0), (1, 0, 0)), ((0, 0, 0.02), (0, 1, 0.02)), ((1, 0, 0.02), (1, 1, 0.02))]
    write_json(str(tmp_path / "design.json"), export_bar_network(lines, 0.01, grounded=[True, False, False]))
    plan_path = tmp_path / "plan.json"
    plan_path.write_text(dumps_document(_hand_plan()))
    view = read_plan(str(plan_path))
    assert view.lines_in_order() == [lines[2], lines[0], lines[1]]
    assert view.bar_radii == {0: 0.01, 1: 0.01, 2: 0.01}
    cache = PlanCache()
    cache.get(str(plan_path))
    cache.get(str(plan_path))
    assert cache.reloads == 1
    plan = _hand_plan()
    plan.sequence = [0, 2, 1]
    time.sleep(0.01)
    write_json(str(plan_path), to_document(plan))
    assert cache.get(str(plan_path)).sequence == [0, 2, 1] and cache.reloads == 2


@pytest.mark.parametrize("doc, message", [
    ({"dtype": "barcli.compas_data/BarNetwork", "data": {}}, r"\$.dtype: not a barcli Plan"),
    ({"dtype": "barcli.compas_data/Plan", "data": {"sequence": [1, 1]}}, "an element appears twice"),
    ({"dtype": "barcli.compas_data/Plan", "data": {"steps": [{"index": 0}]}}, r"\$.data.steps\[0\]: needs an element"),
    ({"dtype": "barcli.compas_data/Plan", "data": {"steps": [{"index": 0, "element": 0, "actions": [
        {"template": "t", "trajectory": {"joint_names": ["a", "b"], "points": [{"joint_values": [1.0]}]}}]}]}},
     r"steps\[0\].actions\[0\].trajectory.points\[0\]: 1 joint values for 2 joint names"),
])
def test_plan_import_errors(doc, message):
    with pytest.raises(PlanReadError, match=message):
        read_plan(doc)


def test_order_colours():
    assert order_colours(0) == [] and order_colours(1) == [VIRIDIS[0]]
    cs = order_colours(9)
    assert cs[0] == VIRIDIS[0] and cs[2] == VIRIDIS[1] and cs[4] == VIRIDIS[2] and cs[-1] == VIRIDIS[-1]


# -- runner ---------------------------------------------------------------------------------

CHATTY = """
import sys, time
for k in range(3):
    print("placed", k, flush=True)
sys.stderr.write("stage\\r50%\\r100%\\n"); sys.stderr.flush()
time.sleep(float(sys.argv[1]))
sys.stderr.write("barcli: error: no plan\\n")
sys.exit(int(sys.argv[2]))
"""


@pytest.fixture()
def chatty(tmp_path):
    p = tmp_path / "chatty.py"
    p.write_text(CHATTY)
    return [sys.executable, str(p)]


def test_run_streams_lines_and_returns_exit_code(chatty):
    seen = []
    res = run_barcli(["0", "3"], timeout=60, on_line=lambda s, ln: seen.append((s, ln)), command=chatty)
    assert res.returncode == 3 and not res.ok and not res.timed_out
    assert res.stdout == ["placed 0", "placed 1", "placed 2"]
    assert res.stderr == ["stage", "50%", "100%", "barcli: error: no plan"]
    assert ("stdout", "placed 1") in seen and res.summary() == "barcli exited with code 3: barcli: error: no plan"


def test_run_is_killed_on_timeout_and_on_cancel(chatty):
    t0 = time.monotonic()
    res = run_barcli(["60", "0"], timeout=0.5, command=chatty)
    assert res.timed_out and res.returncode is None and time.monotonic() - t0 < 20
    assert res.stdout == ["placed 0", "placed 1", "placed 2"]
    ev = threading.Event()
    threading.Timer(0.3, ev.set).start()
    res = run_barcli(["60", "0"], timeout=None, cancel_event=ev, command=chatty)
    assert res.cancelled and not res.timed_out and res.elapsed < 20


def test_background_run_cancel(chatty):
    job = BackgroundRun(["60", "0"], timeout=120, command=chatty)
    deadline = time.monotonic() + 20
    while "placed 2" not in job.tail() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert job.running and job.tail(2)[-1] in ("placed 2", "stage", "50%", "100%")
    job.cancel()
    res = job.wait(20)
    assert res is not None and res.cancelled and not job.running


def test_run_real_barcli_validate(tmp_path):
    good = write_json(str(tmp_path / "d.json"), export_bar_network(
        [((0, 0, 0), (1, 0, 0)), ((0, 0, 0.02), (0, 1, 0.02))], 0.01, grounded=[True, False]))
    res = run_barcli(["validate", good], timeout=120, command=python_barcli())
    assert res.ok and res.returncode == 0, res.stderr
    bad = tmp_path / "bad.json"
    bad.write_text('{"dtype": "barcli.compas_data/BarNetwork", "data": {"bars": []}}')
    res = run_barcli(["validate", str(bad)], timeout=120, command=python_barcli())
    assert res.returncode == 1 and any("bad.json" in ln for ln in res.stdout + res.stderr)


def test_plan_args():
    assert plan_args("d.json", "c.json", "p.json", no_motion=True, extra=["--seed", "2"]) == [
        "plan", "d.json", "--cell", "c.json", "-o", "p.json", "--no-motion", "--progress", "--seed", "2"]


def test_exported_cell_drives_barcli_kinematics(tmp_path):
    """The cell file loads into barcli's kinematics: gripper TCP at home is 1.58 + 0.3705 m ahead of
    the base and 1.765 m up (IRB 4600-40/2.55 geometry), wherever the base plane puts the robot."""
    from barcli.robot import RobotKinematics, load_cell

    doc = export_robot_cell(((1.0, 2.0, 0.0), (0, 1, 0), (-1, 0, 0)), track=((1, 2, 0), (4.3, 2, 0)))
    kin = RobotKinematics.from_cell(load_cell(write_json(str(tmp_path / "cell.json"), doc)))
    assert kin.joint_names[0] == "track" and kin.upper[0] == pytest.approx(3.3)
    # base rotated 90 deg about z: "ahead" is world +y; 1 m of track moves the robot along world +x
    assert np.allclose(kin.fk(np.zeros(7))[:3, 3], [1.0, 2.0 + 1.9505, 1.765], atol=1e-9)
    assert np.allclose(kin.fk(np.r_[1.0, np.zeros(6)])[:3, 3], [2.0, 2.0 + 1.9505, 1.765], atol=1e-9)


def _example_networks():
    root = Path(__file__).resolve().parents[1] / "examples"
    out = []
    for p in sorted(root.glob("*.json")):
        try:
            if json.loads(p.read_text()).get("dtype") == "barcli.compas_data/BarNetwork":
                out.append(p)
        except (ValueError, AttributeError):
            continue
    return out


@pytest.mark.parametrize("path", _example_networks() or [None], ids=lambda p: p.name if p else "none")
def test_examples_reexported_from_their_lines(path, tmp_path):
    """Drawing the shipped examples' bars in Grasshopper gives back their joints, points and supports."""
    if path is None:
        pytest.skip("no BarNetwork examples in examples/ yet")
    from barcli.model import load_document

    from barcli.validate import validate_network

    net = load_document(path)
    if any(f.severity == "error" for f in validate_network(net)):
        pytest.skip(f"{path.name} fails barcli validate itself (the example's fault, not the export's)")
    process = net.process or "assembly"
    if process == "extrusion":  # fixed nodes: those on the ground
        ground = {"ground_height": min(s.point[2] for s in net.supports)}
    else:
        ground = {"grounded": [b.id in net.grounded_bar_ids() for b in net.bars]}
    doc = export_bar_network([(b.axis.start, b.axis.end) for b in net.bars], [b.radius for b in net.bars],
                             ids=net.bar_ids, process=process, material=net.material(net.bars[0].material).model_dump(),
                             **ground)
    got = {tuple(j["bars"]): j for j in doc["data"]["joints"]}
    ref = {j.bars: j for j in net.joints}
    assert set(got) == set(ref)
    assert max(math.dist(a["data"], b) for k in ref for a, b in zip(got[k]["points"], ref[k].points)) < 1e-9
    def rounded(items):
        return sorted((b, tuple(round(c, 9) for c in p)) for b, p in items)

    assert rounded((s["bar"], s["point"]["data"]) for s in doc["data"]["supports"]) == \
        rounded((s.bar, s.point) for s in net.supports)
    assert barcli_main(["validate", write_json(str(tmp_path / path.name), doc)]) == 0


def test_detect_contacts_mixed_sizes_stays_fast_and_exact():
    """Tiny bars next to one 100 m bar: the grid must not explode, and the answer is still exact."""
    segs = [((0.1 * k, 0.0, 0.0), (0.1 * k + 0.01, 0.0, 0.0)) for k in range(200)]
    segs.append(((-50.0, 0.0, 0.02), (50.0, 0.0, 0.02)))
    radii = [0.01] * 201
    t0 = time.monotonic()
    found = {(i, j) for i, j, *_ in detect_contacts(segs, radii, 1e-5)}
    assert time.monotonic() - t0 < 30
    assert found == {(k, 200) for k in range(200)}  # each tiny bar touches the long one, none each other


CUBE_V = [(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)]
CUBE_F = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]


def test_mesh_obstacles_are_written_as_obj_and_seen_by_collision_checks(tmp_path):
    """A 0.2 m cube mesh around the paper cell's home flange (1.58, 0, 1.765; no tool geometry in this
    cell): the home configuration collides with it; the same cube moved 1 m up does not."""
    from barcli.collision import CollisionWorld
    from barcli.robot import load_cell

    def cube(centre, edge):
        return [tuple(c + (v - 0.5) * edge for c, v in zip(centre, p)) for p in CUBE_V]

    results = {}
    for name, centre in (("hit", (1580.0, 0.0, 1765.0)), ("clear", (1580.0, 0.0, 2765.0))):
        path = write_robot_cell(str(tmp_path / f"{name}.json"), mesh_obstacles=[("block", cube(centre, 200.0), CUBE_F)],
                                units="mm", track=True, robot_model="abb_irb4600_40_255_track")
        obj = (tmp_path / f"{name}_meshes" / "block.obj").read_text().splitlines()
        assert sum(ln.startswith("v ") for ln in obj) == 8 and sum(ln.startswith("f ") for ln in obj) == 6
        assert obj[1] == "v {!r} {!r} {!r}".format(1.48, -0.1, centre[2] * 1e-3 - 0.1)  # mm -> m
        assert barcli_main(["validate", path]) == 0
        cell = load_cell(path)
        assert cell.obstacles[0].kind == "mesh" and cell.obstacles[0].path.endswith(f"{name}_meshes/block.obj")
        with CollisionWorld(cell) as world:
            results[name] = world.is_free(np.zeros(7))
    assert results == {"hit": False, "clear": True}


def test_obj_faces_checked():
    text = obj_text(CUBE_V, [(0, 1, 2, 2)])  # Rhino's triangle: a quad with C == D
    assert text.splitlines()[-1] == "f 1 2 3"
    with pytest.raises(ValueError, match=r"mesh face 0: needs 3 or 4 vertex indices below 8"):
        obj_text(CUBE_V, [(0, 1, 9)])
