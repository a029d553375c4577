"""The synthetic extrusion benchmarks (barcli.examples lattice/shell/tower, issue 14): valid, of the size
asked, within the IRB 120 extruder cell's reach (real IK), printable in their build order (every element
starts from a supported or printed node, nothing printed lies above it, every printed prefix stiff by
real FEA) and planned by the real planner."""

from __future__ import annotations

import math

import numpy as np
import pytest

from barcli import api
from barcli.examples import (
    EXTRUSION_PLATE_CENTER, SYNTHETIC_KINDS, lattice_frame, shell_frame, synthetic_extrusion, tower_frame,
)
from barcli.fea import StructuralModel
from barcli.model import PlanRequest
from barcli.robot import RobotKinematics, load_cell
from barcli.validate import validate_network

CELL = "abb_irb120_3_58/extruder"
TOL = 0.0015  # m, the extrusion benchmarks' deformation tolerance


@pytest.mark.parametrize("kind", SYNTHETIC_KINDS)
@pytest.mark.parametrize("n", [100, 400, 1000])
def test_synthetic_frames_are_valid_and_of_the_size_asked(kind: str, n: int) -> None:
    net = synthetic_extrusion(kind, n)
    assert abs(len(net.bars) - n) <= 0.1 * n
    assert validate_network(net) == []  # not even a warning
    assert net.process == "extrusion" and {b.radius for b in net.bars} == {0.0015}
    pts = net.endpoints().reshape(-1, 3)
    assert pts[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    # nodes shared: each element's ends are nodes, with a ball joint per pair of elements at a node
    at: dict[int, int] = {}
    for b in net.bars:
        for nd in b.nodes:
            at[nd] = at.get(nd, 0) + 1
    assert len(net.joints) == sum(k * (k - 1) // 2 for k in at.values())


def _order_properties(net) -> None:
    fixed = set(net.meta["fixed_nodes"])
    reached = set(fixed)
    top = -math.inf
    for b in net.bars:  # the build order is the element order
        a, c = b.nodes
        assert a in reached or c in reached, f"element {b.id} starts from no supported or printed node"
        reached |= {a, c}
        z = max(b.axis.start[2], b.axis.end[2])
        assert z >= top - 1e-9, f"element {b.id} lies below what was printed before it"
        top = max(top, z)
    grounded = {s.bar for s in net.supports}
    assert grounded == {b.id for b in net.bars if set(b.nodes) & fixed}


@pytest.mark.parametrize("net", [lattice_frame(3, 4, 2), shell_frame(8, 4), tower_frame(11, 3),
                                 synthetic_extrusion("shell", 1000), synthetic_extrusion("tower", 1000)],
                         ids=["lattice", "shell", "tower", "shell-1000", "tower-1000"])
def test_build_order_starts_every_element_from_a_supported_node_below_nothing_printed(net) -> None:
    _order_properties(net)


@pytest.mark.parametrize("net", [lattice_frame(3, 4, 2), shell_frame(8, 4), tower_frame(11, 3)],
                         ids=["lattice", "shell", "tower"])
def test_every_printed_layer_is_stiff_by_fea(net) -> None:
    """Each prefix of the build order that ends a layer stays within the tolerance under its own weight."""
    model = StructuralModel.from_network(net)
    ids = [b.id for b in net.bars]
    layers = [b.layer for b in net.bars]
    ends = [k + 1 for k in range(len(ids)) if k + 1 == len(ids) or layers[k + 1] != layers[k]]
    for k in ends:
        res = model.analyze(ids[:k])
        assert res.feasible and res.max_displacement <= TOL, (k, res.reason, res.max_displacement)


@pytest.mark.parametrize("kind", SYNTHETIC_KINDS)
def test_every_node_of_the_largest_frames_is_reachable_with_a_downward_nozzle(kind: str) -> None:
    net = synthetic_extrusion(kind, 1000)
    kin = RobotKinematics.from_cell(load_cell(CELL))
    for nd in net.nodes:
        T = np.eye(4)
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # TCP z (the nozzle) pointing down
        T[:3, 3] = nd.point
        assert kin.ik(T), f"node {nd.id} at {nd.point} out of reach"
    c = np.array(EXTRUSION_PLATE_CENTER)
    pts = net.endpoints().reshape(-1, 3)
    assert np.allclose([pts[:, 0].mean(), pts[:, 1].mean()], c[:2], atol=1e-9)


def test_generators_are_deterministic() -> None:
    assert synthetic_extrusion("lattice", 300) == synthetic_extrusion("lattice", 300)
    with pytest.raises(ValueError):
        synthetic_extrusion("dome", 100)


def test_a_small_tower_is_planned_end_poses_only() -> None:
    net = tower_frame(6, 2)
    plan = api.plan(net, CELL, PlanRequest(process="extrusion", tolerance=TOL, motion=False, time_limit=120),
                    timed=False)
    assert plan.status == "solved" and sorted(plan.sequence) == [b.id for b in net.bars]
    reached = set(net.meta["fixed_nodes"])
    for e in plan.sequence:  # the planner's order, too, prints every element from a reached node
        nodes = set(net.bar(e).nodes)
        assert nodes & reached
        reached |= nodes


def test_bench_scale_plans_a_subset_prints_the_row_and_writes_the_plot(repo_root, tmp_path) -> None:
    import json
    import subprocess
    import sys

    plot, rows = tmp_path / "scale.png", tmp_path / "rows.json"
    r = subprocess.run([sys.executable, str(repo_root / "bench" / "scale.py"), "--kinds", "tower", "--sizes", "30",
                        "--no-motion", "--time-limit", "120", "--plot", str(plot), "--json", str(rows)],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    got = json.loads(rows.read_text())["rows"]
    assert [(x["kind"], x["elements"], x["solved"], x["placed"]) for x in got] == [("tower", 30, True, 30)]
    assert got[0]["s_per_element"] == pytest.approx(got[0]["time_s"] / 30)
    assert 0 < got[0]["cpu_s"] and got[0]["cpu_s_per_element"] == pytest.approx(got[0]["cpu_s"] / 30)
    assert "| tower | 30 | 30 | yes |" in r.stdout
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the rows drawn again from the file, no planning; a file that is not one refused in a line
    again = tmp_path / "again.png"
    r = subprocess.run([sys.executable, str(repo_root / "bench" / "scale.py"), "--replot", str(rows), "--plot",
                        str(again)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0 and "| tower | 30 | 30 | yes |" in r.stdout, r.stderr
    assert again.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = subprocess.run([sys.executable, str(repo_root / "bench" / "scale.py"), "--replot", str(plot)],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and "not a --json file" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("args, word", [(["--sizes", "100,x"], "--sizes"), (["--kinds", "dome"], "dome"),
                                        (["--plot", "/nonexistent-dir/p.png"], "cannot write"),
                                        (["--heuristic", "fastest"], "heuristic")])
def test_bench_scale_refuses_bad_arguments_before_any_work(repo_root, tmp_path, args, word) -> None:
    import subprocess
    import sys

    r = subprocess.run([sys.executable, str(repo_root / "bench" / "scale.py"), *args], capture_output=True,
                       text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr and word in r.stderr, r.stderr
    assert not r.stdout.startswith("extrusion at scale")
