"""`barcli plan` end to end on small shared cases: real FEA, IK, collision and RRT, re-checked
independently by `barcli check`."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from barcli.cli.main import main
from barcli.fea import StructuralModel
from barcli.model import PlanRequest, load_document, save_document


def _case(shared_cases, tmp_path, name):
    from barcli.importers.benchmark import load_case

    case = load_case(shared_cases, name)
    design = tmp_path / f"{name}.json"
    save_document(case.network, design)
    return case, design


def _assert_sound(plan, network, tolerance):
    assert plan.status == "solved"
    assert sorted(plan.sequence) == sorted(network.bar_ids)  # every element exactly once
    fresh = StructuralModel.from_network(network)
    for k, step in enumerate(plan.steps):
        r = fresh.analyze(plan.sequence[: k + 1])
        assert r.feasible and r.max_displacement <= tolerance
        assert step.max_deformation == pytest.approx(r.max_displacement, rel=1e-6, abs=1e-12)


def test_plan_assembly_with_motion_and_check(shared_cases, tmp_path, capsys):
    case, design = _case(shared_cases, tmp_path, "1_exp_tets")
    out = tmp_path / "plan.json"
    assert main(["plan", str(design), "--cell", case.cell, "-o", str(out), "--seed", "1",
                 "--tolerance", str(case.tolerance)]) == 0
    plan = load_document(out, "Plan")
    _assert_sound(plan, case.network, case.tolerance)
    templates = [[a.template for a in s.actions] for s in plan.steps]
    for t in templates:  # the assembly plan skeleton, in order
        assert [x for i, x in enumerate(t) if i == 0 or x != t[i - 1]][:4] == ["transit", "pick", "transfer", "place"]
    held = [a for s in plan.steps for a in s.actions if a.template == "transfer"]
    assert held and all(a.grasp is not None and a.attached is not None for a in held)
    times = [p.time_from_start.seconds for s in plan.steps for a in s.actions if a.trajectory
             for p in a.trajectory.points]
    assert plan.total_cycle_time and plan.total_cycle_time > 0
    # the independent checker re-verifies joins, limits, collisions (finer) and the FEA
    capsys.readouterr()
    assert main(["check", str(out), "--design", str(design), "--cell", case.cell]) == 0, capsys.readouterr()
    assert len(times) > 10


def test_plan_extrusion_with_motion_and_check(shared_cases, tmp_path, capsys):
    case, design = _case(shared_cases, tmp_path, "four-frame")
    out = tmp_path / "plan.json"
    assert main(["plan", str(design), "--cell", case.cell, "-o", str(out), "--tolerance",
                 str(case.tolerance)]) == 0
    plan = load_document(out, "Plan")
    _assert_sound(plan, case.network, case.tolerance)
    assert {a.template for s in plan.steps for a in s.actions} >= {"transit", "extrude"}
    capsys.readouterr()
    assert main(["check", str(out), "--design", str(design), "--cell", case.cell]) == 0, capsys.readouterr()


def test_no_motion_plan_of_the_short_arch(shared_cases, tmp_path, capsys):
    """The Short Arch puts bars 27 and 32 0.52 mm apart without a joint: under the default 1 mm clearance
    no order can place the second of them, which the plan says at once (names, gap, the clearance that
    would do); with a request clearance of 0.4 mm it plans."""
    case, design = _case(shared_cases, tmp_path, "SP_arch")
    out = tmp_path / "plan.json"
    assert main(["plan", str(design), "--cell", case.cell, "-o", str(out), "--no-motion"]) == 1
    failed = load_document(out, "Plan")
    assert failed.status == "failed" and set(failed.report.unplaceable_elements) == {"27", "32"}
    assert "0.520 mm apart" in failed.report.unplaceable_elements["27"]
    assert "clearance <= 0.000416" in capsys.readouterr().err  # 0.52 mm / 1.25 (the planner's margin)
    req = tmp_path / "request.json"
    save_document(PlanRequest(clearance=0.0004), req)
    assert main(["plan", str(design), "--cell", case.cell, "-o", str(out), "--no-motion", "--request", str(req)]) == 0
    plan = load_document(out, "Plan")
    _assert_sound(plan, case.network, 0.005)
    assert plan.clearance == 0.0004
    assert not plan.motion and all(a.trajectory is None or len(a.trajectory.points) <= 2
                                   for s in plan.steps for a in s.actions)


def test_same_seed_gives_byte_identical_plan(shared_cases, tmp_path):
    case, design = _case(shared_cases, tmp_path, "1_exp_tets")
    files = []
    for k in range(2):
        out = tmp_path / f"p{k}.json"
        assert main(["plan", str(design), "--cell", case.cell, "-o", str(out), "--seed", "5", "--reproducible",
                     "--heuristic", "z"]) == 0
        files.append(out.read_bytes())
    assert files[0] == files[1]


def test_impossible_tolerance_writes_report_and_exits_1(shared_cases, tmp_path):
    case, design = _case(shared_cases, tmp_path, "1_exp_tets")
    out = tmp_path / "plan.json"
    r = subprocess.run([sys.executable, "-m", "barcli", "plan", str(design), "--cell", case.cell, "-o", str(out),
                        "--tolerance", "1e-9", "--no-motion"], capture_output=True, text=True)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "no plan found" in r.stderr
    doc = json.loads(out.read_text())
    assert doc["data"]["status"] == "failed"
    assert "exceeds" in json.dumps(doc["data"]["report"])


def test_bad_cell_and_design_are_one_line_errors(tmp_path):
    bad = tmp_path / "d.json"
    bad.write_text("{not json")
    r = subprocess.run([sys.executable, "-m", "barcli", "plan", str(bad), "--cell", "abb_irb4600_40_255_track",
                        "-o", str(tmp_path / "p.json")], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "line 1" in r.stderr
    assert not (tmp_path / "p.json").exists()


def test_ctrl_c_stops_cleanly_and_writes_the_partial_report(shared_cases, tmp_path):
    import signal
    import time

    case, design = _case(shared_cases, tmp_path, "SP_column")  # (the Short Arch fails at once: 1 mm clearance)
    out = tmp_path / "plan.json"
    proc = subprocess.Popen([sys.executable, "-m", "barcli", "plan", str(design), "--cell", case.cell, "-o", str(out),
                             "--progress"], stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    line = ""
    while time.time() < deadline and "search:" not in line:  # wait until the search is under way
        line = proc.stderr.readline()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err
    doc = json.loads(out.read_text())["data"]
    assert doc["status"] == "interrupted" and doc["report"]["reason"] == "interrupted by the user"
    assert set(doc["sequence"]) <= set(case.network.bar_ids)
