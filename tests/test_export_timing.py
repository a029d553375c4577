"""Time parameterisation: against analytic optima, limits by finite differences, plan cycle times."""

from __future__ import annotations

import math

import numpy as np
import pytest

from barcli.errors import ExportError
from barcli.export.speeds import action_tcp_speed
from barcli.export.timing import (
    densify,
    finite_differences,
    time_parameterize,
    time_parameterize_plan,
)
from barcli.model import Action, PlanRequest
from test_export_common import cell_and_kin, hand_made_plan

V = np.array([1.0, 3.05, 3.05, 3.05, 4.36, 4.36, 6.28])
A = np.array([2.0, 12.2, 12.2, 12.2, 17.4, 17.4, 25.1])


def trapezoid_time(d: np.ndarray, v: np.ndarray, a: np.ndarray) -> float:
    """Time-optimal rest-to-rest time along a straight joint segment ``d`` (bang-coast-bang)."""
    u = np.abs(d)
    m = u > 0
    vs, as_ = float(np.min(v[m] / u[m])), float(np.min(a[m] / u[m]))  # path-parameter limits, s in [0, 1]
    return 1.0 / vs + vs / as_ if 1.0 >= vs * vs / as_ else 2.0 * math.sqrt(1.0 / as_)


def assert_within_limits(q, t, v, a, rel=1e-6):
    vf, af = finite_differences(q, t)
    assert np.all(np.diff(t) > 0)
    assert np.max(np.abs(vf) / v) <= 1 + rel
    assert np.max(np.abs(af) / a) <= 1 + rel


@pytest.mark.parametrize("d", [[0.0, 1.2, 0, 0, 0, 0, 0], [0.5, -0.3, 0.8, 0.1, 2.0, -1.0, 0.4],
                               [0.0, 0.05, 0, 0, 0, 0, 0]])
def test_straight_segment_matches_the_analytic_optimum(d):
    d = np.array(d)
    path = densify(np.array([np.zeros(7), d]), 0.05)
    t, vel, acc = time_parameterize(path, V, A)
    assert t[-1] == pytest.approx(trapezoid_time(d, V, A), rel=1e-4)
    assert_within_limits(path, t, V, A)
    assert np.allclose(vel[0], 0) and np.allclose(vel[-1], 0)


def test_polyline_stops_at_corners_and_matches_sum_of_segment_optima():
    rng = np.random.default_rng(7)
    corners = np.cumsum(rng.normal(scale=0.6, size=(5, 7)), axis=0)
    path = densify(corners, 0.05)
    t, _, _ = time_parameterize(path, V, A)
    expected = sum(trapezoid_time(b - a, V, A) for a, b in zip(corners[:-1], corners[1:]))
    assert t[-1] == pytest.approx(expected, rel=1e-4)
    assert_within_limits(path, t, V, A)


def test_smooth_curve_is_faster_than_stopping_and_within_limits():
    s = np.linspace(0.0, 1.0, 60)[:, None]
    curve = np.hstack([0.3 * s, np.sin(2 * s), np.cos(2 * s) - 1, 0.5 * s ** 2, 0.2 * np.sin(5 * s), s, -s])
    t, vel, acc = time_parameterize(curve, V, A)
    stop_each = sum(trapezoid_time(b - a, V, A) for a, b in zip(curve[:-1], curve[1:]))
    assert t[-1] < 0.3 * stop_each
    assert_within_limits(curve, t, V, A)
    assert np.max(np.abs(vel) / V) <= 1 + 1e-6 and np.max(np.abs(acc) / A) <= 1 + 1e-6


def test_speed_factor_slows_uniformly():
    path = densify(np.array([np.zeros(7), [0.3, 1.0, -0.5, 0.2, 0.0, 0.4, 0.0], [0.6, 0.2, 0.1, 0.0, 0.5, 0.4, 1.0]]))
    t1, _, _ = time_parameterize(path, V, A, 1.0)
    for f in (0.5, 0.25):
        tf, _, _ = time_parameterize(path, V, A, f)
        assert tf[-1] == pytest.approx(t1[-1] / f, rel=1e-3)
        assert_within_limits(path, tf, V * f, A * f * f)


def test_tcp_speed_cap_through_the_virtual_coordinate():
    _, kin = cell_and_kin()
    plan = hand_made_plan()
    act = plan.steps[0].actions[1]  # pick approach: straight TCP line, 70 mm
    q = np.array([p.joint_values for p in act.trajectory.points])
    p = kin.fk(q)[:, :3, 3]
    dist = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    t, _, _ = time_parameterize(q, kin.max_velocity, kin.max_acceleration, tcp_distance=dist, tcp_speed=0.02)
    speed = np.diff(dist) / np.diff(t)
    assert np.max(speed) <= 0.02 * (1 + 1e-6)
    assert np.max(speed) > 0.019  # the cap is reached: the joints allow far more
    assert t[-1] == pytest.approx(0.07 / 0.02, rel=0.05)  # 3.5 s plus short ramps


def test_speed_caps_come_from_the_declared_phases():
    """Each built-in template/phase gets the TCP speed its declared Phase caps it at (an action without
    a phase is its template's first phase); a template no process declares is a clear error."""
    req = PlanRequest(linear_speed=0.04, extrusion_speed=0.008)
    speed = {(t, ph): action_tcp_speed(Action(template=t, parameters={} if ph is None else {"phase": ph}), req)
             for t, ph in [("transit", None), ("transfer", None), ("pick", "approach"), ("pick", "handover"),
                           ("place", "retreat"), ("extrude", "approach"), ("extrude", "extrude"), ("extrude", None)]}
    assert speed == {("transit", None): None, ("transfer", None): None, ("pick", "approach"): 0.04,
                     ("pick", "handover"): 0.04, ("place", "retreat"): 0.04, ("extrude", "approach"): 0.04,
                     ("extrude", "extrude"): 0.008, ("extrude", None): 0.04}
    # without a request: the PlanRequest defaults
    assert action_tcp_speed(Action(template="extrude", parameters={"phase": "extrude"}), None) == 0.01
    with pytest.raises(ExportError, match=r"action template 'weld' is not declared by any registered process"):
        action_tcp_speed(Action(template="weld", parameters={"phase": "seam"}), req, "$.data.steps[0].actions[1]")


def test_bad_inputs_are_export_errors():
    with pytest.raises(ExportError, match="speed factor"):
        time_parameterize(np.zeros((2, 7)) + [[0] * 7, [1] * 7], V, A, 0.0)
    with pytest.raises(ExportError, match="coincident"):
        time_parameterize(np.zeros((3, 7)), V, A)
    with pytest.raises(ExportError, match="limits"):
        time_parameterize(np.array([np.zeros(7), np.ones(7)]), V[:3], A)
    t, _, _ = time_parameterize(np.zeros((1, 7)), V, A)
    assert t.tolist() == [0.0]


def test_plan_timing_records_cycle_times_and_keeps_geometry():
    _, kin = cell_and_kin()
    plan = hand_made_plan()
    req = PlanRequest(dwell=2.5, speed_factor=0.8, linear_speed=0.04)
    timed = time_parameterize_plan(plan, kin, req)
    total = 0.0
    for step, raw in zip(timed.steps, plan.steps):
        motion = 0.0
        for act, raw_act in zip(step.actions, raw.actions):
            q = np.array([p.joint_values for p in act.trajectory.points])
            t = np.array([p.time_from_start.seconds for p in act.trajectory.points])
            assert t[0] == 0.0
            assert_within_limits(q, t, kin.max_velocity * 0.8, kin.max_acceleration * 0.64, rel=1e-5)
            # every original waypoint is kept, in order, and the ends are exact
            q_raw = np.array([p.joint_values for p in raw_act.trajectory.points])
            assert np.allclose(q[0], q_raw[0]) and np.allclose(q[-1], q_raw[-1])
            for w in q_raw:
                assert np.min(np.max(np.abs(q - w), axis=1)) < 1e-12
            assert act.duration == pytest.approx(t[-1])
            if act.template in ("pick", "place"):
                p = kin.fk(q)[:, :3, 3]
                sp = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
                assert np.max(sp) <= 0.04 * (1 + 1e-5)
            motion += t[-1]
        assert step.cycle_time == pytest.approx(motion + 2.5)
        total += step.cycle_time
    assert timed.total_cycle_time == pytest.approx(total)
    # deterministic
    again = time_parameterize_plan(plan, kin, req)
    assert again.model_dump() == timed.model_dump()


def test_stop_at_every_point_fallback_is_the_sum_of_trapezoids():
    from barcli.export.timing import _rest_to_rest_fallback

    rng = np.random.default_rng(3)
    pts = np.cumsum(rng.normal(scale=0.4, size=(4, 7)), axis=0)
    t = _rest_to_rest_fallback(pts, V, A)
    seg = [trapezoid_time(b - a, V, A) for a, b in zip(pts[:-1], pts[1:])]
    assert np.allclose(np.diff(t), seg, rtol=1e-12)


def test_timing_does_not_load_matplotlib_and_pyplot_still_works_after(fresh_python):
    """toppra imports matplotlib.pyplot for plots barcli never draws: a timed path leaves matplotlib
    unloaded (a fresh interpreter), and pyplot imported afterwards is the real module and draws."""
    code = (
        "import sys, numpy as np\n"
        "from barcli.export.timing import time_parameterize\n"
        "q = np.array([[0.0] * 7, [0.5, -0.3, 0.8, 0.1, 2.0, -1.0, 0.4]])\n"
        "v = np.array([1.0, 3.05, 3.05, 3.05, 4.36, 4.36, 6.28]); a = 4 * v\n"
        "r = time_parameterize(q, v, a)\n"
        "print('matplotlib loaded', any(m.split('.')[0] == 'matplotlib' for m in sys.modules))\n"
        "import toppra.algorithm.algorithm as alg\n"
        "import matplotlib; matplotlib.use('Agg')\n"
        "import matplotlib.pyplot as plt\n"
        "fig = plt.figure(); print('real', type(plt).__name__, callable(alg.plt.plot), fig is not None)\n"
    )
    out = fresh_python(code)
    assert "matplotlib loaded False" in out
    assert "real module True True" in out
