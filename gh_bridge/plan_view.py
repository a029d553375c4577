"""Plan import: a barcli ``Plan`` document -> what Grasshopper shows (order, steps, colours, motion).

Trajectories are compas_fab 2 ``JointTrajectory`` data (radians, metres, ``time_from_start``
as secs/nsecs). The plan's actions play one after the other; ``joint_values_at(t)`` samples
the robot at time t by linear interpolation between trajectory points.
"""

import bisect
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple

from .colours import UNPLANNED, RGB, order_colours
from .envelopes import read_json, unwrap
from .geometry import Vec, vec

PLAN_DTYPE = "barcli.compas_data/Plan"
NETWORK_DTYPE = "barcli.compas_data/BarNetwork"
TCP_PATH_KEY = "tcp_path"  # action key (and, in older plans, action.parameters key): [[x, y, z], ...] in metres


class PlanReadError(ValueError):
    """The plan (or its design) cannot be read; the message names the file and JSON path."""


class Segment(object):
    """One timed trajectory of an action, placed on the plan's global clock (s)."""

    def __init__(self, step: int, element: int, template: str, start: float, times: List[float],
                 names: List[str], values: List[List[float]]) -> None:
        self.step, self.element, self.template = step, element, template
        self.start = start
        self.times = times  # seconds from the segment start, non-decreasing
        self.names = names
        self.values = values

    @property
    def end(self) -> float:
        return self.start + (self.times[-1] if self.times else 0.0)

    def sample(self, t: float) -> List[float]:
        """Joint values at global time t (clamped to the segment), linear between points."""
        if not self.values:
            return []
        u = t - self.start
        times = self.times
        if u <= times[0]:
            return list(self.values[0])
        if u >= times[-1]:
            return list(self.values[-1])
        k = bisect.bisect_right(times, u) - 1
        t0, t1 = times[k], times[k + 1]
        f = 0.0 if t1 <= t0 else (u - t0) / (t1 - t0)
        a, b = self.values[k], self.values[k + 1]
        return [x + (y - x) * f for x, y in zip(a, b)]


def _seconds(d: Any, where: str) -> float:
    d = unwrap(d, "compas_fab.robots/Duration") if isinstance(d, dict) and "dtype" in d else d
    if d is None:
        return 0.0
    if isinstance(d, (int, float)):
        return float(d)
    try:
        return float(d.get("secs", 0)) + float(d.get("nsecs", 0)) * 1e-9
    except (AttributeError, TypeError, ValueError):
        raise PlanReadError("{}: time_from_start needs secs and nsecs".format(where))


def _data(value: Any) -> Any:
    """Bare data of a compas envelope (any dtype), or the value itself."""
    if isinstance(value, dict) and "dtype" in value and "data" in value:
        return value["data"]
    return value


class PlanView(object):
    """What a plan shows: construction order, partial structures, colours, deformation, motion."""

    def __init__(self, doc: dict, where: str = "plan", network: Optional[dict] = None,
                 network_where: str = "") -> None:
        if not isinstance(doc, dict) or doc.get("dtype") != PLAN_DTYPE or not isinstance(doc.get("data"), dict):
            raise PlanReadError("{}: $.dtype: not a barcli Plan document (expected {})".format(where, PLAN_DTYPE))
        data = doc["data"]
        self.where = where
        self.status = str(data.get("status", ""))
        self.design = str(data.get("design", "") or "")
        self.process = str(data.get("process", "assembly"))
        self.notes: List[str] = []
        steps = data.get("steps") or []
        if not isinstance(steps, list):
            raise PlanReadError("{}: $.data.steps: must be a list".format(where))
        self._steps = []
        for k, st in enumerate(steps):
            if not isinstance(st, dict) or "element" not in st:
                raise PlanReadError("{}: $.data.steps[{}]: needs an element".format(where, k))
            self._steps.append(st)
        self._steps.sort(key=lambda st: int(st.get("index", 0)))
        seq = data.get("sequence") or [int(st["element"]) for st in self._steps]
        try:
            self.sequence: List[int] = [int(e) for e in seq]
        except (TypeError, ValueError):
            raise PlanReadError("{}: $.data.sequence: must be a list of element ids".format(where))
        if len(set(self.sequence)) != len(self.sequence):
            raise PlanReadError("{}: $.data.sequence: an element appears twice".format(where))
        self.position: Dict[int, int] = {e: k for k, e in enumerate(self.sequence)}
        self._colours = order_colours(len(self.sequence))
        report = data.get("report") or {}
        self.failure_reason = str(report.get("reason", "")) if isinstance(report, dict) else ""
        self.total_cycle_time = data.get("total_cycle_time")
        self._build_timeline()
        self.bar_lines: Dict[int, Tuple[Vec, Vec]] = {}
        self.bar_radii: Dict[int, float] = {}
        if network is not None:
            self._read_network(network, network_where or "design")

    # -- order and partial structures ------------------------------------------------------
    @property
    def n_steps(self) -> int:
        return len(self.sequence)

    def element_of_step(self, k: int) -> int:
        """The element placed in step k (0-based, construction order)."""
        return self.sequence[self._step_index(k)]

    def built_after_step(self, k: int) -> List[int]:
        """The partial structure after step k: elements in construction order (k = -1: none)."""
        if k < 0:
            return []
        return self.sequence[: self._step_index(k) + 1]

    def _step_index(self, k: int) -> int:
        k = int(k)
        if not 0 <= k < len(self.sequence):
            raise IndexError("step {} out of range 0..{}".format(k, len(self.sequence) - 1))
        return k

    def colour(self, element: int) -> RGB:
        """Colour of an element by its place in the order (grey when the plan does not place it)."""
        pos = self.position.get(int(element))
        if pos is None:
            return UNPLANNED
        return self._colours[pos]

    # -- deformation -----------------------------------------------------------------------
    def deformations(self) -> List[Optional[float]]:
        """Max deformation (m) of the partial structure after each step, in construction order."""
        by_element = {int(st["element"]): st.get("max_deformation") for st in self._steps}
        return [None if by_element.get(e) is None else float(by_element[e]) for e in self.sequence]

    def fit_up_gaps(self) -> List[Optional[float]]:
        """Fit-up gap (m) at the placement of each step's element, in construction order (None: not recorded)."""
        by_element = {int(st["element"]): st.get("fit_up_gap") for st in self._steps}
        return [None if by_element.get(e) is None else float(by_element[e]) for e in self.sequence]

    # -- motion ----------------------------------------------------------------------------
    def _build_timeline(self) -> None:
        self.segments: List[Segment] = []
        self.tcp_paths: List[Tuple[int, int, str, List[Vec]]] = []
        self._step_times: Dict[int, Tuple[float, float]] = {}
        self.joint_names: List[str] = []
        clock = 0.0
        untimed = False
        for k, st in enumerate(self._steps):
            step = int(st.get("index", k))
            element = int(st["element"])
            t_step = clock
            for a, act in enumerate(st.get("actions") or []):
                where = "{}: $.data.steps[{}].actions[{}]".format(self.where, k, a)
                template = str(act.get("template", ""))
                params = act.get("parameters") or {}
                path, key = act.get("tcp_path"), "tcp_path"
                if not path and isinstance(params, dict):  # plans written before Action.tcp_path
                    path, key = params.get(TCP_PATH_KEY), "parameters." + TCP_PATH_KEY
                if path:
                    try:
                        pts = [vec(_data(p)["point"] if isinstance(_data(p), dict) else _data(p)) for p in path]
                    except (TypeError, ValueError, KeyError) as e:
                        raise PlanReadError("{}.{}: {}".format(where, key, e))
                    if len(pts) > 1:  # one point (a handover at rest) is no path to draw
                        self.tcp_paths.append((step, element, template, pts))
                length = 0.0
                traj = _data(act.get("trajectory"))
                if traj:
                    names = [str(n) for n in traj.get("joint_names") or []]
                    times, values = [], []
                    for p, pt in enumerate(traj.get("points") or []):
                        pt = _data(pt)
                        vals = [float(v) for v in pt.get("joint_values") or []]
                        if len(vals) != len(names):
                            raise PlanReadError("{}.trajectory.points[{}]: {} joint values for {} joint names"
                                                .format(where, p, len(vals), len(names)))
                        values.append(vals)
                        times.append(_seconds(pt.get("time_from_start"), "{}.trajectory.points[{}]".format(where, p)))
                    if any(t1 < t0 for t0, t1 in zip(times, times[1:])):
                        raise PlanReadError("{}.trajectory: time_from_start goes backwards".format(where))
                    if len(times) > 1 and times[-1] == 0.0:
                        times = [float(i) for i in range(len(times))]  # untimed: 1 s per point
                        untimed = True
                    if values:
                        seg = Segment(step, element, template, clock, times, names, values)
                        self.segments.append(seg)
                        length = times[-1]
                        for nm in names:
                            if nm not in self.joint_names:
                                self.joint_names.append(nm)
                dur = act.get("duration")
                if dur is not None and float(dur) > length:
                    length = float(dur)
                clock += length
            self._step_times[step] = (t_step, clock)
        self.total_time = clock
        if untimed:
            self.notes.append("some trajectories are untimed (all time_from_start 0): played at 1 s per point")
        if not self.tcp_paths:
            self.notes.append("the plan holds no TCP paths (action.{}): none shown".format(TCP_PATH_KEY))
        if not self.segments:
            self.notes.append("the plan holds no trajectories (planned without motion?): no robot motion")

    def step_time(self, step: int) -> Tuple[float, float]:
        """(start, end) of a step on the plan's clock, s."""
        return self._step_times[int(step)]

    def joint_values_at(self, t: float) -> Dict[str, float]:
        """Robot joint values at time t (s on the plan's clock): joint name -> rad or m.

        Joints a segment does not name keep their last value; before the first trajectory the
        robot is at its first point, after the last at its last.
        """
        out: Dict[str, float] = {}
        if not self.segments:
            return out
        t = float(t)
        starts = [s.start for s in self.segments]
        k = bisect.bisect_right(starts, t) - 1
        # replay the final values of earlier segments so every joint has its latest value
        for seg in self.segments[: max(k, 0)]:
            out.update(zip(seg.names, seg.values[-1]))
        seg = self.segments[max(k, 0)]
        out.update(zip(seg.names, seg.sample(t)))
        return {n: out[n] for n in self.joint_names if n in out}

    def configuration_at(self, t: float) -> Tuple[List[str], List[float]]:
        """(joint names, values) at time t, in the plan's joint order (for compas_fab Configuration)."""
        jv = self.joint_values_at(t)
        names = [n for n in self.joint_names if n in jv]
        return names, [jv[n] for n in names]

    # -- geometry from the design ----------------------------------------------------------
    def _read_network(self, doc: dict, where: str) -> None:
        if not isinstance(doc, dict) or doc.get("dtype") != NETWORK_DTYPE or not isinstance(doc.get("data"), dict):
            raise PlanReadError("{}: $.dtype: not a barcli BarNetwork document".format(where))
        data = doc["data"]
        s = {"m": 1.0, "mm": 1e-3}.get(data.get("units", "m"))
        if s is None:
            raise PlanReadError("{}: $.data.units: must be m or mm".format(where))
        for k, bar in enumerate(data.get("bars") or []):
            try:
                ax = _data(bar["axis"])
                p, q = vec(ax["start"]), vec(ax["end"])
                self.bar_lines[int(bar["id"])] = (tuple(c * s for c in p), tuple(c * s for c in q))
                self.bar_radii[int(bar["id"])] = float(bar["radius"]) * s
            except (KeyError, TypeError, ValueError) as e:
                raise PlanReadError("{}: $.data.bars[{}]: needs id, axis (start, end) and radius ({})".format(
                    where, k, e))

    def lines_in_order(self) -> List[Tuple[Vec, Vec]]:
        """Bar axes (m) in construction order (needs the design)."""
        return [self.bar_lines[e] for e in self.sequence if e in self.bar_lines]


def file_signature(path: str) -> Optional[Tuple[int, int]]:
    """(mtime in ns, size) of a file, or None when it does not exist: cheap change detection."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_mtime_ns, st.st_size)


class PlanCache(object):
    """Re-reads a plan (and its design) only when one of the files changed; for the file-watch toggle."""

    def __init__(self) -> None:
        self._key: Any = None
        self.view: Optional[PlanView] = None
        self.reloads = 0

    def get(self, plan_path: str, network_path: Optional[str] = None) -> PlanView:
        key = (plan_path, file_signature(plan_path), network_path,
               file_signature(network_path) if network_path else None)
        if self.view is None or key != self._key:
            self.view = read_plan(plan_path, network_path)
            self._key = key
            self.reloads += 1
        return self.view


def read_plan(path_or_dict: Any, network: Any = None) -> PlanView:
    """Read a plan (path or parsed dict) and, if given or named by the plan's ``design``, its design.

    ``network``: a BarNetwork path or dict; None looks for the plan's ``design`` as a file
    (relative to the plan's folder) and goes on without geometry if it is not there.
    """
    where = "plan" if isinstance(path_or_dict, dict) else os.fspath(path_or_dict)
    try:
        doc = read_json(path_or_dict, "plan")
    except ValueError as e:
        raise PlanReadError(str(e))
    net_doc, net_where = None, ""
    if network is not None:
        net_where = "design" if isinstance(network, dict) else os.fspath(network)
        try:
            net_doc = read_json(network, "design")
        except ValueError as e:
            raise PlanReadError(str(e))
    view = PlanView(doc, where=where, network=None)
    if net_doc is None and view.design and not isinstance(path_or_dict, dict):
        cand = view.design if os.path.isabs(view.design) else os.path.join(os.path.dirname(where), view.design)
        if os.path.isfile(cand):
            net_where = cand
            try:
                net_doc = read_json(cand, "design")
            except ValueError as e:
                raise PlanReadError(str(e))
        else:
            view.notes.append("design {!r} not found beside the plan: no bar geometry".format(view.design))
    if net_doc is not None:
        view._read_network(net_doc, net_where)
    return view


__all__ = ["PlanCache", "PlanReadError", "PlanView", "Segment", "TCP_PATH_KEY", "file_signature", "read_plan"]
