"""Time parameterisation of joint paths and of whole plans, with toppra.

A planner path is a polyline in configuration space (collision-checked segment by segment).
We keep that geometry: the path is densified so no joint moves more than ``step_time`` x its speed
limit between points (0.05 s at full speed: RAPID segments of at least about 50 ms), and every output point lies on the original polyline. The timing of those points
comes from TOPP-RA (Pham & Pham 2018, "A new approach to time-optimal path parameterization
based on reachability analysis", IEEE T-RO; library ``toppra`` 0.6), run on a cubic spline
through the points under per-joint velocity and acceleration box limits (track included).
Each primitive is rest to rest.

Speed factor ``f``: joint speed limits are scaled by ``f`` and acceleration limits by ``f**2``,
so a free-space trajectory is exactly the full-speed one slowed by ``1/f`` (as a controller
override would do). Linear phases (declared by the processes' templates: approach, retreat, pick,
place, extrude) also cap the TCP speed (their ``Phase.speed_cap``: ``PlanRequest.linear_speed`` /
``extrusion_speed``, m/s) through a virtual path
coordinate equal to the TCP distance travelled (from FK), with velocity limit = TCP speed.

After TOPP-RA, the output is verified by finite differences (the mean-value velocities and
accelerations between points, see :func:`finite_differences`); if any exceeds a limit the
whole primitive is slowed uniformly, so the limits hold on what is written, not only on the
spline. Times are strictly increasing.
"""

from __future__ import annotations

import importlib
import logging
import math
import sys
import types
from functools import lru_cache
from typing import Callable, Optional, Sequence

import numpy as np

from ..errors import ExportError
from ..model.plan import Duration, JointTrajectory, JointTrajectoryPoint, Plan, Step
from .speeds import action_tcp_speed

log = logging.getLogger(__name__)
log.addHandler(logging.NullHandler())


DEFAULT_MAX_STEP = 0.1  # rad (or m for a prismatic joint) between points, for densify() on its own
DEFAULT_STEP_TIME = 0.05  # s: plans are densified to this much full-speed motion per joint between points
DEFAULT_CORNER_ANGLE = math.radians(10.0)  # stop at sharper corners of the joint polyline
_MIN_GRID = 60  # TOPP-RA grid points per primitive, at least
_VIRTUAL_ACC = 100.0  # m/s^2: the TCP-distance coordinate's acceleration is not limited (joints are)
_MARGIN = 1.0 - 1e-6  # written trajectories stay this fraction inside the limits


def finite_differences(q: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean-value velocities (N-1 x dof) between points and accelerations (N x dof) at points.

    The robot starts and ends at rest, so the acceleration at the first and last point is the
    change from / to zero velocity over half the adjacent interval. Any motion through the
    points at these times reaches at least these magnitudes (mean-value theorem), so they are
    a lower bound on the true peaks: a sound test of velocity and acceleration limits.
    """
    q = np.asarray(q, dtype=float)
    t = np.asarray(t, dtype=float)
    n, dof = q.shape
    if n < 2:
        return np.zeros((0, dof)), np.zeros((n, dof))
    dt = np.diff(t)
    v = np.diff(q, axis=0) / dt[:, None]
    vz = np.vstack([np.zeros((1, dof)), v, np.zeros((1, dof))])
    half = np.concatenate([[dt[0]], dt[:-1] + dt[1:], [dt[-1]]]) / 2.0
    a = np.diff(vz, axis=0) / half[:, None]
    return v, a


def densify(path: np.ndarray, max_step: float | np.ndarray = DEFAULT_MAX_STEP) -> np.ndarray:
    """Insert points on each segment so that no joint moves more than ``max_step`` between points.

    Consecutive duplicates are dropped; the result keeps every original corner, so it traces the
    same polyline.
    """
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or len(path) == 0:
        raise ExportError(f"a path must be an N x dof array, got shape {path.shape}")
    step = np.broadcast_to(np.asarray(max_step, dtype=float), path.shape[1:])
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:]):
        d = b - a
        k = int(math.ceil(float(np.max(np.abs(d) / step)) - 1e-9)) if np.any(d != 0) else 0
        for j in range(1, k + 1):
            out.append(a + d * (j / k))
    return np.array(out)


def corner_indices(path: np.ndarray, angle: float) -> list[int]:
    """Indices 0, corners sharper than ``angle`` (rad between consecutive segment directions), N-1."""
    d = np.diff(path, axis=0)
    u = d / np.linalg.norm(d, axis=1)[:, None]
    cos = np.einsum("ij,ij->i", u[:-1], u[1:])
    inner = [i + 1 for i in np.nonzero(cos < math.cos(angle))[0]]
    return [0] + inner + [len(path) - 1]


def _dedupe(path: np.ndarray, tol: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    keep = [0]
    for i in range(1, len(path)):
        if np.max(np.abs(path[i] - path[keep[-1]])) > tol:
            keep.append(i)
    return path[keep], np.array(keep)


def _limits(vmax: Sequence[float], amax: Sequence[float], dof: int, speed_factor: float) -> tuple[np.ndarray, np.ndarray]:
    if not (0 < speed_factor <= 1.0):
        raise ExportError(f"speed factor must be in (0, 1], got {speed_factor}")
    v = np.asarray(vmax, dtype=float).reshape(-1)
    a = np.asarray(amax, dtype=float).reshape(-1)
    if v.shape != (dof,) or a.shape != (dof,):
        raise ExportError(f"need {dof} velocity and acceleration limits, got {v.size} and {a.size}")
    if np.any(~np.isfinite(v)) or np.any(v <= 0) or np.any(~np.isfinite(a)) or np.any(a <= 0):
        raise ExportError("velocity and acceleration limits must be positive and finite")
    return v * speed_factor, a * speed_factor ** 2


def _rest_to_rest_fallback(path: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Stop at every point: trapezoidal profile per segment (used only if TOPP-RA fails)."""
    t = [0.0]
    for d in np.diff(path, axis=0):
        L = 1.0
        u = np.abs(d)
        vs = float(np.min(v[u > 0] / u[u > 0]))
        as_ = float(np.min(a[u > 0] / u[u > 0]))
        if L >= vs * vs / as_:
            dt = L / vs + vs / as_
        else:
            dt = 2.0 * math.sqrt(L / as_)
        t.append(t[-1] + dt)
    return np.array(t)


class _ModuleOnUse(types.ModuleType):
    """Stands for a module in toppra's namespace (``matplotlib``, ``matplotlib.pyplot``): the real module
    is imported on first use of one of its names."""

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(importlib.import_module(self.__name__), name)


def _import_toppra():
    """``toppra`` without loading matplotlib: toppra imports ``matplotlib.pyplot`` at import time for
    plots barcli never draws (1.0-1.2 s CPU of every timed plan, 0.4 s of it matplotlib itself). While
    toppra loads, stand-ins take the places of ``matplotlib`` and ``matplotlib.pyplot`` in ``sys.modules``
    (then removed again, so every other import gets the real modules)."""
    names = ("matplotlib", "matplotlib.pyplot")
    if "toppra" not in sys.modules and not any(n in sys.modules for n in names):
        for n in names:
            sys.modules[n] = _ModuleOnUse(n)
        sys.modules["matplotlib"].pyplot = sys.modules["matplotlib.pyplot"]
        try:
            import toppra  # noqa: F401
            import toppra.algorithm  # noqa: F401
        finally:
            for n in names:
                if isinstance(sys.modules.get(n), _ModuleOnUse):
                    del sys.modules[n]
    import toppra
    return toppra


@lru_cache(maxsize=64)
def _constraints(v: tuple[float, ...], a: tuple[float, ...]):
    """TOPP-RA box constraints (cached: building them formats strings and costs more than solving)."""
    _import_toppra()
    import toppra.constraint as constraint

    vv, aa = np.array(v), np.array(a)
    pc_v = constraint.JointVelocityConstraint(np.column_stack([-vv, vv]))
    pc_a = constraint.JointAccelerationConstraint(
        np.column_stack([-aa, aa]), discretization_scheme=constraint.DiscretizationType.Interpolation)
    return pc_v, pc_a


def _toppra_times(path: np.ndarray, v: np.ndarray, a: np.ndarray) -> Optional[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """TOPP-RA on a cubic spline through ``path``: (times, velocities, accelerations) at its points."""
    ta = _import_toppra()
    import toppra.algorithm as algo
    n, dof = path.shape
    # path coordinate: chord length in limit-normalised joint space, so s is well scaled
    ds = np.linalg.norm(np.diff(path, axis=0) / v, axis=1)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    s = s / s[-1]
    spline = ta.SplineInterpolator(s, path)
    sub = max(1, int(math.ceil(_MIN_GRID / (n - 1))))
    grid = np.concatenate([np.linspace(s[i], s[i + 1], sub, endpoint=False) for i in range(n - 1)] + [[1.0]])
    grid[-1] = 1.0
    # refine the first and last interval geometrically: a rest-to-rest ramp shorter than one grid
    # interval would otherwise cost up to a whole interval's time at each end
    h0, h1 = grid[1] - grid[0], grid[-1] - grid[-2]
    fr = np.array([1 / 1024, 1 / 256, 1 / 64, 1 / 16, 1 / 4])
    grid = np.unique(np.concatenate([grid, grid[0] + h0 * fr, grid[-1] - h1 * fr]))
    inst = algo.TOPPRA(list(_constraints(tuple(v), tuple(a))), spline, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    sdd, sd, _ = inst.compute_parameterization(0.0, 0.0)
    if sd is None or np.any(~np.isfinite(sd)):
        return None
    sd = np.maximum(np.asarray(sd, dtype=float), 0.0)
    dgrid = np.diff(grid)
    denom = sd[:-1] + sd[1:]
    if np.any(denom <= 0):
        return None
    tg = np.concatenate([[0.0], np.cumsum(2.0 * dgrid / denom)])
    idx = np.searchsorted(grid, s)
    t = tg[idx]
    sdd_pt = np.concatenate([sdd, [sdd[-1]]])[idx]
    qs = spline.evald(s)
    qss = spline.evaldd(s)
    vel = qs * sd[idx, None]
    acc = qs * sdd_pt[:, None] + qss * (sd[idx, None] ** 2)
    vel[0] = vel[-1] = 0.0
    return t, vel, acc


def time_parameterize(path: np.ndarray, vmax: Sequence[float], amax: Sequence[float], speed_factor: float = 1.0,
                      *, tcp_distance: Optional[np.ndarray] = None, tcp_speed: Optional[float] = None,
                      corner_angle: float = DEFAULT_CORNER_ANGLE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Near-time-optimal, rest-to-rest timing of the points of ``path`` (N x dof, rad / m).

    ``vmax``, ``amax``: per-joint limits (rad/s, rad/s^2; m/s, m/s^2 for the track), scaled by
    ``speed_factor`` (velocities) and its square (accelerations). ``tcp_distance`` (N, m,
    cumulative) with ``tcp_speed`` (m/s) also caps the TCP speed. The robot stops at corners
    sharper than ``corner_angle`` (rad, in limit-normalised joint space): a polyline corner can
    only be passed at rest, and blending it would leave the collision-checked path. Returns (times s, velocities,
    accelerations), one row per point, times strictly increasing from 0; coincident consecutive
    points are not allowed (see :func:`densify`, which drops them).
    """
    q = np.asarray(path, dtype=float)
    if q.ndim != 2 or len(q) == 0 or not np.all(np.isfinite(q)):
        raise ExportError(f"a path must be a finite N x dof array, got shape {q.shape}")
    n, dof = q.shape
    v, a = _limits(vmax, amax, dof, speed_factor)
    if n == 1:
        return np.zeros(1), np.zeros((1, dof)), np.zeros((1, dof))
    if np.any(np.max(np.abs(np.diff(q, axis=0)), axis=1) <= 1e-12):
        raise ExportError("path has coincident consecutive points; densify() removes them")
    qa, va, aa = q, v, a
    if tcp_distance is not None and tcp_speed is not None:
        d = np.asarray(tcp_distance, dtype=float).reshape(-1, 1)
        if d.shape[0] != n:
            raise ExportError("tcp_distance needs one value per path point")
        if tcp_speed <= 0:
            raise ExportError(f"TCP speed must be positive, got {tcp_speed}")
        qa = np.hstack([q, d])
        va = np.concatenate([v, [tcp_speed]])
        aa = np.concatenate([a, [_VIRTUAL_ACC]])
    cuts = corner_indices(q / v, corner_angle)
    t_parts, v_parts, a_parts = [np.zeros(1)], [np.zeros((1, qa.shape[1]))], [np.zeros((1, qa.shape[1]))]
    for i0, i1 in zip(cuts[:-1], cuts[1:]):
        piece = qa[i0:i1 + 1]
        res = None
        try:
            res = _toppra_times(piece, va, aa)
        except Exception as e:  # noqa: BLE001 - toppra raises plain exceptions on degenerate input
            log.warning("TOPP-RA failed (%s); stopping at every point instead", e)
        if res is None:
            tp = _rest_to_rest_fallback(piece, va, aa)
            res = (tp, np.zeros_like(piece), np.zeros_like(piece))
        tp, vp, ap = res
        t_parts.append(t_parts[-1][-1] + tp[1:])
        v_parts.append(vp[1:])
        a_parts.append(ap[1:])
    t = np.concatenate(t_parts)
    vel = np.vstack(v_parts)
    acc = np.vstack(a_parts)
    # verify on what is written (finite differences and the spline's values); slow down uniformly
    vf, af = finite_differences(qa, t)
    k_v = max(float(np.max(np.abs(vf) / va)), float(np.max(np.abs(vel) / va)))
    k_a = max(float(np.max(np.abs(af) / aa)), float(np.max(np.abs(acc) / aa)))
    k = max(k_v, math.sqrt(k_a)) / _MARGIN
    if k > 1.0:
        t, vel, acc = t * k, vel / k, acc / k ** 2
    if not np.all(np.diff(t) > 0):
        raise ExportError("time parameterisation produced non-increasing times")
    return t, vel[:, :dof], acc[:, :dof]


# ----------------------------------------------------------------------------------------- plans

def tcp_distance(kin, path: np.ndarray) -> np.ndarray:
    """Cumulative straight-line distance (m) travelled by the TCP (``kin.fk``) through the points of ``path``."""
    T = np.asarray(kin.fk(np.asarray(path, dtype=float)), dtype=float).reshape(-1, 4, 4)
    pts = T[:, :3, 3]
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])


def _joint_order(kin, names: Sequence[str], where: str) -> np.ndarray:
    kin_names = list(kin.joint_names)
    try:
        return np.array([list(names).index(n) for n in kin_names])
    except ValueError:
        missing = [n for n in kin_names if n not in names]
        raise ExportError(f"trajectory lacks joint(s) {missing} of the robot ({kin_names})", where=where) from None


def time_trajectory(traj: JointTrajectory, kin, speed_factor: float = 1.0, tcp_speed: Optional[float] = None,
                    max_step: Optional[float | np.ndarray] = None,
                    where: str = "") -> JointTrajectory:
    """A timed copy of ``traj`` in the robot's joint order, densified so no joint moves more than
    ``max_step`` (rad / m, per joint; default ``DEFAULT_STEP_TIME`` x its speed limit) between points."""
    if not traj.points:
        return traj
    order = _joint_order(kin, traj.joint_names, where)
    q = np.array([[p.joint_values[i] for i in order] for p in traj.points], dtype=float)
    if max_step is None:
        max_step = np.asarray(kin.max_velocity, dtype=float) * DEFAULT_STEP_TIME
    dense = densify(q, max_step)
    dense, _ = _dedupe(dense)
    dist = tcp_distance(kin, dense) if tcp_speed is not None and len(dense) > 1 else None
    t, vel, acc = time_parameterize(dense, kin.max_velocity, kin.max_acceleration, speed_factor,
                                    tcp_distance=dist, tcp_speed=tcp_speed)
    names = list(kin.joint_names)
    pts = [JointTrajectoryPoint(joint_values=[float(x) for x in dense[i]], velocities=[float(x) for x in vel[i]],
                                accelerations=[float(x) for x in acc[i]], time_from_start=Duration.from_seconds(t[i]))
           for i in range(len(dense))]
    # Duration rounds to ns: keep strictly increasing after rounding
    for i in range(1, len(pts)):
        if pts[i].time_from_start.seconds <= pts[i - 1].time_from_start.seconds:
            raise ExportError("trajectory points closer than 1 ns in time", where=where)
    return JointTrajectory(joint_names=names, points=pts, start_configuration=traj.start_configuration,
                           fraction=traj.fraction)


def step_cycle_time(step: Step, dwell: float = 0.0) -> float:
    """Seconds to build one element: its trajectories plus tool dwell (``action.duration`` if set)."""
    total = 0.0
    for act in step.actions:
        if act.trajectory and act.trajectory.points:
            total += act.trajectory.points[-1].time_from_start.seconds
        elif act.duration:
            total += float(act.duration)
    return total + dwell


def time_parameterize_plan(plan: Plan, kin, request=None, *, max_step: Optional[float | np.ndarray] = None,
                           progress: Optional[Callable[[int, int], None]] = None) -> Plan:
    """A copy of ``plan`` with every action's trajectory timed, and cycle times per step and in total.

    ``kin``: a ``barcli.robot.RobotKinematics`` (joint_names, max_velocity, max_acceleration, fk).
    ``request``: the ``PlanRequest`` (speed_factor, linear_speed, extrusion_speed, dwell); defaults
    when None. Actions are timed from rest to rest; ``action.duration`` is set to the motion time.
    Step.cycle_time = sum of its motion times + dwell; Plan.total_cycle_time = their sum. The
    Cartesian actions' ``tcp_path`` is recomputed for the new trajectory points (barcli.export.tcp).
    """
    from ..model.request import PlanRequest

    request = request or PlanRequest()
    steps = []
    for si, step in enumerate(plan.steps):
        actions = []
        for ai, act in enumerate(step.actions):
            where = f"$.data.steps[{si}].actions[{ai}].trajectory"
            if act.trajectory is None or not act.trajectory.points:
                actions.append(act)
                continue
            timed = time_trajectory(act.trajectory, kin, request.speed_factor,
                                    action_tcp_speed(act, request, f"$.data.steps[{si}].actions[{ai}]"), max_step, where)
            actions.append(act.model_copy(update={"trajectory": timed,
                                                  "duration": timed.points[-1].time_from_start.seconds}))
        new = step.model_copy(update={"actions": actions})
        new = new.model_copy(update={"cycle_time": step_cycle_time(new, request.dwell)})
        steps.append(new)
        if progress:
            progress(si + 1, len(plan.steps))
    total = float(sum(s.cycle_time or 0.0 for s in steps))
    from .tcp import add_tcp_paths  # the re-timed trajectories are densified: their TCP paths with them

    return add_tcp_paths(plan.model_copy(update={"steps": steps, "total_cycle_time": total}), kin)
